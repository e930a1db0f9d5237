"""Run a function in a fresh Python process: a fresh OMPL random generator for seeded runs.

OMPL's generator can be seeded only before its first draw in a process (see
:mod:`ompl_slip.ompl.planning.seeding`), so a reproducible seeded run of a native planner needs a process
of its own. ``multiprocessing``'s spawn start method re-imports the caller's ``__main__``, which
fails (and a pool retries forever) when the caller is ``python -`` or another main module that
cannot be imported again; this module starts ``python -m ompl_slip.ompl.planning.isolation`` instead.

The hand-over uses pipes only, never a file reopened by name (so a temporary folder shared with
other users cannot swap it, and nothing is left behind): the call goes to the worker on its
stdin, length-prefixed, and the pickled outcome comes back on a pipe whose write end the worker
inherits (``pass_fds``). OMPL's console output goes to stdout and stderr, which stay the caller's.

Big objects travel through memory, not the pipe: an object whose class sets
``_share_by_memory = True`` (a :class:`~ompl_slip.terrain.terrain.Terrain`: hundreds of bytes a cell)
is pickled apart with its arrays out of band (pickle protocol 5) into an anonymous in-memory file
(Linux ``memfd_create``) that the worker inherits and maps copy-on-write, so its arrays are read
in place instead of through a pipe. That file has no name: the kernel frees it when both
processes have closed it, on every exit path (a normal end, an exception, Ctrl-C, a killed
caller or worker), so nothing can be left behind. The result refers to such an object by its
place in the call (a pickle persistent id), so a result that holds the terrain (a plan's
``problem``) comes back holding the caller's own object, not a copy through the pipe. Where
``memfd_create`` is missing (macOS), the objects go through the pipe as before.

The worker dies with its caller: on Linux it asks the kernel for SIGKILL when its parent dies
(``prctl(PR_SET_PDEATHSIG)``, which works even while OMPL's C++ code holds the interpreter), and
everywhere a thread watches stdin, which the caller keeps open until it has the result: the end
of that pipe means the caller is gone (or gave up), and the worker exits at once. An interrupt
(Ctrl-C) or any exception in the caller kills and reaps the worker before it propagates.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import importlib
import io
import mmap
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import threading
import time
import traceback
from typing import Any

from ompl_slip.errors import OmplSlipError

__all__ = ["WorkerError", "WorkerTimeout", "call_in_fresh_process"]

_HEADER = struct.Struct("<Q")          # payload length in bytes
_PR_SET_PDEATHSIG = 1                  # <linux/prctl.h>
_SHARED = "ompl-slip-shared-1"         # tag of a call whose big objects are in a memory file
_ALIGN = 64                            # byte alignment of each array in the memory file


class WorkerError(OmplSlipError, RuntimeError):
    """The fresh process failed without an exception that could be sent back."""


class WorkerTimeout(WorkerError):
    """The fresh process was still running at its timeout and was killed."""


def call_in_fresh_process(module: str, function: str, *args: Any, timeout: float | None = None,
                          **kwargs: Any) -> Any:
    """``module.function(*args, **kwargs)`` in a new interpreter; its return value or exception.

    The arguments and the result travel by pickle; an exception raised in the child is raised
    again here (:class:`WorkerError` if it cannot be pickled, with the child's traceback).
    ``timeout`` (s, wall clock; keyword only, not passed on): kill the child when it is still
    running then and raise :class:`WorkerTimeout` (campaigns use it for runs that hang).
    Thread-safe: callers in several threads (a Dask worker's) each get their own process.
    """
    shared: list = []
    try:
        payload = _dumps((module, function, args, kwargs), shared)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise WorkerError(f"cannot send {module}.{function}'s arguments to a fresh process: {exc}") from None
    # the memory file exists before the worker starts (it inherits it) and is filled while the
    # worker starts its interpreter and imports ``module``
    memory = os.memfd_create("ompl-slip-call", os.MFD_CLOEXEC) if shared and hasattr(os, "memfd_create") else -1
    read_fd, write_fd = os.pipe()
    fds = (write_fd,) if memory < 0 else (write_fd, memory)
    try:
        # its own session: a Ctrl-C in the terminal reaches this process only (which kills the
        # worker), not the worker too (which would print a KeyboardInterrupt traceback)
        proc = subprocess.Popen(
            [sys.executable, "-m", "ompl_slip.ompl.planning.isolation", str(write_fd), str(os.getpid()),
             str(memory), module], stdin=subprocess.PIPE, pass_fds=fds, start_new_session=True)
    except BaseException:
        for fd in (read_fd, write_fd, memory):
            if fd >= 0:
                os.close(fd)
        raise
    os.close(write_fd)                 # the worker holds the only write end: EOF when it exits
    deadline = None if timeout is None else time.monotonic() + float(timeout)
    try:
        try:
            if shared:
                payload = _share(module, function, payload, shared, memory)
        except (pickle.PicklingError, AttributeError, TypeError) as exc:
            raise WorkerError(f"cannot send {module}.{function}'s arguments to a fresh process: {exc}") from None
        except OSError as exc:
            raise WorkerError(f"cannot share {module}.{function}'s arguments with a fresh process: {exc}") from None
        finally:
            if memory >= 0:
                os.close(memory)       # the worker holds its own descriptor of the memory file
        try:
            proc.stdin.write(_HEADER.pack(len(payload)) + payload)
            proc.stdin.flush()
        except BrokenPipeError:        # the worker died before reading; its status says why
            pass
        data = _read_until_eof(read_fd, deadline)   # stdin stays open: the worker's lifeline
        returncode = proc.wait(None if deadline is None else max(0.0, deadline - time.monotonic()))
    except BaseException as exc:       # KeyboardInterrupt included: no orphan keeps working
        proc.kill()
        proc.wait()
        if isinstance(exc, (TimeoutError, subprocess.TimeoutExpired)):
            raise WorkerTimeout(f"the fresh process for {module}.{function} was still running after "
                                f"{timeout:g} s and was killed") from None
        raise
    finally:
        os.close(read_fd)
        try:
            proc.stdin.close()
        except OSError:
            pass
    if not data:
        raise WorkerError(f"the fresh process for {module}.{function} exited with status "
                          f"{returncode} and no result")
    kind, value = _loads(data, shared)
    if kind == "ok":
        return value
    if kind == "error":
        raise value
    raise WorkerError(value)


def _is_shared(obj: Any) -> bool:
    return getattr(type(obj), "_share_by_memory", False) is True


def _dumps(obj: Any, shared: list, grow: bool = True) -> bytes:
    """``obj`` pickled with every shared object (:func:`_is_shared`) replaced by its index in
    ``shared`` (appended to it on first sight if ``grow``, else pickled in full; the same
    object twice is one entry)."""
    seen = {id(o): k for k, o in enumerate(shared)}

    class _Pickler(pickle.Pickler):
        def persistent_id(self, o):
            if not _is_shared(o) or (not grow and id(o) not in seen):
                return None
            if id(o) not in seen:
                seen[id(o)] = len(shared)
                shared.append(o)
            return ("shared", seen[id(o)])

    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


def _loads(data: bytes, shared: list) -> Any:
    """The inverse of :func:`_dumps`: a shared object's index becomes ``shared[index]``."""

    class _Unpickler(pickle.Unpickler):
        def persistent_load(self, pid):
            kind, k = pid
            if kind != "shared" or not 0 <= k < len(shared):
                raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
            return shared[k]

    return _Unpickler(io.BytesIO(data)).load()


def _share(module: str, function: str, payload: bytes, shared: list, memory: int) -> bytes:
    """The message for the worker: the shared objects pickled with their buffers out of band,
    the buffers written into the memory file ``memory``; or, where there is none (-1), the
    objects in the message itself."""
    if memory < 0:
        blob = pickle.dumps(shared, protocol=pickle.HIGHEST_PROTOCOL)
        return pickle.dumps((_SHARED, module, function, payload, blob, None))
    buffers: list = []
    blob = pickle.dumps(shared, protocol=5, buffer_callback=buffers.append)
    views = [b.raw() for b in buffers]
    layout, size = [], 0
    for v in views:
        layout.append((size, v.nbytes))
        size += -(-v.nbytes // _ALIGN) * _ALIGN
    os.ftruncate(memory, max(size, 1))
    for (offset, n), v in zip(layout, views):      # the kernel copies: twice mmap's speed
        v = v.cast("B")
        done = 0
        while done < n:
            done += os.pwrite(memory, v[done:done + (1 << 26)], offset + done)
    return pickle.dumps((_SHARED, module, function, payload, blob, layout), protocol=pickle.HIGHEST_PROTOCOL)


def _unshare(blob: bytes, layout, memory: int) -> list:
    """The worker's side of :func:`_share`: the shared objects, their arrays mapped in place
    (copy-on-write: the worker may write to them without touching the caller's)."""
    if layout is None:
        return pickle.loads(blob)
    size = max((offset + n for offset, n in layout), default=0)
    # private (copy-on-write); pages are mapped as they are read (most never are)
    mm = mmap.mmap(memory, max(size, 1), flags=mmap.MAP_PRIVATE, prot=mmap.PROT_READ | mmap.PROT_WRITE)
    os.close(memory)
    view = memoryview(mm)
    return pickle.loads(blob, buffers=[view[offset:offset + n] for offset, n in layout])


def _read_until_eof(fd: int, deadline: float | None) -> bytes:
    """Everything until the worker closes its end; TimeoutError at ``deadline`` (monotonic s)."""
    chunks = []
    while True:
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0.0 or not select.select([fd], [], [], left)[0]:
                raise TimeoutError
        chunk = os.read(fd, 1 << 20)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


def _die_with_parent(parent: int) -> None:
    """Ask for SIGKILL when the parent dies (Linux), and exit if it already has."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass                       # the stdin watcher below still ends the worker
    if os.getppid() != parent:         # the parent died before prctl took effect
        os._exit(1)


def _read_exactly(fd: int, n: int) -> bytes:
    chunks, left = [], n
    while left > 0:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            break
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _watch_lifeline(fd: int) -> None:
    """Exit the whole process when the caller closes (or loses) its end of stdin.

    Reads the raw descriptor with ``os.read``, never ``sys.stdin``: a daemon thread blocked
    inside a buffered reader holds its lock, and the interpreter's shutdown then aborts
    ("could not acquire lock for <stdin> at interpreter shutdown", SIGABRT).
    """
    while os.read(fd, 65536):
        pass
    os._exit(1)


def _child(result_fd: int, parent: int, memory: int = -1, module: str | None = None) -> int:
    _die_with_parent(parent)
    if module:                         # while the caller writes the call (and its memory file)
        try:
            importlib.import_module(module)
        except BaseException:  # noqa: BLE001 - the call imports it again and reports the error
            pass
    stdin = os.dup(0)                  # raw reads only; sys.stdin is never used
    header = _read_exactly(stdin, _HEADER.size)
    if len(header) < _HEADER.size:
        return 1
    payload = _read_exactly(stdin, _HEADER.unpack(header)[0])
    threading.Thread(target=_watch_lifeline, args=(stdin,), daemon=True).start()
    message = pickle.loads(payload)
    shared: list = []
    if message[0] == _SHARED:
        _, module, function, call, blob, layout = message
        shared = _unshare(blob, layout, memory)
        _, _, args, kwargs = _loads(call, shared)
    else:
        module, function, args, kwargs = message
    try:
        outcome = ("ok", getattr(importlib.import_module(module), function)(*args, **kwargs))
    except BaseException as exc:  # noqa: BLE001 - everything goes back to the caller
        outcome = ("error", exc)
    try:
        # the shared objects go back as their indices: the caller has them
        data = _dumps(outcome, shared, grow=False)
    except Exception:  # noqa: BLE001 - an unpicklable result or exception
        data = pickle.dumps(("failed", "".join(traceback.format_exception(outcome[1]))
                             if outcome[0] == "error" else f"unpicklable result of {module}.{function}"))
    with os.fdopen(result_fd, "wb") as fh:
        fh.write(data)
    return 0


if __name__ == "__main__":
    raise SystemExit(_child(int(sys.argv[1]), int(sys.argv[2]),
                            int(sys.argv[3]) if len(sys.argv) > 3 else -1,
                            sys.argv[4] if len(sys.argv) > 4 else None))
