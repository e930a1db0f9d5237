"""Benchmark planners with OMPL's own tools, and record the slip quantities of every run.

:func:`run_benchmark` runs ``ompl.tools.Benchmark`` on the problem of :func:`ompl_slip.plan`
(:func:`~ompl_slip.ompl.planning.solve.build_setup`: same state space, checker, propagator, start and
goal) with planners built through the registry, so this package's SST, PDST and Syclop run
where the wheel cannot build or run the native classes. It writes OMPL's benchmark log
(``Benchmark.saveResultsToFile``) and, on request, converts it with OMPL's own reader
(``ompl.tools.readBenchmarkLog`` and ``computeViews``, exactly what ``ompl_benchmark_statistics``
does) into the SQLite database that `Planner Arena <https://plannerarena.org>`_ reads
(:mod:`ompl_slip.ompl.benchmark.database`).

Run properties
--------------
Besides OMPL's own columns, every run carries the slip quantities of its solution path,
re-simulated independently of the planner (:meth:`~ompl_slip.planning.plan_result.PlanResult.verify`):
the table of them, and the log and database they are written to, are in
:mod:`ompl_slip.ompl.benchmark.database`.

*How they get there.* The Python bindings of ompl 2.0.1 hand the post-run event a *copy* of
the run's ``RunProperties`` (writing into it changes nothing), so the post-run event computes
the quantities while the solution path is still in the SimpleSetup and keeps them; after the
benchmark they are written into the recorded experiment data
(``getRecordedExperimentData().planners[i].runs``, whose setter reaches the C++ object) before
OMPL's own ``saveResultsToFile`` writes the log. The log is OMPL's format, untouched.

Seeding
-------
Runs of one planner differ by design: each continues the planner's random stream. With
``seed``, OMPL's process-wide generator is seeded (it can be seeded only before its first
draw in the process: :mod:`ompl_slip.ompl.planning.seeding`) and this package's Python planners and the
goal sampler are seeded too, so a fresh process (the CLI) repeats the whole benchmark: the same
paths in the same order, provided no run stops at the time limit (where a run stops then
depends on the machine's speed; optimising planners such as SST always run to the limit, so
their paths are not repeatable). In a process that has used OMPL's generator already the
native planners cannot be re-seeded: a warning says so and ``BenchmarkResult.seeded`` is False.
"""

from __future__ import annotations

import gc
import logging
import math
import os
import statistics
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from ompl import base as ob
from ompl import tools as ot

from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.ompl.planning import seeding
from ompl_slip.ompl.benchmark.database import RUN_PROPERTIES, _prop_text, _save_log, write_database
from ompl_slip.ompl.planning.solve import build_setup, ompl_log_level, solution_arrays
from ompl_slip.ompl.planning.registry import PLANNERS, build_planner, planner_names
from ompl_slip.planning.problem import DEFAULT_DT, PlanningOptions, Problem
from ompl_slip.motion.trajectory import RAMP_SLOPE
from ompl_slip.models.risk import RiskModel
from ompl_slip.outputs import check_outputs
from ompl_slip.motion.rover import Rover
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.validation import check_int_at_least, check_positive, check_time_limit

__all__ = ["BenchmarkProgress", "BenchmarkResult", "PlannerSummary", "RUN_PROPERTIES", "RunRecord",
           "run_benchmark", "write_database"]

log = logging.getLogger(__name__)

#: Default wall-clock limit of one run (s) and memory limit (MB), as OMPL's Request.
DEFAULT_TIME_LIMIT = 10.0
DEFAULT_MEMORY_LIMIT = 4096.0
DEFAULT_RUNS = 10


@dataclass(frozen=True)
class BenchmarkProgress:
    """Where a running benchmark is (passed to the ``progress`` callback).

    Attributes
    ----------
    done, total : int
        Runs finished, runs in all.
    planner : str
        Registry name of the planner running (or that just ran).
    run : int
        Index of that run (0-based).
    runs_per_planner : int
    elapsed : float, s
    finished : bool
        True for the call after a run ended, False for the call before it starts.
    """

    done: int
    total: int
    planner: str
    run: int
    runs_per_planner: int
    elapsed: float
    finished: bool


