"""examples/embed_in_ompl.py: every setup finds an exact, safe path; the unicycle case of issue 14.

The seeded runs happen in a fresh process each (OMPL's generator seeds once per process,
:mod:`ompl_slip.ompl.planning.seeding`): the child loads the example, seeds OMPL, runs
``unicycle_setup`` and prints the outcome with the path's arrays, which this process checks
again with :func:`ompl_slip.motion.path_verification.verify_path`.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ompl_slip import ParameterError, Rover, UnrecordedStateError
from ompl_slip.motion.path_verification import verify_path

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "embed_in_ompl.py"
TIME_LIMIT = 60.0  # s of wall time; the runs stop at their first exact solution (0.1-5 s of CPU here)
#: The package's SST optimises until its time limit (it took the whole 60 s); its first exact
#: solution came within 4 s of wall time at a load average of 13 on 2 cores.
TIME_LIMITS = {"SST": 8.0}

CHILD = r"""
import importlib.util, json, sys
from ompl import util as ou
from ompl_slip import Terrain
from ompl_slip.ompl.planning import seeding

path, seed, planner, time_limit, mass, options = sys.argv[1], int(sys.argv[2]), sys.argv[3], float(sys.argv[4]), float(sys.argv[5]), json.loads(sys.argv[6])
assert seeding.seed_ompl(seed), "OMPL's generator was not fresh"
seeding.mark_used()
ou.setLogLevel(ou.LOG_ERROR)
spec = importlib.util.spec_from_file_location("embed_in_ompl", path)
ex = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ex)
from ompl_slip import Rover
limits = options.pop("rover_limits", None)
rover = ex.UNICYCLE_ROVER.with_mass(mass) if limits is None else Rover(mass=mass, omega_min=limits[0], omega_max=limits[1])
out = ex.unicycle_setup(Terrain.load(ex.TERRAIN), planner, time_limit, rover=rover, seed=seed, **options)
print("RESULT " + json.dumps(out))
"""


def load_example():
    spec = importlib.util.spec_from_file_location("embed_in_ompl", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_seeded(planner: str, seed: int, mass: float, **options) -> dict:
    limit = TIME_LIMITS.get(planner, TIME_LIMIT)
    proc = subprocess.run([sys.executable, "-c", CHILD, str(EXAMPLE), str(seed), planner, str(limit), str(mass),
                           json.dumps(options)], capture_output=True, text=True, timeout=10 * TIME_LIMIT, check=False)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stderr[-3000:]
    return json.loads(lines[-1][len("RESULT "):])


def reverify(ex, out: dict, mass: float, terrain, rover=None):
    """This process's own re-simulation of the child's path at the controls' real speeds."""
    return verify_path(terrain, out["states"], out["controls"], out["durations"], control="unicycle",
                       rover=(rover or ex.UNICYCLE_ROVER).with_mass(mass), goal=ex.GOAL)


def assert_exact_and_safe(ex, out: dict, mass: float, terrain) -> None:
    assert out["status"] == "Exact solution" and out["exact"], out["status"]
    ver = reverify(ex, out, mass, terrain)
    assert ver.passed and out["passed"], ver
    assert max(ver.max_rho_s, ver.max_rho_beta) < 1.0
    assert (ver.max_rho_s, ver.max_rho_beta) == pytest.approx((out["max_rho_s"], out["max_rho_beta"]), rel=1e-12)
    end = out["states"][-1]
    assert math.hypot(end[0] - ex.GOAL[0], end[1] - ex.GOAL[1]) <= ex.GOAL_TOLERANCE
    # the explicit Euler propagator drifts from the exact arcs the re-simulation drives (2-4 cm over
    # these paths); the re-simulated end is off the planned one by at most that drift
    assert 0.0 < ver.max_state_error < 0.05
    assert ver.goal_distance <= ex.GOAL_TOLERANCE + ver.max_state_error + 1e-9
    controls = np.array(out["controls"])
    assert controls[:, 0].min() >= ex.V_RANGE[0] and controls[:, 0].max() <= ex.V_RANGE[1]
    assert np.abs(controls[:, 1]).max() <= ex.OMEGA_RANGE[1]
    # every control of the path is one the paper's rover drives: both wheels in [0, 0.3 / 0.168] rad/s
    wl, wr = ex.UNICYCLE_ROVER.wheel_speeds(controls[:, 0], controls[:, 1])
    lo, hi = ex.UNICYCLE_ROVER.omega_min - 1e-9, ex.UNICYCLE_ROVER.omega_max + 1e-9
    assert np.all((wl >= lo) & (wl <= hi) & (wr >= lo) & (wr <= hi))
    dropped, steps = (int(v) for v in out["dropped"].split("/"))
    assert 0 < dropped < steps   # the demo box's corners the rover cannot drive were dropped
    assert sum(out["durations"]) == pytest.approx(out["duration"])


@pytest.mark.parametrize("planner, seed", [("RRT", 1), ("KPIECE1", 1), ("SST", 1)])
def test_wrapped_unicycle_setup_finds_exact_paths_safe_at_their_real_speeds(slope15, planner, seed):
    ex = load_example()
    assert_exact_and_safe(ex, run_seeded(planner, seed, ex.MASS), ex.MASS, slope15)


def test_issue_14_unwrapped_at_a_nominal_speed_accepts_an_unsafe_path(slope15):
    # Issue 14, step 3, as the issue ran it (50 kg, checked at nominal_speed = 0.1 m/s without the
    # controls): an exact solution that re-simulated at the controls' real speeds is unsafe. This
    # is what unrecorded="nominal" opts into; the default now refuses (next test).
    ex = load_example()
    out = run_seeded("RRT", 1, 50.0, wrap=False, unrecorded="nominal", nominal_speed=0.1,
                     rover_limits=[-0.125 / 0.168, 0.425 / 0.168])
    assert out["exact"] and not out["passed"]
    ver = reverify(ex, out, 50.0, slope15, Rover(omega_min=-0.125 / 0.168, omega_max=0.425 / 0.168))
    assert not ver.passed and not ver.reason and ver.max_rho_s > 1.2 and ver.max_rho_beta > 1.3 and ver.unsafe_fraction > 0.05


def test_issue_14_unwrapped_propagator_is_refused(slope15):
    ex = load_example()
    with pytest.raises(UnrecordedStateError, match=r"wrap your propagator with checker.wrap\(propagate"):
        ex.unicycle_setup(slope15, "RRT", 5.0, rover=ex.UNICYCLE_ROVER.with_mass(50.0), wrap=False)


def test_issue_14_wrapped_at_50_kg_is_exact_and_safe(slope15):
    ex = load_example()
    assert_exact_and_safe(ex, run_seeded("RRT", 1, 50.0), 50.0, slope15)


def test_controls_the_rover_cannot_drive_stop_the_planner_only_when_asked(slope15):
    # the paper's wheel limits (0 .. 1.786 rad/s) cannot drive the demo box's corners: by default
    # those steps are dropped (the test above solves with them); unreachable="error" raises
    ex = load_example()
    with pytest.raises(ParameterError, match=r"checker.wrap: a control the rover cannot drive .* wheels in \[0, 1.786\]"):
        ex.unicycle_setup(slope15, "RRT", 5.0, rover=Rover(), unreachable="error")


def test_example_runs_all_setups(capsys):
    ex = load_example()
    assert ex.main(["--time", "30"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 3
    for line in out:
        assert "status = Exact solution" in line and "passed = True" in line
        rho = [float(part.split("=")[1]) for part in line.split(", ") if part.startswith("max_rho")]
        assert len(rho) == 2 and max(rho) < 1.0
