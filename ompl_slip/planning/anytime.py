"""Anytime planning: how a time limit buys the best path found within it, and what it bought.

Pure numpy; nothing here imports OMPL. :func:`ompl_slip.plan` spends its ``time_limit`` (the
budget B, wall-clock seconds from the call) in four phases (the OMPL side is
:mod:`ompl_slip.ompl.planning.anytime`):

1. **The certified lower bound** (:func:`ompl_slip.safety.lower_bound.lower_bound`; 0.2-1.1 s on the
   shipped 200 x 200 scenarios, cached with the terrain). When it is infinite no chain of
   traversable cells reaches the goal: the plan stops at once (status :data:`UNREACHABLE`),
   spending nothing more.
2. **A first solution**: the planner (RRT by default, the paper's Algorithm 1) with what is left
   of B, but at least ``min_solve_share`` of B; RRT returns at its first exact solution, verified
   on the source as always.
3. **Seeds from other homotopy classes** (at most ``seed_share`` of B): the lower bound's raster
   field is a cost-to-go over the cells the checker can traverse, so descending it from the start
   follows the fastest *cell* route, which need not be the class RRT found (round a hill rather
   than over it). First the routes of a lattice search over the checker's speed cap
   (:func:`ompl_slip.planning.lattice.lattice_routes`: 16 headings, every move priced at the cap
   of its direction of travel and its turn; the fastest, then ``lattice_routes - 1`` round the
   earlier ones' corridors), within 60 % of the seeds' share: :func:`route_poses` turns each into
   poses every ``waypoint_spacings`` m, :func:`seed_path` joins them with the steering function
   under the checker's step check. Then the bound's own descent (two rules,
   :func:`bound_waypoints`) the same way. Every candidate (RRT's path re-timed, the fastest seed
   of each kind) is a path the checker accepts step by step, and the fastest goes on. A slip-aware
   plan (``propagator="slip"``) prices the lattice by the slipping rover's ground speed over 32
   headings at half the spacing, re-aims its legs, builds its seeds whole and counts the
   improvement in shortcut attempts (:mod:`ompl_slip.ompl.planning.anytime`: ``SLIP_*``), so that
   a seeded slip-aware plan repeats.
4. **Improvement**: the path optimiser (:func:`ompl_slip.planning.optimize.optimize_path`: re-timing at
   the largest safe speed, shortcuts aimed by the bound's cost-to-go) until B is used, or until
   the path is within ``tolerance`` of the bound (duration <= (1 + tolerance) x bound): then
   nothing more is worth the time, and the result says so (:data:`STOP_TOLERANCE`).

The returned path is verified on the source like any other (:meth:`ompl_slip.PlanResult.verify`);
if the improved path fails, the best verified one (in the end RRT's own) is returned. The record
(:class:`AnytimeRecord`) says what the budget bought: time to the first solution, its duration,
the candidates, the improvements with their times, the final ratio to the bound and why it stopped.

``first_solution=True`` is the paper's Algorithm 1: phase 2 only, RRT's first path as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.planning.optimize import OptimizeSettings
from ompl_slip.motion.rover import wrap_angle
from ompl_slip.planning.steering import Driven
from ompl_slip.planning.lattice import DEFAULT_LATTICE_CORRIDOR, DEFAULT_LATTICE_PENALTY, DEFAULT_LATTICE_SPACING
from ompl_slip.validation import check_int_at_least, check_nonnegative, check_positive, check_probability

__all__ = ["AnytimeOptions", "AnytimeRecord", "DEFAULT_BOUND_TOLERANCE", "DEFAULT_SEED_SHARE",
           "DEFAULT_WAYPOINT_SPACING", "STOP_BUDGET", "STOP_FIRST", "STOP_TOLERANCE", "STOP_UNREACHABLE",
           "UNREACHABLE", "UNREACHABLE_MESSAGE", "bound_waypoints", "route_poses", "seed_path"]

#: Default tolerance of the early stop: a path at most 5 % slower than the certified lower bound
#: (duration / bound <= 1.05) is not worth more of the budget. Our choice (the paper has no
#: anytime phase); the optimiser reaches 1.04-1.10 on slope15 in 10 s.
DEFAULT_BOUND_TOLERANCE = 0.05
#: Default largest share of the budget spent building seed paths from the bound's field.
DEFAULT_SEED_SHARE = 0.15
#: Default least share of the budget the planner gets for its first solution, however long the
#: setup and the bound took (on a loaded machine they can take most of a short budget; the plan
#: then overruns the budget rather than give the planner nothing).
DEFAULT_MIN_SOLVE_SHARE = 0.5
#: Default spacing of the seed's waypoints along the bound's cell route (m).
DEFAULT_WAYPOINT_SPACING = 1.5
#: Default spacings of the seeds tried (m): a seed per spacing and descent rule (0.04-0.1 s each on
#: the shipped scenarios), the fastest goes on.
DEFAULT_WAYPOINT_SPACINGS = (1.0, 2.0, 4.0)
#: Default number of lattice routes seeded (:func:`ompl_slip.planning.lattice.lattice_routes`).
DEFAULT_LATTICE_ROUTES = 3
#: How the descent picks the next vertex: where the field falls fastest per metre ("rate"), or
#: the neighbour of least value ("value": longer moves, a coarser route).
DESCENT_RULES = ("rate", "value")

#: Status of a problem whose lower bound is infinite.
UNREACHABLE = "Goal unreachable"
UNREACHABLE_MESSAGE = "goal unreachable: no chain of traversable cells reaches it"

#: Why an anytime plan stopped (``AnytimeRecord.stop_reason``).
STOP_TOLERANCE = "within tolerance of the bound"
STOP_BUDGET = "budget used"
STOP_FIRST = "first solution (Algorithm 1)"
STOP_UNREACHABLE = "goal unreachable"
STOP_NONE = "no exact solution"
STOP_NO_IMPROVER = "no improvement possible"   # no longer returned (slip-aware plans improve too)


@dataclass(frozen=True)
class AnytimeOptions:
    """How :func:`ompl_slip.plan` spends its time limit (module docstring).

    Attributes
    ----------
    first_solution : bool
        The paper's Algorithm 1: the planner's first exact solution as it is, no improvement
        (default False: the budget buys the best path found within it).
    tolerance : float
        Stop early when duration <= (1 + tolerance) x the certified lower bound
        (default :data:`DEFAULT_BOUND_TOLERANCE` = 0.05; 0: never stop early).
    seed_share : float
        Largest share of the budget for seed paths from the lattice's and the bound's routes
        (0: none; default :data:`DEFAULT_SEED_SHARE`).
    min_solve_share : float
        Least share of the budget the planner gets for its first solution after the setup and
        the bound (default :data:`DEFAULT_MIN_SOLVE_SHARE` = 0.5).
    waypoint_spacings : tuple of float, m
        Spacings of the seeds' waypoints along the bound's routes: one seed per spacing and
        descent rule (:data:`DESCENT_RULES`), each with the steering function under the step
        check; the fastest is a candidate (default :data:`DEFAULT_WAYPOINT_SPACINGS`).
    lattice_routes : int
        Routes of the lattice search over the checker's speed cap
        (:func:`ompl_slip.planning.lattice.lattice_routes`: the fastest, then each next one round
        the earlier ones' corridors), each seeded at every ``waypoint_spacings`` the same way;
        the fastest is a candidate (default :data:`DEFAULT_LATTICE_ROUTES`; 0: none).
    lattice_spacing : float, m
        The lattice's spacing (default :data:`ompl_slip.planning.lattice.DEFAULT_LATTICE_SPACING`).
    lattice_corridor, lattice_penalty : float, m and 1
        The moves within ``lattice_corridor`` of an earlier route cost ``lattice_penalty`` times
        more in the next route's search (defaults :data:`~ompl_slip.planning.lattice.DEFAULT_LATTICE_CORRIDOR`
        = 2 m, :data:`~ompl_slip.planning.lattice.DEFAULT_LATTICE_PENALTY` = 3; a penalty of 1
        repeats the fastest route).
    optimizer : OptimizeSettings
        Settings of the improvement phase's path optimiser.
    """

    first_solution: bool = False
    tolerance: float = DEFAULT_BOUND_TOLERANCE
    seed_share: float = DEFAULT_SEED_SHARE
    min_solve_share: float = DEFAULT_MIN_SOLVE_SHARE
    waypoint_spacings: tuple = DEFAULT_WAYPOINT_SPACINGS
    optimizer: OptimizeSettings = field(default_factory=OptimizeSettings)
    lattice_routes: int = DEFAULT_LATTICE_ROUTES
    lattice_spacing: float = DEFAULT_LATTICE_SPACING
    lattice_corridor: float = DEFAULT_LATTICE_CORRIDOR
    lattice_penalty: float = DEFAULT_LATTICE_PENALTY

    def __post_init__(self) -> None:
        if not isinstance(self.first_solution, bool):
            raise ParameterError(f"first_solution must be True or False, got {self.first_solution!r}")
        check_nonnegative("tolerance", self.tolerance)
        check_probability("seed_share", self.seed_share)
        check_probability("min_solve_share", self.min_solve_share)
        spacings = tuple(self.waypoint_spacings)
        if not spacings:
            raise ParameterError("waypoint_spacings must hold at least one spacing (m)")
        for s in spacings:
            check_positive("waypoint_spacings", s, "m")
        object.__setattr__(self, "waypoint_spacings", spacings)
        check_int_at_least("lattice_routes", self.lattice_routes, 0)
        check_positive("lattice_spacing", self.lattice_spacing, "m")
        check_positive("lattice_corridor", self.lattice_corridor, "m")
        if not check_positive("lattice_penalty", self.lattice_penalty) >= 1.0:
            raise ParameterError(f"lattice_penalty must be at least 1 (a cost factor), got {self.lattice_penalty!r}")
        if not isinstance(self.optimizer, OptimizeSettings):
            raise ParameterError(f"optimizer must be an OptimizeSettings, got {type(self.optimizer).__name__}")


@dataclass(frozen=True)
class AnytimeRecord:
    """What a plan's budget bought.

    Attributes
    ----------
    budget_s : float, s
        The time limit given (plus ``optimize`` when the old explicit split was asked for).
    bound_s : float, s
        The certified lower bound (inf: unreachable).
    bound_time_s : float, s
        Time spent computing it (0 when it was cached).
    time_to_first_s : float or None, s
        From the call to the planner's first exact, verified solution (None: none).
    first_duration_s : float or None, s
        That solution's duration.
    candidates : tuple of (source, duration_s)
        Every path that entered the improvement phase (``"planner"``: the planner's path
        re-timed; ``"bound seed"``: the bound's route, :func:`seed_path`; ``"lattice seed"``: the
        lattice's routes, :func:`ompl_slip.planning.lattice.lattice_routes`; ``"incumbent"``).
    improvements : int
        Accepted improvements of the chosen candidate (optimiser shortcuts).
    history : tuple of (time_s, duration_s)
        The best duration over time, from the call: the time-to-quality curve.
    final_duration_s : float or None, s
    stop_reason : str
        :data:`STOP_TOLERANCE`, :data:`STOP_BUDGET`, :data:`STOP_FIRST`, :data:`STOP_UNREACHABLE`, ...
    tolerance : float
        The early stop's tolerance.
    elapsed_s : float, s
        Wall time of the whole plan (bound, solve, seeds, improvement; not the final verification).
    """

    budget_s: float
    bound_s: float
    bound_time_s: float = 0.0
    time_to_first_s: float | None = None
    first_duration_s: float | None = None
    candidates: tuple = ()
    improvements: int = 0
    history: tuple = ()
    final_duration_s: float | None = None
    stop_reason: str = STOP_NONE
    tolerance: float = DEFAULT_BOUND_TOLERANCE
    elapsed_s: float = 0.0

    @property
    def final_ratio(self) -> float:
        """``final_duration_s / bound_s`` (NaN without a path or a finite positive bound)."""
        if self.final_duration_s is None or not 0.0 < self.bound_s < math.inf:
            return math.nan
        return self.final_duration_s / self.bound_s

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the fields, ``final_ratio`` and lists for the tuples."""
        return {"budget_s": self.budget_s, "bound_s": self.bound_s, "bound_time_s": self.bound_time_s,
                "time_to_first_s": self.time_to_first_s, "first_duration_s": self.first_duration_s,
                "candidates": [[s, d] for s, d in self.candidates], "improvements": self.improvements,
                "history": [[t, d] for t, d in self.history], "final_duration_s": self.final_duration_s,
                "final_ratio": self.final_ratio, "stop_reason": self.stop_reason,
                "tolerance": self.tolerance, "elapsed_s": self.elapsed_s}

    def summary(self) -> str:
        """One line: what the budget bought (the CLI prints it)."""
        if self.stop_reason == STOP_UNREACHABLE:
            return UNREACHABLE_MESSAGE
        if self.time_to_first_s is None:
            return f"no exact solution within {self.budget_s:g} s"
        first = f"first solution {self.first_duration_s:.1f} s after {self.time_to_first_s:.2f} s"
        if self.stop_reason == STOP_FIRST:
            return first + " (first solution kept: --first-solution)"
        ratio = self.final_ratio
        stop = (f"within {self.tolerance:.0%} of the bound: stopped after {self.elapsed_s:.1f} s"
                if self.stop_reason == STOP_TOLERANCE else f"{self.stop_reason}, {self.elapsed_s:.1f} s")
        return (f"{first}; {len(self.candidates)} candidate(s), {self.improvements} improvements -> "
                f"{self.final_duration_s:.1f} s ({ratio:.2f}x the bound); {stop}")


# --------------------------------------------------------------------------------------------
# Seeds from the bound's field
# --------------------------------------------------------------------------------------------

#: The 16-connected moves of the bound's vertex lattice (di, dj).
_MOVES = np.array([(di, dj) for di in range(-2, 3) for dj in range(-2, 3)
                   if (di, dj) != (0, 0) and math.gcd(abs(di), abs(dj)) == 1])
_LENGTHS = np.hypot(_MOVES[:, 0], _MOVES[:, 1])


def bound_waypoints(field_s: np.ndarray, origin: Sequence[float], cell_size: float, start: Sequence[float],
                    goal: Sequence[float], goal_tolerance: float, spacing: float = DEFAULT_WAYPOINT_SPACING,
                    rule: str = "rate") -> np.ndarray | None:
    """Poses along the steepest descent of a cost-to-go field on the raster's vertices.

    From the vertex nearest the start, move to the 16-connected neighbour where the value falls
    fastest per metre (the field strictly falls at every move, so the walk ends) until a vertex
    within 0.9 ``goal_tolerance`` of the goal (or 0), keep a pose every ``spacing`` m of the route,
    heading along it; a walk that ends outside the disc gets a last pose 0.8 ``goal_tolerance``
    from the goal, towards the route.

    Parameters
    ----------
    field_s : (ny + 1, nx + 1) array, s
        Cost-to-go at vertex (i, j) = (x0 + j h, y0 + i h); inf where the goal cannot be reached
        (:attr:`ompl_slip.safety.lower_bound.LowerBound.field`).
    origin : (x0, y0), m
    cell_size : float, m
    start : (x, y, ...), m
    goal : (x, y), m
    goal_tolerance : float, m
    spacing : float, m
    rule : {"rate", "value"}
        The next vertex: where the value falls fastest per metre, or the neighbour of least value.

    Returns
    -------
    (k, 3) array or None
        Waypoints (x, y, yaw) after the start, the last on the goal disc; None when the start's
        vertex has no finite value (the field does not reach the goal from there).
    """
    if rule not in DESCENT_RULES:
        raise unknown_name("rule", rule, DESCENT_RULES)
    f = np.asarray(field_s, float)
    h = float(cell_size)
    x0, y0 = float(origin[0]), float(origin[1])
    ny1, nx1 = f.shape
    i = int(np.clip(round((float(start[1]) - y0) / h), 0, ny1 - 1))
    j = int(np.clip(round((float(start[0]) - x0) / h), 0, nx1 - 1))
    if not math.isfinite(f[i, j]):
        return None
    gx, gy = float(goal[0]), float(goal[1])
    route = [(float(start[0]), float(start[1]))]
    for _ in range(4 * (ny1 + nx1) * 4):
        x, y = x0 + j * h, y0 + i * h
        if math.hypot(x - gx, y - gy) <= 0.9 * goal_tolerance or f[i, j] <= 0.0:
            break
        ni, nj = i + _MOVES[:, 0], j + _MOVES[:, 1]
        ok = (ni >= 0) & (ni < ny1) & (nj >= 0) & (nj < nx1)
        ni, nj = ni[ok], nj[ok]
        with np.errstate(invalid="ignore"):
            rate = (f[ni, nj] - f[i, j]) / _LENGTHS[ok]     # seconds of cost-to-go per metre (< 0: descent)
        if rule == "value":
            rate = np.where(rate < 0.0, f[ni, nj] - f[i, j], np.inf)
        rate = np.where(np.isfinite(rate), rate, np.inf)
        k = int(np.argmin(rate))
        if not rate[k] < 0.0:
            break
        i, j = int(ni[k]), int(nj[k])
        route.append((x0 + j * h, y0 + i * h))
    return route_poses(np.array(route), goal, goal_tolerance, spacing)


def route_poses(pts: np.ndarray, goal: Sequence[float], goal_tolerance: float,
                spacing: float = DEFAULT_WAYPOINT_SPACING) -> np.ndarray | None:
    """Poses every ``spacing`` m along a route's points (the first is the start), heading along
    it; a route that ends outside 0.9 ``goal_tolerance`` of the goal gets a last point 0.8
    ``goal_tolerance`` from the goal, towards the route.

    Parameters
    ----------
    pts : (k, 2) array, m
    goal : (x, y), m
    goal_tolerance, spacing : float, m

    Returns
    -------
    (m, 3) array or None
        Waypoints (x, y, yaw) after the start, the last on the goal disc; None for a route of
        no length.
    """
    gx, gy = float(goal[0]), float(goal[1])
    pts = np.asarray(pts, float)[:, :2]
    # the rim point towards the route's end, then resample every `spacing` m
    dx, dy = pts[-1, 0] - gx, pts[-1, 1] - gy
    d = math.hypot(dx, dy)
    if d > 0.9 * goal_tolerance:
        pts = np.vstack([pts, (gx + dx * 0.8 * goal_tolerance / d, gy + dy * 0.8 * goal_tolerance / d)])
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0.0:
        return None
    n = max(1, int(math.ceil(s[-1] / spacing)))
    at = np.linspace(0.0, s[-1], n + 1)[1:]
    xs, ys = np.interp(at, s, pts[:, 0]), np.interp(at, s, pts[:, 1])
    prev_x = np.concatenate([[pts[0, 0]], xs[:-1]])
    prev_y = np.concatenate([[pts[0, 1]], ys[:-1]])
    yaw = np.arctan2(ys - prev_y, xs - prev_x)
    # head along the route: the mean of the incoming and outgoing directions
    out = np.concatenate([yaw[1:], yaw[-1:]])
    yaw = np.array([wrap_angle(a + 0.5 * wrap_angle(b - a)) for a, b in zip(yaw, out)])
    return np.column_stack([xs, ys, yaw])


def seed_path(start: Sequence[float], waypoints: np.ndarray, connect_leg: Callable[[Any, Any], Driven | None],
              deadline: Callable[[], bool] = lambda: False) -> Driven | None:
    """Join ``start`` and the waypoints with ``connect_leg`` (the steering function driven under
    the checker's step check); a refused waypoint is skipped (the next is tried from the same
    pose), a refused last one fails the seed.

    Parameters
    ----------
    start : (x, y, yaw), m, m, rad
    waypoints : (k, 3) array
    connect_leg : callable (q0, q1) -> Driven or None
        :func:`ompl_slip.planning.steering.connect` with the problem's rover, step check and speed cap.
    deadline : callable () -> bool
        True when the time for seeds is up (the seed is then abandoned).

    Returns
    -------
    Driven or None
    """
    q = tuple(float(v) for v in start)
    parts_s, parts_c, parts_d = [np.array([q])], [], []
    last = len(waypoints) - 1
    for k, w in enumerate(np.asarray(waypoints, float)):
        if deadline():
            return None
        leg = connect_leg(q, tuple(w))
        if leg is None:
            if k == last:
                return None
            continue
        parts_s.append(leg.states[1:])
        parts_c.append(leg.controls)
        parts_d.append(leg.durations)
        q = tuple(float(v) for v in leg.states[-1])
    if not parts_c:
        return None
    return Driven(np.concatenate(parts_s), np.concatenate(parts_c), np.concatenate(parts_d))