@dataclass(frozen=True)
class RunRecord:
    """One run: OMPL's measurements and this package's slip quantities.

    Attributes
    ----------
    planner : str
        Registry name.
    planner_ran : str
        The planner's own name (``"RRT"``, ``"pySST"``, ...).
    implementation : {"native", "python"}
    run : int
    time : float, s
        OMPL's ``time``: wall-clock time of the solve (the time limit for optimising planners).
    status : str
        OMPL's planner status name.
    solved : bool
        OMPL's ``solved``: an exact solution exists.
    approximate : bool
    path_duration, max_rho_s, max_rho_beta, slope_top_speed : float
        NaN without a solution path (``slope_top_speed`` also NaN off slopes).
    verify_passed : bool or None
        None without a solution path.
    graph_states : int
    memory : float, MB
    duration_ratio : float
        ``path_duration`` / the lower bound on any safe path's duration (NaN without a path).
    """

    planner: str
    planner_ran: str
    implementation: str
    run: int
    time: float
    status: str
    solved: bool
    approximate: bool
    path_duration: float
    max_rho_s: float
    max_rho_beta: float
    slope_top_speed: float
    verify_passed: bool | None
    graph_states: int
    memory: float
    duration_ratio: float = math.nan


@dataclass(frozen=True)
class PlannerSummary:
    """Statistics of one planner's runs (see :meth:`BenchmarkResult.summary`).

    Attributes
    ----------
    planner, planner_ran, implementation : str
    optimizing : bool
        The planner keeps improving until the time limit, so ``median_time`` is the limit.
    runs, solved : int
        Runs, runs with an exact solution.
    success_rate : float
        ``solved / runs``.
    median_time : float, s
        Median OMPL ``time`` of the solved runs (NaN if none).
    median_path_duration : float, s
        Median path duration of the solved runs.
    max_rho_s, max_rho_beta : float
        Largest risks over the solved runs' paths.
    verified : int
        Solved runs whose path passed :meth:`PlanResult.verify`.
    verify_rate : float
        ``verified / solved`` (NaN if none solved).
    median_slope_top_speed : float, m/s
    median_duration_ratio : float
        Median of path duration / the lower bound on any safe path's duration.
    """

    planner: str
    planner_ran: str
    implementation: str
    optimizing: bool
    runs: int
    solved: int
    success_rate: float
    median_time: float
    median_path_duration: float
    max_rho_s: float
    max_rho_beta: float
    verified: int
    verify_rate: float
    median_slope_top_speed: float
    median_duration_ratio: float = math.nan


def _median(values: Sequence[float]) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return float(statistics.median(vals)) if vals else math.nan


def _max(values: Sequence[float]) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return float(max(vals)) if vals else math.nan


