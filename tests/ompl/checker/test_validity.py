"""The OMPL glue: propagator against independent integration, checker decisions, embedding.

OMPL objects are built inside each test (nothing outlives it: no nanobind leak report).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ompl import base as ob
from ompl import control as oc
from ompl import geometric as og

from ompl_slip import ParameterError, PlanningError, RiskModel, Rover, SlipModel, UnknownNameError, UnrecordedStateError
from ompl_slip.ompl.checker.validity import SlipRiskValidityChecker
from ompl_slip.safety.step_check.hot_path import _fast
from ompl_slip.motion.rover import wrap_angle
from ompl_slip.motion.trajectory import evaluate, simulate

STEP = 0.25
needs_compiled = pytest.mark.skipif(_fast is None, reason="ompl_slip.safety.step_check._fast was not built")


def control_si(terrain, rover=Rover(), step=STEP):
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    x0, y0, x1, y1 = terrain.bounds
    b.setLow(0, x0)
    b.setLow(1, y0)
    b.setHigh(0, x1)
    b.setHigh(1, y1)
    space.setBounds(b)
    cs = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(rover.omega_min)
    cb.setHigh(rover.omega_max)
    cs.setBounds(cb)
    si = oc.SpaceInformation(space, cs)
    si.setPropagationStepSize(step)
    si.setMinMaxControlDuration(1, 40)
    return space, si


def drive(checker, space, si, pose, control, steps):
    """Propagate ``steps`` steps with the checker's propagator; returns poses and validity."""
    a, b = space.allocState(), space.allocState()
    a.setXY(pose[0], pose[1])
    a.setYaw(pose[2])
    u = si.allocControl()
    u[0], u[1] = control
    poses, valid = [], []
    for _ in range(steps):
        checker.propagate(a, u, STEP, b)
        valid.append(checker.isValid(b))
        poses.append((b.getX(), b.getY(), b.getYaw()))
        a, b = b, a
    return np.array(poses), valid


def euler_ideal(pose, control, rover, t, n=100_000):
    x, y, th = pose
    v, w = rover.velocity(*control)
    h = t / n
    for _ in range(n):
        x += v * math.cos(th) * h
        y += v * math.sin(th) * h
        th += w * h
    return x, y, wrap_angle(th)


def euler_slip(pose, control, rover, model, terrain, t, n=20_000):
    """Slip re-evaluated at every small step (not held per propagation step)."""
    x, y, th = pose
    v, w = rover.velocity(*control)
    h = t / n
    for _ in range(n):
        g, psi = terrain.slope_and_heading(x, y, th)
        s, beta = model.slip(g, psi, abs(v) / rover.wheel_radius, rover.mass)
        _, az = terrain.slope(x, y)
        side = math.sin(th - az) if g != 0.0 else 0.0
        vx = v * (1.0 - s)
        vy = abs(vx * math.tan(beta)) * (1.0 if side > 1e-12 else -1.0 if side < -1e-12 else 0.0)
        x += (vx * math.cos(th) - vy * math.sin(th)) * h
        y += (vx * math.sin(th) + vy * math.cos(th)) * h
        th += w * h
    return x, y, th


@pytest.mark.parametrize("control", [(1.0, 1.2), (1.7, 0.3), (0.5, 0.5), (0.0, 1.78)])
def test_ideal_propagation_matches_fine_euler(slope15, control):
    rover = Rover()
    space, si = control_si(slope15)
    chk = SlipRiskValidityChecker(si, slope15, rover)
    poses, _ = drive(chk, space, si, (10.0, 3.0, 1.0), control, 8)
    ex = euler_ideal((10.0, 3.0, 1.0), control, rover, 8 * STEP, n=100_000)
    # explicit Euler's global error ~ |v| |w| t h / 2 with h = t / n; allow twice that (+ rounding)
    v, w = rover.velocity(*control)
    t = 8 * STEP
    assert math.hypot(poses[-1, 0] - ex[0], poses[-1, 1] - ex[1]) < abs(v * w) * t * (t / 100_000) + 1e-9
    assert abs(wrap_angle(poses[-1, 2] - ex[2])) < 1e-9


def test_yaw_is_wrapped_like_ompl(flat_terrain):
    space, si = control_si(flat_terrain)
    chk = SlipRiskValidityChecker(si, flat_terrain)
    poses, _ = drive(chk, space, si, (5.0, 5.0, 3.0), (0.0, 1.78), 20)  # spin left 3 rad
    assert np.all((poses[:, 2] >= -math.pi) & (poses[:, 2] < math.pi))


