"""One run of a campaign, where it runs: a fresh interpreter per run, and the row it reports.

:func:`run_fresh` is what a Dask task (or a local thread) calls: it starts a fresh Python
process (:func:`ompl_slip.ompl.planning.isolation.call_in_fresh_process`) that runs :func:`execute` and
returns its :class:`RunOutcome`. OMPL's generator can be seeded only before its first draw in a
process (:mod:`ompl_slip.ompl.planning.seeding`), and a Dask worker is a long-lived process that runs many
tasks, so the run's planning never happens in the worker itself: each run gets an interpreter
whose OMPL generator is fresh and is seeded with the run's seed (``seed + 1`` for OMPL) before
anything draws from it. Same seed, same inputs -> same path, on any worker of any cluster (the
``fresh_rng`` column records that the child's generator was untouched when the run began).

The fresh process also bounds the damage of a bad run: a run still going at
``RunSpec.timeout`` is killed, a crash takes down only that process, and both become a row with
status ``"failed"`` and the reason, never an exception that loses the other rows.
"""

from __future__ import annotations

import logging
import math
import os
import socket
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Any

import numpy as np

from ompl_slip.campaign.metrics import RunMetrics, trajectory_metrics
from ompl_slip.campaign.spec import RunSpec
from ompl_slip.errors import OmplSlipError
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.motion.trajectory import Trajectory

__all__ = ["RunOutcome", "case_bound", "execute", "failed_outcome", "run_fresh", "with_bound",
           "FAILED", "ERROR"]

log = logging.getLogger(__name__)

#: Status of a run whose process died, hung past its timeout or raised unexpectedly (retried).
FAILED = "failed"
#: Status of a run refused by the planner's checks (unsafe start, goal off the terrain, ...):
#: deterministic, so never retried.
ERROR = "error"
#: Row columns of RunMetrics (name -> column, units in the name).
METRIC_COLUMNS = {"duration": "duration_s", "ramp_time": "ramp_time_s",
                  "ramp_top_speed": "ramp_top_speed_mps", "ramp_mean_speed": "ramp_mean_speed_mps",
                  "ramp_mean_psi": "ramp_mean_psi_rad", "max_rho_s": "max_rho_s",
                  "max_rho_beta": "max_rho_beta", "flat_rho_s": "flat_rho_s",
                  "flat_rho_beta": "flat_rho_beta", "top_speed": "top_speed_mps"}


@dataclass(frozen=True, eq=False)
class RunOutcome:
    """What a run sends back: its table row and, when asked for, its path.

    Attributes
    ----------
    row : dict
        Column -> value (:data:`ompl_slip.campaign.table.COLUMNS`).
    states : (n, 3) array or None
    controls : (n - 1, 2) array or None, rad/s
    durations : (n - 1,) array or None, s
    trajectory : Trajectory or None
        The path re-simulated every ``dt`` (only with ``keep_path``).
    metrics : RunMetrics or None
    """

    row: dict
    states: np.ndarray | None = None
    controls: np.ndarray | None = None
    durations: np.ndarray | None = None
    trajectory: Trajectory | None = None
    metrics: RunMetrics | None = None


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def _where() -> dict[str, Any]:
    return {"host": socket.gethostname(), "pid": os.getpid()}


def failed_outcome(run: RunSpec, reason: str, status: str = FAILED) -> RunOutcome:
    """The row of a run that produced no result: ``status`` with ``reason`` as its message."""
    return RunOutcome(row={**run.parameters(), "status": status, "solved": False, "message": reason,
                           "finished_utc": _now()})


