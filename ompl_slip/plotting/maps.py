"""Map figures: the terrain and its risk maps."""

from __future__ import annotations

from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.plotting._axes import _UNTRAVERSABLE_COLOR, _image_extent, _new_axes, _plan_view_axes

__all__ = ["plot_terrain", "plot_risk_map"]


#: Quantities :func:`plot_risk_map` can draw: attribute -> colour-bar label.
_RISK_MAP_QUANTITIES = {"top_safe_speed": "top safe speed [m/s]",
                        "safe_heading_fraction": "fraction of headings safe at {speed:g} m/s"}

def plot_terrain(terrain: Any, ax: Any = None, *, cmap: str = "gist_earth", alpha: float = 1.0,
                 n_contours: int = 10, colorbar: bool = True) -> dict[str, Any]:
    """Top view of a terrain: heights shaded, with contour lines.

    Parameters
    ----------
    terrain : Terrain
    ax : matplotlib Axes, optional
        Created (on a new Figure, no pyplot) when None.
    cmap : str
        Colour map of the heights.
    alpha : float
        Opacity of the height image.
    n_contours : int
        About this many contour levels (none on level ground).
    colorbar : bool
        Add a height colour bar.

    Returns
    -------
    dict
        ``"ax"``, ``"image"`` (AxesImage of ``terrain.heights``, extent = ``terrain.bounds``,
        origin lower; holes are blank), ``"contours"`` (ContourSet or None), ``"colorbar"``
        (Colorbar or None).
    """
    from matplotlib.ticker import MaxNLocator

    ax = _new_axes(ax, (6, 5))
    z = np.asarray(terrain.heights)
    image = ax.imshow(z, origin="lower", extent=_image_extent(terrain), cmap=cmap, alpha=alpha,
                      interpolation="nearest")
    contours = None
    ground = z[np.isfinite(z)]
    if ground.size and ground.max() > ground.min():
        xc, yc = terrain.cell_centres()
        levels = MaxNLocator(n_contours).tick_values(ground.min(), ground.max())
        levels = levels[(levels >= ground.min()) & (levels <= ground.max())]
        if levels.size:
            contours = ax.contour(xc, yc, np.ma.masked_invalid(z), levels=levels, colors="k",
                                  linewidths=0.5, alpha=0.5)
    cbar = ax.figure.colorbar(image, ax=ax, label="height [m]", shrink=0.85) if colorbar else None
    _plan_view_axes(ax, terrain)
    return {"ax": ax, "image": image, "contours": contours, "colorbar": cbar}

def plot_risk_map(riskmap: Any, terrain: Any = None, what: str = "top_safe_speed", ax: Any = None,
                  *, arrows: int = 20, cmap: str = "viridis") -> dict[str, Any]:
    """A risk map over the terrain: an image of one quantity, best-heading arrows, untraversable
    cells marked.

    Parameters
    ----------
    riskmap : RiskMap
        From :func:`ompl_slip.safety.riskmap.risk_map`.
    terrain : Terrain, optional
        Default: the risk map's own.
    what : {"top_safe_speed", "safe_heading_fraction"}
        The quantity shown (colour bar from 0 to max_speed, or 0 to 1).
    ax : matplotlib Axes, optional
        Created (on a new Figure, no pyplot) when None.
    arrows : int
        About this many best-heading arrows along the longer side (0: none). Arrows show the
        counter-clockwise one of the two mirror-image best headings; none on flat or
        untraversable cells.
    cmap : str

    Returns
    -------
    dict
        ``"ax"``, ``"image"`` (the quantity; extent = terrain bounds, origin lower, holes blank),
        ``"colorbar"``, ``"quiver"`` (Quiver or None), ``"arrow_cells"`` ((i, j) index arrays of
        the arrows), ``"untraversable"`` (AxesImage, unmasked exactly on the untraversable cells).
    """
    if what not in _RISK_MAP_QUANTITIES:
        from ompl_slip.errors import unknown_name

        raise unknown_name("risk map quantity", what, list(_RISK_MAP_QUANTITIES))
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    terrain = riskmap.terrain if terrain is None else terrain
    if tuple(terrain.shape) != tuple(riskmap.top_safe_speed.shape):
        raise ParameterError(f"terrain has shape {terrain.shape} but the risk map "
                             f"{riskmap.top_safe_speed.shape}: not the terrain it was computed on")
    ax = _new_axes(ax, (6.5, 5))
    extent = _image_extent(terrain)
    data = getattr(riskmap, what)
    vmax = riskmap.max_speed if what == "top_safe_speed" else 1.0
    image = ax.imshow(data, origin="lower", extent=extent, cmap=cmap, vmin=0.0, vmax=vmax,
                      interpolation="nearest")
    cbar = ax.figure.colorbar(image, ax=ax, shrink=0.85,
                              label=_RISK_MAP_QUANTITIES[what].format(speed=riskmap.speed))
    bad = np.asarray(terrain.mask) & ~np.asarray(riskmap.traversable)
    untraversable = ax.imshow(np.ma.masked_where(~bad, np.ones(bad.shape)), origin="lower",
                              extent=extent, cmap=ListedColormap([_UNTRAVERSABLE_COLOR]),
                              vmin=0.0, vmax=1.0, interpolation="nearest", alpha=0.85)
    quiver = None
    ii = jj = np.empty(0, dtype=int)
    if arrows > 0:
        ny, nx = terrain.shape
        step = max(1, round(max(ny, nx) / arrows))
        i0, j0 = step // 2, step // 2
        ii, jj = np.meshgrid(np.arange(i0, ny, step), np.arange(j0, nx, step), indexing="ij")
        heading = riskmap.best_heading[ii, jj]
        keep = np.isfinite(heading)
        ii, jj, heading = ii[keep], jj[keep], heading[keep]
        if ii.size:
            xc, yc = terrain.cell_centres()
            quiver = ax.quiver(xc[jj], yc[ii], np.cos(heading), np.sin(heading), color="white",
                               pivot="middle", angles="xy", width=0.004, headwidth=4,
                               edgecolor="k", linewidth=0.3)
    if bad.any():
        ax.legend(handles=[Patch(color=_UNTRAVERSABLE_COLOR, label="untraversable")],
                  loc="upper right", fontsize="small")
    _plan_view_axes(ax, terrain)
    ax.set_title(f"α = {riskmap.alpha:g}, m = {riskmap.mass:g} kg"
                 + (", arrows: best heading" if quiver is not None else ""), fontsize="medium")
    return {"ax": ax, "image": image, "colorbar": cbar, "quiver": quiver,
            "arrow_cells": (ii, jj), "untraversable": untraversable}
