"""Campaigns over fleets: many fleet plans (sizes, seeds) on Dask or local threads, one row each.

:func:`crossing_fleet` makes the standard test of a fleet on a square site (half the rovers
crossing west -> east, half south -> north, every route crossing every route of the other half,
each shuttling cargo across and coming back empty); :func:`fleet_campaign` plans and checks a set
of fleet specs on Dask (an embedded ``LocalCluster`` of ``workers`` processes, or an existing
cluster at ``scheduler``; needs the ``campaign`` extra) or on local threads, and returns one row
per fleet: the throughput summary, the check, the wall time and the load average. Each fleet plans
its legs one after another (``plan_fleet(workers=1)``), each leg in a fresh process where it runs,
so a campaign's parallelism is its workers (docs/fleet.md).
"""

from __future__ import annotations

import logging
import os
import time
from typing import Any, Mapping

from ompl_slip.errors import OmplSlipError, ParameterError, unknown_name

__all__ = ["crossing_fleet", "fleet_campaign", "fleet_row"]

log = logging.getLogger(__name__)


def crossing_fleet(n: int, *, size: float = 40.0, margin: float = 4.0, mass: float = 30.0,
                   cargo: float = 30.0) -> dict[str, Any]:
    """A fleet spec (a dict, without ``terrain``) of ``n`` rovers (n even, >= 2) crossing a
    ``size`` m square site.

    Half drive west -> east along rows, half south -> north along columns, the lanes evenly spaced
    between ``margin`` and ``size - margin`` m; each starts ``margin`` m in from its edge, carries
    ``cargo`` kg to the far side and comes back empty; its own mass is ``mass`` kg.
    """
    if not (isinstance(n, int) and n >= 2 and n % 2 == 0):
        raise ParameterError(f"n must be an even number of rovers >= 2, got {n!r}")
    half = n // 2
    lanes = [margin + (size - 2 * margin) * (k + 1) / (half + 1) for k in range(half)]
    rovers = []
    for k, y in enumerate(lanes):
        rovers.append({"name": f"we{k + 1}", "start": [margin, y, 0.0], "mass": mass,
                       "legs": [{"goal": [size - margin, y], "cargo": cargo}, {"goal": [margin, y], "cargo": 0}]})
    for k, x in enumerate(lanes):
        rovers.append({"name": f"sn{k + 1}", "start": [x, margin, 90.0], "mass": mass,
                       "legs": [{"goal": [x, size - margin], "cargo": cargo}, {"goal": [x, margin], "cargo": 0}]})
    return {"rovers": rovers}


def fleet_row(label: str, spec, workers: int = 1) -> dict[str, Any]:
    """Plan and check one fleet (:func:`~ompl_slip.fleet.plan_fleet`,
    :func:`~ompl_slip.fleet.verify_fleet`): one row of a campaign; a fleet without a plan is a row
    with ``solved`` False and the ``error``."""
    from ompl_slip.fleet import plan_fleet, verify_fleet

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    w0 = time.perf_counter()
    row: dict[str, Any] = {"label": label, "rovers_n": len(spec.rovers), "seed": spec.seed, "load_before": load}
    try:
        fleet = plan_fleet(spec, workers=workers)
    except OmplSlipError as exc:
        return {**row, "solved": False, "error": str(exc), "wall_s": time.perf_counter() - w0}
    ver = verify_fleet(fleet)
    summary = fleet.summary()
    summary.pop("waiting_s")
    return {**row, "solved": ver.passed, "wall_s": time.perf_counter() - w0, **summary,
            "alone_s": fleet.stats["alone_s"], "coordinate_s": fleet.stats["coordinate_s"],
            "reorders": fleet.stats["reorders"], "replans": fleet.stats["replans"],
            "min_separation_m": ver.min_separation_m, "legs_passed": ver.legs_passed, "legs": ver.legs}


def fleet_campaign(specs: Mapping[str, Any], *, executor: str = "auto", workers: int = 2,
                   scheduler: str | None = None) -> list[dict[str, Any]]:
    """Plan and check every fleet of ``specs`` (label -> FleetSpec); the rows in ``specs``' order.

    Parameters
    ----------
    specs : mapping of str to FleetSpec
    executor : {"auto", "dask", "local"}
        ``"dask"``: an embedded ``LocalCluster`` of ``workers`` single-threaded processes, or the
        cluster at ``scheduler``; ``"local"``: ``workers`` threads here; ``"auto"``: Dask when installed.
    workers : int
    scheduler : str, optional
        ``tcp://host:port`` of an existing Dask scheduler.

    Notes
    -----
    Dask's worker processes re-import the caller's main module: call this from a script under
    ``if __name__ == "__main__":`` (not from ``python -``).
    """
    from ompl_slip.campaign.engine import EXECUTORS, dask_available
    from ompl_slip.validation import check_int_at_least

    if executor not in EXECUTORS:
        raise unknown_name("executor", executor, EXECUTORS)
    workers = check_int_at_least("workers", workers, 1)
    if executor == "auto":
        executor = "dask" if dask_available() else "local"
    labels = list(specs)
    if executor == "local":
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(workers) as pool:
            return list(pool.map(lambda k: fleet_row(k, specs[k]), labels))
    if not dask_available():
        raise ParameterError("the dask executor needs dask.distributed: pip install 'ompl-slip[campaign]'")
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        # as the campaigns' engine (ompl_slip.campaign.engine): one thread a worker, on localhost, no dashboard
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               silence_logs=logging.ERROR, dashboard_address="127.0.0.1:0",
                               scheduler_kwargs={"dashboard": False})
    try:
        with Client(scheduler or cluster) as client:
            futures = [client.submit(fleet_row, k, specs[k], pure=False) for k in labels]
            return client.gather(futures)
    finally:
        if cluster is not None:
            cluster.close()

