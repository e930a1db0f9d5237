"""The adaptive loop (ompl_slip.adaptation.drive) with the real planner: a looser soil learnt while driving,
the fixed-model baseline that it beats, bad telemetry mid-drive, the drive file and its exit codes,
the loop's steps one by one, and the anytime plan from the incumbent."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ompl_slip import RiskModel, SlipModel
from ompl_slip.terrain import raster
from ompl_slip.cli import main
from ompl_slip.adaptation.drive import AnytimeSettings, _Drive, drive, plan_anytime
from ompl_slip.safety.lower_bound import lower_bound
from ompl_slip.adaptation.truth_world import TruthWorld, looser

START, GOAL = (10.0, 3.0, math.pi / 2), (10.0, 17.0)
FIRST_SOLUTION = AnytimeSettings(first_solution=True)   # the drive before anytime planning (fast)


def _true_risk(terrain, truth, result):
    """The true soil's risk at every executed moving step, recomputed here from the source slope."""
    st, ctr = result.states[:-1], result.controls
    v = 0.5 * (ctr[:, 0] + ctr[:, 1]) * 0.168
    moving = np.abs(ctr).sum(axis=1) > 0
    travel = np.where(v >= 0.0, st[:, 2], st[:, 2] + math.pi)
    gm, az = terrain.source_slope(st[:, 0], st[:, 1])
    g, psi = raster.slope_and_heading(gm, az, travel)
    s, b = truth.slip(g, psi, np.abs(v) / 0.168, np.full(len(v), 50.0))
    rs, rb = RiskModel().risks(s, b)
    return np.maximum(rs, rb)[moving]


def test_adaptive_loop_learns_a_looser_soil_and_stays_safe_where_the_fixed_model_does_not(slope15):
    truth = looser(SlipModel(), 1.4)
    faults = [(60.0, 65.0, "stuck"), (70.0, 71.0, "nan")]      # 5 s of a stuck wheel, 1 s of drop-out
    # the learning and the re-checks with the paper's planner (RRT's first solutions): fast, and
    # what the loop's safety rests on whatever the planner
    adaptive = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=1, faults=faults), adapt=True, seed=1,
                     anytime=FIRST_SOLUTION)
    fixed = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=1), adapt=False, seed=1, anytime=FIRST_SOLUTION)
    assert adaptive.arrived and fixed.arrived
    assert math.hypot(adaptive.states[-1][0] - GOAL[0], adaptive.states[-1][1] - GOAL[1]) <= 0.5
    risk_adaptive, risk_fixed = _true_risk(slope15, truth, adaptive), _true_risk(slope15, truth, fixed)
    assert risk_adaptive.max() < 1.0 and adaptive.safe
    assert risk_fixed.max() > 1.2 and not fixed.safe
    np.testing.assert_allclose(risk_adaptive.max(), adaptive.max_true_rho, rtol=1e-9)
    p = adaptive.estimates[-1][1]
    assert p["a1"] == pytest.approx(truth.a[0], rel=0.05) and p["b1"] == pytest.approx(truth.b[0], rel=0.1)
    assert any("unsafe ahead" in r["reason"] for r in adaptive.replans)
    assert max(r["latency_s"] for r in adaptive.replans) < 5.0
    # the faults were rejected with their reasons (the stuck wheel at every step of its 5 s)
    assert adaptive.rejected.get("|slip ratio| >= 0.9: a stuck or spinning wheel", 0) >= 15
    assert adaptive.rejected.get("non-finite telemetry", 0) >= 3