@dataclass(frozen=True, eq=False)
class BenchmarkResult:
    """The outcome of :func:`run_benchmark` (plain data, no OMPL object).

    Attributes
    ----------
    name : str
        Experiment name (in the log and the database).
    planners : tuple of str
        Registry names, in run order.
    records : tuple of RunRecord
    run_count : int
    time_limit : float, s
    memory_limit : float, MB
    seed : int or None
    seeded : bool
        OMPL's generator was seeded with ``seed`` (False also when no seed was given).
    total_time : float, s
    log_path, db_path : Path or None
    parameters : dict
        The experiment parameters written to the log (terrain, start, goal, models...).
    """

    name: str
    planners: tuple[str, ...]
    records: tuple[RunRecord, ...]
    run_count: int
    time_limit: float
    memory_limit: float
    seed: int | None
    seeded: bool
    total_time: float
    log_path: Path | None = None
    db_path: Path | None = None
    parameters: dict = field(default_factory=dict)

    @property
    def optimizing(self) -> tuple[str, ...]:
        """The planners that keep optimising to the time limit (their time is the limit)."""
        return tuple(n for n in self.planners if PLANNERS[n].optimizing)

    def runs_of(self, planner: str) -> tuple[RunRecord, ...]:
        """The records of one planner (registry name)."""
        return tuple(r for r in self.records if r.planner == planner)

    def summary(self) -> tuple[PlannerSummary, ...]:
        """Per planner: success rate, median time and path duration, max risks, verify rate."""
        out = []
        for name in self.planners:
            runs = self.runs_of(name)
            ok = [r for r in runs if r.solved]
            verified = sum(1 for r in ok if r.verify_passed)
            first = runs[0] if runs else None
            out.append(PlannerSummary(
                planner=name, planner_ran=first.planner_ran if first else name,
                implementation=first.implementation if first else "",
                optimizing=PLANNERS[name].optimizing, runs=len(runs), solved=len(ok),
                success_rate=len(ok) / len(runs) if runs else math.nan,
                median_time=_median([r.time for r in ok]),
                median_path_duration=_median([r.path_duration for r in ok]),
                max_rho_s=_max([r.max_rho_s for r in ok]),
                max_rho_beta=_max([r.max_rho_beta for r in ok]),
                verified=verified, verify_rate=verified / len(ok) if ok else math.nan,
                median_slope_top_speed=_median([r.slope_top_speed for r in ok]),
                median_duration_ratio=_median([r.duration_ratio for r in ok]),
            ))
        return tuple(out)

    def summary_table(self) -> str:
        """The summary as a fixed-width text table (one row per planner)."""
        head = ("planner", "ran", "runs", "success", "t_solve med [s]", "duration med [s]",
                "duration / bound", "max rho_s", "max rho_beta", "verified", "v_slope med [m/s]")
        rows = []
        for s in self.summary():
            t = _fmt(s.median_time, ".3f") + (" *" if s.optimizing else "")
            rows.append((s.planner, f"{s.planner_ran} ({s.implementation})", str(s.runs),
                         f"{100 * s.success_rate:.0f} %", t, _fmt(s.median_path_duration, ".1f"),
                         _fmt(s.median_duration_ratio, ".2f"),
                         _trunc(s.max_rho_s), _trunc(s.max_rho_beta),
                         f"{s.verified}/{s.solved}", _fmt(s.median_slope_top_speed, ".3f")))
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
        lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths)).rstrip(),
                 "  ".join("-" * w for w in widths)]
        lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
        lines.append("risks truncated to 3 decimals; t_solve and duration are medians over solved runs")
        if any(s.optimizing for s in self.summary()):
            lines.append("* optimising planner: runs to the time limit, so its time is the limit")
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (NaN stays NaN; use ``allow_nan`` or replace it)."""
        return {"name": self.name, "planners": list(self.planners), "run_count": self.run_count,
                "time_limit_s": self.time_limit, "memory_limit_mb": self.memory_limit,
                "seed": self.seed, "seeded": self.seeded, "total_time_s": self.total_time,
                "log": str(self.log_path) if self.log_path else None,
                "db": str(self.db_path) if self.db_path else None, "parameters": dict(self.parameters),
                "summary": [asdict(s) for s in self.summary()],
                "runs": [asdict(r) for r in self.records]}


def _fmt(v: float, spec: str) -> str:
    return "-" if v is None or math.isnan(v) else format(v, spec)


def _trunc(v: float, digits: int = 3) -> str:
    """A risk truncated (not rounded) to ``digits`` decimals, so that 0.9996 reads 0.999, not 1.000."""
    if v is None or math.isnan(v):
        return "-"
    if not math.isfinite(v):
        return str(v)
    q = 10 ** digits
    return f"{math.floor(v * q) / q:.{digits}f}"


# ---------------------------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------------------------


def _status_name(value: int) -> str:
    try:
        t = ob.PlannerStatus.PlannerStatusType(value)
    except ValueError:
        return f"status {value}"
    name = ob.PlannerStatus(t).asString()
    if name == "Unknown status" and value != 0:  # ABORT, INFEASIBLE have no string in 2.0.1
        name = t.name.replace("_", " ").capitalize()
    return name


def _check_planners(planners: Sequence[str]) -> tuple[str, ...]:
    if isinstance(planners, str):
        planners = [p.strip() for p in planners.split(",") if p.strip()]
    names = tuple(planners)
    if not names:
        raise ParameterError("planners: give at least one planner name; valid: " + ", ".join(planner_names()))
    for name in names:
        if not isinstance(name, str) or name not in PLANNERS:
            raise unknown_name("planner", name, planner_names())
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(f"planners: {', '.join(dup)} listed more than once")
    return names


def _source_file(terrain: Terrain) -> str | None:
    """The file the terrain was read from, if it names one (outputs may not replace it)."""
    source = str(terrain.source)
    return source if os.path.isfile(source) else None


def _slip_quantities(setup: Any, problem: Problem, dt: float, bound: float = math.nan) -> dict[str, float]:
    """The slip quantities of the setup's current solution path (empty without a path);
    ``bound``: the lower bound on any safe path's duration, for the duration ratio."""
    ss = setup.ss
    pdef = ss.getProblemDefinition()
    if not pdef.hasSolution():
        return {}
    states, controls, durations = solution_arrays(setup, ss.getSolutionPath())
    if len(controls) == 0:
        return {"path duration REAL": 0.0}
    ver = problem.verify(states, controls, durations, dt)
    traj = problem.trajectory(states, controls, durations, dt)
    gamma = np.abs(traj.gamma)
    on_slope = np.isfinite(gamma) & (gamma > RAMP_SLOPE)
    top = float(np.max(np.abs(traj.v[on_slope]))) if on_slope.any() else math.nan
    return {"max rho_s REAL": ver.max_rho_s, "max rho_beta REAL": ver.max_rho_beta,
            "path duration REAL": float(np.sum(durations)), "slope top speed REAL": top,
            "verify passed BOOLEAN": bool(ver.passed),
            "duration ratio REAL": float(np.sum(durations)) / bound if 0.0 < bound < math.inf else math.nan}


