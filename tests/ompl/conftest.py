"""Toy SE2 car problem for the Python control planners, and an independent path checker.

A differential-drive rover (wheel speeds as controls, closed-form arc per step) in a 20 m x 20 m
world with a 1 m thick wall at x = 10 that has a 3 m gap at y in [12, 15]. Start (2, 2, 0), goal
(18, 18) with a 0.5 m position tolerance.

The planners see an obstacle inflated by ``PLANNING_MARGIN``; the checker re-integrates the
path's controls with its own numpy kinematics every ``CHECK_DT`` seconds and tests every point
against the real obstacle. One propagation step moves at most ``MAX_WHEEL_SPEED * STEP_SIZE``
= 0.1 m, so a chord between two planner-valid step states (each >= margin from the real wall)
cannot reach the real wall: margin 0.1 m > chord / 2.

OMPL objects live in function scope (the fixture returns a factory; each test builds its own
problem and drops it), so nothing survives to interpreter exit ("nanobind: leaked").
"""

from __future__ import annotations

import gc
import math
import types
from dataclasses import dataclass, field

import numpy as np
import pytest
from ompl import base as ob
from ompl import control as oc

WORLD = 20.0                  # m, square world [0, WORLD]^2
WALL_X = (9.5, 10.5)          # m, wall slab in x
GAP_Y = (12.0, 15.0)          # m, the gap in the wall
PLANNING_MARGIN = 0.1         # m, obstacle inflation seen by the planners
WHEEL_BASE = 0.5              # m, distance between the wheels
MAX_WHEEL_SPEED = 1.0         # m/s
MIN_WHEEL_SPEED = -0.5        # m/s (reverse allowed, so the rover can spin in place)
STEP_SIZE = 0.1               # s, propagation step
MIN_STEPS, MAX_STEPS = 1, 20  # control duration in steps
START = (2.0, 2.0, 0.0)
GOAL_XY = (18.0, 18.0)
GOAL_TOLERANCE = 0.5          # m, position only
CHECK_DT = 0.01               # s, independent re-integration step
# Named tolerances of the checks below.
STATE_MATCH_ATOL = 1e-6       # m / rad: re-integrated segment ends vs. the path's own states
ARC_STRAIGHT_EPS = 1e-9       # rad/s: below this yaw rate the arc is integrated as a straight line


def wheel_rates_to_twist(vl, vr):
    """(v m/s, omega rad/s) of a differential drive from wheel speeds (m/s)."""
    return 0.5 * (vl + vr), (vr - vl) / WHEEL_BASE


def arc(x, y, yaw, v, w, t):
    """Closed-form pose after driving (v, w) for time t from (x, y, yaw); numpy broadcasting."""
    t = np.asarray(t, dtype=float)
    th = yaw + w * t
    if abs(w) < ARC_STRAIGHT_EPS:
        return x + v * t * math.cos(yaw), y + v * t * math.sin(yaw), th
    r = v / w
    return x + r * (np.sin(th) - math.sin(yaw)), y - r * (np.cos(th) - math.cos(yaw)), th


def wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def in_wall(x, y, margin=0.0):
    """True where (x, y) is inside the wall inflated by ``margin``."""
    x = np.asarray(x)
    y = np.asarray(y)
    in_slab = (x > WALL_X[0] - margin) & (x < WALL_X[1] + margin)
    in_gap = (y > GAP_Y[0] + margin) & (y < GAP_Y[1] - margin)
    return in_slab & ~in_gap


def valid_xy(x, y, margin=0.0):
    """True where (x, y) is in the world (shrunk by ``margin``) and outside the (inflated) wall."""
    x = np.asarray(x)
    y = np.asarray(y)
    inside = (x >= margin) & (x <= WORLD - margin) & (y >= margin) & (y <= WORLD - margin)
    return inside & ~in_wall(x, y, margin)


