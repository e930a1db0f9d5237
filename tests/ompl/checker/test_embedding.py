"""checker.wrap around a user's propagator, and verify_ompl_path on OMPL paths."""

from __future__ import annotations

import gc
import math

import numpy as np
import pytest
from ompl import base as ob
from ompl import control as oc
from ompl import geometric as og

from ompl_slip import ParameterError, PlanningError, Rover, SlipRiskValidityChecker, UnknownNameError, UnrecordedStateError
from ompl_slip.ompl.checker.embedding import verify_ompl_path
from ompl_slip.motion.path_verification import verify_geometric_path, verify_path
from ompl_slip.motion.rover import arc_displacement, wheel_speeds, wrap_angle

STEP = 0.1  # s, propagation step
# drives the unicycle box v in [0, 0.3] m/s, |omega| <= 0.5 rad/s: wheels (v -+ 0.125) / 0.168
ROVER = Rover(omega_min=-0.125 / 0.168, omega_max=0.425 / 0.168)


def euler(start, control, duration, result):
    """A user's unicycle propagator: one explicit Euler step (OMPL's demo), yaw left unwrapped."""
    v, w, yaw = control[0], control[1], start.getYaw()
    result.setX(start.getX() + v * duration * math.cos(yaw))
    result.setY(start.getY() + v * duration * math.sin(yaw))
    result.setYaw(yaw + w * duration)


def arc(start, control, duration, result):
    """A user's unicycle propagator integrating the exact arc."""
    v, w, yaw = control[0], control[1], start.getYaw()
    dx, dy = arc_displacement(yaw, float(v), 0.0, float(w), float(duration))
    result.setXY(start.getX() + dx, start.getY() + dy)
    result.setYaw(wrap_angle(yaw + w * duration))


class Setup:
    """An SE2 control space over slope15 with a checker (kept in test scope, released after)."""

    def __init__(self, terrain, **options):
        self.space = ob.SE2StateSpace()
        b = ob.RealVectorBounds(2)
        b.setLow(0.0)
        b.setHigh(20.0)
        self.space.setBounds(b)
        self.cspace = oc.RealVectorControlSpace(self.space, 2)
        cb = ob.RealVectorBounds(2)
        cb.setLow(-3.0)
        cb.setHigh(3.0)
        self.cspace.setBounds(cb)
        self.si = oc.SpaceInformation(self.space, self.cspace)
        self.si.setPropagationStepSize(STEP)
        self.checker = SlipRiskValidityChecker(self.si, terrain, options.pop("rover", ROVER), **options)
        self.states: list = []

    def state(self, x=10.0, y=3.0, yaw=math.pi / 2):
        s = self.space.allocState()
        s.setXY(x, y)
        s.setYaw(yaw)
        self.states.append(s)
        return s


@pytest.fixture
def make_setup(slope15):
    made: list[Setup] = []

    def factory(**options) -> Setup:
        made.append(Setup(slope15, **options))
        return made[-1]

    yield factory
    made.clear()
    gc.collect()


def pose(s):
    return s.getX(), s.getY(), s.getYaw()


CASES = [((10.0, 3.0, math.pi / 2), (0.3, 0.0)),     # flat ground
         ((10.0, 8.0, math.pi / 2), (0.3, 0.0)),     # straight up the ramp at top speed: unsafe at 50 kg
         ((10.0, 8.0, math.pi / 2), (0.05, 0.2)),    # slowly, turning
         ((10.0, 5.95, 1.2), (0.01, -0.4)),          # at the ramp's foot
         ((10.0, 13.97, 2.0), (0.2, 0.5))]           # at the ramp's top edge


def test_a_wrapped_exact_arc_is_checked_as_the_checkers_own_step(make_setup):
    st = make_setup(rover=ROVER.with_mass(50.0))
    chk = st.checker
    wrapped = chk.wrap(arc, control="unicycle")
    decisions = []
    for start, control in CASES:
        s, mine, own = st.state(*start), st.state(), st.state()
        wrapped(s, control, STEP, mine)
        chk.propagate(s, wheel_speeds(*control, ROVER.wheel_radius, ROVER.track), STEP, own)
        assert pose(mine) == pytest.approx(pose(own), abs=1e-12)
        assert chk.record_of(*pose(mine)) == pytest.approx(chk.record_of(*pose(own)), rel=1e-12, abs=1e-12)
        assert chk.isValid(mine) == chk.isValid(own)
        decisions.append(chk.isValid(mine))
    assert decisions == [True, False, True, True, False]  # both kinds of decision are compared


