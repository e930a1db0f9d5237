"""Path optimisation after any planner: the same safety, less time (anytime, seeded).

Pure numpy; nothing here imports OMPL. The step check is a callable (the OMPL glue's checker
through :func:`ompl_slip.ompl.checker.stepper.step_check`) and the speed cap a risk-map lookup
(:func:`ompl_slip.planning.steering.speed_cap_lookup`); :func:`ompl_slip.plan` wires them and re-checks
the outcome with :meth:`ompl_slip.PlanResult.verify`, returning the un-optimised path if that fails.

Two moves, both keeping every step accepted by the step check:

1. **Re-timing** (once, first): every control keeps its arc and its wheel-speed ratio (its
   curvature) and is driven by :func:`ompl_slip.planning.steering.drive` in step-sized pieces, each at
   the largest scale the checker accepts; the pieces' durations shrink as their speed grows.
   A control whose re-timing is refused or slower keeps its original steps (replayed through
   the checker from the pose reached).
2. **Shortcuts** (repeated until the budget): a seeded random pair of path states ``i < j`` is
   joined by the steering function (:func:`ompl_slip.planning.steering.steer`, Dubins at the rover's
   smallest radius), driven at the largest safe speed; it replaces the path between them when
   it is faster and the rest of the path, replayed from where the shortcut ends, is still
   accepted step by step. Two variants: through a perturbed copy of a state between them
   (so the path can change shape, e.g. find the climbing angle with the best rate of climb,
   rather than only straighten), and straight into the goal disc from a state (the path ends
   at the first state inside the disc).

Where the pair ``i < j`` is drawn: uniformly over the path's states, or, given a cost-to-go
lower bound c (:meth:`ompl_slip.safety.lower_bound.LowerBound.cost_to_go`, the fastest any safe path
could still reach the goal from a point), for a share ``guide`` of the attempts round where the
path is slowest against it: each step k of the path wastes w_k = dt_k - (c(x_k) - c(x_k+1))
seconds over the bound (its time minus the progress it makes on the bound), a step is drawn with
probability proportional to w_k, and the pair spans it with a log-uniform length. A path as
fast as the bound wastes nothing; the waste is where shortcuts can gain.

A move is accepted only if it makes the path strictly faster, so the duration never increases.

A slip-aware path (the step check propagating with slip, ``propagator="slip"``) is optimised the
same way with re-aimed legs (``OptimizeSettings.aims``): its arcs shorten and drift with the slip,
which grows with the speed, so a leg driven at the safe speed ends short of where it was aimed and
is aimed again; every shortcut's end and the tail replayed from it are checked as always, and a
re-timed path that ends short of the goal disc is joined to it by one more leg.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.motion.rover import Rover
from ompl_slip.planning.steering import DriveSettings, Driven, SpeedCap, StepCheck, connect, drive
from ompl_slip.validation import check_int_at_least, check_nonnegative, check_positive, check_probability

__all__ = ["OptimizeSettings", "OptimizeStats", "optimize_path", "retime"]

log = logging.getLogger(__name__)

#: The clocks an optimisation budget can count.
CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


@dataclass(frozen=True)
class OptimizeSettings:
    """Settings of :func:`optimize_path` (numbers the paper leaves open; measured defaults).

    Attributes
    ----------
    iterations : int or None
        Largest number of shortcut attempts (None: until the time budget). With a number and a
        generous budget the outcome depends only on the seed.
    perturb_probability : float
        Share of attempts that go through a perturbed state instead of joining ``i`` and ``j``.
    goal_probability : float
        Share of attempts that steer straight into the goal disc.
    perturb_xy, perturb_yaw : float, m and rad
        Standard deviations of the perturbation (0.5 m, 0.5 rad).
    candidates : int
        Steering candidates (Dubins words, quickest on flat ground first) driven per leg.
    drive : DriveSettings
        Speed search of each step.
    clock : {"wall", "cpu"}
        What the budget counts: wall-clock seconds (an operator's time) or this process's CPU
        seconds (benchmarks on a shared machine, where wall time depends on the others' load).
    guide : float
        Share of the pair attempts drawn where the path wastes most time against the cost-to-go
        (module docstring); the rest are uniform. Used only when a cost-to-go is given.
    aims, reach : int, float m
        Steering attempts per leg and how close a re-aimed leg must end to its target
        (:func:`ompl_slip.planning.steering.connect`). 1 (default) for the ideal motion, whose legs end
        where aimed; a slip-aware path needs more (3 in :mod:`ompl_slip.adaptation.drive`): its legs end
        short of the target, by the slip at the speed chosen.
    """

    iterations: int | None = None
    perturb_probability: float = 0.4
    goal_probability: float = 0.1
    perturb_xy: float = 0.5
    perturb_yaw: float = 0.5
    candidates: int = 2
    drive: DriveSettings = field(default_factory=DriveSettings)
    clock: str = "wall"
    guide: float = 0.5
    aims: int = 1
    reach: float = 0.05

    def __post_init__(self) -> None:
        if self.clock not in CLOCKS:
            raise unknown_name("clock", self.clock, tuple(CLOCKS))
        if self.iterations is not None:
            check_int_at_least("iterations", self.iterations, 0)
        check_probability("perturb_probability", self.perturb_probability)
        check_probability("goal_probability", self.goal_probability)
        check_probability("guide", self.guide)
        if self.perturb_probability + self.goal_probability > 1.0:
            raise ParameterError("perturb_probability + goal_probability must be <= 1, got "
                                 f"{self.perturb_probability + self.goal_probability:g}")
        check_nonnegative("perturb_xy", self.perturb_xy)
        check_nonnegative("perturb_yaw", self.perturb_yaw)
        check_int_at_least("candidates", self.candidates, 1)
        check_int_at_least("aims", self.aims, 1)
        check_positive("reach", self.reach, "m")
        if not isinstance(self.drive, DriveSettings):
            raise ParameterError(f"drive must be a DriveSettings, got {type(self.drive).__name__}")


@dataclass(frozen=True)
class OptimizeStats:
    """What :func:`optimize_path` did.

    Attributes
    ----------
    duration_before, duration_retimed, duration_after : float, s
        Path duration as planned, after re-timing, and at the end.
    attempts, accepted : int
        Shortcut attempts and accepted shortcuts.
    time_s : float, s
        Time spent, on the settings' clock.
    history : tuple of (time_s, duration_s)
        The path's duration after re-timing and after each accepted shortcut, with the time
        (on the settings' clock, from the call) it was reached: the time-to-quality curve.
    reached_target : bool
        The optimisation stopped because the path was at most ``target`` long.
    """

    duration_before: float
    duration_retimed: float
    duration_after: float
    attempts: int
    accepted: int
    time_s: float
    history: tuple = ()
    reached_target: bool = False

    def as_dict(self) -> dict[str, float]:
        return {"duration_before_s": self.duration_before, "duration_retimed_s": self.duration_retimed,
                "duration_after_s": self.duration_after, "attempts": self.attempts,
                "accepted": self.accepted, "time_s": self.time_s}


class _Waste:
    """The time each step of the path wastes against a cost-to-go bound (module docstring),
    recomputed when the path changes; draws the shortcut pairs aimed at it."""

    def __init__(self, cost_to_go: Callable[[float, float], float] | None) -> None:
        self.cost_to_go = cost_to_go
        self.key: tuple | None = None
        self.weights = np.zeros(0)

    def pair(self, path: "_Path", rng: np.random.Generator, fallback: tuple[int, int]) -> tuple[int, int]:
        n = len(path.states)
        key = (n, path.duration)
        if key != self.key:
            c = np.array([self.cost_to_go(float(x), float(y)) for x, y in path.states[:, :2]])
            w = path.durations - (c[:-1] - c[1:])
            self.weights = np.where(np.isfinite(w) & (w > 0.0), w, 0.0)
            self.key = key
        total = float(self.weights.sum())
        if not total > 0.0:
            return fallback
        a, b = sorted(int(k) for k in rng.choice(n - 1, size=2, p=self.weights / total))
        return a, b + 1                         # from the first wasteful step to the second's end


def _replay(start: Sequence[float], controls: np.ndarray, durations: np.ndarray,
            step: StepCheck) -> np.ndarray | None:
    """States of replaying step-sized ``controls`` from ``start`` through ``step``; None if refused."""
    out = np.empty((len(durations) + 1, 3))
    x, y, yaw = (float(v) for v in start)
    out[0] = (x, y, yaw)
    for k, ((wl, wr), h) in enumerate(zip(controls.tolist(), durations.tolist())):
        end = step(x, y, yaw, wl, wr, h)
        if end is None:
            return None
        x, y, yaw = end
        out[k + 1] = end
    return out


def _split(controls: np.ndarray, durations: np.ndarray, step_size: float) -> tuple[np.ndarray, np.ndarray]:
    """Controls cut into steps no longer than ``step_size`` (n equal steps each)."""
    n = np.maximum(1, np.ceil(durations / step_size - 1e-9)).astype(int)
    return np.repeat(controls, n, axis=0), np.repeat(durations / n, n)


def retime(states: np.ndarray, controls: np.ndarray, durations: np.ndarray, *, rover: Rover,
           step_size: float, step: StepCheck, cap: SpeedCap,
           settings: DriveSettings = DriveSettings()) -> Driven | None:
    """Re-time a path: each control's arc at the largest safe speed (module docstring, move 1).

    Parameters
    ----------
    states : (n + 1, 3) array
        The path's states; only the first is used (the rest follow from the controls).
    controls : (n, 2) array, rad/s
    durations : (n,) array, s
    rover, step_size, step, cap, settings
        As :func:`ompl_slip.planning.steering.drive`.

    Returns
    -------
    Driven or None
        Step-sized controls, never slower than the original per control; None if neither the
        re-timed nor the original steps of some control pass the step check (keep the original).
    """
    x = tuple(float(v) for v in states[0])
    parts_s, parts_c, parts_d = [np.array([x])], [], []
    w = rover.omega_max
    for (wl, wr), T in zip(np.asarray(controls, float).tolist(), np.asarray(durations, float).tolist()):
        s = max(abs(wl), abs(wr)) / w
        if s == 0.0 or T <= 0.0:
            continue  # standing still moves nothing
        d = drive(x, [(wl / (s * w), wr / (s * w), T * s)], rover=rover, step_size=step_size, step=step,
                  cap=cap, settings=settings)
        if d is None or d.duration > T:
            c0, d0 = _split(np.array([[wl, wr]]), np.array([T]), step_size)
            st = _replay(x, c0, d0, step)
            if st is not None:
                d = Driven(st, c0, d0)
        if d is None:
            return None
        parts_s.append(d.states[1:])
        parts_c.append(d.controls)
        parts_d.append(d.durations)
        x = tuple(float(v) for v in d.states[-1])
    return Driven(np.concatenate(parts_s), np.concatenate(parts_c) if parts_c else np.empty((0, 2)),
                  np.concatenate(parts_d) if parts_d else np.empty(0))


def _ends_in_goal(path: "_Path", states: np.ndarray, controls: np.ndarray, durations: np.ndarray, leg,
                  goal: tuple[float, float], tolerance: float, step_size: float, step: StepCheck) -> "_Path | None":
    """A re-timed ``path`` that misses the goal disc joined to it by a leg from its state nearest
    the goal (aimed 0.9 tolerance inside the rim); failing that, the planned path in steps, replayed
    through ``step`` (None if it is refused or misses the disc too)."""
    d = np.hypot(path.states[:, 0] - goal[0], path.states[:, 1] - goal[1])
    k = int(np.argmin(d))
    q0 = path.states[k]
    dx, dy = q0[0] - goal[0], q0[1] - goal[1]
    dist = math.hypot(dx, dy)
    if dist > 0.0:
        rim = 0.9 * tolerance / dist
        mid = leg(q0, (goal[0] + dx * rim, goal[1] + dy * rim, math.atan2(-dy, -dx)), math.inf)
        end = mid.states[-1] if mid is not None else None
        if end is not None and math.hypot(end[0] - goal[0], end[1] - goal[1]) <= tolerance * (1.0 - 1e-9):
            path.states = np.concatenate([path.states[:k], mid.states])
            path.controls = np.concatenate([path.controls[:k], mid.controls])
            path.durations = np.concatenate([path.durations[:k], mid.durations])
            path.t = np.concatenate([[0.0], np.cumsum(path.durations)])
            return path
    c0, d0 = _split(controls, durations, step_size)
    st = _replay(states[0], c0, d0, step)
    if st is None or math.hypot(st[-1, 0] - goal[0], st[-1, 1] - goal[1]) > tolerance * (1.0 - 1e-9):
        return None
    out = _Path(Driven(st, c0, d0))
    out.truncate(goal, tolerance)
    return out


class _Path:
    """The path being optimised: step-sized controls, their states and cumulative times."""

    def __init__(self, driven: Driven) -> None:
        self.states, self.controls, self.durations = driven
        self.t = np.concatenate([[0.0], np.cumsum(self.durations)])

    def splice(self, i: int, j: int, mid: Driven, tail_states: np.ndarray) -> None:
        """Replace states i..j by ``mid`` and the rest by ``tail_states`` (the replayed tail)."""
        self.states = np.concatenate([self.states[:i], mid.states, tail_states[1:]])
        self.controls = np.concatenate([self.controls[:i], mid.controls, self.controls[j:]])
        self.durations = np.concatenate([self.durations[:i], mid.durations, self.durations[j:]])
        self.t = np.concatenate([[0.0], np.cumsum(self.durations)])

    def truncate(self, goal: tuple[float, float], tolerance: float) -> None:
        """End the path at its first state strictly inside the goal disc."""
        d = np.hypot(self.states[:, 0] - goal[0], self.states[:, 1] - goal[1])
        inside = np.flatnonzero(d <= tolerance * (1.0 - 1e-6))
        if inside.size and inside[0] < len(self.states) - 1:
            k = int(inside[0])
            self.states, self.controls, self.durations = self.states[:k + 1], self.controls[:k], self.durations[:k]
            self.t = self.t[:k + 1]

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def driven(self) -> Driven:
        return Driven(self.states, self.controls, self.durations)


def optimize_path(states: np.ndarray, controls: np.ndarray, durations: np.ndarray, *, rover: Rover,
                  step_size: float, step: StepCheck, cap: SpeedCap, goal: Sequence[float],
                  goal_tolerance: float, budget: float, seed: int | None = None,
                  settings: OptimizeSettings = OptimizeSettings(),
                  cost_to_go: Callable[[float, float], float] | None = None,
                  target: float | None = None) -> tuple[Driven | None, OptimizeStats]:
    """Re-time, then shortcut a path until ``budget`` seconds have passed (module docstring).

    Parameters
    ----------
    states : (n + 1, 3) array
        The planned path's states (m, m, rad); it must end inside the goal disc.
    controls : (n, 2) array, rad/s
    durations : (n,) array, s
    rover : Rover
    step_size : float, s
        The checker's propagation step.
    step : callable
        The step check (:func:`ompl_slip.ompl.checker.stepper.step_check`).
    cap : callable
        Speed cap per position (:func:`ompl_slip.planning.steering.speed_cap_lookup`).
    goal : (x, y), m
    goal_tolerance : float, m
    budget : float, s
        Budget on ``settings.clock`` (>= 0; 0 re-times only).
    seed : int, optional
        Seed of the shortcuts' random choices.
    settings : OptimizeSettings
    cost_to_go : callable (x, y) -> s, optional
        A lower bound on the time from a point to the goal disc (finite on the path), which
        aims a share ``settings.guide`` of the shortcuts (module docstring).
    target : float, s, optional
        Stop as soon as the path is at most this long (an anytime caller's "good enough": within
        a tolerance of a proven lower bound); None: use the whole budget.

    Returns
    -------
    path : Driven or None
        The optimised step-sized path, or None when re-timing failed (keep the planned path).
    stats : OptimizeStats
    """
    clock = CLOCKS[settings.clock]
    t0 = clock()
    budget = check_nonnegative("budget", budget, "s")
    step_size = check_positive("step_size", step_size, "s")
    states = np.asarray(states, float).reshape(-1, 3)
    controls = np.asarray(controls, float).reshape(-1, 2)
    durations = np.asarray(durations, float).reshape(-1)
    before = float(durations.sum())
    goal2 = (float(goal[0]), float(goal[1]))
    ds = settings.drive

    history: list[tuple[float, float]] = []
    stop_at = -math.inf if target is None else float(target)

    def stats(path: "_Path | None", retimed: float, attempts: int, accepted: int) -> OptimizeStats:
        after = path.duration if path is not None else before
        return OptimizeStats(before, retimed, after, attempts, accepted, clock() - t0, tuple(history),
                             path is not None and after <= stop_at)

    first = retime(states, controls, durations, rover=rover, step_size=step_size, step=step, cap=cap, settings=ds)
    if first is None:
        log.info("optimize: re-timing refused; keeping the planned path")
        return None, stats(None, before, 0, 0)
    def leg(q0, q1, limit: float) -> Driven | None:
        return connect(q0, q1, rover=rover, step_size=step_size, step=step, cap=cap, settings=ds,
                       candidates=settings.candidates, limit=limit, aims=settings.aims, reach=settings.reach)

    def inside(q) -> bool:
        return math.hypot(q[0] - goal2[0], q[1] - goal2[1]) <= goal_tolerance * (1.0 - 1e-9)

    path = _Path(first)
    path.truncate(goal2, goal_tolerance)
    if not inside(path.states[-1]):
        # slip-aware motion: faster steps slip more and the re-timed arcs end short of the goal
        path = _ends_in_goal(path, states, controls, durations, leg, goal2, goal_tolerance, step_size, step)
        if path is None:
            log.info("optimize: the re-timed path misses the goal and the planned one does not replay; keeping it")
            return None, stats(None, before, 0, 0)
    retimed = path.duration
    history.append((clock() - t0, retimed))
    rng = np.random.default_rng(seed)
    attempts = accepted = 0

    waste = _Waste(cost_to_go)
    while (clock() - t0 < budget and (settings.iterations is None or attempts < settings.iterations)
           and path.duration > stop_at):
        n = len(path.states)
        if n < 2:
            break
        attempts += 1
        u = rng.random()
        i, j = sorted(rng.choice(n, size=2, replace=False).tolist()) if n > 2 else (0, 1)
        if cost_to_go is not None and n > 2 and rng.random() < settings.guide:
            i, j = waste.pair(path, rng, (i, j))
        if u < settings.goal_probability:
            i = int(rng.integers(0, n - 1))
            q0 = path.states[i]
            dx, dy = q0[0] - goal2[0], q0[1] - goal2[1]
            dist = math.hypot(dx, dy)
            if dist <= goal_tolerance:
                continue
            rim = 0.9 * goal_tolerance / dist
            target = (goal2[0] + dx * rim, goal2[1] + dy * rim, math.atan2(-dy, -dx))
            mid = leg(q0, target, path.duration - path.t[i])
            if mid is not None and mid.duration < path.duration - path.t[i] - 1e-9 and inside(mid.states[-1]):
                path.states, path.controls, path.durations = (
                    np.concatenate([path.states[:i], mid.states]), np.concatenate([path.controls[:i], mid.controls]),
                    np.concatenate([path.durations[:i], mid.durations]))
                path.t = np.concatenate([[0.0], np.cumsum(path.durations)])
                path.truncate(goal2, goal_tolerance)
                accepted += 1
                history.append((clock() - t0, path.duration))
            continue
        if u < settings.goal_probability + settings.perturb_probability and j - i >= 2:
            k = int(rng.integers(i + 1, j))
            q = path.states[k]
            p = (q[0] + settings.perturb_xy * rng.standard_normal(), q[1] + settings.perturb_xy * rng.standard_normal(),
                 q[2] + settings.perturb_yaw * rng.standard_normal())
            a = leg(path.states[i], p, path.t[j] - path.t[i])
            if a is None or a.duration >= path.t[j] - path.t[i]:
                continue
            b = leg(tuple(a.states[-1]), path.states[j], path.t[j] - path.t[i] - a.duration)
            if b is None:
                continue
            mid = Driven(np.concatenate([a.states, b.states[1:]]), np.concatenate([a.controls, b.controls]),
                         np.concatenate([a.durations, b.durations]))
        else:
            mid = leg(path.states[i], path.states[j], path.t[j] - path.t[i])
        if mid is None or mid.duration >= path.t[j] - path.t[i] - 1e-9:
            continue
        tail = _replay(mid.states[-1], path.controls[j:], path.durations[j:], step)
        if tail is None:
            continue
        end = tail[-1]
        if math.hypot(end[0] - goal2[0], end[1] - goal2[1]) > goal_tolerance * (1.0 - 1e-9):
            continue
        path.splice(i, j, mid, tail)
        path.truncate(goal2, goal_tolerance)
        accepted += 1
        history.append((clock() - t0, path.duration))
    log.info("optimize: %.1f s planned -> %.1f s re-timed -> %.1f s after %d/%d shortcuts",
             before, retimed, path.duration, accepted, attempts)
    return path.driven(), stats(path, retimed, attempts, accepted)