def propagate(start, control, duration, result):
    """OMPL state propagator: exact arc with scalar math (the checker uses numpy's :func:`arc`);
    yaw wrapped to [-pi, pi) (OMPL's SO2 range)."""
    vl, vr = control[0], control[1]
    v = 0.5 * (vl + vr)
    w = (vr - vl) / WHEEL_BASE
    x, y, th = start.getX(), start.getY(), start.getYaw()
    th1 = th + w * duration
    if abs(w) < ARC_STRAIGHT_EPS:
        x += v * duration * math.cos(th)
        y += v * duration * math.sin(th)
    else:
        r = v / w
        x += r * (math.sin(th1) - math.sin(th))
        y -= r * (math.cos(th1) - math.cos(th))
    result.setX(x)
    result.setY(y)
    result.setYaw((th1 + math.pi) % (2.0 * math.pi) - math.pi)


def is_valid(state):
    """OMPL validity checker on the inflated obstacle; returns a Python bool."""
    x, y = state.getX(), state.getY()
    m = PLANNING_MARGIN
    if not (m <= x <= WORLD - m and m <= y <= WORLD - m):
        return False
    if WALL_X[0] - m < x < WALL_X[1] + m and not (GAP_Y[0] + m < y < GAP_Y[1] - m):
        return False
    return True


def _se2(state):
    """The SE2 part of a toy state (the state itself, or part 0 of a compound state)."""
    return state if isinstance(state, ob.SE2StateType) else state[0]


class PositionGoal(ob.GoalSampleableRegion):
    """Goal: within ``GOAL_TOLERANCE`` of ``GOAL_XY`` in position; any heading."""

    def __init__(self, si):
        super().__init__(si)
        self.setThreshold(GOAL_TOLERANCE)

    def distanceGoal(self, state):
        s = _se2(state)
        return float(math.hypot(s.getX() - GOAL_XY[0], s.getY() - GOAL_XY[1]))

    def sampleGoal(self, state):
        s = _se2(state)
        s.setX(GOAL_XY[0])
        s.setY(GOAL_XY[1])
        s.setYaw(math.pi / 4)

    def maxSampleCount(self):
        return 1


@dataclass
class Toy:
    """One instance of the toy problem: a control SimpleSetup and its parts."""

    ss: object
    si: object
    space: object
    goal: object
    extra: list = field(default_factory=list)

    @property
    def pdef(self):
        return self.ss.getProblemDefinition()

    def release(self):
        """Drop the OMPL objects (call at the end of a test that keeps them in a closure)."""
        self.extra.clear()
        self.ss = self.si = self.space = self.goal = None
        gc.collect()


def propagate_compound(start, control, duration, result):
    """Propagator of the compound toy (SE2 x wheel speeds): the SE2 part as :func:`propagate`,
    the wheel-speed part records the control that produced the state."""
    propagate(start[0], control, duration, result[0])
    result[1][0] = control[0]
    result[1][1] = control[1]


def is_valid_compound(state):
    return is_valid(state[0])


def build_toy(goal_kind: str = "position", state_space: str = "se2") -> Toy:
    """Build the toy problem.

    Parameters
    ----------
    goal_kind : {'position', 'state'}
        :class:`PositionGoal` (any heading) or an ``ob.GoalState`` at yaw 0 (SE2 distance).
    state_space : {'se2', 'compound'}
        ``ob.SE2StateSpace``, or SE2 x R^2 (wheel speeds, weight 0) like a rover whose state
        carries the control that produced it.
    """
    se2 = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0.0)
    b.setHigh(WORLD)
    se2.setBounds(b)
    if state_space == "se2":
        space = se2
    elif state_space == "compound":
        wheels = ob.RealVectorStateSpace(2)
        wb = ob.RealVectorBounds(2)
        wb.setLow(MIN_WHEEL_SPEED)
        wb.setHigh(MAX_WHEEL_SPEED)
        wheels.setBounds(wb)
        space = ob.CompoundStateSpace()
        space.addSubspace(se2, 1.0)
        space.addSubspace(wheels, 0.0)
    else:
        raise ValueError(state_space)
    cspace = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(MIN_WHEEL_SPEED)
    cb.setHigh(MAX_WHEEL_SPEED)
    cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(STEP_SIZE)
    si.setMinMaxControlDuration(MIN_STEPS, MAX_STEPS)
    if state_space == "se2":
        ss.setStatePropagator(propagate)
        ss.setStateValidityChecker(is_valid)
    else:
        ss.setStatePropagator(propagate_compound)
        ss.setStateValidityChecker(is_valid_compound)

    def make_state(x, y, yaw):
        s = si.allocState()
        q = _se2(s)
        q.setX(x)
        q.setY(y)
        q.setYaw(yaw)
        if state_space == "compound":
            s[1][0] = 0.0
            s[1][1] = 0.0
        return s

    start = make_state(*START)
    if goal_kind == "position":
        goal = PositionGoal(si)
        ss.setStartState(start)
        ss.setGoal(goal)
    elif goal_kind == "state":
        ss.setStartAndGoalStates(start, make_state(GOAL_XY[0], GOAL_XY[1], 0.0), GOAL_TOLERANCE)
        goal = ss.getProblemDefinition().getGoal()
    else:
        raise ValueError(goal_kind)
    return Toy(ss=ss, si=si, space=space, goal=goal)


