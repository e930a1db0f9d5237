"""The campaign engine on a real Dask LocalCluster (2 worker processes on 127.0.0.1, no
dashboard): the same paths as the in-process path for the same seeds, one row per run, a killed
worker's run recorded and retried, a run past its limit killed, an interrupted campaign resumed.

The problem is small and fast: an 8 m x 8 m plane rising 8 deg in +y at 0.25 m cells, RRT from
(4, 1) facing up to (4, 7) (a few hundredths of a second per solve); most of a run's ~1 s is the
fresh process starting.
"""

from __future__ import annotations

import csv
import functools
import math
import os
import signal

import numpy as np
import pytest

from ompl_slip import Rover, RiskModel, plan
from ompl_slip.campaign import Campaign, Site, run_campaign
from ompl_slip.pose import Pose
from ompl_slip.campaign.engine import execute_runs, open_executor
from ompl_slip.campaign.run import run_fresh
from ompl_slip.campaign.table import COLUMNS, journal_path, read_rows

START, GOAL = Pose.degrees(4.0, 1.0, 90.0), (4.0, 7.0)   # the site's start as a campaign file gives it


@pytest.fixture(scope="module")
def cluster():
    """One embedded LocalCluster of 2 worker processes for the whole module."""
    ex = open_executor("dask", workers=2)
    assert ex.name == "dask" and ex.workers == 2 and ex.dashboard_link is None
    yield ex
    ex.close()


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    y = (np.arange(32) + 0.5) * 0.25
    path = tmp_path_factory.mktemp("plane") / "plane.npy"
    np.save(path, np.tile(math.tan(math.radians(8.0)) * y[:, None], (1, 32)))
    return Site(name="plane", file=str(path), cell_size=0.25, start=START, goal=GOAL)


def _campaign(site, **kw) -> Campaign:
    kw.setdefault("time_limit", 5.0)
    kw.setdefault("first_solution", kw.get("optimize", 0.0) == 0.0)   # Algorithm 1: seeded paths compared
    return Campaign(sites=(site,), **kw)


def test_same_paths_as_the_in_process_path(cluster, site):
    """Seeds 3 and 4 at 50 and 80 kg on the cluster give exactly the states and durations that
    ompl_slip.plan gives here for the same seeds."""
    c = _campaign(site, masses=(50.0, 80.0), seeds=(3, 4))
    problems = c.load_sites()
    runs = c.runs(problems)
    out = execute_runs(runs, {"plane": problems["plane"].terrain}, cluster, keep_paths=True)
    assert len(out) == 4
    terrain = problems["plane"].terrain
    for run in runs:
        o = out[run.run_id]
        assert o.row["status"] == "Exact solution" and o.row["solved"] and o.row["fresh_rng"]
        assert o.row["worker"].startswith("tcp://127.0.0.1:")
        ref = plan(terrain, run.start, run.goal, "RRT", rover=Rover(mass=run.rover.mass),
                   risk=RiskModel(alpha=0.7), time_limit=5.0, seed=run.seed, first_solution=True)
        assert ref.solved
        np.testing.assert_array_equal(o.states, ref.states)
        np.testing.assert_array_equal(o.durations, ref.durations)
        assert o.row["duration_s"] == pytest.approx(ref.duration, abs=1e-9)
    # seeds 3 and 4 at the same mass differ (on this gentle plane the step check accepts the same
    # motions at 50 and 80 kg, so one seed gives one path at both masses)
    same_mass = [r for r in runs if r.rover.mass == runs[0].rover.mass]
    assert len({r.seed for r in same_mass}) == 2
    a, b = (out[r.run_id].states for r in same_mass)
    assert not np.array_equal(a, b)