def execute(run: RunSpec, terrain: Terrain, keep_path: bool = False) -> RunOutcome:
    """Plan ``run`` in this process (meant to be a fresh one: :func:`run_fresh`) and report it.

    A planning request the package refuses (an unsafe start, a goal off the terrain) is a row
    with status :data:`ERROR` and the one-line reason; any other exception propagates.
    """
    from ompl_slip.ompl.planning import seeding
    from ompl_slip.ompl.planning.solve import plan

    started = _now()
    fresh = seeding.fresh()
    t0, c0 = time.perf_counter(), time.process_time()
    row: dict[str, Any] = {**run.parameters(), "started_utc": started, "fresh_rng": fresh, **_where()}
    try:
        result = plan(run.problem(terrain), planner=run.planner, time_limit=run.time_limit, seed=run.seed,
                      isolate=False, optimize=run.optimize, first_solution=run.first_solution)
    except OmplSlipError as exc:
        row.update(status=ERROR, solved=False, message=str(exc), finished_utc=_now(),
                   wall_time_s=time.perf_counter() - t0, cpu_time_s=time.process_time() - c0)
        return RunOutcome(row=row)
    row.update(status=result.status, solved=result.solved, message=result.message,
               planner_ran=result.planner_ran, implementation=result.implementation,
               solve_time_s=result.solve_time, n_controls=len(result.controls),
               goal_distance_m=result.goal_distance)
    opt = result.optimization
    if opt:        # what the optimiser did: the planner's path, its re-timing, the shortcuts
        row.update(planned_duration_s=opt.get("duration_before_s"),
                   retimed_duration_s=opt.get("duration_retimed_s"),
                   shortcut_attempts=opt.get("attempts"), shortcuts_accepted=opt.get("accepted"),
                   optimize_time_s=opt.get("time_s"))
    rec = result.anytime
    if rec is not None:   # what the budget bought (ompl_slip.planning.anytime)
        row.update(time_to_first_s=rec.time_to_first_s, first_duration_s=rec.first_duration_s,
                   improvements=rec.improvements, stop_reason=rec.stop_reason)
    traj = metrics = None
    if len(result.states):
        ver = result.verify(run.dt)
        traj = result.trajectory(run.dt)
        metrics = trajectory_metrics(traj)
        row.update(verified=ver.passed, min_margin=ver.min_margin,
                   off_domain_samples=ver.off_domain_samples)
        row.update({col: getattr(metrics, name) for name, col in METRIC_COLUMNS.items()})
    row.update(finished_utc=_now(), wall_time_s=time.perf_counter() - t0,
               cpu_time_s=time.process_time() - c0)
    if not keep_path:
        return RunOutcome(row=row)
    return RunOutcome(row=row, states=result.states, controls=result.controls,
                      durations=result.durations, trajectory=traj, metrics=metrics)


def _worker_name() -> str:
    """The Dask worker's address when running inside one, else ``local``."""
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"


def run_fresh(run: RunSpec, terrain: Terrain, keep_path: bool = False) -> RunOutcome:
    """:func:`execute` in a fresh Python process, killed at ``run.timeout``; never raises for a
    failed run (it becomes a row with status :data:`FAILED` and the reason)."""
    from ompl_slip.ompl.planning.isolation import WorkerError, WorkerTimeout, call_in_fresh_process

    t0 = time.perf_counter()
    timeout = run.timeout if math.isfinite(run.timeout) else None
    try:
        out = call_in_fresh_process("ompl_slip.campaign.run", "execute", run, terrain, keep_path,
                                    timeout=timeout)
    except WorkerTimeout:
        out = failed_outcome(run, f"hung: still running {run.timeout:g} s after it started "
                                  f"(time limit {run.time_limit:g} s); killed")
    except WorkerError as exc:
        out = failed_outcome(run, f"its process died: {exc}")
    except Exception as exc:  # noqa: BLE001 - a bug or resource error in the run: record, retry
        out = failed_outcome(run, f"{type(exc).__name__}: {exc}")
    out.row["run_time_s"] = time.perf_counter() - t0
    out.row["worker"] = _worker_name()
    out.row.setdefault("host", socket.gethostname())
    return out


def case_bound(run: RunSpec, terrain: Terrain, keep_path: bool = False) -> float:
    """The certified lower bound (s) on the duration of any safe path of ``run``'s case
    (:func:`ompl_slip.safety.lower_bound.lower_bound`; inf if no safe path exists). Pure numpy: it
    runs in the worker itself, once per case (every seed of a case has the same bound)."""
    return float(run.problem(terrain).lower_bound().seconds)


def with_bound(row: dict, bound: float | None) -> dict:
    """``row`` with ``duration_lower_bound_s`` and ``duration_ratio`` (duration / bound, for a
    path and a finite positive bound)."""
    row["duration_lower_bound_s"] = bound
    d = row.get("duration_s")
    if d is not None and bound is not None and math.isfinite(bound) and bound > 0.0:
        row["duration_ratio"] = float(d) / bound
    return row


def metrics_of(row: dict) -> RunMetrics | None:
    """The :class:`RunMetrics` of a row (None when it has no path)."""
    values = {name: row.get(col) for name, col in METRIC_COLUMNS.items()}
    if any(v is None or (isinstance(v, str) and not v) for v in values.values()):
        return None
    return RunMetrics(**{k: float(v) for k, v in values.items()})

