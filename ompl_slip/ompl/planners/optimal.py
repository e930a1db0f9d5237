"""Asymptotically optimal planning with the time objective: OMPL's geometric optimal planners over
SE2, each motion steered and driven at the checker's top safe speed.

OMPL's control SST never prunes in the 2.0.1 wheel (its ``inactive_`` flag is never set) and
the control planners' random wheel speeds average half the top speed. OMPL's *geometric*
optimal planners (RRT* and its kin) are asymptotically optimal for a cost they are given over
motions between states; this module gives them the rover's motions:

- a **motion** from SE2 state a to b is the steering function's path
  (:func:`ompl_slip.planning.steering.connect`: Dubins at the rover's smallest radius, or turn-drive-turn)
  driven in propagation-step pieces at the largest speed the slip-risk checker accepts;
  the :class:`_MotionValidator` accepts it when every piece passes the checker's step check
  (:func:`ompl_slip.ompl.checker.stepper.step_check`), the same check every control planner's step
  passes;
- the **cost** (:class:`_TimeObjective`) is travel time: a motion's cost is its driven duration
  once the validator has driven it, and before that the cheap estimate at the risk model's safe
  speed per cell and heading (:func:`ompl_slip.planning.steering.estimate_duration`), so RRT*'s k-nearest
  cost comparisons do not each drive a motion through the checker (~1 ms per metre in Python);
- a **state** is valid when its cell has a positive top safe speed (the motions decide the rest).

:class:`SteeredOptimalPlanner` wraps this as a control planner: ``plan(planner="RRTstar")`` runs it
like any registry planner, and its solution is reported as the driven wheel-speed controls
(rad/s, one per step piece) of the whole path, re-driven from the start in one pass, so the
control path is exactly what the checker accepted; ``plan()`` then re-checks it independently
with :meth:`PlanResult.verify` (exact solution only if that passes).
"""

from __future__ import annotations

import gc
import logging
import math
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import control as oc
from ompl import geometric as og

from ompl_slip.errors import PlanningError, unknown_name
from ompl_slip.ompl.planners.python_planner import as_termination_condition
from ompl_slip.ompl.checker.stepper import step_check
from ompl_slip.safety.riskmap import risk_map
from ompl_slip.planning.steering import (DriveSettings, Driven, connect, estimate_duration, heading_speed_cap,
                                speed_cap_lookup, steer)
from ompl_slip.validation import check_int_at_least, check_positive

log = logging.getLogger(__name__)

#: The geometric optimal planners of the ompl 2.0.1 wheel this wrapper runs.
GEOMETRIC_PLANNERS = ("RRTstar", "InformedRRTstar", "BITstar")
#: RRT*'s range (m): a new state is at most this far from its tree neighbour. Measured on slope15
#: (see benchmarks/bench_optimal.py): the cost of a motion through the checker grows with its
#: length, and long motions over the ramp's edges are refused more often.
DEFAULT_RANGE = 2.0


def _key(a: Any, b: Any) -> tuple[float, ...]:
    return (a.getX(), a.getY(), a.getYaw(), b.getX(), b.getY(), b.getYaw())


class _Motions:
    """Motions between SE2 states, driven through the checker once each and cached."""

    def __init__(self, checker: Any, control_si: Any, candidates: int) -> None:
        t, r = checker.terrain, checker.rover
        self.rover = r
        self.step_size = checker.step_size
        self.step = step_check(control_si, checker)
        self.cap = heading_speed_cap(t, r, checker.slip_model, checker.risk_model)
        top = risk_map(t, r, checker.slip_model, checker.risk_model).top_safe_speed
        self.top = speed_cap_lookup(top, t.origin, t.cell_size)
        self.settings = DriveSettings()
        self.candidates = candidates
        self.driven: dict[tuple, float] = {}
        self.estimated: dict[tuple, float] = {}
        self.drives = 0

    def drive(self, q0: tuple, q1: tuple) -> Driven | None:
        return connect(q0, q1, rover=self.rover, step_size=self.step_size, step=self.step, cap=self.cap,
                       settings=self.settings, candidates=self.candidates)

    def duration(self, key: tuple) -> float:
        """Driven duration (inf if refused), computing it once."""
        d = self.driven.get(key)
        if d is None:
            self.drives += 1
            got = self.drive(key[:3], key[3:])
            d = got.duration if got is not None else math.inf
            self.driven[key] = d
        return d

    def cost(self, key: tuple) -> float:
        """Driven duration if known, else the estimate at the speed cap."""
        d = self.driven.get(key)
        if d is not None:
            return d
        e = self.estimated.get(key)
        if e is None:
            paths = steer(key[:3], key[3:], self.rover)[:self.candidates]
            e = min((estimate_duration(key[:3], p, rover=self.rover, cap=self.cap) for p in paths), default=math.inf)
            self.estimated[key] = e
        return e