def test_one_row_per_run_csv_and_parquet(cluster, site, tmp_path):
    c = _campaign(site, masses=(50.0, 80.0), seeds=(0, 1))
    res = run_campaign(c, tmp_path / "runs.csv", executor=cluster)
    with open(tmp_path / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(COLUMNS)
    ids = [r.run_id for r in c.runs(c.load_sites())]
    assert [r["run_id"] for r in rows] == ids                 # one row per run, in run order
    assert {r["status"] for r in rows} == {"Exact solution"} and {r["verified"] for r in rows} == {"True"}
    assert {r["attempts"] for r in rows} == {"1"} and {r["mass_kg"] for r in rows} == {"50.0", "80.0"}
    assert all(float(r["max_rho_s"]) < 1 and float(r["max_rho_beta"]) < 1 for r in rows)
    for r in rows:   # the case's certified bound, once per case: no safe path is faster than it
        bound, duration = float(r["duration_lower_bound_s"]), float(r["duration_s"])
        assert 0.0 < bound <= duration and float(r["duration_ratio"]) == duration / bound
    assert len({r["duration_lower_bound_s"] for r in rows if r["mass_kg"] == "50.0"}) == 1
    assert not journal_path(tmp_path / "runs.csv").exists()
    assert res.resumed == 0 and [s.n_solved for s in res.stats] == [2, 2]
    assert "| plane m=50 a=0.7 RRT " in res.summary_table()
    pq = pytest.importorskip("pyarrow.parquet")
    assert pq.read_table(tmp_path / "runs.parquet").column("run_id").to_pylist() == ids


def test_optimised_runs_report_the_optimiser_and_share_one_terrain(cluster, site, tmp_path):
    # two sites on the same file (different goals): one terrain, scattered once; optimize=2
    # gives rows with the optimiser's record, every path still verified and above the bound
    from dataclasses import replace

    other = replace(site, name="plane-short", goal=(4.0, 6.0))
    c = Campaign(sites=(site, other), time_limit=3.0, optimize=2.0, seeds=(0,))
    problems = c.load_sites()
    assert problems["plane"].terrain is problems["plane-short"].terrain
    run_campaign(c, tmp_path / "runs.csv", executor=cluster)
    rows = read_rows(tmp_path / "runs.csv")
    assert all(r["run_id"].endswith("/t3/o2/s0") for r in rows) and len(rows) == 2
    for r in rows:
        assert r["solved"] and r["verified"] and r["optimize_s"] == 2.0
        # shortcuts, unless a seed was already within 5 % of the bound (on this plane it can be)
        assert r["shortcut_attempts"] >= 1 or r["stop_reason"] == "within tolerance of the bound"
        assert 0.0 < r["optimize_time_s"] <= 2.0 + 1.0 and r["time_to_first_s"] > 0.0
        # the optimiser keeps a path only if it is faster: after <= re-timed <= planned
        assert r["duration_s"] <= r["retimed_duration_s"] + 1e-9 <= r["planned_duration_s"] + 2e-9
        assert r["duration_lower_bound_s"] <= r["duration_s"]


def test_optimize_needs_the_ideal_propagator():
    from ompl_slip import ParameterError

    with pytest.raises(ParameterError, match=r"optimize needs propagators \['ideal'\]"):
        Campaign(sites=(Site(name="s", scenario="slope15"),), propagators=("slip",), optimize=5.0)
    with pytest.raises(ParameterError, match="optimize"):
        Campaign(sites=(Site(name="s", scenario="slope15"),), optimize=-1.0)


def die_once(marker: str, seed: int, run, terrain, keep_path):
    """Kill this Dask worker (SIGKILL) the first time it gets the run of ``seed``."""
    if run.seed == seed and not os.path.exists(marker):
        with open(marker, "w"):
            pass
        os.kill(os.getpid(), signal.SIGKILL)
    return run_fresh(run, terrain, keep_path)


def test_a_killed_workers_run_is_recorded_and_retried(cluster, site, tmp_path):
    marker = str(tmp_path / "killed")
    c = _campaign(site, seeds=(0, 1, 2))
    res = run_campaign(c, tmp_path / "runs.csv", executor=cluster,
                       task=functools.partial(die_once, marker, 1))
    assert os.path.exists(marker)                              # the worker really was killed
    rows = {r["seed"]: r for r in read_rows(tmp_path / "runs.csv")}
    assert sorted(rows) == [0, 1, 2]                           # no row lost
    killed = rows[1]
    assert killed["status"] == "Exact solution" and killed["attempts"] == 2
    assert killed["failure"].startswith("attempt 1: its Dask worker died")
    for seed in (0, 2):   # a run that was queued on the killed worker (Dask assigns up to
        other = rows[seed]  # worker-saturation x threads) dies with it and is retried the same way
        assert other["status"] == "Exact solution"
        assert (other["attempts"] == 1 and other["failure"] is None) or (
            other["attempts"] == 2 and other["failure"].startswith("attempt 1: its Dask worker died"))
    assert [s.n_solved for s in res.stats] == [3]


def test_a_run_past_its_limit_is_killed_retried_and_recorded(cluster, site, tmp_path):
    """timeout = time limit 0.05 s + margin 0: the run's process cannot even start in time."""
    c = _campaign(site, seeds=(0,), time_limit=0.05, timeout_margin=0.0)
    res = run_campaign(c, tmp_path / "runs.csv", executor=cluster)
    (row,) = res.rows
    assert row["status"] == "failed" and row["attempts"] == 2 and not row["solved"]
    assert row["failure"].count("hung: still running 0.05 s after it started") == 2
    assert read_rows(tmp_path / "runs.csv")[0]["failure"] == row["failure"]


def test_an_interrupted_campaign_resumes_without_repeating_runs(cluster, site, tmp_path):
    out = tmp_path / "runs.csv"
    c = _campaign(site, seeds=(0, 1, 2, 3))

    def interrupt(p):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(c, out, executor=cluster, progress=interrupt)
    (first,) = read_rows(out)                                  # the one finished row was kept
    assert journal_path(out).exists()
    seen = []
    res = run_campaign(c, out, executor=cluster, progress=seen.append)
    assert res.resumed == 1 and len(seen) == 3 and seen[0].done == 2 and seen[-1].done == 4
    rows = {r["run_id"]: r for r in read_rows(out)}
    same = {k: repr(v) for k, v in first.items()}                 # repr: nan == nan
    assert len(rows) == 4 and {k: repr(v) for k, v in rows[first["run_id"]].items()} == same
    assert {r["status"] for r in rows.values()} == {"Exact solution"}
    again = run_campaign(c, out, executor=cluster)
    assert again.resumed == 4 and [r["started_utc"] for r in again.rows] == [r["started_utc"] for r in res.rows]


def test_auto_is_local_threads_without_dask(monkeypatch):
    from ompl_slip import ParameterError, UnknownNameError
    from ompl_slip.campaign import engine

    monkeypatch.setattr(engine, "dask_available", lambda: False)
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    with engine.open_executor("auto", workers=3) as ex:
        assert ex.name == "local" and ex.workers == 3
    with pytest.raises(ParameterError, match=r"needs dask.distributed: pip install 'ompl-slip\[campaign\]'"):
        engine.open_executor("dask")
    with pytest.raises(ParameterError, match="a scheduler address needs the dask executor"):
        engine.open_executor("local", scheduler="tcp://127.0.0.1:1")
    with pytest.raises(UnknownNameError, match="unknown executor 'ray'; valid: auto, dask, local"):
        engine.open_executor("ray")
    with pytest.raises(ParameterError, match="workers must be an integer >= 1"):
        engine.open_executor("local", workers=0)
