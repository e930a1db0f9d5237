"""The nominal-vs-aware trade-off under declared input errors."""

from __future__ import annotations

from typing import Any, Sequence

__all__ = ["plot_robustness_tradeoff"]


def plot_robustness_tradeoff(points: Sequence[dict], ax: Any = None) -> dict[str, Any]:
    """Path duration against realised exceedance for nominal and uncertainty-aware plans.

    Parameters
    ----------
    points : sequence of dict
        One per (alpha, slope sigma, kind), with ``alpha``, ``slope_sigma``, ``kind`` ("nominal" or
        "aware"), ``duration_median_s`` and ``exceed_runs_median`` (share of Monte-Carlo runs in which
        a realised risk factor exceeds 1; :func:`ompl_slip.safety.robustness.robustness`).
    ax : matplotlib Axes, optional
        Default: a new Figure's.

    Returns
    -------
    dict
        ``"figure"``, ``"ax"``, ``"artists"`` (kind -> the scatter).
    """
    if ax is None:
        from matplotlib.figure import Figure

        ax = Figure(figsize=(6.4, 4.4), layout="constrained").subplots()
    artists = {}
    for kind, marker, colour in (("nominal", "o", "C3"), ("aware", "s", "C0")):
        pts = [p for p in points if p["kind"] == kind and p.get("duration_median_s") is not None]
        xs = [100.0 * p["exceed_runs_median"] for p in pts]
        ys = [p["duration_median_s"] for p in pts]
        artists[kind] = ax.scatter(xs, ys, marker=marker, color=colour,
                                   label=f"{kind} plans" if kind == "nominal" else "uncertainty-aware plans")
        for p, x, y in zip(pts, xs, ys):
            ax.annotate(f"α {p['alpha']:g}, σγ {p['slope_sigma']:g}°", (x, y), fontsize=7,
                        xytext=(4, 3), textcoords="offset points")
    ax.set_xlabel("runs in which a realised risk factor exceeds 1 [%] (median over seeds)")
    ax.set_ylabel("path duration [s] (median over seeds)")
    ax.set_title("nominal vs aware plans under declared input errors")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return {"figure": ax.figure, "ax": ax, "artists": artists}