@dataclass
class PathCheck:
    """Result of :func:`check_path`."""

    n_points: int
    all_valid: bool
    first_invalid: tuple | None
    end_xy: tuple
    end_goal_distance: float
    max_state_mismatch: float
    duration: float


def path_arrays(path):
    """(states (n, 3), controls (n-1, 2), durations (n-1,)) of an oc.PathControl, as numpy."""
    states = np.array([[_se2(s).getX(), _se2(s).getY(), _se2(s).getYaw()] for s in path.getStates()])
    controls = np.array([[c[0], c[1]] for c in path.getControls()]).reshape(-1, 2)
    durations = np.array(path.getControlDurations(), dtype=float)
    return states, controls, durations


def check_path(path) -> PathCheck:
    """Re-integrate ``path``'s controls from START every CHECK_DT s with numpy, check every point.

    Independent of the planner and of the OMPL propagator: integration restarts from START (not
    from the path's states), and the path's states are only compared with the re-integrated
    segment ends (``max_state_mismatch``).
    """
    states, controls, durations = path_arrays(path)
    x, y, th = START
    pts = [np.array([[x, y]])]
    mismatch = float(np.max(np.abs(states[0] - np.array(START))))
    for (vl, vr), T, target in zip(controls, durations, states[1:]):
        v, w = wheel_rates_to_twist(vl, vr)
        n = max(1, int(math.ceil(T / CHECK_DT)))
        t = np.linspace(0.0, T, n + 1)
        xs, ys, ths = arc(x, y, th, v, w, t)
        pts.append(np.column_stack([xs, ys]))
        x, y, th = float(xs[-1]), float(ys[-1]), float(wrap(ths[-1]))
        d_yaw = abs(float(wrap(th - target[2])))
        mismatch = max(mismatch, abs(x - target[0]), abs(y - target[1]), d_yaw)
    pts = np.vstack(pts)
    ok = valid_xy(pts[:, 0], pts[:, 1])
    bad = None if ok.all() else tuple(pts[np.argmin(ok)])
    return PathCheck(n_points=len(pts), all_valid=bool(ok.all()), first_invalid=bad, end_xy=(x, y),
                     end_goal_distance=math.hypot(x - GOAL_XY[0], y - GOAL_XY[1]),
                     max_state_mismatch=mismatch, duration=float(durations.sum()))


def assert_exact_and_valid(toy: Toy, status) -> PathCheck:
    """The status is EXACT_SOLUTION, the pdef agrees, and the path passes :func:`check_path`."""
    assert status == ob.PlannerStatus.EXACT_SOLUTION, status.asString()
    assert status.asString() == "Exact solution"
    pdef = toy.pdef
    assert pdef.hasExactSolution()
    assert not pdef.hasApproximateSolution()
    res = check_path(pdef.getSolutionPath())
    assert res.max_state_mismatch < STATE_MATCH_ATOL, res
    assert res.all_valid, res
    assert res.end_goal_distance < GOAL_TOLERANCE + STATE_MATCH_ATOL, res
    return res


