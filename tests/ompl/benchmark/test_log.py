"""ompl_slip.ompl.benchmark.log and how the benchmark uses it: a log cut short (a full disk) is
never reported as written, never replaces an existing log, and never reaches OMPL's reader
(which loops forever on it).

The full disk is the kernel's file-size limit (RLIMIT_FSIZE = 4096 bytes) in a child process, so
the write that fails is OMPL's own C++ ``saveResultsToFile``, which still returns true.
"""

from __future__ import annotations

import gc
import math
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ompl_slip.errors import ParameterError
from ompl_slip.ompl.benchmark.run import run_benchmark, write_database
from ompl_slip.ompl.benchmark.log import BenchmarkLogError, check_log

START, GOAL = (4.0, 1.0, math.pi / 2), (4.0, 7.0)
TERRAIN_CODE = """
import math, numpy as np
from ompl_slip import Terrain
y = (np.arange(80) + 0.5) * 0.1
terrain = Terrain.from_heightmap(np.tile((math.tan(math.radians(8.0)) * y)[:, None], (1, 80)), 0.1,
                                 source="plane8")
"""


@pytest.fixture(scope="module")
def log_file(tmp_path_factory) -> Path:
    """A real two-planner, one-run log on the 8 deg plane (0.5 s per run at most)."""
    scope: dict = {}
    exec(TERRAIN_CODE, scope)  # noqa: S102 - the same terrain as the child processes below
    path = tmp_path_factory.mktemp("log") / "run.log"
    run_benchmark(scope["terrain"], START, GOAL, ["RRT", "KPIECE1"], runs=1, time_limit=0.5,
                  log_path=path)
    gc.collect()
    return path


@pytest.fixture
def deadline():
    """Fail (instead of hanging the suite) if the block takes more than 20 s."""
    def on_alarm(*_):
        raise TimeoutError("took more than 20 s: OMPL's reader looping on a cut log?")
    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def test_a_complete_log_passes_with_its_counts(log_file: Path) -> None:
    assert check_log(log_file, planners=2, runs=1) == {"control_RRT": 1, "control_KPIECE1": 1}


def test_every_cut_of_the_log_is_refused(log_file: Path, tmp_path: Path) -> None:
    data = log_file.read_bytes()
    line_ends = [i + 1 for i, b in enumerate(data) if b == ord("\n")]
    cuts = sorted(set(line_ends[:-1]) | set(range(0, len(data) - 1, 7)))
    cut_path = tmp_path / "cut.log"
    for n in cuts:
        cut_path.write_bytes(data[:n])
        with pytest.raises(BenchmarkLogError, match=r"cut\.log: (empty|incomplete)"):
            check_log(cut_path)


def test_wrong_counts_and_trailing_text_are_refused(log_file: Path, tmp_path: Path) -> None:
    with pytest.raises(BenchmarkLogError, match="2 planner sections, expected 3"):
        check_log(log_file, planners=3)
    with pytest.raises(BenchmarkLogError, match="expected 2 runs per planner, found 1 for control_RRT"):
        check_log(log_file, runs=2)
    extra = tmp_path / "extra.log"
    extra.write_text(log_file.read_text() + "garbage\n")
    with pytest.raises(BenchmarkLogError, match="expected the end of the log after the last planner"):
        check_log(extra)


def test_a_run_record_missing_values_is_refused(log_file: Path, tmp_path: Path) -> None:
    lines = log_file.read_text().split("\n")
    k = next(i for i, line in enumerate(lines) if line == "1 runs")
    lines[k + 1] = "; ".join(lines[k + 1].split("; ")[:3]) + "; "     # 3 of 18+ values
    bad = tmp_path / "short.log"
    bad.write_text("\n".join(lines))
    with pytest.raises(BenchmarkLogError, match=rf"run 1: \d+ values at line {k + 2}"):
        check_log(bad)


def test_write_database_refuses_a_cut_log_and_keeps_the_database(log_file: Path, tmp_path: Path,
                                                                 deadline) -> None:
    db = tmp_path / "arena.db"
    write_database([log_file], db)
    before = db.read_bytes()
    text = log_file.read_text()
    cut = tmp_path / "cut.log"
    cut.write_text(text[: text.index("|>>>")])          # inside the setup block: the reader's loop
    with pytest.raises(BenchmarkLogError, match=r"expected '\|>>>' closing the setup description"):
        write_database([cut], db, append=True)
    assert db.read_bytes() == before
    con = sqlite3.connect(db)
    try:
        assert con.execute("SELECT COUNT(*) FROM experiments").fetchone() == (1,)
    finally:
        con.close()


def test_outputs_may_not_be_inputs_or_each_other(tmp_path: Path) -> None:
    scope: dict = {}
    exec(TERRAIN_CODE, scope)  # noqa: S102
    same = tmp_path / "x.log"
    with pytest.raises(ParameterError, match="db_path .*x.log: the same file as log_path"):
        run_benchmark(scope["terrain"], START, GOAL, ["RRT"], runs=1, time_limit=0.5,
                      log_path=same, db_path=same)
    assert not same.exists()


def test_full_disk_while_ompl_writes_the_log(tmp_path: Path) -> None:
    log_path, db_path = tmp_path / "b.log", tmp_path / "b.db"
    log_path.write_text("the old log\n")
    db_path.write_bytes(b"the old database")
    code = TERRAIN_CODE + textwrap.dedent(f"""
        import resource, signal, sys
        from ompl_slip.errors import OutputError
        from ompl_slip.ompl.benchmark.run import run_benchmark
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, resource.RLIM_INFINITY))
        try:
            run_benchmark(terrain, {START!r}, {GOAL!r}, ["RRT"], runs=1, time_limit=0.5,
                          log_path={str(log_path)!r}, db_path={str(db_path)!r})
        except OutputError as exc:
            print(exc)
            sys.exit(3)
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "benchmark log came out incomplete" in proc.stdout
    assert log_path.read_text() == "the old log\n"
    assert db_path.read_bytes() == b"the old database"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.db", "b.log"]
