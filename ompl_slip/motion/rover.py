"""The differential-drive rover of the paper (Section 4.1, Eq. 14) and its kinematics.

Pure functions on floats and numpy arrays, plus the thin :class:`Rover` parameter class.
Nothing here imports OMPL.

Conventions
-----------
- Pose ``(x, y, yaw)``: metres, metres, radians; yaw is wrapped to [-pi, pi) like OMPL's SO2.
- Wheel angular speed commands ``(omega_l, omega_r)`` in rad/s.
- Body-frame forward speed ``v = r (omega_l + omega_r) / 2`` and yaw rate
  ``yaw_rate = r (omega_r - omega_l) / d`` (Eq. 14).
- The wheel angular speed that enters the slip model is ``|v| / r``; the direction of travel
  is ``yaw`` when ``v >= 0`` and ``yaw + pi`` when driving backwards.

Slip-aware motion (beyond the paper)
------------------------------------
Over one propagation step the slip ratio ``s`` and slip angle ``beta`` are held at their
values at the start of the step. The body moves forward at ``v (1 - s)`` (Eq. 1) and sideways
at ``|v (1 - s) tan(beta)|`` toward the downhill side of the direction of travel (Eq. 2);
the yaw rate is the commanded one. Both velocities are integrated exactly over the arc.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.tolerances import TOL
from ompl_slip.validation import check_finite, check_positive

TWO_PI = 2.0 * math.pi


def wrap_angle(a):
    """Wrap an angle to [-pi, pi), exactly as OMPL's SO2StateSpace.enforceBounds does.

    Parameters
    ----------
    a : float or array, rad

    Returns
    -------
    float or array, rad
    """
    if isinstance(a, float | int):
        v = math.fmod(a, TWO_PI)
        if v < -math.pi:
            v += TWO_PI
        elif v >= math.pi:
            v -= TWO_PI
        return v
    a = np.asarray(a, dtype=float)
    v = np.fmod(a, TWO_PI)
    v = np.where(v < -math.pi, v + TWO_PI, v)
    return np.where(v >= math.pi, v - TWO_PI, v)


def body_velocity(omega_l, omega_r, wheel_radius: float, track: float):
    """Forward speed and yaw rate of a differential-drive rover (Eq. 14).

    Parameters
    ----------
    omega_l, omega_r : float or array, rad/s
        Left and right wheel angular speed commands.
    wheel_radius : float, m
    track : float, m
        Distance between the wheels, ``d`` in the paper.

    Returns
    -------
    v : float or array, m/s
    yaw_rate : float or array, rad/s
    """
    return 0.5 * wheel_radius * (omega_l + omega_r), wheel_radius * (omega_r - omega_l) / track


def wheel_speeds(v, yaw_rate, wheel_radius: float, track: float):
    """Wheel speeds that drive a forward speed and yaw rate: the inverse of :func:`body_velocity`.

    Parameters
    ----------
    v : float or array, m/s
    yaw_rate : float or array, rad/s
    wheel_radius : float, m
    track : float, m

    Returns
    -------
    omega_l, omega_r : float or array, rad/s
        ``(v -+ yaw_rate d / 2) / r``.
    """
    half = 0.5 * track * yaw_rate
    return (v - half) / wheel_radius, (v + half) / wheel_radius


def arc_displacement(yaw0, vx, vy, yaw_rate, t):
    """Exact world-frame displacement of a body moving at constant body velocity on an arc.

    The body has velocity ``(vx, vy)`` in its own frame (forward, left) and turns at the
    constant ``yaw_rate``; its heading is ``yaw0 + yaw_rate * t``.

    Parameters
    ----------
    yaw0 : float or array, rad
    vx, vy : float or array, m/s
    yaw_rate : float or array, rad/s
    t : float or array, s

    Returns
    -------
    dx, dy : float or array, m
    """
    if isinstance(yaw0, float) and isinstance(yaw_rate, float) and isinstance(t, float):
        c0, s0 = math.cos(yaw0), math.sin(yaw0)
        dth = yaw_rate * t
        if abs(dth) < TOL.straight_arc:
            # second-order Taylor expansion of the arc: exact to ~dth^2 / 6 relative
            c = c0 - 0.5 * dth * s0
            s = s0 + 0.5 * dth * c0
            return (vx * c - vy * s) * t, (vx * s + vy * c) * t
        c1, s1 = math.cos(yaw0 + dth), math.sin(yaw0 + dth)
        k = 1.0 / yaw_rate
        return (vx * (s1 - s0) + vy * (c1 - c0)) * k, (vx * (c0 - c1) + vy * (s1 - s0)) * k
    yaw0, vx, vy, yaw_rate, t = np.broadcast_arrays(*(np.asarray(q, dtype=float) for q in (yaw0, vx, vy, yaw_rate, t)))
    c0, s0 = np.cos(yaw0), np.sin(yaw0)
    dth = yaw_rate * t
    straight = np.abs(dth) < TOL.straight_arc
    safe_rate = np.where(straight, 1.0, yaw_rate)
    c1, s1 = np.cos(yaw0 + dth), np.sin(yaw0 + dth)
    dx_arc = (vx * (s1 - s0) + vy * (c1 - c0)) / safe_rate
    dy_arc = (vx * (c0 - c1) + vy * (s1 - s0)) / safe_rate
    c = c0 - 0.5 * dth * s0
    s = s0 + 0.5 * dth * c0
    dx = np.where(straight, (vx * c - vy * s) * t, dx_arc)
    dy = np.where(straight, (vx * s + vy * c) * t, dy_arc)
    return dx, dy


def slip_body_velocity(v, s, beta, lateral_sign):
    """Body-frame velocity of a slipping rover (Eqs. 1-2).

    Parameters
    ----------
    v : float or array, m/s
        Commanded forward speed ``r * omega``.
    s : float or array
        Slip ratio: the forward speed is ``v * (1 - s)``.
    beta : float or array, rad
        Slip angle: the lateral speed magnitude is ``|v (1 - s) tan(beta)|``.
    lateral_sign : float or array
        +1 when downhill is to the left of the body, -1 to the right, 0 when neither
        (straight up or down the fall line, or flat ground).

    Returns
    -------
    vx, vy : float or array, m/s
    """
    if isinstance(v, float) and isinstance(s, float) and isinstance(beta, float):
        vx = v * (1.0 - s)
        return vx, abs(vx * math.tan(beta)) * lateral_sign
    vx = np.asarray(v, dtype=float) * (1.0 - np.asarray(s, dtype=float))
    return vx, np.abs(vx * np.tan(beta)) * lateral_sign


@dataclass(frozen=True)
class Rover:
    """A differential-drive rover (paper Section 4.1 and 4.3).

    Parameters
    ----------
    wheel_radius : float, m
        ``r`` (paper: 0.168 m).
    track : float, m
        Distance between the wheels ``d`` (paper: 0.5 m).
    mass : float, kg
        Total mass, rover plus cargo (paper Section 4.3: 50 kg).
    omega_min, omega_max : float, rad/s
        Bounds of each wheel's angular speed command. The defaults, 0 and 0.3 / r, give the
        paper's 0.3 m/s top speed on flat ground (Fig. 11b) and no reverse driving.
    """

    wheel_radius: float = 0.168
    track: float = 0.5
    mass: float = 50.0
    omega_min: float = 0.0
    omega_max: float = 0.3 / 0.168

    def __post_init__(self) -> None:
        check_positive("wheel_radius", self.wheel_radius, unit="m")
        check_positive("track", self.track, unit="m")
        check_positive("mass", self.mass, unit="kg")
        check_finite("omega_min", self.omega_min)
        check_finite("omega_max", self.omega_max)
        if not self.omega_max > self.omega_min:
            raise ParameterError(
                f"omega_max must be greater than omega_min, got omega_min={self.omega_min}, "
                f"omega_max={self.omega_max} rad/s"
            )

    @property
    def max_speed(self) -> float:
        """Largest forward or backward speed the wheel bounds allow, m/s."""
        return self.wheel_radius * max(abs(self.omega_min), abs(self.omega_max))

    @property
    def max_yaw_rate(self) -> float:
        """Largest yaw rate the wheel bounds allow, rad/s."""
        return self.wheel_radius * (self.omega_max - self.omega_min) / self.track

    def with_mass(self, mass: float) -> "Rover":
        """The same rover carrying a different total mass."""
        return Rover(self.wheel_radius, self.track, mass, self.omega_min, self.omega_max)

    def velocity(self, omega_l, omega_r):
        """Forward speed (m/s) and yaw rate (rad/s) for wheel speeds (rad/s), Eq. 14."""
        return body_velocity(omega_l, omega_r, self.wheel_radius, self.track)

    def wheel_speeds(self, v, yaw_rate):
        """Wheel speeds (rad/s) that drive forward speed ``v`` (m/s) and ``yaw_rate`` (rad/s)."""
        return wheel_speeds(v, yaw_rate, self.wheel_radius, self.track)

    def slip_omega(self, omega_l, omega_r):
        """The wheel angular speed that enters the slip model, ``|v| / r`` in rad/s."""
        return abs(0.5 * (omega_l + omega_r))
