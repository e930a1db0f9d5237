"""The path optimiser with the real checker: re-timing by hand, safety, monotonicity, seeds."""

from __future__ import annotations

import math
import types
from dataclasses import replace

import numpy as np
import pytest

from ompl_slip import Rover
from ompl_slip.errors import ParameterError
from ompl_slip.ompl.planning.optimizing import optimize_result
from ompl_slip.ompl.planning.solve import build_setup
from ompl_slip.planning.optimize import OptimizeSettings
from ompl_slip.planning.plan_result import PlanResult
from ompl_slip.planning.problem import Problem
from ompl_slip.motion.trajectory import simulate

ROVER = Rover()
W_MAX = ROVER.omega_max                 # 0.3 / 0.168 = 1.7857 rad/s
SLOPE15_START = (10.0, 3.0, 0.5 * math.pi)
SLOPE15_GOAL = (10.0, 17.0)
#: Straight up slope15 at 0.01 m/s (the old step check takes the ramp's edges at no more than
#: ~0.02 m/s): 13.6 m in 136 controls of 10 s, the goal disc's edge at y = 16.5 m reached.
CRAWL = 0.01 / ROVER.wheel_radius


def hand_result(terrain, start, goal, controls, durations, tolerance=0.5, propagator="ideal"):
    """A solved PlanResult for a path given by its controls (states by exact integration)."""
    controls = np.asarray(controls, float)
    durations = np.asarray(durations, float)
    _, ends = simulate(start, controls, durations, ROVER, dt=0.05)
    states = np.vstack([start, ends])
    problem = Problem(terrain, start, goal, tolerance, rover=ROVER, propagator=propagator)
    return PlanResult(problem=problem, status="Exact solution", solved=True, planner="hand", planner_ran="hand",
                      implementation="custom", solve_time=0.0, states=states, controls=controls,
                      durations=durations, seed=1)


@pytest.fixture(scope="module")
def crawl(slope15):
    result = hand_result(slope15, SLOPE15_START, SLOPE15_GOAL, np.full((136, 2), CRAWL), np.full(136, 10.0))
    assert result.verify().passed and result.goal_distance < 0.5
    return result


def test_retiming_on_flat_ground_drives_every_control_at_top_speed(flat_terrain):
    # Level ground: slip amplitudes vanish (tan 0 = 0), s = a5 and beta = b5 at any speed, so every
    # speed is safe and re-timing scales each control until its faster wheel is at omega_max:
    #   (1.0, 1.0) rad/s for 4 s -> (1.7857, 1.7857) for 4 * 1.0 / 1.7857 = 2.24 s (9 steps)
    #   (1.0, 0.5) rad/s for 2 s -> (1.7857, 0.8929) for 2 * 1.0 / 1.7857 = 1.12 s (5 steps)
    # total 3.36 s instead of 6 s, along the same arcs (same end pose).
    controls, durations = [(1.0, 1.0), (1.0, 0.5)], [4.0, 2.0]
    end = simulate((2.0, 5.0, 0.0), controls, durations, ROVER, dt=0.05)[1][-1]
    planned = hand_result(flat_terrain, (2.0, 5.0, 0.0), tuple(end[:2]), controls, durations, tolerance=0.01)
    optimised, stats = optimize_result(planned, 0.0)
    assert stats.duration_retimed == pytest.approx(4.0 / W_MAX + 2.0 / W_MAX)
    assert optimised.duration == pytest.approx(3.36)
    assert len(optimised.controls) == 9 + 5
    assert np.max(optimised.controls, axis=1) == pytest.approx(np.full(14, W_MAX))
    assert optimised.controls[:9] == pytest.approx(np.full((9, 2), W_MAX))
    assert optimised.controls[9:, 1] / optimised.controls[9:, 0] == pytest.approx(np.full(5, 0.5))
    assert optimised.states[-1] == pytest.approx(planned.states[-1], abs=1e-9)
    assert np.all(optimised.durations <= planned.problem.step_size + 1e-12)
    assert optimised.verify().passed


def test_optimised_slope15_path_is_verified_and_faster(crawl):
    optimised, stats = optimize_result(crawl, 60.0, seed=3, settings=OptimizeSettings(iterations=40))
    ver = optimised.verify()
    assert ver.passed and ver.goal_distance <= 0.5
    assert optimised is not crawl
    assert stats.duration_before == pytest.approx(1360.0)
    # re-timing alone: the ramp's middle at ~0.126 m/s straight up instead of 0.01 m/s
    assert stats.duration_retimed < 0.5 * stats.duration_before
    assert stats.duration_after <= stats.duration_retimed
    assert optimised.duration == pytest.approx(stats.duration_after)
    assert np.all(np.max(np.abs(optimised.controls), axis=1) <= W_MAX * (1 + 1e-12))
    assert np.all(optimised.controls >= ROVER.omega_min)