def test_euler_steps_are_checked_at_their_real_speed(make_setup):
    st = make_setup(rover=ROVER.with_mass(50.0))
    chk = st.checker
    wrapped = chk.wrap(euler, control="unicycle")
    s, r = st.state(10.0, 8.0), st.state()
    wrapped(s, (0.3, 0.0), STEP, r)   # 0.3 m/s straight up the 15 deg ramp: rho(R_s) = 1.29 > 1
    assert chk.isValid(r) is False
    wrapped(s, (0.05, 0.0), STEP, r)  # 0.05 m/s: rho(R_s) = 0.40
    assert chk.isValid(r) is True
    euler(s, (0.05, 0.0), STEP, r)    # the same step unwrapped: no record, refused in a control setup
    r.setX(r.getX() + 1e-9)
    with pytest.raises(UnrecordedStateError, match="checker.wrap"):
        chk.isValid(r)


def test_start_and_result_may_be_the_same_state(make_setup):
    # OMPL's SpaceInformation::propagate steps in place: propagate(result, control, step, result)
    st = make_setup()
    chk = st.checker
    wrapped = chk.wrap(euler, control="unicycle")
    a, b = st.state(10.0, 8.0, 1.0), st.state()
    wrapped(a, (0.2, 0.3), STEP, b)
    wrapped(a, (0.2, 0.3), STEP, a)
    assert pose(a) == pose(b)
    assert chk.record_of(*pose(a)) == chk.record_of(*pose(b))  # the step's start read before it moved


def test_a_result_yaw_beyond_pi_is_wrapped(make_setup):
    st = make_setup()
    chk = st.checker
    s, r = st.state(10.0, 3.0, 3.1), st.state()
    chk.wrap(euler, control="unicycle")(s, (0.1, 0.5), STEP, r)  # 3.1 + 0.05 = 3.15 > pi
    assert r.getYaw() == pytest.approx(3.15 - 2 * math.pi)
    assert chk.isValid(r) is True


def twice_as_far(start, control, duration, result):
    euler(start, (2 * control[0], control[1]), duration, result)


def other_heading(start, control, duration, result):
    euler(start, control, duration, result)
    result.setYaw(result.getYaw() + 0.1)


def sideways(start, control, duration, result):
    """The issue's broken propagator: moves |v| dt perpendicular to the heading, turns omega dt."""
    v, w, yaw = control[0], control[1], start.getYaw()
    result.setX(start.getX() - abs(v) * duration * math.sin(yaw))
    result.setY(start.getY() + abs(v) * duration * math.cos(yaw))
    result.setYaw(yaw + w * duration)


def test_a_step_the_rover_cannot_make_is_dropped_and_counted(make_setup):
    """OMPL's convention for a motion the system cannot make: the result is invalid, the planner
    drops it; the checker counts each reason."""
    st = make_setup()
    chk = st.checker
    s = st.state()
    for propagate, ctrl in ((twice_as_far, (0.2, 0.0)), (other_heading, (0.2, 0.0)), (sideways, (0.2, 0.0)),
                            (euler, (0.3, 1.0))):   # (0.3, 1.0): wheels (0.3 -+ 0.25) / 0.168, beyond 0.425 / 0.168
        r = st.state()
        chk.wrap(propagate, control="unicycle")(s, ctrl, STEP, r)
        assert chk.isValid(r) is False, propagate.__name__
    r = st.state()
    chk.wrap(euler, control="unicycle")(s, (0.2, 0.1), STEP, r)
    assert chk.isValid(r) is True
    stats = chk.wrap_stats
    assert (stats.steps, stats.dropped) == (5, 4)
    assert set(stats.reasons.values()) == {1}
    assert any("cannot drive" in k for k in stats.reasons) and any("another direction" in k for k in stats.reasons)
    assert stats.summary().startswith("checker.wrap: dropped 4 of 5 steps (80.0 %): ")