def test_slip_propagation_matches_frozen_slip_simulation(slope15):
    rover, model = Rover(), SlipModel()
    space, si = control_si(slope15)
    chk = SlipRiskValidityChecker(si, slope15, rover, model, propagator="slip")
    start, control, n = (9.0, 6.5, 1.2), (0.6, 0.5), 12
    poses, _ = drive(chk, space, si, start, control, n)
    samples, ends = simulate(start, [control], [n * STEP], rover, dt=0.01, motion="slip",
                             terrain=slope15, slip_model=model, step_size=STEP)
    assert ends[0] == pytest.approx(poses[-1], abs=1e-9)


def test_slip_propagation_converges_to_continuous_slip(slope15):
    """Holding the slip for 0.25 s is a small error against slip re-evaluated continuously."""
    rover, model = Rover(), SlipModel()
    space, si = control_si(slope15)
    chk = SlipRiskValidityChecker(si, slope15, rover, model, propagator="slip")
    start, control = (9.0, 7.0, 1.2), (0.6, 0.45)  # climbing and turning right on the ramp
    poses, _ = drive(chk, space, si, start, control, 8)
    ex = euler_slip(start, control, rover, model, slope15, 8 * STEP)
    ideal, _ = drive(SlipRiskValidityChecker(si, slope15, rover, model), space, si, start, control, 8)
    err = math.hypot(poses[-1, 0] - ex[0], poses[-1, 1] - ex[1])
    slip_effect = math.hypot(ideal[-1, 0] - ex[0], ideal[-1, 1] - ex[1])
    # the held slip differs by well under a tenth of the slip's own effect on the path
    assert err < 0.1 * slip_effect and slip_effect > 1e-3


def test_slip_aware_motion_hand_values(slope15):
    rover, model = Rover(mass=80.0), SlipModel()
    space, si = control_si(slope15, rover)
    chk = SlipRiskValidityChecker(si, slope15, rover, model, propagator="slip")
    w = 0.5  # rad/s each wheel: v = 0.084 m/s
    # straight up the 15 deg ramp (uphill = +y): s = A cos 0 tanh(a3 w) + a5 with
    # A = 0.3988 tan(3.6476 g) exp(-1.5659 * 80/60) = 0.3988 * 1.413083 * 0.123951 = 0.069851
    # tanh(1.4396 * 0.5) = tanh(0.7198) = 0.616785 -> s = 0.069851 * 0.616785 - 0.0335 = 0.009583
    poses, _ = drive(chk, space, si, (10.0, 8.0, math.pi / 2), (w, w), 1)
    s = 0.3988 * math.tan(3.6476 * math.radians(15)) * math.exp(-1.5659 * 80 / 60) * math.tanh(1.4396 * w) - 0.0335
    assert s == pytest.approx(0.009583, abs=1e-6)
    assert poses[0, 1] - 8.0 == pytest.approx(0.084 * (1 - s) * STEP, rel=1e-9)
    assert poses[0, 0] == pytest.approx(10.0, abs=1e-12)  # fall line: no drift
    # heading across the slope (+x): the rover drifts downhill (-y) by |vx tan(beta)| t
    poses, _ = drive(chk, space, si, (10.0, 8.0, 0.0), (w, w), 1)
    assert poses[0, 1] < 8.0
    g, psi = slope15.slope_and_heading(10.0, 8.0, 0.0)
    s, beta = model.slip(g, psi, w, 80.0)
    assert poses[0, 1] - 8.0 == pytest.approx(-abs(0.084 * (1 - s) * math.tan(beta)) * STEP, rel=1e-9)


def test_checker_decisions_on_the_ramp(slope15):
    space, si = control_si(slope15)
    chk = SlipRiskValidityChecker(si, slope15, Rover(), risk=RiskModel(alpha=0.7))
    # top speed straight up: rho(R_s) = 1.29 (test_risk_table): unsafe
    _, valid = drive(chk, space, si, (10.0, 9.0, math.pi / 2), (1.78, 1.78), 2)
    assert valid == [False, False] and all(type(v) is bool for v in valid)
    # slow and diagonal (psi = 27 deg, 0.1 m/s): safe at every step
    _, valid = drive(chk, space, si, (10.0, 9.0, math.pi / 2 - math.radians(27)), (0.6, 0.6), 6)
    assert all(valid)
    # flat ground at top speed: safe (rho_s = 0.335 + 0.116)
    _, valid = drive(chk, space, si, (10.0, 2.0, 0.0), (1.78, 1.78), 3)
    assert all(valid)


