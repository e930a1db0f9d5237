"""Rover kinematics (Eq. 14): closed-form arcs against fine Euler integration, hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import ParameterError, Rover
from ompl_slip.tolerances import TOL
from ompl_slip.motion.rover import arc_displacement, body_velocity, slip_body_velocity, wrap_angle


def euler(yaw0, vx, vy, yaw_rate, t, n=200_000):
    """Independent integration: explicit Euler with n steps."""
    h = t / n
    x = y = 0.0
    th = yaw0
    for _ in range(n):
        x += (vx * math.cos(th) - vy * math.sin(th)) * h
        y += (vx * math.sin(th) + vy * math.cos(th)) * h
        th += yaw_rate * h
    return x, y


def test_paper_rover_defaults():
    r = Rover()
    assert (r.wheel_radius, r.track, r.mass) == (0.168, 0.5, 50.0)
    # top speed: r * omega_max = 0.168 * (0.3 / 0.168) = 0.3 m/s (paper Fig. 11b)
    assert r.max_speed == pytest.approx(0.3)
    # spin rate: r (omega_max - omega_min) / d = 0.3 / 0.5 = 0.6 rad/s
    assert r.max_yaw_rate == pytest.approx(0.6)


def test_body_velocity_hand_values():
    # omega_l = omega_r = 1 rad/s: v = 0.168 * (1 + 1) / 2 = 0.168 m/s, no turn
    assert body_velocity(1.0, 1.0, 0.168, 0.5) == pytest.approx((0.168, 0.0))
    # left wheel stopped, right at 1 rad/s: v = 0.084 m/s, yaw rate = 0.168 * 1 / 0.5 = 0.336 rad/s (left turn)
    assert body_velocity(0.0, 1.0, 0.168, 0.5) == pytest.approx((0.084, 0.336))
    v, w = body_velocity(np.array([0.0, 1.0]), np.array([1.0, 0.0]), 0.168, 0.5)
    assert v == pytest.approx([0.084, 0.084]) and w == pytest.approx([0.336, -0.336])


def test_slip_omega_is_speed_over_radius():
    # |v| / r = |r (wl + wr) / 2| / r = |wl + wr| / 2
    assert Rover().slip_omega(0.4, 1.0) == pytest.approx(0.7)
    assert Rover(omega_min=-2.0).slip_omega(-1.0, -0.6) == pytest.approx(0.8)


@pytest.mark.parametrize("yaw0, vx, vy, rate, t", [
    (0.0, 0.3, 0.0, 0.6, 2.0),      # quarter-ish turn to the left
    (1.2, 0.15, 0.0, -0.3, 5.0),    # right turn
    (-2.5, 0.2, 0.02, 0.1, 3.0),    # with lateral slip velocity
    (0.7, 0.25, 0.0, 1e-12, 4.0),   # numerically straight: Taylor branch
    (0.7, -0.2, 0.0, 0.4, 1.5),     # reversing
])
def test_arc_matches_fine_euler(yaw0, vx, vy, rate, t):
    dx, dy = arc_displacement(yaw0, vx, vy, rate, t)
    ex, ey = euler(yaw0, vx, vy, rate, t)
    # Euler's global error is O(h): about |v| * |rate| * t * h / 2 <= 1e-5 m here
    assert math.hypot(dx - ex, dy - ey) < 2e-5


def test_arc_straight_line_hand_value():
    # 0.3 m/s for 2 s at yaw 30 deg: (0.6 cos 30, 0.6 sin 30) = (0.5196, 0.3)
    dx, dy = arc_displacement(math.radians(30), 0.3, 0.0, 0.0, 2.0)
    assert (dx, dy) == pytest.approx((0.6 * math.cos(math.radians(30)), 0.3))


def test_arc_half_circle_hand_value():
    # v = 0.3, rate = 0.6 -> radius 0.5 m; after pi / 0.6 s a half circle: displacement (0, 1.0)
    dx, dy = arc_displacement(0.0, 0.3, 0.0, 0.6, math.pi / 0.6)
    assert dx == pytest.approx(0.0, abs=1e-12) and dy == pytest.approx(1.0)


def test_arc_scalar_and_array_agree():
    rng = np.random.default_rng(1)
    yaw, vx, vy, rate, t = rng.uniform(-3, 3, 50), rng.uniform(-.3, .3, 50), rng.uniform(-.03, .03, 50), \
        rng.uniform(-.6, .6, 50), rng.uniform(0, 5, 50)
    rate[:5] = 0.0
    dx, dy = arc_displacement(yaw, vx, vy, rate, t)
    for k in range(50):
        sx, sy = arc_displacement(float(yaw[k]), float(vx[k]), float(vy[k]), float(rate[k]), float(t[k]))
        assert (sx, sy) == pytest.approx((dx[k], dy[k]), abs=1e-15)


def sinc_form(yaw0, v, rate, t):
    """Exact displacement without cancellation: v t sinc(dth / 2) (cos, sin)(yaw0 + dth / 2)."""
    a = 0.5 * rate * t
    k = v * t * (math.sin(a) / a if a else 1.0)
    return k * math.cos(yaw0 + a), k * math.sin(yaw0 + a)


@pytest.mark.parametrize("factor", [0.5, 0.999, 1.001, 2.0, 1e3])
def test_arc_accurate_on_both_sides_of_the_straight_threshold(factor):
    # the Taylor branch below TOL.straight_arc and the arc formula above it both agree with the
    # cancellation-free sinc form to ~1e-10 of the 0.6 m step
    rate = factor * TOL.straight_arc / 2.0
    assert arc_displacement(0.3, 0.3, 0.0, rate, 2.0) == pytest.approx(sinc_form(0.3, 0.3, rate, 2.0), abs=1e-11)


def test_wrap_angle_matches_ompl_so2():
    # OMPL's SO2 range is [-pi, pi): pi maps to -pi
    assert wrap_angle(math.pi) == -math.pi
    assert wrap_angle(-math.pi) == -math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(7.0) == pytest.approx(7.0 - 2 * math.pi)
    a = wrap_angle(np.array([math.pi, -math.pi, 10.0, -10.0]))
    assert np.all((a >= -math.pi) & (a < math.pi))


def test_slip_body_velocity_hand_values():
    # v = 0.2, s = 0.1 -> vx = 0.18; beta = 0.05 rad -> |vy| = 0.18 tan 0.05 = 0.009007..., to the right
    vx, vy = slip_body_velocity(0.2, 0.1, 0.05, -1.0)
    assert vx == pytest.approx(0.18) and vy == pytest.approx(-0.18 * math.tan(0.05))
    # the drift side comes from the slope, not from the sign of beta
    assert slip_body_velocity(0.2, 0.1, -0.05, 1.0)[1] == pytest.approx(0.18 * math.tan(0.05))


@pytest.mark.parametrize("kwargs, match", [
    ({"wheel_radius": 0.0}, "wheel_radius must be > 0"),
    ({"track": -1.0}, "track must be > 0"),
    ({"mass": float("nan")}, "mass must be a finite real number"),
    ({"omega_min": 1.0, "omega_max": 1.0}, "omega_max must be greater than omega_min"),
])
def test_rover_rejects_bad_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Rover(**kwargs)
