"""Plans under declared input errors: real OMPL planners, the moment bound's check, independent
re-checks, and the Monte-Carlo execution of ompl_slip.robustness (nominal vs aware)."""

from __future__ import annotations

import math

import numpy as np
from ompl import base as ob

from ompl_slip import Problem, plan
from ompl_slip.ompl.planning.registry import build_planner
from ompl_slip.ompl.planning.setup import build_setup
from ompl_slip.safety.robustness import robustness
from ompl_slip.terrain.synthetic import rotated_ramp, rotated_ramp_scenario
from ompl_slip.safety.riskmap import point_risks
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.safety.uncertainty import InputUncertainty

START, GOAL = (10.0, 3.0, math.pi / 2), (10.0, 17.0)
ERRORS = InputUncertainty(slope=2.0, mass=10.0)      # the declared errors


def _independent_check(problem, result, unc):
    """The checker's point value re-evaluated here from the source slope at 0.02 s samples of the
    re-simulated path (not Problem.verify's own loop): both below 1 everywhere."""
    traj = problem.trajectory(result.states, result.controls, result.durations, dt=0.02)
    gm, az = problem.terrain.source_slope(traj.x, traj.y)
    travel = np.where(traj.v >= 0.0, traj.yaw, traj.yaw + math.pi)
    rs, rb = point_risks(problem.slip_model, problem.risk, unc, gm, travel - az, traj.omega, problem.rover.mass)
    return float(np.max(rs)), float(np.max(rb))


def test_aware_plan_is_safe_under_the_bound_and_robust(slope15):
    nominal_problem = Problem(slope15, START, GOAL)
    aware_problem = Problem(slope15, START, GOAL, uncertainty=ERRORS)
    setup = build_setup(aware_problem)
    planner, _ = build_planner("RRT", setup.si, setup.context(3))
    setup.ss.setPlanner(planner)
    assert setup.ss.solve(30.0) == ob.PlannerStatus.EXACT_SOLUTION
    del setup, planner

    aware = plan(aware_problem, planner="RRT", time_limit=30.0, seed=3, first_solution=True)
    nominal = plan(nominal_problem, planner="RRT", time_limit=30.0, seed=3, first_solution=True)
    assert aware.status == "Exact solution" and aware.solved, aware.message
    assert nominal.solved
    rs, rb = _independent_check(aware_problem, aware, ERRORS)
    assert rs < 1.0 and rb < 1.0
    # the nominal plan is safe with exact inputs but not under the bound
    rs, rb = _independent_check(aware_problem, nominal, ERRORS)
    assert max(rs, rb) > 1.0
    # the errors cost time, and the lower bound under them (the moment bound's speed limits) sees it
    assert aware.duration > nominal.duration
    assert aware.duration >= aware.duration_lower_bound_s > nominal.duration_lower_bound_s

    mc_aware = robustness(aware_problem, aware.states, aware.controls, aware.durations, runs=600, seed=1)
    mc_nominal = robustness(nominal_problem, nominal.states, nominal.controls, nominal.durations, ERRORS,
                            runs=600, seed=1)
    assert mc_aware.cvar_below_one and mc_aware.max_cvar < 1.0
    assert not mc_nominal.cvar_below_one and mc_nominal.max_cvar > 1.2
    assert mc_nominal.exceed_runs > 0.5 > mc_aware.exceed_runs


def test_zero_sigmas_give_the_exact_input_path(slope15):
    a = plan(Problem(slope15, START, GOAL), planner="RRT", time_limit=30.0, seed=4, first_solution=True)
    b = plan(slope15, START, GOAL, "RRT", uncertainty=InputUncertainty(), time_limit=30.0, seed=4, first_solution=True)   # plan()'s parts
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.controls, b.controls)


def test_aware_plan_on_a_ramp_whose_creases_cross_cells():
    terrain = Terrain.from_mesh(rotated_ramp(30.0), 0.1)
    start, goal = rotated_ramp_scenario(30.0)
    unc = InputUncertainty(slope=1.0, heading=3.0, mass=5.0, speed=0.05)
    problem = Problem(terrain, start, goal, uncertainty=unc)
    result = plan(problem, planner="RRT", time_limit=60.0, seed=2, first_solution=True)
    assert result.status == "Exact solution" and result.solved, result.message
    ver = problem.verify(result.states, result.controls, result.durations, dt=0.01)
    assert ver.passed
    rs, rb = _independent_check(problem, result, unc)
    assert rs < 1.0 and rb < 1.0
