"""Steering: Dubins / turn-drive-turn geometry against a second integration, and the speed search."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import Rover
from ompl_slip.errors import ParameterError
from ompl_slip.motion.rover import arc_displacement, wrap_angle
from ompl_slip.planning.steering import (DriveSettings, drive, dubins_words, min_turning_radius, pieces_end,
                                speed_cap_lookup, steer)

ROVER = Rover()                        # r = 0.168 m, d = 0.5 m, omega in [0, 0.3 / 0.168] rad/s
SPINNER = Rover(omega_min=-0.3 / 0.168)
POSE_ATOL = 5e-3                       # m / rad: Euler integration at 1e-3 s against the pieces' ends


def euler_end(q0, pieces, rover, dt=1e-3):
    """End pose of the pieces by forward Euler on Eq. 14 (a second implementation)."""
    x, y, yaw = q0
    w = rover.omega_max
    for ul, ur, tau in pieces:
        v = 0.5 * rover.wheel_radius * w * (ul + ur)
        rate = rover.wheel_radius * w * (ur - ul) / rover.track
        n = max(1, round(tau / dt))
        h = tau / n
        for _ in range(n):
            x, y, yaw = x + v * h * math.cos(yaw), y + v * h * math.sin(yaw), yaw + rate * h
    return x, y, wrap_angle(yaw)


def test_min_turning_radius_from_the_wheel_bounds():
    # one wheel stopped, the other at omega_max: R = (d/2) (w + 0) / (w - 0) = 0.25 m
    assert min_turning_radius(ROVER) == pytest.approx(0.25)
    # omega in [0.5 w, w]: R = 0.25 * 1.5 / 0.5 = 0.75 m
    assert min_turning_radius(Rover(omega_min=0.5 * ROVER.omega_max)) == pytest.approx(0.75)
    assert min_turning_radius(SPINNER) == 0.0


@pytest.mark.parametrize("rover", [ROVER, SPINNER], ids=["dubins", "turn-drive-turn"])
def test_every_candidate_reaches_the_goal_pose(rover):
    rng = np.random.default_rng(7)
    for _ in range(20):
        q0 = (*rng.uniform(0, 3, 2), rng.uniform(-math.pi, math.pi))
        q1 = (*rng.uniform(0, 3, 2), rng.uniform(-math.pi, math.pi))
        paths = steer(q0, q1, rover)
        assert paths
        for pieces in paths:
            for ul, ur, tau in pieces:
                assert max(abs(ul), abs(ur)) == pytest.approx(1.0) and tau >= 0.0
                assert rover.omega_min <= rover.omega_max * min(ul, ur)
            end = euler_end(q0, pieces, rover)
            assert math.hypot(end[0] - q1[0], end[1] - q1[1]) < POSE_ATOL
            assert abs(wrap_angle(end[2] - q1[2])) < POSE_ATOL
            exact = pieces_end(q0, pieces, rover)
            assert math.hypot(exact[0] - q1[0], exact[1] - q1[1]) < 1e-9


def test_straight_ahead_is_one_straight_piece():
    # 2 m straight at full speed 0.3 m/s: tau = 2 / 0.3 s
    (best, *_) = steer((0.0, 0.0, 0.0), (2.0, 0.0, 0.0), ROVER)
    assert best == [pytest.approx((1.0, 1.0, 2.0 / 0.3))]


def test_turn_drive_turn_on_the_spot():
    # from (0, 0, 0) to (1, 0, pi/2): drive 1 m (1 / 0.3 s), then turn +pi/2 on the spot with
    # wheels (-w, w): yaw rate 2 r w / d = 2 * 0.3 / 0.5 = 1.2 rad/s, tau = (pi/2) / 1.2 s
    (path,) = steer((0.0, 0.0, 0.0), (1.0, 0.0, 0.5 * math.pi), SPINNER)
    assert path == [pytest.approx((1.0, 1.0, 1.0 / 0.3)), pytest.approx((-1.0, 1.0, 0.5 * math.pi / 1.2))]


def test_dubins_quarter_turn_at_the_smallest_radius():
    # (0, 0, 0) -> (0.25, 0.25, pi/2) is a quarter circle of radius 0.25 m to the left: inner wheel
    # stopped, outer at w: v = 0.15 m/s, yaw rate 0.6 rad/s, tau = (pi/2) / 0.6 s
    words = dubins_words((0.0, 0.0, 0.0), (0.25, 0.25, 0.5 * math.pi), 0.25)
    assert words[0] == [("L", pytest.approx(0.5 * math.pi))]
    best = steer((0.0, 0.0, 0.0), (0.25, 0.25, 0.5 * math.pi), ROVER)[0]
    assert best == [pytest.approx((0.0, 1.0, 0.5 * math.pi / 0.6))]


def test_radius_below_the_rover_minimum_is_refused():
    with pytest.raises(ParameterError, match="radius"):
        steer((0, 0, 0), (1, 0, 0), ROVER, radius=0.1)


def exact_step(limit):
    """A step check accepting forward speeds up to ``limit`` m/s (ideal motion, exact arc)."""
    calls = []

    def step(x, y, yaw, wl, wr, h):
        v, rate = ROVER.velocity(wl, wr)
        calls.append((wl, wr, h))
        if v > limit:
            return None
        dx, dy = arc_displacement(yaw, float(v), 0.0, float(rate), float(h))
        return x + dx, y + dy, float(wrap_angle(yaw + rate * h))

    step.calls = calls
    return step


def no_cap(x, y, heading):
    return 0.3


def test_drive_finds_the_largest_accepted_speed():
    # 1 m straight with a check that accepts v <= 0.2 m/s. Each step's guess g <= 1 (0.3 m/s) is
    # refused and bisected 6 times: the speed is within 0.3 / 2**6 = 0.0047 m/s below 0.2.
    # First step by hand: 0.5 (0.15 ok), 0.75 (0.225 no), 0.625 (0.1875 ok), 0.6875 (0.20625
    # no), 0.65625 (0.196875 ok), 0.671875 (0.2015625 no): 0.65625 * 0.3 = 0.196875 m/s.
    step = exact_step(0.2)
    d = drive((0.0, 0.0, 0.0), [(1.0, 1.0, 1.0 / 0.3)], rover=ROVER, step_size=0.25, step=step, cap=no_cap)
    v = 0.5 * ROVER.wheel_radius * d.controls.sum(axis=1)
    assert v[0] == pytest.approx(0.196875)
    assert np.all(v <= 0.2) and np.all(v >= 0.2 - 0.3 / 64)
    assert np.all(d.durations <= 0.25 + 1e-12)
    assert d.states[-1] == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)
    assert float(np.sum(v * d.durations)) == pytest.approx(1.0)


def test_drive_at_full_speed_when_everything_is_accepted():
    # 1 m at 0.3 m/s = 3.333 s: 13 steps of 0.25 s and one of 0.0833 s, all wheels at omega_max
    d = drive((0.0, 0.0, 0.0), [(1.0, 1.0, 1.0 / 0.3)], rover=ROVER, step_size=0.25, step=exact_step(1.0), cap=no_cap)
    assert d.controls == pytest.approx(np.full((14, 2), ROVER.omega_max))
    assert d.duration == pytest.approx(1.0 / 0.3)
    assert len(d.durations) == 14 and d.durations[-1] == pytest.approx(1.0 / 0.3 - 13 * 0.25)


def test_drive_follows_the_speed_cap():
    # a cap of 0.1 m/s is the first guess: accepted at once, one check per step
    step = exact_step(1.0)
    d = drive((0.0, 0.0, 0.0), [(1.0, 1.0, 1.0 / 0.3)], rover=ROVER, step_size=0.25, step=step,
              cap=lambda x, y, heading: 0.1)
    assert len(step.calls) == len(d.durations) == 40       # 1 m at 0.1 m/s = 10 s = 40 steps
    assert d.duration == pytest.approx(10.0)


def test_drive_gives_up_when_refused_or_too_slow():
    assert drive((0, 0, 0), [(1.0, 1.0, 1.0)], rover=ROVER, step_size=0.25, step=exact_step(0.001),
                 cap=no_cap) is None                       # below min_scale 0.02 (6 mm/s)
    assert drive((0, 0, 0), [(1.0, 1.0, 1.0 / 0.3)], rover=ROVER, step_size=0.25, step=exact_step(1.0),
                 cap=no_cap, limit=3.0) is None            # needs 3.33 s
    with pytest.raises(ParameterError, match="growth"):
        DriveSettings(growth=1.0)


def test_speed_cap_lookup_reads_the_cell():
    top = np.array([[0.1, 0.2], [np.nan, 0.3]])            # rows go with y
    cap = speed_cap_lookup(top, (0.0, 0.0), 0.5)
    assert cap(0.1, 0.1) == 0.1 and cap(0.6, 0.1) == 0.2 and cap(0.6, 0.6) == 0.3
    assert cap(0.1, 0.6) == 0.0 and cap(-0.1, 0.1) == 0.0 and cap(1.1, 0.1) == 0.0


def test_heading_speed_cap_many_is_the_same_lookup_over_arrays(plane_mesh):
    """cap.many (the lattice's vectorised lookup) gives cap's value at every point and heading:
    on a 12 deg plane rising in +x the speed depends on the heading; off the raster both give 0."""
    from ompl_slip import RiskModel, SlipModel, Terrain
    from ompl_slip.planning.steering import heading_speed_cap

    terrain = Terrain.from_mesh(plane_mesh(12.0, 0.0, size=4.0), 0.1)
    cap = heading_speed_cap(terrain, Rover(), SlipModel(), RiskModel())
    rng = np.random.default_rng(3)
    x, y, h = rng.uniform(-0.5, 4.5, 2000), rng.uniform(-0.5, 4.5, 2000), rng.uniform(-7.0, 7.0, 2000)
    one = np.array([cap(*p) for p in zip(x.tolist(), y.tolist(), h.tolist())])
    np.testing.assert_array_equal(cap.many(x, y, h), one)
    off = (x < 0) | (x >= 4) | (y < 0) | (y >= 4)
    assert off.any() and np.all(one[off] == 0.0) and np.ptp(one[~off]) > 0.01      # headings differ
    assert cap.many(np.full((2, 3), 2.0), 2.0, 0.0).shape == (2, 3)                 # broadcast
