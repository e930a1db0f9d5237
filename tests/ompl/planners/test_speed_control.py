"""The "safe_speed" control mode (ompl_slip.ompl.planners.speed_control) with OMPL's native planners."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import ParameterError, PlanningOptions, Rover, plan
from ompl_slip.errors import UnknownNameError
from ompl_slip.planning.steering import heading_speed_cap

START = (10.0, 3.0, math.pi / 2)
GOAL = (10.0, 17.0)


@pytest.mark.parametrize("name", ["RRT", "EST"])
def test_safe_speed_plans_report_wheel_speeds_and_verify(slope15, name):
    result = plan(slope15, START, GOAL, name, seed=1, time_limit=30.0,
                  options=PlanningOptions(control="safe_speed"), first_solution=True)
    assert result.status == "Exact solution" and result.solved, result.message
    ver = result.verify(dt=0.01)
    assert ver.passed and ver.max_state_error < 1e-9 and ver.goal_distance <= 0.5
    rover = Rover()
    # the outputs hold wheel speeds in rad/s, inside the rover's limits, not the (f, c) pairs
    assert np.all(result.controls >= rover.omega_min) and np.all(result.controls <= rover.omega_max)
    assert result.controls.max() > 1.0                      # f and c never exceed 1
    # each forward speed is at most the top safe speed at its start heading (the cap)
    cap = heading_speed_cap(slope15, rover, result.problem.slip_model, result.problem.risk)
    v = 0.5 * rover.wheel_radius * result.controls.sum(axis=1)
    caps = np.array([cap(x, y, yaw) for x, y, yaw in result.states[:-1]])
    assert np.all(v <= caps * (1.0 + 1e-12))


def test_the_papers_wheel_speed_control_is_the_default():
    assert PlanningOptions().control == "wheels"


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(control="throttle"), UnknownNameError, "unknown control 'throttle'; valid: wheels, safe_speed"),
    (dict(speed_fraction_low=1.0), ParameterError, r"speed_fraction_low must lie in \[0, 1\)"),
    (dict(speed_fraction_low=-0.1), ParameterError, "speed_fraction_low must be a probability"),
])
def test_bad_control_options(kwargs, error, match):
    with pytest.raises(error, match=match):
        PlanningOptions(**kwargs)