def test_clearance_is_one_minus_the_larger_risk(slope15):
    space, si = control_si(slope15)
    chk = SlipRiskValidityChecker(si, slope15, unrecorded="nominal")
    s = space.allocState()
    s.setXY(10.0, 2.0)
    s.setYaw(0.0)
    # no record: nominal speed = top speed on flat ground: rho_s = 0.335 + 0.116 > rho_beta
    assert chk.clearance(s) == pytest.approx(1.0 - (0.335 + chk.risk_model.slip_ratio_bias))
    s.setXY(-5.0, 2.0)
    assert chk.clearance(s) == -math.inf and chk.isValid(s) is False


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_compiled)])
def test_inline_check_agrees_with_step_risks(rough, compiled):
    """isValid's inlined (or compiled) arithmetic against the kernel path on random steps."""
    rover = Rover()
    space, si = control_si(rough)
    chk = SlipRiskValidityChecker(si, rough, rover, compiled=compiled)
    rng = np.random.default_rng(3)
    a, b = space.allocState(), space.allocState()
    u = si.allocControl()
    disagreements = 0
    for _ in range(3000):
        a.setXY(*rng.uniform(1, 19, 2))
        a.setYaw(rng.uniform(-math.pi, math.pi))
        u[0], u[1] = rng.uniform(0, rover.omega_max, 2)
        chk.propagate(a, u, STEP, b)
        key = (b.getX(), b.getY(), b.getYaw())
        rec = chk.record_of(*key)
        bs, bb, _, _ = chk.step_risks(*key, rec)
        disagreements += chk.isValid(b) != (bs < 1.0 and bb < 1.0)
    assert disagreements == 0


@pytest.mark.parametrize("name", ["rough", "crater", "slope15"])
def test_every_accepted_step_is_safe_throughout(name, request):
    """Soundness end to end: a step isValid accepts is safe at 200 points along it, re-simulated
    with the models (including its first instant at the old pose with the new control)."""
    terrain = request.getfixturevalue(name)
    rover, model, risk = Rover(), SlipModel(), RiskModel()
    space, si = control_si(terrain)
    chk = SlipRiskValidityChecker(si, terrain, rover, model, risk)
    rng = np.random.default_rng(5)
    a, b = space.allocState(), space.allocState()
    u = si.allocControl()
    accepted = 0
    for _ in range(600):
        x, y, th = rng.uniform(1, 19), rng.uniform(1, 19), rng.uniform(-math.pi, math.pi)
        a.setXY(x, y)
        a.setYaw(th)
        chk.register(x, y, th)  # standing still there
        if not chk.isValid(a):
            continue
        wl, wr = rng.uniform(0, rover.omega_max, 2)
        u[0], u[1] = wl, wr
        for _ in range(4):  # a control kept for several steps (exercises the memo)
            chk.propagate(a, u, STEP, b)
            if not chk.isValid(b):
                break
            samples, _ = simulate((a.getX(), a.getY(), a.getYaw()), [(wl, wr)], [STEP], rover, dt=STEP / 200)
            tr = evaluate(terrain, rover, model, risk, samples, [(wl, wr)])
            assert np.all(tr.rho_s < 1.0) and np.all(tr.rho_beta < 1.0)
            accepted += 1
            a, b = b, a
    assert accepted > 200


def test_unrecorded_states_use_nominal_speed(slope15):
    space, si = control_si(slope15)
    s = space.allocState()
    s.setXY(10.0, 10.0)
    s.setYaw(math.pi / 2)  # straight up the ramp
    fast = SlipRiskValidityChecker(si, slope15, unrecorded="nominal")  # nominal = top speed: unsafe
    slow = SlipRiskValidityChecker(si, slope15, nominal_speed=0.03, unrecorded="nominal")
    assert fast.isValid(s) is False and slow.isValid(s) is True


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_compiled)])
def test_unrecorded_states_are_refused_in_a_control_setup(slope15, compiled):
    """In an oc.SpaceInformation the default refuses a state no recorded step produced: its
    speed is unknown (issue 14). Registered starts and recorded steps are checked."""
    space, si = control_si(slope15)
    chk = SlipRiskValidityChecker(si, slope15, compiled=compiled)
    assert chk.unrecorded == "error"
    s = space.allocState()
    s.setXY(10.0, 10.0)
    s.setYaw(math.pi / 2)
    with pytest.raises(UnrecordedStateError, match=r"checker\.wrap.*unrecorded=\"nominal\""):
        chk.isValid(s)
    with pytest.raises(UnrecordedStateError, match="produced by no recorded step"):
        chk.clearance(s)
    chk.register(10.0, 10.0, math.pi / 2)  # standing still there: safe
    assert chk.isValid(s) is True
    with pytest.raises(UnknownNameError, match="valid: error, nominal"):
        SlipRiskValidityChecker(si, slope15, unrecorded="guess")


