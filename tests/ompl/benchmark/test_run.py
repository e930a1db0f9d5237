"""ompl_slip.ompl.benchmark.run: OMPL's Benchmark log -> OMPL's own reader -> Planner Arena's SQLite.

One small problem (an 8 deg plane, 8 m x 8 m; the rover climbs 6 m) benchmarked once per module
with a native planner (RRT) and one of this package's Python planners (PDST), 2 runs each
(about 0.2 s in all). The database is made by ``ompl.tools.readBenchmarkLog`` and queried with
sqlite3 directly, never through this package.
"""

from __future__ import annotations

import gc
import math
import sqlite3

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from ompl_slip import Terrain  # noqa: E402
from ompl_slip.errors import ParameterError, PlanningError, UnknownNameError  # noqa: E402
from ompl_slip.ompl.benchmark.run import (  # noqa: E402
    RUN_PROPERTIES,
    BenchmarkResult,
    run_benchmark,
)
from ompl_slip.ompl.planning.registry import planner_names  # noqa: E402
from ompl_slip.plotting import plot_benchmark  # noqa: E402

SLOPE_DEG = 8.0
CELL = 0.1
START = (4.0, 1.0, math.pi / 2)
GOAL = (4.0, 7.0)
PLANNERS = ("RRT", "PDST")
RUNS = 2
TIME_LIMIT = 1.0


def plane_terrain() -> Terrain:
    """z = tan(8 deg) * y over [0, 8]^2 at 0.1 m cells (rising in +y)."""
    n = 80
    y = (np.arange(n) + 0.5) * CELL
    z = np.tile((math.tan(math.radians(SLOPE_DEG)) * y)[:, None], (1, n))
    return Terrain.from_heightmap(z, CELL, source="plane8")


@pytest.fixture(scope="module")
def terrain() -> Terrain:
    return plane_terrain()


@pytest.fixture(scope="module")
def bench(terrain, tmp_path_factory):
    """(result, log path, db path) of the module's benchmark."""
    d = tmp_path_factory.mktemp("bench")
    log_path, db_path = d / "run.log", d / "run.db"
    result = run_benchmark(terrain, START, GOAL, PLANNERS, runs=RUNS, time_limit=TIME_LIMIT,
                           seed=4, log_path=log_path, db_path=db_path, name="plane8_test")
    gc.collect()
    return result, log_path, db_path


def query(db, sql, *args):
    con = sqlite3.connect(db)
    try:
        return con.execute(sql, args).fetchall()
    finally:
        con.close()


def test_log_is_ompls_format_with_our_properties(bench):
    result, log_path, _ = bench
    text = log_path.read_text()
    assert text.startswith("OMPL version ")
    assert "Experiment plane8_test\n" in text
    assert f"{RUNS} runs per planner\n" in text
    assert "\n2 planners\n" in text
    # every planner block lists our property names among its per-run properties
    blocks = text.split("\ncontrol_")[1:]
    assert [b.splitlines()[0] for b in blocks] == ["RRT", "pyPDST"]
    for block in blocks:
        names = block.split(" properties for each run\n", 1)[1].split(f"\n{RUNS} runs\n", 1)[0].splitlines()
        for prop in RUN_PROPERTIES:
            assert prop in names
        assert "ompl_slip.implementation = " in block


def test_round_trip_sqlite_has_planners_runs_and_properties(bench):
    result, _, db = bench
    rows = query(db, "SELECT plannerConfigs.name, COUNT(*) FROM runs JOIN plannerConfigs "
                     "ON runs.plannerid = plannerConfigs.id GROUP BY plannerConfigs.name ORDER BY 1")
    assert rows == [("control_RRT", RUNS), ("control_pyPDST", RUNS)]
    columns = {c[1] for c in query(db, "PRAGMA table_info(runs)")}
    assert set(RUN_PROPERTIES.values()) <= columns
    assert {"time", "solved", "status", "graph_states"} <= columns
    exp = query(db, "SELECT name, runcount, timelimit, alpha, mass, propagator, user_seed FROM experiments")
    assert exp == [("plane8_test", RUNS, TIME_LIMIT, 0.7, 50.0, "ideal", 4)]
    # the views ompl_benchmark_statistics computes are there too
    assert len(query(db, "SELECT * FROM bestPlannerConfigs")) == len(PLANNERS)


