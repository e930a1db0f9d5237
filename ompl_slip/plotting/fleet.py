"""Fleet figures: paths coloured by rover, the timeline of legs and waits, an animation."""

from __future__ import annotations

from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.plotting._axes import _new_axes, _plan_view_axes
from ompl_slip.plotting.maps import plot_terrain

__all__ = ["plot_fleet", "plot_fleet_timeline", "animate_fleet"]


def plot_fleet(plan: Any, ax: Any = None, *, terrain: bool = True) -> dict[str, Any]:
    """A fleet's paths in plan view, coloured by rover (:class:`ompl_slip.fleet.FleetPlan`).

    Each leg is the re-simulated path of its controls (solid when loaded, dashed when empty);
    a circle marks each rover's start, a cross each leg's goal.

    Returns
    -------
    dict
        ``"ax"``, ``"lines"`` (rover name -> list of Line2D, one per leg), ``"terrain"`` (plot_terrain's
        dict or None).
    """
    from ompl_slip.motion.rover import Rover
    from ompl_slip.motion.trajectory import simulate

    ax = _new_axes(ax, (7, 6))
    drawn = plot_terrain(plan.spec.terrain, ax=ax, alpha=0.5, colorbar=False) if terrain else None
    lines: dict[str, list] = {}
    for k, (rp, rs) in enumerate(zip(plan.rovers, plan.spec.rovers)):
        c = f"C{k % 10}"
        lines[rp.name] = []
        ax.plot(rs.start[0], rs.start[1], "o", color=c, ms=5)
        for leg, ls in zip(rp.legs, rs.legs):
            if len(leg.controls):
                samples, _ = simulate(leg.states[0], leg.controls, leg.durations, Rover().with_mass(leg.mass), dt=0.5)
                x, y = samples["x"], samples["y"]
            else:
                x, y = leg.states[:, 0], leg.states[:, 1]
            (line,) = ax.plot(x, y, color=c, lw=1.4, ls="-" if leg.cargo > 0 else "--",
                              label=rp.name if not lines[rp.name] else None)
            lines[rp.name].append(line)
            ax.plot(ls.goal[0], ls.goal[1], "x", color=c, ms=6)
    ax.set_title(f"{len(plan.rovers)} rovers (solid: loaded, dashed: empty)")
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    if not terrain:
        _plan_view_axes(ax, plan.spec.terrain)
    return {"ax": ax, "lines": lines, "terrain": drawn}

def plot_fleet_timeline(plan: Any, ax: Any = None) -> dict[str, Any]:
    """A fleet's timeline: one row per rover, its legs' driving as bars in the rover's colour of
    :func:`plot_fleet` (full when loaded, light when empty, a white edge between legs) and its stands
    (waits) grey, from 0 to its finish; a line at the makespan.

    Returns
    -------
    dict
        ``"ax"``, ``"bars"`` (rover name -> {"drive": [(t0, width)], "stand": [(t0, width)]}, s).
    """
    ax = _new_axes(ax, (9, 0.5 + 0.4 * len(plan.rovers)))
    bars: dict[str, dict[str, list]] = {}
    for row, rp in enumerate(plan.rovers):
        spans: dict[str, list] = {"drive": [], "stand": []}
        for t0, t1, kind, leg in rp.timeline():
            spans[kind].append((t0, t1 - t0))
            loaded = rp.legs[leg].cargo > 0
            ax.broken_barh([(t0, t1 - t0)], (row - 0.35, 0.7), edgecolors="white", linewidth=0.8,
                           facecolors=f"C{row % 10}" if kind == "drive" else "0.8",
                           alpha=1.0 if kind == "stand" or loaded else 0.45)
        bars[rp.name] = spans
    ax.axvline(plan.makespan, color="k", lw=0.8, ls="--")
    ax.set_yticks(range(len(plan.rovers)), [r.name for r in plan.rovers])
    ax.invert_yaxis()
    ax.set_xlabel("time [s]")
    ax.set_title(f"legs (full: loaded, light: empty) and waits (grey); makespan {plan.makespan:.1f} s")
    ax.grid(True, axis="x", alpha=0.3)
    return {"ax": ax, "bars": bars}

def animate_fleet(plan: Any, *, fps: int = 10, speedup: float = 20.0, fig: Any = None,
                  terrain: bool = True) -> dict[str, Any]:
    """A matplotlib animation of the fleet: every rover's centre and its separation disc (radius
    separation / 2: two discs never overlap) over the terrain, ``speedup`` plan seconds per second
    of video at ``fps`` frames per second (``terrain``: draw the site under the paths). Save it with
    ``result["animation"].save(path)``.

    Returns
    -------
    dict
        ``"figure"``, ``"animation"`` (FuncAnimation), ``"times"`` (s, one per frame), ``"positions"``
        ((rovers, frames, 2) m).
    """
    from matplotlib.animation import FuncAnimation
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    if not (fps > 0 and speedup > 0):
        raise ParameterError(f"fps and speedup must be > 0, got {fps!r} and {speedup!r}")
    if fig is None:
        fig = Figure(figsize=(6, 6), layout="constrained")
    ax = fig.add_subplot()
    plot_fleet(plan, ax=ax, terrain=terrain)
    times = np.arange(0.0, plan.makespan + speedup / fps, speedup / fps)
    pos = plan.positions(times)
    radius = plan.spec.separation / 2.0
    discs = [ax.add_patch(Circle(tuple(pos[k, 0]), radius, color=f"C{k % 10}", alpha=0.5))
             for k in range(len(plan.rovers))]
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top")

    def frame(i: int):
        for k, d in enumerate(discs):
            d.center = tuple(pos[k, i])
        clock.set_text(f"t = {times[i]:.0f} s")
        return (*discs, clock)

    anim = FuncAnimation(fig, frame, frames=len(times), interval=1000.0 / fps, blit=False)
    return {"figure": fig, "animation": anim, "times": times, "positions": pos}