def test_geometric_setups_default_to_the_nominal_speed(slope15):
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0.0)
    b.setHigh(20.0)
    space.setBounds(b)
    chk = SlipRiskValidityChecker(ob.SpaceInformation(space), slope15, nominal_speed=0.03)
    assert chk.unrecorded == "nominal"
    s = space.allocState()
    s.setXY(10.0, 10.0)
    s.setYaw(math.pi / 2)
    assert chk.isValid(s) is True


def test_step_size_not_set_yet_says_what_to_do(slope15):
    """OMPL's demo order builds the checker before si.setPropagationStepSize (issue 14.1)."""
    space, si = control_si(slope15)
    si.setPropagationStepSize(0.0)
    with pytest.raises(ParameterError, match=r"call si\.setPropagationStepSize\(\.\.\.\) before .* or pass step_size="):
        SlipRiskValidityChecker(si, slope15)
    assert SlipRiskValidityChecker(si, slope15, step_size=STEP).step_size == STEP


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_compiled)])
@pytest.mark.parametrize("propagator", ["ideal", "slip"])
def test_record_step_records_exactly_what_propagate_records(rough, compiled, propagator):
    """record_step(start, wl, wr, dt, result) after someone else's propagation of the same step
    gives the same record and the same decision as the checker's own propagate."""
    rover = Rover(omega_min=-0.5)
    space, si = control_si(rough, rover)
    own = SlipRiskValidityChecker(si, rough, rover, propagator=propagator, compiled=compiled)
    # record_margin 0: the "user's" propagator is the checker's own exact arc here (the default
    # widens a recorded step by RECORD_MARGIN for integrators that drift from the real arcs)
    other = SlipRiskValidityChecker(si, rough, rover, propagator=propagator, compiled=compiled, record_margin=0.0)
    rng = np.random.default_rng(21)
    a, b = space.allocState(), space.allocState()
    u = si.allocControl()
    decisions = set()
    for _ in range(300):
        a.setXY(*rng.uniform(1, 19, 2))
        a.setYaw(rng.uniform(-math.pi, math.pi))
        u[0], u[1] = rng.uniform(rover.omega_min, rover.omega_max, 2)
        dt = float(rng.uniform(0.01, STEP))
        own.propagate(a, u, dt, b)           # the "user's" propagator: same arc
        key = (b.getX(), b.getY(), b.getYaw())
        rec = own.record_of(*key)
        other.record_step(a, u[0], u[1], dt, b)
        assert other.record_of(*key) == pytest.approx(rec, rel=1e-12, abs=1e-12)
        d = own.isValid(b)
        assert other.isValid(b) is d
        decisions.add(d)
    assert decisions == {True, False}
    with pytest.raises(PlanningError, match="longer than the checker's step_size"):
        other.record_step(a, 1.0, 1.0, 1.0, b)
    with pytest.raises(ParameterError, match="must be finite"):
        other.record_step(a, math.nan, 1.0, STEP, b)


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_compiled)])
def test_record_store_keeps_the_newest_records(slope15, compiled):
    """Both hot paths keep the newest record_capacity records (oldest pushed out first, a
    re-check of a kept state sees the same record), so OMPL's post-planning checks of a whole
    interpolated path find their steps."""
    space, si = control_si(slope15)
    chk = SlipRiskValidityChecker(si, slope15, compiled=compiled, record_capacity=5)
    a = space.allocState()
    a.setXY(10.0, 2.0)
    a.setYaw(0.0)
    u = si.allocControl()
    u[0], u[1] = 1.0, 1.1
    states = []
    for _ in range(8):
        b = space.allocState()
        chk.propagate(a, u, STEP, b)
        states.append(b)
        a = b
    for s in states[:3]:
        assert chk.record_of(s.getX(), s.getY(), s.getYaw()) is None
        with pytest.raises(UnrecordedStateError):
            chk.isValid(s)
    assert [chk.isValid(s) for s in states[3:]] == [True] * 5
    assert [chk.isValid(s) for s in states[3:]] == [True] * 5   # checking does not consume
    with pytest.raises(ParameterError, match="record_capacity must be an integer"):
        SlipRiskValidityChecker(si, slope15, record_capacity=0)


