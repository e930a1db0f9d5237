"""The lower bound on the duration of any safe path (ompl_slip.safety.lower_bound)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import ParameterError, RiskModel, Rover, SlipModel, Terrain
from ompl_slip.safety.lower_bound import lower_bound, speed_polygon
from ompl_slip.safety.risk_table import slip_amplitudes
from ompl_slip.safety.riskmap import heading_omega_limits, risk_limits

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
    flat = Terrain.from_heightmap(np.zeros((41, 41)), 0.25, origin=(-0.125, -0.125))   # posts at 0, 0.25 .. 10 m
    assert flat.bounds == (0.0, 0.0, 10.0, 10.0)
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


def test_the_model_slip_factor_by_hand():
    # Table 2/3: a5 = -0.0335, a3 = 1.4396, s_low = 0.0884; one climbing sector psi in [0, 60 deg]
    # at wheel speeds up to W = 5 rad/s (tanh(1.4396 x 5) = 0.9999989), margin d_s = 0.01
    from ompl_slip.safety.lower_bound import _slip_factors

    limits = risk_limits(SlipModel(), RiskModel())
    assert (limits.a5, limits.a3) == (-0.0335, 1.4396) and limits.s_low == pytest.approx(0.0884102, abs=1e-7)
    f = _slip_factors(np.array([0.2, 0.0, 2.0]), np.full((3, 1), 5.0), np.array([0.0, math.pi / 3]), limits, 0.01)
    base = 1.0 + 0.0335 + 0.01                              # 1 - a5 + d_s = 1.0435
    # A = 0.2: c = 0.2 cos 60 = 0.1 (1.2 c < 1.0435: grows with speed): 1.0435 - 0.1 x 0.9999989
    assert f[0, 0] == pytest.approx(base - 0.1 * math.tanh(1.4396 * 5.0), rel=1e-12)
    assert f[0, 0] == pytest.approx(0.9435, abs=1e-6)
    # A = 0 (no slip credited): 1 - a5 + d_s; A = 2 (c = 1, 1.2 c > 1.0435): any safe slip, 1 + s_low + d_s
    assert f[1, 0] == pytest.approx(base, rel=1e-12)
    assert f[2, 0] == pytest.approx(1.0 + limits.s_low + 0.01, rel=1e-12)


def test_the_model_slip_bound_is_tighter_and_its_noise_margin_lowers_it(slope15):
    # any safe slip (s down to -s_low) < the model's slip within 4.5 sigma of noise < the noise-free
    # model slip: on the 15 deg ramp the model's slip (about 0.09 at the safe speed) slows the climb
    kw = dict(sectors_per_quarter=24, motion="slip")
    any_slip = lower_bound(slope15, START, GOAL, TOL, **kw).seconds
    noisy = lower_bound(slope15, START, GOAL, TOL, slip_margin=(0.045, 0.045), **kw).seconds
    exact = lower_bound(slope15, START, GOAL, TOL, slip_margin=(0.0, 0.0), **kw).seconds
    assert any_slip < noisy < exact
    assert exact > 1.15 * any_slip


@pytest.mark.parametrize("kwargs, match", [
    (dict(slip_margin=(0.01, 0.01)), "slip_margin needs motion='slip'"),
    (dict(slip_margin=(-0.01, 0.0), motion="slip"), "slip_margin must be two margins >= 0"),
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


def _polygons_for_tests(rng):
    """Speed polygons of 30 slopes plus degenerate ones: all zero (nothing safe), one spike,
    two opposite spikes (a segment through the origin), random sparse radii, near-circles."""
    rover, model, risk = Rover(), SlipModel(), RiskModel()
    A, B = slip_amplitudes(np.radians(np.linspace(0.0, 20.0, 30)), model.a, model.b, 1.0)
    angles, radii = speed_polygon(A, B, rover=rover, slip_model=model, risk=risk, motion="slip")
    m = angles.size
    spike = np.where(np.arange(m) == 5, 1.0, 0.0)
    pair = np.where(np.arange(m) % (m // 2) == 7, 1.0, 0.0)
    sparse = rng.random((10, m)) * (rng.random((10, m)) < 0.2)
    round_ = 1.0 + 1e-9 * rng.random((3, m))
    return angles, np.vstack([radii, np.zeros(m), spike, pair, sparse, round_])


def _hull_queries(seed: int, n: int):
    """The test polygons, their hull table and n random polygon indices (seeded)."""
    from ompl_slip.safety.lower_bound import _Hulls

    rng = np.random.default_rng(seed)
    angles, radii = _polygons_for_tests(rng)
    return rng, angles, radii, _Hulls(angles, radii), rng.integers(0, radii.shape[0], n)


def test_the_support_table_is_exact():
    # against the definition h(q) = max(0, max_k r_k (q·u_k)) on 400k random and bin-edge
    # directions (the table's candidates must always contain the maximising corner)
    rng, angles, radii, hulls, group = _hull_queries(4, 400_000)
    n = group.size
    theta = rng.uniform(-math.pi, math.pi, n)
    theta[: n // 2] = -math.pi + 2.0 * math.pi / 1024 * rng.integers(0, 1025, n // 2)
    q = rng.uniform(0.1, 3.0, n)
    a, b = q * np.cos(theta), q * np.sin(theta)
    exact = np.maximum(0.0, np.max(radii[group] * (a[:, None] * np.cos(angles)
                                                   + b[:, None] * np.sin(angles)), axis=1))
    assert np.abs(hulls.support(group, a, b) - exact).max() <= 1e-12 * max(1.0, exact.max())


def test_the_slabs_upper_table_bounds_the_support_tightly():
    # the tabulated bound is never below the support and at most 2π/4096 of the polygon's
    # largest radius above it (h is Lipschitz in the angle with constant max |v|)
    rng, angles, radii, hulls, group = _hull_queries(5, 200_000)
    n = group.size
    phi = rng.uniform(-3.0 * math.pi, 3.0 * math.pi, n)
    exact = hulls.support(group, np.cos(phi), np.sin(phi))
    upper = hulls.upper(group, phi)
    assert (upper >= exact).all()
    assert (upper - exact <= 2.0 * math.pi / 4096 * radii.max(axis=1)[group] + 1e-12).all()


@pytest.mark.parametrize("search_cells", [2500, 700])
def test_a_search_over_blocks_still_certifies(slope15, search_cells):
    # 40 000 cells searched over blocks of 4 x 4 (2500) and 8 x 8 (700): the field satisfies
    # condition (1) on every reachable cell's triangles (checked here from the field, the
    # cells' polygons brute force), and the raster value stays below the analytic bound
    # (flat 3 m below the ramp + 2.5 m above it to the disc at 0.3 m/s = 18.3 s, plus the
    # 8 m ramp at the best rate of climb)
    from ompl_slip.safety.lower_bound import _Polygons
    rover, model, risk = Rover(), SlipModel(), RiskModel()
    lb = lower_bound(slope15, START, GOAL, TOL, slab_directions=0, search_cells=search_cells)
    assert lb.search_block == (4 if search_cells == 2500 else 8)
    rate, _ = _best_climb_rate(15.0, rover, model, risk)
    analytic = (2.5 + 3.0) / 0.3 + 8.0 / rate
    assert 0.75 * analytic <= lb.seconds <= analytic
    sets = slope15.slope_sets
    cells = np.flatnonzero(lb.reachable.ravel())
    polys = _Polygons(sets[..., 1].ravel()[cells], (0.5 * (sets[..., 2] + sets[..., 3])).ravel()[cells],
                      rover=rover, slip_model=model, risk=risk, sectors_per_quarter=96,
                      motion="ideal")
    f = lb.field
    h = slope15.cell_size
    ci, cj = np.divmod(cells, slope15.shape[1])
    cos_a, sin_a = np.cos(polys.angles), np.sin(polys.angles)
    for gx, gy in (((f[ci, cj + 1] - f[ci, cj]) / h, (f[ci + 1, cj + 1] - f[ci, cj + 1]) / h),
                   ((f[ci + 1, cj + 1] - f[ci + 1, cj]) / h, (f[ci + 1, cj] - f[ci, cj]) / h)):
        ca, sa = np.cos(polys.azimuth), np.sin(polys.azimuth)
        qa, qb = -gx * ca - gy * sa, gx * sa - gy * ca                 # -∇f in the cell's frame
        lam = np.max(polys.radii[polys.group] * (qa[:, None] * cos_a + qb[:, None] * sin_a), axis=1)
        assert lam.max() <= 1.0 + 1e-9


def test_a_bound_is_computed_once_and_travels_with_its_terrain(slope15):
    import pickle

    first = lower_bound(slope15, START, GOAL, TOL)
    assert lower_bound(slope15, START, GOAL, TOL) is first
    assert lower_bound(slope15, START, (10.0, 16.9), TOL, cached_only=True) is None
    heavier = lower_bound(slope15, START, GOAL, TOL, rover=Rover(mass=80.0))
    assert heavier is not first and heavier.seconds < first.seconds     # 80 kg slips less
    copy = pickle.loads(pickle.dumps(slope15))                # what a fresh worker receives
    again = lower_bound(copy, START, GOAL, TOL, cached_only=True)
    assert again is not None and again.seconds == first.seconds and again.terrain is copy
    for k in range(6):                                      # at most four kept per terrain
        lower_bound(slope15, START, (10.0, 16.0 - 0.1 * k), TOL)
    assert len(slope15.cache("lower_bounds")) == 4
