"""The OMPL problem of a :class:`~ompl_slip.planning.problem.Problem`, without a planner.

:func:`build_setup` makes the SE2 state space over the terrain, the rover's control space, the
slip-risk checker and propagator, the start standing still and a :class:`PositionGoal`; the
planners (:mod:`ompl_slip.ompl.planning.registry`), :func:`ompl_slip.plan` and the optimisers all start
from it. :class:`BuildContext` is what a registry factory may use besides the
SpaceInformation. Nothing here imports the planning entry points, so every one of them can
import this module (no import cycle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import control as oc

from ompl_slip.errors import PlanningError
from ompl_slip.ompl.checker.validity import SlipRiskValidityChecker
from ompl_slip.ompl.planners.speed_control import SpeedControl, speed_control_space
from ompl_slip.planning.problem import Problem
from ompl_slip.safety.riskmap import risk_limits
from ompl_slip.planning.steering import heading_speed_cap
from ompl_slip.safety.uncertainty import uncertain_inputs

__all__ = ["BuildContext", "PositionGoal", "Setup", "build_setup", "path_arrays", "solution_arrays"]


@dataclass(frozen=True)
class BuildContext:
    """What a planner factory may use besides the SpaceInformation.

    Attributes
    ----------
    checker : SlipRiskValidityChecker
        For risk-aware parameters (Syclop's free-volume estimates, SST's risk-weighted cost).
    seed : int or None
        Seed for this package's Python planners (reproducible in-process).
    objective : str
        ``"time"`` or ``"risk"`` (see :func:`ompl_slip.plan`).
    risk_weight : float
        Weight of integrated risk in the ``"risk"`` objective (s per unit risk x s).
    grid : int
        Cells per side of Syclop's decomposition.
    """

    checker: Any
    seed: int | None = None
    objective: str = "time"
    risk_weight: float = 1.0
    grid: int = 20


class PositionGoal(ob.GoalSampleableRegion):
    """Goal region: a disc around a position, any heading (the paper leaves the goal heading free).

    Goal samples (for goal bias) are uniform over the disc with a uniform heading, drawn from a
    seeded numpy generator in blocks (one draw per sample costs a Python call each).
    """

    _BLOCK = 1024

    def __init__(self, si: Any, x: float, y: float, tolerance: float, seed: int | None) -> None:
        super().__init__(si)
        self.setThreshold(tolerance)
        self._x, self._y, self._r = float(x), float(y), float(tolerance)
        self._rng = np.random.default_rng(seed)
        self._samples: list = []

    @property
    def disc(self) -> tuple[float, float, float]:
        """``(x, y, radius)`` of the goal disc, m."""
        return self._x, self._y, self._r

    def distanceGoal(self, state: Any) -> float:  # noqa: N802 (OMPL's name)
        return math.hypot(state.getX() - self._x, state.getY() - self._y)

    def sampleGoal(self, state: Any) -> None:  # noqa: N802
        if not self._samples:
            u = self._rng.random((self._BLOCK, 3))
            r = self._r * np.sqrt(u[:, 0])
            a = 2.0 * math.pi * u[:, 1]
            self._samples = np.column_stack([self._x + r * np.cos(a), self._y + r * np.sin(a),
                                             2.0 * math.pi * u[:, 2] - math.pi]).tolist()[::-1]
        x, y, yaw = self._samples.pop()
        state.setXY(x, y)
        state.setYaw(yaw)

    def maxSampleCount(self) -> int:  # noqa: N802
        return 2**31 - 1


@dataclass(eq=False)
class Setup:
    """A ready OMPL problem (see :func:`build_setup`); keep it in function scope, then drop it.

    Attributes
    ----------
    ss : oc.SimpleSetup
    si : oc.SpaceInformation
    checker : SlipRiskValidityChecker
        Also the propagator (``checker.propagate``).
    problem : Problem
        What the setup solves.
    """

    ss: Any
    si: Any
    checker: SlipRiskValidityChecker
    problem: Problem
    speed_control: SpeedControl | None = None

    def context(self, seed: int | None) -> BuildContext:
        """What registry factories need to build a planner for this problem."""
        options = self.problem.options
        return BuildContext(checker=self.checker, seed=seed, objective=options.objective,
                            risk_weight=options.risk_weight, grid=options.syclop_grid)


def build_setup(problem: Problem, seed: int | None = None) -> Setup:
    """The OMPL problem of :func:`plan`, without a planner.

    SE2 over the terrain's bounds (heading weight from the problem's options), the rover's
    wheel-speed control space, the slip-risk checker and propagator, the start standing still
    and a position goal (whose goal samples ``seed`` seeds). Raises :class:`PlanningError` for
    an unsafe start or untraversable goal.
    """
    terrain, rover, slip_model, options = problem.terrain, problem.rover, problem.slip_model, problem.options
    start, goal = problem.start, problem.goal
    xmin, ymin, xmax, ymax = terrain.bounds
    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, xmin)
    bounds.setLow(1, ymin)
    bounds.setHigh(0, xmax)
    bounds.setHigh(1, ymax)
    space.setBounds(bounds)
    space.setSubspaceWeight(1, options.heading_weight)
    if options.control == "safe_speed":
        cspace = speed_control_space(space, options.speed_fraction_low)
    else:
        cspace = oc.RealVectorControlSpace(space, 2)
        cb = ob.RealVectorBounds(2)
        cb.setLow(rover.omega_min)
        cb.setHigh(rover.omega_max)
        cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(options.step_size)
    si.setMinMaxControlDuration(options.min_control_steps, options.max_control_steps)
    checker = SlipRiskValidityChecker(si, terrain, rover, slip_model, problem.risk,
                                      nominal_speed=options.nominal_speed, propagator=problem.propagator,
                                      uncertainty=problem.uncertainty)
    # the models the speed cap and the standstill check judge with: the exact inputs (under declared
    # errors a relaxation of the checker's safe set, and the same at standstill: uncertain_inputs)
    cap_terrain, cap_model, cap_risk = uncertain_inputs(problem.terrain, rover, slip_model, problem.risk,
                                                        problem.uncertainty)
    ss.setStateValidityChecker(checker)
    speed = None
    if options.control == "safe_speed":
        speed = SpeedControl(rover, heading_speed_cap(cap_terrain, rover, cap_model, cap_risk),
                             checker.propagate, options.speed_fraction_low)
    ss.setStatePropagator(checker.propagate if speed is None else speed.propagate)

    # the start: standing still; refuse a start that is unsafe already
    if not risk_limits(slip_model, cap_risk).standstill_safe:    # the same on every slope: say so
        rs, rb = cap_risk.risks(slip_model.a[4], slip_model.b[4])
        raise PlanningError(f"standing still is unsafe everywhere with these models, so the start is "
                            f"already unsafe standing still: rho(R_s) = {rs:.3f}, rho(R_beta) = {rb:.3f} at "
                            f"s = a5 = {slip_model.a[4]:g}, beta = b5 = {slip_model.b[4]:g} (both must be "
                            f"< 1): nothing is traversable")
    x, y, yaw = start
    checker.register(x, y, yaw)
    bs, bb, _, _ = checker.step_risks(x, y, yaw, checker.record_of(x, y, yaw))
    if not (bs < 1.0 and bb < 1.0):
        if not math.isfinite(bs):
            raise PlanningError(f"start ({x:g}, {y:g}) is on a slope outside the slip model's "
                                f"domain (max {math.degrees(slip_model.max_slope):g} deg), the terrain's edge, "
                                f"or a wall or a step (docs/ground.md)")
        raise PlanningError(f"start ({x:g}, {y:g}) is already unsafe standing still: "
                            f"rho(R_s) = {bs:.3f}, rho(R_beta) = {bb:.3f} (both must be < 1)")
    if not checker.table.traversable(goal[0], goal[1]):
        raise PlanningError(f"goal ({goal[0]:g}, {goal[1]:g}) is on a slope outside the slip "
                            f"model's domain, the terrain's edge, or a wall or a step: not traversable")
    s0 = space.allocState()
    s0.setXY(x, y)
    s0.setYaw(yaw)
    ss.addStartState(s0)
    ss.setGoal(PositionGoal(si, goal[0], goal[1], problem.goal_tolerance, seed))
    return Setup(ss=ss, si=si, checker=checker, problem=problem, speed_control=speed)


def path_arrays(path: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(states (n, 3), controls (n-1, 2), durations (n-1,))`` of an ``oc.PathControl``."""
    states = np.array([[s.getX(), s.getY(), s.getYaw()] for s in path.getStates()]).reshape(-1, 3)
    controls = np.array([[c[0], c[1]] for c in path.getControls()]).reshape(-1, 2)
    durations = np.array(list(path.getControlDurations()), dtype=float)
    return states, controls, durations


def solution_arrays(setup: Setup, path: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`path_arrays` of a solution of ``setup``, with wheel-speed controls (rad/s) in
    every control mode (the ``"safe_speed"`` mode's controls are converted)."""
    states, controls, durations = path_arrays(path)
    if setup.speed_control is not None:
        states, controls, durations = setup.speed_control.wheel_path(
            setup.si.getStateSpace(), states, controls, durations, setup.si.getPropagationStepSize())
    return states, controls, durations