def test_database_values_match_the_result(bench):
    result, _, db = bench
    rows = query(db, "SELECT plannerConfigs.name, solved, max_rho_s, max_rho_beta, path_duration, "
                     "slope_top_speed, verify_passed FROM runs JOIN plannerConfigs "
                     "ON runs.plannerid = plannerConfigs.id ORDER BY runs.id")
    assert len(rows) == len(result.records) == len(PLANNERS) * RUNS
    for rec, row in zip(result.records, rows):
        assert row[0] == "control_" + rec.planner_ran
        assert bool(row[1]) == rec.solved
        assert row[2:6] == pytest.approx((rec.max_rho_s, rec.max_rho_beta, rec.path_duration,
                                          rec.slope_top_speed), rel=1e-12)
        assert bool(row[6]) == rec.verify_passed


def test_every_exact_solution_passes_verification(bench):
    result, _, _ = bench
    solved = [r for r in result.records if r.solved]
    assert solved, "the 8 deg plane is easy: at least one run must solve"
    for r in solved:
        assert r.verify_passed is True
        assert r.max_rho_s < 1.0 and r.max_rho_beta < 1.0
        assert r.path_duration > 0.0
        # the whole plane is sloped, so there is a top speed on slopes, within the rover's 0.3 m/s
        assert 0.0 < r.slope_top_speed <= 0.3 + 1e-12


def test_records_and_summary(bench):
    result, _, _ = bench
    assert isinstance(result, BenchmarkResult)
    assert result.planners == PLANNERS
    assert [(r.planner, r.run) for r in result.records] == [(p, j) for p in PLANNERS for j in range(RUNS)]
    assert {r.implementation for r in result.runs_of("RRT")} == {"native"}
    assert {r.implementation for r in result.runs_of("PDST")} == {"python"}
    for s in result.summary():
        runs = result.runs_of(s.planner)
        ok = [r for r in runs if r.solved]
        assert s.runs == RUNS and s.solved == len(ok)
        assert s.success_rate == len(ok) / RUNS
        if ok:
            assert s.median_time == pytest.approx(float(np.median([r.time for r in ok])))
            assert s.max_rho_s == max(r.max_rho_s for r in ok)
    table = result.summary_table()
    assert table.splitlines()[0].startswith("planner")
    assert all(p in table for p in PLANNERS)


def test_plot_shows_the_summary(bench):
    result, _, _ = bench
    out = plot_benchmark(result)
    assert out["success"] == [100.0 * s.success_rate for s in result.summary()]
    assert [b.get_height() for b in out["bars"]] == pytest.approx(out["success"])
    assert out["times"][0] == [r.time for r in result.runs_of("RRT") if r.solved]
    assert len(out["axes"]) == 3


@pytest.mark.parametrize("kwargs, error, match", [
    ({"planners": ["RRT", "NOPE"]}, UnknownNameError, "unknown planner 'NOPE'; valid: " + ", ".join(planner_names())),
    ({"planners": []}, ParameterError, "at least one planner"),
    ({"planners": ["RRT", "RRT"]}, ParameterError, "RRT listed more than once"),
    ({"runs": 0}, ParameterError, "runs must be an integer >= 1"),
    ({"time_limit": 0.0}, ParameterError, "time_limit must be > 0"),
    ({"memory_limit": -1.0}, ParameterError, "memory_limit must be > 0"),
    ({"propagator": "euler"}, UnknownNameError, "unknown propagator 'euler'"),
    ({"db_path": "x.db"}, ParameterError, "db_path needs log_path"),
    ({"name": "two words"}, ParameterError, "without spaces"),
    ({"log_path": "/no/such/dir/run.log"}, ParameterError, "no such directory"),
])
def test_bad_input(terrain, kwargs, error, match):
    args = dict(planners=["RRT"], runs=1, time_limit=0.5)
    args.update(kwargs)
    with pytest.raises(error, match=match):
        run_benchmark(terrain, START, GOAL, **args)


def test_goal_off_the_terrain(terrain):
    with pytest.raises(PlanningError, match="goal .* outside the terrain's bounds"):
        run_benchmark(terrain, START, (4.0, 9.0), ["RRT"], runs=1, time_limit=0.5)


def test_progress_reports_every_run(terrain):
    seen = []
    run_benchmark(terrain, START, GOAL, ["RRT"], runs=3, time_limit=TIME_LIMIT, progress=seen.append)
    gc.collect()
    assert [(p.finished, p.run, p.done) for p in seen] == [
        (False, 0, 0), (True, 0, 1), (False, 1, 1), (True, 1, 2), (False, 2, 2), (True, 2, 3)]
    assert all(p.total == 3 and p.runs_per_planner == 3 and p.planner == "RRT" for p in seen)