def test_more_shortcut_attempts_are_never_slower_and_same_seed_same_path(crawl):
    durations = []
    for n in (0, 10, 30):
        optimised, stats = optimize_result(crawl, 60.0, seed=5, settings=OptimizeSettings(iterations=n))
        assert stats.attempts == n
        durations.append(optimised.duration)
    assert durations[0] >= durations[1] >= durations[2]
    again, _ = optimize_result(crawl, 60.0, seed=5, settings=OptimizeSettings(iterations=30))
    assert np.array_equal(again.controls, optimised.controls)
    assert np.array_equal(again.durations, optimised.durations)


def test_an_unsafe_step_check_never_reaches_the_result(crawl):
    # A step check that accepts everything lets the optimiser drive the ramp at full speed;
    # the independent re-simulation refuses that and the planned path comes back.
    setup = build_setup(crawl.problem)
    reckless = types.SimpleNamespace(si=setup.si, checker=types.SimpleNamespace(
        propagate=setup.checker.propagate, isValid=lambda state: True))
    out, stats = optimize_result(crawl, 60.0, settings=OptimizeSettings(iterations=5), setup=reckless)
    assert stats.duration_after == stats.duration_before
    assert out is crawl and out.verify().passed
    del setup, reckless


def test_optimize_refuses_the_slip_propagator_and_a_bad_budget(crawl):
    with pytest.raises(ParameterError, match="propagator='ideal'"):
        optimize_result(replace(crawl, problem=replace(crawl.problem, propagator="slip")), 1.0)
    with pytest.raises(ParameterError, match="budget"):
        optimize_result(crawl, -1.0)
    with pytest.raises(ParameterError, match="budget"):
        optimize_result(crawl, math.inf)


def test_plan_optimize_is_verified_faster_and_reported(slope15):
    # RRT's first path on slope15 (seed 1) and 3 s of optimisation on top (iterations are not capped:
    # how far it gets depends on the machine; that it is faster, verified and reported does not)
    from ompl_slip import plan

    planned = plan(slope15, SLOPE15_START, SLOPE15_GOAL, "RRT", seed=1, first_solution=True)
    result = plan(slope15, SLOPE15_START, SLOPE15_GOAL, "RRT", seed=1, optimize=3.0)
    assert result.solved and result.verify().passed
    o = result.optimization
    assert o["duration_before_s"] == pytest.approx(planned.duration)
    assert result.duration == pytest.approx(o["duration_after_s"]) and result.duration < planned.duration
    assert result.metadata()["optimization"] == o
    assert planned.optimization == {}


def test_plan_optimize_bad_values(slope15):
    from ompl_slip import plan

    with pytest.raises(ParameterError, match="optimize must be >= 0 s"):
        plan(slope15, SLOPE15_START, SLOPE15_GOAL, optimize=-1.0)
    with pytest.raises(ParameterError, match="optimize must be a finite"):
        plan(slope15, SLOPE15_START, SLOPE15_GOAL, optimize=math.inf)
    with pytest.raises(ParameterError, match="optimize needs propagator='ideal'"):
        plan(slope15, SLOPE15_START, SLOPE15_GOAL, optimize=1.0, propagator="slip")


def test_guided_pairs_span_the_steps_that_waste_time():
    # a path of 6 states 1 m apart, 1 s steps; the cost-to-go at the states is 3, 2, 2, 1, 1, 0 s:
    # steps 1 (2 -> 2) and 3 (1 -> 1) make no progress on the bound and waste 1 s each, the
    # others make 1 s of progress in 1 s and waste nothing. So every guided pair starts at a
    # wasteful step and ends after one: i in {1, 3}, j in {2, 4}, i < j
    from ompl_slip.planning.optimize import _Path, _Waste
    from ompl_slip.planning.steering import Driven

    states = np.column_stack([np.arange(6.0), np.zeros(6), np.zeros(6)])
    path = _Path(Driven(states, np.ones((5, 2)), np.ones(5)))
    togo = dict(zip(range(6), (3.0, 2.0, 2.0, 1.0, 1.0, 0.0)))
    waste = _Waste(lambda x, y: togo[int(x)])
    rng = np.random.default_rng(0)
    pairs = {waste.pair(path, rng, (0, 5)) for _ in range(200)}
    assert waste.weights.tolist() == [0.0, 1.0, 0.0, 1.0, 0.0]
    assert pairs == {(1, 2), (1, 4), (3, 4)}


def test_a_guided_optimisation_is_verified_and_no_slower_than_retiming(crawl):
    # the default settings aim half the pairs by the problem's lower bound's cost-to-go
    optimised, stats = optimize_result(crawl, 60.0, seed=3, settings=OptimizeSettings(iterations=30, guide=1.0))
    assert optimised.verify().passed and stats.attempts == 30
    assert stats.duration_after <= stats.duration_retimed < stats.duration_before
    assert stats.duration_after >= crawl.duration_lower_bound_s