def test_drive_file_and_exit_codes(slope15, tmp_path, capsys):
    # the fixed model in a soil 45 % looser, anytime plans (short budgets): it arrives, but its
    # plans are fast up to the prior's risk limit, so in the true soil the risk exceeds 1: exit 3
    out = tmp_path / "drive.json"
    code = main(["drive", "--scenario", "slope15", "--truth-looser", "1.45", "--no-adapt", "--seed", "2",
                 "--time", "3", "--replan-budget", "1", "-o", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert summary["arrived"] and not summary["safe"] and summary["max_true_rho"] >= 1.0
    assert code == 3
    # the true-soil bound: the certified bound with the true soil and the slip-aware motion, and the ratio
    # (the truth world's slip angle within 4.5 sd = 0.045 of its model error of 0.01 at every step, its
    # slip ratio's noise summed over the drive: 4.5 x 0.01 / (1 - s_up) x sqrt(0.25 (phi + 0.25)))
    phi = lower_bound(slope15, START, GOAL, 0.5, slip_model=looser(SlipModel(), 1.45), motion="slip",
                      slip_margin=(0.0, 0.045), sectors_per_quarter=384).seconds
    s_up = 0.1 * (1.0 - RiskModel().slip_ratio_bias)
    bound = phi - 4.5 * 0.01 / (1.0 - s_up) * math.sqrt(0.25 * (phi + 0.25))
    assert 0.2 < phi - bound < 0.4
    assert summary["true_bound_s"] == pytest.approx(bound, rel=1e-12)
    assert summary["time_over_true_bound"] == pytest.approx(summary["time_s"] / bound, rel=1e-12)
    doc = json.loads(out.read_text())
    assert doc["format"] == "ompl-slip-drive" and not doc["adapt"]
    assert doc["true_bound_s"] == summary["true_bound_s"] and doc["time_over_true_bound"] == summary["time_over_true_bound"]
    n = len(doc["controls"])
    assert len(doc["states"]) == n + 1 and len(doc["durations"]) == n == len(doc["true_rho_s"])
    # standing while re-planning is a (0, 0) control; every other step was driven and measured
    # (an optimised plan's steps last at most the 0.25 s propagation step)
    moving = [d for c, d in zip(doc["controls"], doc["durations"]) if c != [0.0, 0.0]]
    assert len(doc["telemetry"]["slip_ratio"]) == len(moving) and max(moving) <= 0.25 + 1e-12
    assert sum(doc["durations"]) == pytest.approx(doc["time_s"])
    before = out.read_bytes()
    code = main(["drive", "--scenario", "slope15", "--truth-looser", "0", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "--truth-looser must be > 0" in err and out.read_bytes() == before
    code = main(["drive", "--scenario", "slope15", "--truth-model", str(tmp_path / "missing.json")])
    assert code == 2 and "no such model file" in capsys.readouterr().err


def test_same_seed_same_drive(slope15):
    """The first plan seeds OMPL's generator and the re-plans draw from it in turn, in one fresh
    process per drive: two drives with the same seed execute the same controls, up to the first
    re-plan that ran out of its time budget (a time-limited solve depends on the clock; every
    plan that solves within its budget is the same)."""
    truth = looser(SlipModel(), 1.4)
    a = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=3), adapt=False, seed=3, anytime=FIRST_SOLUTION)
    b = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=3), adapt=False, seed=3, anytime=FIRST_SOLUTION)
    assert a.replans                                           # the re-plans' draws are covered too
    clocked = [r["step"] for r in a.replans + b.replans if not r["solved"] or r["solve_time_s"] >= 0.5 * r["budget_s"]]
    upto = min(clocked, default=len(a.controls))
    assert upto > 100
    np.testing.assert_array_equal(a.controls[:upto], b.controls[:upto])
    np.testing.assert_array_equal(a.states[:upto + 1], b.states[:upto + 1])


