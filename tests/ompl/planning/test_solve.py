"""ompl_slip.plan: every planner's exact solutions are safe along the whole path; inputs; files."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from dataclasses import replace

import numpy as np
import pytest
from ompl import base as ob

import ompl_slip
from ompl_slip import (PLANNERS, ParameterError, PlanningError, PlanningOptions, RiskModel, Rover,
                       SlipModel, UnknownNameError, plan)
from ompl_slip.ompl.planning.solve import build_setup
from ompl_slip.ompl.planning.registry import build_planner
from ompl_slip.planning.problem import Problem

START = (10.0, 3.0, math.pi / 2)
GOAL = (10.0, 17.0)
#: Planners that keep optimising until the time limit get a shorter one.
TIME = {"SST": 8.0, "RRTstar": 15.0}  # optimising planners run to their limit


def fine_euler_check(result, n_per_second=400):
    """Independent re-check: integrate the controls by explicit Euler at 400 steps/s and
    evaluate the models at every step. Returns (max rho_s, max rho_beta, end distance)."""
    p = result.problem
    rover, terrain, model, risk = p.rover, p.terrain, p.slip_model, p.risk
    x, y, th = result.states[0]
    worst_s = worst_b = 0.0
    for (wl, wr), T in zip(result.controls, result.durations):
        v, w = rover.velocity(wl, wr)
        n = max(1, int(round(T * n_per_second)))
        h = T / n
        xs, ys, ths = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
        xs[0], ys[0], ths[0] = x, y, th
        for k in range(n):
            xs[k + 1] = xs[k] + v * math.cos(ths[k]) * h
            ys[k + 1] = ys[k] + v * math.sin(ths[k]) * h
            ths[k + 1] = ths[k] + w * h
        g, psi = terrain.slope_and_heading(xs, ys, ths)
        assert np.all(np.isfinite(g)) and np.all(model.in_domain(g))
        rs, rb = risk.risks(*model.slip(g, psi, abs(v) / rover.wheel_radius, rover.mass))
        worst_s, worst_b = max(worst_s, float(np.max(rs))), max(worst_b, float(np.max(rb)))
        x, y, th = xs[-1], ys[-1], ths[-1]
    return worst_s, worst_b, math.hypot(x - GOAL[0], y - GOAL[1])


@pytest.mark.parametrize("name", list(PLANNERS))
def test_every_planner_returns_verified_exact_solutions(slope15, name):
    """Each registry planner on the paper's scenario: the 15 deg ramp at 50 kg, alpha 0.7."""
    result = plan(slope15, START, GOAL, name, time_limit=TIME.get(name, 30.0), seed=11, first_solution=True)
    assert result.status == "Exact solution" and result.solved, result.message
    assert result.implementation in ("native", "python")
    ver = result.verify(dt=0.01)
    assert ver.passed and ver.max_state_error < 1e-9 and ver.goal_distance <= 0.5
    # a second, cruder integration (Euler, 400 steps/s) agrees: safe everywhere, ends at the goal
    worst_s, worst_b, end = fine_euler_check(result)
    assert worst_s < 1.0 and worst_b < 1.0
    assert end <= 0.5 + 0.01  # Euler drifts ~mm over the path


def test_ompl_status_of_the_papers_rrt(slope15):
    """Algorithm 1 through OMPL directly: the solve returns EXACT_SOLUTION."""
    setup = build_setup(Problem(slope15, START, GOAL, 0.5))
    planner, impl = build_planner("RRT", setup.si, setup.context(None))
    setup.ss.setPlanner(planner)
    status = setup.ss.solve(30.0)
    assert impl == "native" and status == ob.PlannerStatus.EXACT_SOLUTION
    assert setup.ss.getProblemDefinition().hasExactSolution()


def test_seeded_runs_are_reproducible(slope15):
    a = plan(slope15, START, GOAL, "RRT", seed=5, time_limit=30.0, first_solution=True)
    b = plan(slope15, START, GOAL, "RRT", seed=5, time_limit=30.0, first_solution=True)
    assert a.solved and np.array_equal(a.states, b.states) and np.array_equal(a.controls, b.controls)
    # this package's planners are reproducible in-process, without a worker
    c = plan(slope15, START, GOAL, "SyclopEST", seed=5, time_limit=30.0, rover=Rover(mass=80.0), isolate=False,
             first_solution=True)
    d = plan(slope15, START, GOAL, "SyclopEST", seed=5, time_limit=30.0, rover=Rover(mass=80.0), isolate=False,
             first_solution=True)
    assert c.solved and np.array_equal(c.states, d.states)


