"""Every verified plan takes at least the lower bound (ompl_slip.lower_bound against real OMPL
planners on the paper's scenario)."""

from __future__ import annotations

import math

import pytest

from ompl_slip import plan
from ompl_slip.lower_bound import lower_bound

START = (10.0, 3.0, math.pi / 2)
GOAL = (10.0, 17.0)


@pytest.fixture(scope="module")
def bound(slope15):
    return lower_bound(slope15, START, GOAL, 0.5)


@pytest.mark.parametrize("name, seed", [("RRT", 1), ("RRT", 2), ("RRT", 3), ("SST", 1),
                                        ("EST", 1)])
def test_verified_plans_are_no_faster_than_the_bound(slope15, bound, name, seed):
    result = plan(slope15, START, GOAL, name, time_limit=8.0 if name == "SST" else 30.0, seed=seed)
    assert result.status == "Exact solution", result.message
    assert result.verify(dt=0.01).passed
    assert result.duration >= bound.seconds > 60.0
    # and from every state of the path, the rest of the path is no faster than the cost-to-go
    elapsed = 0.0
    for k, state in enumerate(result.states[:-1]):
        assert result.duration - elapsed >= bound.cost_to_go(state[0], state[1]) - 1e-9
        elapsed += result.durations[k]
