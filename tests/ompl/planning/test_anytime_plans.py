"""plan()'s anytime default against the paper's Algorithm 1 (first_solution=True), the early stop
within a tolerance of the bound, the unreachable goal, and what the record says (real OMPL RRT,
real meshes, every result re-checked on the source)."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest

from ompl_slip import plan
from ompl_slip.planning.anytime import STOP_FIRST, STOP_TOLERANCE, STOP_UNREACHABLE, UNREACHABLE, UNREACHABLE_MESSAGE, \
    AnytimeOptions
from ompl_slip.planning.problem import Problem

START, GOAL = (10.0, 3.0, math.pi / 2), (10.0, 17.0)
BUDGET = 2.5


@pytest.fixture(scope="module")
def pair(slope15):
    """The default with a 2.5 s budget and Algorithm 1, seed 1 (each in a fresh process: seeded RRT)."""
    return (plan(slope15, START, GOAL, seed=1, time_limit=BUDGET),
            plan(slope15, START, GOAL, seed=1, time_limit=BUDGET, first_solution=True))


def _exact_and_verified(r):
    assert r.status == "Exact solution" and r.solved
    ver = r.verify()                                     # re-simulated here, on the source mesh
    assert ver.passed and ver.max_rho_s < 1 and ver.max_rho_beta < 1 and ver.off_domain_samples == 0
    assert r.goal_distance <= r.problem.goal_tolerance * (1 + 1e-9)


def test_the_default_improves_on_the_first_solution(pair):
    default, first = pair
    _exact_and_verified(default)
    _exact_and_verified(first)
    assert default.duration_ratio < first.duration_ratio
    assert 1.0 <= default.duration_ratio < 1.5 < first.duration_ratio      # RRT's first path: ~3x
    rec = default.anytime
    assert rec.improvements > 0 and rec.time_to_first_s < rec.elapsed_s <= BUDGET + 1.0
    assert rec.final_duration_s == pytest.approx(default.duration, abs=1e-9)
    assert rec.final_ratio == pytest.approx(default.duration_ratio, abs=1e-12)
    d = [h[1] for h in rec.history]
    t = [h[0] for h in rec.history]
    assert d[0] == pytest.approx(rec.first_duration_s) and d[-1] == pytest.approx(default.duration)
    assert all(b < a for a, b in zip(d, d[1:])) and all(b >= a for a, b in zip(t, t[1:]))
    assert [c[0] for c in rec.candidates][:1] == ["planner"]


def test_first_solution_is_rrts_first_path(pair):
    """The same seed draws the same RRT path; Algorithm 1 returns it as it is, the default starts from it."""
    default, first = pair
    assert first.anytime.stop_reason == STOP_FIRST and first.anytime.improvements == 0
    assert first.optimization == {} and len(first.anytime.history) == 1
    assert default.anytime.first_duration_s == pytest.approx(first.duration, abs=1e-9)
    assert first.duration_ratio > 2.0


def test_the_json_records_what_the_budget_bought(pair, tmp_path):
    default, _ = pair
    default.to_json(tmp_path / "p.json")
    doc = json.loads((tmp_path / "p.json").read_text())
    a = doc["anytime"]
    assert a["budget_s"] == BUDGET and a["tolerance"] == 0.05
    assert a["time_to_first_s"] > 0 and a["first_duration_s"] > a["final_duration_s"] == doc["duration_s"]
    assert a["final_ratio"] == pytest.approx(doc["duration_ratio"]) and a["improvements"] > 0
    assert a["stop_reason"] in ("budget used", "within tolerance of the bound")
    assert a["history"][-1][1] == pytest.approx(doc["duration_s"]) and doc["verification"]["passed"]


def test_early_stop_within_the_tolerance(slope15):
    """A tolerance of 200 % (any path within 3x the bound is good enough): the first candidate
    (RRT's path re-timed, ~1.8x, or the bound's seed) already is, so a 60 s budget is left at once."""
    t0 = time.perf_counter()
    r = plan(slope15, START, GOAL, time_limit=60.0, isolate=False, anytime=AnytimeOptions(tolerance=2.0))
    assert time.perf_counter() - t0 < 30.0
    _exact_and_verified(r)
    assert r.anytime.stop_reason == STOP_TOLERANCE and r.duration_ratio <= 3.0
    assert r.anytime.elapsed_s < 30.0 and r.anytime.improvements == 0


def test_an_unreachable_goal_returns_at_once(crater):
    """(10, 10) on the crater floor: no chain of traversable cells reaches it from (10, 1), so the
    bound is infinite and the 60 s budget is not spent; no path, no planner ran."""
    t0 = time.perf_counter()
    r = plan(crater, (10.0, 1.0, math.pi / 2), (10.0, 10.0), time_limit=60.0, isolate=False)
    assert time.perf_counter() - t0 < 30.0
    assert r.status == UNREACHABLE and not r.solved and r.message == UNREACHABLE_MESSAGE
    assert r.anytime.stop_reason == STOP_UNREACHABLE and r.planner_ran == "none" and len(r.states) == 0
    assert r.duration_lower_bound_s == math.inf and math.isnan(r.duration_ratio)


def test_a_campaign_row_of_an_unreachable_case(crater):
    from ompl_slip.campaign.run import execute
    from ompl_slip.campaign.spec import RunSpec

    problem = Problem(crater, (10.0, 1.0, math.pi / 2), (10.0, 10.0))
    run = RunSpec.from_problem(problem, case="floor", case_index=0, run=0, site="crater", planner="RRT",
                               time_limit=60.0, seed=0)
    row = execute(run, crater).row
    assert row["status"] == UNREACHABLE and row["message"] == UNREACHABLE_MESSAGE and not row["solved"]
    assert row["stop_reason"] == STOP_UNREACHABLE and row["wall_time_s"] < 30.0


def test_an_incumbent_still_accepted_is_a_candidate(slope15, pair):
    """The default's own path given back as the incumbent: replayed through the step check from
    the start it is still accepted, so it is a candidate, and the result is never slower."""
    default, _ = pair
    r = plan(slope15, START, GOAL, time_limit=1.5, isolate=False,
             incumbent=(default.states, default.controls, default.durations))
    _exact_and_verified(r)
    names = dict(r.anytime.candidates)
    assert names["incumbent"] == pytest.approx(default.duration, rel=1e-6)
    assert r.duration <= default.duration + 1e-6
    np.testing.assert_allclose(r.states[0], START, atol=1e-12)


def test_first_solution_and_optimize_exclude_each_other(slope15):
    from ompl_slip import ParameterError

    with pytest.raises(ParameterError, match="first_solution=True keeps the planner's first path"):
        plan(slope15, START, GOAL, first_solution=True, optimize=1.0)
    with pytest.raises(ParameterError, match="anytime must be an AnytimeOptions"):
        plan(slope15, START, GOAL, anytime={"tolerance": 0.1})
