"""``ompl_slip.plan``: risk-constrained kinodynamic planning over a terrain, one call.

Builds the OMPL problem (SE2 state space over the terrain's bounds, the rover's wheel-speed
control space, the slip-risk validity checker and propagator, a position goal), runs a planner
from the registry, and returns a :class:`~ompl_slip.planning.plan_result.PlanResult` holding no OMPL
object. Every exact solution is re-simulated independently (:meth:`PlanResult.verify`) before
it is reported as solved.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import math
import os
import time
from dataclasses import replace
from typing import Any, Callable, Sequence

import numpy as np
from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from ompl_slip.planning.anytime import (STOP_FIRST, STOP_NONE, STOP_UNREACHABLE, UNREACHABLE,
                               UNREACHABLE_MESSAGE, AnytimeOptions, AnytimeRecord)
from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.ompl.planning import interrupts, seeding
from ompl_slip.ompl.planning.registry import PLANNERS, build_planner
# build_setup and its types live in ompl_slip.ompl.planning.setup (re-exported here, the public place)
from ompl_slip.ompl.planning.setup import PositionGoal, Setup, build_setup, path_arrays, solution_arrays
from ompl_slip.planning.plan_result import PlanResult
from ompl_slip.planning.problem import DEFAULT_GOAL_TOLERANCE, PlanningOptions, Problem
from ompl_slip.models.risk import RiskModel
from ompl_slip.motion.rover import Rover
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.validation import check_time_limit

__all__ = ["AnytimeOptions", "DEFAULT_GOAL_TOLERANCE", "DEFAULT_TIME_LIMIT", "PlanningOptions", "PositionGoal",
           "Problem", "Setup", "build_setup", "path_arrays", "plan", "solution_arrays", "planner_label", "run_isolated"]

log = logging.getLogger(__name__)

#: Default time limit of one plan (s): the budget of the anytime phases (:mod:`ompl_slip.planning.anytime`).
DEFAULT_TIME_LIMIT = 10.0


@contextlib.contextmanager
def ompl_log_level():
    """OMPL's console output follows this package's logger (INFO shows OMPL's Info lines)."""
    before = ou.getLogLevel()
    level = logging.getLogger("ompl_slip").getEffectiveLevel()
    ou.setLogLevel(ou.LOG_DEBUG if level <= logging.DEBUG else ou.LOG_INFO if level <= logging.INFO else ou.LOG_WARN)
    try:
        yield
    finally:
        ou.setLogLevel(before)


def plan(terrain: Problem | Terrain | str | os.PathLike, start: Sequence[float] | None = None,
         goal: Sequence[float] | None = None, planner: str | Callable[[Any], Any] = "RRT", *,
         rover: Rover | None = None, slip_model: SlipModel | None = None, risk: RiskModel | None = None,
         time_limit: float = DEFAULT_TIME_LIMIT, goal_tolerance: float | None = None,
         seed: int | None = None, propagator: str | None = None, options: PlanningOptions | None = None,
         isolate: bool | str = "auto", optimize: float = 0.0, uncertainty: Any = None,
         first_solution: bool | None = None, anytime: AnytimeOptions | None = None,
         incumbent: Sequence[np.ndarray] | None = None) -> PlanResult:
    """Plan a risk-constrained kinodynamic path for the rover over a terrain.

    ``plan(problem, planner=...)`` solves a :class:`~ompl_slip.planning.problem.Problem`;
    ``plan(terrain, start, goal, ...)`` makes the Problem from its parts first.

    Parameters
    ----------
    terrain : Problem, Terrain or path
        The whole problem (then give none of its parts below), a terrain, or a mesh/DEM file
        for :meth:`Terrain.load`.
    start : (x, y, yaw)
        Start pose in m, m, rad; the rover starts standing still. A :class:`~ompl_slip.pose.Pose`
        carries its unit (a scenario's start is in degrees and is passed as it is).
    goal : (x, y)
        Goal position in m (two values: the goal heading is free, as in the paper).
    planner : str or callable
        A name from :data:`ompl_slip.PLANNERS` (``RRT`` is the paper's Algorithm 1), or
        ``factory(si) -> ompl.base.Planner``.
    rover : Rover, optional
        Default: the paper's rover (r = 0.168 m, d = 0.5 m, 50 kg, 0.3 m/s top speed).
    slip_model : SlipModel, optional
        Default: Table 2, m0 = 60 kg, 20 deg domain.
    risk : RiskModel, optional
        Default: Table 3, alpha = 0.7.
    time_limit : float, s
        Wall-clock budget of the plan (> 0): the lower bound, the planner's first solution,
        then improvement until the budget is used or the path is within a tolerance of the bound
        (:mod:`ompl_slip.planning.anytime`). With ``first_solution=True``: the planner's time limit.
    goal_tolerance : float, m
        Radius of the goal disc (> 0; default :data:`~ompl_slip.planning.problem.DEFAULT_GOAL_TOLERANCE`
        = 0.5 m, our choice: the paper gives none).
    seed : int, optional
        Makes the run reproducible: same seed, same inputs, same result. Native OMPL planners
        draw from OMPL's process-wide generator, which can be seeded once per process, so a
        seeded native run happens in a fresh worker process unless this process's generator
        is still untouched (see ``isolate``). This package's Python planners are reproducible
        in-process.
    propagator : {"ideal", "slip"}, optional
        ``"ideal"`` (default): Eq. 14 (the paper's). ``"slip"``: slip-aware motion (forward speed
        reduced by 1 - s, downhill drift from beta) so the plan predicts where the rover goes.
    options : PlanningOptions, optional
        Step size, control durations, nearest-neighbour metric, objective, ...
    isolate : bool or "auto"
        Run the plan in a fresh worker process. "auto": only when needed for a seeded run.
    optimize : float, s
        The former explicit split (kept working): the planner gets ``time_limit`` for its first
        solution, then the improvement phase gets exactly this many more seconds. 0 (default):
        one budget, ``time_limit``, split by the anytime phases. Needs ``propagator="ideal"``.
        ``result.optimization`` reports the optimiser's durations.
    uncertainty : InputUncertainty, optional
        Declared errors of the slope, heading, mass and wheel speed: the check takes the CVaR
        over them (:mod:`ompl_slip.safety.uncertainty`). Default: exact inputs.
    first_solution : bool, optional
        True: the paper's Algorithm 1, the planner's first exact solution as it is, no
        improvement (shorthand for ``anytime=AnytimeOptions(first_solution=True)``). Default:
        ``anytime``'s (False: the budget buys the best path found within it).
    anytime : AnytimeOptions, optional
        How the budget is spent: the early stop's tolerance to the bound (default 5 %), the
        seed search's share, the optimiser's settings (:class:`ompl_slip.planning.anytime.AnytimeOptions`).
    incumbent : (states, controls, durations), optional
        A path from the start to the goal to improve on (e.g. the rest of a previous plan): a
        candidate of the improvement phase when the step check still accepts it.

    Returns
    -------
    PlanResult
        ``solved`` is True only for an exact solution that passed :meth:`PlanResult.verify`.
        No solution within the time limit is a result whose status says so, not an error; nor is
        an unreachable goal (status :data:`ompl_slip.planning.anytime.UNREACHABLE`, returned at once).
        ``result.anytime`` records what the budget bought (:class:`~ompl_slip.planning.anytime.AnytimeRecord`).

    Raises
    ------
    PlanningError
        Start or goal off the terrain or out of bounds, unsafe start, untraversable goal.
    ParameterError, UnknownNameError
        Bad argument values, unknown planner or propagator names.
    """
    problem = Problem.of(terrain, start, goal, goal_tolerance=goal_tolerance, rover=rover,
                         slip_model=slip_model, risk=risk, propagator=propagator, options=options,
                         uncertainty=uncertainty)
    if seed is not None:
        seeding.ompl_seed(seed)  # validates
    time_limit = check_time_limit("time_limit", time_limit)
    optimize = check_time_limit("optimize", optimize, zero=True)
    if optimize > 0.0 and problem.propagator != "ideal":
        raise ParameterError("optimize needs propagator='ideal' (a slip-aware path's arcs change with its "
                             f"speed), got propagator={problem.propagator!r}")
    anytime = anytime if anytime is not None else AnytimeOptions()
    if not isinstance(anytime, AnytimeOptions):
        raise ParameterError(f"anytime must be an AnytimeOptions, got {type(anytime).__name__}")
    if first_solution is not None:
        if not isinstance(first_solution, bool):
            raise ParameterError(f"first_solution must be True or False, got {first_solution!r}")
        anytime = replace(anytime, first_solution=first_solution)
    if anytime.first_solution and optimize > 0.0:
        raise ParameterError("first_solution=True keeps the planner's first path: it cannot take optimize > 0")
    if isinstance(planner, str) and planner not in PLANNERS:
        raise unknown_name("planner", planner, tuple(PLANNERS))
    if isolate not in (True, False, "auto"):
        raise ParameterError(f"isolate must be True, False or 'auto', got {isolate!r}")
    args = dict(problem=problem, planner=planner, time_limit=time_limit, seed=seed, optimize=optimize,
                anytime=anytime, incumbent=incumbent)
    if isolate == "auto":
        isolate = seed is not None and _draws_ompl_rng(planner) and not seeding.fresh()
    if isolate:
        return run_isolated(args)
    with ompl_log_level():
        result = _plan_here(**args)
    gc.collect()  # release OMPL objects now: none may outlive the script (nanobind leak report)
    return result


def _draws_ompl_rng(planner: Any) -> bool:
    """Whether the planner will draw from OMPL's generator (native or user-built planners)."""
    if not isinstance(planner, str):
        return True
    spec = PLANNERS[planner]
    if spec.native is None:
        return False
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0.0)
    b.setHigh(1.0)
    space.setBounds(b)
    si = oc.SpaceInformation(space, oc.RealVectorControlSpace(space, 2))
    return bool(spec.native_works(si))


