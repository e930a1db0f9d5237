"""Figures of the slip model and its fit (the paper's Figs. 4, 6-7)."""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ompl_slip.models.dataset import SlipDataset
from ompl_slip.errors import ParameterError
from ompl_slip.models.slip_model import SlipModel

__all__ = ["fit_plot_conditions", "plot_slip_vs_slope", "plot_fit"]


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
