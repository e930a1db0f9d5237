"""Run many planning runs on Dask (an embedded ``LocalCluster`` or an existing cluster) or on
local threads, retry the failed ones once, and keep every finished row.

Executors (:func:`open_executor`):

- ``"dask"``: with ``scheduler=None`` (and no ``DASK_SCHEDULER_ADDRESS``) a ``LocalCluster``
  of ``workers`` worker processes, one thread each, on 127.0.0.1 (its dashboard on
  ``dashboard``, e.g. ``127.0.0.1:8787``, when bokeh is installed); with ``scheduler=
  "tcp://host:port"`` the same tasks go to that cluster unchanged (every worker needs
  ompl-slip installed; the terrains are scattered to the workers once, not read there).
- ``"local"``: ``workers`` threads in this process (no Dask needed; what the example uses when
  Dask is not installed).
- ``"auto"``: Dask when it is installed, else local.

Either way every run plans in a fresh interpreter started where it runs
(:func:`ompl_slip.campaign.run.run_fresh`), which is how the seeding guarantee holds on any
worker. Faults: a run whose process dies or hangs past its timeout comes back as a row with
status ``"failed"``; a Dask worker that dies under a run loses that task (the embedded cluster
is configured with ``distributed.scheduler.allowed-failures = 0`` so that the engine, not the
scheduler, decides; an existing cluster applies its own setting first). Either is retried once
(``retries``) and the final row keeps the number of ``attempts`` and the ``failure`` reasons.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import importlib.util
import logging
import os
import signal
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

from ompl_slip.campaign.run import FAILED, RunOutcome, case_bound, failed_outcome, run_fresh, with_bound
from ompl_slip.campaign.spec import RunSpec
from ompl_slip.campaign.table import TableWriter
from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.validation import check_int_at_least

__all__ = ["CampaignProgress", "EXECUTORS", "Executor", "default_workers", "dask_available",
           "execute_runs", "open_executor"]

log = logging.getLogger(__name__)

EXECUTORS = ("auto", "dask", "local")
#: Runs retried after a failure (a dead process or worker, a hang): once.
DEFAULT_RETRIES = 1


def default_workers() -> int:
    """Runs at a time by default: ``min(2, os.cpu_count())``."""
    return max(1, min(2, os.cpu_count() or 1))


def dask_available() -> bool:
    """Whether dask.distributed is installed (the ``campaign`` extra)."""
    return importlib.util.find_spec("distributed") is not None


@dataclass(frozen=True)
class CampaignProgress:
    """What a progress callback receives after each finished run.

    Attributes
    ----------
    done, total : int
        Runs finished so far (including those found already done when resuming), and in all.
    row : dict
        The row of the run that just finished.
    elapsed : float, s
    outcome : RunOutcome
        The run's outcome (its path, when the paths are kept).
    run : RunSpec
    """

    done: int
    total: int
    row: dict
    elapsed: float
    outcome: RunOutcome | None = None
    run: RunSpec | None = None


# ------------------------------------------------------------------------------ executors
class Executor:
    """Where runs execute: ``submit`` a run, ``wait`` for any to finish, ``outcome`` of one."""

    name = "local"
    workers = 1
    dashboard_link: str | None = None

    def share(self, terrains: Mapping[str, Any]) -> Mapping[str, Any]:
        """Handles of the terrains to pass to :meth:`submit` (Dask: scattered once)."""
        return terrains

    def submit(self, task: Callable, run: RunSpec, terrain: Any, keep_path: bool, attempt: int) -> Any:
        """Start ``task(run, terrain, keep_path)`` (:func:`run_fresh`) somewhere; a future."""
        raise NotImplementedError

    def wait(self, pending: set) -> tuple[set, set]:
        raise NotImplementedError

    def outcome(self, future: Any, run: RunSpec) -> RunOutcome:
        raise NotImplementedError

    def cancel(self, pending: set) -> None:
        for f in pending:
            f.cancel()

    def close(self) -> None:
        pass

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, kind: Any, *exc: Any) -> None:
        if kind is not None and issubclass(kind, KeyboardInterrupt):
            # a Ctrl-C: the shutdown cancels runs and kills workers on purpose; say nothing of it
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
        self.close()


class LocalExecutor(Executor):
    """``workers`` threads, each waiting on the fresh process of one run."""

    name = "local"

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool = concurrent.futures.ThreadPoolExecutor(workers, thread_name_prefix="ompl-slip-run")

    def submit(self, task, run, terrain, keep_path, attempt):
        return self._pool.submit(task, run, terrain, keep_path)

    def wait(self, pending):
        done, rest = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
        return set(done), set(rest)

    def outcome(self, future, run):
        try:
            return future.result()
        except Exception as exc:  # noqa: BLE001 - run_fresh records its own failures
            return failed_outcome(run, f"{type(exc).__name__}: {exc}")

    def close(self):
        self._pool.shutdown(wait=False, cancel_futures=True)


def _worker_version() -> str:
    """Run on every worker before a campaign: the ompl-slip version it imports."""
    import ompl_slip

    return ompl_slip.__version__


class DaskExecutor(Executor):
    """Tasks on a Dask cluster: an embedded LocalCluster, or an existing one by address."""

    name = "dask"

    def __init__(self, workers: int | None, scheduler: str | None, dashboard: str | None) -> None:
        import dask
        from distributed import Client, LocalCluster

        self._cluster = None
        self._main_file = None
        if dashboard is not None and importlib.util.find_spec("bokeh") is None:
            log.warning("no dashboard: Dask's dashboard needs bokeh (pip install 'ompl-slip[campaign]')")
            dashboard = None
        if scheduler is None:
            workers = workers if workers is not None else default_workers()
            # worker processes start by multiprocessing's spawn, which re-runs the caller's main
            # file: one that is no file (python - < script) would kill every worker at start
            main = sys.modules.get("__main__")
            path = getattr(main, "__file__", None)
            if path is not None and not os.path.isfile(path):
                self._main_file = path
                del main.__file__
            # the engine retries a task whose worker died (once, with the reason in the row),
            # so the scheduler must hand the loss back at once instead of re-running it itself
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}), sigint_ignored():
                # no dashboard: Dask still serves its HTTP routes (health, metrics), on a free
                # localhost port then rather than on 8787, which another cluster may hold
                self._cluster = LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                    silence_logs=logging.ERROR,   # workers' chatter (a cancelled task at Ctrl-C): the rows say it all
                    dashboard_address=dashboard if dashboard is not None else "127.0.0.1:0",
                    scheduler_kwargs={"dashboard": dashboard is not None})
                self.client = Client(self._cluster)
            self.workers = workers
        else:
            _check_address(scheduler)
            try:
                self.client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError, TypeError) as exc:   # an address that is not one
                raise ParameterError(f"scheduler {scheduler}: cannot connect ({' '.join(str(exc).split())[:200]}); "
                                     "give the scheduler's address, e.g. tcp://127.0.0.1:8786") from None
            self.client.wait_for_workers(1, timeout=60)
            self.workers = sum(w["nthreads"] for w in self.client.scheduler_info()["workers"].values())
        try:
            versions = self.client.run(_worker_version)
        except Exception as exc:  # noqa: BLE001 - a worker without ompl_slip
            self.close()
            raise ParameterError(f"the Dask workers cannot import ompl_slip ({type(exc).__name__}: "
                                 f"{exc}); install ompl-slip on every worker") from None
        import ompl_slip

        other = {a: v for a, v in versions.items() if v != ompl_slip.__version__}
        if other:
            log.warning("workers with another ompl-slip version than %s: %s", ompl_slip.__version__, other)
        self.dashboard_link = self.client.dashboard_link if dashboard is not None or scheduler else None
        log.info("Dask cluster %s: %d worker thread(s)%s", self.client.scheduler.address, self.workers,
                 f", dashboard {self.dashboard_link}" if self.dashboard_link else "")

    def share(self, terrains):
        """Scatter every terrain to every worker once; the handle is a site's name, so that a
        terrain lost with the workers that held it (a killed worker before the others had a
        copy) is scattered again for the runs that retry (:meth:`submit`)."""
        first: dict[int, str] = {}              # one scatter per terrain object: sites on the
        handles = {}                            # same terrain (Site.terrain_key) share it
        for name, t in terrains.items():
            handles[name] = first.setdefault(id(t), name)
        self._terrains = {name: terrains[name] for name in first.values()}
        self._scattered = {name: self.client.scatter(t, broadcast=True, hash=False)
                           for name, t in self._terrains.items()}
        return handles

    def _scattered_terrain(self, name):
        fut = self._scattered[name]
        if fut.status != "finished":          # lost with its workers: scatter it again
            log.info("the terrain of %s was lost with a worker; scattering it again", name)
            fut = self._scattered[name] = self.client.scatter(self._terrains[name], broadcast=True, hash=False)
        return fut

    def submit(self, task, run, terrain, keep_path, attempt):
        key = f"run-{run.site}-{run.case_index}-s{run.seed}-a{attempt}-{uuid.uuid4().hex[:8]}"
        return self.client.submit(task, run, self._scattered_terrain(terrain), keep_path, key=key, pure=False)

    def wait(self, pending):
        from distributed import wait

        try:
            done, rest = wait(list(pending), return_when="FIRST_COMPLETED")
        except Exception:   # noqa: BLE001 - a future cancelled for lost dependencies: an outcome too
            done = {f for f in pending if f.status != "pending"}
            rest = set(pending) - done
        return set(done), set(rest)

    def outcome(self, future, run):
        from distributed import KilledWorker

        try:
            return future.result()
        except KilledWorker as exc:
            return failed_outcome(run, f"its Dask worker died ({exc.last_worker.address if getattr(exc, 'last_worker', None) else 'KilledWorker'})")
        except Exception as exc:  # noqa: BLE001 - a lost task, a communication error
            return failed_outcome(run, f"the Dask task failed: {type(exc).__name__}: {exc}")

    def cancel(self, pending):
        if pending:
            self.client.cancel(list(pending))

    def close(self):
        try:
            self.client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()
            if self._main_file is not None:
                sys.modules["__main__"].__file__ = self._main_file
                self._main_file = None


@contextlib.contextmanager
def sigint_ignored():
    """Processes started in this block ignore SIGINT: a Ctrl-C in the terminal reaches the whole
    foreground process group, and Dask's worker processes would each print a traceback (or die
    half-started, "init_import_site"); this process alone handles it and shuts them down. Only
    the main thread can change signal handlers; elsewhere this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _check_address(address: str) -> None:
    """Refuse an address Dask cannot connect to before a Client exists (a half-made Client prints
    a traceback when it is collected): a known scheme, a host and a port."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import backends

    try:
        scheme, loc = parse_address(address)
        if scheme not in backends:
            raise ValueError(f"unknown address scheme {scheme!r}; known: {', '.join(sorted(backends))}")
        if scheme in ("tcp", "tls", "ws", "wss"):
            parse_host_port(loc)
    except (ValueError, TypeError) as exc:
        raise ParameterError(f"scheduler {address}: not a Dask scheduler address ({' '.join(str(exc).split())[:200]}); "
                             "give one like tcp://127.0.0.1:8786") from None


def open_executor(executor: str = "auto", workers: int | None = None, scheduler: str | None = None,
                  dashboard: str | None = None) -> Executor:
    """An :class:`Executor` (module docstring); ``scheduler`` defaults to
    ``DASK_SCHEDULER_ADDRESS``."""
    if executor not in EXECUTORS:
        raise unknown_name("executor", executor, EXECUTORS)
    if workers is not None:
        workers = check_int_at_least("workers", workers, 1)
    scheduler = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if executor == "auto":
        executor = "dask" if dask_available() else "local"
    if executor == "local":
        if scheduler is not None:
            raise ParameterError("a scheduler address needs the dask executor")
        return LocalExecutor(workers if workers is not None else default_workers())
    if not dask_available():
        raise ParameterError("the dask executor needs dask.distributed: pip install 'ompl-slip[campaign]'")
    if scheduler is not None and workers is not None:
        raise ParameterError("give workers (an embedded LocalCluster) or a scheduler address, not both")
    return DaskExecutor(workers, scheduler, dashboard)


# ------------------------------------------------------------------------------ the loop
@dataclass
class _Book:
    """Attempts and failure reasons of each run."""

    attempts: dict = field(default_factory=dict)
    failures: dict = field(default_factory=dict)


def execute_runs(runs: Sequence[RunSpec], terrains: Mapping[str, Any], executor: Executor, *,
                 writer: TableWriter | None = None, done: Sequence[str] = (), keep_paths: bool = False,
                 retries: int = DEFAULT_RETRIES, stop_on_error: bool = False,
                 progress: Callable[[CampaignProgress], None] | None = None,
                 task: Callable[..., RunOutcome] = run_fresh, bounds: bool = False) -> dict[str, RunOutcome]:
    """Run every run not in ``done`` and return ``{run_id: RunOutcome}`` of those run here.

    A run that comes back :data:`~ompl_slip.campaign.run.FAILED` is submitted again, up to
    ``retries`` times; its final row has ``attempts`` and the ``failure`` reasons of the failed
    attempts. Each final row goes to ``writer`` (journal first) as soon as it arrives. With
    ``stop_on_error`` the first ``"error"`` row (a request the planner refuses) cancels the rest
    and raises :class:`~ompl_slip.errors.PlanningError` with its message. ``task`` is what runs
    each run where it runs (default :func:`~ompl_slip.campaign.run.run_fresh`; a module-level
    function with the same signature, e.g. one that injects faults in a test). With ``bounds``,
    the lower bound of each case (:func:`~ompl_slip.campaign.run.case_bound`) is computed first,
    once per case on the workers, and every row gets ``duration_lower_bound_s`` and
    ``duration_ratio``.
    """
    from ompl_slip.errors import PlanningError

    retries = check_int_at_least("retries", retries, 0)
    skip = set(done)
    todo = [r for r in runs if r.run_id not in skip]
    total, finished = len(runs), len(runs) - len(todo)
    handles = executor.share({name: terrains[name] for name in dict.fromkeys(r.site for r in todo)})
    book = _Book()
    meta: dict[Any, tuple[RunSpec, int]] = {}
    out: dict[str, RunOutcome] = {}
    t0 = time.perf_counter()

    def submit(run: RunSpec, attempt: int) -> Any:
        fut = executor.submit(task, run, handles[run.site], keep_paths, attempt)
        meta[fut] = (run, attempt)
        return fut

    # each case's bound goes right after the case's first run (one task per distinct bound
    # problem, shared by the cases that pose it), so the first run starts at once however many
    # cases there are (1,000 listed cases used to queue 1,000 bounds ahead of any run); a row
    # waits for its case's bound only if it finishes before it
    bound_tasks: dict[Any, tuple[list[int], RunSpec]] = {}
    case_bounds: dict[int, float | None] = {}
    parked: dict[int, list] = {}
    pending = set()
    by_key: dict[str, Any] = {}
    seen: set[int] = set()
    for run in todo:
        pending.add(submit(run, 1))
        if bounds and run.case_index not in seen:
            seen.add(run.case_index)
            key = _bound_key(run)
            fut = by_key.get(key)
            if fut is None:
                fut = by_key[key] = executor.submit(case_bound, run, handles[run.site], False, 1)
                bound_tasks[fut] = ([], run)
                pending.add(fut)
            bound_tasks[fut][0].append(run.case_index)

    def finish(run: RunSpec, outcome: RunOutcome) -> None:
        nonlocal finished
        row = outcome.row
        if bounds:
            with_bound(row, case_bounds.get(run.case_index))
        out[run.run_id] = outcome
        finished += 1
        if writer is not None:
            writer.add(row)
        log.info("[%d/%d] %s seed %d: %s%s", finished, total, run.case, run.seed, row["status"],
                 f" in {row['solve_time_s']:.2f} s" if row.get("solve_time_s") is not None else
                 f" ({row.get('message')})")
        if progress is not None:
            progress(CampaignProgress(done=finished, total=total, row=row,
                                      elapsed=time.perf_counter() - t0, outcome=outcome, run=run))
        if stop_on_error and row["status"] == "error":
            raise PlanningError(row["message"])

    try:
        while pending:
            ready, pending = executor.wait(pending)
            for fut in ready:
                if fut in bound_tasks:
                    cases, first = bound_tasks.pop(fut)
                    value = _bound_of(fut, first)
                    for case in cases:
                        case_bounds[case] = value
                        for run, outcome in parked.pop(case, []):
                            finish(run, outcome)
                    continue
                run, attempt = meta.pop(fut)
                outcome = executor.outcome(fut, run)
                row = outcome.row
                if row["status"] == FAILED:
                    book.failures.setdefault(run.run_id, []).append(f"attempt {attempt}: {row['message']}")
                    if attempt <= retries:
                        log.warning("%s seed %d failed (%s); retrying", run.case, run.seed, row["message"])
                        pending.add(submit(run, attempt + 1))
                        continue
                row["attempts"] = attempt
                row["failure"] = "; ".join(book.failures.get(run.run_id, [])) or None
                if bounds and run.case_index not in case_bounds:
                    parked.setdefault(run.case_index, []).append((run, outcome))
                else:
                    finish(run, outcome)
    finally:
        if pending:
            executor.cancel(pending)
    return out


def _bound_key(run: RunSpec) -> str:
    """What a case's lower bound depends on (the planner, seed and time limit do not enter it):
    cases with the same key share one bound task."""
    return repr((run.site, run.start, run.goal, run.goal_tolerance, run.propagator, run.rover, run.risk,
                 run.slip_model.to_dict(), run.options, None if run.uncertainty is None else run.uncertainty.key()))


def _bound_of(future: Any, run: RunSpec) -> float | None:
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - no bound is no ratio, not a lost campaign
        log.warning("no lower bound for %s: %s: %s", run.case, type(exc).__name__, exc)
        return None


def finished_ids(rows: Sequence[dict]) -> list[str]:
    """The run ids of rows that need no new attempt (everything but failed runs)."""
    return [r["run_id"] for r in rows if r.get("status") != FAILED and r.get("status") is not None]

