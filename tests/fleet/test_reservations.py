"""Space-time reservations and the stop-and-go schedule (ompl_slip.fleet.reservations), on
hand-built straight legs over level ground: no planner, so every number is worked by hand."""

import math

import numpy as np
import pytest

from ompl_slip import Problem, Rover, Terrain
from ompl_slip.fleet.reservations import (Reservations, clearance, earliest_schedule, grid_samples,
                                          insert_waits, poses_at)

R = Rover().with_mass(60.0)
W = R.max_speed / R.wheel_radius          # both wheels at the top speed: 0.3 m/s straight ahead


def straight(x0, y0, yaw, length):
    """A straight leg at 0.3 m/s: one control for length / 0.3 s (a plan's arrays)."""
    d = length / R.max_speed
    end = (x0 + length * math.cos(yaw), y0 + length * math.sin(yaw), yaw)
    return np.array([(x0, y0, yaw), end]), np.array([[W, W]]), np.array([d])


def test_clearance_adds_what_two_rovers_close_in_a_step():
    # 1.5 m + 0.3 m/s x 0.1 s = 1.53 m
    assert clearance(1.5, 0.3, 0.1) == pytest.approx(1.53)


def test_grid_samples_every_dt_then_the_end():
    states, controls, durations = straight(1.0, 5.0, 0.0, 1.0)      # 3.333 s
    tau, poses = grid_samples(states[0], controls, durations, R, 0.5)
    # ceil(3.333 / 0.5) = 7 steps: 0, 0.5, ..., 3.0, then 3.333
    assert tau == pytest.approx([0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 10 / 3])
    assert poses[:, 0] == pytest.approx(1.0 + 0.3 * tau)
    assert poses[:, 1] == pytest.approx(5.0)


def test_poses_at_follows_an_arc_exactly():
    # one wheel at W, the other still: v = 0.15 m/s, yaw rate 0.3 / 0.5 = 0.6 rad/s, radius 0.25 m
    p = poses_at((0.0, 0.0, 0.0), [[0.0, W]], [math.pi / 0.6], R, [math.pi / 0.6])   # half a turn
    assert p[0, :2] == pytest.approx([0.0, 0.5], abs=1e-12)


def test_a_crossing_rover_waits_until_the_clearance_holds():
    # A drives (1, 5) -> (9, 5), B (5, 1) -> (5, 9), both at 0.3 m/s: both reach (5, 5) at 13.33 s.
    # B set off d s late: A - B = (u, 0.3 d - u) with u = 0.3 t - 4, least distance 0.15 d sqrt(2)
    # = 0.2121 d. At the 0.1 s grid points around that instant d = 7.2 s gives 1.5274 m < 1.53 m
    # (t = 16.9 s: u = 1.07, sqrt(1.07^2 + 1.09^2)); d = 7.3 s gives >= 1.548 m: B waits 7.3 s.
    a = straight(1.0, 5.0, 0.0, 8.0)
    b = straight(5.0, 1.0, math.pi / 2, 8.0)
    res = Reservations(clearance(1.5, 0.3, 0.1))
    _, pa = grid_samples(a[0][0], a[1], a[2], R, 0.1)
    sa = earliest_schedule(pa[:, :2], np.ones(len(pa), bool), res)
    assert np.array_equal(sa.index, np.arange(len(pa)))                    # alone: never waits
    res.add("A", pa[sa.index, :2])
    _, pb = grid_samples(b[0][0], b[1], b[2], R, 0.1)
    sb = earliest_schedule(pb[:, :2], np.ones(len(pb), bool), res)
    waits = len(sb.index) - len(pb)
    assert waits == 73                                                     # 7.3 s on the 0.1 s grid
    assert np.all(sb.index[:74] == 0)                                      # at its start (as early as it can)
    xa = np.vstack([pa[:, :2], np.repeat(pa[-1:, :2], 200, 0)])
    xb = pb[sb.index, :2]
    assert np.min(np.hypot(*(xa[:len(xb)] - xb).T)) >= 1.53


def test_a_rover_standing_for_good_on_the_way_blocks():
    b = straight(5.0, 1.0, math.pi / 2, 8.0)
    res = Reservations(1.53)
    res.add("A", np.array([[5.0, 5.0]]))                                   # stands at (5, 5) from t = 0
    _, pb = grid_samples(b[0][0], b[1], b[2], R, 0.1)
    s = earliest_schedule(pb[:, :2], np.ones(len(pb), bool), res)
    assert s.index is None and s.stands == ("A",) and "blocked" in s.reason


def test_no_stand_where_standing_is_not_allowed():
    # B cannot stand anywhere: the crossing cannot be resolved by waiting
    a = straight(1.0, 5.0, 0.0, 8.0)
    b = straight(5.0, 1.0, math.pi / 2, 8.0)
    res = Reservations(1.53)
    _, pa = grid_samples(a[0][0], a[1], a[2], R, 0.1)
    res.add("A", pa[:, :2])
    _, pb = grid_samples(b[0][0], b[1], b[2], R, 0.1)
    assert earliest_schedule(pb[:, :2], np.zeros(len(pb), bool), res).index is None


def test_a_stand_inside_a_leg_keeps_its_arc_and_passes_verification():
    terrain = Terrain.from_heightmap(np.zeros((40, 40)), 0.5)
    states, controls, durations = straight(2.0, 2.0, 0.3, 6.0)            # 20 s, one control
    s2, c2, d2 = insert_waits(states, controls, durations, R, [(5.0, 2.5), (0.0, 1.0)])
    # a stand of 1 s at the start, the control split at 5 s with 2.5 s standing there
    assert d2 == pytest.approx([1.0, 5.0, 2.5, 15.0])
    assert c2.tolist() == [[0.0, 0.0], [W, W], [0.0, 0.0], [W, W]]
    assert s2[2, :2] == pytest.approx([2.0 + 1.5 * math.cos(0.3), 2.0 + 1.5 * math.sin(0.3)])
    problem = Problem(terrain, tuple(states[0]), tuple(states[-1][:2]), rover=R)
    ver = problem.verify(s2, c2, d2)
    assert ver.passed and ver.max_state_error < 1e-9 and ver.goal_distance < 1e-9
