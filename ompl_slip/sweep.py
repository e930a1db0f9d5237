"""Parameter sweeps of :func:`ompl_slip.plan`: many seeded runs per case, with the statistics of
the paper's Section 4.3 (Figs. 11-12), kept in memory with their paths.

A :class:`Case` fixes the risk level, the mass, the planner, its time limit and the propagator.
:func:`run_sweep` runs every case ``runs`` times on one scenario, run ``k`` with seed
``base_seed + k`` (the same seeds for every case), on the campaign engine
(:mod:`ompl_slip.campaign`): a Dask ``LocalCluster`` when Dask is installed (or an existing
cluster by ``scheduler``), else local threads; each run plans in a fresh Python process, so the
same seeds give the same paths wherever they run. It returns per-run results (with the path
and its re-simulated trajectory) and per-case medians. The statistics are defined in
:mod:`ompl_slip.campaign.metrics`.

Per case (:class:`CaseSummary`): solved k of N (exact solutions that passed the independent
re-simulation), the median solve time over all runs (an unsolved run counts with the time it
took), and the medians of the path statistics over the solved runs
(:func:`ompl_slip.campaign.table.case_medians`). The representative run of a case (the one to
plot) is its median-duration solved run (the lower median for an even count).

No plotting here; the example ``examples/slope_climb.py`` draws the figures.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from dataclasses import dataclass, replace
from typing import Any, Callable, Sequence

import numpy as np

from ompl_slip.campaign.engine import Executor, default_workers, execute_runs, open_executor
from ompl_slip.campaign.metrics import RAMP_SLOPE, RunMetrics, ramp_band, trajectory_metrics
from ompl_slip.campaign.run import METRIC_COLUMNS, RunOutcome
from ompl_slip.campaign.spec import DEFAULT_DT, DEFAULT_TIMEOUT_MARGIN, RunSpec
from ompl_slip.campaign.table import (NO_RESULT, TableWriter, case_medians, journal_path,
                                      parquet_available, parquet_path)
from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.outputs import check_outputs
from ompl_slip.risk import RiskModel
from ompl_slip.rover import Rover
from ompl_slip.slip_model import SlipModel
from ompl_slip.terrain import Terrain
from ompl_slip.trajectory import Trajectory
from ompl_slip.validation import check_int_at_least, check_positive

__all__ = ["RAMP_SLOPE", "Case", "CaseSummary", "RunMetrics", "RunResult", "SweepProgress",
           "SweepResult", "alpha_cases", "default_workers", "mass_cases", "ramp_band", "run_sweep",
           "summarize", "trajectory_metrics"]

log = logging.getLogger(__name__)

#: Default time limit of one run (s): RRT solves slope15 in ~0.2-3 s (20 kg is the slowest).
DEFAULT_TIME_LIMIT = 30.0


# --------------------------------------------------------------------------------------------
# Cases
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One configuration of a sweep.

    Attributes
    ----------
    label : str
        Name in tables and legends (e.g. "α = 0.7").
    alpha : float, 1
        CVaR risk level of both risks, in (0, 1).
    mass : float, kg
        Total mass of the rover.
    planner : str
        A name from :data:`ompl_slip.PLANNERS`.
    time_limit : float, s
        Budget of one solve.
    propagator : {"ideal", "slip"}
    """

    label: str
    alpha: float = 0.7
    mass: float = 50.0
    planner: str = "RRT"
    time_limit: float = DEFAULT_TIME_LIMIT
    propagator: str = "ideal"

    def __post_init__(self) -> None:
        RiskModel(alpha=self.alpha)          # validates alpha in (0, 1)
        Rover(mass=self.mass)                # validates mass > 0
        check_positive("time_limit", self.time_limit, "s")
        if not isinstance(self.planner, str):
            raise ParameterError(f"planner must be a registry name (str), got {self.planner!r}")

    def rover(self, base: Rover | None = None) -> Rover:
        """The rover of this case: ``base`` (default: the paper's) carrying :attr:`mass`."""
        return (base if base is not None else Rover()).with_mass(self.mass)

    def risk(self, base: RiskModel | None = None) -> RiskModel:
        """The risk model of this case: ``base`` (default: Table 3) at level :attr:`alpha`."""
        return replace(base if base is not None else RiskModel(), alpha=self.alpha)


