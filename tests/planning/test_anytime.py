"""ompl_slip.planning.anytime: the options, the record of what a budget bought, the seeds from the bound."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip.planning.anytime import (STOP_BUDGET, STOP_FIRST, STOP_TOLERANCE, STOP_UNREACHABLE, UNREACHABLE_MESSAGE,
                               AnytimeOptions, AnytimeRecord, bound_waypoints, seed_path)
from ompl_slip.errors import ParameterError, UnknownNameError
from ompl_slip.planning.steering import Driven


def test_options_defaults_and_validation():
    o = AnytimeOptions()
    assert (o.first_solution, o.tolerance, o.seed_share) == (False, 0.05, 0.15)
    with pytest.raises(ParameterError, match="tolerance must be >= 0"):
        AnytimeOptions(tolerance=-0.1)
    with pytest.raises(ParameterError, match="seed_share"):
        AnytimeOptions(seed_share=1.5)
    with pytest.raises(ParameterError, match="first_solution must be True or False"):
        AnytimeOptions(first_solution="yes")
    with pytest.raises(ParameterError, match="waypoint_spacings must be > 0"):
        AnytimeOptions(waypoint_spacings=(1.0, 0.0))
    with pytest.raises(ParameterError, match="optimizer must be an OptimizeSettings"):
        AnytimeOptions(optimizer={"iterations": 3})


def test_record_ratio_and_summary():
    # 75.6 s against a 69.8 s bound: 75.6 / 69.8 = 1.08309...
    r = AnytimeRecord(budget_s=10.0, bound_s=69.8, time_to_first_s=0.21, first_duration_s=216.8,
                      candidates=(("planner", 127.6), ("bound seed", 82.0)), improvements=52,
                      history=((0.21, 216.8), (0.9, 82.0), (9.8, 75.6)), final_duration_s=75.6,
                      stop_reason=STOP_BUDGET, elapsed_s=10.1)
    assert r.final_ratio == pytest.approx(75.6 / 69.8, rel=1e-12)
    assert r.summary() == ("first solution 216.8 s after 0.21 s; 2 candidate(s), 52 improvements -> 75.6 s "
                           "(1.08x the bound); budget used, 10.1 s")
    d = r.as_dict()
    assert d["history"] == [[0.21, 216.8], [0.9, 82.0], [9.8, 75.6]] and d["candidates"][1] == ["bound seed", 82.0]
    assert d["final_ratio"] == pytest.approx(1.0831, abs=1e-4) and d["stop_reason"] == "budget used"
    early = AnytimeRecord(budget_s=10.0, bound_s=70.0, time_to_first_s=0.2, first_duration_s=200.0,
                          final_duration_s=73.0, stop_reason=STOP_TOLERANCE, elapsed_s=3.2)
    assert "within 5% of the bound: stopped after 3.2 s" in early.summary()
    first = AnytimeRecord(budget_s=10.0, bound_s=70.0, time_to_first_s=0.2, first_duration_s=200.0,
                          final_duration_s=200.0, stop_reason=STOP_FIRST)
    assert first.summary().endswith("(first solution kept: --first-solution)")
    gone = AnytimeRecord(budget_s=10.0, bound_s=math.inf, stop_reason=STOP_UNREACHABLE)
    assert gone.summary() == UNREACHABLE_MESSAGE and math.isnan(gone.final_ratio)


def _distance_field(n=41, h=0.25, goal=(5.0, 9.0), speed=0.3):
    """Cost-to-go of a free plane: distance to the goal over the top speed, at the vertices."""
    j, i = np.meshgrid(np.arange(n), np.arange(n))
    return np.hypot(j * h - goal[0], i * h - goal[1]) / speed


def test_bound_waypoints_follow_the_descent_to_the_goal_disc():
    # on a plane the field's descent is the straight line from (5, 1) towards (5, 9) (0.25 m
    # vertices); it stops at the first vertex within 0.9 x 0.5 = 0.45 m of the goal, y = 8.75:
    # 7.75 m, in ceil(7.75 / 1.5) = 6 legs of 7.75 / 6 = 1.2917 m, the last 0.25 m from the goal
    wps = bound_waypoints(_distance_field(), (0.0, 0.0), 0.25, (5.0, 1.0, 0.0), (5.0, 9.0), 0.5, spacing=1.5)
    assert wps.shape == (6, 3)
    np.testing.assert_allclose(wps[:, 0], 5.0, atol=1e-12)
    np.testing.assert_allclose(np.diff(np.concatenate([[1.0], wps[:, 1]])), 7.75 / 6, atol=1e-9)
    np.testing.assert_allclose(wps[:, 2], math.pi / 2, atol=1e-12)        # heading along the route
    assert math.hypot(wps[-1, 0] - 5.0, wps[-1, 1] - 9.0) == pytest.approx(0.25, abs=1e-9)


def test_bound_waypoints_value_rule_takes_longer_moves():
    """The "value" rule goes to the neighbour of least value, which favours the lattice's longest
    moves: towards +y the knight's moves (+-1, 2) (0.559 m) fall by 2 x 0.25 = 0.5 m of distance
    against 0.25 m for (0, 1), so on the plane its route zig-zags about x = 5; the "rate" rule's
    (0.5 / 0.559 = 0.89 against 1 per metre) is straight."""
    f = _distance_field()
    value = bound_waypoints(f, (0.0, 0.0), 0.25, (5.0, 1.0, 0.0), (5.0, 9.0), 0.5, spacing=0.25, rule="value")
    rate = bound_waypoints(f, (0.0, 0.0), 0.25, (5.0, 1.0, 0.0), (5.0, 9.0), 0.5, spacing=0.25, rule="rate")
    assert np.ptp(value[:, 0]) > 0.1 and np.ptp(rate[:, 0]) < 1e-9
    with pytest.raises(UnknownNameError, match="unknown rule .steep.; valid: rate, value"):
        bound_waypoints(f, (0.0, 0.0), 0.25, (5.0, 1.0, 0.0), (5.0, 9.0), 0.5, rule="steep")


def test_bound_waypoints_none_where_the_field_does_not_reach():
    f = _distance_field()
    f[:8, :] = np.inf
    assert bound_waypoints(f, (0.0, 0.0), 0.25, (5.0, 1.0, 0.0), (5.0, 9.0), 0.5) is None


def _straight(q0, q1):
    """A leg that jumps straight to the waypoint (1 s per metre), refused into x > 6."""
    if q1[0] > 6.0:
        return None
    d = math.hypot(q1[0] - q0[0], q1[1] - q0[1])
    return Driven(np.array([q0, q1], float), np.array([[1.0, 1.0]]), np.array([d]))


def test_seed_path_skips_a_refused_waypoint_and_fails_on_a_refused_last():
    wps = np.array([[2.0, 0.0, 0.0], [7.0, 0.0, 0.0], [4.0, 0.0, 0.0]])
    s = seed_path((0.0, 0.0, 0.0), wps, _straight)
    np.testing.assert_allclose(s.states[:, 0], [0.0, 2.0, 4.0])        # the refused (7, 0) is skipped
    assert s.duration == pytest.approx(4.0)                            # 2 m + 2 m at 1 s/m
    assert seed_path((0.0, 0.0, 0.0), wps[:2], _straight) is None      # the last one refused
    assert seed_path((0.0, 0.0, 0.0), wps, _straight, deadline=lambda: True) is None
