"""Risk tables: exact per-cell values, agreement with the models, soundness of the step bound."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import RiskModel, Rover, SlipModel, Terrain
from ompl_slip.risk_table import build_risk_table, neighbourhood_radius, slip_amplitudes
from ompl_slip.rover import arc_displacement, body_velocity, wrap_angle

A2 = (0.3988, 3.6476, 1.4396, 1.5659, -0.0335)
B2 = (0.4255, -3.3654, 1.3634, 1.1243, -0.0065)


def table_for(terrain: Terrain, mass=50.0, risk=None, model=None, radius=1):
    risk = risk or RiskModel()
    model = model or SlipModel()
    return build_risk_table(
        terrain.slope_magnitude, terrain.uphill_azimuth, terrain.mask, terrain.origin, terrain.cell_size,
        a=model.a, b=model.b, k_m=mass / model.reference_mass, max_slope=model.max_slope,
        s_th_up=risk.s_th_up, s_th_low=risk.s_th_low, beta_th=risk.beta_th,
        bias_s=risk.slip_ratio_bias, bias_beta=risk.slip_angle_bias, radius=radius)


def exact_risks(terrain, model, risk, x, y, travel_yaw, omega, mass):
    """The second implementation: terrain queries + SlipModel + RiskModel, vectorised."""
    g, psi = terrain.slope_and_heading(x, y, travel_yaw)
    s, beta = model.slip(g, psi, omega, mass)
    return risk.slip_ratio_risk(s), risk.slip_angle_risk(beta)


def test_amplitudes_hand_computed_on_the_15_deg_ramp():
    g = math.radians(15.0)  # 0.2617994 rad
    # A = a1 tan(a2 g) exp(-a4 m/m0) = 0.3988 * tan(0.954939) * exp(-1.5659 * 50/60)
    #   = 0.3988 * 1.413083 * exp(-1.304917) = 0.3988 * 1.413083 * 0.271195 = 0.152829
    # B = b1 tan(b2 g) exp(-b4 m/m0) = 0.4255 * tan(-0.881060) * exp(-1.1243 * 50/60)
    #   = 0.4255 * -1.212278 * exp(-0.936917) = 0.4255 * -1.212278 * 0.391834 = -0.202118
    A, B = slip_amplitudes(g, A2, B2, 50.0 / 60.0)
    assert float(A) == pytest.approx(0.152829, abs=1e-6)
    assert float(B) == pytest.approx(-0.202118, abs=1e-6)


def test_ramp_cell_risk_hand_computed(slope15):
    t = table_for(slope15)
    k = t.kernels
    e = t.entry(10.0, 10.0)  # ramp interior: uniform neighbourhood
    assert e[4] == pytest.approx(0.0, abs=1e-12) and e[5] == pytest.approx(0.0, abs=1e-12)
    # straight up (travel yaw = uphill azimuth = pi/2) at top speed omega = 0.3 / 0.168 = 1.785714:
    # tanh(1.4396 * 1.785714) = tanh(2.570714) = 0.988369
    # s = 0.152829 * 1 * 0.988369 + (-0.0335) = 0.117551; R_s = 1.17551
    # CVaR term at alpha = 0.7: 0.1 * phi(0.524401) / 0.3 = 0.1 * 0.347693 / 0.3 = 0.115898
    ts, tb = t.speed_factors(0.3 / 0.168)
    rs, rb, cd = k.risk(e, 0.0, 1.0, ts, tb)
    assert cd == pytest.approx(1.0)
    assert rs == pytest.approx(1.17551 + 0.115898, abs=1e-5)
    # psi = 0: beta = b5 -> R_beta = 0.065, rho = 0.065 + 0.115898
    assert rb == pytest.approx(0.065 + 0.115898, abs=1e-6)


def test_flat_ground_risk_is_the_offsets(flat_terrain):
    t = table_for(flat_terrain)
    e = t.entry(5.0, 5.0)
    ts, tb = t.speed_factors(1.5)
    rs, rb, _ = t.kernels.risk(e, math.cos(0.3), math.sin(0.3), ts, tb)
    # s = a5 = -0.0335 -> R_s = 0.335; beta = b5 -> R_beta = 0.065 (Sec. 4.3: the bias on flat ground)
    assert rs == pytest.approx(0.335 + t.bias_s) and rb == pytest.approx(0.065 + t.bias_beta)


@pytest.mark.parametrize("name", ["slope15", "cross_slope", "crater", "rough"])
def test_kernel_risk_matches_models(name, request):
    terrain = request.getfixturevalue(name)
    model, risk, mass = SlipModel(), RiskModel(alpha=0.9), 35.0
    t = table_for(terrain, mass=mass, risk=risk, model=model, radius=0)
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = terrain.bounds
    n = 0
    for _ in range(3000):
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        e = t.entry(x, y)
        if e is None:
            continue
        yaw, omega = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 1.8)
        ts, tb = t.speed_factors(omega)
        rs, rb, _ = t.kernels.risk(e, math.cos(yaw), math.sin(yaw), ts, tb)
        es, eb = exact_risks(terrain, model, risk, x, y, yaw, omega, mass)
        assert (rs, rb) == pytest.approx((es, eb), abs=1e-9)
        n += 1
    assert n > 500


def test_off_domain_neighbourhoods_have_no_entry(crater):
    t = table_for(crater, radius=1)
    steep = crater.slope_magnitude > SlipModel().max_slope
    assert steep.any()
    i, j = np.argwhere(steep)[0]
    cx, cy = crater.origin[0] + (j + 0.5) * crater.cell_size, crater.origin[1] + (i + 0.5) * crater.cell_size
    assert t.entry(cx, cy) is None
    # a cell one step away from the steep one is excluded too (its neighbourhood reaches it)
    assert t.entry(cx + crater.cell_size, cy) is None


def test_neighbourhood_radius():
    assert neighbourhood_radius(0.075, 0.1) == 1     # 0.3 m/s * 0.25 s
    assert neighbourhood_radius(0.1, 0.1) == 1       # exactly one cell (no rounding up)
    assert neighbourhood_radius(0.25, 0.1) == 3
    assert neighbourhood_radius(0.0, 0.1) == 0


@pytest.mark.parametrize("name", ["slope15", "crater", "rough", "cross_slope"])
def test_step_bound_covers_every_point_of_the_step(name, request):
    """The bound of a step is >= the exact risk at every point of it (second implementation).

    Random steps of 0.25 s with random wheel speeds from random poses; the exact risk is
    evaluated with SlipModel/RiskModel at 400 points along the arc, including its first instant
    (start pose, new control).
    """
    terrain = request.getfixturevalue(name)
    model, risk, rover = SlipModel(), RiskModel(), Rover()
    dt = 0.25
    t = table_for(terrain, risk=risk, model=model,
                  radius=neighbourhood_radius(rover.max_speed * dt, terrain.cell_size))
    k = t.kernels
    rng = np.random.default_rng(11)
    x0, y0, x1, y1 = terrain.bounds
    checked = tight = 0
    tau = np.linspace(0.0, dt, 400)
    for _ in range(4000):
        xs, ys = rng.uniform(x0 + 1, x1 - 1), rng.uniform(y0 + 1, y1 - 1)
        th0 = rng.uniform(-math.pi, math.pi)
        wl, wr = rng.uniform(rover.omega_min, rover.omega_max, 2)
        v, w = body_velocity(wl, wr, rover.wheel_radius, rover.track)
        dx, dy = arc_displacement(th0, v, 0.0, w, dt)
        xe, ye, th1 = xs + dx, ys + dy, th0 + w * dt
        e, e0 = t.entry(xe, ye), t.entry(xs, ys)
        if e is None or e0 is None:
            continue
        omega = rover.slip_omega(wl, wr)
        ts, tb = t.speed_factors(omega)
        rs0, rb0, _ = k.risk(e0, math.cos(th0), math.sin(th0), ts, tb)
        rs, rb, cd = k.risk(e, math.cos(th1), math.sin(th1), ts, tb)
        half = abs(w * dt) / 2
        bs, bb = k.bound(e, cd, rs, rb, rs0, rb0, ts, tb, 1 - math.cos(half), half)
        px, py = arc_displacement(np.full_like(tau, th0), v, 0.0, w, tau)
        es, eb = exact_risks(terrain, model, risk, xs + px, ys + py, wrap_angle(th0 + w * tau), omega, rover.mass)
        assert np.all(np.isfinite(es)), "a step whose end cell has an entry must stay in the domain"
        assert es.max() <= bs + 1e-12 and eb.max() <= bb + 1e-12
        tight += (bs - es.max() < 0.02) and (bb - eb.max() < 0.02)
        checked += 1
    assert checked > 1000
    if name == "slope15":
        # on a uniform slope the bound is tight (mostly the curvature of the heading sweep)
        assert tight > 0.5 * checked
