"""The adaptive loop (ompl_slip.drive) with the real planner: a looser soil learnt while driving,
the fixed-model baseline that it beats, bad telemetry mid-drive, and the drive file."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ompl_slip import RiskModel, SlipModel, raster
from ompl_slip.cli import main
from ompl_slip.drive import drive
from ompl_slip.truth_world import TruthWorld, looser

START, GOAL = (10.0, 3.0, math.pi / 2), (10.0, 17.0)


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
    adaptive = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=1, faults=faults), adapt=True, seed=1)
    fixed = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=1), adapt=False, seed=1)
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


def test_drive_file_and_exit_codes(tmp_path, capsys):
    out = tmp_path / "drive.json"
    code = main(["drive", "--scenario", "slope15", "--truth-looser", "1.4", "--no-adapt", "--seed", "2",
                 "-o", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["arrived"] and not summary["safe"]
    doc = json.loads(out.read_text())
    assert doc["format"] == "ompl-slip-drive" and not doc["adapt"]
    n = len(doc["controls"])
    assert len(doc["states"]) == n + 1 and len(doc["durations"]) == n == len(doc["true_rho_s"])
    driven = sum(1 for d in doc["durations"] if d == 0.25)      # the rest: standing while re-planning
    assert len(doc["telemetry"]["slip_ratio"]) == driven
    stood = [c for c, d in zip(doc["controls"], doc["durations"]) if d != 0.25]
    assert all(c == [0.0, 0.0] for c in stood)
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
    a = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=3), adapt=False, seed=3)
    b = drive(slope15, START, GOAL, TruthWorld(slope15, truth, seed=3), adapt=False, seed=3)
    assert a.replans                                           # the re-plans' draws are covered too
    clocked = [r["step"] for r in a.replans + b.replans if not r["solved"] or r["solve_time_s"] >= 0.5 * r["budget_s"]]
    upto = min(clocked, default=len(a.controls))
    assert upto > 100
    np.testing.assert_array_equal(a.controls[:upto], b.controls[:upto])
    np.testing.assert_array_equal(a.states[:upto + 1], b.states[:upto + 1])
