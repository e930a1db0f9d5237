"""``ompl-slip benchmark``: exit codes, outputs, and a clean interpreter exit.

The terrain is a small 8 deg plane written to a PLY file (8 m x 8 m, 1 m grid squares), so that
a run takes well under a second. In-process calls go through ``main(argv)``; one subprocess
runs the installed console script to check stderr for nanobind's leak report.
"""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys

import pytest

from ompl_slip.cli import main

BASE = ["benchmark", "--start", "4", "1", "90", "--goal", "4", "7", "--time", "1"]


def test_benchmark_writes_log_db_plot_and_table(plane_ply, tmp_path, capsys):
    log, db, png = tmp_path / "b.log", tmp_path / "b.db", tmp_path / "b.png"
    rc = main(BASE + ["--terrain", str(plane_ply), "--planners", "RRT,PDST", "--runs", "2",
                      "--seed", "1", "-o", str(log), "--db", str(db), "--plot", str(png)])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert log.read_text().startswith("OMPL version")
    assert png.stat().st_size > 0
    con = sqlite3.connect(db)
    try:
        rows = con.execute("SELECT plannerConfigs.name, COUNT(*), SUM(verify_passed IS NOT NULL) FROM runs "
                           "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id "
                           "GROUP BY plannerConfigs.name ORDER BY 1").fetchall()
    finally:
        con.close()
    assert [r[:2] for r in rows] == [("control_RRT", 2), ("control_pyPDST", 2)]
    lines = out.splitlines()
    assert lines[0].startswith("ompl-slip_plane8: 2 planners x 2 runs, 1 s each")
    assert lines[1].split()[:4] == ["planner", "ran", "runs", "success"]
    assert any(line.startswith("RRT ") for line in lines) and any(line.startswith("PDST ") for line in lines)
    assert f"wrote OMPL's benchmark log to {log}" in out
    assert "PDST run 2/2 done" in err  # the progress bar (a line per planner when not a terminal)


def test_json_output(plane_ply, tmp_path, capsys):
    rc = main(BASE + ["--terrain", str(plane_ply), "--runs", "1", "--no-progress", "--json",
                      "-o", str(tmp_path / "j.log")])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert err == ""
    doc = json.loads(out)
    assert doc["planners"] == ["RRT"] and len(doc["runs"]) == 1
    assert doc["summary"][0]["planner"] == "RRT"
    assert set(doc["runs"][0]) >= {"max_rho_s", "max_rho_beta", "path_duration", "slope_top_speed",
                                   "verify_passed"}


def test_bad_planner_name_lists_the_valid_ones(plane_ply, tmp_path, capsys):
    rc = main(BASE + ["--terrain", str(plane_ply), "--planners", "RRT,RTT", "-o", str(tmp_path / "x.log")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("ompl-slip: error: unknown planner 'RTT'; valid: RRT, KPIECE1, EST, SST, PDST")
    assert not (tmp_path / "x.log").exists()


def test_bad_terrain_file(tmp_path, capsys):
    bad = tmp_path / "bad.ply"
    bad.write_text("not a mesh\n")
    assert main(BASE + ["--terrain", str(tmp_path / "missing.ply")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(BASE + ["--terrain", str(bad)]) == 2
    assert capsys.readouterr().err.startswith("ompl-slip: error: ")


@pytest.mark.parametrize("extra, match", [
    (["--runs", "0"], "--runs must be an integer >= 1, got 0"),
    (["--time", "-1"], "--time must be > 0"),
    (["--append"], "--append needs --db"),
    (["--db", "/no/such/dir/x.db"], "no such directory"),
    (["--propagator", "euler"], "unknown propagator 'euler'; valid: ideal, slip"),
])
def test_bad_arguments_exit_2(plane_ply, tmp_path, capsys, extra, match):
    rc = main(BASE + ["--terrain", str(plane_ply), "-o", str(tmp_path / "x.log")] + extra)
    assert rc == 2
    assert match in capsys.readouterr().err


def test_terrain_needs_start_and_goal(plane_ply, capsys):
    assert main(["benchmark", "--terrain", str(plane_ply)]) == 2
    assert "--terrain needs --start" in capsys.readouterr().err


def test_unknown_scenario(capsys):
    assert main(["benchmark", "--scenario", "moon"]) == 2
    assert "unknown scenario 'moon'; valid: slope15" in capsys.readouterr().err


def test_subprocess_exits_clean(plane_ply, tmp_path):
    """The console script, as a user runs it: exit 0 and no 'nanobind: leaked' lines."""
    exe = os.path.join(os.path.dirname(sys.executable), "ompl-slip")
    cmd = [exe] if os.path.exists(exe) else [sys.executable, "-m", "ompl_slip.cli"]
    proc = subprocess.run(cmd + BASE + ["--terrain", str(plane_ply), "--planners", "RRT,SST",
                                        "--runs", "1", "--time", "0.5", "--db", str(tmp_path / "s.db")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "nanobind" not in proc.stderr, proc.stderr
    assert (tmp_path / "benchmark-plane8.log").exists()  # the default log name, in the working directory
    assert not list(tmp_path.glob("*.console"))          # OMPL's console capture stays off


def test_declared_input_errors_are_planned_verified_and_logged(plane_ply, tmp_path, capsys):
    """--slope-sigma / --mass-sigma: the runs plan and verify under the errors (every solved run's
    re-simulation has max rho < 1 with the CVaR over them), and the log records the sigmas as
    experiment parameters (Planner Arena shows them); exact inputs log none."""
    log = tmp_path / "e.log"
    rc = main(BASE + ["--terrain", str(plane_ply), "--runs", "2", "--seed", "3", "--no-progress", "--json",
                      "--slope-sigma", "2", "--mass-sigma", "10", "-o", str(log)])
    out, err = capsys.readouterr()
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["parameters"]["slope_sigma_deg"] == 2.0 and doc["parameters"]["mass_sigma_kg"] == 10.0
    solved = [r for r in doc["runs"] if r["solved"]]
    assert solved and all(r["verify_passed"] and r["max_rho_s"] < 1 and r["max_rho_beta"] < 1 for r in solved)
    text = log.read_text()
    assert "slope_sigma_deg REAL = 2.0" in text and "mass_sigma_kg REAL = 10.0" in text
    assert main(BASE + ["--terrain", str(plane_ply), "--runs", "1", "--no-progress", "-o", str(tmp_path / "x.log")]) == 0
    capsys.readouterr()
    assert "sigma" not in (tmp_path / "x.log").read_text()
