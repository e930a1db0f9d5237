"""``ompl-slip plan``, run in-process through ``main(argv)``: outputs, exit codes, every bad input.

Terrains are small so that a run takes about a second: an 8 deg plane (8 m x 8 m, PLY) that RRT
crosses quickly, and a DEM (.npy) cut in two by a 1 m step (76 deg, outside the slip model's
20 deg domain), across which no path exists at all (exit 1 whatever the time limit).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ompl_slip.cli import COMMANDS
from ompl_slip.exchange.mesh import write_ply
from ompl_slip.motion.trajectory import Trajectory

START, GOAL = ["4", "1", "90"], ["4", "7"]


@pytest.fixture(scope="module")
def wall_npy(tmp_path_factory):
    """10 m x 10 m at 0.25 m: level, with a 1 m step between the rows at y = 5 m."""
    z = np.zeros((40, 40))
    z[20:, :] = 1.0
    path = tmp_path_factory.mktemp("terrain") / "wall.npy"
    np.save(path, z)
    return path


def _plane(plane_ply, *extra):
    """A plan on the plane; Algorithm 1 (seeded: the same path every time) unless --optimize is asked."""
    first = [] if "--optimize" in extra else ["--first-solution"]
    return ["plan", "--terrain", str(plane_ply), "--start", *START, "--goal", *GOAL, "--time", "5", *first, *extra]


def test_registered_with_help(cli):
    assert "plan" in COMMANDS
    code, out, _ = cli(["plan", "--help"])
    assert code == 0
    for flag in ("--terrain", "--scenario", "--start", "--goal", "--goal-tolerance", "--planner", "--alpha",
                 "--mass", "--time", "--seed", "--propagator", "--slip-model", "--output", "--plot"):
        assert flag in out


def test_solved_run_writes_json_csv_and_png(cli, plane_ply, tmp_path):
    js, cs, png = tmp_path / "plan.json", tmp_path / "plan.csv", tmp_path / "plan.png"
    code, out, err = cli(_plane(plane_ply, "--seed", "3", "--output", str(js), "--plot", str(png)))
    assert code == 0, err
    assert "status            : Exact solution" in out
    assert "planner ran       : RRT (native)" in out
    assert "verification      : passed" in out
    for line in ("solve time        : ", "path              : ", "max risks         : rho(R_s) "):
        assert line in out
    assert f"wrote plan to {js}" in out and f"wrote plot to {png}" in out

    doc = json.loads(js.read_text())
    assert doc["format"] == "ompl-slip-plan" and doc["version"] == 1
    assert doc["status"] == "Exact solution" and doc["solved"] is True
    assert doc["planner"] == "RRT" and doc["planner_ran"] == "RRT" and doc["implementation"] == "native"
    assert doc["seed"] == 3 and doc["propagator"] == "ideal"
    assert doc["start"] == pytest.approx([4.0, 1.0, math.pi / 2]) and doc["goal"] == [4.0, 7.0]
    assert doc["goal_tolerance_m"] == 0.5                       # the default
    assert doc["rover"]["mass"] == 50.0 and doc["risk"]["alpha"] == 0.7   # the paper's defaults
    assert doc["terrain"]["cell_size_m"] == 0.1 and doc["terrain"]["bounds_m"] == [0.0, 0.0, 8.0, 8.0]
    n = len(doc["states"])
    assert n >= 2 and len(doc["controls"]) == len(doc["durations"]) == n - 1
    assert set(Trajectory.columns()) <= set(doc["trajectory"])
    assert doc["verification"]["passed"] is True
    assert doc["verification"]["max_rho_s"] < 1 and doc["verification"]["max_rho_beta"] < 1
    assert math.hypot(doc["states"][-1][0] - 4.0, doc["states"][-1][1] - 7.0) <= 0.5

    code, out, err = cli(_plane(plane_ply, "--seed", "3", "--output", str(cs)))
    assert code == 0, err
    lines = cs.read_text().splitlines()
    header = [ln for ln in lines if not ln.startswith("#")]
    assert header[0].split(",") == list(Trajectory.columns())
    assert any(ln.startswith("# status: ") for ln in lines)
    rows = np.array([[float(v) for v in ln.split(",")] for ln in header[1:]])
    traj = doc["trajectory"]
    assert rows.shape == (len(traj["t"]), len(Trajectory.columns()))
    # the same seed gives the same path: the CSV's trajectory is the JSON's
    np.testing.assert_allclose(rows[:, 1], traj["x"], rtol=0, atol=1e-12)

    from matplotlib.image import imread

    img = imread(png)
    assert png.stat().st_size > 20_000 and img.shape[0] > 300 and img.shape[1] > 900
    assert float(img[..., :3].std()) > 0.05                  # not blank


def test_json_summary(cli, plane_ply):
    code, out, err = cli(_plane(plane_ply, "--seed", "1", "--alpha", "0.9", "--mass", "80",
                                         "--goal-tolerance", "0.8", "--json"))
    assert code == 0, err
    doc = json.loads(out)
    assert doc["solved"] is True and doc["risk"]["alpha"] == 0.9 and doc["rover"]["mass"] == 80.0
    assert doc["goal_tolerance_m"] == 0.8 and doc["verification"]["passed"] is True
    assert doc["goal_distance_m"] <= 0.8 and doc["n_states"] >= 2


def test_unreachable_goal_says_so_at_once_and_exits_1(cli, wall_npy, tmp_path):
    """Issue 32.3: no path crosses the step (its cells are beyond the model's domain), so the
    certified lower bound is infinite: one line, exit 1, no budget spent (a 60 s limit, back in
    far less), nothing written, no "verification: passed"."""
    import time

    js = tmp_path / "none.json"
    t0 = time.perf_counter()
    code, out, err = cli(["plan", "--terrain", str(wall_npy), "--cell-size", "0.25",
                                   "--start", "5", "2", "90", "--goal", "5", "8", "--time", "60",
                                   "--output", str(js)])
    assert time.perf_counter() - t0 < 30.0          # not the 60 s budget
    assert code == 1, err
    assert "goal unreachable: no chain of traversable cells reaches it" in err and "Traceback" not in err
    assert "passed" not in out and not js.exists()


def test_no_exact_solution_exits_1(cli, plane_ply, tmp_path):
    """A reachable goal but no solution within a 1 ms limit: exit 1, JSON still written."""
    js = tmp_path / "none.json"
    code, out, err = cli(["plan", "--terrain", str(plane_ply), "--start", *START, "--goal", *GOAL,
                                   "--first-solution", "--time", "0.001", "--output", str(js)])
    assert code == 1, err
    assert "status            : Exact solution" not in out
    assert "no exact solution within 0.001 s" in out
    doc = json.loads(js.read_text())
    assert doc["solved"] is False and doc["status"] != "Exact solution"
    assert doc["anytime"]["stop_reason"] == "no exact solution" and doc["anytime"]["time_to_first_s"] is None


def test_no_path_to_write_as_csv_is_a_warning(cli, plane_ply, tmp_path, monkeypatch):
    """A run that ends with no path at all still exits 1 (not 2) and says why nothing was written."""
    import ompl_slip.ompl.planning.solve as planning
    from dataclasses import replace

    real = planning.plan

    def no_path(*args, **kwargs):
        r = real(*args, **kwargs)
        return replace(r, states=r.states[:1], controls=r.controls[:0], durations=r.durations[:0])

    monkeypatch.setattr(planning, "plan", no_path)
    cs, png = tmp_path / "none.csv", tmp_path / "none.png"
    code, out, err = cli(["plan", "--terrain", str(plane_ply), "--start", *START, "--goal", *GOAL,
                                   "--first-solution", "--time", "0.001", "--output", str(cs), "--plot", str(png)])
    assert code == 1
    assert "path              : none" in out
    assert f"no path to write to {cs}" in err and f"no path to plot to {png}" in err
    assert not cs.exists() and not png.exists()


def test_scenario_shortcut(cli, tmp_path):
    """--scenario gives terrain, start, goal and tolerance; --goal overrides the scenario's."""
    code, out, err = cli(["plan", "--scenario", "cross_slope", "--goal", "10", "6", "--time", "10",
                                   "--seed", "0", "--first-solution"])
    assert code == 0, err
    assert "start (10, 2, 90 deg), goal (10, 6) within 0.5 m" in out


@pytest.mark.parametrize("extra, message", [
    (["--planner", "RTT"], "unknown planner 'RTT'; valid: RRT, KPIECE1, EST, SST, PDST, SyclopRRT, SyclopEST"),
    (["--alpha", "1"], "--alpha must lie in the open interval (0, 1), got 1.0"),
    (["--alpha", "0"], "--alpha must lie in the open interval (0, 1), got 0.0"),
    (["--alpha", "nan"], "--alpha must be a finite real number, got nan"),
    (["--mass", "0"], "--mass must be > 0 kg, got 0.0"),
    (["--mass", "inf"], "--mass must be a finite real number (in kg), got inf"),
    (["--time", "0"], "--time must be > 0 s, got 0.0"),
    (["--time", "nan"], "--time must be a finite real number (in s), got nan"),
    # beyond ~7.4e9 s OMPL's deadline overflowed into an instant "Timeout": a documented cap instead
    (["--time", "1e10"], "--time must be at most 2.592e+06 s (30 days), got 1e+10"),
    (["--optimize", "1e10"], "--optimize must be at most 2.592e+06 s (30 days), got 1e+10"),
    (["--goal-tolerance", "-1"], "--goal-tolerance must be > 0 m, got -1.0"),
    (["--seed", "-1"], "--seed must be an integer in [0, 4294967294], got -1"),
    (["--optimize", "-1"], "--optimize must be >= 0 s, got -1.0"),
    (["--first-solution", "--optimize", "1"], "--first-solution keeps the planner's first path: give it or --optimize"),
    (["--bound-tolerance", "-0.1"], "--bound-tolerance must be >= 0"),
    (["--optimize", "inf"], "--optimize must be a finite real number (in s), got inf"),
    (["--optimize", "1", "--propagator", "slip"], "--optimize needs --propagator ideal"),
    (["--propagator", "euler"], "unknown propagator 'euler'; valid: ideal, slip"),
    (["--resolution", "0"], "--resolution must be > 0 m"),
    (["--output", "plan.txt"], "--output plan.txt: unknown extension '.txt'; expected one of .json, .csv"),
    (["--output", "plan"], "--output plan: unknown extension '(none)'; expected one of .json, .csv"),
    (["--output", "/no/such/dir/plan.json"], "--output /no/such/dir/plan.json: no such directory /no/such/dir"),
    (["--plot", "plan.xyz"], "--plot plan.xyz: unknown extension '.xyz'; expected one of "),
    (["--plot", "/no/such/dir/plan.png"], "--plot /no/such/dir/plan.png: no such directory"),
    (["--slip-model", "/no/such/model.json"], "/no/such/model.json"),
    (["--start", "nan", "1", "90"], "--start X must be a finite real number (in m), got nan"),
    (["--start", "4", "1", "inf"], "--start YAW_DEG must be a finite real number (in deg), got inf"),
    (["--goal", "4", "nan"], "--goal Y must be a finite real number (in m), got nan"),
    (["--start", "30", "1", "90"], "start (30, 1) is outside the terrain's bounds x in [0, 8), y in [0, 8)"),
    (["--goal", "4", "-3"], "goal (4, -3) is outside the terrain's bounds"),
])
def test_bad_input_exits_2_with_one_line(cli, plane_ply, extra, message, usage_error):
    code, out, err = cli(_plane(plane_ply, *extra))
    usage_error(code, err, message)
    assert "status" not in out


def test_bad_terrain_files(cli, tmp_path, usage_error):
    bad = tmp_path / "corrupt.ply"
    bad.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 9\nend_header\n\x00\x01")
    for path, message in ((tmp_path / "missing.ply", "no such file"), (bad, str(bad))):
        code, _, err = cli(["plan", "--terrain", str(path), "--start", *START, "--goal", *GOAL])
        usage_error(code, err, message)


@pytest.mark.parametrize("yaw", ["450", "-270", "180", "-181"])
def test_a_start_heading_is_an_angle_any_value_wraps(cli, plane_ply, yaw):
    # issue 19.2: 180, 181, 270, -181, 400 deg were OMPL's "invalid start state (invalid bounds)"
    code, out, err = cli(_plane(plane_ply, "--start", "4", "1", yaw))
    assert code in (0, 1) and "Invalid start" not in out and "invalid" not in err.lower(), err
    wrapped = (float(yaw) + 180.0) % 360.0 - 180.0
    assert f"start (4, 1, {wrapped:g} deg)" in out


def test_terrain_needs_start_and_goal(cli, plane_ply, usage_error):
    code, _, err = cli(["plan", "--terrain", str(plane_ply), "--goal", *GOAL])
    usage_error(code, err, "--terrain needs --start X Y YAW_DEG and --goal X Y")


def test_unknown_scenario(cli, usage_error):
    code, _, err = cli(["plan", "--scenario", "moon"])
    usage_error(code, err, "unknown scenario 'moon'; valid: slope15")


def test_start_on_untraversable_ground(cli, wall_npy, usage_error):
    """A start on the 76 deg step itself is refused before planning (exit 2, names the start)."""
    code, _, err = cli(["plan", "--terrain", str(wall_npy), "--cell-size", "0.25",
                                 "--start", "5", "4.9", "90", "--goal", "5", "8"])
    usage_error(code, err, "start (5, 4.9)")


def test_argparse_errors_exit_2(cli, plane_ply):
    """Malformed values (argparse's own message: usage line and error, no traceback)."""
    for argv in (["plan", "--terrain", str(plane_ply), "--start", "4", "1", "--goal", *GOAL],
                 _plane(plane_ply, "--alpha", "abc"),
                 ["plan", "--terrain", str(plane_ply), "--scenario", "slope15"]):
        code, _, err = cli(argv)
        assert code == 2 and "Traceback" not in err and "error:" in err


def test_optimize_prints_and_records_the_durations(cli, plane_ply):
    code, out, err = cli(_plane(plane_ply, "--seed", "0", "--optimize", "1"))
    assert code == 0, err
    assert any(l.startswith("optimised") and "planned ->" in l and "re-timed ->" in l for l in out.splitlines())
    code, out, err = cli(_plane(plane_ply, "--seed", "0", "--optimize", "1", "--json"))
    assert code == 0, err
    doc = json.loads(out)
    o = doc["optimization"]
    assert o["duration_after_s"] < o["duration_before_s"]
    a = doc["anytime"]                                        # what the budget (1 s + 1 s here) bought
    assert a["budget_s"] == 6.0 and a["first_duration_s"] == o["duration_before_s"]
    assert a["final_duration_s"] == doc["duration_s"] and a["final_ratio"] == pytest.approx(doc["duration_ratio"])
    assert 0.0 < a["time_to_first_s"] < a["elapsed_s"] and a["stop_reason"] in ("budget used",
                                                                                 "within tolerance of the bound")


def test_the_default_says_what_the_budget_bought(cli, plane_ply):
    """No flag but a 2 s budget: the header names the anytime budget, the 'budget bought' line
    the first solution, the improvements, the ratio and why it stopped."""
    code, out, err = cli(["plan", "--terrain", str(plane_ply), "--start", *START, "--goal", *GOAL,
                                   "--time", "2", "--seed", "1"])
    assert code == 0, err
    assert "2 s budget (anytime, stops within 5% of the bound)" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("budget bought     : first solution "))
    assert "improvements ->" in line and "x the bound);" in line
    assert line.endswith(" s") and ("budget used" in line or "within 5% of the bound: stopped after" in line)
    assert "verification      : passed" in out


