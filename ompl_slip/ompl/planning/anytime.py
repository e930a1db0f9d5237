"""The improvement phase of an anytime plan (:mod:`ompl_slip.planning.anytime`), wired to the checker.

:func:`improve` takes the planner's first exact, verified solution and what is left of the
budget: it builds the candidates (the planner's path re-timed, the lower bound's route and the
routes of a lattice search over the speed cap joined by the steering function under the checker's
step check, an incumbent path given by the caller),
runs the path optimiser on the fastest with the bound's cost-to-go as its guide and
``(1 + tolerance) x bound`` as its target, and re-checks the outcome with
:meth:`PlanResult.verify`: the improved result is returned only when it passes and ends in the
goal disc; otherwise the best verified candidate, in the end the planner's own path.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import replace
from typing import Any, Sequence

import numpy as np

from ompl_slip.planning.anytime import (DESCENT_RULES, STOP_BUDGET, STOP_TOLERANCE, AnytimeOptions, bound_waypoints,
                               route_poses, seed_path)
from ompl_slip.planning.lattice import DEFAULT_LATTICE_NODES, LATTICE_DIRECTIONS_FINE, lattice_routes
from ompl_slip.safety.lower_bound import ground_speeds
from ompl_slip.ompl.checker.stepper import step_check
from ompl_slip.planning.optimize import _replay, _split, optimize_path, retime
from ompl_slip.planning.plan_result import PlanResult
from ompl_slip.planning.steering import Driven, connect, heading_speed_cap

__all__ = ["improve"]

#: Largest share of the seeds' time (``AnytimeOptions.seed_share``) the lattice's seeds take
#: before the bound's are tried (our choice: on slope15 and the DEM-like patch the lattice's seed
#: is the faster, so it goes first; the bound's keep the rest).
LATTICE_SHARE = 0.6
#: Least re-aims of a slip-aware path's legs (``OptimizeSettings.aims``; the drive's number).
SLIP_AIMS = 3
#: A slip-aware plan's improvement is counted in work, not wall-clock time, so that a seeded plan (and
#: a seeded drive, which plans with it) repeats exactly: its seeds are built whole, and the optimiser
#: makes this many shortcut attempts per second of budget (the drive's ``attempts_per_second``), at
#: most :data:`SLIP_WALL_FACTOR` x the budget of wall-clock time.
SLIP_ATTEMPTS_PER_SECOND = 50.0
SLIP_WALL_FACTOR = 4.0
#: A slip-aware plan's lattice: ``lattice_spacing`` / this (0.5 m by default: on slope15 its seed is
#: 83.5 s against 84.5 s at 1 m), 32 headings, at most this many points (the 16 headings' work at
#: :data:`~ompl_slip.planning.lattice.DEFAULT_LATTICE_NODES` points, about).
SLIP_LATTICE_REFINE = 2.0
SLIP_LATTICE_NODES = DEFAULT_LATTICE_NODES // 4

log = logging.getLogger(__name__)


def improve(result: PlanResult, setup: Any, bound: Any, *, deadline: float, t_call: float,
            options: AnytimeOptions, seed: int | None = None,
            incumbent: Sequence[np.ndarray] | None = None) -> tuple[PlanResult, dict[str, Any]]:
    """Make a solved plan faster until ``deadline`` (module docstring).

    Parameters
    ----------
    result : PlanResult
        Solved (exact and verified); a slip-aware one's legs are re-aimed (:data:`SLIP_AIMS`).
    setup : planning.Setup
        The OMPL problem it was planned on (its checker makes the step check).
    bound : LowerBound
        The problem's lower bound (finite).
    deadline, t_call : float, s
        ``time.perf_counter()`` values: when the budget ends, and when the plan began (the
        record's times count from it).
    options : AnytimeOptions
    seed : int, optional
        Seed of the optimiser's random choices.
    incumbent : (states, controls, durations), optional
        A path to improve on (a previous plan's remainder): a candidate when the step check
        still accepts it from the start and it ends in the goal disc.

    Returns
    -------
    result : PlanResult
        The best verified result (``result`` itself when nothing faster passed).
    record : dict
        ``candidates``, ``improvements``, ``history`` (from ``t_call``) and ``stop_reason`` of
        :class:`ompl_slip.planning.anytime.AnytimeRecord`, and the optimiser's shortcut ``attempts``.
    """
    problem = result.problem
    rover, h, tol = problem.rover, problem.step_size, problem.goal_tolerance
    gx, gy = problem.goal
    budget = max(0.0, deadline - t_call)
    settings = options.optimizer
    cap = heading_speed_cap(problem.terrain, rover, problem.slip_model, problem.risk)
    pricing, lattice = cap.many, {}
    counted = problem.propagator != "ideal"
    if counted:
        # a slip-aware path: its legs are re-aimed (they end short of the target, by the slip at
        # the speed chosen), and the lattice prices a move by the slipping rover's ground speed
        # along it (its slip angle turns the track away from uphill: the best climb is not the
        # commanded speed's best heading)
        settings = replace(settings, aims=max(settings.aims, SLIP_AIMS),
                           iterations=(settings.iterations if settings.iterations is not None
                                       else max(1, int(round(SLIP_ATTEMPTS_PER_SECOND * budget)))))
        pricing = ground_speeds(problem.terrain, rover=rover, slip_model=problem.slip_model, risk=problem.risk)
        lattice = dict(directions=LATTICE_DIRECTIONS_FINE, max_turn=4, max_nodes=SLIP_LATTICE_NODES)
    step = step_check(setup.si, setup.checker)
    now = time.perf_counter

    def in_goal(d: Driven) -> bool:
        return math.hypot(d.states[-1][0] - gx, d.states[-1][1] - gy) <= tol * (1.0 - 1e-9)

    def leg(q0, q1) -> Driven | None:
        return connect(q0, q1, rover=rover, step_size=h, step=step, cap=cap, settings=settings.drive,
                       candidates=settings.candidates, aims=settings.aims, reach=settings.reach)

    history = [(now() - t_call, result.duration)]
    candidates: list[tuple[str, Driven]] = []
    re = retime(result.states, result.controls, result.durations, rover=rover, step_size=h, step=step, cap=cap,
                settings=settings.drive)
    if re is not None and in_goal(re) and re.duration < result.duration:
        candidates.append(("planner", re))
    else:
        candidates.append(("planner", Driven(result.states, result.controls, result.durations)))
    if incumbent is not None:
        states, controls, durations = (np.asarray(a, float) for a in incumbent)
        c, d = _split(controls.reshape(-1, 2), durations.reshape(-1), h)
        st = _replay(problem.start, c, d, step) if len(d) else None
        if st is not None and in_goal(Driven(st, c, d)):
            candidates.append(("incumbent", Driven(st, c, d)))
        else:
            log.info("anytime: the incumbent is no longer accepted from the start; not a candidate")
    if options.seed_share > 0.0:
        seed_end = min(deadline, now() + options.seed_share * budget) if not counted else math.inf
        # the lattice's routes first, within 60 % of the seeds' share; then the bound's routes
        lattice_end = min(seed_end, now() + LATTICE_SHARE * options.seed_share * budget)
        if counted:                                   # built whole: the same seeds on any machine
            lattice_end = math.inf
        seeds = []
        if options.lattice_routes and now() < lattice_end:
            routes = lattice_routes(pricing, problem.terrain.bounds, problem.start, problem.goal, tol, rover=rover,
                                    spacing=options.lattice_spacing / (SLIP_LATTICE_REFINE if counted else 1.0),
                                    routes=options.lattice_routes, corridor=options.lattice_corridor,
                                    penalty=options.lattice_penalty, **lattice)
            for pts, _ in routes:
                for spacing in options.waypoint_spacings:
                    if now() > lattice_end:
                        break
                    wps = route_poses(pts, problem.goal, tol, spacing)
                    s = seed_path(problem.start, wps, leg, deadline=lambda: now() > lattice_end) if wps is not None else None
                    if s is not None and in_goal(s):
                        seeds.append(s)
            if seeds:
                candidates.append(("lattice seed", min(seeds, key=lambda d: d.duration)))
        seeds = []
        for rule in DESCENT_RULES:
            for spacing in options.waypoint_spacings:
                if now() > seed_end:
                    break
                wps = bound_waypoints(bound.field, problem.terrain.origin, problem.terrain.cell_size, problem.start,
                                      problem.goal, tol, spacing, rule)
                s = seed_path(problem.start, wps, leg, deadline=lambda: now() > seed_end) if wps is not None else None
                if s is not None and in_goal(s):
                    seeds.append(s)
        if seeds:
            candidates.append(("bound seed", min(seeds, key=lambda d: d.duration)))
        else:
            log.info("anytime: no seed along the bound's route within its share of the budget")
    best_name, best = min(candidates, key=lambda c: c[1].duration)
    history.append((now() - t_call, min(result.duration, best.duration)))
    target = (1.0 + options.tolerance) * bound.seconds
    t_opt = now()
    path, stats = optimize_path(best.states, best.controls, best.durations, rover=rover, step_size=h, step=step,
                                cap=cap, goal=problem.goal, goal_tolerance=tol,
                                budget=max(0.0, deadline - t_opt) if not counted else SLIP_WALL_FACTOR * budget,
                                seed=seed, settings=settings, cost_to_go=bound.cost_to_go, target=target)
    history.extend((t_opt - t_call + t, d) for t, d in stats.history)
    # the checker's objects are not needed past here (leg's closure holds step): release them
    step = setup = leg = None
    record = dict(candidates=tuple((n, float(c.duration)) for n, c in candidates), improvements=stats.accepted,
                  attempts=stats.attempts)
    tried = [path] if path is not None else []
    tried += [c for n, c in sorted(candidates, key=lambda c: c[1].duration)]
    for path in tried:
        if not path.duration < result.duration:
            break
        candidate = replace(result, states=path.states, controls=path.controls, durations=path.durations)
        ver = candidate.verify()
        if ver.passed and candidate.goal_distance <= tol * (1.0 + 1e-9):
            best_duration = candidate.duration
            stop = STOP_TOLERANCE if best_duration <= target else STOP_BUDGET
            history = _running_min(history, best_duration)
            return candidate, dict(record, history=tuple(history), stop_reason=stop)
        log.error("anytime: an improved path failed re-simulation (max rho_s %.4f, max rho_beta %.4f, goal "
                  "distance %.3f m); trying the next", ver.max_rho_s, ver.max_rho_beta, candidate.goal_distance)
    stop = STOP_TOLERANCE if result.duration <= target else STOP_BUDGET
    return result, dict(record, improvements=0, history=tuple(_running_min(history[:1], result.duration)),
                        stop_reason=stop)


def _running_min(history: list[tuple[float, float]], final: float) -> list[tuple[float, float]]:
    """The best duration over time (points where it fell), ending at the returned ``final``."""
    out: list[tuple[float, float]] = []
    for t, d in history:
        d = max(d, final)
        if not out or d < out[-1][1] - 1e-12:
            out.append((float(t), float(d)))
    return out