def alpha_cases(alphas: Sequence[float] = (0.5, 0.7, 0.9, 0.95), mass: float = 50.0,
                **kwargs: Any) -> list[Case]:
    """The paper's Fig. 11 sweep: risk level alpha at a fixed mass (default 50 kg)."""
    return [Case(f"α = {a:g}", alpha=a, mass=mass, **kwargs) for a in alphas]


def mass_cases(masses: Sequence[float] = (20.0, 40.0, 60.0, 80.0), alpha: float = 0.7,
               **kwargs: Any) -> list[Case]:
    """The paper's Fig. 12 sweep: total mass at a fixed risk level (default 0.7)."""
    return [Case(f"m = {m:g} kg", alpha=alpha, mass=m, **kwargs) for m in masses]


# --------------------------------------------------------------------------------------------
# Runs and summaries
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RunResult:
    """One run of a case: what :func:`ompl_slip.plan` returned, without the terrain.

    Attributes
    ----------
    case : Case
    case_index : int
        Position of the case in the sweep.
    run : int
        Run index within the case (0-based).
    seed : int
        ``base_seed + run``.
    status : str
        OMPL's status ("Exact solution", "Approximate solution", "Timeout", ...).
    solved : bool
        Exact solution that passed the independent re-simulation.
    planner_ran : str
    implementation : {"native", "python", "custom"}
    solve_time : float, s
    wall_time : float, s
        Whole run in its worker (setup, solve, re-simulation).
    message : str
    states : (n, 3) array
    controls : (n - 1, 2) array, rad/s
    durations : (n - 1,) array, s
    trajectory : Trajectory or None
        Re-simulated every ``dt``; None when there is no path.
    metrics : RunMetrics or None
        None when there is no path.
    """

    case: Case
    case_index: int
    run: int
    seed: int
    status: str
    solved: bool
    planner_ran: str
    implementation: str
    solve_time: float
    wall_time: float
    message: str
    states: np.ndarray
    controls: np.ndarray
    durations: np.ndarray
    trajectory: Trajectory | None
    metrics: RunMetrics | None

    @property
    def duration(self) -> float:
        """Travel time of the path (s), NaN without a path."""
        return float(np.sum(self.durations)) if len(self.durations) else math.nan