def test_slip_aware_plan_verifies_with_the_slip_model(slope15):
    r = plan(slope15, START, GOAL, "RRT", propagator="slip", rover=Rover(mass=80.0), time_limit=30.0, first_solution=True)
    assert r.solved and r.problem.propagator == "slip"
    tr = r.trajectory(0.05)
    # where the wheels clearly slip backwards (s > 0.02) the rover is predicted slower than its
    # command along its body axis (v (1 - s) forward, held per 0.25 s step; the lateral drift
    # v (1 - s) tan(beta) comes on top, so the ground speed itself may exceed v); where s < 0
    # (a5 < 0: light slopes, low speed) faster. The slip is held from the step's start, so a
    # sample counts only when s > 0.02 over the whole 0.25 s before it (a step that starts on the
    # flat, s = a5 < 0, and runs onto the ramp keeps its flat-ground speed to its end)
    step = int(round(r.problem.step_size / 0.05))
    held = np.full(tr.s.shape, -np.inf)
    held[step:] = np.lib.stride_tricks.sliding_window_view(tr.s, step + 1).min(axis=1)
    slipping = held > 0.02
    forward = tr.ground_speed[slipping] * np.cos(tr.beta[slipping])
    assert slipping.any() and np.all(forward < np.abs(tr.v[slipping]))
    # the same controls without slip end elsewhere: the prediction differs from Eq. 14
    ideal = replace(r, problem=replace(r.problem, propagator="ideal")).trajectory(0.05)
    assert math.hypot(ideal.x[-1] - tr.x[-1], ideal.y[-1] - tr.y[-1]) > 0.05


def test_no_solution_in_time_is_a_status_not_an_error(slope15):
    r = plan(slope15, START, GOAL, "RRT", rover=Rover(mass=20.0), time_limit=0.01, first_solution=True)
    assert not r.solved and r.status != "Exact solution" and "no exact solution" in r.message


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(start=(25.0, 3.0, 0.0)), PlanningError, r"start \(25, 3\) is outside the terrain's bounds"),
    (dict(goal=(10.0, -1.0)), PlanningError, r"goal \(10, -1\) is outside the terrain's bounds"),
    (dict(start=(math.nan, 3.0, 0.0)), ParameterError, "start x must be a finite real number, got nan"),
    (dict(start=(1.0, 2.0)), ParameterError, r"start must have 3 values \(x, y, yaw\), got 2"),
    # issue 13.8: booleans, text and a heading in the goal are mistakes, not coordinates
    (dict(start=(np.bool_(True), 3.0, 1.57)), ParameterError, "start x must be a finite real number, got "),
    (dict(start=(10.0, True, 1.57)), ParameterError, "start y must be a finite real number, got True"),
    (dict(start="10 3 1.57"), ParameterError, "start must be a sequence of 3 numbers"),
    (dict(goal=(10.0, 17.0, 0.0)), ParameterError, r"goal must have 2 values \(x, y \(the goal is a "
                                                  r"position: any heading\)\), got 3"),
    (dict(time_limit="5"), ParameterError, "time_limit must be a finite real number .*got '5'"),
    # issue 13.5: a seed OMPL cannot take is refused where it enters, not by OMPL's setSeed
    (dict(seed=2**64), ParameterError, r"seed must be an integer in \[0, 4294967294\], got 18446744073709551616"),
    (dict(seed=2**32 - 1), ParameterError, r"seed must be an integer in \[0, 4294967294\]"),
    (dict(seed=True), ParameterError, r"seed must be an integer in \[0, 4294967294\], got True"),
    (dict(seed=1.0), ParameterError, r"seed must be an integer"),
    (dict(planner="RRTsharp"), UnknownNameError, "unknown planner 'RRTsharp'; valid: RRT, KPIECE1, EST, SST, PDST"),
    (dict(time_limit=0.0), ParameterError, "time_limit must be > 0"),
    (dict(time_limit=-1.0), ParameterError, "time_limit must be > 0"),
    (dict(goal_tolerance=math.inf), ParameterError, "goal_tolerance must be a finite real number"),
    (dict(propagator="euler"), UnknownNameError, "valid: ideal, slip"),
    (dict(seed=-1), ParameterError, r"seed must be an integer in \[0, 4294967294\]"),
    (dict(rover="big"), ParameterError, "rover must be an ompl_slip.Rover"),
])
def test_bad_requests(slope15, kwargs, error, match):
    args = dict(terrain=slope15, start=START, goal=GOAL)
    args.update(kwargs)
    with pytest.raises(error, match=match):
        plan(**args)