def test_same_seed_same_anytime_drive(slope15):
    """Anytime plans count the optimiser's work in attempts, not seconds: the same seed executes
    the same controls, up to a plan that hit its wall-clock cap (or a planner that ran out of
    its budget)."""
    truth = looser(SlipModel(), 1.4)
    # the first 15 s of the drive, 10 shortcut attempts per second of budget (fast); a wall-clock
    # cap of 50 x the budget, which a loaded machine does not reach (the first plan is not among
    # the re-plans checked for it below)
    kw = dict(adapt=True, seed=4, plan_time=3.0, replan_budget=1.0, max_time=15.0,
              anytime=AnytimeSettings(attempts_per_second=10.0, wall_factor=50.0))
    a = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=4), **kw)
    b = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=4), **kw)
    # the optimiser's draws are covered: a plan it changed (the box's plan, re-timed and shortcut
    # from the likely soil's path: an accepted attempt) or a re-plan it made faster
    assert (any(r["accepted"] > 0 for r in a.first_plan)
            or any(r["solved"] and r["duration_s"] < r["first_duration_s"] for r in a.replans))
    assert [r["for"] for r in a.first_plan] == ["the likely soil", "the box, from the likely soil's path"]
    assert not any(r["capped"] for r in a.first_plan + b.first_plan)
    clocked = [r["step"] for r in a.replans + b.replans + a.improvements + b.improvements
               if r.get("capped") or not r.get("solved", True)
               or (r.get("solve_time_s") or 0.0) >= 0.5 * r["budget_s"]]
    upto = min(clocked, default=len(a.controls))
    assert upto > 20
    np.testing.assert_array_equal(a.controls[:upto], b.controls[:upto])
    np.testing.assert_array_equal(a.states[:upto + 1], b.states[:upto + 1])


def test_plan_anytime_optimises_the_incumbent(slope15):
    """A re-plan from the incumbent: the rest of the current plan (here RRT's first solution) is
    optimised, not planned anew, for round(50 / s x 2 s) = 100 shortcut attempts; the result is
    faster, verified on the source and ends in the goal disc."""
    from ompl_slip import Problem, plan

    problem = Problem(slope15, START, GOAL, 0.5, propagator="slip")
    first = plan(problem, time_limit=10.0, seed=1, first_solution=True)
    assert first.status == "Exact solution" and first.solved
    out, record = plan_anytime(problem, 2.0, seed=1, incumbent=first)
    assert record["from"] == "incumbent" and record["first_duration_s"] == first.duration
    assert record["attempts"] == 100 or record["capped"]
    assert out.solved and out.duration < first.duration
    assert out.verify().passed and out.goal_distance <= 0.5
    # a slip-aware plan is a motion of a rover whose slip is the model's own: the bound for
    # that slip (no noise) is below its duration
    assert out.duration >= lower_bound(slope15, START, GOAL, 0.5, motion="slip", slip_margin=(0.0, 0.0)).seconds
    # the paper's drive: the incumbent comes back as it is
    same, rec = plan_anytime(problem, 2.0, seed=1, incumbent=first, settings=AnytimeSettings(first_solution=True))
    assert same is first and rec["attempts"] == 0


