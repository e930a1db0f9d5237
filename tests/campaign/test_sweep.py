"""ompl_slip.campaign.sweep: the statistics by hand, summaries, validation, reproducible seeded runs."""

from __future__ import annotations

import math
import pickle
from dataclasses import astuple, fields

import numpy as np
import pytest

from ompl_slip import ParameterError, PlanningError, Terrain, UnknownNameError
from ompl_slip.campaign import CampaignResult
from ompl_slip.campaign.sweep import (RAMP_SLOPE, Case, RunMetrics, RunResult, alpha_cases, default_workers,
                             mass_cases, ramp_band, run_sweep, summarize, trajectory_metrics)
from ompl_slip.motion.trajectory import Trajectory


def _trajectory(**arrays) -> Trajectory:
    n = len(arrays["t"])
    base = {f.name: np.zeros(n) for f in fields(Trajectory)}
    base.update({k: np.asarray(v, dtype=float) for k, v in arrays.items()})
    base["segment"] = np.zeros(n, dtype=int)
    return Trajectory(**base)


def test_metrics_by_hand():
    """Seven samples; the one at t = 4 is repeated (a segment boundary), so it weighs nothing.

    weights (time to the next sample): 1 1 1 1 0 1 0; ramp (|gamma| = 0.2 rad > 1 deg): samples 2..5,
    ramp time 1 + 1 + 0 + 1 = 3 s; mean v there (0.1 + 0.15 + 0 x 0.2 + 0.05) / 3 = 0.1; mean psi
    (0.5 + 0.7 + 0 x 0.7 + 0.2) / 3 = 1.4 / 3; top v there 0.2 (the segment's end still counts);
    level samples 0, 1, 6: median rho_s 0.45, rho_beta 0.18.
    """
    g = 0.2
    traj = _trajectory(t=[0, 1, 2, 3, 4, 4, 5], gamma=[0, 0, g, -g, g, g, 0],
                       v=[0.3, 0.3, 0.1, 0.15, 0.2, 0.05, 0.25], psi=[0, 0, 0.5, 0.7, 0.7, 0.2, 0],
                       rho_s=[0.45, 0.45, 0.9, 0.95, 0.8, 0.7, 0.45],
                       rho_beta=[0.18, 0.18, 0.99, 0.5, 0.6, 0.7, 0.18])
    m = trajectory_metrics(traj)
    assert m.duration == 5.0 and m.ramp_time == 3.0
    assert m.ramp_top_speed == 0.2 and m.top_speed == 0.3
    assert m.ramp_mean_speed == pytest.approx(0.1, abs=1e-15)
    assert m.ramp_mean_psi == pytest.approx(1.4 / 3, abs=1e-15)
    assert m.max_rho_s == 0.95 and m.max_rho_beta == 0.99
    assert m.flat_rho_s == 0.45 and m.flat_rho_beta == 0.18


def test_metrics_without_ramp_or_level_ground():
    flat = trajectory_metrics(_trajectory(t=[0, 1], gamma=[0, 0], v=[0.3, 0.3], rho_s=[0.4, 0.4]))
    assert math.isnan(flat.ramp_top_speed) and math.isnan(flat.ramp_mean_psi) and flat.ramp_time == 0.0
    steep = trajectory_metrics(_trajectory(t=[0, 1], gamma=[0.1, 0.1], v=[0.1, 0.1]))
    assert math.isnan(steep.flat_rho_s) and steep.ramp_top_speed == 0.1
    just_under = trajectory_metrics(_trajectory(t=[0, 1], gamma=[RAMP_SLOPE, RAMP_SLOPE], v=[0.1, 0.1]))
    assert math.isnan(just_under.ramp_top_speed)   # "on the ramp" is strictly steeper than 1 deg
    with pytest.raises(ParameterError, match="no samples"):
        trajectory_metrics(_trajectory(t=[]))


