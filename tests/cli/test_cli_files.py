"""Issue 13 through the CLI: every output validated before the work, never an input nor another
output, written whole or not at all (a full disk is the kernel's file-size limit in a child
process), strict JSON on stdout, and Ctrl-C as one line with exit 130.

Terrains are the small ones of the other CLI tests: an 8 deg plane (PLY) and a DEM cut by a
1 m step, across which no path exists (a planner then runs until its time limit).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from ompl_slip.cli import main
from ompl_slip.models.dataset import synthetic_dataset, write_dataset

START, GOAL = ["4", "1", "90"], ["4", "7"]
OLD = b"the user's file\n"


@pytest.fixture(scope="module")
def wall_npy(tmp_path_factory) -> Path:
    z = np.zeros((40, 40))
    z[20:, :] = 1.0                      # a 1 m step at y = 5 m (0.25 m cells): no path across
    path = tmp_path_factory.mktemp("terrain") / "wall.npy"
    np.save(path, z)
    return path


@pytest.fixture(scope="module")
def data_csv(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("data") / "d.csv"
    write_dataset(synthetic_dataset(noise_sigma=0.01, seed=4), path, speed=True)
    return path


def _old(path: Path) -> Path:
    path.write_bytes(OLD)
    return path


def _error(capsys, argv, message: str) -> None:
    code = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("ompl-slip: error: "), err
    assert message in lines[0], lines[0]


def _plan(terrain: Path, *extra: str) -> list[str]:
    return ["plan", "--terrain", str(terrain), "--start", *START, "--goal", *GOAL, "--time", "5", "--first-solution",
            *extra]


# -- validated before any work, old files untouched (13.2) ---------------------------------------

def test_fit_with_a_bad_plot_leaves_the_model_file(capsys, tmp_path, data_csv):
    good = _old(tmp_path / "good.json")
    _error(capsys, ["fit", str(data_csv), "--output", str(good), "--plot", str(tmp_path / "f.xyz")],
           "--plot " + str(tmp_path / "f.xyz") + ": unknown extension '.xyz'")
    assert good.read_bytes() == OLD


def test_riskmap_with_a_bad_plot_leaves_the_arrays(capsys, tmp_path, plane_ply):
    npz = _old(tmp_path / "r.npz")
    _error(capsys, ["riskmap", "--terrain", str(plane_ply), "--output", str(npz),
                    "--plot", str(tmp_path / "x.xyz")], "unknown extension '.xyz'")
    assert npz.read_bytes() == OLD


def test_benchmark_with_a_bad_plot_leaves_log_and_database(capsys, tmp_path, plane_ply):
    log, db = _old(tmp_path / "b.log"), _old(tmp_path / "b.db")
    _error(capsys, ["benchmark", "--terrain", str(plane_ply), "--start", *START, "--goal", *GOAL,
                    "--runs", "1", "--time", "0.5", "--no-progress", "--output", str(log), "--db", str(db),
                    "--plot", str(tmp_path / "x.xyz")], "unknown extension '.xyz'")
    assert log.read_bytes() == OLD and db.read_bytes() == OLD


def test_an_unwritable_folder_is_found_before_the_terrain_is_read(capsys):
    """/proc/self takes no new file, even for root; the missing terrain is never reached."""
    _error(capsys, ["riskmap", "--terrain", "/no/such/terrain.ply", "--output", "/proc/self/r.npz"],
           "--output /proc/self/r.npz: cannot write in directory /proc/")


# -- an output is never an input nor another output (13.3) ---------------------------------------

def test_riskmap_has_a_fixed_extension_and_never_replaces_its_terrain(capsys, tmp_path, plane_ply):
    before = plane_ply.read_bytes()
    _error(capsys, ["riskmap", "--terrain", str(plane_ply), "--output", str(plane_ply)],
           "unknown extension '.ply'; expected one of .npz")
    alias = tmp_path / "alias.npz"
    alias.symlink_to(plane_ply)
    _error(capsys, ["riskmap", "--terrain", str(plane_ply), "--output", str(alias)],
           "the same file as the input --terrain")
    assert plane_ply.read_bytes() == before


def test_fit_never_replaces_its_dataset(capsys, tmp_path, data_csv):
    before = data_csv.read_bytes()
    _error(capsys, ["fit", str(data_csv), "--output", str(data_csv)], "unknown extension '.csv'")
    link = tmp_path / "m.json"
    link.symlink_to(data_csv)
    _error(capsys, ["fit", str(data_csv), "--output", str(link)], "the same file as the input DATA.csv")
    assert data_csv.read_bytes() == before


def test_plan_never_replaces_its_slip_model(capsys, tmp_path, plane_ply):
    from ompl_slip import SlipModel

    model = tmp_path / "m.json"
    SlipModel().save(model)
    before = model.read_bytes()
    _error(capsys, _plan(plane_ply, "--slip-model", str(model), "--output", str(model)),
           "the same file as the input --slip-model")
    assert model.read_bytes() == before


def test_benchmark_log_and_database_are_two_files(capsys, tmp_path, plane_ply):
    base = ["benchmark", "--terrain", str(plane_ply), "--start", *START, "--goal", *GOAL, "--runs", "1",
            "--no-progress"]
    _error(capsys, base + ["--output", str(plane_ply)], "unknown extension '.ply'; expected one of .log")
    x = tmp_path / "x.db"
    _error(capsys, base + ["--output", str(tmp_path / "x.log"), "--db", str(tmp_path / "x.log")],
           "--db " + str(tmp_path / "x.log") + ": unknown extension '.log'")
    (tmp_path / "x.log").symlink_to(x)
    _error(capsys, base + ["--output", str(tmp_path / "x.log"), "--db", str(x)], "the same file as --output")


# -- strict JSON, strings untouched (issue 10) ----------------------------------------------------

def test_json_keeps_strings_and_writes_null_for_non_finite_numbers(capsys, wall_npy, plane_ply):
    code = main(_plan(plane_ply, "--json", "--seed", "3"))
    out, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads(out)                                # strict: json.loads refuses NaN/Infinity
    assert doc["terrain"]["source"] == str(plane_ply) and "terrainNaN" in doc["terrain"]["source"]
    code = main(["plan", "--terrain", str(wall_npy), "--cell-size", "0.25", "--start", "5", "2", "90",
                 "--goal", "5", "8", "--time", "0.2", "--json"])
    out, _ = capsys.readouterr()
    assert code == 1
    assert "NaN" not in out and "Infinity" not in out
    json.loads(out, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))


# -- a full disk (13.2): RLIMIT_FSIZE in a child, the real write(2) fails -------------------------

def _cli_with_file_limit(argv: list[str], limit: int) -> subprocess.CompletedProcess:
    code = textwrap.dedent(f"""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        from ompl_slip.cli import main
        resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, resource.RLIM_INFINITY))
        sys.exit(main({argv!r}))
    """)
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180, env=env)


@pytest.mark.parametrize("name, extra", [
    ("plan.json", ()),
    ("plan.csv", ()),
    ("risk.npz", ("riskmap",)),
])
def test_full_disk_keeps_the_old_output(tmp_path, plane_ply, name, extra):
    target = _old(tmp_path / name)
    if extra:
        argv = ["riskmap", "--terrain", str(plane_ply), "--output", str(target)]
    else:
        argv = _plan(plane_ply, "--seed", "1", "--output", str(target))
    proc = _cli_with_file_limit(argv, 4096)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1, proc.stderr
    assert lines[-1].startswith(f"ompl-slip: error: {target}: cannot write") and "File too large" in lines[-1]
    assert "Traceback" not in proc.stderr
    assert target.read_bytes() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


# -- Ctrl-C (13.6) ------------------------------------------------------------------------------

def test_ctrl_c_is_one_line_and_exit_130(tmp_path, plane_ply):
    """SIGINT while a plan spends its 60 s budget (RRT's first solution comes in well under a
    second, then the improvement phase runs; --bound-tolerance 0: no early stop)."""
    out = _old(tmp_path / "plan.json")
    proc = subprocess.Popen(
        [sys.executable, "-m", "ompl_slip.cli", "-v", "plan", "--terrain", str(plane_ply), "--start", *START,
         "--goal", *GOAL, "--time", "60", "--bound-tolerance", "0", "--output", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ, MPLBACKEND="Agg"))
    for line in proc.stdout:              # planning has started when OMPL says so (on stdout)
        if "Starting planning" in line:
            break
    time.sleep(0.5)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - t0 < 20.0
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "ompl-slip: interrupted"
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert out.read_bytes() == OLD
