"""The lower bound for a rover whose slip is the model's (ompl_slip.safety.lower_bound, slip_margin):
speed and slip together, the slip ratio's noise summed over a drive, against the truth world's motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import ParameterError, RiskModel, Rover, SlipModel
from ompl_slip.adaptation.truth_world import TruthWorld
from ompl_slip.motion.rover import slip_body_velocity
from ompl_slip.safety.lower_bound import lower_bound, slip_noise_allowance, speed_polygon
from ompl_slip.safety.risk_table import slip_amplitudes
from ompl_slip.safety.riskmap import risk_limits
from ompl_slip.terrain import raster

START = (10.0, 3.0, math.pi / 2)
GOAL = (10.0, 17.0)
TOL = 0.5


def _in_piece_triangles(angles, radii, alpha, length):
    """Whether the velocity (alpha, length) lies in the triangle (0, corner k, corner k + 1) of
    the piece its direction falls in (a subset of the polygon, the convex hull of 0 and corners)."""
    m = angles.size
    width = 2.0 * math.pi / m
    k = int(np.floor((alpha + math.pi) / width)) % m
    a0, a1 = angles[k], angles[k] + width
    p0 = radii[k] * np.array([math.cos(a0), math.sin(a0)])
    p1 = radii[(k + 1) % m] * np.array([math.cos(a1), math.sin(a1)])
    v = length * np.array([math.cos(alpha), math.sin(alpha)])
    # v = a p0 + b p1 with a, b >= 0 and a + b <= 1
    a, b = np.linalg.solve(np.column_stack([p0, p1]), v)
    return a >= -1e-12 and b >= -1e-12 and a + b <= 1.0 + 1e-12


def _top_safe_omega(model, risk, rover, g, psi):
    """The largest safe wheel speed at one slope and heading, by bisection (the safe speeds are an
    interval from 0), rad/s."""
    lo, hi = 0.0, rover.max_speed / rover.wheel_radius
    if max(risk.risks(*model.slip(g, psi, hi, rover.mass))) < 1.0:
        return hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if max(risk.risks(*model.slip(g, psi, mid, rover.mass))) < 1.0 else (lo, mid)
    return lo


@pytest.mark.parametrize("margin", [(0.0, 0.0), (0.0, 0.045), (0.045, 0.045)])
def test_every_velocity_of_the_truth_worlds_motion_is_in_its_polygon(margin):
    """Random planes (one azimuth), headings, safe wheel speeds and noise within the margins: the
    ground velocity as the truth world makes it (Eqs. 1-4, slip_body_velocity, the lateral part to
    the downhill side) lies in the cell's polygon built speed and slip together."""
    rng = np.random.default_rng(7)
    rover, model, risk = Rover(), SlipModel(), RiskModel()
    k_m = rover.mass / model.reference_mass
    slopes = np.radians(rng.uniform(0.5, 20.0, 12))
    A, B = slip_amplitudes(slopes, model.a, model.b, k_m)
    angles, radii = speed_polygon(A, B, rover=rover, slip_model=model, risk=risk, motion="slip",
                                  slip_margin=margin, A_least=np.abs(A), B_least=np.abs(B), B_most=np.abs(B),
                                  downhill=np.ones(12, bool), sectors_per_quarter=48)
    checked = outside = 0
    for row, gm in enumerate(slopes):
        az = rng.uniform(-math.pi, math.pi)
        for _ in range(400):
            yaw = rng.uniform(-math.pi, math.pi)
            g, psi = raster.slope_and_heading(np.array([gm]), np.array([az]), np.array([yaw]))
            g, psi = float(g[0]), float(psi[0])
            # half the speeds within 1 % below the top safe one (where the polygon is tight)
            top = _top_safe_omega(model, risk, rover, g, psi)
            omega = top * (1.0 - 0.01 * rng.random()) if rng.random() < 0.5 else rng.uniform(0.0, top)
            s0, b0 = model.slip(g, psi, omega, rover.mass)
            if max(risk.risks(float(s0), float(b0))) >= 1.0:
                continue
            s = float(s0) + rng.uniform(-1.0, 1.0) * margin[0]
            b = float(b0) + rng.uniform(-1.0, 1.0) * margin[1]
            side = math.sin(yaw - az)
            vx, vy = slip_body_velocity(rover.wheel_radius * omega, s, b, 1.0 if side > 0 else -1.0)
            wx = vx * math.cos(yaw) - vy * math.sin(yaw)
            wy = vx * math.sin(yaw) + vy * math.cos(yaw)
            # in the cell's frame: angles from the uphill azimuth
            alpha = math.atan2(wy, wx) - az
            alpha = (alpha + math.pi) % (2 * math.pi) - math.pi
            assert _in_piece_triangles(angles, radii[row], alpha, math.hypot(wx, wy)), (gm, yaw, omega)
            checked += 1
            outside += not _in_piece_triangles(angles, radii[row], alpha, 1.03 * math.hypot(wx, wy))
    assert checked > 2000
    # and tight: 3 % faster is outside for some of them
    assert outside > 20


