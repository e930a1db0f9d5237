"""Parameter sweeps of :func:`ompl_slip.plan`: many seeded runs per case, in parallel, with the
statistics of the paper's Section 4.3 (Figs. 11-12).

A :class:`Case` fixes the risk level, the mass, the planner, its time limit and the propagator.
:func:`run_sweep` runs every case ``runs`` times on one scenario, run ``k`` with seed
``base_seed + k`` (the same seeds for every case), each run in a fresh Python process
(:mod:`ompl_slip.ompl.isolation`; OMPL's generator can be seeded once per process, so a fresh
process per run makes every run reproducible), and returns per-run results and per-case medians. Workers send back the
re-simulated trajectory and a few numbers, never the terrain.

Definitions of the statistics (:func:`trajectory_metrics`), on the trajectory re-simulated every
``dt`` seconds (:meth:`PlanResult.trajectory`):

- **on the ramp**: samples where the slope under the rover exceeds ``RAMP_SLOPE`` = 1 deg,
  ``|gamma| > 1 deg`` (slope15's ramp is 15 deg, the rest exactly level);
- **top speed on the ramp**: the largest commanded linear velocity v there;
- **mean speed on the ramp**, **mean psi on the ramp**: time-weighted means there (each sample
  weighs the time to the next one); psi is the heading from the fall line, 0 (straight up or
  down) .. 90 deg (along the contour);
- **max rho(R_s), max rho(R_beta)**: over the whole path;
- **rho on flat ground**: the median of rho(R_s) (and of rho(R_beta)) over level samples,
  ``|gamma| <= TOL.flat_slope``. On level ground s = a5 and beta = b5 whatever the speed, so this
  is ``|a5| / s_th + sigma_s phi(Phi^-1(alpha)) / (1 - alpha)``: the CVaR bias of Eq. 13.

Per case (:class:`CaseSummary`): solved k of N (exact solutions that passed the independent
re-simulation), the median solve time over all runs (an unsolved run counts with the time it
took), and the medians of the path statistics over the solved runs. The representative run of a
case (the one to plot) is its median-duration solved run (the lower median for an even count).

No plotting here; the example ``examples/slope_climb.py`` draws the figures.
"""

from __future__ import annotations

import concurrent.futures
import logging
import math
import os
import time
from dataclasses import dataclass, replace
from typing import Any, Callable, Sequence

import numpy as np

from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.ompl.isolation import call_in_fresh_process
from ompl_slip.risk import RiskModel
from ompl_slip.rover import Rover
from ompl_slip.slip_model import SlipModel
from ompl_slip.terrain import Terrain
from ompl_slip.tolerances import TOL
from ompl_slip.trajectory import Trajectory
from ompl_slip.validation import check_int_at_least, check_positive

__all__ = ["RAMP_SLOPE", "Case", "CaseSummary", "RunMetrics", "RunResult", "SweepProgress",
           "SweepResult", "alpha_cases", "default_workers", "mass_cases", "ramp_band", "run_sweep",
           "summarize", "trajectory_metrics"]

log = logging.getLogger(__name__)

#: A sample is "on the ramp" when the slope under it exceeds this (rad): 1 deg.
RAMP_SLOPE = math.radians(1.0)
#: Sampling step of the re-simulated trajectories (s), as PlanResult's default.
DEFAULT_DT = 0.05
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
# Statistics of one trajectory (pure numpy)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunMetrics:
    """Statistics of one re-simulated path (module docstring for the definitions).

    Attributes
    ----------
    duration : float, s
        Travel time of the path.
    ramp_time : float, s
        Time spent on the ramp (``|gamma| > ramp_slope``).
    ramp_top_speed : float, m/s
        Largest commanded linear velocity on the ramp (NaN if the path never touches it).
    ramp_mean_speed : float, m/s
        Time-weighted mean commanded velocity on the ramp.
    ramp_mean_psi : float, rad
        Time-weighted mean heading from the fall line on the ramp.
    max_rho_s, max_rho_beta : float
        Over the whole path.
    flat_rho_s, flat_rho_beta : float
        Median risks on level ground (NaN if no level sample).
    top_speed : float, m/s
        Largest commanded velocity anywhere.
    """

    duration: float
    ramp_time: float
    ramp_top_speed: float
    ramp_mean_speed: float
    ramp_mean_psi: float
    max_rho_s: float
    max_rho_beta: float
    flat_rho_s: float
    flat_rho_beta: float
    top_speed: float


def _weighted_mean(values: np.ndarray, weights: np.ndarray) -> float:
    total = float(weights.sum())
    return float(np.sum(values * weights) / total) if total > 0.0 else math.nan


