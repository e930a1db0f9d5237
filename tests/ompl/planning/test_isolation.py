"""ompl_slip.ompl.planning.isolation: the fresh worker process gets its call and returns its outcome
through pipes (no file in the temporary folder) and dies with its parent, even a SIGKILLed one.

"A child that kills its parent" stands in for an operator's ``kill -9``: a middle process calls
:func:`call_in_fresh_process`; the worker writes its pid, SIGKILLs the middle process, then
would sleep for 60 s. The worker must be gone within seconds.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from ompl_slip.ompl.planning.isolation import WorkerError, call_in_fresh_process


def _alive(pid: int) -> bool:
    """The process exists and is not a zombie (a dead child nobody reaped yet)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_round_trip_and_errors_without_a_temporary_folder(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("TMPDIR", str(tmp_path / "does-not-exist"))   # no file may be needed
    assert call_in_fresh_process("math", "hypot", 3.0, 4.0) == 5.0
    with pytest.raises(ValueError, match="math domain error"):
        call_in_fresh_process("math", "sqrt", -1.0)
    big = call_in_fresh_process("builtins", "bytes", 5_000_000)      # >> a pipe's 64 KiB buffer
    assert big == bytes(5_000_000)


def test_a_worker_that_dies_without_a_result(tmp_path: Path) -> None:
    with pytest.raises(WorkerError, match=r"exited with status 7 and no result"):
        call_in_fresh_process("os", "_exit", 7)


def test_calls_from_several_threads_get_their_own_workers() -> None:
    out: dict[int, float] = {}

    def call(k: int) -> None:
        out[k] = call_in_fresh_process("math", "pow", 2.0, float(k))

    threads = [threading.Thread(target=call, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert out == {0: 1.0, 1: 2.0, 2: 4.0, 3: 8.0}


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to watch the worker")
def test_the_worker_dies_when_its_parent_is_killed(tmp_path: Path) -> None:
    pid_file = tmp_path / "worker.pid"
    work = (f"import os, time; open({str(pid_file)!r}, 'w').write(str(os.getpid())); "
            "os.kill(os.getppid(), 9); time.sleep(60); open(%r, 'w').write('survived')"
            % str(tmp_path / "survived"))
    middle = textwrap.dedent(f"""
        from ompl_slip.ompl.planning.isolation import call_in_fresh_process
        call_in_fresh_process("builtins", "exec", {work!r})
    """)
    proc = subprocess.run([sys.executable, "-c", middle], timeout=60, capture_output=True, text=True)
    assert proc.returncode == -9, proc.stderr                # the middle process was SIGKILLed
    worker = int(pid_file.read_text())
    deadline = time.monotonic() + 10.0
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(worker), "the worker outlived its SIGKILLed parent"
    assert not (tmp_path / "survived").exists()


def test_the_worker_dies_without_prctl_through_its_stdin_lifeline(tmp_path: Path) -> None:
    """The portable fallback: a worker whose parent closes stdin exits at once."""
    code = textwrap.dedent("""
        import os, struct, subprocess, sys, time, pickle
        r, w = os.pipe()
        proc = subprocess.Popen([sys.executable, "-m", "ompl_slip.ompl.planning.isolation", str(w),
                                 str(os.getpid())], stdin=subprocess.PIPE, pass_fds=(w,))
        os.close(w)
        payload = pickle.dumps(("time", "sleep", (60,), {}))
        proc.stdin.write(struct.pack("<Q", len(payload)) + payload)
        proc.stdin.flush()
        time.sleep(1.0)
        t0 = time.monotonic()
        proc.stdin.close()                      # what the kernel does when the parent dies
        rc = proc.wait(timeout=20)
        print(rc, round(time.monotonic() - t0, 2))
    """)
    proc = subprocess.run([sys.executable, "-c", code], timeout=60, capture_output=True, text=True)
    rc, seconds = proc.stdout.split()
    assert rc == "1" and float(seconds) < 5.0, proc.stdout + proc.stderr


def test_a_worker_past_its_timeout_is_killed() -> None:
    from ompl_slip.ompl.planning.isolation import WorkerTimeout

    t0 = time.monotonic()
    with pytest.raises(WorkerTimeout, match=r"time.sleep was still running after 3 s and was killed"):
        call_in_fresh_process("time", "sleep", 60, timeout=3.0)
    assert time.monotonic() - t0 < 30.0


def test_an_interrupted_worker_exits_cleanly_not_by_abort():
    """Ctrl-C reaches the worker too (one process group). Its stdin watcher must not hold the
    buffered stdin's lock at shutdown: "Fatal Python error: could not acquire lock for <stdin>
    at interpreter shutdown" is an abort (SIGABRT, rc -6), the race issue 13.6 saw."""
    code = textwrap.dedent("""
        import os, pickle, signal, struct, subprocess, sys, time
        r, w = os.pipe()
        proc = subprocess.Popen([sys.executable, "-m", "ompl_slip.ompl.planning.isolation", str(w),
                                 str(os.getpid())], stdin=subprocess.PIPE, stderr=subprocess.PIPE,
                                pass_fds=(w,))
        os.close(w)
        work = "import sys, time; sys.stderr.write('ready' + chr(10)); sys.stderr.flush(); time.sleep(60)"
        payload = pickle.dumps(("builtins", "exec", (work,), {}))
        proc.stdin.write(struct.pack("<Q", len(payload)) + payload)
        proc.stdin.flush()
        before = []
        while (line := proc.stderr.readline()) not in (b"ready\\n", b""):   # the worker is inside the call
            before.append(line)
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        data = b""
        while chunk := os.read(r, 65536):
            data += chunk
        rc = proc.wait(timeout=30)
        err = proc.stderr.read().decode()
        if not data:
            sys.exit("no result; worker stderr: " + b"".join(before).decode() + err)
        kind, value = pickle.loads(data)
        print(rc, kind, type(value).__name__, "Fatal Python error" in err)
    """)
    proc = subprocess.run([sys.executable, "-c", code], timeout=90, capture_output=True, text=True)
    rc, kind, error, fatal = proc.stdout.split()
    assert rc in ("0", "-2"), proc.stdout + proc.stderr       # -2: ended by its SIGINT; -6 was the abort
    assert (kind, error, fatal) == ("error", "KeyboardInterrupt", "False"), proc.stdout + proc.stderr


@pytest.mark.parametrize("memfd", [True, False])
def test_a_terrain_goes_through_memory_and_comes_back_as_the_callers_object(monkeypatch, memfd):
    # a 300 x 200 heightmap: its arrays go out of band (a memory file, or the pipe where there
    # is no memfd_create); the worker sees the same heights; the terrain in the result is the
    # caller's own object, not a copy; no descriptor is left open in the caller
    import numpy as np

    from ompl_slip import Terrain
    if not memfd:
        monkeypatch.delattr(os, "memfd_create", raising=False)
    elif not hasattr(os, "memfd_create"):
        pytest.skip("no memfd_create here")
    z = np.add.outer(np.linspace(0.0, 1.0, 200), np.linspace(0.0, 2.0, 300))
    terrain = Terrain.from_heightmap(z, 0.1)
    before = len(os.listdir("/proc/self/fd")) if Path("/proc/self/fd").exists() else None
    # evaluated in the worker: the terrain back, the sum of the heights it sees, a list of it
    back, total, extra = call_in_fresh_process("builtins", "eval", "(t, float(t.heights.sum()), [t])",
                                               {"t": terrain})
    assert back is terrain and extra == [terrain] and extra[0] is terrain
    assert total == pytest.approx(float(terrain.heights.sum()), rel=1e-12)
    if before is not None:
        assert len(os.listdir("/proc/self/fd")) == before


def test_the_worker_builds_nothing_from_a_pipe_copy_of_the_terrain():
    # what crosses the pipe for a terrain is a few kB: its arrays (and the flat copies of the
    # scalar path, rebuilt in the worker) stay out of the message
    import numpy as np

    from ompl_slip import Terrain
    from ompl_slip.ompl.planning import isolation

    terrain = Terrain.from_heightmap(np.zeros((400, 500)), 0.1)
    shared: list = []
    payload = isolation._dumps(("m", "f", (terrain,), {}), shared)
    fd = os.memfd_create("test") if hasattr(os, "memfd_create") else -1
    try:
        message = isolation._share("m", "f", payload, shared, fd)
        assert shared == [terrain]
        if fd >= 0:
            assert len(message) < 20_000 and os.fstat(fd).st_size >= terrain.heights.nbytes
    finally:
        if fd >= 0:
            os.close(fd)
