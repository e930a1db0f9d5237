"""Parameter sweeps of :func:`ompl_slip.plan`: a campaign on one site whose cases are listed and
whose paths are kept, with the statistics of the paper's Section 4.3 (Figs. 11-12).

A :class:`Case` fixes the risk level, the mass, the planner, its time limit and the propagator.
:func:`run_sweep` runs every case ``runs`` times on one scenario, run ``k`` with seed
``base_seed + k`` (the same seeds for every case), as :func:`ompl_slip.campaign.run_campaign`
does any campaign: a Dask ``LocalCluster`` when Dask is installed (or an existing cluster by
``scheduler``), else local threads; each run plans in a fresh Python process, so the same seeds
give the same paths wherever they run. It returns a :class:`SweepResult`, the campaign's result
with per-run paths (:class:`RunResult`, with the re-simulated trajectory) and per-case medians
(:class:`CaseSummary`, :mod:`ompl_slip.campaign.results`). The statistics are defined in
:mod:`ompl_slip.campaign.metrics`.

No plotting here; the example ``examples/slope_climb.py`` draws the figures.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from ompl_slip.campaign import run_campaign
from ompl_slip.campaign.engine import default_workers
from ompl_slip.campaign.metrics import RAMP_SLOPE, RunMetrics, ramp_band, trajectory_metrics
from ompl_slip.campaign.results import CampaignResult, CaseSummary, RunResult, summarize
from ompl_slip.campaign.spec import DEFAULT_DT, DEFAULT_TIMEOUT_MARGIN, Campaign, Case, Site, check_cases
from ompl_slip.errors import ParameterError
from ompl_slip.models.risk import RiskModel
from ompl_slip.motion.rover import Rover
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.validation import check_int_at_least, check_seed

__all__ = ["RAMP_SLOPE", "Case", "CaseSummary", "RunMetrics", "RunResult", "SweepProgress",
           "SweepResult", "alpha_cases", "default_workers", "mass_cases", "ramp_band", "run_sweep",
           "summarize", "trajectory_metrics"]

log = logging.getLogger(__name__)


def alpha_cases(alphas: Sequence[float] = (0.5, 0.7, 0.9, 0.95), mass: float = 50.0,
                **kwargs: Any) -> list[Case]:
    """The paper's Fig. 11 sweep: risk level alpha at a fixed mass (default 50 kg)."""
    return [Case(f"α = {a:g}", alpha=a, mass=mass, **kwargs) for a in alphas]


def mass_cases(masses: Sequence[float] = (20.0, 40.0, 60.0, 80.0), alpha: float = 0.7,
               **kwargs: Any) -> list[Case]:
    """The paper's Fig. 12 sweep: total mass at a fixed risk level (default 0.7)."""
    return [Case(f"m = {m:g} kg", alpha=alpha, mass=m, **kwargs) for m in masses]


@dataclass(frozen=True, eq=False)
class SweepResult(CampaignResult):
    """Outcome of :func:`run_sweep`: the campaign's result (``cases`` holds each case's
    :class:`CaseSummary` with its runs and paths) on its one site, whose problem, start, goal
    and seeds are attributes."""

    @property
    def problem(self):
        """The site's :class:`~ompl_slip.planning.problem.Problem` (terrain, start, goal, goal tolerance)."""
        return self.campaign.sites[0].problem

    @property
    def scenario(self) -> str:
        """Name (or terrain source) of the problem."""
        return self.campaign.sites[0].name

    @property
    def start(self) -> tuple[float, float, float]:
        """(x m, y m, yaw rad)."""
        return self.problem.start

    @property
    def goal(self) -> tuple[float, float]:
        return self.problem.goal

    @property
    def goal_tolerance(self) -> float:
        return self.problem.goal_tolerance

    @property
    def base_seed(self) -> int:
        return self.campaign.seeds[0]

    @property
    def runs(self) -> int:
        """Runs per case."""
        return len(self.campaign.seeds)


@dataclass(frozen=True)
class SweepProgress:
    """What a progress callback receives after each finished run.

    Attributes
    ----------
    done, total : int
        Runs finished so far, and in all.
    run : RunResult
        The run that just finished.
    elapsed : float, s
        Since the sweep started.
    """

    done: int
    total: int
    run: RunResult
    elapsed: float


def _site(scenario: str | None, terrain: Terrain | None, start, goal, goal_tolerance: float | None) -> Site:
    """The sweep's one site: the scenario's, with the given parts in its place."""
    from ompl_slip.planning.problem import Problem
    from ompl_slip.terrain.scenarios import load_scenario

    sc = load_scenario(scenario) if scenario is not None else None
    if sc is None and (terrain is None or start is None or goal is None):
        raise ParameterError("run_sweep needs a scenario name, or terrain, start and goal")
    start = start if start is not None else sc.start   # a Pose in degrees: Problem converts it
    if goal_tolerance is None and sc is not None:
        goal_tolerance = sc.goal_tolerance
    parts = {"goal_tolerance": goal_tolerance} if goal_tolerance is not None else {}
    problem = Problem(terrain if terrain is not None else sc.terrain(), start,
                      goal[:2] if goal is not None else sc.goal, **parts)
    return Site(name=sc.name if sc is not None else str(problem.terrain.source), problem=problem)


