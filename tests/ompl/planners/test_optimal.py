"""The asymptotically optimal planner by name: OMPL's RRT* over SE2 with steered, checked motions."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from ompl_slip import PLANNERS, Rover, plan
from ompl_slip.ompl.planners.optimal import steered_planner

START = (10.0, 3.0, 0.5 * math.pi)
GOAL = (10.0, 17.0)
#: RRT* iterations: 100 reach the goal on slope15 with seed 1 (range 2 m; ~5 s on the shared machine).
ITERATIONS = 100


def test_registry_builds_rrtstar_as_the_steered_planner(slope15):
    from ompl_slip.ompl.planners.optimal import SteeredOptimalPlanner
    from ompl_slip.ompl.planning.solve import build_setup
    from ompl_slip.ompl.planning.registry import build_planner
    from ompl_slip.planning.problem import Problem

    assert PLANNERS["RRTstar"].optimizing
    setup = build_setup(Problem(slope15, START, GOAL, 0.5))
    planner, implementation = build_planner("RRTstar", setup.si, setup.context(None))
    assert isinstance(planner, SteeredOptimalPlanner) and implementation == "native"
    assert planner.getName() == "SteeredRRTstar"
    del planner, setup


def run(slope15, seed):
    return plan(slope15, START, GOAL, functools.partial(steered_planner, max_iterations=ITERATIONS),
                time_limit=300.0, seed=seed, first_solution=True)


def test_rrtstar_solves_slope15_with_a_verified_wheel_speed_path(slope15):
    result = run(slope15, 1)
    assert result.status == "Exact solution" and result.solved
    ver = result.verify()
    assert ver.passed and ver.goal_distance <= 0.5
    assert ver.max_state_error < 1e-9        # the reported states are where the controls lead
    rover = Rover()
    assert np.all(result.controls >= rover.omega_min) and np.all(result.controls <= rover.omega_max + 1e-12)
    assert np.all(result.durations <= 0.25 + 1e-12)
    assert result.duration == pytest.approx(float(np.sum(result.durations)))


def test_rrtstar_same_seed_same_path(slope15):
    a, b = run(slope15, 2), run(slope15, 2)
    assert a.solved and b.solved
    assert np.array_equal(a.controls, b.controls) and np.array_equal(a.durations, b.durations)
