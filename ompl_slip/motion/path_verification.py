"""Verify any path, from any OMPL setup, by the package's independent re-simulation (no OMPL).

:meth:`PlanResult.verify` checks the package's own plans; these functions check yours, from
plain arrays (:mod:`ompl_slip.ompl.checker.embedding` turns an ``oc.PathControl`` or
``og.PathGeometric`` into them):

- :func:`verify_path`: a control path, ``states`` + ``controls`` + ``durations`` in one of the
  control conventions of :mod:`ompl_slip.motion.controls`. The controls are converted to wheel speeds
  and integrated again from the first state with the rover's exact arcs (or the slip-aware
  motion), and every sample, including the first instant of each control, must be on the
  terrain, inside the slip model's domain and below 1 in both risks. This judges the motion
  the controls really produce; ``max_state_error`` says how far your propagator's states lie
  from it (an explicit Euler propagator drifts a little).
- :func:`verify_geometric_path`: a geometric path has no controls, so it is safe only if it is
  driven at the speed it was checked at (the checker's ``nominal_speed``). Its states are
  sampled densely (straight lines in x, y and the shorter way round in yaw, as OMPL's SE2
  interpolates) and each sample is checked at that speed, travelling along its heading
  (``direction="both"``: the worse of forward and backward, for Reeds-Shepp paths).

Both return a :class:`~ompl_slip.motion.trajectory.Verification`: passed, the largest risks, the
fraction of failing samples, the segments that fail and the first place it fails.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Callable

import numpy as np

from ompl_slip.motion.controls import wheel_converter
from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.planning.plan_result import DEFAULT_DT
from ompl_slip.models.risk import RiskModel
from ompl_slip.motion.rover import Rover, wrap_angle
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.motion.trajectory import Verification, evaluate, judge, simulate
from ompl_slip.validation import check_positive

DIRECTIONS = ("forward", "both")
#: Default largest heading change between two samples of a geometric path (rad): 0.01 rad
#: moves cos and sin of the heading, and so each risk's heading factor, by at most 1 %.
DEFAULT_HEADING_STEP = 0.01


def _models(terrain, rover, slip_model, risk) -> tuple[Rover, SlipModel, RiskModel]:
    if not isinstance(terrain, Terrain):
        raise ParameterError(f"terrain must be an ompl_slip.Terrain, got {type(terrain).__name__}")
    out = (rover if rover is not None else Rover(), slip_model if slip_model is not None else SlipModel(),
           risk if risk is not None else RiskModel())
    for name, obj, cls in zip(("rover", "slip_model", "risk"), out, (Rover, SlipModel, RiskModel)):
        if not isinstance(obj, cls):
            raise ParameterError(f"{name} must be an ompl_slip.{cls.__name__}, got {type(obj).__name__}")
    return out


def _states(states: Any) -> np.ndarray:
    try:
        a = np.asarray(states, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("states must be an (n, 3) array of (x, y, yaw) in m, m, rad") from None
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] == 0:
        raise ParameterError(f"states must be an (n, 3) array of (x, y, yaw) with n >= 1, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ParameterError(f"states must be finite; row {int(np.argmin(np.isfinite(a).all(axis=1)))} is not")
    return a


UNREACHABLE = ("fail", "error")


def wheel_controls(controls: Any, control: str | Callable[[Any], Any], rover: Rover) -> np.ndarray:
    """Controls in a convention (:mod:`ompl_slip.motion.controls`) as a (k, 2) array of wheel speeds, rad/s.

    Raises :class:`ParameterError` naming the first control the rover cannot drive.
    """
    to_wheels = wheel_converter(control, rover)
    rows = list(controls)
    out = np.empty((len(rows), 2))
    for i, row in enumerate(rows):
        try:
            out[i] = to_wheels(row)
        except ParameterError as exc:
            raise ParameterError(f"controls[{i}]: {exc}") from None
    return out


def verify_path(terrain: Terrain, states: Any, controls: Any, durations: Any, *,
                control: str | Callable[[Any], Any] = "wheels", rover: Rover | None = None,
                slip_model: SlipModel | None = None, risk: RiskModel | None = None, motion: str = "ideal",
                step_size: float | None = None, goal: tuple[float, float] | None = None,
                dt: float = DEFAULT_DT, unreachable: str = "fail") -> Verification:
    """Re-simulate a control path independently and check it (module docstring).

    Parameters
    ----------
    terrain : Terrain
    states : (n, 3) array_like
        The path's states ``(x, y, yaw)``, m, m, rad; the re-simulation starts at ``states[0]``.
    controls : sequence of n - 1 controls
        In the convention ``control``.
    durations : (n - 1,) array_like, s
    control : {"wheels", "unicycle"} or callable
        See :mod:`ompl_slip.motion.controls`.
    rover, slip_model, risk
        Defaults: the paper's rover (50 kg), Table 2, Table 3 with alpha = 0.7.
    motion : {"ideal", "slip"}
        Motion model of the re-simulation; ``"slip"`` needs ``step_size`` (s), the step the
        slip is held over.
    goal : (x, y), m, optional
        For ``goal_distance`` (NaN without).
    dt : float, s
        Largest spacing between samples.
    unreachable : {"fail", "error"}
        A control the rover cannot drive: a failed verification whose ``reason`` names it
        (``"fail"``), or a ParameterError (``"error"``).

    Returns
    -------
    Verification
    """
    if unreachable not in UNREACHABLE:
        raise unknown_name("unreachable", unreachable, UNREACHABLE)
    rover, slip_model, risk = _models(terrain, rover, slip_model, risk)
    states = _states(states)
    try:
        wheels = wheel_controls(controls, control, rover)
    except ParameterError as exc:
        if unreachable == "error" or "outside the rover's limits" not in str(exc):
            raise
        return Verification(passed=False, max_rho_s=math.inf, max_rho_beta=math.inf, min_margin=-math.inf,
                            off_domain_samples=0, max_state_error=math.nan, goal_distance=math.nan, dt=float(dt),
                            samples=0, unsafe_fraction=1.0, surface=terrain.ground.describe(), reason=str(exc))
    try:
        durations = np.asarray(durations, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError("durations must be an array of seconds") from None
    if len(wheels) != len(durations) or len(states) != len(durations) + 1:
        raise ParameterError(f"a path of n states has n - 1 controls and durations; got {len(states)} states, "
                             f"{len(wheels)} controls, {len(durations)} durations")
    if not (np.isfinite(durations).all() and (durations >= 0.0).all()):
        raise ParameterError("durations must be finite and >= 0 s")
    if len(wheels) == 0:  # a path of one state: the rover stands there
        wheels, durations = np.zeros((1, 2)), np.zeros(1)
    samples, ends = simulate(states[0], wheels, durations, rover, dt=dt, motion=motion, terrain=terrain,
                             slip_model=slip_model, step_size=step_size)
    traj = evaluate(terrain, rover, slip_model, risk, samples, wheels)
    return judge(traj, ends, states, goal, dt, terrain.ground.describe())


def verify_geometric_path(terrain: Terrain, states: Any, *, speed: float, rover: Rover | None = None,
                          slip_model: SlipModel | None = None, risk: RiskModel | None = None,
                          direction: str = "forward", spacing: float | None = None,
                          heading_step: float = DEFAULT_HEADING_STEP,
                          goal: tuple[float, float] | None = None) -> Verification:
    """Check a geometric path driven at ``speed`` (module docstring).

    Parameters
    ----------
    terrain : Terrain
    states : (n, 3) array_like
        ``(x, y, yaw)`` along the path, m, m, rad. Consecutive states are joined by straight
        lines in x, y and the shorter turn in yaw; pass a Dubins or Reeds-Shepp path densely
        interpolated (the OMPL adapter does) so that these pieces follow its arcs.
    speed : float, m/s
        The speed the path is driven at: the checker's ``nominal_speed``.
    rover, slip_model, risk
        As :func:`verify_path`.
    direction : {"forward", "both"}
        Direction of travel along each heading; ``"both"`` takes the worse of the two.
    spacing : float, m, optional
        Largest distance between samples. Default: half a terrain cell.
    heading_step : float, rad
        Largest heading change between samples (a turn on the spot is sampled too).
    goal : (x, y), m, optional

    Returns
    -------
    Verification
        ``dt`` is the sample spacing in time at ``speed``; ``max_state_error`` is 0 (nothing is
        re-integrated).
    """
    rover, slip_model, risk = _models(terrain, rover, slip_model, risk)
    states = _states(states)
    speed = check_positive("speed", speed, "m/s")
    if direction not in DIRECTIONS:
        raise unknown_name("direction", direction, DIRECTIONS)
    spacing = 0.5 * terrain.cell_size if spacing is None else check_positive("spacing", spacing, "m")
    heading_step = check_positive("heading_step", heading_step, "rad")
    d_xy = np.hypot(np.diff(states[:, 0]), np.diff(states[:, 1]))
    d_yaw = wrap_angle(np.diff(states[:, 2]))
    pieces = np.maximum(1, np.maximum(np.ceil(d_xy / spacing), np.ceil(np.abs(d_yaw) / heading_step))).astype(int)
    seg = np.repeat(np.arange(len(d_xy)), pieces)
    frac = np.concatenate([np.arange(k) / k for k in pieces]) if len(pieces) else np.zeros(0)
    x = np.append(states[seg, 0] + frac * np.diff(states[:, 0])[seg], states[-1, 0])
    y = np.append(states[seg, 1] + frac * np.diff(states[:, 1])[seg], states[-1, 1])
    yaw = np.append(wrap_angle(states[seg, 2] + frac * d_yaw[seg]), states[-1, 2])
    seg = np.append(seg, max(len(d_xy) - 1, 0))
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    samples = {"t": arc / speed, "x": x, "y": y, "yaw": yaw, "segment": seg,
               "vx": np.full(x.shape, speed), "vy": np.zeros(x.shape)}
    omega = speed / rover.wheel_radius
    k = max(len(d_xy), 1)
    traj = evaluate(terrain, rover, slip_model, risk, samples, np.full((k, 2), omega))
    if direction == "both":
        back = evaluate(terrain, rover, slip_model, risk, samples, np.full((k, 2), -omega))
        traj = replace(traj, rho_s=np.maximum(traj.rho_s, back.rho_s), rho_beta=np.maximum(traj.rho_beta, back.rho_beta))
    ends = states[1:] if len(states) > 1 else states
    return judge(traj, ends, states, goal, spacing / speed, terrain.ground.describe())