def test_unsafe_start_is_refused(slope15):
    # standing still, s = a5: rho_s = |a5| / 0.1 + sigma_s phi(Phi^-1(0.7)) / 0.3
    #   = 0.335 + 0.6 * 0.347693 / 0.3 = 0.335 + 0.695386 = 1.030 >= 1 with sigma_s = 0.6
    # the standstill risk is the same on every slope, and the message says so (issue 13.8)
    with pytest.raises(PlanningError, match=r"^standing still is unsafe everywhere with these models, so "
                                            r"the start is already unsafe standing still: rho\(R_s\) = 1.030"):
        plan(slope15, START, GOAL, risk=RiskModel(sigma_s=0.6), first_solution=True)


def test_start_next_to_an_untraversable_slope_is_refused(crater):
    with pytest.raises(PlanningError, match="outside the slip model's domain"):
        # the crater's inner wall is ~42 deg: beyond the 20 deg domain
        steep = np.argwhere(crater.slope_magnitude > math.radians(30))[0]
        x = crater.origin[0] + (steep[1] + 0.5) * crater.cell_size
        y = crater.origin[1] + (steep[0] + 0.5) * crater.cell_size
        plan(crater, (x, y, 0.0), (10.0, 19.0), first_solution=True)


def test_json_and_csv_files(slope15, tmp_path):
    r = plan(slope15, START, GOAL, "RRT", rover=Rover(mass=80.0), time_limit=30.0, seed=2, first_solution=True)
    r.to_json(tmp_path / "p.json")
    doc = json.loads((tmp_path / "p.json").read_text())
    assert doc["format"] == "ompl-slip-plan" and doc["version"] == 1
    assert doc["solved"] is True and doc["planner_ran"] == "RRT" and doc["seed"] == 2
    assert len(doc["states"]) == len(doc["controls"]) + 1 == len(doc["durations"]) + 1
    assert doc["states"][0] == pytest.approx(list(START))
    assert doc["terrain"]["source"].endswith("slope15.ply")
    assert doc["rover"]["mass"] == 80.0 and doc["risk"]["alpha"] == 0.7
    assert doc["slip_model"]["a"] == list(SlipModel().a)
    assert set(ompl_slip.Trajectory.columns()) <= set(doc["trajectory"])
    assert doc["verification"]["passed"] is True
    r.to_csv(tmp_path / "p.csv")
    lines = (tmp_path / "p.csv").read_text().splitlines()
    header = next(line for line in lines if not line.startswith("#"))
    assert header.split(",") == list(ompl_slip.Trajectory.columns())
    assert any(line.startswith("# planner_ran: ") for line in lines)


def test_no_nanobind_leak_report_at_exit(tmp_path):
    script = tmp_path / "run.py"
    script.write_text(textwrap.dedent("""
        import math, ompl_slip
        r = ompl_slip.plan("terrains/slope15.ply", (10, 3, math.pi / 2), (10, 17), "RRT",
                           rover=ompl_slip.Rover(mass=80.0), time_limit=2)   # anytime: the optimiser too
        print(r.status)
    """))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=180,
                         cwd=str(ompl_slip_root()))
    assert out.returncode == 0, out.stderr
    assert "Exact solution" in out.stdout
    assert "nanobind: leaked" not in out.stderr


def ompl_slip_root():
    from pathlib import Path

    return Path(ompl_slip.__file__).resolve().parents[1]