class _MotionValidator(ob.MotionValidator):
    def __init__(self, si: Any, motions: _Motions) -> None:
        super().__init__(si)
        self._motions = motions

    def checkMotion(self, s1: Any, s2: Any, *rest: Any) -> bool:  # noqa: N802 (OMPL's name)
        return bool(self._motions.duration(_key(s1, s2)) < math.inf)


class _TimeObjective(ob.OptimizationObjective):
    """Travel time (s): states cost nothing, a motion its duration (module docstring)."""

    def __init__(self, si: Any, motions: _Motions, max_speed: float) -> None:
        super().__init__(si)
        self._motions = motions
        self._inv_speed = 1.0 / max_speed
        self.setCostThreshold(ob.Cost(0.0))   # never satisfied: improve until the time is up

    def stateCost(self, s: Any) -> Any:  # noqa: N802
        return ob.Cost(0.0)

    def motionCost(self, s1: Any, s2: Any) -> Any:  # noqa: N802
        return ob.Cost(float(self._motions.cost(_key(s1, s2))))

    def motionCostHeuristic(self, s1: Any, s2: Any) -> Any:  # noqa: N802
        # admissible: the straight line at the rover's top speed
        return ob.Cost(math.hypot(s1.getX() - s2.getX(), s1.getY() - s2.getY()) * self._inv_speed)