def test_unwrapped_user_propagator_fails_loudly_inside_solve(flat_terrain):
    """A user's own propagator that records nothing: solve raises the one-line error instead of
    checking every state at a guessed speed."""
    space, si = control_si(flat_terrain)
    ss = oc.SimpleSetup(si)
    chk = SlipRiskValidityChecker(ss.getSpaceInformation(), flat_terrain)
    ss.setStateValidityChecker(chk)

    def propagate(start, control, duration, result):  # unicycle-ish, not recorded
        result.setXY(start.getX() + 0.05 * math.cos(start.getYaw()), start.getY() + 0.05 * math.sin(start.getYaw()))
        result.setYaw(start.getYaw())

    ss.setStatePropagator(propagate)
    start, goal = space.allocState(), space.allocState()
    start.setXY(2.0, 2.0)
    start.setYaw(0.0)
    goal.setXY(8.0, 8.0)
    goal.setYaw(0.0)
    chk.register(2.0, 2.0, 0.0)
    ss.setStartAndGoalStates(start, goal, 0.5)
    ss.setPlanner(oc.RRT(ss.getSpaceInformation()))
    with pytest.raises(UnrecordedStateError, match="checker.wrap"):
        ss.solve(2.0)


def test_user_control_setup_with_own_planner(flat_terrain):
    """A user's own oc.SimpleSetup on our state space, with a planner they configure."""
    rover = Rover()
    space, si = control_si(flat_terrain)
    ss = oc.SimpleSetup(si)
    chk = SlipRiskValidityChecker(ss.getSpaceInformation(), flat_terrain, rover)
    ss.setStateValidityChecker(chk)
    ss.setStatePropagator(chk.propagate)
    start, goal = space.allocState(), space.allocState()
    start.setXY(2.0, 2.0)
    start.setYaw(0.0)
    chk.register(2.0, 2.0, 0.0)  # the start stands still (unregistered, isValid refuses it)
    goal.setXY(8.0, 8.0)
    goal.setYaw(0.0)
    space.setSubspaceWeight(1, 0.0)  # position-only goal distance
    ss.setStartAndGoalStates(start, goal, 0.5)
    ss.setPlanner(oc.EST(ss.getSpaceInformation()))
    status = ss.solve(10.0)
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    assert ss.getProblemDefinition().hasExactSolution()
    path = ss.getSolutionPath()
    ctrls = [(c[0], c[1]) for c in path.getControls()]
    durs = list(path.getControlDurations())
    sts = path.getStates()
    samples, ends = simulate((sts[0].getX(), sts[0].getY(), sts[0].getYaw()), ctrls, durs, rover, dt=0.05)
    tr = evaluate(flat_terrain, rover, SlipModel(), RiskModel(), samples, ctrls)
    assert np.all(tr.rho_s < 1) and np.all(tr.rho_beta < 1)
    assert math.hypot(ends[-1, 0] - 8.0, ends[-1, 1] - 8.0) <= 0.5 + 1e-9


# Reeds-Shepp paths may reverse, so its states are checked in both directions of travel; straight
# down the 15 deg ramp at 0.08 m/s is unsafe (s = -0.124), so it gets a slower nominal speed.
@pytest.mark.parametrize("space_cls, speed", [(ob.SE2StateSpace, 0.08), (ob.DubinsStateSpace, 0.08),
                                              (ob.ReedsSheppStateSpace, 0.03)])
