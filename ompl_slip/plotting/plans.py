"""Figures of planned paths: plan views, velocity and risk along the paths, sweeps of cases."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ompl_slip.plotting._axes import _check_cases, _new_axes, _risk_styles
from ompl_slip.plotting.maps import plot_terrain

__all__ = ["plot_paths", "plot_velocity", "plot_risks", "plot_sweep"]


def plot_paths(terrain: Any, trajectories: Sequence[Any], labels: Sequence[str],
               start: "Sequence[float] | None" = None, goal: "Sequence[float] | None" = None,
               ramp: "tuple[float, float] | None" = None, ax: Any = None) -> dict[str, Any]:
    """Planned paths over the height-shaded terrain (the paper's Figs. 11a and 12a).

    Parameters
    ----------
    terrain : Terrain
    trajectories : sequence of Trajectory
        One per case (:class:`ompl_slip.motion.trajectory.Trajectory`; ``x``, ``y`` are drawn).
    labels : sequence of str
        One per trajectory.
    start, goal : (x, y[, ...]), m, optional
        Markers; extra entries (a start yaw) are ignored.
    ramp : (y0, y1), m, optional
        A band of y to mark (the slope of ``slope15``: (6, 14)).
    ax : matplotlib Axes, optional

    Returns
    -------
    dict
        ``"ax"``, ``"terrain"`` (the dict of :func:`plot_terrain`), ``"lines"`` (one Line2D per
        case, colour ``C{i}``), ``"start"``, ``"goal"`` (Line2D or None), ``"ramp"`` (the two
        dashed Line2D at y0 and y1 and the shaded span, or an empty list).
    """
    _check_cases(trajectories, labels)
    ax = _new_axes(ax, (6, 5.5))
    background = plot_terrain(terrain, ax=ax, cmap="Greys", alpha=0.55)
    ramp_artists: list[Any] = []
    if ramp is not None:
        y0, y1 = (float(v) for v in ramp)
        span = ax.axhspan(y0, y1, color="tab:brown", alpha=0.12, lw=0, zorder=1.5)
        lo = ax.axhline(y0, color="tab:brown", ls="--", lw=1, label="ramp")
        hi = ax.axhline(y1, color="tab:brown", ls="--", lw=1)
        ramp_artists = [lo, hi, span]
    lines = []
    for i, (traj, label) in enumerate(zip(trajectories, labels)):
        (line,) = ax.plot(traj.x, traj.y, "-", color=f"C{i % 10}", lw=1.8, label=label)
        lines.append(line)
    marks = {}
    for name, point, style in (("start", start, dict(marker="o", ms=8, mfc="white")),
                               ("goal", goal, dict(marker="*", ms=14, mfc="gold"))):
        marks[name] = None
        if point is not None:
            (marks[name],) = ax.plot([float(point[0])], [float(point[1])], ls="none", mec="k",
                                     label=name, zorder=5, **style)
    xmin, ymin, xmax, ymax = terrain.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    # below the axes: inside, 'best' still lands on some path (4 cases on slope15 cover the map)
    ax.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, frameon=False)
    return {"ax": ax, "terrain": background, "lines": lines, "start": marks["start"],
            "goal": marks["goal"], "ramp": ramp_artists}

def plot_velocity(trajectories: Sequence[Any], labels: Sequence[str],
                  ax: Any = None, *, legend: bool = True) -> dict[str, Any]:
    """Commanded linear velocity v = r (ω_l + ω_r) / 2 against time, one line per case (the
    paper's Figs. 11b and 12b).

    Parameters
    ----------
    trajectories : sequence of Trajectory
        ``t`` and ``v`` are drawn.
    labels : sequence of str
    ax : matplotlib Axes, optional
    legend : bool
        Draw the legend of the cases.

    Returns
    -------
    dict
        ``"ax"``, ``"lines"`` (one Line2D per case, colour ``C{i}``).
    """
    _check_cases(trajectories, labels)
    ax = _new_axes(ax, (6, 4))
    lines = []
    for i, (traj, label) in enumerate(zip(trajectories, labels)):
        (line,) = ax.plot(traj.t, traj.v, "-", color=f"C{i % 10}", lw=1.2, label=label)
        lines.append(line)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("linear velocity [m/s]")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(fontsize="small")
    return {"ax": ax, "lines": lines}

def plot_risks(trajectories: Sequence[Any], labels: Sequence[str],
               ax: Any = None, *, colors: "Sequence[str] | None" = None, legend: bool = True) -> dict[str, Any]:
    """ρ(R_s) (solid) and ρ(R_β) (dashed) against time, one colour per case, with the
    threshold 1 (the paper's Figs. 11c and 12c).

    Parameters
    ----------
    trajectories : sequence of Trajectory
        ``t``, ``rho_s`` and ``rho_beta`` are drawn (inf, off the model's domain, leaves a gap).
    labels : sequence of str
    ax : matplotlib Axes, optional
    colors : sequence of str, optional
        One per case (default ``C{i}``).
    legend : bool
        Draw the legend (cases and line styles) outside the axes, on the right.

    Returns
    -------
    dict
        ``"ax"``, ``"rho_s"`` and ``"rho_beta"`` (one Line2D per case each), ``"threshold"`` (the
        horizontal Line2D at 1), ``"top"`` (the largest finite risk drawn, at least 1).
    """
    _check_cases(trajectories, labels)
    ax = _new_axes(ax, (6, 4))
    rho_s, rho_b = [], []
    top = 1.0
    for i, (traj, label) in enumerate(zip(trajectories, labels)):
        color = colors[i] if colors is not None else f"C{i % 10}"
        (ls,) = ax.plot(traj.t, traj.rho_s, "-", color=color, lw=1.2, label=label)
        (lb,) = ax.plot(traj.t, traj.rho_beta, "--", color=color, lw=1.2)
        rho_s.append(ls)
        rho_b.append(lb)
        for r in (traj.rho_s, traj.rho_beta):
            finite = np.asarray(r)[np.isfinite(r)]
            if finite.size:
                top = max(top, float(finite.max()))
    threshold = ax.axhline(1.0, color="k", ls=":", lw=1.2)
    ax.set_ylim(0.0, 1.08 * top)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("risk ρ [-]")
    ax.grid(True, alpha=0.3)
    if legend:
        # outside the axes: inside it would cover the threshold line the panel is about
        ax.legend(handles=rho_s + _risk_styles(), fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return {"ax": ax, "rho_s": rho_s, "rho_beta": rho_b, "threshold": threshold, "top": top}

def plot_sweep(terrain: Any, trajectories: Sequence[Any], labels: Sequence[str], *,
               title: "str | None" = None, start: "Sequence[float] | None" = None,
               goal: "Sequence[float] | None" = None, ramp: "tuple[float, float] | None" = None,
               fig: Any = None) -> tuple[Any, Any]:
    """One figure for a parameter sweep, laid out like the paper's Figs. 11-12: (a) the paths,
    (b) linear velocity against time, (c) ρ(R_s) and ρ(R_β) against time with the threshold:
    one panel for one or two cases, small multiples (a panel per case, one risk scale) for more,
    where 2 x 4 lines in one panel hide each other.

    Parameters
    ----------
    terrain : Terrain
    trajectories : sequence of Trajectory
        One per case, the same colour ``C{i}`` in every panel.
    labels : sequence of str
        One per case (e.g. "α = 0.7").
    title : str, optional
        Figure title.
    start, goal, ramp
        As in :func:`plot_paths`.
    fig : matplotlib Figure, optional
        Created (no pyplot) when None.

    Returns
    -------
    fig : matplotlib Figure
    axes : (3,) or (2 + n,) array of Axes
        Panels (a), (b), then (c): its one panel, or its n small multiples from the top (one per
        case, in case order).
    """
    _check_cases(trajectories, labels)
    if fig is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(17, 5.2), layout="constrained")
    from matplotlib.lines import Line2D

    axes = fig.subplots(1, 3, width_ratios=[1.15, 1.0, 1.0])
    plot_paths(terrain, trajectories, labels, start=start, goal=goal, ramp=ramp, ax=axes[0])
    plot_velocity(trajectories, labels, ax=axes[1], legend=len(trajectories) == 1)   # (a)'s legend keys the colours
    if len(trajectories) <= 2:
        plot_risks(trajectories, labels, ax=axes[2])
    else:
        spec = axes[2].get_subplotspec()
        axes[2].remove()
        multiples = list(spec.subgridspec(len(trajectories), 1, hspace=0.0).subplots(sharex=True, squeeze=False)[:, 0])
        tops = []
        for k, (ax, traj, label) in enumerate(zip(multiples, trajectories, labels)):
            color = f"C{k % 10}"
            tops.append(plot_risks([traj], [label], ax=ax, colors=[color], legend=False)["top"])
            ax.set_ylabel("ρ [-]")
            if k < len(multiples) - 1:
                ax.set_xlabel("")
            # each panel's key on its right, titled by its case (inside it would cover the risks)
            styles = [Line2D([], [], color=color, ls=ls, label=name) for ls, name in (("-", "ρ(R_s)"), ("--", "ρ(R_β)"))]
            ax.legend(handles=styles + (_risk_styles()[2:] if k == 0 else []), title=label, fontsize="x-small",
                      title_fontsize="small", loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
        for ax in multiples:
            ax.set_ylim(0.0, 1.08 * max(tops))
        axes = np.array([axes[0], axes[1], *multiples], dtype=object)
    for ax, name in zip(axes, ("(a) paths", "(b) linear velocity", "(c) risk metrics")):
        ax.set_title(name, loc="left", fontsize="medium")
    if title:
        fig.suptitle(title)
    return fig, axes