def test_the_loop_steps_one_by_one(slope15):
    """plan, drive a step (measure, update), re-check, improve, and off the plan with the rest of
    the plan still safe from there (kept and improved, no re-plan) or not (a re-plan)."""
    truth = TruthWorld(slope15, looser(SlipModel(), 1.4), seed=5)
    d = _Drive(slope15, START, GOAL, truth, model=None, rover=None, risk=None, adapt=True, prior=None, planner="RRT",
               plan_time=3.0, replan_budget=1.0, replan_attempts=2, seed=5, goal_tolerance=0.5, deviation=0.05,
               max_time=None, uncertainty=None, step_size=None, recheck_every=4, lookahead=8,
               anytime=AnytimeSettings(improve_every=4, attempts_per_second=10.0))
    d.first_plan()
    s = d.s
    assert s.i == 0 and s.t == 0.0 and len(s.executed) == 1 and s.controls.shape[0] == s.durations.shape[0]
    np.testing.assert_allclose(s.predicted[0], START)
    # off the plan (here: asked at the start, where the model has not moved), the rest still safe
    # from there and ending in the goal disc: kept, predicted anew, improved; no re-plan
    rest = d.rest_from_here()
    assert rest is not None and math.hypot(rest[-1][0] - GOAL[0], rest[-1][1] - GOAL[1]) <= 0.5
    assert d.off_the_plan() and not s.out.replans
    assert s.out.improvements[0]["reason"] == "off the plan; the rest is safe from here"
    assert s.out.improvements[0]["budget_s"] == pytest.approx(float(s.durations[:4].sum()))   # 4 steps ahead
    np.testing.assert_allclose(s.predicted[0], START)
    d.drive_step()                                            # drive, measure, update
    assert s.i == 1 and s.t == pytest.approx(s.durations[0]) and len(s.out.telemetry) == 1
    assert s.done_controls == [list(s.controls[0])] and len(s.executed) == 2
    # the re-check from the rover's pose: the next 8 steps (the model under which all of the rest
    # was checked, by rest_from_here above, is looked at again at step 4)
    j, ahead, full = d.recheck()
    stop = s.controls.shape[0] if full else min(s.controls.shape[0], s.i + 8)
    assert len(ahead) == stop - s.i + 1 if j is None else (s.i <= j < stop and len(ahead) == j - s.i + 1)
    np.testing.assert_allclose(ahead[0], s.pose)
    # far off (2 m to the side, facing away from the goal): the rest misses the goal; a new plan
    x, y, _ = s.pose
    s.pose = np.array([x + 2.0, y, -math.pi / 2])
    assert d.off_the_plan()
    assert [r["reason"] for r in s.out.replans] == ["off the plan"] and s.out.replans[0]["solved"]
    assert s.i == 0 and s.pending is None
    np.testing.assert_allclose(s.predicted[0], s.pose)


def test_no_adapt_help_and_the_docs_say_the_same():
    """--no-adapt's help and docs/adaptation.md describe the baseline in the same words."""
    import argparse
    from pathlib import Path

    from ompl_slip.cli.drive import configure

    parser = argparse.ArgumentParser()
    configure(parser)
    text = next(a.help for a in parser._actions if "--no-adapt" in a.option_strings)
    what = text.split(": ", 1)[1]          # after "the fixed-model baseline: "
    assert what == "no learning; the same loop, re-checks, re-plans and improvements, under the planner's model"
    docs = " ".join((Path(__file__).resolve().parents[3] / "docs" / "adaptation.md").read_text().split())
    assert f"`--no-adapt` (`adapt=False`) is the fixed-model baseline: {what}" in docs


def test_anytime_settings_check_themselves(slope15):
    from ompl_slip.errors import ParameterError

    with pytest.raises(ParameterError, match="plan_margin must be in"):
        AnytimeSettings(plan_margin=1.0)
    with pytest.raises(ParameterError, match="attempts_per_second must be > 0"):
        AnytimeSettings(attempts_per_second=0.0)
    with pytest.raises(ParameterError, match="first_solution must be True or False"):
        AnytimeSettings(first_solution="yes")
    with pytest.raises(ParameterError, match="anytime must be an AnytimeSettings"):
        drive(slope15, START, GOAL, TruthWorld(slope15, SlipModel()), anytime={"first_solution": True}, isolate=False)


