"""Control conventions of a user's OMPL setup, and the check of a step a user's propagator made.

Pure Python and numpy, no OMPL: :mod:`ompl_slip.ompl.checker.embedding` uses these inside a user's
planner, :mod:`ompl_slip.motion.path_verification` on a finished path.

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
the rover stays within ``|v| duration`` of where it started (the step's cells), its heading
turns from ``yaw`` to ``yaw + omega duration`` (the swept headings), and it ends near the
control's arc. A propagator that is not an exact arc (explicit Euler, Runge-Kutta) still does,
so the bound covers it; :func:`ompl_slip.safety.step_check.kernels.wrap_check` (the definition, run
by ``checker.wrap``) refuses any other result.
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Callable

import numpy as np

from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.motion.rover import Rover, wheel_speeds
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
