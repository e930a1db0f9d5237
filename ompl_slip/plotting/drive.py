"""The adaptive drive's four-panel figure."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ompl_slip.plotting.maps import plot_terrain

__all__ = ["plot_drive"]


def plot_drive(drives: Sequence[Any], labels: Sequence[str], truth: Any, terrain: Any = None,
               fig: Any = None) -> dict[str, Any]:
    """What an adaptive drive did, against the fixed-model baseline, in four panels: (a) the driven
    paths over the terrain with the re-plan moments, (b) true vs estimated a1 and b1 over time,
    (c) the true risk along each driven path with the threshold 1, (d) arrival times.

    Parameters
    ----------
    drives : sequence of ompl_slip.adaptation.drive.DriveResult
    labels : sequence of str
    truth : SlipModel
        The truth world's soil (its a1, b1 are drawn as references).
    terrain : Terrain, optional
        Drawn under the paths.
    fig : matplotlib Figure, optional

    Returns
    -------
    dict
        ``"figure"``, ``"axes"`` (a-d).
    """
    if fig is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(13, 8.5), layout="constrained")
    (ax_p, ax_e), (ax_r, ax_t) = fig.subplots(2, 2)
    if terrain is not None:
        # as plot_paths: greys from white (the lowest ground, level ground included) on a colour
        # bar; gist_earth's lowest colour is black, a sliver of its bar, so level ground read as
        # a grey on no bar
        plot_terrain(terrain, ax=ax_p, cmap="Greys", alpha=0.55)
    for k, (d, label) in enumerate(zip(drives, labels)):
        c = f"C{k}"
        st = np.asarray(d.states)
        ax_p.plot(st[:, 0], st[:, 1], color=c, lw=1.5, label=label)
        t = np.concatenate([[0.0], np.cumsum(d.durations)])[:-1]   # each executed step's start
        for r in d.replans:
            j = min(int(np.searchsorted(t, r["t"])), len(st) - 1)
            ax_p.plot(st[j, 0], st[j, 1], "x", color=c, ms=6)
        ax_r.plot(t, np.maximum(d.true_rho_s, d.true_rho_beta), color=c, lw=1, label=label)
        for r in d.replans:
            ax_r.axvline(r["t"], color=c, lw=0.5, ls=":")
        if d.estimates:
            te = [e[0] for e in d.estimates]
            ax_e.plot(te, [e[1]["a1"] for e in d.estimates], color=c, label=f"{label}: a1")
            ax_e.plot(te, [e[1]["b1"] for e in d.estimates], color=c, ls="--", label=f"{label}: b1")
    ax_e.axhline(truth.a[0], color="k", lw=0.8, label="true a1")
    ax_e.axhline(truth.b[0], color="k", lw=0.8, ls="--", label="true b1")
    ax_r.axhline(1.0, color="k", lw=0.8)
    pos = np.arange(len(drives))
    ax_t.bar(pos, [d.time_s for d in drives], color=[f"C{k}" for k in pos])
    ax_t.set_xticks(pos, labels, rotation=15)
    ax_p.set_title("(a) driven paths (x: re-plans)")
    ax_p.set_xlabel("x [m]")
    ax_p.set_ylabel("y [m]")
    ax_p.legend(fontsize=8)
    ax_e.set_title("(b) estimated slip amplitudes")
    ax_e.set_xlabel("time [s]")
    ax_e.legend(fontsize=7, ncol=2)
    ax_r.set_title("(c) true risk max(rho(R_s), rho(R_beta)) along the drive")
    ax_r.set_xlabel("time [s]")
    ax_r.legend(fontsize=8)
    ax_t.set_title("(d) arrival time")
    ax_t.set_ylabel("time [s]")
    for ax in (ax_e, ax_r, ax_t):
        ax.grid(True, alpha=0.3)
    return {"figure": fig, "axes": (ax_p, ax_e, ax_r, ax_t)}