def test_risk_weighted_cost_hand_value(flat_terrain):
    """SST's "risk" objective: duration * (1 + weight * mean of max(rho_s, rho_beta))."""
    from ompl import control as oc

    from ompl_slip.ompl.planners.objectives import risk_weighted_cost

    setup = build_setup(Problem(flat_terrain, (2.0, 2.0, 0.0), (8.0, 8.0), 0.5,
                                options=PlanningOptions(objective="risk")))
    cost = risk_weighted_cost(setup.checker, weight=2.0)
    a, b = setup.si.allocState(), setup.si.allocState()
    a.setXY(2.0, 2.0)
    a.setYaw(0.0)
    b.setXY(2.6, 2.0)
    b.setYaw(0.0)
    u = setup.si.allocControl()
    u[0] = u[1] = 0.3 / 0.168  # top speed on flat ground: s = a5 -> rho_s = 0.335 + 0.115898 = 0.450898
    # cost = 2 s * (1 + 2.0 * (0.450898 + 0.450898) / 2) = 2 * 1.901795 = 3.803590
    assert cost(a, u, 2.0, b) == pytest.approx(3.803590, abs=1e-6)
    planner, impl = build_planner("SST", setup.si, setup.context(1))
    assert impl == "python" and planner.cost_source == "callback"
    assert isinstance(setup.si, oc.SpaceInformation)


def test_seeded_plan_from_a_main_module_that_cannot_be_reimported():
    """`python -` (stdin) as the caller: the fresh process must not re-import __main__ (a spawn
    pool would fail and retry forever there)."""
    code = textwrap.dedent("""
        import math, ompl_slip
        t = ompl_slip.Terrain.load("terrains/slope15.ply")
        a = ompl_slip.plan(t, (10, 3, math.pi / 2), (10, 17), "RRT", rover=ompl_slip.Rover(mass=80.0),
                           time_limit=20, seed=4, first_solution=True)
        b = ompl_slip.plan(t, (10, 3, math.pi / 2), (10, 17), "RRT", rover=ompl_slip.Rover(mass=80.0),
                           time_limit=20, seed=4, first_solution=True)
        print(a.status, (a.states == b.states).all())
    """)
    out = subprocess.run([sys.executable, "-"], input=code, capture_output=True, text=True, timeout=180,
                         cwd=str(ompl_slip_root()))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("Exact solution True")


def test_worker_errors_come_back_as_the_callers_exceptions():
    from ompl_slip.ompl.planning.isolation import WorkerError, call_in_fresh_process

    assert call_in_fresh_process("math", "hypot", 3.0, 4.0) == 5.0
    with pytest.raises(ValueError, match="math domain error"):
        call_in_fresh_process("math", "sqrt", -1.0)
    with pytest.raises(WorkerError, match="cannot send"):
        call_in_fresh_process("math", "hypot", lambda: 1)


def test_json_of_a_result_without_a_path(slope15, tmp_path):
    """No path: the file still writes, with null for the infinite goal distance (JSON has no inf)."""
    r = plan(slope15, START, GOAL, "RRT", rover=Rover(mass=20.0), time_limit=0.01, first_solution=True)
    empty = replace(r, states=np.empty((0, 3)), controls=np.empty((0, 2)), durations=np.empty(0))
    assert empty.goal_distance == math.inf
    empty.to_json(tmp_path / "none.json")
    doc = json.loads((tmp_path / "none.json").read_text())
    assert doc["solved"] is False and doc["goal_distance_m"] is None and doc["states"] == []
    assert "trajectory" not in doc
    with pytest.raises(ParameterError, match="no path to write as CSV"):
        empty.to_csv(tmp_path / "none.csv")


def test_start_inside_the_goal_region(slope15, tmp_path):
    """A start 0.2 m from the goal: solved by standing still (no controls), verified at rest."""
    r = plan(slope15, START, (10.0, 3.2), "SST", time_limit=1.0, isolate=False, first_solution=True)
    assert r.solved and len(r.controls) == 0 and r.duration == 0.0
    ver = r.verify()
    # standing still on flat ground: rho_s = |a5| / 0.1 + CVaR term = 0.335 + 0.115898
    assert ver.passed and ver.max_rho_s == pytest.approx(0.335 + 0.115898, abs=1e-6)
    r.to_csv(tmp_path / "still.csv")
    r.to_json(tmp_path / "still.json")
