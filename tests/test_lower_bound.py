"""The lower bound on the duration of any safe path (ompl_slip.lower_bound)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import ParameterError, RiskModel, Rover, SlipModel, Terrain
from ompl_slip.lower_bound import lower_bound, speed_polygon
from ompl_slip.risk_table import slip_amplitudes
from ompl_slip.riskmap import heading_omega_limits, risk_limits

START = (10.0, 3.0, math.pi / 2)
GOAL = (10.0, 17.0)
TOL = 0.5


def _best_climb_rate(slope_deg: float, rover: Rover, model: SlipModel, risk: RiskModel):
    """max over ψ of v_top(ψ) cos ψ on a 0.0045° grid of climbing headings (independent of the
    bound's polygons): the fastest progress straight up a ramp, zig-zagging allowed."""
    A, B = slip_amplitudes(np.array([math.radians(slope_deg)]), model.a, model.b,
                           rover.mass / model.reference_mass)
    psi = np.linspace(0.0, math.pi / 2, 20001)
    w_s, w_b = heading_omega_limits(A, B, psi, rover.max_speed / rover.wheel_radius,
                                    risk_limits(model, risk))
    v = rover.wheel_radius * np.minimum(w_s, w_b)[0, 0]
    k = int(np.argmax(v * np.cos(psi)))
    return float(v[k] * np.cos(psi[k])), float(psi[k])


def test_flat_ground_is_the_straight_line_at_top_speed():
    # 10 m x 10 m level ground; start (1, 1), goal (9, 7): |(8, 6)| = 10 m, minus the 0.5 m
    # tolerance = 9.5 m, at the top speed 0.168 m x 0.3/0.168 rad/s = 0.3 m/s: 31.667 s.
    flat = Terrain.from_heightmap(np.zeros((40, 40)), 0.25)
    lb = lower_bound(flat, (1.0, 1.0), (9.0, 7.0), 0.5)
    assert lb.seconds == pytest.approx(9.5 / 0.3, rel=1e-12)
    # the optimum on flat ground is the straight line: no certificate may claim more anywhere
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(0.0, 9.99, size=(200, 2)):
        straight = max(0.0, math.hypot(x - 9.0, y - 7.0) - 0.5) / 0.3
        assert lb.cost_to_go(x, y) == pytest.approx(straight, rel=1e-9, abs=1e-9)


def test_slope15_is_the_analytic_bound(slope15):
    # flat 3 m (y 3 -> 6) and 2.5 m (y 14 -> 17 - 0.5) at 0.3 m/s = 10 s + 8.33 s, the 8 m ramp
    # at the best rate of climb (0.1516 m/s at psi = 27.4 deg, v = 0.171 m/s): 52.8 s; 71.1 s.
    rover, model, risk = Rover(), SlipModel(), RiskModel()
    rate, psi = _best_climb_rate(15.0, rover, model, risk)
    assert rate == pytest.approx(0.1516, abs=5e-4) and math.degrees(psi) == pytest.approx(27.4, abs=0.5)
    analytic = 3.0 / 0.3 + 8.0 / rate + 2.5 / 0.3
    lb = lower_bound(slope15, START, GOAL, TOL, rover=rover, slip_model=model, risk=risk)
    # never above a feasible duration; at most 2.5 % below (the polygon's 0.94 deg sectors and
    # the goal cells)
    assert 0.975 * analytic <= lb.seconds <= analytic
    assert lb.cost_to_go(*START[:2]) == lb.seconds
    assert lb.ratio(2.0 * lb.seconds) == pytest.approx(2.0)


def test_monotone_in_alpha_and_mass(slope15):
    # a larger alpha is more cautious (lower safe speeds) -> a larger bound; with a4, b4 > 0 the
    # slip amplitudes fall with the mass (Eqs. 3-4) -> a heavier rover is faster on the ramp
    model = SlipModel()
    assert model.a[3] > 0 and model.b[3] > 0
    coarse = dict(sectors_per_quarter=24)                  # the ordering does not need the precision
    by_alpha = [lower_bound(slope15, START, GOAL, TOL, risk=RiskModel(alpha=a), **coarse).seconds
                for a in (0.5, 0.9)]
    assert by_alpha[0] < by_alpha[1]
    by_mass = [lower_bound(slope15, START, GOAL, TOL, rover=Rover(mass=m), **coarse).seconds
               for m in (30.0, 80.0)]
    assert by_mass[0] > by_mass[1]


def test_the_polygon_contains_every_safe_velocity():
    # the true speed limit at 1800 headings on 11 slopes lies inside the polygon K: for every
    # of 720 directions e, e·w <= h_K(e) (the support function of K, a max over its corners)
    rover, model, risk = Rover(), SlipModel(), RiskModel()
    slopes = np.radians(np.linspace(0.0, 20.0, 11))
    A, B = slip_amplitudes(slopes, model.a, model.b, rover.mass / model.reference_mass)
    angles, radii = speed_polygon(A, B, rover=rover, slip_model=model, risk=risk,
                                  sectors_per_quarter=8)
    psi = np.linspace(0.0, math.pi / 2, 451)
    w_s, w_b = heading_omega_limits(A, B, psi, rover.max_speed / rover.wheel_radius,
                                    risk_limits(model, risk))
    v = rover.wheel_radius * np.minimum(w_s, w_b)                       # (n, 2, k)
    delta = np.concatenate([psi, math.pi - psi])                        # climbing, descending
    speed = np.concatenate([v[:, 0], v[:, 1]], axis=1)
    e = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    support = np.max(radii[:, None, :] * np.cos(angles[None, None, :] - e[None, :, None]), axis=2)
    for sign in (1.0, -1.0):                                            # and the mirror image
        proj = speed[:, None, :] * np.cos(sign * delta[None, None, :] - e[None, :, None])
        assert (proj.max(axis=2) <= support + 1e-12).all()


def test_a_wall_of_steep_ground_makes_the_goal_unreachable():
    # a 30 deg band (outside the 20 deg model domain) across the whole terrain at y in [4, 6]
    y = (np.arange(40) + 0.5) * 0.25
    z = np.clip(y - 4.0, 0.0, 2.0)[:, None] * math.tan(math.radians(30.0)) * np.ones((1, 40))
    wall = Terrain.from_heightmap(z, 0.25)
    lb = lower_bound(wall, (5.0, 1.0), (5.0, 9.0), 0.5)
    assert lb.seconds == math.inf and lb.method == "unreachable"
    assert lb.cost_to_go(5.0, 1.0) == math.inf
    assert math.isnan(lb.ratio(100.0))


def test_start_in_the_goal_disc_is_zero(slope15):
    lb = lower_bound(slope15, (10.0, 16.8), GOAL, TOL)
    assert lb.seconds == 0.0 and lb.method == "goal"


def test_slip_motion_is_below_the_ideal_one(slope15):
    # the slip model's ground velocities include v (1 - s) with s down to -s_low and a sideways
    # part: more velocities -> a lower (still sound) bound
    ideal = lower_bound(slope15, START, GOAL, TOL, sectors_per_quarter=24)
    slip = lower_bound(slope15, START, GOAL, TOL, sectors_per_quarter=24, motion="slip")
    assert slip.seconds <= ideal.seconds


@pytest.mark.parametrize("kwargs, match", [
    (dict(start=(-1.0, 3.0)), "start: no ground"),
    (dict(goal=(10.0, 30.0)), "goal: no ground"),
    (dict(goal_tolerance=0.0), "goal_tolerance must be > 0"),
    (dict(motion="teleport"), "motion must be one of ideal, slip"),
    (dict(start=(1.0,)), r"start must be \(x, y\)"),
    (dict(start=(math.nan, 3.0)), "start x must be a finite"),
    (dict(sectors_per_quarter=0), "sectors_per_quarter must be an integer >= 1"),
])
def test_bad_arguments(slope15, kwargs, match):
    args = dict(terrain=slope15, start=START, goal=GOAL, goal_tolerance=TOL) | kwargs
    with pytest.raises(ParameterError, match=match):
        lower_bound(**args)