def test_the_first_plan_is_for_the_likely_soil_and_the_loop_improves_as_soon_as_the_estimate_narrows(slope15):
    """The options anticipate and narrowed (off by default): the adaptive first plan planned for
    the estimate's mean (no box), then made safe under the prior's box (slowed where the box needs
    it), verified under that box; and as soon as the worst-case a1 or b1 (1 + k sigma) is 3 %
    milder than the plan was made under, an improvement from 4 steps ahead (not 16)."""
    from ompl_slip.adaptation.drive import worst_soil
    from ompl_slip.adaptation.truth_world import Telemetry

    # a noise-free world whose soil is the prior's worst case (the box: a1, b1 x 1 + k(0.7) 0.3 =
    # 1.466): the rover goes where the plan says, so the re-checks find nothing unsafe
    k = 1.554391835024549
    truth = TruthWorld(slope15, looser(SlipModel(), 1.0 + k * 0.3), model_error=(0.0, 0.0),
                       measurement_noise=(0.0, 0.0), seed=6)
    d = _Drive(slope15, START, GOAL, truth, model=None, rover=None, risk=None, adapt=True, prior=None, planner="RRT",
               plan_time=3.0, replan_budget=1.0, replan_attempts=2, seed=6, goal_tolerance=0.5, deviation=0.3,
               max_time=None, uncertainty=None, step_size=None, recheck_every=4, lookahead=8,
               anytime=AnytimeSettings(attempts_per_second=10.0, anticipate=0.5, narrowed=0.03))
    likely = d.likely_first_plan()
    assert likely is not None and likely.solved and likely.verify().passed
    # made safe under the prior's box: a1 and b1 at 1.466 x Table 2's
    assert likely.problem.slip_model.a[0] == pytest.approx(SlipModel().a[0] * (1.0 + k * 0.3), rel=1e-9)
    assert likely.problem.slip_model.b[0] == pytest.approx(SlipModel().b[0] * (1.0 + k * 0.3), rel=1e-9)
    d.first_plan(likely)
    s = d.s
    assert s.made_worst == pytest.approx(d.worst()) and not d.narrowed()
    # 12 observations on the 15 deg ramp climbing 30 deg off the fall line at the prior's slip:
    # both amplitudes' standard errors fall (recursive least squares), the worst case gets milder
    model = SlipModel()
    g, psi, w = math.radians(15.0), math.radians(30.0), 0.6
    for n in range(12):
        s0, b0 = model.slip(g, psi, w, 50.0)
        d.est.update(Telemetry(0.0, 10.0, 8.0, 2.0, g, psi, w, 50.0, float(s0), float(b0), float(s0), float(b0),
                               0.5, 0.5))
    then, now = s.made_worst, d.worst()
    assert now[0] < then[0] / 1.03 and now[1] < then[1] / 1.03 and d.narrowed()
    m, r, u = d.current(planning=True)
    assert now == pytest.approx((worst_soil(m, r, u)[0].a[0], worst_soil(m, r, u)[0].b[0]))
    before = len(s.out.improvements)
    assert d.step()
    improvement = s.out.improvements[before]
    assert improvement["reason"] == "the estimate narrowed" and improvement["lead_steps"] == 4
    assert s.made_worst == pytest.approx(d.worst()) and not d.narrowed()
    with pytest.raises(Exception, match="anticipate must be in"):
        AnytimeSettings(anticipate=1.0)


def test_a_re_plan_without_a_path_takes_the_current_plan_made_safe(slope15):
    """When the planner finds nothing within a re-plan's budget (here it is told to: a loaded
    machine's RRT can miss 1, 2 and 4 s), the rest of the current plan, made safe from where the
    rover stands (the real optimiser, verified on the source), is the new plan; the rover stands
    for both budgets."""
    from dataclasses import replace

    truth = TruthWorld(slope15, SlipModel(), seed=7)
    d = _Drive(slope15, START, GOAL, truth, model=None, rover=None, risk=None, adapt=False, prior=None, planner="RRT",
               plan_time=3.0, replan_budget=1.0, replan_attempts=1, seed=7, goal_tolerance=0.5, deviation=0.3,
               max_time=None, uncertainty=None, step_size=None, recheck_every=4, lookahead=8,
               anytime=AnytimeSettings(attempts_per_second=10.0))
    d.first_plan()
    real = d.plan

    def planner_finds_nothing(pose, budget, incumbent=None, problem=None, repair=False):
        if incumbent is None:
            return replace(d.rest_result(pose, d.s.i), solved=False, status="Timeout"), {"latency_s": 0.0}
        assert repair
        return real(pose, budget, incumbent=incumbent, problem=problem, repair=repair)

    d.plan = planner_finds_nothing
    assert d.replan("unsafe ahead (told)", 0)
    record = d.s.out.replans[-1]
    assert record["from"] == "the current plan, made safe" and record["solved"] and record["budget_s"] == 2.0
    assert d.s.done_controls[-1] == [0.0, 0.0] and d.s.done_durations[-1] == 2.0
    assert d.s.i == 0 and np.asarray(d.s.predicted[0]) == pytest.approx(np.asarray(START))


