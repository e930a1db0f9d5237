"""ompl-slip campaign: a spec file plus flags, the table and figure written, resume, bad input.

Runs on local threads (``--executor local``) to stay fast; the Dask path is tested in
tests/campaign/test_campaign_engine.py."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from ompl_slip.cli import main


@pytest.fixture()
def spec(tmp_path):
    y = (np.arange(32) + 0.5) * 0.25
    np.save(tmp_path / "plane.npy", np.tile(math.tan(math.radians(8.0)) * y[:, None], (1, 32)))
    doc = {"name": "tiny", "terrains": [{"name": "plane", "file": "plane.npy", "cell_size": 0.25,
                                         "start": [4, 1, 90], "goal": [4, 7]}],
           "seeds": 1, "time_limit": 5, "first_solution": True}
    path = tmp_path / "c.json"
    path.write_text(json.dumps(doc))
    return path


def test_campaign_writes_the_table_and_figure_and_resumes(spec, tmp_path, capsys):
    out, png = tmp_path / "runs.csv", tmp_path / "runs.png"
    code = main(["campaign", str(spec), "-o", str(out), "--masses", "50,80", "--executor", "local",
                 "--plot", str(png), "--no-progress"])
    stdout, err = capsys.readouterr()
    assert code == 0, err
    assert "tiny: 2 case(s) x 1 seed(s) (0) = 2 runs, 5 s limit" in stdout
    assert "| plane m=50 a=0.7 RRT | RRT (native) | 1/1    | 0" in stdout
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["mass_kg"], r["status"]) for r in rows] == [("50.0", "Exact solution"), ("80.0", "Exact solution")]
    assert png.stat().st_size > 10_000
    assert main(["campaign", str(spec), "-o", str(out), "--masses", "50,80", "--executor", "local",
                 "--no-progress"]) == 0
    assert "resumed: 2 run(s) were already in" in capsys.readouterr().out


@pytest.mark.parametrize("argv, match", [
    (["--output", "{tmp}/r.txt"], "--output {tmp}/r.txt: unknown extension '.txt'; expected one of .csv"),
    (["--output", "{tmp}/r.csv", "--alphas", "0.7,x"], "--alphas must be comma-separated numbers, got '0.7,x'"),
    (["--output", "{tmp}/r.csv", "--planners", "RTT"], "unknown planner 'RTT'; valid: RRT"),
    (["--output", "{tmp}/r.csv", "--seeds", "a"], "--seeds must be a count N or comma-separated seeds"),
    (["--output", "{tmp}/r.csv", "--time", "-1"], "time_limit must be > 0 s, got -1.0"),
    # issue 19: counts and budgets with documented caps (docs/errors.md), refused before any work
    (["--output", "{tmp}/r.csv", "--seeds", "1000000000000"],
     "seeds: 1000000000000 seeds is more than a campaign runs per case (100000); split the study"),
    (["--output", "{tmp}/r.csv", "--seeds", "1,99999999999999999999"], "seeds must be an integer in [0, 4294967294]"),
    (["--output", "{tmp}/r.csv", "--time", "1e308"], "time_limit must be at most 2.592e+06 s (30 days), got 1e+308"),
    (["--output", "{tmp}/r.csv", "--timeout-margin", "1e308"], "timeout_margin must be at most 2.592e+06 s"),
])
def test_bad_input_is_one_line_and_exit_2(spec, tmp_path, capsys, argv, match):
    argv = [a.format(tmp=tmp_path) for a in argv]
    assert main(["campaign", str(spec), *argv, "--executor", "local"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ompl-slip: error: ") and match.format(tmp=tmp_path) in err and "\n" not in err


@pytest.mark.parametrize("address, match", [
    ("not a url", "scheduler not a url: not a Dask scheduler address (missing port number"),
    ("http://127.0.0.1:1", "scheduler http://127.0.0.1:1: not a Dask scheduler address (unknown address scheme 'http'"),
])
def test_a_scheduler_that_is_no_address_is_one_line(spec, tmp_path, capsys, address, match):
    pytest.importorskip("distributed")
    assert main(["campaign", str(spec), "-o", str(tmp_path / "r.csv"), "--scheduler", address, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("ompl-slip: error: ") and match in err[-1] and not (tmp_path / "r.csv").exists()


def _spec_with(tmp_path, **site) -> str:
    y = (np.arange(32) + 0.5) * 0.25
    np.save(tmp_path / "plane.npy", np.tile(math.tan(math.radians(8.0)) * y[:, None], (1, 32)))
    entry = {"name": "plane", "file": "plane.npy", "cell_size": 0.25, "start": [4, 1, 90], "goal": [4, 7]}
    entry.update(site)
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"terrains": [entry], "seeds": 1, "time_limit": 5, "first_solution": True}))
    return str(path)


@pytest.mark.parametrize("site, match", [
    ({"file": 123}, r"terrains\[0\] file: expected a non-empty string, got 123"),
    ({"file": None}, r"terrains\[0\] file: expected a non-empty string, got None"),
    ({"name": ["a"]}, r"terrains\[0\] name: expected a non-empty string, got \['a'\]"),
    ({"start": [4, 1, float("nan")]}, r"terrains\[0\] start: expected 3 finite numbers"),
])
def test_bad_site_values_are_one_line_errors(tmp_path, capsys, site, match):
    spec = _spec_with(tmp_path, **site)
    assert main(["campaign", spec, "-o", str(tmp_path / "r.csv"), "--executor", "local", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ompl-slip: error: ") and "\n" not in err and "Traceback" not in err
    import re
    assert re.search(match, err), err


def test_a_start_heading_outside_180_is_wrapped_and_runs(tmp_path, capsys):
    # issue 19.2: [4, 1, 450] is the same heading as 90 deg; before, every run was "Invalid start", exit 0
    spec = _spec_with(tmp_path, start=[4, 1, 450])
    out = tmp_path / "r.csv"
    assert main(["campaign", spec, "-o", str(out), "--executor", "local", "--no-progress"]) == 0, capsys.readouterr().err
    with open(out, newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["status"] == "Exact solution" and float(row["start_yaw_rad"]) == pytest.approx(math.pi / 2)


def test_an_output_linked_onto_the_spec_is_refused_and_the_spec_untouched(tmp_path, capsys):
    pytest.importorskip("pyarrow")
    spec = _spec_with(tmp_path)
    before = open(spec, "rb").read()
    (tmp_path / "r.parquet").symlink_to(spec)
    assert main(["campaign", spec, "-o", str(tmp_path / "r.csv"), "--executor", "local", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "output (Parquet copy)" in err and "the same file as the input SPEC" in err
    assert open(spec, "rb").read() == before and not (tmp_path / "r.csv").exists()


def test_needs_a_spec_or_scenarios(tmp_path, capsys):
    assert main(["campaign", "-o", str(tmp_path / "r.csv")]) == 2
    assert "give a campaign file SPEC or --scenarios" in capsys.readouterr().err


def test_plot_campaign_draws_the_stats():
    from ompl_slip.campaign.table import case_stats
    from ompl_slip.plotting import plot_campaign

    rows = [{"run_id": f"{c}{i}", "case": c, "status": "Exact solution", "solved": True,
             "solve_time_s": t, "duration_s": d, "planner_ran": "RRT", "implementation": "native"}
            for c, i, t, d in [("a", 0, 0.5, 100.0), ("a", 1, 1.5, 120.0), ("b", 0, 2.0, 90.0)]]
    rows.append({"run_id": "b1", "case": "b", "status": "Timeout", "solved": False, "solve_time_s": 5.0})
    out = plot_campaign(case_stats(rows))
    assert out["times"] == [[0.5, 1.5], [2.0, 5.0]] and out["durations"] == [[100.0, 120.0], [90.0]]
    assert out["success"] == [100.0, 50.0] and [b.get_width() for b in out["bars"]] == [100.0, 50.0]   # one row per case


def _catches_sigint(pid: int) -> bool:
    """Whether process ``pid`` has a handler for SIGINT (its /proc status's SigCgt mask; Linux)."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            mask = next(int(line.split()[1], 16) for line in fh if line.startswith("SigCgt:"))
    except (OSError, StopIteration):
        return True                     # no /proc: fall back to the plain delay
    return bool(mask & (1 << (2 - 1)))


def _interrupted(tmp_path, delay, *extra):
    """Run ompl-slip campaign in its own process group and send SIGINT to the whole group after
    ``delay`` s, as a terminal's Ctrl-C does; (exit code, stderr)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    exe = os.path.join(os.path.dirname(sys.executable), "ompl-slip")
    proc = subprocess.Popen([exe, "campaign", "--scenarios", "slope15", "--seeds", "4", "--time", "10",
                             "--planners", "SST", "-o", str(tmp_path / "r.csv"), "--no-progress", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    # ``delay`` counts from Python's own SIGINT handler (its interpreter set up: bit 2 of the
    # process's caught-signal mask), not from the fork: on a loaded machine 0.2 s after the fork
    # can come before the interpreter is up, where the default action kills the process (-2)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and proc.poll() is None and not _catches_sigint(proc.pid):
        time.sleep(0.01)
    time.sleep(delay)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


@pytest.mark.parametrize("delay", [0.2, 6.0])   # during the package's import; during the runs
def test_ctrl_c_is_one_line_and_exit_130(tmp_path, delay):
    """Issue 19.6: the run's fresh process (its own session) and Dask's workers (started with
    SIGINT ignored) leave the Ctrl-C to this process: no traceback from any of them."""
    code, err = _interrupted(tmp_path, delay, "--executor", "local")
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    lines = [line for line in err.splitlines() if not line.startswith("running on")]
    assert len(lines) == 1 and lines[0].startswith("ompl-slip: interrupted"), err


def test_a_spec_that_lists_its_cases(tmp_path, cli, usage_error):
    """Two listed cases, each with its own mass and time limit: one row each, labelled as listed;
    the grid's flags and --time are refused with such a spec, in one line."""
    y = (np.arange(32) + 0.5) * 0.25
    np.save(tmp_path / "plane.npy", np.tile(math.tan(math.radians(8.0)) * y[:, None], (1, 32)))
    spec = tmp_path / "c.json"
    spec.write_text(json.dumps({"terrains": [{"name": "plane", "file": "plane.npy", "cell_size": 0.25,
                                              "start": [4, 1, 90], "goal": [4, 7]}], "seeds": 1,
                                "first_solution": True, "cases": [{"label": "light", "mass": 20, "time_limit": 4},
                                          {"label": "heavy", "mass": 80, "time_limit": 6}]}))
    out = tmp_path / "runs.csv"
    code, stdout, err = cli(["campaign", str(spec), "-o", str(out), "--executor", "local", "--no-progress"])
    assert code == 0, err
    assert "2 case(s) x 1 seed(s) (0) = 2 runs, 4/6 s limit" in stdout
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["case"], r["mass_kg"], r["time_limit_s"], r["status"]) for r in rows] == [
        ("light", "20.0", "4.0", "Exact solution"), ("heavy", "80.0", "6.0", "Exact solution")]
    usage_error(*cli(["campaign", str(spec), "-o", str(out), "--time", "3"])[::2],
                f"--time: case 'light' of {spec} has its own time_limit")
    usage_error(*cli(["campaign", str(spec), "-o", str(out), "--masses", "20,40"])[::2],
                "give the cases or the grid (masses, alphas, planners, propagators), not both")


def test_input_error_flags_set_every_case(spec, tmp_path, cli, usage_error):
    out = tmp_path / "runs.csv"
    code, stdout, err = cli(["campaign", str(spec), "-o", str(out), "--slope-sigma", "1", "--mass-sigma", "10",
                             "--executor", "local", "--no-progress"])
    assert code == 0, err
    assert "; input errors slope_deg 1, mass_kg 10" in stdout
    with open(out, newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["run_id"] == "plane/m50/a0.7/RRT/ideal/t5/first/u1,0,10,0,0,0/s0" and row["status"] == "Exact solution"
    assert (row["slope_sigma_deg"], row["heading_sigma_deg"], row["mass_sigma_kg"]) == ("1.0", "0.0", "10.0")
    usage_error(*cli(["campaign", str(spec), "-o", str(out), "--speed-sigma", "-0.1"])[::2],
                "--speed-sigma must be >= 0 (a standard deviation)")