class SteeredOptimalPlanner(ob.Planner):
    """A geometric optimal planner of OMPL over SE2 with steered, safety-timed motions (module docstring).

    Parameters
    ----------
    si : oc.SpaceInformation
        The control problem (SE2 state space, wheel-speed controls) the solution is reported on.
    checker : SlipRiskValidityChecker, optional
        Its step check judges every piece of every motion. Default: the one set on ``si``.
    kind : {"RRTstar", "InformedRRTstar", "BITstar"}
        OMPL's geometric planner that searches.
    range : float, m
        Largest distance of a new state from the tree (RRT* kinds).
    candidates : int
        Steering candidates driven per motion (quickest on flat ground first).
    max_iterations : int, optional
        Stop the search after this many iterations as well (with a seeded OMPL generator in a
        fresh process: the same path whatever the machine's speed).
    """

    def __init__(self, si: Any, checker: Any = None, *, kind: str = "RRTstar", range: float = DEFAULT_RANGE,
                 candidates: int = 1, max_iterations: int | None = None) -> None:
        if kind not in GEOMETRIC_PLANNERS:
            raise unknown_name("kind", kind, GEOMETRIC_PLANNERS)
        super().__init__(si, f"Steered{kind}")
        if not isinstance(si, oc.SpaceInformation):
            raise PlanningError(f"si: expected a control SpaceInformation, got {type(si).__name__}")
        from ompl_slip.ompl.checker.validity import SlipRiskValidityChecker

        checker = si.getStateValidityChecker() if checker is None else checker
        if not isinstance(checker, SlipRiskValidityChecker):
            raise PlanningError(f"{self.getName()} needs a SlipRiskValidityChecker, got {type(checker).__name__}")
        self._si = si
        self._checker = checker
        self._kind = kind
        self._range = check_positive("range", range, "m")
        self._candidates = check_int_at_least("candidates", candidates, 1)
        self._max_iterations = None if max_iterations is None else check_int_at_least("max_iterations", max_iterations, 1)
        #: counters of the last solve: motions driven through the checker, geometric states
        self.last_stats: dict[str, Any] = {}

    def solve(self, ptc: Any) -> "ob.PlannerStatus":
        from ompl_slip.ompl.planning.setup import PositionGoal

        ptc = as_termination_condition(ptc)
        if self._max_iterations is not None:
            count = [0]
            limit = self._max_iterations

            def enough() -> bool:
                count[0] += 1
                return count[0] > limit

            ptc = ob.plannerOrTerminationCondition(ptc, ob.PlannerTerminationCondition(enough))
        goal = self.getProblemDefinition().getGoal()
        if not isinstance(goal, PositionGoal):
            raise PlanningError(f"{self.getName()} needs ompl_slip's PositionGoal, got {type(goal).__name__}")
        start = self.getPlannerInputStates().nextStart()
        if start is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        q0 = (start.getX(), start.getY(), start.getYaw())
        motions = _Motions(self._checker, self._si, self._candidates)
        states = self._search(ptc, motions, q0, goal)
        self.last_stats = {"motions_driven": motions.drives, "motions_estimated": len(motions.estimated)}
        if states is None:
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        driven = self._drive_through(motions, states)
        if driven is None:  # pragma: no cover - the same legs were accepted during the search
            log.error("%s: the solution's motions were refused when driven again", self.getName())
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        end = driven.states[-1]
        gx, gy, _ = goal.disc
        self.getProblemDefinition().addSolutionPath(self._control_path(driven), False,
                                                    float(math.hypot(end[0] - gx, end[1] - gy)), self.getName())
        return ob.PlannerStatus(True, False)

    def _search(self, ptc: Any, motions: _Motions, q0: tuple, goal: Any) -> list[tuple] | None:
        """Run the geometric planner; the exact solution's states, or None."""
        cspace = self._si.getStateSpace()
        space = ob.SE2StateSpace()
        b = cspace.getBounds()
        bounds = ob.RealVectorBounds(2)
        for i in range(2):
            bounds.setLow(i, b.low[i])
            bounds.setHigh(i, b.high[i])
        space.setBounds(bounds)
        space.setSubspaceWeight(1, cspace.getSubspaceWeight(1))
        gsi = ob.SpaceInformation(space)
        top = motions.top
        gsi.setStateValidityChecker(lambda s: bool(top(s.getX(), s.getY(), 0.0) > 0.0))
        validator = _MotionValidator(gsi, motions)
        gsi.setMotionValidator(validator)
        gsi.setup()
        pdef = ob.ProblemDefinition(gsi)
        s0 = space.allocState()
        s0.setXY(q0[0], q0[1])
        s0.setYaw(q0[2])
        pdef.addStartState(s0)
        pdef.setGoal(goal)  # the problem's own goal: its samples come from its seeded generator
        objective = _TimeObjective(gsi, motions, self._checker.rover.max_speed)
        pdef.setOptimizationObjective(objective)
        planner = getattr(og, self._kind)(gsi)
        if hasattr(planner, "setRange"):
            planner.setRange(self._range)
        planner.setProblemDefinition(pdef)
        planner.setup()
        planner.solve(ptc)
        states = None
        if pdef.hasExactSolution():
            path = pdef.getSolutionPath()
            states = [(s.getX(), s.getY(), s.getYaw()) for s in path.getStates()]
        self.last_stats_geometric = {"cost": float(pdef.getSolutionPath().cost(objective).value())
                                     if pdef.hasSolution() else math.inf}
        del planner, pdef, objective, validator, gsi, space, s0
        gc.collect()
        return states

    def _drive_through(self, motions: _Motions, states: list[tuple]) -> Driven | None:
        """The solution's motions driven one after the other from the start's exact pose."""
        parts = []
        q = states[0]
        for target in states[1:]:
            d = motions.drive(q, target)
            if d is None:
                return None
            parts.append(d)
            q = tuple(float(v) for v in d.states[-1])
        if not parts:
            return Driven(np.array([states[0]]), np.empty((0, 2)), np.empty(0))
        return Driven(np.concatenate([parts[0].states[:1]] + [p.states[1:] for p in parts]),
                      np.concatenate([p.controls for p in parts]), np.concatenate([p.durations for p in parts]))

    def _control_path(self, driven: Driven) -> "oc.PathControl":
        si = self._si
        path = oc.PathControl(si)
        state = si.allocState()
        control = si.allocControl()  # reused: append copies (allocControl is never freed, see python_planner)
        state.setXY(*driven.states[0, :2])
        state.setYaw(driven.states[0, 2])
        path.append(state)
        for (x, y, yaw), (wl, wr), h in zip(driven.states[1:].tolist(), driven.controls.tolist(),
                                             driven.durations.tolist()):
            state.setXY(x, y)
            state.setYaw(yaw)
            control[0] = wl
            control[1] = wr
            path.append(state, control, h)
        return path


def steered_planner(si: Any, *, kind: str = "RRTstar", max_iterations: int | None = None,
                    range: float = DEFAULT_RANGE) -> SteeredOptimalPlanner:
    """A :class:`SteeredOptimalPlanner` on ``si`` and its checker, as a planner factory.

    ``plan(planner=functools.partial(steered_planner, max_iterations=500), seed=1)`` runs an
    iteration-budgeted search (reproducible: a seeded native run happens in a fresh process).
    """
    return SteeredOptimalPlanner(si, kind=kind, range=range, max_iterations=max_iterations)