def run_benchmark(terrain: Problem | Terrain | str | os.PathLike, start: Sequence[float] | None = None,
                  goal: Sequence[float] | None = None, planners: Sequence[str] = ("RRT",), *,
                  runs: int = DEFAULT_RUNS, time_limit: float = DEFAULT_TIME_LIMIT,
                  memory_limit: float = DEFAULT_MEMORY_LIMIT, rover: Rover | None = None,
                  slip_model: SlipModel | None = None, risk: RiskModel | None = None,
                  goal_tolerance: float | None = None, propagator: str | None = None,
                  options: PlanningOptions | None = None,
                  seed: int | None = None, name: str | None = None,
                  log_path: str | os.PathLike | None = None, db_path: str | os.PathLike | None = None,
                  append_db: bool = False, verify_dt: float = DEFAULT_DT,
                  progress: Callable[[BenchmarkProgress], None] | None = None) -> BenchmarkResult:
    """Benchmark planners on one terrain, start and goal with ``ompl.tools.Benchmark``.

    Parameters
    ----------
    terrain : Problem, Terrain or path
        The whole problem (then give none of its parts), or its terrain. A Problem with declared
        input errors (``uncertainty``) is planned, verified and bounded under them, and its
        sigmas are experiment parameters of the log.
    start : (x, y, yaw)
        m, m, rad; the rover starts standing still (or a :class:`~ompl_slip.pose.Pose`, which
        carries its unit).
    goal : (x, y)
        m.
    planners : sequence of str, or a comma-separated str
        Registry names (:data:`ompl_slip.PLANNERS`), each at most once.
    runs : int
        Runs per planner (>= 1).
    time_limit : float, s
        Wall-clock limit of one run.
    memory_limit : float, MB
        OMPL's per-run memory limit (above the process's memory at the start).
    rover, slip_model, risk, goal_tolerance, propagator, options
        As for :func:`ompl_slip.plan`.
    seed : int, optional
        Makes the benchmark repeatable where OMPL allows it (module docstring).
    name : str, optional
        Experiment name, without spaces. Default ``"ompl-slip_<terrain file stem>"``.
    log_path : path, optional
        Where OMPL's benchmark log is written (None: not written).
    db_path : path, optional
        SQLite database for Planner Arena, made from the log with OMPL's reader (needs
        ``log_path``). Replaced if it exists, unless ``append_db``.
    append_db : bool
        Add this experiment to an existing database instead of replacing it.
    verify_dt : float, s
        Sampling step of the re-simulation of each path.
    progress : callable, optional
        Called with a :class:`BenchmarkProgress` before and after every run.

    Returns
    -------
    BenchmarkResult

    Raises
    ------
    UnknownNameError
        A planner or propagator name is not known (the message lists the valid ones).
    ParameterError, PlanningError
        Bad values; start or goal off the terrain or unsafe; unwritable output paths.
    """
    problem = Problem.of(terrain, start, goal, goal_tolerance=goal_tolerance, rover=rover,
                         slip_model=slip_model, risk=risk, propagator=propagator, options=options)
    if seed is not None:
        seeding.ompl_seed(seed)  # validates
    terrain, start, goal = problem.terrain, problem.start, problem.goal
    names = _check_planners(planners)
    runs = check_int_at_least("runs", runs, 1)
    time_limit = check_time_limit("time_limit", time_limit)
    memory_limit = check_positive("memory_limit", memory_limit, "MB")
    verify_dt = check_positive("verify_dt", verify_dt, "s")
    if db_path is not None and log_path is None:
        raise ParameterError("db_path needs log_path: the database is made from OMPL's log")
    checked = check_outputs({"log_path": (log_path, None), "db_path": (db_path, None)},
                            inputs={"terrain": _source_file(terrain)})
    log_path, db_path = checked.get("log_path"), checked.get("db_path")
    name = name if name is not None else f"ompl-slip_{Path(str(terrain.source)).stem}"
    if not isinstance(name, str) or not name or any(c.isspace() for c in name):
        raise ParameterError(f"name must be a non-empty string without spaces (OMPL's log reader keeps "
                             f"only its last word), got {name!r}")

    seeded = False
    if seed is not None:
        seeded = seeding.seed_ompl(seed)
        if not seeded:
            log.warning("OMPL's generator was used before in this process: native planners are not "
                        "reproducible with seed %s here (run the benchmark in a fresh process)", seed)
    seeding.mark_used()
    params = {
        "terrain TEXT": str(terrain.source), "start_x REAL": start[0], "start_y REAL": start[1],
        "start_yaw REAL": start[2], "goal_x REAL": goal[0], "goal_y REAL": goal[1],
        "goal_tolerance REAL": problem.goal_tolerance, "alpha REAL": problem.risk.alpha,
        "mass REAL": problem.rover.mass, "propagator TEXT": problem.propagator,
        "step_size REAL": problem.step_size,
        "verify_dt REAL": verify_dt, "user_seed INTEGER": -1 if seed is None else seed,
        **_error_parameters(problem.uncertainty),
    }
    with ompl_log_level():
        t0 = time.perf_counter()
        records, impls, ran = _run(problem, names, runs=runs, time_limit=time_limit,
                                   memory_limit=memory_limit, seed=seed, name=name, params=params,
                                   log_path=log_path, verify_dt=verify_dt, progress=progress)
        total = time.perf_counter() - t0
    gc.collect()  # no OMPL object may outlive the call (nanobind's leak report at exit)
    if db_path is not None:
        write_database([log_path], db_path, append=append_db)
    return BenchmarkResult(name=name, planners=names, records=tuple(records), run_count=runs,
                           time_limit=time_limit, memory_limit=memory_limit, seed=seed,
                           seeded=seeded, total_time=total, log_path=log_path, db_path=db_path,
                           parameters={k.rsplit(" ", 1)[0]: v for k, v in params.items()})


