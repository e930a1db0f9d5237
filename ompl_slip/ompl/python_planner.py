"""Shared machinery of the pure-Python control planners (SST, PDST, Syclop).

The ompl 2.0.1 wheel cannot construct ``oc.SST`` / ``oc.PDST`` and its Syclop guidance is broken
(see :mod:`ompl_slip.ompl.native`), so this package carries its own implementations as
``ob.Planner`` subclasses. They share what is here:

* :func:`se2_distance`: OMPL's SE2 metric, vectorised over the tree (numpy, no per-node loop);
* :class:`SE2Access`: reads (and, where needed, writes) the SE2 part of a state, for a plain
  ``ob.SE2StateSpace`` or a compound space whose first subspace is SE2;
* :class:`UniformStream`: buffered uniform draws from a seeded ``numpy.random.Generator``, so
  that a planner is reproducible in-process (OMPL's RNG can be seeded only once per process);
* :class:`GoalAccess`: one-call goal test with distance for every goal type the bindings expose;
* :class:`PythonControlPlanner`: the base class: parameters, seeding, control and duration
  sampling, directed Monte-Carlo propagation (:meth:`~PythonControlPlanner._propagate_best`, the
  best of ``control_samples`` random controls towards a target), start states, solution-path
  building and reporting. Each planner's ``PUBLISHED`` dict holds the parameter values that give
  its algorithm as published; its docstring says where the defaults depart from it, and why.

Distances follow the space's subspace weights: with a heading weight of 0 (``ompl_slip.plan``'s
default, position-only nearest neighbours as in the paper's Algorithm 1) the scans skip the yaw
terms and compare squared position distances. Cost per iteration on slope15 (50 kg, one core of
the shared 2-core machine, the compiled checker): SST ~46 us with one control (84 us before the
single-pass selection and squared-distance scans; the search is the same), ~40% of it in the
Monte-Carlo propagation (control sampling, OMPL's ``propagateWhileValid`` and the checks); with
10 controls per iteration the propagation is ~85% of ~200 us.

Design notes (what the ompl 2.0.1 bindings require)
----------------------------------------------------
* Tree nodes keep their OMPL state (``si.allocState()``, owned by Python, freed when dropped) and
  their control *values* as Python floats; OMPL controls are only scratch objects.
  ``si.allocControl()`` returns a control whose value array nanobind never frees and that must
  not be passed to ``freeControl`` (double free), so each planner allocates a handful and reuses
  them. ``si.cloneState`` leaks the same way; it is not used.
* ``pdef.getStartState(i)`` hands Python ownership of the problem's own state (freed twice,
  segfault at exit): start states come from ``getPlannerInputStates().nextStart()``.
* A Python override of ``getPlannerData`` aborts the process ("Critical nanobind error") when C++
  calls it, e.g. in ``ompl.tools.Benchmark``: the planners do not override it.
* Calling the bound base ``setup``/``clear`` from an override re-enters the override through the
  trampoline; :meth:`PythonControlPlanner._run_base` makes the body run once.
* Every value handed back to OMPL is a Python ``bool``/``float``/``int``.
* Randomness comes only from the planner's own generator, never from OMPL's samplers.
"""

from __future__ import annotations

import logging
import math
from typing import Any, Callable, Sequence

import numpy as np
from ompl import base as ob
from ompl import control as oc
from scipy.spatial import cKDTree

from ompl_slip.errors import ParameterError, PlanningError
from ompl_slip.validation import check_int_at_least, check_probability

__all__ = [
    "GoalAccess",
    "PythonControlPlanner",
    "SE2Access",
    "SE2Index",
    "UniformStream",
    "as_termination_condition",
    "se2_distance",
]

log = logging.getLogger(__name__)

TWO_PI = 2.0 * math.pi