@dataclass(frozen=True, eq=False)
class CaseSummary:
    """Medians over the runs of one case (see the module docstring).

    Attributes
    ----------
    case : Case
    runs : tuple of RunResult
        In run order.
    n_solved, n_runs : int
    solve_time : float, s
        Median over all runs.
    medians : RunMetrics
        Per path statistic, the median over the solved runs (NaN when none solved; ramp time and
        top speed are not summarised: NaN). Each is also an attribute of the summary:
        ``summary.duration`` is ``summary.medians.duration``.
    representative : RunResult or None
        The median-duration solved run (lower median), the one to plot.
    planners_ran : tuple of str
        Distinct planners that ran, with their implementation ("RRT (native)").
    """

    case: Case
    runs: tuple[RunResult, ...]
    n_solved: int
    n_runs: int
    solve_time: float
    medians: RunMetrics
    representative: RunResult | None
    planners_ran: tuple[str, ...] = ()

    def __getattr__(self, name: str) -> float:
        medians = self.__dict__.get("medians")
        if medians is not None and name in METRIC_COLUMNS:
            return getattr(medians, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def values(self, name: str) -> np.ndarray:
        """One statistic of :class:`RunMetrics` over the solved runs, in run order."""
        return np.array([getattr(r.metrics, name) for r in self.runs if r.solved], dtype=float)


def _row(r: RunResult) -> dict:
    """The columns of :func:`case_medians` of one run."""
    row = {"status": r.status, "solved": r.solved and r.metrics is not None,
           "solve_time_s": None if r.status in NO_RESULT else r.solve_time}
    if r.metrics is not None:
        row.update({col: getattr(r.metrics, name) for name, col in METRIC_COLUMNS.items()})
    return row


def summarize(case: Case, runs: Sequence[RunResult]) -> CaseSummary:
    """Medians of a case's runs (module docstring) and its representative run."""
    runs = tuple(sorted(runs, key=lambda r: r.run))
    solved = [r for r in runs if r.solved and r.metrics is not None]
    med = case_medians([_row(r) for r in runs])
    representative = None
    if solved:
        by_duration = sorted(solved, key=lambda r: (r.metrics.duration, r.run))
        representative = by_duration[(len(by_duration) - 1) // 2]
    ran = tuple(dict.fromkeys(f"{r.planner_ran} ({r.implementation})" for r in runs if r.planner_ran))
    medians = RunMetrics(**{name: med.get(col, math.nan) for name, col in METRIC_COLUMNS.items()})
    return CaseSummary(case=case, runs=runs, n_solved=len(solved), n_runs=len(runs),
                       solve_time=med["solve_time_s"], medians=medians, representative=representative,
                       planners_ran=ran)


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    cases : tuple of CaseSummary
        In the order the cases were given.
    scenario : str
        Name (or terrain source) of the problem.
    start : (x, y, yaw) : (m, m, rad)
    goal : (x, y) : (m, m)
    goal_tolerance : float, m
    base_seed : int
    runs : int
        Runs per case.
    workers : int
        Runs at a time.
    wall_time : float, s
    executor : str
        ``"dask"`` or ``"local"``.
    """

    cases: tuple[CaseSummary, ...]
    scenario: str
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_tolerance: float
    base_seed: int
    runs: int
    workers: int
    wall_time: float
    executor: str = "local"

    def all_runs(self) -> list[RunResult]:
        """Every run of every case."""
        return [r for c in self.cases for r in c.runs]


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


# --------------------------------------------------------------------------------------------
# On the campaign engine
# --------------------------------------------------------------------------------------------


def _result(case: Case, run: RunSpec, outcome: RunOutcome) -> RunResult:
    """A :class:`RunResult` from the engine's outcome of one run."""
    row = outcome.row
    empty = outcome.states is None
    return RunResult(
        case=case, case_index=run.case_index, run=run.run, seed=run.seed, status=row["status"],
        solved=bool(row.get("solved")), planner_ran=row.get("planner_ran") or "",
        implementation=row.get("implementation") or "",
        solve_time=float(row["solve_time_s"]) if row.get("solve_time_s") is not None else math.nan,
        wall_time=float(row.get("run_time_s") or math.nan), message=row.get("message") or "",
        states=np.empty((0, 3)) if empty else outcome.states,
        controls=np.empty((0, 2)) if empty else outcome.controls,
        durations=np.empty(0) if empty else outcome.durations,
        trajectory=outcome.trajectory, metrics=outcome.metrics)


def _resolve_problem(scenario: str | None, terrain: Terrain | None, start, goal,
                     goal_tolerance: float | None):
    from ompl_slip.problem import DEFAULT_GOAL_TOLERANCE
    from ompl_slip.terrain_io import load_scenario

    sc = load_scenario(scenario) if scenario is not None else None
    if sc is None and (terrain is None or start is None or goal is None):
        raise ParameterError("run_sweep needs a scenario name, or terrain, start and goal")
    if terrain is None:
        terrain = sc.terrain()
    if start is None:
        start = (sc.start[0], sc.start[1], sc.start_yaw)
    if goal is None:
        goal = sc.goal
    if goal_tolerance is None:
        goal_tolerance = sc.goal_tolerance if sc is not None else DEFAULT_GOAL_TOLERANCE
    name = sc.name if sc is not None else terrain.source
    return name, terrain, tuple(float(v) for v in start), tuple(float(v) for v in goal[:2]), \
        check_positive("goal_tolerance", goal_tolerance, "m")


def run_sweep(cases: Sequence[Case], scenario: str | None = "slope15", *, runs: int = 3,
              base_seed: int = 0, terrain: Terrain | None = None,
              start: Sequence[float] | None = None, goal: Sequence[float] | None = None,
              goal_tolerance: float | None = None, rover: Rover | None = None,
              slip_model: SlipModel | None = None, risk: RiskModel | None = None,
              options: Any = None, workers: int | None = None, dt: float = DEFAULT_DT,
              progress: Callable[[SweepProgress], None] | None = None, executor: str = "auto",
              scheduler: str | None = None, timeout_margin: float = DEFAULT_TIMEOUT_MARGIN,
              output: str | os.PathLike[str] | None = None) -> SweepResult:
    """Run every case ``runs`` times and summarise each case.

    Parameters
    ----------
    cases : sequence of Case
    scenario : str or None
        A scenario of ``terrains/scenarios.json`` (terrain, start, goal, goal tolerance); the
        other arguments override its parts. None: give ``terrain``, ``start`` and ``goal``.
    runs : int
        Runs per case (>= 1); run ``k`` uses seed ``base_seed + k``, in every case.
    base_seed : int
        >= 0.
    terrain : Terrain, optional
        Pass one already built to save rebuilding it (slope15: a few seconds).
    start : (x, y, yaw) : (m, m, rad), optional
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
    from ompl_slip.ompl.checker.validity import PROPAGATORS
    from ompl_slip.ompl.planning.registry import PLANNERS

    cases = list(cases)
    if not cases:
        raise ParameterError("cases must not be empty")
    for c in cases:
        if not isinstance(c, Case):
            raise ParameterError(f"cases must be ompl_slip.sweep.Case objects, got {type(c).__name__}")
        if c.planner not in PLANNERS:
            raise unknown_name("planner", c.planner, tuple(PLANNERS))
        if c.propagator not in PROPAGATORS:
            raise unknown_name("propagator", c.propagator, tuple(PROPAGATORS))
    runs = check_int_at_least("runs", runs, 1)
    base_seed = check_int_at_least("base_seed", base_seed, 0)
    if workers is not None:
        workers = check_int_at_least("workers", workers, 1)
    dt = check_positive("dt", dt, "s")
    if output is not None:
        outs = {"output": (output, (".csv",))}
        if parquet_available():
            outs["output (Parquet copy)"] = (parquet_path(output), (".parquet",))
        output = check_outputs(outs)["output"]
    name, terrain, start, goal, goal_tolerance = _resolve_problem(scenario, terrain, start, goal,
                                                                  goal_tolerance)
    slip_model = slip_model if slip_model is not None else SlipModel()
    specs = [RunSpec(case=c.label, case_index=i, run=k, site=name, terrain_source=str(terrain.source),
                     start=start, goal=goal, goal_tolerance=goal_tolerance, planner=c.planner,
                     propagator=c.propagator, time_limit=c.time_limit, seed=base_seed + k,
                     rover=c.rover(rover), risk=c.risk(risk), slip_model=slip_model, options=options,
                     dt=dt, timeout=c.time_limit + timeout_margin)
             for k in range(runs) for i, c in enumerate(cases)]
    if workers is not None and scheduler is None:
        workers = min(workers, len(specs))
    t0 = time.perf_counter()
    results: list[RunResult] = []

    def collect(p) -> None:
        r = _result(cases[p.run.case_index], p.run, p.outcome)
        results.append(r)
        if progress is not None:
            progress(SweepProgress(done=p.done, total=p.total, run=r, elapsed=p.elapsed))

    if isinstance(executor, Executor):
        context = contextlib.nullcontext(executor)
    else:
        context = open_executor(executor, workers, scheduler)
    with context as ex:
        log.info("sweep on %s: %d cases x %d runs, %s executor, %d at a time", name, len(cases), runs,
                 ex.name, ex.workers)
        writer = None
        if output is not None:
            journal_path(output).unlink(missing_ok=True)
            writer = TableWriter(output, order=[r.run_id for r in specs])
        complete = False
        try:
            execute_runs(specs, {name: terrain}, ex, writer=writer, keep_paths=True,
                         stop_on_error=True, progress=collect)
            complete = True
        finally:
            if writer is not None:
                writer.close(complete=complete)
        n_workers, ex_name = ex.workers, ex.name
    summaries = tuple(summarize(c, [r for r in results if r.case_index == i])
                      for i, c in enumerate(cases))
    return SweepResult(cases=summaries, scenario=name, start=start, goal=goal,
                       goal_tolerance=goal_tolerance, base_seed=base_seed, runs=runs,
                       workers=n_workers, wall_time=time.perf_counter() - t0, executor=ex_name)