def _error_parameters(unc) -> dict[str, float]:
    """The experiment parameters of declared input errors (none for exact inputs; a slope
    raster by its largest sigma)."""
    if unc is None:
        return {}
    slope = float(np.nanmax(unc.slope, initial=0.0)) if np.ndim(unc.slope) else float(unc.slope)
    return {"slope_sigma_deg REAL": slope, "heading_sigma_deg REAL": unc.heading, "mass_sigma_kg REAL": unc.mass,
            "speed_sigma REAL": unc.speed}


def _run(problem, names, *, runs, time_limit, memory_limit, seed, name, params, log_path, verify_dt,
         progress):
    """Build the problem and the Benchmark, run it, merge the slip quantities, save the log."""
    setup = build_setup(problem, seed)
    ss = setup.ss
    bound = problem.lower_bound().seconds
    bench = ot.Benchmark(ss, name)
    for key, value in params.items():
        pname, ptype = key.rsplit(" ", 1)
        bench.addExperimentParameter(pname, ptype, str(value))
    impls, ran = [], []
    ctx = setup.context(seed)
    for pname in names:
        pl, impl = build_planner(pname, setup.si, ctx)
        if hasattr(pl, "setGoalBias"):
            pl.setGoalBias(problem.options.goal_bias)
        impls.append(impl)
        ran.append(pl.getName())
        bench.addPlanner(pl)
        log.info("benchmark: %s runs as %s (%s)", pname, pl.getName(), impl)
    del pl

    total = len(names) * runs
    cur = [-1]                                   # index of the planner running
    extra: list[list[dict]] = [[] for _ in names]  # slip quantities per planner, per run
    clock = [time.perf_counter()]

    def report(finished: bool) -> None:
        if progress is not None:
            k = cur[0]
            done = sum(len(e) for e in extra)
            progress(BenchmarkProgress(done=done, total=total, planner=names[k],
                                       run=len(extra[k]) - (1 if finished else 0), runs_per_planner=runs,
                                       elapsed=time.perf_counter() - clock[0], finished=finished))

    # Exceptions must not leave an event: nanobind turns them into a C++ exception that OMPL's
    # handlers (std::runtime_error only) do not catch, and the whole benchmark would be lost.
    def on_switch(_planner):
        cur[0] += 1
        setup.checker.unrecorded = "error"  # planning starts: every checked state must have its step

    def on_pre_run(_planner):
        try:
            report(False)
        except Exception:  # noqa: BLE001 - a progress display must not end the benchmark
            log.exception("benchmark: progress callback failed")

    def on_post_run(_planner, _run):
        try:
            q = _slip_quantities(setup, problem, verify_dt, bound)
        except Exception as exc:  # noqa: BLE001
            log.error("benchmark: %s run %d: slip quantities failed: %s", names[cur[0]],
                      len(extra[cur[0]]), exc)
            q = {}
        extra[cur[0]].append(q)
        try:
            report(True)
        except Exception:  # noqa: BLE001
            log.exception("benchmark: progress callback failed")

    bench.setPlannerSwitchEvent(on_switch)
    bench.setPreRunEvent(on_pre_run)
    bench.setPostRunEvent(on_post_run)
    req = ot.Request(float(time_limit), float(memory_limit), int(runs), 0.05, False, False, False)
    clock[0] = time.perf_counter()
    # OMPL prints the setup first, with statistics from uniform samples that no control reached
    setup.checker.unrecorded = "nominal"
    bench.benchmark(req)

    exp = bench.getRecordedExperimentData()
    planners = exp.planners
    records: list[RunRecord] = []
    recorded_runs: list[int] = []
    for k, pe in enumerate(planners):
        run_props = pe.runs
        recorded_runs.append(len(run_props))
        if len(run_props) != len(extra[k]):
            log.warning("benchmark: %s recorded %d runs but %d post-run events ran; slip quantities "
                        "are matched by order", names[k], len(run_props), len(extra[k]))
        for j, rp in enumerate(run_props):
            q = extra[k][j] if j < len(extra[k]) else {}
            for key, value in q.items():
                rp[key] = _prop_text(value)
            records.append(_record(names[k], ran[k], impls[k], j, rp.to_dict(), q))
        pe.runs = run_props
        common = pe.common  # a copy (RunProperties), written back below
        common["ompl_slip.planner"] = names[k]
        common["ompl_slip.implementation"] = impls[k]
        pe.common = common
    exp.planners = planners
    if log_path is not None:
        _save_log(bench, log_path, recorded_runs)
    del exp, planners, bench  # the Benchmark first: it holds the events (closures over the setup)
    return records, impls, ran


def _record(planner: str, planner_ran: str, impl: str, run: int, props: dict[str, str],
            q: dict[str, Any]) -> RunRecord:
    def num(key: str, default: float = math.nan) -> float:
        try:
            return float(props[key])
        except (KeyError, ValueError):
            return default

    status = int(num("status ENUM", 0))
    return RunRecord(
        planner=planner, planner_ran=planner_ran, implementation=impl, run=run,
        time=num("time REAL"), status=_status_name(status),
        solved=props.get("solved BOOLEAN") == "1",
        approximate=props.get("approximate solution BOOLEAN") == "1",
        path_duration=float(q.get("path duration REAL", math.nan)),
        max_rho_s=float(q.get("max rho_s REAL", math.nan)),
        max_rho_beta=float(q.get("max rho_beta REAL", math.nan)),
        slope_top_speed=float(q.get("slope top speed REAL", math.nan)),
        verify_passed=q.get("verify passed BOOLEAN"),
        graph_states=int(num("graph states INTEGER", 0)), memory=num("memory REAL"),
        duration_ratio=float(q.get("duration ratio REAL", math.nan)))