@pytest.fixture
def make_toy():
    """Factory fixture: ``make_toy(goal_kind='position', state_space='se2')`` builds a fresh toy problem."""
    made: list[Toy] = []

    def factory(goal_kind: str = "position", state_space: str = "se2") -> Toy:
        toy = build_toy(goal_kind, state_space)
        made.append(toy)
        return toy

    yield factory
    for toy in made:
        toy.release()
    made.clear()
    gc.collect()


@pytest.fixture
def toy_lib():
    """The toy problem's constants and checkers (tests use ``toy_lib.check_path`` etc.)."""
    return types.SimpleNamespace(
        build_toy=build_toy, check_path=check_path, assert_exact_and_valid=assert_exact_and_valid,
        path_arrays=path_arrays, valid_xy=valid_xy, in_wall=in_wall, arc=arc,
        START=START, GOAL_XY=GOAL_XY, GOAL_TOLERANCE=GOAL_TOLERANCE, WORLD=WORLD, WALL_X=WALL_X,
        GAP_Y=GAP_Y, PLANNING_MARGIN=PLANNING_MARGIN, STEP_SIZE=STEP_SIZE, STATE_MATCH_ATOL=STATE_MATCH_ATOL)


# -- the paper's Section 4.3 problem, for the Python planners ----------------------------------

SLOPE15_START = (10.0, 3.0, math.pi / 2)   # m, m, rad: facing the ramp (terrains/scenarios.json)
SLOPE15_GOAL = (10.0, 17.0)                # m, on the plateau
SLOPE15_TOLERANCE = 0.5                    # m


@dataclass
class Slope15Run:
    """Outcome of :func:`slope15_run`: the status, the planner (its tree stays inspectable until the
    test ends) and, for an exact solution, a :class:`~ompl_slip.planning.plan_result.PlanResult` of the path
    (``result.verify()`` re-simulates it independently of OMPL)."""

    status: object
    planner: object
    result: object = None
    setup: object = None

    @property
    def exact(self) -> bool:
        return self.status == ob.PlannerStatus.EXACT_SOLUTION


@pytest.fixture
def slope15_run(slope15):
    """Factory fixture: ``slope15_run(make_planner, mass=50.0, seed=0)`` builds slope15 (start
    (10, 3) facing +y, goal (10, 17) within 0.5 m, alpha 0.7, the ideal propagator) exactly as
    :func:`ompl_slip.plan` does (``build_setup``; ``seed`` seeds the goal sampler), solves it with
    the planner ``make_planner(setup)`` returns (``setup.si``, ``setup.context(seed)``
    for the registry), which should have an iteration budget: the time limit is a generous 120 s,
    so runs do not depend on the machine. Returns a :class:`Slope15Run`."""
    from ompl_slip import Rover
    from ompl_slip.ompl.planning.solve import build_setup, path_arrays
    from ompl_slip.planning.plan_result import PlanResult
    from ompl_slip.planning.problem import Problem

    made: list[Slope15Run] = []

    def run(make_planner, mass: float = 50.0, seed: int = 0) -> Slope15Run:
        problem = Problem(slope15, SLOPE15_START, SLOPE15_GOAL, SLOPE15_TOLERANCE, rover=Rover(mass=mass))
        setup = build_setup(problem, seed)
        planner = make_planner(setup)
        setup.ss.setPlanner(planner)
        setup.ss.setup()
        out = Slope15Run(status=setup.ss.solve(120.0), planner=planner, setup=setup)
        made.append(out)
        if out.exact:
            states, controls, durations = path_arrays(setup.ss.getSolutionPath())
            out.result = PlanResult(
                problem=problem, status="Exact solution", solved=False, planner=planner.getName(),
                planner_ran=planner.getName(), implementation="python", solve_time=math.nan, states=states,
                controls=controls, durations=durations, seed=seed)
        return out

    yield run
    for r in made:   # the planner's states first, then the problem they belong to
        r.planner = r.setup = r.result = None
    made.clear()
    gc.collect()