def test_geometric_setup_on_se2_dubins_reeds_shepp(slope15, space_cls, speed):
    """A geometric planner on SE2/Dubins/Reeds-Shepp with the checker at a nominal speed."""
    space = space_cls() if space_cls is ob.SE2StateSpace else space_cls(1.0)
    b = ob.RealVectorBounds(2)
    b.setLow(0.0)
    b.setHigh(20.0)
    space.setBounds(b)
    ss = og.SimpleSetup(space)
    chk = SlipRiskValidityChecker(ss.getSpaceInformation(), slope15, nominal_speed=speed)
    assert chk.direction == ("both" if space_cls is ob.ReedsSheppStateSpace else "forward")
    ss.setStateValidityChecker(chk)
    ss.getSpaceInformation().setStateValidityCheckingResolution(0.002)
    start, goal = space.allocState(), space.allocState()
    start.setXY(10.0, 3.0)
    start.setYaw(math.pi / 2)
    goal.setXY(10.0, 17.0)
    goal.setYaw(math.pi / 2)
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    status = ss.solve(20.0)
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    path = ss.getSolutionPath()
    path.interpolate(400)
    model, risk = SlipModel(), RiskModel()
    xs = np.array([s.getX() for s in path.getStates()])
    ys = np.array([s.getY() for s in path.getStates()])
    yaws = np.array([s.getYaw() for s in path.getStates()])
    omega = speed / 0.168
    g, psi = slope15.slope_and_heading(xs, ys, yaws)
    rs, rb = risk.risks(*model.slip(g, psi, omega, 50.0))
    if chk.direction == "both":
        g2, psi2 = slope15.slope_and_heading(xs, ys, yaws + math.pi)
        rs2, rb2 = risk.risks(*model.slip(g2, psi2, omega, 50.0))
        rs, rb = np.maximum(rs, rs2), np.maximum(rb, rb2)
    # the path's interpolated states are safe at the nominal speed
    assert np.all(rs < 1.0) and np.all(rb < 1.0)


def test_bad_inputs(slope15):
    space, si = control_si(slope15)
    with pytest.raises(ParameterError, match="terrain must be an ompl_slip.Terrain"):
        SlipRiskValidityChecker(si, "terrains/slope15.ply")
    with pytest.raises(UnknownNameError, match="valid: ideal, slip"):
        SlipRiskValidityChecker(si, slope15, propagator="magic")
    with pytest.raises(UnknownNameError, match="valid: forward, both"):
        SlipRiskValidityChecker(si, slope15, direction="sideways")
    with pytest.raises(ParameterError, match="half a circle"):
        SlipRiskValidityChecker(si, slope15, step_size=6.0)
    with pytest.raises(ParameterError, match="nominal_speed must be > 0"):
        SlipRiskValidityChecker(si, slope15, nominal_speed=0.0)
    rv = ob.RealVectorStateSpace(2)
    with pytest.raises(ParameterError, match="SE2-based state space"):
        SlipRiskValidityChecker(ob.SpaceInformation(rv), slope15)
    chk = SlipRiskValidityChecker(si, slope15)
    a, b = space.allocState(), space.allocState()
    a.setXY(10.0, 3.0)
    a.setYaw(0.0)
    u = si.allocControl()
    u[0] = u[1] = 1.0
    with pytest.raises(PlanningError, match="longer than the checker's step_size"):
        chk.propagate(a, u, 1.0, b)


@needs_compiled
@pytest.mark.parametrize("propagator", ["ideal", "slip"])
def test_compiled_and_python_hot_paths_are_identical(rough, propagator):
    """The C hot path repeats the Python closures' arithmetic: same states bit for bit, same
    decisions, over random multi-step controls (which exercise the start-risk memo)."""
    rover = Rover(omega_min=-0.5)  # reverse driving too
    space, si = control_si(rough, rover)
    py = SlipRiskValidityChecker(si, rough, rover, propagator=propagator, compiled=False, unrecorded="nominal")
    c = SlipRiskValidityChecker(si, rough, rover, propagator=propagator, compiled=True, unrecorded="nominal")
    rng = np.random.default_rng(8)
    states = {k: (space.allocState(), space.allocState()) for k in ("py", "c")}
    u = si.allocControl()
    for _ in range(400):
        x, y, th = rng.uniform(1, 19), rng.uniform(1, 19), rng.uniform(-math.pi, math.pi)
        for k, chk in (("py", py), ("c", c)):
            states[k][0].setXY(x, y)
            states[k][0].setYaw(th)
            chk.register(x, y, th)
        u[0], u[1] = rng.uniform(rover.omega_min, rover.omega_max, 2)
        for _ in range(5):
            out = {}
            for k, chk in (("py", py), ("c", c)):
                a, b = states[k]
                chk.propagate(a, u, STEP, b)
                out[k] = (b.getX(), b.getY(), b.getYaw(), chk.isValid(b))
                states[k] = (b, a)
            assert out["py"] == out["c"]
            if not out["py"][3]:
                break
    s = space.allocState()
    s.setXY(10.0, 10.0)
    s.setYaw(0.3)
    assert py.clearance(s) == c.clearance(s)  # no record: nominal speed, both
