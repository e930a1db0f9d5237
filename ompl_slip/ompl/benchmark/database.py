"""The benchmark's results on disk: OMPL's benchmark log and Planner Arena's database.

:func:`ompl_slip.ompl.benchmark.run.run_benchmark` has OMPL write its log
(``Benchmark.saveResultsToFile``) to a temporary file that is checked complete
(:mod:`~ompl_slip.ompl.benchmark.log`) before it replaces an existing one; :func:`write_database`
converts logs with OMPL's own reader (``ompl.tools.readBenchmarkLog`` and ``computeViews``, exactly
what ``ompl_benchmark_statistics`` does) into the SQLite database that
`Planner Arena <https://plannerarena.org>`_ reads.

Run properties
--------------
Besides OMPL's own columns (``time``, ``solved``, ``status``, ``graph_states``, ...), every run
carries the slip quantities of its solution path, re-simulated independently of the planner
(:meth:`~ompl_slip.planning.plan_result.PlanResult.verify`):

========================== ===================== ==============================================
log property               SQLite column         meaning
========================== ===================== ==============================================
``max rho_s REAL``         ``max_rho_s``         largest rho(R_s) along the continuous path
``max rho_beta REAL``      ``max_rho_beta``      largest rho(R_beta) along the path
``path duration REAL``     ``path_duration``     travel time, the sum of control durations (s)
``slope top speed REAL``   ``slope_top_speed``   largest commanded speed abs(v) where the slope
                                                 under the rover exceeds 1 deg (m/s)
``verify passed BOOLEAN``  ``verify_passed``     the re-simulation found max rho < 1 everywhere
``duration ratio REAL``    ``duration_ratio``    path duration / the lower bound on any safe
                                                 path's duration (:mod:`ompl_slip.safety.lower_bound`)
========================== ===================== ==============================================

They are empty (NULL) for a run without a solution path (an approximate path gets them too);
``slope top speed`` is empty when the path never touches a slope.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import shutil
from pathlib import Path
from typing import Any, Sequence

from ompl import tools as ot

from ompl_slip.errors import OmplSlipError, OutputError, ParameterError
from ompl_slip.ompl.benchmark.log import BenchmarkLogError, check_log
from ompl_slip.outputs import atomic_path, check_outputs

__all__ = ["RUN_PROPERTIES", "write_database"]

log = logging.getLogger(__name__)

#: The slip quantities each run records: OMPL log property name -> SQLite column.
RUN_PROPERTIES: dict[str, str] = {
    "max rho_s REAL": "max_rho_s",
    "max rho_beta REAL": "max_rho_beta",
    "path duration REAL": "path_duration",
    "slope top speed REAL": "slope_top_speed",
    "verify passed BOOLEAN": "verify_passed",
    "duration ratio REAL": "duration_ratio",
}


def _save_log(bench: Any, log_path: Path, recorded_runs: list[int]) -> None:
    """OMPL writes its log to a temporary file, checked complete before it replaces ``log_path``.

    ``saveResultsToFile`` returns true on a full disk with the log cut short
    (:mod:`~ompl_slip.ompl.benchmark.log`), so its answer alone is not trusted.
    """
    runs = recorded_runs[0] if recorded_runs and len(set(recorded_runs)) == 1 else None

    def verify(tmp: Path) -> None:
        check_log(tmp, planners=len(recorded_runs), runs=runs)

    try:
        with atomic_path(log_path, verify=verify) as tmp:
            if not bench.saveResultsToFile(str(tmp)):
                raise OutputError(f"{log_path}: OMPL could not write the benchmark log; an existing "
                                  "file was left untouched")
    except BenchmarkLogError as exc:
        raise OutputError(f"{log_path}: OMPL's benchmark log came out incomplete (a full disk?); an "
                          f"existing file was left untouched ({exc})") from None
    log.info("benchmark: wrote OMPL's log to %s", log_path)


def _prop_text(value: Any) -> str:
    """A run property value as OMPL writes it: booleans 0/1, floats in full precision."""
    if isinstance(value, bool):
        return "1" if value else "0"
    return repr(float(value))


def write_database(logs: Sequence[str | os.PathLike], db_path: str | os.PathLike, *,
                   append: bool = False) -> Path:
    """Turn OMPL benchmark logs into Planner Arena's SQLite database with OMPL's own reader.

    Does what ``ompl_benchmark_statistics LOG... -d DB [-a]`` does: ``readBenchmarkLog`` then
    ``computeViews`` (the reader's console output goes to this module's logger).

    Parameters
    ----------
    logs : sequence of path
    db_path : path
        Replaced if it exists, unless ``append``.
    append : bool
    """
    files = [str(p) for p in logs]
    db_path = check_outputs({"db_path": (db_path, None)},
                            inputs={f"log {f}": f for f in files})["db_path"]
    for f in files:
        if not Path(f).is_file():
            raise ParameterError(f"benchmark log {f}: no such file")
        check_log(f)                 # OMPL's reader loops forever on a cut log: never hand it one
    out = io.StringIO()
    try:
        with atomic_path(db_path) as tmp, contextlib.redirect_stdout(out):
            if append and db_path.exists():
                shutil.copyfile(db_path, tmp)
            ot.readBenchmarkLog(str(tmp), files, False)
            ot.computeViews(str(tmp), False)
    except OmplSlipError:
        raise
    except Exception as exc:  # noqa: BLE001 - OMPL's reader raises bare Exceptions on bad logs
        raise OmplSlipError(f"{db_path}: OMPL's reader could not convert {', '.join(files)}: {exc}; "
                            "an existing database was left untouched") from None
    for line in out.getvalue().splitlines():
        log.debug("readBenchmarkLog: %s", line)
    return db_path
