"""The base of the pure-Python control planners (SST, PDST, Syclop): ``solve()`` and its bookkeeping.

The ompl 2.0.1 wheel cannot construct ``oc.SST`` / ``oc.PDST`` and its Syclop guidance is broken
(see :mod:`ompl_slip.ompl.planning.native`), so this package carries its own implementations as
``ob.Planner`` subclasses. As in OMPL's own ``Syclop``, the base class owns :meth:`solve`: the
opening (termination condition, setup, the problem's new start states handed to the planner's
``_initialize``), the growth loop's budget, and the closing (the exact solution if there is one,
else the approximate one, else TIMEOUT). Each planner implements only its own steps, named after
its paper and OMPL's class: ``_initialize``, ``_grow`` (the loop, with the steps it calls) and
``_solution_path``. What they share lives here and beside it:

* :class:`PythonControlPlanner`: parameters (each validated once, by its setter), seeding,
  directed Monte-Carlo propagation (:meth:`~PythonControlPlanner._propagate_best`, the best of
  ``control_samples`` random controls towards a target), start states, solution paths;
* :class:`SE2Access`: reads the SE2 part of a state, for a plain ``ob.SE2StateSpace`` or a
  compound space whose first subspace is SE2;
* :class:`GoalAccess`: one-call goal test with distance for every goal type the bindings expose;
* :mod:`ompl_slip.ompl.planners.nearest` (:class:`~ompl_slip.ompl.planners.nearest.SE2Index`, exact nearest and
  radius queries in OMPL's SE2 metric) and :mod:`ompl_slip.ompl.planners.sampling` (the planner's own
  seeded draws).

Each planner's ``PUBLISHED`` dict holds the parameter values that give its algorithm as
published; its docstring says where the defaults depart from it, and why.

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

from ompl import base as ob
from ompl import control as oc

from ompl_slip.errors import ParameterError, PlanningError
from ompl_slip.ompl.planners.nearest import SE2Index
from ompl_slip.ompl.planners.sampling import Sampler
from ompl_slip.validation import check_int_at_least, check_probability

__all__ = ["GoalAccess", "PythonControlPlanner", "SE2Access", "as_termination_condition", "at_least", "optional",
           "planner_param"]

log = logging.getLogger(__name__)


def planner_param(name: str, check: Callable[[str, Any], Any], doc: str) -> tuple[Callable, Callable]:
    """OMPL-style ``set<Name>`` / ``get<Name>`` of one validated planner parameter.

    The value is checked by ``check(name, value)`` (the check names the argument in its error)
    and kept in ``self._<name>``; a planner declares each parameter once in its class body:
    ``setPruningRadius, getPruningRadius = planner_param("pruning_radius", check_nonnegative, doc)``.
    """
    attr = "_" + name

    def setter(self, value) -> None:
        setattr(self, attr, check(name, value))

    def getter(self):
        return getattr(self, attr)

    setter.__doc__ = doc
    getter.__doc__ = f"The planner's ``{name}`` (see the setter)."
    return setter, getter


def at_least(minimum: int) -> Callable[[str, Any], int]:
    """The check of an integer parameter >= ``minimum``, for :func:`planner_param`."""
    return lambda name, value: check_int_at_least(name, value, minimum)


def optional(check: Callable[[str, Any], Any]) -> Callable[[str, Any], Any]:
    """``check``, with None accepted as None (no budget), for :func:`planner_param`."""
    return lambda name, value: None if value is None else check(name, value)

TWO_PI = 2.0 * math.pi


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


class SE2Access:
    """Read the SE2 part (x, y, yaw) of states of ``space``.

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
    """Base of the Python control planners: ``solve()``, seeding, sampling, start/goal handling, paths.

    Subclasses implement :meth:`_initialize` (add the new start states), :meth:`_grow` (the
    search loop) and :meth:`_solution_path`, and record solutions with :meth:`_found_exact` /
    :meth:`_offer_approximate`; :meth:`solve` does the rest.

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
    #: Whether the planner keeps improving after its first exact solution (SST) or stops (the rest).
    ANYTIME = False

    def __init__(self, si: "oc.SpaceInformation", name: str, *, seed: int | None = None,
                 goal_bias: float = 0.05, max_iterations: int | None = None,
                 control_samples: int = 1) -> None:
        super().__init__(si, name)
        if not isinstance(si, oc.SpaceInformation):
            raise PlanningError(f"si: expected a control SpaceInformation, got {type(si).__name__}")
        self._si = si
        self._sampler = Sampler(seed)
        self.setGoalBias(goal_bias)
        self.setMaxIterations(max_iterations)
        self.setControlSamples(control_samples)
        #: iterations of the last ``solve`` call
        self.last_iterations = 0
        #: counters of the last solve (iterations, tree sizes; filled by subclasses)
        self.last_stats: dict[str, Any] = {}
        self._configured = False
        self._exact: tuple[Any, float] | None = None    # (planner's key, goal distance)
        self._approx: tuple[Any, float] | None = None

    # -- parameters ---------------------------------------------------------------------------
    setGoalBias, getGoalBias = planner_param(
        "goal_bias", check_probability, "Set the goal bias (probability in [0, 1]).")
    setMaxIterations, getMaxIterations = planner_param(
        "max_iterations", optional(at_least(1)), "Set the per-solve iteration budget (None: unlimited).")
    setControlSamples, getControlSamples = planner_param(
        "control_samples", at_least(1),
        "Random controls tried per directed expansion (>= 1; OMPL's ``setNumControlSamples``).")

    @property
    def seed(self) -> int | None:
        """The seed the planner's generator was last started from."""
        return self._sampler.seed

    def reseed(self, seed: int | None) -> None:
        """Restart the planner's generator from ``seed``."""
        self._sampler.reseed(seed)

    @property
    def _rng(self):
        """The planner's ``numpy.random.Generator`` (its U[0, 1) stream buffers from it)."""
        return self._sampler.rng

    @property
    def _uniform(self):
        """The planner's U[0, 1) stream (:class:`~ompl_slip.ompl.planners.sampling.UniformStream`)."""
        return self._sampler.uniform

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
        """Read the spaces; raises PlanningError naming what the planners cannot handle.

        Subclasses extend :meth:`_setup`, not this method.
        """
        if self._run_base("setup"):
            return
        self._setup()

    def _setup(self) -> None:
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
        self._sampler.configure(self._space.low, self._space.high, self._ctrl_low, self._ctrl_span,
                                self._min_steps, self._max_steps)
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
        """Reset the planner's own data structures (subclasses extend)."""
        self._exact = self._approx = None

    def _ensure_setup(self) -> None:
        if not self._configured:
            self.setup()

    # -- sampling -------------------------------------------------------------------------------
    def _sample_uniform_xyt(self) -> tuple[float, float, float]:
        """A uniform SE2 sample within the space bounds."""
        return self._sampler.se2()

    def _write_control(self, control: "oc.Control", values: Sequence[float]) -> None:
        for i, v in enumerate(values):
            control[i] = float(v)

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
        sample_control, sample_steps = self._sampler.control, self._sampler.steps
        lo = self._min_steps
        if k == 1:
            values = sample_control(ctrl)
            n = sample_steps()
            nv = propagate(start, ctrl, n, result)
            if (nv != n) if whole else (nv < lo):
                return None, 0, result, spare
            return values, nv, result, spare
        read = self._read
        dist = self._distance_xyt
        best, best_steps, best_d = None, 0, math.inf
        for _ in range(k):
            values = sample_control(ctrl)
            n = sample_steps()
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

    def _new_index(self) -> SE2Index:
        """An empty nearest-neighbour index in this space's metric (after setup)."""
        return SE2Index.over(self._space)

    # -- solve: the opening, the loop's budget and the closing are the same for every planner ----
    def solve(self, ptc) -> "ob.PlannerStatus":
        """Grow the search until ``ptc``, ``max_iterations`` or (unless :attr:`ANYTIME`) the
        first exact solution; report the exact solution, else the approximate one, else TIMEOUT.

        ``ptc`` may be a termination condition, seconds or a callable
        (:func:`as_termination_condition`).
        """
        ptc = as_termination_condition(ptc)
        self._ensure_setup()
        self.checkValidity()
        pdef = self.getProblemDefinition()
        iterations = 0
        if self.ANYTIME or self._exact is None:
            goal = self._goal_access()
            status = self._initialize(self._new_start_states(), goal, ptc)
            if status is not None:
                return status
            if self.ANYTIME or self._exact is None:
                iterations = self._grow(goal, ptc, self._iteration_budget())
            self.last_stats = {"iterations": iterations, **self._statistics()}
        self.last_iterations = iterations
        if self._exact is not None:
            if not pdef.hasExactSolution():
                self._report(self._solution_path(self._exact[0]), False, self._exact[1])
            return ob.PlannerStatus(True, False)
        if self._approx is not None:
            self._report(self._solution_path(self._approx[0]), True, self._approx[1])
            return ob.PlannerStatus(True, True)
        return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)

    def _initialize(self, starts: list["ob.State"], goal: GoalAccess, ptc) -> "ob.PlannerStatus | None":
        """Add the problem's new start states to the search (OMPL's ``initializeTree``); return a
        status to stop ``solve`` with (:meth:`_no_start`), else None."""
        raise NotImplementedError

    def _grow(self, goal: GoalAccess, ptc, budget: float) -> int:
        """The search loop: grow until ``ptc``, ``budget`` iterations or a solution that ends it;
        return the iterations run."""
        raise NotImplementedError

    def _solution_path(self, key: Any) -> "oc.PathControl":
        """The PathControl of a solution recorded under ``key``."""
        raise NotImplementedError

    def _statistics(self) -> dict[str, Any]:
        """Counters of the search for :attr:`last_stats` (subclasses)."""
        return {}

    def _found_exact(self, key: Any, distance: float) -> None:
        """Record an exact solution (``distance``: its goal distance)."""
        self._exact = (key, float(distance))

    def _offer_approximate(self, key: Any, distance: float) -> None:
        """Keep ``key`` as the approximate solution if it ends closer to the goal than the last."""
        if self._approx is None or distance < self._approx[1]:
            self._approx = (key, float(distance))

    def _no_start(self) -> "ob.PlannerStatus":
        log.error("%s: there are no valid initial states", self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
