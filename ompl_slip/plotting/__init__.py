"""Plots (compute first, draw after). matplotlib is imported inside the functions only.

Every function takes ``ax=None`` (or ``fig=None``), draws, and returns its artists so that tests
and callers can inspect the plotted data. Nothing here calls ``show()``. One module per figure
family:

models
    Figures of the slip model and its fit (the paper's Figs. 4, 6-7).
maps
    Map figures: the terrain and its risk maps.
plans
    Figures of planned paths: plan views, velocity and risk along the paths, sweeps of cases.
runs
    Figures of many runs: OMPL benchmarks and campaigns.
robustness
    The nominal-vs-aware trade-off under declared input errors.
drive
    The adaptive drive's four-panel figure.
fleet
    Fleet figures: paths coloured by rover, the timeline of legs and waits, an animation.
"""

from __future__ import annotations

from ompl_slip.plotting.models import fit_plot_conditions, plot_slip_vs_slope, plot_fit
from ompl_slip.plotting.maps import plot_terrain, plot_risk_map
from ompl_slip.plotting.plans import plot_paths, plot_velocity, plot_risks, plot_sweep
from ompl_slip.plotting.runs import plot_benchmark, plot_campaign
from ompl_slip.plotting.robustness import plot_robustness_tradeoff
from ompl_slip.plotting.drive import plot_drive
from ompl_slip.plotting.fleet import plot_fleet, plot_fleet_timeline, animate_fleet

__all__ = [
    "animate_fleet",
    "fit_plot_conditions",
    "plot_benchmark",
    "plot_campaign",
    "plot_drive",
    "plot_fit",
    "plot_fleet",
    "plot_fleet_timeline",
    "plot_paths",
    "plot_risk_map",
    "plot_risks",
    "plot_robustness_tradeoff",
    "plot_slip_vs_slope",
    "plot_sweep",
    "plot_terrain",
    "plot_velocity",
]
