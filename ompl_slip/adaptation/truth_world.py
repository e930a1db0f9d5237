"""A truth world to drive in: the terrain, a true slip model the planner does not know, noise.

The paper's model is fitted before the mission (Table 2, from a simulator); the soil a rover meets
differs. A :class:`TruthWorld` holds the soil the planner does not know (a :class:`SlipModel` of
the paper's form with other hyperparameters, e.g. :func:`looser` for 30-50 % more slip at the same
inputs, or one fitted to data with ``ompl-slip fit``), the model error of Eqs. 11-13 as noise on
the true slip, and measurement noise on what the rover observes. It drives a control for one
propagation step with slip-aware motion (:mod:`ompl_slip.motion.rover`: the true slip held over the
step tilts and scales the body velocity; the slope is the *source* surface's under the rover) and
reports :class:`Telemetry` at the control rate: the inputs as the rover knows them (the slope and
heading of the ground it stands on, from its attitude: the source plane under it, not the map's
raster cell, whose plane can differ on real ground; the commanded wheel speed; its mass) and the
slip it measures (wheel odometry against a visual-odometry ground speed: the true slip plus noise).

Faults can be scheduled (``faults``): ``"stuck"`` (a wheel reports slip ratio 1.0 and no slip
angle), ``"nan"`` (telemetry drop-out). Reproducible by ``seed``. Pure numpy; no OMPL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple, Sequence

import numpy as np

from ompl_slip.terrain import raster
from ompl_slip.errors import ParameterError
from ompl_slip.models.risk import RiskModel
from ompl_slip.motion.rover import Rover, arc_displacement, body_velocity, slip_body_velocity, wrap_angle
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.tolerances import TOL
from ompl_slip.motion.trajectory import ground_breaks
from ompl_slip.validation import check_nonnegative, check_positive, check_seed

__all__ = ["FAULTS", "Telemetry", "TruthWorld", "looser"]

#: Scheduled telemetry faults (``TruthWorld.faults``: (t_start, t_end, kind)).
FAULTS = ("stuck", "nan")


def looser(model: SlipModel, factor: float = 1.4) -> SlipModel:
    """The same model with ``factor`` times the slip amplitudes a1, b1: a looser soil with
    (factor - 1) more slip at the same inputs (default 40 %, inside the issue's 30-50 %)."""
    f = check_positive("factor", factor)
    return replace(model, a=(model.a[0] * f,) + tuple(model.a[1:]), b=(model.b[0] * f,) + tuple(model.b[1:]))


class Telemetry(NamedTuple):
    """What the rover reports after one step (and, for evaluation only, the truth)."""

    t: float              #: s, at the step's start
    x: float              #: m, pose at the step's start
    y: float
    yaw: float            #: rad
    slope: float          #: rad, signed slope along travel (Table 1), as the rover measures it (attitude)
    heading: float        #: rad, relative to the fall line, [0, pi/2]
    omega: float          #: rad/s, commanded wheel speed |omega_l + omega_r| / 2
    mass: float           #: kg
    slip_ratio: float     #: measured
    slip_angle: float     #: rad, measured
    true_slip_ratio: float   #: the true soil's slip (with its model error), not known to the rover
    true_slip_angle: float
    true_rho_s: float     #: the true soil's risk rho(R_s), rho(R_beta) at the step's start (Eq. 13)
    true_rho_beta: float
    fault: str = ""       #: a scheduled fault in force ("" none)


@dataclass(frozen=True)
class TruthWorld:
    """The world a rover drives in (module docstring).

    Parameters
    ----------
    terrain : Terrain
    model : SlipModel
        The true soil.
    rover : Rover
    risk : RiskModel
        Thresholds and alpha of the true risk that is reported (not used to drive).
    model_error : (float, float)
        Standard deviations of the true slip ratio (1) and slip angle (rad) around the true
        model: Eq. 13's sigma times the thresholds (0.1 x 0.1 with Table 3).
    measurement_noise : (float, float)
        Standard deviations of the measured slip ratio and slip angle (rad).
    seed : int
    faults : sequence of (t_start, t_end, kind)
        Telemetry faults in time windows (s): kind in :data:`FAULTS`.
    """

    terrain: Terrain
    model: SlipModel
    rover: Rover = field(default_factory=Rover)
    risk: RiskModel = field(default_factory=RiskModel)
    model_error: tuple[float, float] = (0.01, 0.01)
    measurement_noise: tuple[float, float] = (0.01, 0.01)
    seed: int = 0
    faults: Sequence[tuple[float, float, str]] = ()

    def __post_init__(self) -> None:
        for name, value in (("model_error", self.model_error), ("measurement_noise", self.measurement_noise)):
            if len(tuple(value)) != 2:
                raise ParameterError(f"{name} must be (slip ratio sd, slip angle sd), got {value!r}")
            object.__setattr__(self, name, tuple(check_nonnegative(f"{name}", v) for v in value))
        object.__setattr__(self, "seed", check_seed("seed", self.seed))
        faults = []
        for item in self.faults:
            t0, t1, kind = item
            if kind not in FAULTS or not (math.isfinite(t0) and math.isfinite(t1) and t0 <= t1):
                raise ParameterError(f"faults: ({t0!r}, {t1!r}, {kind!r}) is not (t_start <= t_end, one of {FAULTS})")
            faults.append((float(t0), float(t1), kind))
        object.__setattr__(self, "faults", tuple(faults))
        object.__setattr__(self, "_rng", np.random.default_rng(self.seed))

    def _fault(self, t: float) -> str:
        for t0, t1, kind in self.faults:
            if t0 <= t < t1:
                return kind
        return ""

    def step(self, pose: Sequence[float], control: Sequence[float], duration: float, t: float) -> tuple[tuple[float, float, float], Telemetry]:
        """Drive wheel speeds ``control`` (rad/s) for ``duration`` s from ``pose`` at time ``t``:
        the new pose and the step's telemetry. Off the ground or the true model's domain, or where
        a wall or a step is on the step's arc (the source ground is not continuous along it,
        :func:`ompl_slip.motion.trajectory.ground_breaks`), the rover does not move (reported with NaN
        slips and infinite risks)."""
        x, y, yaw = (float(v) for v in pose)
        wl, wr = (float(v) for v in control)
        rover = self.rover
        v, w = body_velocity(wl, wr, rover.wheel_radius, rover.track)
        omega = abs(v) / rover.wheel_radius
        travel = yaw if v >= 0.0 else yaw + math.pi
        # the ground under the rover: the source surface's plane, which the rover also measures
        # (its attitude from the IMU: pitch and roll give the slope and heading it drives on)
        gm, az = self.terrain.source_slope(np.array([x]), np.array([y]))
        g_true, psi_true = raster.slope_and_heading(gm, az, np.array([travel]))
        g_true, psi_true = float(g_true[0]), float(psi_true[0])
        slope, heading = g_true, psi_true
        rng = self._rng
        e = rng.standard_normal(4)
        if not (math.isfinite(g_true) and self.model.in_domain(g_true)):
            nan = math.nan
            return (x, y, yaw), Telemetry(t, x, y, yaw, float(slope), float(heading), omega, rover.mass, nan, nan,
                                          nan, nan, math.inf, math.inf, "off the true model's domain")
        s0, b0 = self.model.slip(g_true, psi_true, omega, rover.mass)
        rho_s, rho_b = self.risk.risks(float(s0), float(b0))
        s_true = float(s0) + self.model_error[0] * e[0]
        b_true = float(b0) + self.model_error[1] * e[1]
        side = math.sin(yaw - float(az[0]))
        lateral = 1.0 if side > TOL.zero else (-1.0 if side < -TOL.zero else 0.0)
        vx, vy = slip_body_velocity(v, min(s_true, 1.0), b_true, lateral)
        dx, dy = arc_displacement(np.array([yaw]), vx, vy, w, np.array([duration]))
        new = (x + float(dx[0]), y + float(dy[0]), float(wrap_angle(yaw + w * duration)))
        # a wall or a step on the way (the ground not continuous along the arc): the rover stops
        if ground_breaks(self.terrain, np.array([x, new[0]]), np.array([y, new[1]]), np.array([yaw, new[2]]),
                         self.model.max_slope).any():
            nan = math.nan
            return (x, y, yaw), Telemetry(t, x, y, yaw, float(slope), float(heading), omega, rover.mass, nan, nan,
                                          nan, nan, math.inf, math.inf, "a wall or a step (the ground is not continuous)")
        s_obs = s_true + self.measurement_noise[0] * e[2]
        b_obs = b_true + self.measurement_noise[1] * e[3]
        fault = self._fault(t)
        if fault == "stuck":
            s_obs, b_obs = 1.0, 0.0
        elif fault == "nan":
            s_obs = b_obs = math.nan
        return new, Telemetry(t, x, y, yaw, float(slope), float(heading), omega, rover.mass, s_obs, b_obs,
                              s_true, b_true, float(rho_s), float(rho_b), fault)

    def reset(self) -> "TruthWorld":
        """The same world with its noise generator back at ``seed``."""
        return replace(self)

    def as_dict(self) -> dict[str, Any]:
        return {"model": self.model.to_dict(), "model_error": list(self.model_error),
                "measurement_noise": list(self.measurement_noise), "seed": self.seed,
                "faults": [list(f) for f in self.faults]}