def _run(case, run, duration, solved=True, solve_time=1.0):
    metrics = RunMetrics(duration=duration, ramp_time=1.0, ramp_top_speed=duration / 1000,
                         ramp_mean_speed=0.05, ramp_mean_psi=0.5, max_rho_s=0.9, max_rho_beta=0.95,
                         flat_rho_s=0.45, flat_rho_beta=0.18, top_speed=0.3)
    return RunResult(case=case, case_index=0, run=run, seed=run, status="Exact solution" if solved else "Timeout",
                     solved=solved, planner_ran="RRT", implementation="native", solve_time=solve_time,
                     wall_time=2.0, message="", states=np.zeros((2, 3)), controls=np.zeros((1, 2)),
                     durations=np.array([duration]), trajectory=None, metrics=metrics if solved else None)


def test_summary_medians_and_representative():
    case = Case("c")
    runs = [_run(case, 0, 300.0), _run(case, 1, 100.0), _run(case, 2, 200.0, solve_time=3.0),
            _run(case, 3, 400.0), _run(case, 4, math.nan, solved=False, solve_time=30.0)]
    s = summarize(case, runs[::-1])
    assert [r.run for r in s.runs] == [0, 1, 2, 3, 4]
    assert s.n_solved == 4 and s.n_runs == 5
    assert s.solve_time == 1.0                          # median of 1, 1, 3, 1, 30 over all runs
    assert s.duration == 250.0                          # median of the solved runs' durations
    assert s.ramp_top_speed == pytest.approx(0.25)
    assert s.representative.run == 2                    # durations 100 200 300 400: lower median 200
    assert s.planners_ran == ("RRT (native)",)
    none = summarize(case, [_run(case, 0, math.nan, solved=False)])
    assert none.representative is None and math.isnan(none.duration) and none.n_solved == 0


def test_cases_of_the_paper():
    assert [(c.alpha, c.mass) for c in alpha_cases()] == [(0.5, 50.0), (0.7, 50.0), (0.9, 50.0), (0.95, 50.0)]
    assert [(c.alpha, c.mass) for c in mass_cases()] == [(0.7, 20.0), (0.7, 40.0), (0.7, 60.0), (0.7, 80.0)]
    c = Case("x", alpha=0.9, mass=80.0)
    assert c.rover().mass == 80.0 and c.risk().alpha == 0.9 and c.risk().sigma_s == 0.1
    assert 1 <= default_workers() <= 2


