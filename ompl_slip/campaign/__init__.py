"""Campaigns: many seeded planning runs (sites x masses x risk levels x planners x seeds) on
Dask or local threads, written as a tidy table with one row per run.

The parts, each its own module:

- :mod:`~ompl_slip.campaign.spec`: what to run (:class:`Campaign`, :class:`RunSpec` for one run);
- :mod:`~ompl_slip.campaign.spec_file`: a campaign written in a JSON/YAML file (:func:`load_campaign`);
- :mod:`~ompl_slip.campaign.run`: one run in a fresh interpreter, and its row (the seeding
  guarantee lives here);
- :mod:`~ompl_slip.campaign.engine`: executors (an embedded Dask ``LocalCluster``, an existing
  cluster, or local threads), retries, progress;
- :mod:`~ompl_slip.campaign.table`: the table's columns, journal, atomic CSV/Parquet writes,
  resume, per-case medians;
- :mod:`~ompl_slip.campaign.metrics`: the Section 4.3 statistics of one path;
- :mod:`~ompl_slip.campaign.results`: what comes back (rows, per-case statistics, and with
  ``keep_paths`` each run's path and each case's medians).

:func:`run_campaign` puts them together. A sweep (:func:`ompl_slip.campaign.sweep.run_sweep`, the example)
is a campaign on one site whose cases are listed and whose paths are kept.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from typing import Any, Callable, Mapping

from ompl_slip.campaign.engine import (CampaignProgress, Executor, dask_available, default_workers,
                                       execute_runs, finished_ids, open_executor)
from ompl_slip.campaign.results import CampaignResult, CaseSummary, RunResult, summarize
from ompl_slip.campaign.run import run_fresh
from ompl_slip.campaign.spec import Campaign, Case, RunSpec, Site
from ompl_slip.campaign.spec_file import campaign_from_dict, load_campaign
from ompl_slip.campaign.table import (CaseStats, TableWriter, case_stats, journal_path, normal_row,
                                      parquet_available, parquet_path, read_rows)
from ompl_slip.outputs import check_outputs

__all__ = ["Campaign", "CampaignProgress", "CampaignResult", "Case", "CaseStats", "CaseSummary",
           "RunResult", "RunSpec", "Site", "campaign_from_dict", "dask_available", "default_workers",
           "load_campaign", "run_campaign"]

log = logging.getLogger(__name__)


def run_campaign(campaign: Campaign, output: str | os.PathLike[str] | None = None, *,
                 executor: str = "auto", workers: int | None = None, scheduler: str | None = None,
                 dashboard: str | None = None, resume: bool = True, parquet: bool | None = None,
                 flush_every: float = 10.0, retries: int = 1,
                 progress: Callable[[CampaignProgress], None] | None = None,
                 on_executor: Callable[[Any], None] | None = None,
                 task: Callable[..., Any] = run_fresh, bounds: bool = True,
                 inputs: Mapping[str, Any] | None = None, keep_paths: bool = False,
                 stop_on_error: bool = False, rover: Any = None, risk: Any = None, slip_model: Any = None,
                 options: Any = None) -> CampaignResult:
    """Run a campaign and write its table.

    Parameters
    ----------
    campaign : Campaign
    output : path, optional
        The CSV table (validated before any work; a Parquet copy with the same stem is written
        too when ``parquet``). None: rows are only returned.
    executor : {"auto", "dask", "local"} or Executor
        See :mod:`ompl_slip.campaign.engine` ("auto": Dask when installed); an open
        :class:`~ompl_slip.campaign.engine.Executor` is used as it is and left open.
    workers : int, optional
        Worker processes of the embedded LocalCluster, or local threads (default
        ``min(2, CPUs)``).
    scheduler : str, optional
        Address of an existing Dask scheduler (default ``DASK_SCHEDULER_ADDRESS``).
    dashboard : str, optional
        Address of the embedded cluster's dashboard (e.g. ``"127.0.0.1:8787"``; None: off).
    resume : bool
        Keep the runs already finished in ``output`` (and its journal) and run only the others;
        False starts afresh (an existing table is replaced when the first rows are written).
    parquet : bool, optional
        Default: when pyarrow is installed.
    flush_every : float, s
        Longest time between rewrites of the table (every row is journaled at once).
    retries : int
        Attempts after a failed one (default 1).
    progress : callable, optional
        Called with a :class:`CampaignProgress` after each finished run.
    on_executor : callable, optional
        Called with the executor once it is up (the CLI prints the dashboard link).
    task : callable
        What runs each run (:func:`ompl_slip.campaign.engine.execute_runs`).
    bounds : bool
        Compute each case's lower bound on a safe path's duration (once per case, on the
        workers; ~1.5 s of CPU on slope15) for the ``duration_lower_bound_s`` and
        ``duration_ratio`` columns.
    inputs : mapping, optional
        ``{argument: path}`` of files the caller read (a campaign spec): neither the table nor
        its Parquet copy may be one of them, nor a site's terrain file (after links).
    keep_paths : bool
        Bring every run's path and re-simulated trajectory back (``CampaignResult.cases``:
        per case its :class:`RunResult` s, medians and representative run).
    stop_on_error : bool
        The first run the planner refuses (an ``"error"`` row: an unsafe start, say) cancels the
        rest and raises :class:`~ompl_slip.errors.PlanningError` (default: recorded as a row).
    rover, risk, slip_model, options : optional
        The bases of every case (:meth:`Campaign.runs`: each case sets the mass, alpha and
        motion model on them; default the site problems' own, the paper's for shipped and file
        sites).

    Returns
    -------
    CampaignResult

    Raises
    ------
    ParameterError, UnknownNameError, TerrainError
        Bad output path, unreadable table to resume, a site that cannot be loaded (all before
        any run starts).
    """
    if parquet is None:
        parquet = parquet_available()
    previous: list[dict] = []
    if output is not None:
        outs = {"output": (output, (".csv",))}
        if parquet:
            outs["output (Parquet copy)"] = (parquet_path(output), (".parquet",))
        # neither the table nor its Parquet copy may be an input (after links): the spec, a site's file
        ins = {f"site {s.name!r} file": s.terrain_file() for s in campaign.sites if s.terrain_file()}
        ins.update(inputs or {})
        output = check_outputs(outs, inputs=ins)["output"]
        if resume:
            previous = read_rows(output)
        else:
            journal_path(output).unlink(missing_ok=True)
    t0 = time.perf_counter()
    problems = campaign.load_sites()
    runs = campaign.runs(problems, rover=rover, risk=risk, slip_model=slip_model, options=options)
    wanted = {r.run_id for r in runs}
    done = [i for i in finished_ids(previous) if i in wanted]
    if done:
        log.info("resuming %s: %d of %d runs already done", output, len(done), len(runs))
    stray = [r for r in previous if r["run_id"] not in wanted]
    if stray:
        log.warning("%s: %d row(s) of other runs kept as they are", output, len(stray))
    terrains = {name: p.terrain for name, p in problems.items()}
    writer = None
    if isinstance(executor, Executor):
        context = contextlib.nullcontext(executor)
    else:
        context = open_executor(executor, workers, scheduler, dashboard)
    with context as ex:
        if on_executor is not None:
            on_executor(ex)
        if output is not None:
            writer = TableWriter(output, previous, flush_every=flush_every, parquet=parquet,
                                 order=[r.run_id for r in runs])
        complete = False
        try:
            outcomes = execute_runs(runs, terrains, ex, writer=writer, done=done, retries=retries,
                                    progress=progress, task=task, bounds=bounds, keep_paths=keep_paths,
                                    stop_on_error=stop_on_error)
            complete = True
        finally:
            written = writer.close(complete=complete) if writer is not None else []
        name, n, link = ex.name, ex.workers, ex.dashboard_link
    by_id = {r["run_id"]: r for r in previous}
    by_id.update({i: normal_row(o.row) for i, o in outcomes.items()})
    rows = [by_id[r.run_id] for r in runs if r.run_id in by_id]
    stats = case_stats(rows, list(dict.fromkeys(r.case for r in runs)))
    cases: tuple = ()
    if keep_paths:
        pairs = campaign.site_cases()
        kept = [RunResult.of(pairs[r.case_index][1], r, outcomes[r.run_id]) for r in runs if r.run_id in outcomes]
        cases = tuple(summarize(case, [k for k in kept if k.case_index == i]) for i, (_, case) in enumerate(pairs))
    return CampaignResult(campaign=campaign, rows=rows, stats=stats, outputs=written,
                          resumed=len(done), executor=name, workers=n, dashboard_link=link,
                          wall_time=time.perf_counter() - t0, cases=cases)