def test_unreachable_error_keeps_the_raising_behaviour(make_setup):
    st = make_setup()
    chk = st.checker
    s, r = st.state(), st.state()
    with pytest.raises(PlanningError, match=r"from \(10, 3, yaw 1.5708\) gave a result farther than the control can "
                                            r"reach in that time"):
        chk.wrap(twice_as_far, control="unicycle", unreachable="error")(s, (0.2, 0.0), STEP, r)
    with pytest.raises(PlanningError, match=r"gave a result at another heading than yaw \+ omega duration"):
        chk.wrap(other_heading, control="unicycle", unreachable="error")(s, (0.2, 0.0), STEP, r)
    with pytest.raises(PlanningError, match="gave a result away from where the control's arc ends"):
        chk.wrap(sideways, control="unicycle", unreachable="error")(s, (0.2, 0.0), STEP, r)
    with pytest.raises(PlanningError, match="longer than the checker's step_size"):
        chk.wrap(euler, control="unicycle")(s, (0.2, 0.0), 2 * STEP, r)
    with pytest.raises(ParameterError, match=r"checker.wrap: a control the rover cannot drive .*wheels in "
                                             r"\[-0.744, 2.53\] rad/s"):
        chk.wrap(euler, control="unicycle", unreachable="error")(s, (0.3, 1.0), STEP, r)
    own = chk.wrap(chk.propagate, control="unicycle", unreachable="error")
    with pytest.raises(ParameterError, match=r"control \(v = 0.3 m/s, omega = 1 rad/s\) needs wheel speeds"):
        own(s, (0.3, 1.0), STEP, r)
    with pytest.raises(UnknownNameError, match=r"unknown unreachable 'ignore'; valid: drop, error"):
        chk.wrap(euler, control="unicycle", unreachable="ignore")


@pytest.mark.parametrize("out", ["01", b"01", (True, 0.1), ("0.1", 0.0), (0.1, 1j), 3, (0.1,), None])
def test_a_control_callable_must_return_two_real_numbers(make_setup, out):
    st = make_setup()
    s, r = st.state(), st.state()
    with pytest.raises(ParameterError, match=r"the control callable must return \(v, omega\) as two real numbers"):
        st.checker.wrap(euler, control=lambda c: out)(s, (0.1, 0.0), STEP, r)


def test_a_slip_aware_checker_covers_a_user_model_that_outruns_the_wheels(make_setup):
    def faster(start, control, duration, result):  # 10 % faster than commanded, as slip downhill can be
        euler(start, (1.1 * control[0], control[1]), duration, result)

    ideal, slip = make_setup(), make_setup(propagator="slip")
    # the slip checker's reach: (1 + s_th_low) / cos(beta_th) per metre commanded
    assert slip.checker.max_step_length() / (ROVER.max_speed * STEP) > 1.1
    s, r = slip.state(), slip.state()
    slip.checker.wrap(faster, control="unicycle")(s, (0.2, 0.0), STEP, r)
    assert slip.checker.isValid(r) is True
    ideal.checker.wrap(faster, control="unicycle")(s, (0.2, 0.0), STEP, r)
    assert ideal.checker.isValid(r) is False and ideal.checker.wrap_stats.dropped == 1


def test_the_checkers_own_propagator_in_other_conventions(make_setup):
    st = make_setup()
    chk = st.checker
    assert chk.wrap(chk.propagate, control="wheels") is chk.propagate
    s, a, b = st.state(10.0, 8.0, 1.0), st.state(), st.state()
    chk.wrap(chk.propagate, control=lambda c: (c[0], c[0] * c[1]))(s, (0.2, 2.0), STEP, a)  # (speed, curvature)
    chk.propagate(s, wheel_speeds(0.2, 0.4, ROVER.wheel_radius, ROVER.track), STEP, b)
    assert pose(a) == pose(b) and chk.isValid(a) == chk.isValid(b)
    with pytest.raises(ParameterError, match="propagate must be a function"):
        chk.wrap("propagate", control="unicycle")


# -- verify_ompl_path ---------------------------------------------------------------------------