def run_sweep(cases: Sequence[Case], scenario: str | None = "slope15", *, runs: int = 3,
              base_seed: int = 0, terrain: Terrain | None = None,
              start: Sequence[float] | None = None, goal: Sequence[float] | None = None,
              goal_tolerance: float | None = None, rover: Rover | None = None,
              slip_model: SlipModel | None = None, risk: RiskModel | None = None,
              options: Any = None, workers: int | None = None, dt: float = DEFAULT_DT,
              progress: Callable[[SweepProgress], None] | None = None, executor: Any = "auto",
              scheduler: str | None = None, timeout_margin: float = DEFAULT_TIMEOUT_MARGIN,
              output: str | os.PathLike[str] | None = None, uncertainty: Any = None,
              first_solution: bool = False) -> SweepResult:
    """Run every case ``runs`` times and summarise each case.

    Parameters
    ----------
    cases : sequence of Case
        Distinct labels and parameters.
    scenario : str or None
        A scenario of ``terrains/scenarios.json`` (terrain, start, goal, goal tolerance); the
        other arguments override its parts. None: give ``terrain``, ``start`` and ``goal``.
    runs : int
        Runs per case (>= 1); run ``k`` uses seed ``base_seed + k``, in every case.
    base_seed : int
        >= 0.
    terrain : Terrain, optional
        Pass one already built to save rebuilding it (slope15: a few seconds).
    start : (x, y, yaw) : (m, m, rad), or Pose, optional
    goal : (x, y) : (m, m), optional
    goal_tolerance : float, m, optional
    rover : Rover, optional
        Base rover (default: the paper's); each case sets its mass.
    slip_model : SlipModel, optional
        Default: Table 2.
    risk : RiskModel, optional
        Base risk model (default: Table 3); each case sets alpha.
    options : PlanningOptions, optional
    workers : int, optional
        Runs at a time (default :func:`default_workers`): worker processes of the embedded Dask
        LocalCluster, or local threads; every run gets a fresh process, so each seeded run is
        reproducible.
    dt : float, s
        Sampling step of the re-simulated trajectories.
    progress : callable, optional
        Called in this process with a :class:`SweepProgress` after every finished run.
    executor : {"auto", "dask", "local"} or Executor
        :func:`ompl_slip.campaign.engine.open_executor` ("auto": Dask when installed); an open
        :class:`~ompl_slip.campaign.engine.Executor` is used as it is and left open.
    scheduler : str, optional
        An existing Dask cluster's scheduler address (default ``DASK_SCHEDULER_ADDRESS``).
    timeout_margin : float, s
        A run still going ``time_limit + timeout_margin`` after its start is killed, recorded
        as failed and retried once.
    output : path, optional
        Also write the campaign table (:mod:`ompl_slip.campaign.table`: one row per run, CSV,
        and Parquet when pyarrow is installed), journaled as the runs finish; an existing file
        is replaced (a sweep does not resume).
    uncertainty : InputUncertainty, optional
        Declared input errors (scalar sigmas) of every case that gives none
        (:mod:`ompl_slip.safety.uncertainty`): the runs plan and verify under them.
    first_solution : bool
        The paper's Algorithm 1 in every run (``plan(first_solution=True)``); default False:
        each run's time limit buys the best path found within it.

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError, UnknownNameError, PlanningError
        Bad cases or problem (checked before any worker starts where possible; a request the
        planner refuses in a worker, such as an unsafe start, is raised here and the remaining
        runs are cancelled).
    """
    cases = list(cases)
    runs = check_int_at_least("runs", runs, 1)
    base_seed = check_int_at_least("base_seed", base_seed, 0)
    check_seed("base_seed + runs - 1", base_seed + runs - 1)
    if workers is not None:
        workers = check_int_at_least("workers", workers, 1)
        if scheduler is None:
            workers = min(workers, len(cases) * runs)
    cases = check_cases(cases)          # before the terrain is built (slope15: a few seconds)
    site = _site(scenario, terrain, start, goal, goal_tolerance)
    campaign = Campaign(sites=(site,), cases=cases, seeds=tuple(range(base_seed, base_seed + runs)), dt=dt,
                        timeout_margin=timeout_margin, name=f"sweep on {site.name}", uncertainty=uncertainty,
                        first_solution=first_solution)
    log.info("sweep on %s: %d cases x %d runs", site.name, len(cases), runs)
    by_case = {i: c for i, (_, c) in enumerate(campaign.site_cases())}

    def report(p) -> None:
        if progress is not None:
            progress(SweepProgress(done=p.done, total=p.total, elapsed=p.elapsed,
                                   run=RunResult.of(by_case[p.run.case_index], p.run, p.outcome)))

    res = run_campaign(campaign, output, executor=executor, workers=workers, scheduler=scheduler,
                       resume=False, progress=report, bounds=False, keep_paths=True, stop_on_error=True,
                       rover=rover, risk=risk, slip_model=slip_model, options=options)
    return SweepResult(**{f: getattr(res, f) for f in res.__dataclass_fields__})