def test_map_coordinates_with_lon_and_lat_swapped_is_one_line(cli, tmp_path, usage_error):
    # issue 19.7: PROJ's "Invalid latitude" was a traceback
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import from_origin

    tif = tmp_path / "geo.tif"
    with rasterio.open(tif, "w", driver="GTiff", width=50, height=50, count=1, dtype="float32", crs="EPSG:4326",
                       transform=from_origin(120.0, 45.001, 2e-5, 2e-5)) as f:
        f.write(np.zeros((50, 50), "float32"), 1)
    code, out, err = cli(["plan", "--terrain", str(tif), "--reproject", "--map-coordinates", "--start", "45.0005",
                                   "120.0002", "0", "--goal", "45.0006", "120.0006", "--time", "1"])
    usage_error(code, err, "--map-coordinates: --start/--goal: cannot transform (45.0005, 120.0002)")
    assert "Invalid latitude" in err


def test_a_box_on_the_ground_is_driven_round(cli, scene, tmp_path):
    """Issue 33: ``plan --terrain box.ply --start 2 10 0 --goal 18 10 --seed 2`` never drives
    over the 2 x 2 x 1 m box on [9, 11]^2 (vertical sides): the plan goes round it. (On main
    0a8222c this seed drove 0.65 m into the box's footprint and passed verification.)"""
    box, js = tmp_path / "box.ply", tmp_path / "plan.json"
    write_ply(scene("box"), box)
    code, out, err = cli(["plan", "--terrain", str(box), "--start", "2", "10", "0", "--goal", "18", "10",
                                   "--seed", "2", "--output", str(js)])
    assert code == 0, err
    assert "status            : Exact solution" in out and "verification      : passed" in out
    doc = json.loads(js.read_text())
    x, y = np.asarray(doc["trajectory"]["x"]), np.asarray(doc["trajectory"]["y"])
    assert len(x) > 100
    # no sample on the footprint, nor a chord through it (samples at most 0.3 m/s * 0.05 s apart,
    # so a chord that cut a corner would put a sample within 0.015 m of it)
    gap = np.maximum(np.abs(x - 10.0), np.abs(y - 10.0)) - 1.0
    assert gap.min() > 0.015
    assert doc["verification"]["ground_breaks"] == 0 and doc["verification"]["first_break"] is None


def test_surface_is_recorded_in_the_plan_file(cli, tmp_path):
    """--surface (issue 36): the plan is made and verified on the declared surface, and the plan
    file records it for whoever re-verifies it (`robustness` reads it back)."""
    import json

    c = (np.arange(20) + 0.5) * 0.5
    x, _ = np.meshgrid(c, c)
    dem = tmp_path / "tilt.npy"
    np.save(dem, 0.05 * x)                         # 2.9 deg rising along +x
    out = tmp_path / "plan.json"
    code, text, err = cli(["plan", "--terrain", str(dem), "--cell-size", "0.5", "--surface", "nw-se",
                                    "--start", "1", "5", "0", "--goal", "8", "5", "--seed", "1", "-o", str(out)])
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc["terrain"]["surface"] == "nw-se" and doc["verification"]["passed"]
    assert "nw-se triangulation" in doc["verification"]["surface"]
