"""Control conventions -> wheel speeds, drivability, and the check of a user's propagated step."""

from __future__ import annotations

import math

import pytest

from ompl_slip import ParameterError, PlanningError, Rover, UnknownNameError
from ompl_slip.controls import CONTROL_CONVENTIONS, check_step, wheel_converter
from ompl_slip.rover import arc_displacement, body_velocity, wheel_speeds, wrap_angle

PAPER = Rover()                      # r = 0.168 m, d = 0.5 m, wheels 0 .. 0.3 / 0.168 rad/s
# the OMPL demo's control box v in [0, 0.3] m/s, omega in [-0.5, 0.5] rad/s needs wheels from
# (0 - 0.5 * 0.25) / 0.168 = -0.744 to (0.3 + 0.5 * 0.25) / 0.168 = 2.530 rad/s
DEMO = Rover(omega_min=-0.125 / 0.168, omega_max=0.425 / 0.168)


def test_wheel_speeds_hand_values_and_inverse_of_body_velocity():
    # v = 0.3 m/s, omega = 0.5 rad/s: (0.3 -+ 0.5 * 0.5 / 2) / 0.168 = 0.175 / 0.168, 0.425 / 0.168
    wl, wr = wheel_speeds(0.3, 0.5, 0.168, 0.5)
    assert (wl, wr) == pytest.approx((1.0416667, 2.5297619))
    assert body_velocity(wl, wr, 0.168, 0.5) == pytest.approx((0.3, 0.5))
    assert PAPER.wheel_speeds(0.3, 0.5) == pytest.approx((wl, wr))


def test_unicycle_controls_become_wheel_speeds():
    to_wheels = wheel_converter("unicycle", DEMO)
    assert to_wheels((0.3, 0.5)) == pytest.approx((0.175 / 0.168, 0.425 / 0.168))
    assert to_wheels((0.0, -0.5)) == pytest.approx((0.125 / 0.168, -0.125 / 0.168))  # spin on the spot
    # the top of the paper rover's range, computed through (v -+ 0) / r, lands within TOL of the limit
    assert wheel_converter("unicycle", PAPER)((0.3, 0.0)) == pytest.approx((0.3 / 0.168,) * 2)


@pytest.mark.parametrize("ctrl, wheels", [((0.3, 0.5), "1.042, 2.53"), ((0.0, 0.5), "-0.744, 0.744")])
def test_controls_the_rover_cannot_drive_are_refused(ctrl, wheels):
    # (0.3 -+ 0.125) / 0.168 = 1.042, 2.530; (0 -+ 0.125) / 0.168 = -0.744, 0.744; limits [0, 0.3 / 0.168]
    with pytest.raises(ParameterError, match=rf"control \(v = {ctrl[0]:.4g} m/s, omega = 0.5 rad/s\) needs wheel "
                                             rf"speeds \({wheels}\) rad/s, outside the rover's limits \[0, 1.786\]"):
        wheel_converter("unicycle", PAPER)(ctrl)


def test_wheel_convention_checks_the_limits():
    to_wheels = wheel_converter("wheels", PAPER)
    assert to_wheels((1.0, 1.5)) == (1.0, 1.5)
    with pytest.raises(ParameterError, match=r"control \(omega_l = 2, omega_r = 0 rad/s\) needs wheel speeds"):
        to_wheels((2.0, 0.0))
    with pytest.raises(ParameterError, match="control .* is not finite"):
        to_wheels((math.nan, 1.0))


def test_callable_convention():
    # a (speed, curvature) control space: omega = v * kappa
    to_wheels = wheel_converter(lambda c: (c[0], c[0] * c[1]), DEMO)
    assert to_wheels((0.2, 2.0)) == pytest.approx(wheel_speeds(0.2, 0.4, 0.168, 0.5))
    with pytest.raises(ParameterError, match=r"from the control callable"):
        to_wheels((0.3, 10.0))
    with pytest.raises(ParameterError, match=r"the control callable must return \(v, omega\).*got 'fast'"):
        wheel_converter(lambda c: "fast", DEMO)((0.1, 0.0))


def test_unknown_convention_lists_the_valid_ones():
    assert CONTROL_CONVENTIONS == ("wheels", "unicycle")
    with pytest.raises(UnknownNameError, match="unknown control convention 'ackermann'; valid: wheels, unicycle, a callable"):
        wheel_converter("ackermann", PAPER)


# -- a user's step ----------------------------------------------------------------------------

START = (10.0, 3.0, math.pi / 2)
V, W, T = 0.3, 0.5, 0.1
WL, WR = wheel_speeds(V, W, DEMO.wheel_radius, DEMO.track)


def exact_arc():
    dx, dy = arc_displacement(START[2], V, 0.0, W, T)
    return START[0] + dx, START[1] + dy, wrap_angle(START[2] + W * T)


def euler():
    # OMPL demo's step: a chord of length v T at the start heading, then the turn
    return START[0] + V * T * math.cos(START[2]), START[1] + V * T * math.sin(START[2]), START[2] + W * T


@pytest.mark.parametrize("result", [exact_arc(), euler()])
def test_exact_arcs_and_euler_steps_are_steps_the_control_can_make(result):
    check_step(START, result, WL, WR, T, DEMO)


def test_a_step_farther_than_the_control_reaches_is_refused():
    x, y, yaw = euler()
    farther = (x, START[1] + 2 * V * T, yaw)  # 0.06 m in 0.1 s at 0.3 m/s: twice the reach of 0.03 m
    with pytest.raises(PlanningError, match=r"moved the rover 0.06 m in 0.1 s, farther than the control can take "
                                            r"it \(0.03 m at v = 0.3 m/s\)"):
        check_step(START, farther, WL, WR, T, DEMO)
    # a slip-aware checker's reach (here 2.5 x the commanded distance) covers it
    check_step(START, farther, WL, WR, T, DEMO, reach=2.5)


def test_a_step_to_another_heading_is_refused():
    x, y, yaw = euler()
    with pytest.raises(PlanningError, match=r"0.05 rad away from yaw \+ omega duration"):
        check_step(START, (x, y, yaw - 0.05), WL, WR, T, DEMO)
    # the same heading one turn away is the same heading
    check_step(START, (x, y, yaw - 2 * math.pi), WL, WR, T, DEMO)


def test_a_non_finite_result_is_refused():
    with pytest.raises(PlanningError, match="non-finite state"):
        check_step(START, (math.nan, 3.0, 0.0), WL, WR, T, DEMO)