def trajectory_metrics(traj: Trajectory, ramp_slope: float = RAMP_SLOPE) -> RunMetrics:
    """Section 4.3 statistics of one trajectory.

    Parameters
    ----------
    traj : Trajectory
        A re-simulated plan (:meth:`PlanResult.trajectory`).
    ramp_slope : float, rad
        Samples with ``|gamma|`` above this are on the ramp.

    Returns
    -------
    RunMetrics
        Each sample weighs the time to the next sample (the last one nothing), so the means are
        time averages even where samples are unevenly spaced or repeated at segment boundaries.
    """
    t = np.asarray(traj.t, dtype=float)
    if t.size == 0:
        raise ParameterError("trajectory has no samples")
    weights = np.append(np.diff(t), 0.0)
    gamma = np.abs(np.asarray(traj.gamma, dtype=float))
    finite = np.isfinite(gamma)
    ramp = finite & (gamma > ramp_slope)
    flat = finite & (gamma <= TOL.flat_slope)
    v = np.asarray(traj.v, dtype=float)
    psi = np.asarray(traj.psi, dtype=float)
    rho_s = np.asarray(traj.rho_s, dtype=float)
    rho_b = np.asarray(traj.rho_beta, dtype=float)
    return RunMetrics(
        duration=float(t[-1] - t[0]),
        ramp_time=float(weights[ramp].sum()),
        ramp_top_speed=float(v[ramp].max()) if ramp.any() else math.nan,
        ramp_mean_speed=_weighted_mean(v[ramp], weights[ramp]),
        ramp_mean_psi=_weighted_mean(psi[ramp], weights[ramp]),
        max_rho_s=float(rho_s.max()),
        max_rho_beta=float(rho_b.max()),
        flat_rho_s=float(np.median(rho_s[flat])) if flat.any() else math.nan,
        flat_rho_beta=float(np.median(rho_b[flat])) if flat.any() else math.nan,
        top_speed=float(v.max()),
    )


def ramp_band(terrain: Terrain, ramp_slope: float = RAMP_SLOPE) -> tuple[float, float] | None:
    """The band of y (m) spanned by the cells steeper than ``ramp_slope``, or None.

    For slope15 this is the ramp, (6, 14) m; meant for marking a ramp that runs across the
    terrain in x (on other terrains the band may mean little).
    """
    rows = np.nonzero(np.any(np.nan_to_num(terrain.slope_magnitude, nan=0.0) > ramp_slope, axis=1))[0]
    if rows.size == 0:
        return None
    _, ymin, _, _ = terrain.bounds
    h = terrain.cell_size
    return (ymin + float(rows.min()) * h, ymin + float(rows.max() + 1) * h)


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


_MEDIAN_FIELDS = ("duration", "ramp_top_speed", "ramp_mean_speed", "ramp_mean_psi", "max_rho_s",
                  "max_rho_beta", "flat_rho_s", "flat_rho_beta")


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
    duration, ramp_top_speed, ramp_mean_speed, ramp_mean_psi, max_rho_s, max_rho_beta,
    flat_rho_s, flat_rho_beta : float
        Medians over the solved runs (NaN when none solved); units as in :class:`RunMetrics`.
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
    duration: float
    ramp_top_speed: float
    ramp_mean_speed: float
    ramp_mean_psi: float
    max_rho_s: float
    max_rho_beta: float
    flat_rho_s: float
    flat_rho_beta: float
    representative: RunResult | None
    planners_ran: tuple[str, ...] = ()

    def values(self, name: str) -> np.ndarray:
        """One statistic of :class:`RunMetrics` over the solved runs, in run order."""
        return np.array([getattr(r.metrics, name) for r in self.runs if r.solved], dtype=float)


