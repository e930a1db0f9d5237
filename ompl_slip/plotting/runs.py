"""Figures of many runs: OMPL benchmarks and campaigns."""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

__all__ = ["plot_benchmark", "plot_campaign"]


def _boxes(ax: Any, data: Sequence[Sequence[float]], names: Sequence[str], ylabel: str, title: str,
           *, horizontal: bool = False) -> None:
    """One box (and its points) per name at x = 1, 2, ...; "none solved" where there is no data.
    ``horizontal``: the boxes along y (names top to bottom; ``ylabel`` then labels x)."""
    pos = np.arange(1, len(names) + 1)
    present = [i for i, d in enumerate(data) if len(d)]
    if present:
        import matplotlib

        # matplotlib 3.10 names the direction 'orientation' (3.11 deprecates 'vert')
        way = ({"orientation": "horizontal" if horizontal else "vertical"}
               if tuple(int(v) for v in matplotlib.__version__.split(".")[:2]) >= (3, 10) else {"vert": not horizontal})
        ax.boxplot([data[i] for i in present], positions=pos[present], widths=0.5, **way)
    for i, d in enumerate(data):
        xy = (d, np.full(len(d), pos[i])) if horizontal else (np.full(len(d), pos[i]), d)
        ax.plot(*xy, ".", color="C0", alpha=0.5)
        if not len(d):
            if horizontal:
                ax.text(0.5, pos[i], "none solved", transform=ax.get_yaxis_transform(),
                        ha="center", va="center", color="0.4", fontsize="small")
            else:
                ax.text(pos[i], 0.5, "none solved", transform=ax.get_xaxis_transform(),
                        ha="center", va="center", rotation=90, color="0.4", fontsize="small")
    if horizontal:
        ax.set_yticks(pos, names)
        ax.set_ylim(len(names) + 0.6, 0.4)           # the first case on top
        ax.set_xlabel(ylabel)
        ax.grid(True, axis="x", alpha=0.3)
    else:
        ax.set_xticks(pos, names, rotation=30, ha="right")
        ax.set_xlim(0.4, len(names) + 0.6)
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", alpha=0.3)
    ax.set_title(title, fontsize="medium")

def plot_benchmark(result: Any, fig: Any = None) -> dict[str, Any]:
    """Time to solution, success rate and path duration per planner, in three panels.

    Parameters
    ----------
    result : ompl_slip.ompl.benchmark.run.BenchmarkResult
    fig : matplotlib Figure, optional
        Drawn into (three axes are added); default a new ``Figure`` (no pyplot state).

    Returns
    -------
    dict
        ``"figure"``, ``"axes"`` (time, success, duration), ``"times"`` and ``"durations"``
        (per planner, the plotted values of the solved runs), ``"success"`` (the bar heights,
        in %), ``"bars"``.
    """
    if fig is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(12, 4), layout="constrained")
    ax_t, ax_s, ax_d = fig.subplots(1, 3)
    names = list(result.planners)
    pos = np.arange(1, len(names) + 1)
    times = [[r.time for r in result.runs_of(n) if r.solved] for n in names]
    durations = [[r.path_duration for r in result.runs_of(n) if r.solved and math.isfinite(r.path_duration)]
                 for n in names]
    success = [100.0 * s.success_rate for s in result.summary()]

    _boxes(ax_t, times, names, "time [s]", "time to exact solution")
    if result.optimizing:
        ax_t.axhline(result.time_limit, color="0.5", ls=":", lw=1)
    bars = ax_s.bar(pos, success, color="C2")
    ax_s.set_xticks(pos, names, rotation=30, ha="right")
    ax_s.set_ylim(0, 105)
    ax_s.set_ylabel("solved [%]")
    ax_s.set_title(f"success rate ({result.run_count} runs, {result.time_limit:g} s)", fontsize="medium")
    ax_s.grid(True, axis="y", alpha=0.3)
    _boxes(ax_d, durations, names, "path duration [s]", "path duration (solved runs)")
    fig.suptitle(result.name)
    return {"figure": fig, "axes": (ax_t, ax_s, ax_d), "times": times, "durations": durations,
            "success": success, "bars": bars}

def plot_campaign(stats: Sequence[Any], fig: Any = None, title: str = "campaign") -> dict[str, Any]:
    """Solve time, success rate and path duration per case of a campaign, in three panels.

    Parameters
    ----------
    stats : sequence of ompl_slip.campaign.table.CaseStats
        As :func:`ompl_slip.campaign.table.case_stats` computes them (``CampaignResult.stats``).
    fig : matplotlib Figure, optional
        Drawn into (three axes are added); default a new ``Figure`` (no pyplot state).
    title : str

    Returns
    -------
    dict
        ``"figure"``, ``"axes"`` (solve time, success, duration; one row per case, the first on
        top, sharing y), ``"times"`` and ``"durations"`` (per case, the plotted values),
        ``"success"`` (bar widths, %), ``"bars"``.
    """
    if fig is None:
        from matplotlib.figure import Figure

        # one row per case, its name written once, level, on the left (rotated names under three
        # panels ran off the figure's edges)
        fig = Figure(figsize=(12.0, max(3.2, 0.45 * len(stats) + 1.8)), layout="constrained")
    ax_t, ax_s, ax_d = fig.subplots(1, 3, sharey=True)
    names = [s.case for s in stats]
    times = [list(s.solve_times) for s in stats]
    durations = [list(s.durations) for s in stats]
    success = [100.0 * s.n_solved / s.n_runs if s.n_runs else 0.0 for s in stats]
    _boxes(ax_t, times, names, "solve time [s]", "solve time (every run that ran)", horizontal=True)
    pos = np.arange(1, len(names) + 1)
    bars = ax_s.barh(pos, success, color="C2", height=0.6)
    ax_s.set_xlim(0, 105)
    ax_s.set_xlabel("solved [%]")
    ax_s.set_title("exact, verified solutions", fontsize="medium")
    ax_s.grid(True, axis="x", alpha=0.3)
    _boxes(ax_d, durations, names, "path duration [s]", "path duration (solved runs)", horizontal=True)
    for ax in (ax_s, ax_d):
        ax.tick_params(axis="y", labelleft=False)
    fig.suptitle(title)
    return {"figure": fig, "axes": (ax_t, ax_s, ax_d), "times": times, "durations": durations,
            "success": success, "bars": bars}
