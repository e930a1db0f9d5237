"""Plots (compute first, draw after). matplotlib is imported inside the functions only.

Every function takes ``ax=None`` (or ``fig=None``), draws, and returns its artists so that tests
and callers can inspect the plotted data. Nothing here calls ``show()``.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ompl_slip.dataset import SlipDataset
from ompl_slip.errors import ParameterError
from ompl_slip.slip_model import SlipModel

__all__ = ["fit_plot_conditions", "plot_benchmark", "plot_fit", "plot_paths", "plot_risk_map", "plot_risks",
           "plot_slip_vs_slope", "plot_sweep", "plot_terrain", "plot_velocity"]

_QUANTITIES = {"slip_ratio": ("slip ratio s [-]", "slip_ratio"),
               "slip_angle": ("slip angle β [rad]", "slip_angle")}
# Relative tolerance when selecting dataset rows at the plotted mass and omega.
_SELECT_RTOL = 1e-6


def fit_plot_conditions(data: SlipDataset, model: SlipModel) -> tuple[float, float]:
    """Default (mass [kg], omega [rad/s]) for a fit plot: the dataset mass nearest the model's
    reference mass, and the dataset's largest wheel speed (the paper's Fig. 4 fixes 0.2 m/s)."""
    masses = np.unique(data.mass)
    mass = float(masses[np.argmin(np.abs(masses - model.reference_mass))])
    return mass, float(np.max(data.omega))


def plot_slip_vs_slope(model: SlipModel, data: "SlipDataset | None" = None, *,
                       quantity: str = "slip_ratio", mass: float, omega: float,
                       headings_deg: "Sequence[float] | None" = None,
                       slope_range_deg: "tuple[float, float] | None" = None,
                       ax: Any = None) -> dict[str, Any]:
    """Slip ratio or slip angle against slope, one curve per heading (like the paper's Figs. 6-7).

    Model curves are solid; dataset cases at the same mass and omega are dashed with markers
    (the paper's convention: dashed = simulation, solid = parametric model).

    Parameters
    ----------
    model : SlipModel
    data : SlipDataset, optional
        Cases to overlay; only rows at ``mass`` and ``omega`` (relative 1e-6) are drawn.
    quantity : {"slip_ratio", "slip_angle"}
    mass : float, kg
    omega : float, rad/s
    headings_deg : sequence of float, deg, optional
        Default: the dataset's headings, else 0..90 step 15.
    slope_range_deg : (float, float), deg, optional
        Default: the dataset's slope range, else ± max_slope; clipped to the model domain.
    ax : matplotlib Axes, optional
        Created (on a new Figure, no pyplot) when None.

    Returns
    -------
    dict
        ``"ax"``, ``"model"`` (list of Line2D, one per heading), ``"data"`` (list of Line2D),
        ``"headings_deg"``.
    """
    if quantity not in _QUANTITIES:
        from ompl_slip.errors import unknown_name

        raise unknown_name("quantity", quantity, list(_QUANTITIES))
    if ax is None:
        from matplotlib.figure import Figure

        ax = Figure(figsize=(6, 4), layout="constrained").add_subplot()
    label, attr = _QUANTITIES[quantity]
    limit = math.degrees(model.max_slope)
    if slope_range_deg is None:
        slope_range_deg = ((float(np.degrees(data.slope.min())), float(np.degrees(data.slope.max())))
                           if data is not None and len(data) else (-limit, limit))
    lo, hi = max(slope_range_deg[0], -limit), min(slope_range_deg[1], limit)
    if not lo < hi:
        raise ParameterError(f"slope_range_deg must be an increasing range inside the model domain "
                             f"±{limit:.4g} deg, got {slope_range_deg!r}")
    if headings_deg is None:
        headings_deg = (np.unique(np.round(np.degrees(data.heading), 6)).tolist()
                        if data is not None and len(data) else [0, 15, 30, 45, 60, 75, 90])
    slopes = np.linspace(lo, hi, 101)
    evaluate = model.slip_ratio if quantity == "slip_ratio" else model.slip_angle
    if data is not None:
        at = (np.isclose(data.mass, mass, rtol=_SELECT_RTOL, atol=0.0)
              & np.isclose(data.omega, omega, rtol=_SELECT_RTOL, atol=0.0))
    model_lines, data_lines = [], []
    for i, psi in enumerate(headings_deg):
        color = f"C{i % 10}"
        y = evaluate(np.radians(slopes), math.radians(psi), omega, mass)
        (line,) = ax.plot(slopes, y, "-", color=color, label=f"ψ = {psi:g}°")
        model_lines.append(line)
        if data is not None:
            rows = at & np.isclose(np.degrees(data.heading), psi, rtol=0.0, atol=1e-6)
            if rows.any():
                order = np.argsort(data.slope[rows])
                (pts,) = ax.plot(np.degrees(data.slope[rows])[order],
                                 getattr(data, attr)[rows][order], "--o", color=color,
                                 markersize=3, linewidth=1)
                data_lines.append(pts)
    ax.set_xlabel("slope γ [deg]")
    ax.set_ylabel(label)
    ax.set_title(f"m = {mass:g} kg, ω = {omega:.3g} rad/s")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", title="solid: model, dashed: data" if data_lines else None,
              title_fontsize="small")
    return {"ax": ax, "model": model_lines, "data": data_lines, "headings_deg": list(headings_deg)}


def plot_fit(model: SlipModel, data: SlipDataset, *, mass: "float | None" = None,
             omega: "float | None" = None, fig: Any = None) -> dict[str, Any]:
    """Fitted model against the data: slip ratio and slip angle vs slope per heading.

    Parameters
    ----------
    model : SlipModel
    data : SlipDataset
    mass : float, kg, optional
    omega : float, rad/s, optional
        The fixed conditions; defaults from :func:`fit_plot_conditions`.
    fig : matplotlib Figure, optional
        Created (no pyplot) when None.

    Returns
    -------
    dict
        ``"figure"``, ``"slip_ratio"`` and ``"slip_angle"`` (the dicts of
        :func:`plot_slip_vs_slope`), ``"mass"``, ``"omega"``.
    """
    d_mass, d_omega = fit_plot_conditions(data, model)
    mass = d_mass if mass is None else mass
    omega = d_omega if omega is None else omega
    if fig is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax_s, ax_b = fig.subplots(1, 2)
    out = {
        "figure": fig,
        "slip_ratio": plot_slip_vs_slope(model, data, quantity="slip_ratio", mass=mass, omega=omega,
                                         ax=ax_s),
        "slip_angle": plot_slip_vs_slope(model, data, quantity="slip_angle", mass=mass, omega=omega,
                                         ax=ax_b),
        "mass": mass,
        "omega": omega,
    }
    return out


# --------------------------------------------------------------------------------------------
# Terrain, risk maps and planned paths (the paper's Figs. 11-12)
# --------------------------------------------------------------------------------------------

#: Quantities :func:`plot_risk_map` can draw: attribute -> colour-bar label.
_RISK_MAP_QUANTITIES = {"top_safe_speed": "top safe speed [m/s]",
                        "safe_heading_fraction": "fraction of headings safe at {speed:g} m/s"}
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
        From :func:`ompl_slip.riskmap.risk_map`.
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


def plot_paths(terrain: Any, trajectories: Sequence[Any], labels: Sequence[str],
               start: "Sequence[float] | None" = None, goal: "Sequence[float] | None" = None,
               ramp: "tuple[float, float] | None" = None, ax: Any = None) -> dict[str, Any]:
    """Planned paths over the height-shaded terrain (the paper's Figs. 11a and 12a).

    Parameters
    ----------
    terrain : Terrain
    trajectories : sequence of Trajectory
        One per case (:class:`ompl_slip.trajectory.Trajectory`; ``x``, ``y`` are drawn).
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


def _risk_styles() -> list[Any]:
    """Legend entries of :func:`plot_risks`' line styles."""
    from matplotlib.lines import Line2D

    return [Line2D([], [], color="0.3", ls="-", label="ρ(R_s)"),
            Line2D([], [], color="0.3", ls="--", label="ρ(R_β)"),
            Line2D([], [], color="k", ls=":", label="threshold 1")]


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


def plot_robustness_tradeoff(points: Sequence[dict], ax: Any = None) -> dict[str, Any]:
    """Path duration against realised exceedance for nominal and uncertainty-aware plans.

    Parameters
    ----------
    points : sequence of dict
        One per (alpha, slope sigma, kind), with ``alpha``, ``slope_sigma``, ``kind`` ("nominal" or
        "aware"), ``duration_median_s`` and ``exceed_runs_median`` (share of Monte-Carlo runs in which
        a realised risk factor exceeds 1; :func:`ompl_slip.robustness.robustness`).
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


def plot_drive(drives: Sequence[Any], labels: Sequence[str], truth: Any, terrain: Any = None,
               fig: Any = None) -> dict[str, Any]:
    """What an adaptive drive did, against the fixed-model baseline, in four panels: (a) the driven
    paths over the terrain with the re-plan moments, (b) true vs estimated a1 and b1 over time,
    (c) the true risk along each driven path with the threshold 1, (d) arrival times.

    Parameters
    ----------
    drives : sequence of ompl_slip.drive.DriveResult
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


# ---------------------------------------------------------------------------- fleets (issue 35)
__all__ += ["animate_fleet", "plot_fleet", "plot_fleet_timeline"]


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
    from ompl_slip.rover import Rover
    from ompl_slip.trajectory import simulate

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