def test_the_adaptive_drive_judges_the_amplitudes_by_the_confidence_sequence(slope15):
    """drive()'s default: the checker's and the planner's a1, b1 are the confidence sequence's
    bounds (at the start the prior's box, 1 + k(0.7) 0.3 = 1 + 1.5544 x 0.3 = 1.4663 x Table 2's),
    the box holds no amplitude part; after a climb's telemetry the bound on a1 narrows and the
    worst-case soil plans are made under is that bound; ``confidence=None`` is the posterior's box."""
    from ompl_slip.adaptation.online_estimator import ConfidenceSequence
    from ompl_slip.adaptation.truth_world import Telemetry

    kwargs = dict(model=None, rover=None, risk=None, adapt=True, prior=None, planner="RRT", plan_time=3.0,
                  replan_budget=1.0, replan_attempts=2, seed=8, goal_tolerance=0.5, deviation=0.3, max_time=None,
                  uncertainty=None, step_size=None, recheck_every=4, lookahead=8, anytime=AnytimeSettings())
    truth = TruthWorld(slope15, SlipModel(), seed=8)
    d = _Drive(slope15, START, GOAL, truth, confidence=ConfidenceSequence(), **kwargs)
    table2 = SlipModel()
    m, r, u = d.current()
    assert m.a[0] == pytest.approx(table2.a[0] * 1.46633, rel=1e-4) and m.b[0] == pytest.approx(table2.b[0] * 1.46633, rel=1e-4)
    assert u.slip_scale == u.angle_scale == 0.0
    assert d.current(likely=True)[0].a[0] == pytest.approx(table2.a[0])       # the likely soil: the mean
    rng = np.random.default_rng(8)
    for n in range(200):                      # 10 s on level ground (it shows a5), then 40 s climbing
        g = 0.0 if n < 40 else math.radians(15.0)          # 0-30 deg off the fall line; the truth's noise
        psi, w = math.radians(rng.uniform(0.0, 30.0)), rng.uniform(0.5, 0.9)
        s0, b0 = table2.slip(g, psi, w, 50.0)
        s_obs, b_obs = float(s0) + 0.014 * rng.standard_normal(), float(b0) + 0.014 * rng.standard_normal()
        d.est.update(Telemetry(0.0, 10.0, 8.0, 2.0, g, psi, w, 50.0, s_obs, b_obs, float(s0), float(b0), 0.5, 0.5))
    bound_a1 = d.est.amplitude_bounds()[0]
    assert table2.a[0] < bound_a1 < table2.a[0] * 1.3
    assert d.worst()[0] == pytest.approx(bound_a1)
    posterior = _Drive(slope15, START, GOAL, truth, confidence=None, **kwargs)
    assert posterior.current()[0].a[0] == pytest.approx(table2.a[0]) and posterior.current()[2].slip_scale == pytest.approx(0.3)


def test_drive_confidence_flag_names_its_choices(capsys):
    """``--confidence`` is sequence (default) or posterior; anything else is a usage error."""
    code = main(["drive", "--scenario", "slope15", "--truth-looser", "1.4", "--confidence", "box"])
    err = capsys.readouterr().err
    assert code == 2 and "--confidence" in err and "sequence" in err and "posterior" in err
