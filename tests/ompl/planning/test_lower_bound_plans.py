"""Every verified plan takes at least the lower bound (ompl_slip.safety.lower_bound against real OMPL
planners on the paper's scenario)."""

from __future__ import annotations

import math

import pytest

from ompl_slip import plan
from ompl_slip.safety.lower_bound import lower_bound

START = (10.0, 3.0, math.pi / 2)
GOAL = (10.0, 17.0)


@pytest.fixture(scope="module")
def bound(slope15):
    return lower_bound(slope15, START, GOAL, 0.5)


@pytest.mark.parametrize("name, seed", [("RRT", 1), ("RRT", 2), ("RRT", 3), ("SST", 1),
                                        ("EST", 1)])
def test_verified_plans_are_no_faster_than_the_bound(slope15, bound, name, seed):
    result = plan(slope15, START, GOAL, name, time_limit=8.0 if name == "SST" else 30.0, seed=seed, first_solution=True)
    assert result.status == "Exact solution", result.message
    assert result.verify(dt=0.01).passed
    assert result.duration >= bound.seconds > 60.0
    # and from every state of the path, the rest of the path is no faster than the cost-to-go
    elapsed = 0.0
    for k, state in enumerate(result.states[:-1]):
        assert result.duration - elapsed >= bound.cost_to_go(state[0], state[1]) - 1e-9
        elapsed += result.durations[k]


def test_plan_results_report_the_bound_and_the_ratio(slope15, bound, tmp_path):
    result = plan(slope15, START, GOAL, "RRT", time_limit=30.0, seed=1, first_solution=True)
    assert result.solved
    assert result.duration_lower_bound_s == bound.seconds
    assert result.duration_ratio == pytest.approx(result.duration / bound.seconds) and result.duration_ratio >= 1.0
    meta = result.metadata()
    assert meta["duration_lower_bound_s"] == bound.seconds and meta["duration_ratio"] == result.duration_ratio
    # an unsolved run has no ratio (null in JSON)
    unsolved = plan(slope15, START, GOAL, "RRT", time_limit=0.01, rover=result.problem.rover.with_mass(20.0), first_solution=True)
    assert not unsolved.solved and math.isnan(unsolved.duration_ratio)


def test_benchmark_runs_record_the_ratio(slope15, bound):
    from ompl_slip.ompl.benchmark.run import RUN_PROPERTIES, run_benchmark

    assert RUN_PROPERTIES["duration ratio REAL"] == "duration_ratio"
    res = run_benchmark(slope15, START, GOAL, ["RRT"], runs=2, time_limit=10.0, seed=3)
    for r in res.runs_of("RRT"):
        if r.solved:
            assert r.duration_ratio == pytest.approx(r.path_duration / bound.seconds)
    (summary,) = res.summary()
    assert summary.median_duration_ratio >= 1.0
    assert "duration / bound" in res.summary_table()


def test_cli_plan_prints_the_ratio(capsys):
    from ompl_slip.cli import main

    code = main(["plan", "--scenario", "slope15", "--seed", "1", "--time", "2"])
    out = capsys.readouterr().out
    assert code == 0
    line = next(ln for ln in out.splitlines() if ln.startswith("duration / bound"))
    ratio = float(line.split(":")[1].split()[0])
    assert ratio >= 1.0 and "no safe path is faster than" in line
