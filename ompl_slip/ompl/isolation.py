"""Run a function in a fresh Python process: a fresh OMPL random generator for seeded runs.

OMPL's generator can be seeded only before its first draw in a process (see
:mod:`ompl_slip.ompl.seeding`), so a reproducible seeded run of a native planner needs a process
of its own. ``multiprocessing``'s spawn start method re-imports the caller's ``__main__``, which
fails (and a pool retries forever) when the caller is ``python -`` or another main module that
cannot be imported again; this module starts ``python -m ompl_slip.ompl.isolation`` instead,
hands it the call by pickle on stdin and reads the pickled outcome back from a file (OMPL
writes its console output to stdout and stderr, which stay the caller's).
"""

from __future__ import annotations

import importlib
import os
import pickle
import subprocess
import sys
import tempfile
import traceback
from typing import Any

from ompl_slip.errors import OmplSlipError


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
    """
    try:
        payload = pickle.dumps((module, function, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise WorkerError(f"cannot send {module}.{function}'s arguments to a fresh process: {exc}") from None
    fd, path = tempfile.mkstemp(prefix="ompl-slip-", suffix=".pickle")
    os.close(fd)
    try:
        try:
            proc = subprocess.run([sys.executable, "-m", "ompl_slip.ompl.isolation", path],
                                  input=payload, check=False, timeout=timeout)
        except subprocess.TimeoutExpired:   # subprocess.run has killed and reaped the child
            raise WorkerTimeout(f"the fresh process for {module}.{function} was still running after "
                                f"{timeout:g} s and was killed") from None
        with open(path, "rb") as fh:
            data = fh.read()
        if not data:
            raise WorkerError(f"the fresh process for {module}.{function} exited with status "
                              f"{proc.returncode} and no result")
        kind, value = pickle.loads(data)
    finally:
        os.unlink(path)
    if kind == "ok":
        return value
    if kind == "error":
        raise value
    raise WorkerError(value)


def _child(path: str) -> int:
    module, function, args, kwargs = pickle.loads(sys.stdin.buffer.read())
    try:
        outcome = ("ok", getattr(importlib.import_module(module), function)(*args, **kwargs))
    except BaseException as exc:  # noqa: BLE001 - everything goes back to the caller
        outcome = ("error", exc)
    try:
        data = pickle.dumps(outcome, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # noqa: BLE001 - an unpicklable result or exception
        data = pickle.dumps(("failed", "".join(traceback.format_exception(outcome[1]))
                             if outcome[0] == "error" else f"unpicklable result of {module}.{function}"))
    with open(path, "wb") as fh:
        fh.write(data)
    return 0


if __name__ == "__main__":
    raise SystemExit(_child(sys.argv[1]))
