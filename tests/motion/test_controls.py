"""Control conventions -> wheel speeds, drivability, and the check of a user's propagated step."""

from __future__ import annotations

import math

import pytest

from ompl_slip import ParameterError, Rover, UnknownNameError
from ompl_slip.motion.controls import CONTROL_CONVENTIONS, wheel_converter
from ompl_slip.safety.step_check import kernels
from ompl_slip.tolerances import TOL
from ompl_slip.motion.rover import arc_displacement, body_velocity, wheel_speeds, wrap_angle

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


# -- a user's step (the definition: ompl_slip.safety.step_check.kernels.wrap_check) ------------------

START = (10.0, 3.0, math.pi / 2)
V, W, T = 0.3, 0.5, 0.1
WL, WR = wheel_speeds(V, W, DEMO.wheel_radius, DEMO.track)


def model(rover=DEMO, slip_mode=False):
    """A step-check model of the rover (its wheel limits with TOL.control_bounds); Table 3's
    thresholds s_th 0.1 (both) and beta_th 0.3 rad for the slip-aware drift."""
    r, d = rover.wheel_radius, rover.track
    return kernels.Model(x0=0.0, y0=0.0, inv_cell=10.0, nx=200, ny=200, xmin=0.0, ymin=0.0, xmax=20.0, ymax=20.0,
                         a3=1.0, a5=0.0, b3=1.0, b5=0.0, inv_s_up=10.0, inv_s_low=10.0, inv_beta=1.0 / 0.3,
                         bias_s=0.0, bias_beta=0.0, half_r=0.5 * r, r_over_d=r / d, max_step=T, max_length=1.0,
                         slip_mode=slip_mode, straight=TOL.straight_arc, zero=TOL.zero, ts_nom=0.0, tb_nom=0.0,
                         both=False, wheel_radius=r, track=d, omega_lo=rover.omega_min - TOL.control_bounds,
                         omega_hi=rover.omega_max + TOL.control_bounds)


def check(result, wl=WL, wr=WR, reach=1.0, **kw):
    return kernels.wrap_check(model(**kw), *START, wl, wr, T, *result, reach)


def exact_arc():
    dx, dy = arc_displacement(START[2], V, 0.0, W, T)
    return START[0] + dx, START[1] + dy, wrap_angle(START[2] + W * T)


def euler():
    # OMPL demo's step: a chord of length v T at the start heading, then the turn
    return START[0] + V * T * math.cos(START[2]), START[1] + V * T * math.sin(START[2]), START[2] + W * T


@pytest.mark.parametrize("result", [exact_arc(), euler()])
def test_exact_arcs_and_euler_steps_are_steps_the_control_can_make(result):
    assert check(result) == kernels.WRAP_OK


def test_a_step_farther_than_the_control_reaches_is_refused():
    x, y, yaw = euler()
    farther = (x, START[1] + 2 * V * T, yaw)  # 0.06 m in 0.1 s at 0.3 m/s: twice the reach of 0.03 m
    assert check(farther) == kernels.WRAP_FAR
    # a reach of 2.5 x the commanded distance covers the distance; the end is still 0.03 m
    # from the arc's (more than |v| T |omega T| = 0.03 * 0.05 = 0.0015 m): not where it ends
    assert check(farther, reach=2.5) == kernels.WRAP_PLACE


def test_a_step_to_another_heading_is_refused():
    x, y, yaw = euler()
    assert check((x, y, yaw - 0.05)) == kernels.WRAP_TURN
    assert check((x, y, yaw - 2 * math.pi)) == kernels.WRAP_OK   # one turn away: the same heading


def test_a_step_in_another_direction_is_refused():
    # the propagator: |v| T perpendicular to the heading (to -x here), turned by omega T:
    # as far as the control reaches and at its heading, but 0.03 * sqrt(2) = 0.042 m from the arc's end
    x, y, yaw = START[0] - V * T, START[1], START[2] + W * T
    assert check((x, y, yaw)) == kernels.WRAP_PLACE
    # the slip-aware drift allows |v| T (s_max + (1 + s_max) tan beta_th) = 0.03 (0.1 + 1.1 * 0.3093)
    # = 0.0132 m more: still refused
    assert check((x, y, yaw), slip_mode=True) == kernels.WRAP_PLACE


def test_a_non_finite_result_and_an_undrivable_control_are_refused():
    assert check((math.nan, 3.0, 0.0)) == kernels.WRAP_NONFINITE
    wl, wr = wheel_speeds(0.3, 1.0, PAPER.wheel_radius, PAPER.track)   # (0.3 -+ 0.25) / 0.168: 2.08 > 1.786
    assert check(exact_arc(), wl, wr, rover=PAPER) == kernels.WRAP_CONTROL
