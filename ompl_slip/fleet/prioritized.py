"""Prioritised planning of a fleet: each leg alone, tight; then the rovers in priority order,
each scheduled in time around the ones before it; re-ordering when one cannot be.

Two stages (docs/fleet.md says why and what each costs):

1. **Alone** (:func:`plan_alone`): every rover's legs in order, each a single-rover
   :func:`ompl_slip.plan` at the leg's mass from where the previous leg ended, with the spec's
   planner, budget and path optimiser, and its certified lower bound. Each leg runs in a fresh
   process (OMPL's generator is seeded once per process), rovers in parallel on ``workers``
   threads. Every leg is an exact solution verified on the source before it is used.
2. **In time** (:func:`coordinate`): rovers in priority order (default: the longest chain alone
   first), each one's whole chain scheduled stop-and-go around the space-time reservations of the
   rovers before it (:func:`ompl_slip.fleet.reservations.earliest_schedule`); a scheduled rover
   becomes a reservation, standing at its last goal forever once done. The paths are kept: a
   stand is a zero-speed control, safe wherever the rover stands (its risk at zero speed is
   checked at every sample, and is 0.451 / 0.181 on every slope of the default model's domain:
   docs/fleet.md). When a rover cannot be scheduled (its start is swept by an earlier rover
   before it can leave, or an earlier rover stands for good on its way) it moves to the front of
   the order and the schedule starts again, up to ``max_reorders`` times.
3. **Around reserved places** (:func:`plan_fleet`), when no order works: the blocked rover's legs
   are planned alone again on the site with holes where finished rovers stand on its way
   (:func:`holed_terrain`), or the rovers that shut it in where it stood are planned again around
   that place; then stage 2 again, up to ``max_replans`` times.

Stands change no arc, so a leg with stands is still the exact, verified solution it was alone
(:func:`ompl_slip.fleet.verify.verify_fleet` re-checks it). Pure numpy but for the planning of
the legs alone (which runs :func:`ompl_slip.plan` in fresh processes).
"""

from __future__ import annotations

import logging
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ompl_slip.errors import OmplSlipError, PlanningError
from ompl_slip.fleet.reservations import (Reservations, clearance, earliest_schedule, grid_samples,
                                          insert_waits)
from ompl_slip.fleet.result import FleetLeg, FleetPlan, RoverPlan
from ompl_slip.fleet.spec import FleetSpec
from ompl_slip.planning.problem import Problem
from ompl_slip.motion.rover import Rover
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.motion.trajectory import evaluate

__all__ = ["AloneLeg", "DEFAULT_ATTEMPTS", "DEFAULT_WORKERS", "LegNotSolved", "Unschedulable", "coordinate",
           "holed_terrain", "plan_alone", "plan_fleet", "standing_risk"]

log = logging.getLogger(__name__)

#: Threads (each driving one fresh planning process) of :func:`plan_alone`: the machine's cores, at most 2.
DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))
#: Seeds tried per leg alone before the fleet is refused (seed, seed + 500, ...).
DEFAULT_ATTEMPTS = 3


@dataclass(frozen=True, eq=False)
class AloneLeg:
    """One leg planned alone: its verified path (a plan's arrays), lower bound (s), seed, planner."""

    mass: float
    cargo: float
    states: np.ndarray
    controls: np.ndarray
    durations: np.ndarray
    lower_bound_s: float
    seed: int
    planner: str
    wall_s: float
    status: str = "Exact solution"

    @property
    def duration(self) -> float:
        return float(np.sum(self.durations))


class LegNotSolved(PlanningError):
    """A leg without an exact, verified solution alone in the seeds tried (names the rover and leg)."""


def _plan_leg(args: dict) -> tuple:
    """In a fresh process: one leg's lower bound (of the real site), then the leg planned alone
    unless the bound proves that no safe path exists."""
    import math

    from ompl_slip.ompl.planning.solve import plan

    bound = (args.get("bound_problem") or args["problem"]).lower_bound().seconds
    if math.isinf(bound):
        empty = (np.empty((0, 3)), np.empty((0, 2)), np.empty(0))
        return (False, "No solution", "no safe path exists at this mass (the certified lower bound is infinite)",
                *empty, bound, "")
    r = plan(args["problem"], planner=args["planner"], time_limit=args["time_limit"], seed=args["seed"],
             optimize=args["optimize"], first_solution=args.get("first_solution", False), isolate=False)
    return r.solved, r.status, r.message, r.states, r.controls, r.durations, bound, r.planner_ran


