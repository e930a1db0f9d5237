"""Shared pieces of the plan-view figures: new axes, the raster's extent, map axes, colours."""

from __future__ import annotations

from typing import Any, Sequence

from ompl_slip.errors import ParameterError


#: Colour of untraversable cells in :func:`plot_risk_map`.
_UNTRAVERSABLE_COLOR = "#d62728"

def _new_axes(ax: Any, figsize: tuple[float, float]) -> Any:
    """``ax``, or the axes of a new Figure (no pyplot) when None."""
    if ax is None:
        from matplotlib.figure import Figure

        ax = Figure(figsize=figsize, layout="constrained").add_subplot()
    return ax

def _image_extent(terrain: Any) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of a terrain raster, for imshow with origin="lower"."""
    xmin, ymin, xmax, ymax = terrain.bounds
    return (xmin, xmax, ymin, ymax)

def _plan_view_axes(ax: Any, terrain: Any) -> None:
    """Equal aspect, metre labels, at most 5 ticks per axis; a terrain in map coordinates (UTM's
    500,000 m and more) is labelled from its origin, named in the axis label ("x - 500000 [m]"),
    where its 6- and 7-digit coordinates would print overlapping tick labels."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    ax.set_aspect("equal")
    for axis, name, base in ((ax.xaxis, "x", terrain.origin[0]), (ax.yaxis, "y", terrain.origin[1])):
        axis.set_major_locator(MaxNLocator(nbins=5))
        if abs(base) >= 1e4:
            axis.set_major_formatter(FuncFormatter(lambda v, _pos, b=base: f"{v - b:.6g}"))
            axis.set_label_text(f"{name} - {base:.10g} [m]")
        else:
            axis.set_label_text(f"{name} [m]")

def _check_cases(trajectories: Sequence[Any], labels: Sequence[str]) -> None:
    if len(trajectories) != len(labels):
        raise ParameterError(f"labels must have one entry per trajectory: got {len(labels)} labels "
                             f"for {len(trajectories)} trajectories")

def _risk_styles() -> list[Any]:
    """Legend entries of :func:`plot_risks`' line styles."""
    from matplotlib.lines import Line2D

    return [Line2D([], [], color="0.3", ls="-", label="ρ(R_s)"),
            Line2D([], [], color="0.3", ls="--", label="ρ(R_β)"),
            Line2D([], [], color="k", ls=":", label="threshold 1")]
