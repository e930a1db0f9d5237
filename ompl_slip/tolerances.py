"""Named numerical tolerances, shared by the code and the tests (like trimesh's ToleranceMesh).

Add a field here rather than writing a bare number in code or tests; say what it bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Tolerances used across ompl_slip.

    Attributes
    ----------
    zero : float
        Absolute tolerance for values that are zero up to floating-point rounding.
    terrain_slope : float, rad
        Agreement of a terrain cell's slope (and uphill azimuth) with the slope of the mesh face
        under it: 0.05 deg, the accuracy the terrain issue asks of a piecewise-planar mesh.
    terrain_height : float, m
        Agreement of ``Terrain.height`` with a planar mesh face or heightmap plane under the point.
    terrain_grid_snap : float, cells
        Slack when dividing a mesh's extent by the resolution, so that 20 m / 0.1 m gives 200 cells
        and not 201 because of rounding (float32 files such as STL and GLB included); the raster may
        leave this fraction of a cell of the mesh's far edges uncovered.
    degenerate_face_area : float
        A face whose area is below this fraction of the squared extent of its mesh is degenerate
        (zero area: repeated or collinear vertices) and is dropped.
    min_up_facing_fraction : float
        A mesh whose faces, weighted by area, face up (or down) less than this fraction on average
        (mean of abs(n_z)) is taken for a vertical one: the up axis is probably wrong.
    heading_slack : float, rad
        Slack the slip model allows outside the heading domain [0, pi/2], so that a heading that
        lands 1 ulp outside through arithmetic (pi/2 computed, atan2) is accepted. Far below any
        physical effect (cos and sin change by ~1e-9).
    fit_ftol : float
        SLSQP's ``ftol`` in the slip-model fit, on the objective SSE / SST (sum of squared
        residuals over the total sum of squares of the output, ~1 - R^2): the fit stops when an
        iteration changes that ratio by less than this. 1e-12 pins noise-free parameters to
        ~1e-6 relative and costs a few milliseconds per start on the 840-case grid.
    fit_tan_margin : float
        Relative margin keeping the fitted |a2|, |b2| below (pi/2) / max|slope|: the bound is
        (pi/2)(1 - margin) / max(max_slope, data slopes), so tan stays finite (< ~640) on the
        whole domain and the fitted SlipModel validates.
    fit_recovery_se : float
        How many asymptotic standard errors a fitted hyperparameter may be from the generating
        one when fitting noisy synthetic data. The standard error of parameter i is
        sigma * sqrt(((J^T J)^-1)_ii), J the (n, 5) Jacobian of the model at the true parameters;
        on the 840-case Table 1 grid with sigma = 0.01 it ranges from 3.6e-4 (a5) to 0.07 (b2),
        1-6 % of each value, and 30 seeded fits showed empirical spreads within 10 % of it.
        5 standard errors: a false alarm per parameter has probability ~6e-7.
    fit_noise_free_rel : float
        Relative error allowed on each hyperparameter fitted to noise-free data: SLSQP stopped
        by ``fit_ftol`` lands ~1e-7 relative from the truth; 1e-5 leaves two decades of slack.
    fit_rmse_rel : float
        Relative agreement of a fit's RMSE with the noise sigma it was generated with. With n = 840
        and 5 parameters, RMSE / sigma = sqrt(chi2_835 / 840), mean 0.997, standard deviation
        1 / sqrt(2n) = 2.4 %: 10 % is four standard deviations.
    straight_arc : float, rad
        Below this heading change over one step an arc is integrated by its expansion about
        the straight line instead of ``v / yaw_rate * (sin - sin)``. The expansion's error
        grows like dtheta^2 and the exact formula's cancellation error like eps / dtheta;
        both are ~1e-10 of the step length at 1e-5.
    risk_map_speed : float, m/s
        A risk map's top safe speed is at most this below the exact supremum (never above): its
        heading bisection stops when the certified bracket of the speed is this narrow. 1e-9 m/s
        is far below anything a rover can command and costs ~35 bisection steps.
    risk_map_heading : float, rad
        A risk map's best heading on the descending branch keeps at least this from the contour
        direction (delta = pi/2 from uphill belongs to the climbing branch by Table 1's
        convention), so that the reported heading is evaluated on the branch it was chosen on.
    control_bounds : float, rad/s
        Slack on the rover's wheel-speed limits when a user's control (unicycle ``(v, omega)`` or
        a callable's) is converted to wheel speeds: ``(v -+ omega d / 2) / r`` of a control on
        the limit lands a few ulp outside it. 1e-9 rad/s moves a wheel rim ~1e-10 m/s.
    step_reach : float
        Relative slack on the distance a user's propagation step may move the rover,
        ``|v| duration`` (explicit Euler moves exactly that far; rounding adds ~1e-16 relative).
    step_heading : float, rad
        Largest difference between a user's propagated heading and ``yaw + omega duration``
        (both wrapped): the step check covers only the headings the control sweeps.
    ground_weld : float, m
        Vertices of a mesh's faces closer than this are one vertex when the ground's continuity
        is judged (:mod:`ompl_slip.ground`, "Continuity"): the edges of an unwelded mesh, or of
        one written with rounding, are shared edges. So a step lower than 1 um is continuous
        ground, and a path that passes within 1 um of a wall or a step touches it.
    """

    zero: float = 1e-12
    terrain_slope: float = math.radians(0.05)
    terrain_height: float = 1e-9
    terrain_grid_snap: float = 1e-4
    degenerate_face_area: float = 1e-14
    min_up_facing_fraction: float = 0.1
    heading_slack: float = 1e-9
    fit_ftol: float = 1e-12
    fit_tan_margin: float = 1e-3
    fit_recovery_se: float = 5.0
    fit_noise_free_rel: float = 1e-5
    fit_rmse_rel: float = 0.1
    straight_arc: float = 1e-5
    flat_slope: float = 1e-6
    risk_map_speed: float = 1e-9
    risk_map_heading: float = 1e-9
    control_bounds: float = 1e-9
    step_reach: float = 1e-9
    step_heading: float = 1e-9
    ground_weld: float = 1e-6


TOL = Tolerances()