def _plan_chain(spec: FleetSpec, i: int, attempts: int, *, first: int = 0, start=None,
                avoid: Sequence[Sequence[float]] = (), stop: threading.Event | None = None) -> list[AloneLeg]:
    """Rover ``i``'s legs from leg ``first`` (from ``start``, default its start) planned alone;
    with ``avoid``, on a terrain without ground within the clearance of those points (plus half a
    cell's diagonal), bounds still from the real site."""
    from dataclasses import replace

    from ompl_slip.ompl.planning.isolation import call_in_fresh_process

    rover = spec.rovers[i]
    start = rover.start if start is None else start
    legs = []
    holed = None
    if avoid:
        radius = clearance(spec.separation, Rover().max_speed, spec.grid_dt) + spec.terrain.cell_size * 0.75
        holed = holed_terrain(spec.terrain, avoid, radius)
    for k in range(first, len(rover.legs)):
        problem = spec.problem(rover, k, start)
        if holed is not None:
            try:
                problem = replace(problem, terrain=holed)
            except PlanningError:
                raise PlanningError(f"rover {rover.name!r} leg {k + 1}: cannot re-plan around the rovers standing "
                                    f"for good on its way: its start or goal is within their clearance") from None
        why = ""
        for a in range(attempts):
            if stop is not None and stop.is_set():
                raise PlanningError(f"rover {rover.name!r} leg {k + 1}: not planned (the fleet's planning stopped)")
            seed = spec.leg_seed(i, k) + 500 * a
            w0 = time.perf_counter()
            try:
                solved, status, message, states, controls, durations, bound, ran = call_in_fresh_process(
                    __name__, "_plan_leg", dict(problem=problem, planner=spec.planner, time_limit=spec.time_limit,
                                                seed=seed, optimize=spec.optimize,
                                                first_solution=spec.first_solution, bound_problem=(
                                                    None if holed is None else spec.problem(rover, k, start))))
            except OmplSlipError as exc:        # an unsafe start, an untraversable goal: name the leg
                raise type(exc)(f"rover {rover.name!r} leg {k + 1}: {exc}") from None
            wall = time.perf_counter() - w0
            if solved:
                break
            why = f"{status}: {message}" if message else status
            log.info("rover %r leg %d seed %d: %s", rover.name, k + 1, seed, why)
            if bound == float("inf"):
                raise LegNotSolved(f"rover {rover.name!r} leg {k + 1}: {message}")
        else:
            raise LegNotSolved(f"rover {rover.name!r} leg {k + 1}: no exact verified solution alone at "
                                f"{rover.leg_mass(k):g} kg in {attempts} seeds ({why}); raise time_limit")
        label = ran + ("+opt" if spec.optimize > 0 else "")
        legs.append(AloneLeg(rover.leg_mass(k), rover.legs[k].cargo, np.asarray(states), np.asarray(controls),
                             np.asarray(durations), float(bound), seed, label, wall, status))
        log.info("rover %r leg %d alone: %.1f s (bound %.1f s), %.1f s wall", rover.name, k + 1,
                 legs[-1].duration, bound, wall)
        start = tuple(float(v) for v in states[-1])
    return legs