@pytest.mark.parametrize("kwargs, match", [
    ({"alpha": 1.0}, "alpha must lie in the open interval"),
    ({"mass": 0.0}, "mass must be > 0"),
    ({"time_limit": -1.0}, "time_limit must be > 0"),
    ({"planner": None}, "planner must be a registry name"),
])
def test_case_validates(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Case("bad", **kwargs)


def test_ramp_band_of_slope15(slope15):
    y0, y1 = ramp_band(slope15)
    assert y0 == pytest.approx(6.0, abs=0.1 + 1e-9) and y1 == pytest.approx(14.0, abs=0.1 + 1e-9)
    assert ramp_band(Terrain.from_heightmap(np.zeros((4, 4)), 1.0)) is None


@pytest.fixture(scope="module")
def plane():
    """An 8 deg plane rising in +y, 8 m x 8 m at 0.25 m: RRT crosses it in well under a second."""
    y = (np.arange(32) + 0.5) * 0.25
    return Terrain.from_heightmap(np.tile(math.tan(math.radians(8.0)) * y[:, None], (1, 32)), 0.25)


def test_run_sweep_validates(plane):
    problem = dict(scenario=None, terrain=plane, start=(4, 1, math.pi / 2), goal=(4, 7))
    with pytest.raises(UnknownNameError, match="unknown planner 'RTT'; valid: RRT, KPIECE1"):
        run_sweep([Case("x", planner="RTT")], **problem)
    with pytest.raises(UnknownNameError, match="unknown propagator 'euler'; valid: ideal, slip"):
        run_sweep([Case("x", propagator="euler")], **problem)
    with pytest.raises(ParameterError, match="runs must be an integer >= 1"):
        run_sweep([Case("x")], runs=0, **problem)
    with pytest.raises(ParameterError, match="cases must not be empty"):
        run_sweep([], **problem)
    with pytest.raises(ParameterError, match="two cases are labelled 'x'"):
        run_sweep([Case("x"), Case("x", mass=80.0)], **problem)
    with pytest.raises(PlanningError, match=r"start \(40, 1\) is outside the terrain's bounds"):
        run_sweep([Case("x")], **{**problem, "start": (40, 1, 0)})
    with pytest.raises(ParameterError, match="needs a scenario name, or terrain, start and goal"):
        run_sweep([Case("x")], scenario=None, terrain=plane)
    with pytest.raises(UnknownNameError, match="unknown scenario 'moon'"):
        run_sweep([Case("x")], scenario="moon")


def test_seeded_runs_are_reproducible_and_small(plane):
    """Seeds base_seed + k; each run in a fresh process, so the same seeds give the same paths."""
    seen = []
    problem = dict(scenario=None, terrain=plane, start=(4, 1, math.pi / 2), goal=(4, 7), runs=2,
                   base_seed=5)
    a = run_sweep([Case("x", time_limit=10.0)], progress=seen.append, first_solution=True, **problem)
    b = run_sweep([Case("x", time_limit=10.0)], first_solution=True, **problem)
    assert [p.done for p in seen] == [1, 2] and all(p.total == 2 for p in seen)
    ra, rb = a.cases[0].runs, b.cases[0].runs
    assert [r.seed for r in ra] == [5, 6] and a.base_seed == 5 and a.runs == 2
    for x, y in zip(ra, rb):
        assert x.solved and y.solved and x.implementation == "native"
        np.testing.assert_array_equal(x.states, y.states)
        np.testing.assert_array_equal(x.durations, y.durations)
        np.testing.assert_equal(astuple(x.metrics), astuple(y.metrics))   # NaN == NaN here
        assert not any(isinstance(v, Terrain) for v in vars(x).values())
        assert len(pickle.dumps(x)) < 200_000          # no terrain inside
    assert not np.array_equal(ra[0].states, ra[1].states)  # different seeds, different paths
    # a sweep is a campaign on one site: its table rows and case statistics are the campaign's
    assert isinstance(a, CampaignResult) and a.scenario == a.campaign.sites[0].name == "heightmap array 32x32"
    assert [row["seed"] for row in a.rows] == [5, 6] and {row["case"] for row in a.rows} == {"x"}
    assert [st.n_solved for st in a.stats] == [c.n_solved for c in a.cases] == [2]
    assert [row["duration_s"] for row in a.rows] == pytest.approx([r.duration for r in ra], abs=1e-9)
    assert a.start == (4.0, 1.0, math.pi / 2) and a.goal == (4.0, 7.0) and a.goal_tolerance == 0.5


def test_a_sweep_under_declared_input_errors(plane):
    """Issue 21's errors in a sweep: the case with errors plans and verifies under them (the
    verification's risk is the CVaR over the errors' box, below 1 on the whole path), and its
    row records them; the exact case has empty sigma columns. Its duration is never below the
    exact-input lower bound (lower_bound with errors under the ideal motion is at least that)."""
    from ompl_slip import InputUncertainty, Problem

    errors = InputUncertainty(slope=2.0, mass=10.0)
    res = run_sweep([Case("exact", time_limit=5.0), Case("errors", time_limit=5.0, uncertainty=errors)],
                    scenario=None, terrain=plane, start=(4, 1, math.pi / 2), goal=(4, 7), runs=1,
                    executor="local", workers=2, first_solution=True)
    exact_row, errors_row = res.rows
    assert exact_row["solved"] and errors_row["solved"] and errors_row["verified"]
    assert exact_row["slope_sigma_deg"] is None and (errors_row["slope_sigma_deg"], errors_row["mass_sigma_kg"]) == (2.0, 10.0)
    assert errors_row["max_rho_s"] < 1 and errors_row["max_rho_beta"] < 1
    run = res.cases[1].runs[0]
    problem = Problem(plane, (4, 1, math.pi / 2), (4, 7), uncertainty=errors)
    again = problem.verify(run.states, run.controls, run.durations)
    assert again.passed and again.max_rho_s == pytest.approx(errors_row["max_rho_s"], abs=1e-9)
    assert run.duration >= problem.lower_bound().seconds >= Problem(plane, (4, 1, math.pi / 2), (4, 7)).lower_bound().seconds