def _worker(args: dict) -> PlanResult:
    return plan(args["problem"], planner=args["planner"], time_limit=args["time_limit"], seed=args["seed"],
                isolate=False, optimize=args.get("optimize", 0.0), anytime=args.get("anytime"),
                incumbent=args.get("incumbent"))


def run_isolated(args: dict) -> PlanResult:
    """Run :func:`plan` with ``args`` in a fresh Python process and return its result."""
    from ompl_slip.ompl.planning.isolation import WorkerError, call_in_fresh_process

    try:
        return call_in_fresh_process("ompl_slip.ompl.planning.solve", "_worker", args)
    except WorkerError as exc:
        raise ParameterError(f"cannot run this plan in a fresh process ({exc}); pass a module-level "
                             f"planner factory, or seed=None, or isolate=False") from None


def _plan_here(*, problem: Problem, planner, time_limit: float, seed: int | None,
               optimize: float = 0.0, anytime: AnytimeOptions | None = None,
               incumbent: Sequence[np.ndarray] | None = None) -> PlanResult:
    anytime = anytime if anytime is not None else AnytimeOptions()
    t_call = time.perf_counter()
    # seed OMPL's generator before any OMPL object that may draw a seed from it exists
    if seed is not None and _draws_ompl_rng(planner) and not seeding.seed_ompl(seed):
        log.warning("OMPL's generator was used before in this process: seed %s is not reproducible "
                    "here (use isolate=True)", seed)
    seeding.mark_used()
    setup = build_setup(problem, seed)        # refuses an unsafe start or an untraversable goal first
    t_bound = time.perf_counter()
    bound = problem.lower_bound(cached_only=True)
    if bound is None:
        bound = problem.lower_bound()
    bound_time = time.perf_counter() - t_bound
    record = AnytimeRecord(budget_s=time_limit + optimize, bound_s=bound.seconds, bound_time_s=bound_time,
                           tolerance=anytime.tolerance)
    if bound.seconds == math.inf:       # no chain of traversable cells reaches the goal: say so at once
        del setup
        return _unreachable(problem, planner, seed, replace(record, elapsed_s=time.perf_counter() - t_call))
    ss = setup.ss
    pl, implementation = build_planner(planner, setup.si, setup.context(seed))
    if hasattr(pl, "setGoalBias"):
        pl.setGoalBias(problem.options.goal_bias)
    ss.setPlanner(pl)
    ss.setup()

    # Algorithm 1, the explicit split and the slip propagator (its improvement is counted in work,
    # not time) give the planner the whole time limit; the anytime default gives it what setup and
    # bound left
    whole = anytime.first_solution or optimize > 0.0 or problem.propagator != "ideal"
    solve_limit = time_limit if whole else max(time_limit - (time.perf_counter() - t_call),
                                               anytime.min_solve_share * time_limit)
    t0 = time.perf_counter()
    status = interrupts.solve(ss, max(solve_limit, 1e-3))   # Ctrl-C stops the planner, then raises
    solve_time = time.perf_counter() - t0
    pdef = ss.getProblemDefinition()
    exact = bool(pdef.hasExactSolution())
    if exact:
        status_name = "Exact solution"
    elif pdef.hasApproximateSolution():
        status_name = "Approximate solution"
    else:
        status_name = status.asString()
    states, controls, durations = np.empty((0, 3)), np.empty((0, 2)), np.empty(0)
    if pdef.hasSolution():
        states, controls, durations = solution_arrays(setup, ss.getSolutionPath())
    planner_ran = pl.getName()
    del pl, ss, pdef, status

    result = PlanResult(
        problem=problem, status=status_name, solved=False, planner=planner_label(planner),
        planner_ran=planner_ran, implementation=implementation, solve_time=solve_time,
        states=states, controls=controls, durations=durations, seed=seed, lower_bound_s=bound.seconds)
    elapsed = time.perf_counter() - t_call
    if not exact:
        del setup
        return replace(result, message=f"no exact solution within {time_limit:g} s",
                       anytime=replace(record, stop_reason=STOP_NONE, elapsed_s=elapsed))
    goal_distance, goal_tolerance = result.goal_distance, problem.goal_tolerance
    if goal_distance > goal_tolerance * (1.0 + 1e-9):
        del setup
        log.error("%s reported an exact solution %.3f m from the goal (tolerance %.3f m)",
                  planner_ran, goal_distance, goal_tolerance)
        return replace(result, status="Exact solution (goal check failed)",
                       message=f"the path ends {goal_distance:.3f} m from the goal",
                       anytime=replace(record, stop_reason=STOP_NONE, elapsed_s=elapsed))
    ver = result.verify()
    if not ver.passed:
        del setup
        log.error("%s: exact solution failed re-simulation: max rho_s %.4f, max rho_beta %.4f, "
                  "%d samples off the model's domain", planner_ran, ver.max_rho_s, ver.max_rho_beta,
                  ver.off_domain_samples)
        return replace(result, status="Exact solution (failed verification)",
                       message=f"re-simulation found max rho_s {ver.max_rho_s:.4f}, "
                               f"max rho_beta {ver.max_rho_beta:.4f}",
                       anytime=replace(record, stop_reason=STOP_NONE, elapsed_s=time.perf_counter() - t_call))
    result = replace(result, solved=True)
    t_first = time.perf_counter() - t_call
    record = replace(record, time_to_first_s=t_first, first_duration_s=result.duration,
                     final_duration_s=result.duration, history=((t_first, result.duration),))
    if anytime.first_solution:
        del setup
        return replace(result, anytime=replace(record, stop_reason=STOP_FIRST, elapsed_s=t_first))
    from ompl_slip.ompl.planning.anytime import improve

    deadline = (time.perf_counter() + optimize) if optimize > 0.0 else t_call + time_limit
    before = result.duration
    improved, done = improve(result, setup, bound, deadline=deadline, t_call=t_call, options=anytime,
                             seed=seed, incumbent=incumbent)
    del setup
    elapsed = time.perf_counter() - t_call
    attempts = done.pop("attempts")
    record = replace(record, final_duration_s=improved.duration, elapsed_s=elapsed, **done)
    optimization = {"duration_before_s": before, "duration_retimed_s": done["candidates"][0][1],
                    "duration_after_s": improved.duration, "attempts": attempts,
                    "accepted": record.improvements, "time_s": elapsed - t_first}
    return replace(improved, anytime=record, optimization=optimization)


def _unreachable(problem: Problem, planner, seed: int | None, record: AnytimeRecord) -> PlanResult:
    """The result of a problem whose lower bound is infinite: no planner ran, no budget spent."""
    return PlanResult(problem=problem, status=UNREACHABLE, solved=False, planner=planner_label(planner),
                      planner_ran="none", implementation="none", solve_time=0.0, states=np.empty((0, 3)),
                      controls=np.empty((0, 2)), durations=np.empty(0), seed=seed, message=UNREACHABLE_MESSAGE,
                      lower_bound_s=math.inf, anytime=replace(record, stop_reason=STOP_UNREACHABLE))


def planner_label(planner: str | Callable[[Any], Any]) -> str:
    """The name a result reports for the planner asked for (a registry name or a factory's name)."""
    return planner if isinstance(planner, str) else getattr(planner, "__name__", "custom")
