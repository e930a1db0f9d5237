"""ompl_slip.planning.problem: one validated planning problem, and the re-simulation of any path against it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import ParameterError, PlanningError, PlanningOptions, Problem, RiskModel, Rover, UnknownNameError
from ompl_slip.planning.problem import DEFAULT_GOAL_TOLERANCE

START = (1.0, 1.0, 0.0)
GOAL = (8.0, 8.0)
W_TOP = 0.3 / 0.168          # wheel speed of the 0.3 m/s top speed, rad/s


def test_defaults_are_filled_in_once(flat_terrain):
    p = Problem(flat_terrain, [1, 1, 0], (8, 8), rover=None, risk=None)
    assert p.start == START and p.goal == GOAL          # floats
    with pytest.raises(ParameterError, match=r"goal must have 2 values"):  # a goal yaw: refused (#13.8)
        Problem(flat_terrain, START, (8, 8, 1.0))
    assert p.goal_tolerance == DEFAULT_GOAL_TOLERANCE == 0.5
    assert p.rover == Rover() and p.risk == RiskModel() and p.options == PlanningOptions()
    assert p.propagator == "ideal" and p.step_size == 0.25


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(start=(20.0, 1.0, 0.0)), PlanningError, r"start \(20, 1\) is outside the terrain's bounds"),
    (dict(goal=(8.0, math.nan)), ParameterError, "goal y must be a finite real number, got nan"),
    (dict(start=(1.0, 1.0)), ParameterError, "start must have 3 values"),
    (dict(goal_tolerance=0.0), ParameterError, "goal_tolerance"),
    (dict(propagator="fast"), UnknownNameError, "propagator"),
    (dict(rover="big"), ParameterError, "rover must be an ompl_slip.Rover"),
    (dict(terrain=3), ParameterError, "terrain must be an ompl_slip.Terrain or a path"),
])
def test_bad_parts_name_the_argument(flat_terrain, kwargs, error, match):
    args = dict(terrain=flat_terrain, start=START, goal=GOAL) | kwargs
    with pytest.raises(error, match=match):
        Problem(**args)


def test_of_takes_a_problem_or_its_parts_not_both(flat_terrain):
    p = Problem(flat_terrain, START, GOAL)
    assert Problem.of(p) is p
    assert Problem.of(p, goal_tolerance=None, rover=None) is p     # None means "not given"
    with pytest.raises(ParameterError, match="either a Problem or its parts.*start, rover"):
        Problem.of(p, START, rover=Rover())
    with pytest.raises(ParameterError, match="start and goal are needed"):
        Problem.of(flat_terrain, START)
    assert Problem.of(flat_terrain, START, GOAL, goal_tolerance=2.0).goal_tolerance == 2.0


def test_verify_a_straight_drive_on_level_ground(flat_terrain):
    # Both wheels at top speed for 4 s from (1, 1) facing +x: 0.3 m/s * 4 s = 1.2 m, to (2.2, 1).
    # Level ground: s = a5 = -0.0335 and beta = b5 = -0.0065 at any speed (tan 0 = 0), so with
    # alpha = 0.7 (bias 0.1 * phi(Phi^-1(0.7)) / 0.3 = 0.1 * 0.347693 / 0.3 = 0.115898):
    #   rho_s = 0.0335 / 0.1 + 0.115898 = 0.450898,  rho_beta = 0.0065 / 0.1 + 0.115898 = 0.180898.
    p = Problem(flat_terrain, START, (2.2, 1.0))
    states = np.array([START, (2.2, 1.0, 0.0)])
    controls, durations = np.array([[W_TOP, W_TOP]]), np.array([4.0])
    ver = p.verify(states, controls, durations, dt=0.05)
    assert ver.passed and ver.off_domain_samples == 0
    assert ver.max_rho_s == pytest.approx(0.450898, abs=1e-6)
    assert ver.max_rho_beta == pytest.approx(0.180898, abs=1e-6)
    assert ver.max_state_error < 1e-12 and ver.goal_distance < 1e-12
    traj = p.trajectory(states, controls, durations, dt=0.05)
    assert traj.x[-1] == pytest.approx(2.2, abs=1e-12) and np.all(traj.v == pytest.approx(0.3))
    # a wrong recorded end state shows up as the state error, 0.1 m here
    assert p.verify(np.array([START, (2.1, 1.0, 0.0)]), controls, durations).max_state_error == pytest.approx(0.1)


def test_verify_refuses_a_path_too_long_to_sample_before_any_work(flat_terrain):
    # Two controls of 300 000 s each at dt = 0.05 s: 2 * 300000 / 0.05 = 1.2e7 samples (+ 2 end
    # points) > MAX_SAMPLES = 1e7: one line naming durations, no 3 GiB allocation first. At
    # dt = 0.1 s the same path is 6e6 + 2 samples: allowed (not simulated here: only counted).
    from ompl_slip.motion import trajectory

    p = Problem(flat_terrain, START, GOAL)
    controls, durations = np.zeros((2, 2)), np.array([3e5, 3e5])
    with pytest.raises(ParameterError, match=r"durations: the path's 6e\+05 s would take 1.2e\+07 samples at dt=0.05 s"):
        p.verify(np.array([START] * 3), controls, durations, dt=0.05)
    trajectory._check_sample_count(durations, 0.1, None)       # 6e6 + 2 <= 1e7: no error
    with pytest.raises(ParameterError, match="1.2e\\+07 samples"):  # slip motion's steps too: + 2 * 3e5 / 0.1 = 6e6
        trajectory._check_sample_count(durations, 0.1, 0.1)


def test_goal_distance_and_metadata(flat_terrain):
    p = Problem(flat_terrain, START, GOAL)
    assert p.goal_distance(np.empty((0, 3))) == math.inf
    assert p.goal_distance(np.array([START, (5.0, 4.0, 0.0)])) == pytest.approx(5.0)   # 3-4-5 to (8, 8)
    with pytest.raises(ParameterError, match="no path to re-simulate"):
        p.verify(np.empty((0, 3)), np.empty((0, 2)), np.empty(0))
    meta = p.metadata()
    assert set(meta) == {"terrain", "start", "goal", "goal_tolerance_m", "propagator", "step_size_s", "rover",
                         "slip_model", "risk", "options"}
    assert meta["start"] == list(START) and meta["options"]["step_size"] == 0.25