def test_verify_a_path_control_as_its_arrays(make_setup):
    st = make_setup(rover=ROVER.with_mass(50.0))
    chk = st.checker
    wrapped = chk.wrap(euler, control="unicycle")
    path = oc.PathControl(st.si)
    s = st.state(10.0, 3.0)
    path.append(s)
    states, controls = [pose(s)], [(0.3, 0.0), (0.3, 0.2), (0.1, -0.2)]
    for v, w in controls:
        c = st.cspace.allocControl()
        c[0], c[1] = v, w
        nxt = st.state()
        for _ in range(20):  # 2 s per control
            wrapped(s, c, STEP, nxt)
            s, nxt = nxt, s
        s = st.state(*pose(s))
        path.append(s, c, 2.0)
        states.append(pose(s))
    ver = verify_ompl_path(path, chk, control="unicycle", goal=(10.0, 17.0))
    assert ver == verify_path(chk.terrain, states, controls, [2.0] * 3, control="unicycle", rover=chk.rover,
                              goal=(10.0, 17.0))
    assert ver.passed and 0.0 < ver.max_state_error < 0.01  # the Euler steps' drift from the exact arcs


def test_verify_a_geometric_path_at_the_checkers_nominal_speed(slope15):
    space = ob.DubinsStateSpace(1.0)
    b = ob.RealVectorBounds(2)
    b.setLow(0.0)
    b.setHigh(20.0)
    space.setBounds(b)
    si = ob.SpaceInformation(space)
    fast = SlipRiskValidityChecker(si, slope15, nominal_speed=0.3)
    slow = SlipRiskValidityChecker(si, slope15, nominal_speed=0.05)
    si.setStateValidityChecker(slow)
    si.setup()
    path = og.PathGeometric(si)
    for y in (3.0, 17.0):
        s = space.allocState()
        s.setXY(10.0, y)
        s.setYaw(math.pi / 2)
        path.append(s)
    a, b = verify_ompl_path(path, fast), verify_ompl_path(path, slow)
    assert path.getStateCount() == 2  # the user's path is left as it was
    line = np.array([[10.0, 3.0, math.pi / 2], [10.0, 17.0, math.pi / 2]])
    assert not a.passed and a.max_rho_s == pytest.approx(verify_geometric_path(slope15, line, speed=0.3).max_rho_s)
    assert b.passed and a.samples >= 281  # 14 m every 0.05 m
    with pytest.raises(ParameterError, match="path must be an ompl.control.PathControl or ompl.geometric"):
        verify_ompl_path([(10.0, 3.0, 0.0)], slow)
    del path, s, si
    gc.collect()


def test_verify_ompl_path_fails_a_path_over_a_box_and_says_where(scene):
    """Issue 33: a PathControl driven straight over a 2 x 2 x 1 m box on [9, 11]^2 (vertical
    sides) fails, at the box's side x = 9 after (9 - 6) / 0.3 = 10 s; the checker refuses a state
    on the box's outline."""
    from ompl_slip import Terrain

    st = Setup(Terrain.from_mesh(scene("box"), resolution=0.1), rover=ROVER.with_mass(50.0))
    chk = st.checker
    path = oc.PathControl(st.si)
    s = st.state(6.0, 10.0, 0.0)
    path.append(s)
    for k in range(1, 5):                    # 4 controls of 0.3 m/s for 2 s: to x = 8.4 m
        c = st.cspace.allocControl()
        c[0], c[1] = 0.3, 0.0
        path.append(st.state(6.0 + 0.6 * k, 10.0, 0.0), c, 2.0)
    assert verify_ompl_path(path, chk, control="unicycle").passed      # short of the box
    for k in range(5, 11):                   # on to x = 12 m, over it
        c = st.cspace.allocControl()
        c[0], c[1] = 0.3, 0.0
        path.append(st.state(6.0 + 0.6 * k, 10.0, 0.0), c, 2.0)
    ver = verify_ompl_path(path, chk, control="unicycle")
    assert not ver.passed and ver.first_break == pytest.approx((10.0, 9.0, 10.0), abs=1e-9)
    chk.register(8.5, 10.0, 0.0)             # standing still: beside the box, and on its outline
    chk.register(8.95, 10.0, 0.0)
    assert chk.isValid(st.state(8.5, 10.0, 0.0)) and not chk.isValid(st.state(8.95, 10.0, 0.0))
    del path, chk, st
    gc.collect()