def plan_alone(spec: FleetSpec, *, workers: int = DEFAULT_WORKERS,
               attempts: int = DEFAULT_ATTEMPTS) -> list[list[AloneLeg]]:
    """Every rover's legs planned alone (module docstring, stage 1), in the spec's rover order.

    Raises
    ------
    PlanningError
        A leg without an exact, verified solution in ``attempts`` seeds (names the rover and leg).
    """
    stop = threading.Event()            # set on an error or Ctrl-C here: no thread starts another leg
    pool = ThreadPoolExecutor(max_workers=max(1, int(workers)))
    try:
        futures = [pool.submit(_plan_chain, spec, i, attempts, stop=stop) for i in range(len(spec.rovers))]
        return [f.result() for f in futures]
    except BaseException:
        stop.set()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def standing_risk(problem: Problem, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """rho(R_s), rho(R_beta) of the problem's rover standing (zero wheel speeds) at ``poses``
    ((n, 3): x m, y m, yaw rad), on the terrain's source surface; inf off the model's domain."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    z = np.zeros(len(poses))
    samples = {"t": z, "x": poses[:, 0], "y": poses[:, 1], "yaw": poses[:, 2],
               "segment": np.zeros(len(poses), dtype=np.int64), "vx": z, "vy": z}
    traj = evaluate(problem.terrain, problem.rover, problem.slip_model, problem.risk, samples, np.zeros((1, 2)),
                    problem.uncertainty)
    return traj.rho_s, traj.rho_beta


@dataclass(frozen=True, eq=False)
class _Chain:
    """A rover's legs as one chain of grid samples."""

    xy: np.ndarray          # (N, 2) positions
    wait_ok: np.ndarray     # (N,) may stand there
    first: list[int]        # first sample of each leg
    tau: list[np.ndarray]   # path times of each leg's samples


def _chain(spec: FleetSpec, i: int, legs: Sequence[AloneLeg]) -> _Chain:
    rover = spec.rovers[i]
    dt = spec.grid_dt
    xy, ok, first, taus = [], [], [], []
    n = 0
    for k, leg in enumerate(legs):
        tau, poses = grid_samples(leg.states[0], leg.controls, leg.durations, Rover().with_mass(leg.mass), dt)
        problem = spec.problem(rover, k, tuple(leg.states[0]))
        rs, rb = standing_risk(problem, poses)
        safe = np.isfinite(rs) & np.isfinite(rb) & (rs < 1.0) & (rb < 1.0)
        if k == 0:
            xy.append(poses[:, :2]); ok.append(safe); first.append(0)
            n = len(poses)
        else:                                   # the previous leg's last sample is this leg's first
            ok[-1][-1] &= safe[0]
            xy.append(poses[1:, :2]); ok.append(safe[1:]); first.append(n - 1)
            n += len(poses) - 1
        taus.append(tau)
    return _Chain(np.vstack(xy), np.concatenate(ok), first, taus)


class Unschedulable(PlanningError):
    """No priority order within the re-orderings schedules every rover (names the rover and why).

    Attributes
    ----------
    rover : str
        The rover that could not be scheduled last.
    stands : dict
        name -> (x, y) m: final standing positions of rovers before it that block its path.
    first_blocked_leg : int
        Its first leg (0-based) whose path such a stand blocks (-1: none).
    blockers : tuple of str
        When it was shut in (no stand in the way): the rovers around it then.
    at : (x, y) or None
        Where it was shut in (the farthest sample of its path it could reach), m.
    """

    def __init__(self, message: str, rover: str, stands: dict, first_blocked_leg: int,
                 blockers: tuple = (), at: tuple | None = None) -> None:
        super().__init__(message)
        self.rover, self.stands, self.first_blocked_leg = rover, stands, first_blocked_leg
        self.blockers, self.at = blockers, at


def coordinate(spec: FleetSpec, alone: Sequence[Sequence[AloneLeg]], *, order: Sequence[str] | None = None,
               max_reorders: int | None = None) -> FleetPlan:
    """Schedule the legs planned alone in time (module docstring, stage 2).

    Parameters
    ----------
    spec : FleetSpec
    alone : list of lists of AloneLeg
        :func:`plan_alone`'s result.
    order : sequence of str, optional
        Priority order by rover name (default: the longest chain alone first).
    max_reorders : int, optional
        Re-orderings tried when a rover cannot be scheduled (default: twice the number of rovers).

    Raises
    ------
    Unschedulable
        No order found within ``max_reorders`` (names the rover that could not be scheduled, and why).
    """
    t_start = time.perf_counter()
    names = [r.name for r in spec.rovers]
    by_name = {r.name: i for i, r in enumerate(spec.rovers)}
    if order is None:
        order = sorted(names, key=lambda n: -sum(leg.duration for leg in alone[by_name[n]]))
    order = list(order)
    if sorted(order) != sorted(names):
        raise PlanningError(f"order must list every rover once ({', '.join(names)}), got {', '.join(order)}")
    max_reorders = 2 * len(names) if max_reorders is None else int(max_reorders)
    v_max = Rover().max_speed
    clear = clearance(spec.separation, v_max, spec.grid_dt)
    chains = [_chain(spec, i, alone[i]) for i in range(len(names))]
    for i, c in enumerate(chains):
        if not (c.wait_ok[0] and c.wait_ok[-1]):
            raise PlanningError(f"rover {names[i]!r}: standing at its start or its last goal has risk >= 1 "
                                f"(docs/fleet.md)")
    tried = {tuple(order)}
    reorders = 0
    while True:
        res = Reservations(clear)
        schedules: dict[str, np.ndarray] = {}
        failed = None
        for name in order:
            c = chains[by_name[name]]
            sched = earliest_schedule(c.xy, c.wait_ok, res)
            if sched.index is None:
                failed = (name, sched)
                break
            schedules[name] = sched.index
            res.add(name, c.xy[sched.index])
        if failed is None:
            break
        name, sched = failed
        before = order[:order.index(name)]
        log.info("rover %r cannot be scheduled after %s: %s", name, ", ".join(before), sched.reason)
        new = [name] + [n for n in order if n != name]
        if reorders >= max_reorders or tuple(new) in tried:
            c = chains[by_name[name]]
            leg = -1 if sched.first_blocked < 0 else int(np.searchsorted(c.first, sched.first_blocked, "right") - 1)
            blockers = f" (the last stands of {', '.join(sched.stands)} are on its way)" if sched.stands else ""
            raise Unschedulable(f"rover {name!r}: no schedule around {', '.join(before) or 'none'}: {sched.reason}"
                                f"{blockers}; {reorders} re-orderings tried", name,
                                {n: tuple(res.tracks[n][-1]) for n in sched.stands}, leg, sched.blockers,
                                tuple(c.xy[max(sched.reached, 0)]))
        tried.add(tuple(new))
        order = new
        reorders += 1
    rovers = tuple(_rover_plan(spec, by_name[n], alone[by_name[n]], chains[by_name[n]], schedules[n])
                   for n in names)
    stats = {"coordinate_s": time.perf_counter() - t_start, "reorders": reorders, "clearance_m": clear,
             "grid_dt_s": spec.grid_dt, "v_max_m_s": v_max}
    return FleetPlan(spec=spec, rovers=rovers, order=tuple(order), stats=stats)


def _rover_plan(spec: FleetSpec, i: int, alone: Sequence[AloneLeg], chain: _Chain, index: np.ndarray) -> RoverPlan:
    dt = spec.grid_dt
    counts = np.bincount(index, minlength=len(chain.xy))
    legs = []
    for k, leg in enumerate(alone):
        a = chain.first[k]
        b = a + len(chain.tau[k]) - 1
        at_a = np.flatnonzero(index == a)
        t0 = float(at_a[-1] if b > a else at_a[0]) * dt
        waits = [(chain.tau[k][j - a], (counts[j] - 1) * dt) for j in range(a + 1, b) if counts[j] > 1]
        states, controls, durations = insert_waits(leg.states, leg.controls, leg.durations,
                                                   Rover().with_mass(leg.mass), waits)
        legs.append(FleetLeg(t0=t0, mass=leg.mass, cargo=leg.cargo, states=states, controls=controls,
                             durations=durations, alone_s=leg.duration, lower_bound_s=leg.lower_bound_s,
                             seed=leg.seed, planner=leg.planner, status=leg.status))
    return RoverPlan(name=spec.rovers[i].name, legs=tuple(legs))


def plan_fleet(spec: FleetSpec, *, workers: int = DEFAULT_WORKERS, attempts: int = DEFAULT_ATTEMPTS,
               order: Sequence[str] | None = None, max_reorders: int | None = None,
               max_replans: int | None = None) -> FleetPlan:
    """Plan a fleet: :func:`plan_alone`, then :func:`coordinate`; when no order schedules every rover,
    re-plan around the reserved places (module docstring, stage 3) and coordinate again.

    Parameters
    ----------
    spec : FleetSpec
    workers : int
        Rovers planned alone at once (each leg in its own fresh process).
    attempts : int
        Seeds tried per leg alone.
    order, max_reorders
        As :func:`coordinate`.
    max_replans : int, optional
        Re-plannings around reserved places (default: the number of rovers).

    Raises
    ------
    LegNotSolved
        A leg without an exact, verified solution alone (names the rover and leg).
    Unschedulable
        No schedule within the re-orderings and re-plannings (names the rover and why).

    Returns
    -------
    FleetPlan
        ``stats``: ``alone_s`` (wall s of stage 1), ``coordinate_s`` (of the last stage 2),
        ``replans`` and ``replan_s`` (what re-planning around stands did and cost).
    """
    t0 = time.perf_counter()
    alone = plan_alone(spec, workers=workers, attempts=attempts)
    alone_s = time.perf_counter() - t0
    max_replans = len(spec.rovers) if max_replans is None else int(max_replans)
    replans, replan_s, avoid = 0, 0.0, {}
    while True:
        try:
            fleet = coordinate(spec, alone, order=order, max_reorders=max_reorders)
            break
        except Unschedulable as exc:
            if replans >= max_replans:
                raise
            names = [r.name for r in spec.rovers]
            w = time.perf_counter()
            if exc.stands and exc.first_blocked_leg >= 0:
                # finished rovers stand on its way: it goes round them
                i, k = names.index(exc.rover), exc.first_blocked_leg
                avoid.setdefault(i, {}).update(exc.stands)
                log.info("re-planning rover %r from leg %d around the stands of %s", exc.rover, k + 1,
                         ", ".join(exc.stands))
                alone[i] = alone[i][:k] + _plan_chain(spec, i, attempts, first=k,
                                                      start=_leg_start(spec, i, alone[i], k),
                                                      avoid=list(avoid[i].values()))
            elif exc.blockers and exc.at is not None:
                # shut in where it stood (its start swept by the others): they go round that place
                if all(_first_leg_near(spec, alone[names.index(n)], exc.at) < 0 for n in exc.blockers):
                    raise
                for name in exc.blockers:
                    i = names.index(name)
                    avoid.setdefault(i, {})[exc.rover] = exc.at
                    k = _first_leg_near(spec, alone[i], exc.at)
                    if k < 0:
                        continue
                    log.info("re-planning rover %r from leg %d around rover %r at (%.2f, %.2f)", name, k + 1,
                             exc.rover, *exc.at)
                    alone[i] = alone[i][:k] + _plan_chain(spec, i, attempts, first=k,
                                                          start=_leg_start(spec, i, alone[i], k),
                                                          avoid=list(avoid[i].values()))
            else:
                raise
            replan_s += time.perf_counter() - w
            replans += 1
    fleet.stats.update(alone_s=alone_s, workers=int(workers), replans=replans, replan_s=replan_s,
                       leg_wall_s=[[leg.wall_s for leg in legs] for legs in alone])
    return fleet


def _first_leg_near(spec: FleetSpec, legs: Sequence[AloneLeg], point) -> int:
    """The first of ``legs`` whose path comes within the clearance of ``point`` (-1: none)."""
    clear = clearance(spec.separation, Rover().max_speed, spec.grid_dt)
    for k, leg in enumerate(legs):
        _, poses = grid_samples(leg.states[0], leg.controls, leg.durations, Rover().with_mass(leg.mass),
                                spec.grid_dt)
        if np.min(np.hypot(poses[:, 0] - point[0], poses[:, 1] - point[1])) < clear:
            return k
    return -1


def _leg_start(spec: FleetSpec, i: int, legs: Sequence[AloneLeg], k: int) -> tuple[float, float, float]:
    return spec.rovers[i].start if k == 0 else tuple(float(v) for v in legs[k - 1].states[-1])


def holed_terrain(terrain: Terrain, centres: Sequence[Sequence[float]], radius: float) -> Terrain:
    """``terrain`` with no ground (NaN heights) in every cell whose centre lies within ``radius``
    (m) of one of ``centres`` ((x, y), m): the planner's raster then refuses the discs (its checker
    refuses cells without ground), while the source ground is the same (verification reads it)."""
    xc, yc = terrain.cell_centres()
    gx, gy = np.meshgrid(xc, yc)
    z = np.array(terrain.heights)
    for cx, cy in centres:
        z[np.hypot(gx - cx, gy - cy) < radius] = np.nan
    return Terrain(z, terrain.cell_size, terrain.origin, normals=terrain.normals, footprint=terrain.footprint,
                   source=terrain.source, georef=terrain.georef, ground=terrain.ground)