def se2_distance(xyt: np.ndarray, q: Sequence[float], pos_weight: float = 1.0,
                 rot_weight: float = 0.5) -> np.ndarray:
    """OMPL's SE2 distance from each row of ``xyt`` to ``q``.

    ``pos_weight * sqrt(dx^2 + dy^2) + rot_weight * d_SO2(yaw, q_yaw)`` with
    ``d_SO2 = |a - b|`` folded to ``2 pi - |a - b|`` above pi, exactly as
    ``SE2StateSpace::distance`` (weights 1.0 and 0.5) for yaws in [-pi, pi).

    Parameters
    ----------
    xyt : (n, 3) array of (x m, y m, yaw rad)
    q : (3,) sequence of (x m, y m, yaw rad)
    pos_weight, rot_weight : float
        Subspace weights of the R^2 and SO2 parts.

    Returns
    -------
    (n,) array
    """
    dx = xyt[:, 0] - q[0]
    dy = xyt[:, 1] - q[1]
    dth = np.abs(xyt[:, 2] - q[2])
    dth = np.where(dth > math.pi, TWO_PI - dth, dth)
    return pos_weight * np.sqrt(dx * dx + dy * dy) + rot_weight * dth


class SE2Index:
    """Growable set of SE2 points with exact nearest / radius queries in OMPL's SE2 metric.

    Points are appended (never moved); :meth:`compact` drops points. Queries are exact: a
    position-only prefilter (a ``scipy.spatial.cKDTree`` over (x, y), rebuilt as the set grows,
    plus a brute-force numpy scan of the points added since the last rebuild) returns every point
    whose *position* distance could give an SE2 distance within the bound (SE2 distance >=
    ``pos_weight`` * position distance); the SE2 distance is then computed on those candidates.
    Below ``brute_force_below`` points everything is a numpy scan.

    Parameters
    ----------
    pos_weight, rot_weight : float
        Weights of the position (m) and yaw (rad) parts, as in OMPL's SE2StateSpace (1.0, 0.5).
    extent : float, m
        Diagonal of the position bounds (upper bound of any position distance).
    """

    def __init__(self, pos_weight: float = 1.0, rot_weight: float = 0.5, *, extent: float = math.inf,
                 cap: int = 1024, brute_force_below: int = 8192) -> None:
        if not pos_weight > 0.0:
            raise ParameterError(f"pos_weight: expected > 0, got {pos_weight!r}")
        self.wp = float(pos_weight)
        self.wr = float(rot_weight)
        self.extent = float(extent)
        self.x = np.empty(cap)
        self.y = np.empty(cap)
        self.t = np.empty(cap)
        self.n = 0
        self._kd: cKDTree | None = None
        self._built = 0
        self._brute_below = int(brute_force_below)
        self._bx = np.empty(cap)   # scratch of the position-only scans
        self._by = np.empty(cap)

    def __len__(self) -> int:
        return self.n

    def add(self, x: float, y: float, yaw: float) -> int:
        """Append a point; returns its index."""
        i = self.n
        if i == len(self.x):
            cap = 2 * i
            for name in ("x", "y", "t"):
                a = np.empty(cap)
                a[:i] = getattr(self, name)[:i]
                setattr(self, name, a)
        self.x[i] = x
        self.y[i] = y
        self.t[i] = yaw
        self.n = i + 1
        if self.n >= self._brute_below and self.n - self._built > 1024:
            self._rebuild()
        return i

    def _rebuild(self) -> None:
        n = self.n
        self._kd = cKDTree(np.column_stack([self.x[:n], self.y[:n]]))
        self._built = n

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the points ``keep`` (increasing indices), renumbered 0..len(keep)-1."""
        m = len(keep)
        for name in ("x", "y", "t"):
            a = getattr(self, name)
            a[:m] = a[keep]
        self.n = m
        self._kd = None
        self._built = 0
        if m >= self._brute_below:
            self._rebuild()

    def distances(self, idx: np.ndarray, q: Sequence[float]) -> np.ndarray:
        """Exact SE2 distances from points ``idx`` to ``q``."""
        dx = self.x[idx] - q[0]
        dy = self.y[idx] - q[1]
        d = self.wp * np.sqrt(dx * dx + dy * dy)
        if self.wr != 0.0:
            dth = np.abs(self.t[idx] - q[2])
            np.minimum(dth, TWO_PI - dth, out=dth)
            d += self.wr * dth
        return d

    def _squared_positions(self, q: Sequence[float]) -> np.ndarray:
        """Squared position distances of all points to ``q``, in a scratch buffer (valid until the
        next call): the scan of a position-only metric, without temporaries or square roots."""
        n = self.n
        if len(self._bx) < n:
            self._bx = np.empty(len(self.x))
            self._by = np.empty(len(self.x))
        bx, by = self._bx[:n], self._by[:n]
        np.subtract(self.x[:n], q[0], out=bx)
        np.multiply(bx, bx, out=bx)
        np.subtract(self.y[:n], q[1], out=by)
        np.multiply(by, by, out=by)
        bx += by
        return bx

    def _all_distances(self, q: Sequence[float]) -> np.ndarray:
        n = self.n
        dx = self.x[:n] - q[0]
        dy = self.y[:n] - q[1]
        dx *= dx
        dy *= dy
        dx += dy
        np.sqrt(dx, out=dx)
        if self.wp != 1.0:
            dx *= self.wp
        if self.wr != 0.0:   # a position-only metric (heading weight 0) skips the yaw terms
            dth = np.abs(self.t[:n] - q[2])
            np.minimum(dth, TWO_PI - dth, out=dth)
            dth *= self.wr
            dx += dth
        return dx

    def _within_position(self, q: Sequence[float], radius: float) -> np.ndarray:
        """Indices of every point with position distance <= ``radius`` (KD-tree part + tail scan)."""
        b = self._built
        n = self.n
        qx, qy = q[0], q[1]
        if self._kd is not None:
            head = np.asarray(self._kd.query_ball_point((qx, qy), radius), dtype=np.intp)
        else:
            head = np.empty(0, dtype=np.intp)
            b = 0
        if b < n:
            dx = self.x[b:n] - qx
            dy = self.y[b:n] - qy
            dx *= dx
            dy *= dy
            dx += dy
            tail = np.flatnonzero(dx <= radius * radius)
            if tail.size:
                tail += b
                return np.concatenate([head, tail]) if head.size else tail
        return head

    def within(self, q: Sequence[float], radius: float) -> tuple[np.ndarray, np.ndarray]:
        """(indices, distances) of every point with SE2 distance <= ``radius`` from ``q``."""
        if self._kd is None:   # one pass: position prefilter over all points, SE2 on the candidates
            n = self.n
            dx = self.x[:n] - q[0]
            dy = self.y[:n] - q[1]
            dx *= dx
            dy *= dy
            dx += dy
            rp = radius / self.wp
            idx = np.flatnonzero(dx <= rp * rp)
            dth = np.abs(self.t[idx] - q[2])
            np.minimum(dth, TWO_PI - dth, out=dth)
            d = self.wp * np.sqrt(dx[idx]) + self.wr * dth
        else:
            idx = self._within_position(q, radius / self.wp)
            d = self.distances(idx, q)
        ok = d <= radius
        return idx[ok], d[ok]

    def best_within_else_nearest(self, q: Sequence[float], radius: float, key: np.ndarray,
                                 mask: np.ndarray) -> int:
        """Index of the point of lowest ``key`` among ``mask`` within ``radius`` of ``q``; if there
        is none, of the nearest point among ``mask``; -1 when ``mask`` selects nothing.

        SST's best-first selection in one query: below the KD-tree size one numpy pass over the
        distances serves both the radius test and the nearest-point fallback.
        """
        n = self.n
        if n == 0:
            return -1
        if self._kd is not None:
            idx, _ = self.within(q, radius)
            if idx.size:
                idx = idx[mask[idx]]
                if idx.size:
                    return int(idx[np.argmin(key[idx])])
            return self.nearest(q, mask)[0]
        if self.wr == 0.0:   # position only: squared distances, and no radius scan when nothing is inside
            d = self._squared_positions(q)
            rp = radius / self.wp
            radius = rp * rp
        else:
            d = self._all_distances(q)
        d[~mask[:n]] = math.inf
        i = int(d.argmin())
        if d[i] > radius:
            return i if d[i] < math.inf else -1
        near = np.flatnonzero(d <= radius)
        if near.size == 1:
            return int(near[0])
        return int(near[key[near].argmin()])

    def nearest(self, q: Sequence[float], mask: np.ndarray | None = None) -> tuple[int, float]:
        """(index, distance) of the nearest point (among ``mask``, a bool array over the points);
        (-1, inf) when there is none."""
        n = self.n
        if n == 0:
            return -1, math.inf
        if n < self._brute_below or self._kd is None:
            if self.wr == 0.0:
                d = self._squared_positions(q)
                if mask is not None:
                    d[~mask[:n]] = math.inf
                i = int(d.argmin())
                return (i, self.wp * math.sqrt(d[i])) if d[i] < math.inf else (-1, math.inf)
            d = self._all_distances(q)
            if mask is not None:
                d[~mask[:n]] = math.inf
            i = int(d.argmin())
            return (i, float(d[i])) if d[i] < math.inf else (-1, math.inf)
        extent = self.extent if math.isfinite(self.extent) else 1e3
        radius = 4.0 * extent / math.sqrt(n)
        for _ in range(8):
            idx = self._within_position(q, radius)
            if mask is not None and idx.size:
                idx = idx[mask[idx]]
            if idx.size:
                d = self.distances(idx, q)
                k = int(np.argmin(d))
                best = float(d[k])
                bound = best / self.wp
                if bound <= radius:
                    return int(idx[k]), best
                # every point that could be closer lies within this position radius
                idx = self._within_position(q, bound)
                if mask is not None:
                    idx = idx[mask[idx]]
                d = self.distances(idx, q)
                k = int(np.argmin(d))
                return int(idx[k]), float(d[k])
            radius *= 4.0
        d = self._all_distances(q)
        if mask is not None:
            d[~mask[:n]] = math.inf
        i = int(np.argmin(d))
        return (i, float(d[i])) if d[i] < math.inf else (-1, math.inf)


def as_termination_condition(ptc: Any) -> "ob.PlannerTerminationCondition":
    """Accept what ``Planner.solve`` may receive from Python: a condition, seconds or a callable.

    ``planner.solve(1.0)`` called from Python reaches the Python override with the float
    (the C++ overload that builds the condition is bypassed), so the planners convert here.
    """
    if isinstance(ptc, ob.PlannerTerminationCondition):
        return ptc
    if isinstance(ptc, (int, float)) and not isinstance(ptc, bool):
        if not ptc > 0:
            raise ParameterError(f"solve time: expected seconds > 0, got {ptc!r}")
        return ob.timedPlannerTerminationCondition(float(ptc))
    if callable(ptc):
        return ob.PlannerTerminationCondition(lambda: bool(ptc()))
    raise ParameterError(
        f"ptc: expected a PlannerTerminationCondition, seconds or a callable, got {type(ptc).__name__}")


class UniformStream:
    """Buffered U[0, 1) draws from a ``numpy.random.Generator``.

    Drawing numpy scalars one at a time costs about a microsecond each; drawing blocks and
    handing out Python floats costs a tenth of that. The sequence depends only on the generator's
    seed, so two planners built with the same seed consume identical streams.
    """

    __slots__ = ("_rng", "_block", "_buf", "_i")

    def __init__(self, rng: np.random.Generator, block: int = 8192) -> None:
        self._rng = rng
        self._block = int(block)
        self._buf: list[float] = []
        self._i = 0

    def __call__(self) -> float:
        """One draw from U[0, 1)."""
        i = self._i
        if i >= len(self._buf):
            self._buf = self._rng.random(self._block).tolist()
            i = 0
        self._i = i + 1
        return self._buf[i]


class SE2Access:
    """Read and write the SE2 part (x, y, yaw) of states of ``space``.

    Supports ``ob.SE2StateSpace`` and a compound space whose first subspace is an
    ``ob.SE2StateSpace`` (for example SE2 x wheel rates). Nearest-neighbour searches use the SE2
    part only, with OMPL's subspace weights; other subspaces do not enter the distance.

    Attributes
    ----------
    pos_weight, rot_weight : float
        Weights of the position and yaw parts in OMPL's distance.
    low, high : tuple of float, m
        Position bounds (x, y) of the SE2 space.
    compound : bool
        True when the SE2 part is subspace 0 of a compound space.
    """

    def __init__(self, space: "ob.StateSpace") -> None:
        if type(space) is ob.SE2StateSpace:
            se2, outer, self.compound = space, 1.0, False
        elif (space.isCompound() and space.getSubspaceCount() > 0
              and type(space.getSubspace(0)) is ob.SE2StateSpace):
            se2, outer, self.compound = space.getSubspace(0), space.getSubspaceWeights()[0], True
            others = [w for w in space.getSubspaceWeights()[1:] if w != 0.0]
            if others:
                log.warning("state space %s: subspaces after SE2 have nonzero weights %s; the Python "
                            "planners' nearest-neighbour search ignores them", space.getName(), others)
        else:
            raise PlanningError(
                f"state space: the Python planners need an SE2StateSpace or a compound space whose "
                f"first subspace is SE2, got {type(space).__name__} {space.getName()!r}")
        w_pos, w_rot = se2.getSubspaceWeights()
        self.pos_weight = float(outer * w_pos)
        self.rot_weight = float(outer * w_rot)
        bounds = se2.getBounds()
        self.low = (float(bounds.low[0]), float(bounds.low[1]))
        self.high = (float(bounds.high[0]), float(bounds.high[1]))
        if not (self.high[0] > self.low[0] and self.high[1] > self.low[1]):
            raise PlanningError(f"state space: SE2 bounds must be nonempty, got low {self.low}, high {self.high}")

    def read(self, state: "ob.State") -> tuple[float, float, float]:
        """(x, y, yaw) of ``state``."""
        s = state[0] if self.compound else state
        return s.getX(), s.getY(), s.getYaw()

    def write(self, state: "ob.State", x: float, y: float, yaw: float) -> None:
        """Set the SE2 part of ``state``; other subspaces are left as they are."""
        s = state[0] if self.compound else state
        s.setX(float(x))
        s.setY(float(y))
        s.setYaw(float(yaw))

    def reader(self) -> Callable[["ob.State"], tuple[float, float, float]]:
        """A fast reader closure (avoids attribute look-ups in the planners' inner loops)."""
        if self.compound:
            def read(state):
                s = state[0]
                return s.getX(), s.getY(), s.getYaw()
        else:
            def read(state):
                return state.getX(), state.getY(), state.getYaw()
        return read


class GoalAccess:
    """Goal test with distance in one call, for the goal types the bindings expose.

    * goals with ``isSatisfiedWithDistance`` (``GoalState``, ``GoalStates``, Python subclasses of
      ``GoalSampleableRegion``): that call;
    * other ``GoalRegion``: ``distanceGoal(s) < threshold``, as ``GoalRegion::isSatisfied``;
    * any other ``Goal``: ``isSatisfied(s)``, distance 0 or infinity.

    ``sample(state)`` fills ``state`` from ``goal.sampleGoal`` when the goal can be sampled.
    """

    def __init__(self, goal: "ob.Goal") -> None:
        if goal is None:
            raise PlanningError("goal: the problem definition has no goal")
        self.goal = goal
        if hasattr(goal, "isSatisfiedWithDistance"):
            self.check = goal.isSatisfiedWithDistance
        elif isinstance(goal, ob.GoalRegion):
            threshold = float(goal.getThreshold())
            distance = goal.distanceGoal

            def check(state):
                d = float(distance(state))
                return d < threshold, d
            self.check = check
        else:
            satisfied = goal.isSatisfied

            def check(state):
                ok = bool(satisfied(state))
                return ok, (0.0 if ok else math.inf)
            self.check = check
        self._sampleable = isinstance(goal, ob.GoalSampleableRegion)

    def can_sample(self) -> bool:
        """True when ``sample`` can produce a goal state now."""
        return self._sampleable and self.goal.maxSampleCount() > 0

    def sample(self, state: "ob.State") -> None:
        """Write a goal sample into ``state`` (deterministic for GoalState/GoalStates)."""
        self.goal.sampleGoal(state)


class PythonControlPlanner(ob.Planner):
    """Base of the Python control planners: seeding, sampling, start/goal handling, paths.

    Parameters
    ----------
    si : oc.SpaceInformation
        Control space information on an SE2 state space (see :class:`SE2Access`) with a
        ``RealVectorControlSpace``.
    name : str
        Planner name (reported with solutions and in benchmark logs).
    seed : int or None
        Seed of the planner's ``numpy.random.Generator``; same seed, same problem, same
        iteration budget: same path. ``clear()`` keeps the generator running (as OMPL planners
        do, so benchmark runs differ); call :meth:`reseed` to restart it.
    goal_bias : float
        Probability of steering towards a goal sample instead of a uniform one.
    max_iterations : int or None
        Stop after this many iterations of one ``solve`` call (None: only the termination
        condition stops). Makes a run reproducible independently of machine speed.
    control_samples : int
        Random (control, duration) pairs tried per expansion toward a target; the one whose
        end is closest to the target (in the space's metric) is kept, as OMPL's
        ``SimpleDirectedControlSampler`` with k samples does (1: a single random control).
    """

    #: Parameter values that give the algorithm as published (see each planner's docstring for
    #: where the package defaults depart from it, and why).
    PUBLISHED: dict[str, Any] = {"control_samples": 1}

    def __init__(self, si: "oc.SpaceInformation", name: str, *, seed: int | None = None,
                 goal_bias: float = 0.05, max_iterations: int | None = None,
                 control_samples: int = 1) -> None:
        super().__init__(si, name)
        if not isinstance(si, oc.SpaceInformation):
            raise PlanningError(f"si: expected a control SpaceInformation, got {type(si).__name__}")
        self._si = si
        self._seed = seed
        self._rng = np.random.default_rng(seed)
        self._uniform = UniformStream(self._rng)
        self.setGoalBias(goal_bias)
        self.setMaxIterations(max_iterations)
        self.setControlSamples(control_samples)
        #: iterations of the last ``solve`` call
        self.last_iterations = 0
        #: counters of the last solve (iterations, tree sizes; filled by subclasses)
        self.last_stats: dict[str, Any] = {}
        self._configured = False

    # -- parameters ---------------------------------------------------------------------------
    def setGoalBias(self, goal_bias: float) -> None:
        """Set the goal bias (probability in [0, 1])."""
        self._goal_bias = check_probability("goal_bias", goal_bias)

    def getGoalBias(self) -> float:
        return self._goal_bias

    def setMaxIterations(self, max_iterations: int | None) -> None:
        """Set the per-solve iteration budget (None: unlimited)."""
        self._max_iterations = None if max_iterations is None else check_int_at_least("max_iterations", max_iterations, 1)

    def getMaxIterations(self) -> int | None:
        return self._max_iterations

    def setControlSamples(self, k: int) -> None:
        """Random controls tried per directed expansion (>= 1; OMPL's ``setNumControlSamples``)."""
        self._control_samples = check_int_at_least("control_samples", k, 1)

    def getControlSamples(self) -> int:
        return self._control_samples

    @property
    def seed(self) -> int | None:
        """The seed the planner's generator was last started from."""
        return self._seed

    def reseed(self, seed: int | None) -> None:
        """Restart the planner's generator from ``seed``."""
        self._seed = seed
        self._rng = np.random.default_rng(seed)
        self._uniform = UniformStream(self._rng)

    def _validate(self) -> None:
        """Check every parameter again (attributes may have been set directly). Subclasses extend."""
        check_probability("goal_bias", self._goal_bias)
        if self._max_iterations is not None:
            check_int_at_least("max_iterations", self._max_iterations, 1)
        check_int_at_least("control_samples", self._control_samples, 1)

    # -- ob.Planner interface -----------------------------------------------------------------
    def _run_base(self, name: str) -> bool:
        """Run the C++ ``ob.Planner.<name>`` once for this call of our override.

        Calling the bound base method from a Python override dispatches virtually through the
        nanobind trampoline, which re-enters the override once when the outer call came from
        Python (not when it came from C++). The nested entry only runs the C++ base and returns
        True; the caller then skips its body, so the body runs exactly once either way.
        """
        flag = "_in_base_" + name
        if getattr(self, flag, False):
            getattr(ob.Planner, name)(self)
            return True
        setattr(self, flag, True)
        try:
            getattr(ob.Planner, name)(self)
        finally:
            setattr(self, flag, False)
        return False

    def setup(self) -> None:
        """Validate parameters and read the spaces; raises ParameterError/PlanningError naming the problem.

        Subclasses extend :meth:`_setup`, not this method.
        """
        if self._run_base("setup"):
            return
        self._setup()

    def _setup(self) -> None:
        self._validate()
        si = self._si
        if not si.isSetup():
            si.setup()
        self._space = SE2Access(si.getStateSpace())
        self._read = self._space.reader()
        cspace = si.getControlSpace()
        if not isinstance(cspace, oc.RealVectorControlSpace):
            raise PlanningError(f"control space: the Python planners need a RealVectorControlSpace, "
                                f"got {type(cspace).__name__}")
        cb = cspace.getBounds()
        self._ctrl_low = [float(v) for v in cb.low]
        self._ctrl_span = [float(h) - float(l) for l, h in zip(cb.low, cb.high)]
        if any(not s >= 0.0 for s in self._ctrl_span):
            raise PlanningError(f"control space: bounds must have low <= high, got {list(cb.low)}, {list(cb.high)}")
        self._ctrl_dim = len(self._ctrl_low)
        self._min_steps = int(si.getMinControlDuration())
        self._max_steps = int(si.getMaxControlDuration())
        if not 1 <= self._min_steps <= self._max_steps:
            raise PlanningError(f"control duration: expected 1 <= min <= max steps, got "
                                f"{self._min_steps}, {self._max_steps}")
        self._dt = float(si.getPropagationStepSize())
        self._ctrl_scratch = si.allocControl()   # for building paths
        self._ctrl_work = si.allocControl()      # for the search (both reused: see the module notes)
        self._wp, self._wr = self._space.pos_weight, self._space.rot_weight
        self._configured = True

    def clear(self) -> None:
        """Forget the tree and solutions (the generator keeps running; see :meth:`reseed`).

        Start states are delivered again by the next ``solve``. Subclasses extend :meth:`_clear`.
        """
        if self._run_base("clear"):
            return
        self._clear()

    def _clear(self) -> None:
        """Reset the planner's own data structures (subclasses)."""

    def _ensure_setup(self) -> None:
        if not self._configured:
            self.setup()

    # -- sampling -------------------------------------------------------------------------------
    def _sample_uniform_xyt(self) -> tuple[float, float, float]:
        """A uniform SE2 sample within the space bounds."""
        u = self._uniform
        lo, hi = self._space.low, self._space.high
        return (lo[0] + (hi[0] - lo[0]) * u(), lo[1] + (hi[1] - lo[1]) * u(), TWO_PI * u() - math.pi)

    def _sample_control(self, control: "oc.Control") -> list[float]:
        """Uniform control within the control bounds, written into ``control``; returns the values."""
        u = self._uniform
        values = [lo + span * u() for lo, span in zip(self._ctrl_low, self._ctrl_span)]
        for i, v in enumerate(values):
            control[i] = v
        return values

    def _write_control(self, control: "oc.Control", values: Sequence[float]) -> None:
        for i, v in enumerate(values):
            control[i] = float(v)

    def _sample_steps(self) -> int:
        """Uniform integer duration in [min, max] control steps."""
        lo, hi = self._min_steps, self._max_steps
        return min(hi, lo + int((hi - lo + 1) * self._uniform()))

    def _distance_xyt(self, a: Sequence[float], b: Sequence[float]) -> float:
        """The space's distance between two (x, y, yaw), with its subspace weights (a heading
        weight of 0 makes it position only)."""
        d = self._wp * math.hypot(a[0] - b[0], a[1] - b[1])
        if self._wr != 0.0:
            dth = abs(a[2] - b[2])
            d += self._wr * (TWO_PI - dth if dth > math.pi else dth)
        return d

    def _propagate_best(self, start: "ob.State", ctrl: "oc.Control", result: "ob.State",
                        spare: "ob.State", *, target: Sequence[float] | None = None,
                        score: Callable[["ob.State"], float] | None = None, k: int | None = None,
                        whole: bool = False) -> tuple[list[float] | None, int, "ob.State", "ob.State"]:
        """Monte-Carlo propagation from ``start``: the best of ``k`` random (control, duration) pairs.

        Each pair is propagated with ``propagateWhileValid``; it counts when it keeps at least the
        minimum duration of valid steps (``whole=True``: when every sampled step is valid). With
        ``k > 1`` the counting pair whose end is closest to ``target`` (x, y, yaw, in the space's
        metric), or of lowest ``score(end_state)``, wins (OMPL's
        ``SimpleDirectedControlSampler::getBestControl``, which keeps the closest of k). With
        ``k == 1`` this is one random control for a random duration. Draws per pair: the
        control's values, then the duration (the order of the planners before k existed).

        Returns
        -------
        values : list of float or None
            The winner's control values (written into ``ctrl``); None when no pair counted.
        steps : int
            Its number of valid steps (the whole sampled duration when ``whole``).
        result, spare : ob.State
            The two state buffers, swapped as needed so that ``result`` holds the winner's end.
        """
        k = self._control_samples if k is None else k
        propagate = self._si.propagateWhileValid
        lo = self._min_steps
        if k == 1:
            values = self._sample_control(ctrl)
            n = self._sample_steps()
            nv = propagate(start, ctrl, n, result)
            if (nv != n) if whole else (nv < lo):
                return None, 0, result, spare
            return values, nv, result, spare
        read = self._read
        dist = self._distance_xyt
        best, best_steps, best_d = None, 0, math.inf
        for _ in range(k):
            values = self._sample_control(ctrl)
            n = self._sample_steps()
            nv = propagate(start, ctrl, n, spare)
            if (nv != n) if whole else (nv < lo):
                continue
            d = score(spare) if score is not None else dist(read(spare), target)
            if d < best_d or best is None:
                best, best_steps, best_d = values, nv, d
                result, spare = spare, result
        if best is not None:
            self._write_control(ctrl, best)
        return best, best_steps, result, spare

    # -- problem --------------------------------------------------------------------------------
    def _new_start_states(self) -> list["ob.State"]:
        """Copies of the start states not seen by this planner yet (OMPL's PlannerInputStates)."""
        pis = self.getPlannerInputStates()
        out = []
        while True:
            st = pis.nextStart()
            if st is None:
                break
            s = self._si.allocState()
            self._si.copyState(s, st)
            out.append(s)
        return out

    def _goal_access(self) -> GoalAccess:
        return GoalAccess(self.getProblemDefinition().getGoal())

    def _make_path(self, states: Sequence["ob.State"], controls: Sequence[Sequence[float]],
                   steps: Sequence[int]) -> "oc.PathControl":
        """A PathControl through ``states`` (n), with ``controls`` and ``steps`` (n - 1) between them."""
        path = oc.PathControl(self._si)
        path.append(states[0])
        c = self._ctrl_scratch
        dt = self._dt
        for s, u, k in zip(states[1:], controls, steps):
            self._write_control(c, u)
            path.append(s, c, float(k) * dt)
        return path

    def _report(self, path: "oc.PathControl", approximate: bool, difference: float) -> None:
        self.getProblemDefinition().addSolutionPath(path, bool(approximate), float(difference), self.getName())

    def _iteration_budget(self) -> float:
        return math.inf if self._max_iterations is None else self._max_iterations
