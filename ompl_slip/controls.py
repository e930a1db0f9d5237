"""Control conventions of a user's OMPL setup, and the check of a step a user's propagator made.

Pure Python and numpy, no OMPL: :mod:`ompl_slip.ompl.embedding` uses these inside a user's
planner, :mod:`ompl_slip.path_verification` on a finished path.

Conventions
-----------
A control space of someone else's setup speaks one of

- ``"wheels"``: ``(omega_l, omega_r)`` in rad/s, the rover's wheel-speed commands (this
  package's own control space);
- ``"unicycle"``: ``(v, omega)``, forward speed in m/s and yaw rate in rad/s (OMPL's demo
  ``RigidBodyPlanningWithControls``);
- a callable ``control -> (v, omega)`` for any other control space.

Each becomes the wheel speeds of Eq. 14 with the rover's wheel radius ``r`` and track ``d``,
``omega_l, omega_r = (v -+ omega d / 2) / r``. A control whose wheel speeds fall outside the
rover's limits ``[omega_min, omega_max]`` is refused with a one-line error: the rover cannot
drive it, so its risk means nothing. Bound the control space to what the rover can drive, or
describe the rover's real wheel limits with ``Rover(omega_min=..., omega_max=...)``.

A user's step
-------------
The checker bounds the risk over a step from what the commanded control can do in that time:
the rover stays within ``|v| duration`` of where it started (the step's cells) and its heading
turns from ``yaw`` to ``yaw + omega duration`` (the swept headings). A propagator that is not
an exact arc (explicit Euler, Runge-Kutta) still moves the rover no farther than that and
through those headings, so the bound covers it; :func:`check_step` refuses a step whose result
lies farther than the control can reach, or at another heading.
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Callable

import numpy as np

from ompl_slip.errors import ParameterError, PlanningError, unknown_name
from ompl_slip.rover import Rover, body_velocity, wheel_speeds, wrap_angle
from ompl_slip.tolerances import TOL

#: The named control conventions (a callable ``control -> (v, omega)`` is the third kind).
CONTROL_CONVENTIONS = ("wheels", "unicycle")
_VALID = CONTROL_CONVENTIONS + ("a callable control -> (v, omega)",)

WheelSpeeds = tuple[float, float]


def control_pair(out: Any) -> tuple[float, float]:
    """A user's control as two real numbers (not strings, bytes, booleans or complex);
    TypeError otherwise."""
    if isinstance(out, (str, bytes, bytearray)):
        raise TypeError("a control must be two real numbers")
    try:
        a, b = out
    except (TypeError, ValueError):
        raise TypeError("a control must be two real numbers") from None
    for q in (a, b):
        if isinstance(q, (bool, np.bool_, str, bytes, complex, np.complexfloating)) or not isinstance(q, (numbers.Real, np.number)):
            raise TypeError("a control must be two real numbers")
    return float(a), float(b)


def wheel_converter(control: str | Callable[[Any], Any], rover: Rover,
                    check_limits: bool = True) -> Callable[[Any], WheelSpeeds]:
    """The function ``ctrl -> (omega_l, omega_r)`` (rad/s) for a control convention.

    Parameters
    ----------
    control : {"wheels", "unicycle"} or callable
        The convention (module docstring); a callable maps a control to ``(v, omega)`` in
        m/s and rad/s.
    rover : Rover
        Its wheel radius and track convert ``(v, omega)``; its wheel limits bound the result.
    check_limits : bool
        False: return the wheel speeds whatever the limits (a caller that drops what the rover
        cannot drive checks them itself).

    Returns
    -------
    callable
        Takes anything indexable as ``ctrl[0], ctrl[1]`` (an OMPL control, a tuple, an array
        row; for a callable convention, whatever it accepts) and returns the wheel speeds as
        floats. Raises :class:`ParameterError` for a control the rover cannot drive (a wheel
        speed outside ``[omega_min, omega_max]`` by more than ``TOL.control_bounds``) or that
        is not finite.
    """
    if not isinstance(rover, Rover):
        raise ParameterError(f"rover must be an ompl_slip.Rover, got {type(rover).__name__}")
    r, d = rover.wheel_radius, rover.track
    lo, hi = rover.omega_min - TOL.control_bounds, rover.omega_max + TOL.control_bounds
    isfinite = math.isfinite

    def drivable(wl: float, wr: float, what: str, *args: float) -> WheelSpeeds:
        if (lo <= wl <= hi and lo <= wr <= hi) or (not check_limits and isfinite(wl) and isfinite(wr)):
            return wl, wr
        what = "control " + what.format(*args)
        if not (isfinite(wl) and isfinite(wr)):
            raise ParameterError(f"{what} is not finite")
        raise ParameterError(
            f"{what} needs wheel speeds ({wl:.4g}, {wr:.4g}) rad/s, outside the rover's limits "
            f"[{rover.omega_min:.4g}, {rover.omega_max:.4g}] rad/s (r = {r:g} m, d = {d:g} m): bound the "
            f"control space to what the rover can drive, or give its real limits with Rover(omega_min=, omega_max=)"
        )

    if callable(control):
        user = control

        def from_callable(ctrl: Any) -> WheelSpeeds:
            out = user(ctrl)
            try:
                v, w = control_pair(out)
            except TypeError:
                raise ParameterError(f"the control callable must return (v, omega) as two real numbers in m/s "
                                     f"and rad/s, got {out!r}") from None
            return drivable(*wheel_speeds(v, w, r, d), "(v = {:.4g} m/s, omega = {:.4g} rad/s) from the control callable", v, w)

        return from_callable
    if control == "unicycle":
        def from_unicycle(ctrl: Any) -> WheelSpeeds:
            v, w = float(ctrl[0]), float(ctrl[1])
            return drivable(*wheel_speeds(v, w, r, d), "(v = {:.4g} m/s, omega = {:.4g} rad/s)", v, w)

        return from_unicycle
    if control == "wheels":
        def from_wheels(ctrl: Any) -> WheelSpeeds:
            wl, wr = float(ctrl[0]), float(ctrl[1])
            return drivable(wl, wr, "(omega_l = {:.4g}, omega_r = {:.4g} rad/s)", wl, wr)

        return from_wheels
    raise unknown_name("control convention", control, _VALID)


def check_step(start: tuple[float, float, float], result: tuple[float, float, float], omega_l: float,
               omega_r: float, duration: float, rover: Rover, reach: float = 1.0) -> None:
    """Refuse a propagated step the control could not have made (module docstring).

    Parameters
    ----------
    start, result : (x, y, yaw)
        Poses before and after the step, m, m, rad.
    omega_l, omega_r : float, rad/s
        The step's wheel speeds.
    duration : float, s
    rover : Rover
    reach : float
        How far the motion model may move the rover per metre commanded: 1 for the ideal
        kinematics of Eq. 14, more for a slip-aware model that can outrun the wheels downhill
        (see :meth:`SlipRiskValidityChecker.max_step_length`).

    Raises
    ------
    PlanningError
        The result is not finite, lies farther from the start than ``reach |v| |duration|``
        (plus ``TOL.step_reach`` relative), or its heading differs from
        ``yaw + omega duration`` by more than ``TOL.step_heading``.
    """
    x0, y0, th0 = start
    x1, y1, th1 = result
    if not (math.isfinite(x1) and math.isfinite(y1) and math.isfinite(th1)):
        raise PlanningError(f"checker.wrap: your propagator returned a non-finite state ({x1!r}, {y1!r}, yaw {th1!r})")
    v, w = body_velocity(omega_l, omega_r, rover.wheel_radius, rover.track)
    moved = math.hypot(x1 - x0, y1 - y0)
    can = reach * abs(v * duration)
    if moved > can * (1.0 + TOL.step_reach) + TOL.zero:
        raise PlanningError(
            f"checker.wrap: your propagator moved the rover {moved:.6g} m in {duration:g} s, farther than the "
            f"control can take it ({can:.6g} m at v = {v:.4g} m/s): the risk bound covers only what the "
            f"control can reach, so this step is refused"
        )
    off = abs(wrap_angle(th1 - th0 - w * duration))
    if off > TOL.step_heading:
        raise PlanningError(
            f"checker.wrap: your propagator turned the rover to yaw {th1:.6g} rad, {off:.3g} rad away from "
            f"yaw + omega duration = {th0 + w * duration:.6g} rad: the risk bound covers only the headings "
            f"the control sweeps, so this step is refused"
        )
