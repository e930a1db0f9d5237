"""Statistics of one re-simulated path: the numbers of the paper's Section 4.3 (Figs. 11-12).

Definitions (:func:`trajectory_metrics`), on the trajectory re-simulated every ``dt`` seconds
(:meth:`PlanResult.trajectory`):

- **on the ramp**: samples where the slope under the rover exceeds ``RAMP_SLOPE`` = 1 deg,
  ``|gamma| > 1 deg`` (slope15's ramp is 15 deg, the rest exactly level);
- **top speed on the ramp**: the largest commanded linear velocity v there;
- **mean speed on the ramp**, **mean psi on the ramp**: time-weighted means there (each sample
  weighs the time to the next one); psi is the heading from the fall line, 0 (straight up or
  down) .. 90 deg (along the contour);
- **max rho(R_s), max rho(R_beta)**: over the whole path;
- **rho on flat ground**: the median of rho(R_s) (and of rho(R_beta)) over level samples,
  ``|gamma| <= TOL.flat_slope``. On level ground s = a5 and beta = b5 whatever the speed, so this
  is ``|a5| / s_th + sigma_s phi(Phi^-1(alpha)) / (1 - alpha)``: the CVaR bias of Eq. 13.

Pure numpy; no OMPL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.tolerances import TOL
from ompl_slip.motion.trajectory import RAMP_SLOPE as _RAMP_SLOPE
from ompl_slip.motion.trajectory import Trajectory

__all__ = ["RAMP_SLOPE", "RunMetrics", "ramp_band", "trajectory_metrics"]

#: A sample is "on the ramp" when the slope under it exceeds this (rad): 1 deg.
RAMP_SLOPE = _RAMP_SLOPE


@dataclass(frozen=True)
class RunMetrics:
    """Statistics of one re-simulated path (module docstring for the definitions).

    Attributes
    ----------
    duration : float, s
        Travel time of the path.
    ramp_time : float, s
        Time spent on the ramp (``|gamma| > ramp_slope``).
    ramp_top_speed : float, m/s
        Largest commanded linear velocity on the ramp (NaN if the path never touches it).
    ramp_mean_speed : float, m/s
        Time-weighted mean commanded velocity on the ramp.
    ramp_mean_psi : float, rad
        Time-weighted mean heading from the fall line on the ramp.
    max_rho_s, max_rho_beta : float
        Over the whole path.
    flat_rho_s, flat_rho_beta : float
        Median risks on level ground (NaN if no level sample).
    top_speed : float, m/s
        Largest commanded velocity anywhere.
    """

    duration: float
    ramp_time: float
    ramp_top_speed: float
    ramp_mean_speed: float
    ramp_mean_psi: float
    max_rho_s: float
    max_rho_beta: float
    flat_rho_s: float
    flat_rho_beta: float
    top_speed: float


def _weighted_mean(values: np.ndarray, weights: np.ndarray) -> float:
    total = float(weights.sum())
    return float(np.sum(values * weights) / total) if total > 0.0 else math.nan


def trajectory_metrics(traj: Trajectory, ramp_slope: float = RAMP_SLOPE) -> RunMetrics:
    """Section 4.3 statistics of one trajectory.

    Parameters
    ----------
    traj : Trajectory
        A re-simulated plan (:meth:`PlanResult.trajectory`).
    ramp_slope : float, rad
        Samples with ``|gamma|`` above this are on the ramp.

    Returns
    -------
    RunMetrics
        Each sample weighs the time to the next sample (the last one nothing), so the means are
        time averages even where samples are unevenly spaced or repeated at segment boundaries.
    """
    t = np.asarray(traj.t, dtype=float)
    if t.size == 0:
        raise ParameterError("trajectory has no samples")
    weights = np.append(np.diff(t), 0.0)
    gamma = np.abs(np.asarray(traj.gamma, dtype=float))
    finite = np.isfinite(gamma)
    ramp = finite & (gamma > ramp_slope)
    flat = finite & (gamma <= TOL.flat_slope)
    v = np.asarray(traj.v, dtype=float)
    psi = np.asarray(traj.psi, dtype=float)
    rho_s = np.asarray(traj.rho_s, dtype=float)
    rho_b = np.asarray(traj.rho_beta, dtype=float)
    return RunMetrics(
        duration=float(t[-1] - t[0]),
        ramp_time=float(weights[ramp].sum()),
        ramp_top_speed=float(v[ramp].max()) if ramp.any() else math.nan,
        ramp_mean_speed=_weighted_mean(v[ramp], weights[ramp]),
        ramp_mean_psi=_weighted_mean(psi[ramp], weights[ramp]),
        max_rho_s=float(rho_s.max()),
        max_rho_beta=float(rho_b.max()),
        flat_rho_s=float(np.median(rho_s[flat])) if flat.any() else math.nan,
        flat_rho_beta=float(np.median(rho_b[flat])) if flat.any() else math.nan,
        top_speed=float(v.max()),
    )


def ramp_band(terrain: Terrain, ramp_slope: float = RAMP_SLOPE) -> tuple[float, float] | None:
    """The band of y (m) spanned by the cells steeper than ``ramp_slope``, or None.

    For slope15 this is the ramp, (6, 14) m; meant for marking a ramp that runs across the
    terrain in x (on other terrains the band may mean little).
    """
    rows = np.nonzero(np.any(np.nan_to_num(terrain.slope_magnitude, nan=0.0) > ramp_slope, axis=1))[0]
    if rows.size == 0:
        return None
    _, ymin, _, _ = terrain.bounds
    h = terrain.cell_size
    return (ymin + float(rows.min()) * h, ymin + float(rows.max() + 1) * h)