def test_straight_truth_world_steps_never_beat_the_cost_to_go(slope15):
    """The certificate's own property along the truth world's motion (noise-free slip ratio, the
    slip angle's noise within the bound's margin): from random poses on one plane of slope15 (the
    lower flat, the ramp, the upper flat: a step that stays on it), a straight 0.25 s step at a
    random safe wheel speed never lowers the bound's cost-to-go by more than its duration, so no
    drive of such steps beats the bound."""
    rng = np.random.default_rng(3)
    model, risk, rover = SlipModel(), RiskModel(), Rover()
    lb = lower_bound(slope15, START, GOAL, TOL, rover=rover, slip_model=model, risk=risk, motion="slip",
                     slip_margin=(0.0, 0.045))
    world = TruthWorld(slope15, model, rover=rover, risk=risk, model_error=(0.0, 0.0), measurement_noise=(0.0, 0.0))
    fastest = 0.0
    tried = 0
    for band in ((3.0, 5.8), (6.2, 13.8), (14.2, 16.4)):
        for _ in range(300):
            x, y, yaw = rng.uniform(6.0, 14.0), rng.uniform(*band), rng.uniform(-math.pi, math.pi)
            omega = rng.uniform(0.2, 1.0) * rover.max_speed / rover.wheel_radius
            gm, az = slope15.source_slope(np.array([x]), np.array([y]))
            g, psi = raster.slope_and_heading(gm, az, np.array([yaw]))
            s0, b0 = model.slip(float(g[0]), float(psi[0]), omega, rover.mass)
            if max(risk.risks(float(s0), float(b0))) >= 1.0:
                continue
            # the world's slip angle noise drawn inside the margin: 0.045 = 4.5 x its 0.01 sd
            world = TruthWorld(slope15, model, rover=rover, risk=risk, model_error=(0.0, 0.01), seed=tried)
            new, tel = world.step((x, y, yaw), (omega, omega), 0.25, 0.0)
            if abs(tel.true_slip_angle - float(b0)) > 0.045 or not band[0] - 0.2 < new[1] < band[1] + 0.2:
                continue
            drop = lb.cost_to_go(x, y) - lb.cost_to_go(new[0], new[1])
            assert drop <= 0.25 * (1.0 + 1e-9), (x, y, yaw, omega, drop)
            fastest = max(fastest, drop / 0.25)
            tried += 1
    assert tried > 500
    # and the bound is not vacuous there: some steps fall at more than 90 % of its rate
    assert fastest > 0.9


def test_the_slip_ratio_noise_allowance_by_hand():
    # a 75 s bound, 0.25 s steps, sd 0.01, s_up = 0.1 x (1 - 0.1159) = 0.08841 (Table 3), z = 4.5:
    # 4.5 x 0.01 / 0.91159 x sqrt(0.25 x 75.25) = 0.049364 x 4.33733 = 0.21411 s
    s_up = risk_limits(SlipModel(), RiskModel()).s_up
    assert s_up == pytest.approx(0.0884102, abs=1e-7)
    a = slip_noise_allowance(75.0, 0.25, 0.01, s_up, 4.5)
    assert a == pytest.approx(4.5 * 0.01 / (1.0 - s_up) * math.sqrt(0.25 * 75.25), rel=1e-12)
    assert a == pytest.approx(0.21411, abs=1e-5)
    assert slip_noise_allowance(math.inf, 0.25, 0.01, s_up, 4.5) == 0.0
    assert slip_noise_allowance(75.0, 0.25, 0.0, s_up, 4.5) == 0.0
    with pytest.raises(ParameterError, match="step must be a finite number >= 0"):
        slip_noise_allowance(75.0, -1.0, 0.01, s_up, 4.5)


def test_speed_and_slip_together_tighten_the_model_slip_bound(slope15):
    """On the 15 deg ramp the model's slip angle at the safe top speed (|beta| ~ beta_lim at 27 deg off
    the fall line) turns the climb away from uphill: the joint bound for the model's own slip is above
    the ideal-motion bound (69.8 s), and at most the reference a rover that knows the soil drives
    (80.23 s: two legs at 27.25 deg through the noise-free truth world, benchmarks/slip_reference.py)."""
    ideal = lower_bound(slope15, START, GOAL, TOL).seconds
    exact = lower_bound(slope15, START, GOAL, TOL, motion="slip", slip_margin=(0.0, 0.0)).seconds
    assert ideal < 70.0 and 1.08 * ideal < exact < 80.23


def test_ground_speeds_by_hand_and_the_best_climb(slope15):
    """The slipping rover's fastest ground speed along a direction (the lattice's pricing for a
    slip-aware plan): on level ground the standstill slip s = a5 = -0.0335 and a turn of |b5| =
    0.0065 rad either way, so along a corner's direction (96 sectors a quarter: pieces of 2 pi / 384)
    0.3 x 1.0335 / cos(0.0065) / cos(pi / 384) = 0.310067 m/s; on the ramp the best progress uphill
    is over the ground about 32 deg off the fall line (the body's 27 deg plus the slip angle's 5 deg),
    above the truth world's own best (0.13176 m/s by a 2001 x 3000 grid over headings and wheel
    speeds, benchmarks/RESULTS.md) by at most 3 %."""
    from ompl_slip.safety.lower_bound import ground_speeds

    speed = ground_speeds(slope15, rover=Rover(), slip_model=SlipModel(), risk=RiskModel())
    level = speed(np.array([10.0]), np.array([4.0]), np.array([-math.pi]))[0]   # a corner: δ = -π
    assert level == pytest.approx(0.3 * 1.0335 / math.cos(0.0065) / math.cos(math.pi / 384), rel=1e-9)
    assert level == pytest.approx(0.310067, abs=1e-6)
    off = np.radians(np.linspace(0.0, 60.0, 601))
    up = speed(np.full(off.size, 10.0), np.full(off.size, 10.0), math.pi / 2 - off) * np.cos(off)
    assert 30.0 <= math.degrees(off[np.argmax(up)]) <= 34.0
    assert 0.13176 <= up.max() <= 1.03 * 0.13176
    # off the terrain: 0
    assert speed(np.array([-5.0]), np.array([4.0]), np.array([0.0]))[0] == 0.0