# --- hostile propagators (issue 34, class 7): invalid motions, the solve goes on ---------------

def nan_result(start, control, duration, result):
    result.setXY(math.nan, start.getY())
    result.setYaw(start.getYaw())


def backwards_in_time(start, control, duration, result):
    """A forward control over a negative duration: the rover ends behind its start."""
    euler(start, control, -abs(duration), result)


@pytest.mark.parametrize("compiled", [False, True])
def test_nan_and_negative_duration_steps_are_invalid_motions(make_setup, compiled):
    from ompl_slip.safety.step_check.hot_path import _fast

    if compiled and _fast is None:
        pytest.skip("ompl_slip.safety.step_check._fast was not built")
    st = make_setup(compiled=compiled)
    chk = st.checker
    s = st.state()
    cases = [(nan_result, (0.2, 0.0), STEP), (euler, (math.nan, 0.0), STEP), (euler, (0.2, math.nan), STEP),
             (euler, (0.2, 0.0), math.nan), (backwards_in_time, (0.2, 0.0), STEP), (euler, (0.2, 0.0), -STEP)]
    for propagate, ctrl, duration in cases:
        r = st.state()
        chk.wrap(propagate, control="unicycle")(s, ctrl, duration, r)
        # no UnrecordedStateError telling the user to wrap an already wrapped propagator
        assert chk.isValid(r) is False, (propagate.__name__, ctrl, duration)
    stats = chk.wrap_stats
    assert (stats.steps, stats.dropped) == (6, 6)
    # NaN and -STEP durations; the NaN result; the NaN controls (not drivable); backwards_in_time's result
    # behind a forward control's arc (away from where it ends)
    assert stats.reasons == {"a duration that is NaN or negative (the rover would end behind where its control "
                             "drives it)": 2, "a non-finite result": 1,
                             "a control the rover cannot drive (wheel speeds outside its limits)": 2,
                             "a result away from where the control's arc ends (another direction, the other side "
                             "of the arc)": 1}


def test_a_solve_goes_on_past_hostile_steps(make_setup):
    """An RRT whose propagator sometimes returns NaN or steps backwards in time still solves:
    those steps are invalid motions, the planner drops them."""
    st = make_setup(rover=ROVER.with_mass(20.0))
    calls = [0]

    def flaky(start, control, duration, result):
        calls[0] += 1
        if calls[0] % 10 == 0:
            nan_result(start, control, duration, result)
        elif calls[0] % 10 == 5:
            backwards_in_time(start, control, duration, result)
        else:
            arc(start, control, duration, result)

    cb = ob.RealVectorBounds(2)
    cb.setLow(0, 0.0)
    cb.setHigh(0, 0.3)
    cb.setLow(1, -0.5)
    cb.setHigh(1, 0.5)
    st.cspace.setBounds(cb)
    ss = oc.SimpleSetup(st.si)
    ss.setStateValidityChecker(st.checker)
    ss.setStatePropagator(st.checker.wrap(flaky, control="unicycle"))
    start, goal = st.state(10.0, 2.0, math.pi / 2), st.state(10.0, 3.0, math.pi / 2)
    st.checker.register(10.0, 2.0, math.pi / 2)
    ss.setStartAndGoalStates(start, goal, 0.5)
    ss.setPlanner(oc.RRT(st.si))
    status = ss.solve(10.0)
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    reasons = st.checker.wrap_stats.reasons
    assert reasons["a non-finite result"] > 0 and len(reasons) >= 2      # NaN results, backward steps
    path = ss.getSolutionPath()
    ver = verify_ompl_path(path, st.checker, control="unicycle", goal=(10.0, 3.0))
    assert ver.passed and ver.max_state_error < 1e-6      # the kept steps are exact arcs


def test_register_refuses_non_finite_values(make_setup):
    chk = make_setup().checker
    with pytest.raises(ParameterError, match="x must be a finite real number, got nan"):
        chk.register(math.nan, 3.0, 0.0)
    with pytest.raises(ParameterError, match="omega_r must be a finite real number"):
        chk.register(10.0, 3.0, 0.0, 0.0, math.inf)