def summarize(case: Case, runs: Sequence[RunResult]) -> CaseSummary:
    """Medians of a case's runs (module docstring) and its representative run."""
    runs = tuple(sorted(runs, key=lambda r: r.run))
    solved = [r for r in runs if r.solved and r.metrics is not None]
    med = {name: (float(np.median([getattr(r.metrics, name) for r in solved])) if solved else math.nan)
           for name in _MEDIAN_FIELDS}
    representative = None
    if solved:
        by_duration = sorted(solved, key=lambda r: (r.metrics.duration, r.run))
        representative = by_duration[(len(by_duration) - 1) // 2]
    ran = tuple(dict.fromkeys(f"{r.planner_ran} ({r.implementation})" for r in runs))
    return CaseSummary(case=case, runs=runs, n_solved=len(solved), n_runs=len(runs),
                       solve_time=float(np.median([r.solve_time for r in runs])) if runs else math.nan,
                       representative=representative, planners_ran=ran, **med)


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
    wall_time : float, s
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
# Workers
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Task:
    terrain: Terrain
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_tolerance: float
    case: Case
    case_index: int
    run: int
    seed: int
    rover: Rover
    slip_model: SlipModel
    risk: RiskModel
    dt: float
    options: Any


def _run_task(task: _Task) -> RunResult:
    """Plan one run in this (fresh) worker process and return it without the terrain."""
    from ompl_slip.ompl import seeding
    from ompl_slip.ompl.planning import plan

    if not seeding.fresh():  # pragma: no cover - every run has a process of its own
        log.warning("worker reused: run %d of %r is not reproducible", task.run, task.case.label)
    t0 = time.perf_counter()
    c = task.case
    result = plan(task.terrain, task.start, task.goal, c.planner, rover=task.rover,
                  slip_model=task.slip_model, risk=task.risk, time_limit=c.time_limit,
                  goal_tolerance=task.goal_tolerance, seed=task.seed, propagator=c.propagator,
                  options=task.options, isolate=False)
    traj = result.trajectory(task.dt) if len(result.states) else None
    metrics = trajectory_metrics(traj) if traj is not None else None
    return RunResult(
        case=c, case_index=task.case_index, run=task.run, seed=task.seed, status=result.status,
        solved=result.solved, planner_ran=result.planner_ran, implementation=result.implementation,
        solve_time=result.solve_time, wall_time=time.perf_counter() - t0, message=result.message,
        states=result.states, controls=result.controls, durations=result.durations,
        trajectory=traj, metrics=metrics)


def default_workers() -> int:
    """Worker processes of a sweep: ``min(2, os.cpu_count())``."""
    return max(1, min(2, os.cpu_count() or 1))


def _resolve_problem(scenario: str | None, terrain: Terrain | None, start, goal,
                     goal_tolerance: float | None):
    from ompl_slip.ompl.planning import DEFAULT_GOAL_TOLERANCE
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
              progress: Callable[[SweepProgress], None] | None = None) -> SweepResult:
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
        Runs at a time (default :func:`default_workers`); every run gets a fresh process, so
        each seeded run is reproducible.
    dt : float, s
        Sampling step of the re-simulated trajectories.
    progress : callable, optional
        Called in this process with a :class:`SweepProgress` after every finished run.

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError, UnknownNameError, PlanningError
        Bad cases or problem (checked before any worker starts where possible; an error in a
        worker is re-raised here and the remaining runs are cancelled).
    """
    from ompl_slip.ompl.glue import PROPAGATORS
    from ompl_slip.ompl.registry import PLANNERS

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
    workers = default_workers() if workers is None else check_int_at_least("workers", workers, 1)
    dt = check_positive("dt", dt, "s")
    name, terrain, start, goal, goal_tolerance = _resolve_problem(scenario, terrain, start, goal,
                                                                  goal_tolerance)
    slip_model = slip_model if slip_model is not None else SlipModel()
    tasks = [_Task(terrain=terrain, start=start, goal=goal, goal_tolerance=goal_tolerance, case=c,
                   case_index=i, run=k, seed=base_seed + k, rover=c.rover(rover),
                   slip_model=slip_model, risk=c.risk(risk), dt=dt, options=options)
             for k in range(runs) for i, c in enumerate(cases)]
    workers = min(workers, len(tasks))
    log.info("sweep on %s: %d cases x %d runs in %d worker processes", name, len(cases), runs, workers)
    t0 = time.perf_counter()
    results: list[RunResult] = []
    # one fresh process per run (reproducible seeds); the threads only wait for them
    with concurrent.futures.ThreadPoolExecutor(workers) as pool:
        futures = [pool.submit(call_in_fresh_process, "ompl_slip.sweep", "_run_task", task) for task in tasks]
        for future in concurrent.futures.as_completed(futures):
            r = future.result()
            results.append(r)
            elapsed = time.perf_counter() - t0
            log.info("[%d/%d] %s run %d (seed %d): %s in %.2f s", len(results), len(tasks),
                     r.case.label, r.run, r.seed, r.status, r.solve_time)
            if progress is not None:
                progress(SweepProgress(done=len(results), total=len(tasks), run=r, elapsed=elapsed))
    summaries = tuple(summarize(c, [r for r in results if r.case_index == i])
                      for i, c in enumerate(cases))
    return SweepResult(cases=summaries, scenario=name, start=start, goal=goal,
                       goal_tolerance=goal_tolerance, base_seed=base_seed, runs=runs,
                       workers=workers, wall_time=time.perf_counter() - t0)
