"""Tests of ompl_slip.safety.speed_limits: the per-plane speed limits the risk map is made of."""

from __future__ import annotations

import math

import numpy as np

from ompl_slip import RiskModel, SlipModel
from ompl_slip.safety.risk_table import slip_amplitudes
from ompl_slip.safety.speed_limits import heading_omega_limits, risk_limits, top_safe_omega
from ompl_slip.tolerances import TOL

V_MAX = 0.3  # Rover() top speed [m/s]: 0.3 / 0.168 rad/s on a 0.168 m wheel


def test_certified_bisection_tolerance():
    # the result is at most tol below the exact supremum: compare with a 1e-15 rad/s run
    sm, rk = SlipModel(), RiskModel()
    limits = risk_limits(sm, rk)
    A, B = slip_amplitudes(np.radians(np.linspace(0.0, 20.0, 401)), sm.a, sm.b, 50.0 / 60.0)
    w_max = V_MAX / 0.168
    tol = TOL.risk_map_speed / 0.168
    coarse = top_safe_omega(A, B, w_max, limits, tol)
    fine = top_safe_omega(A, B, w_max, limits, 1e-15)
    assert np.all(coarse <= fine + 1e-15) and np.all(fine - coarse <= tol)
    assert np.all(np.diff(fine) <= 1e-15)                     # steeper is never faster


def test_heading_limits_by_hand_on_18_degrees():
    # Table 2, 50 kg on m0 = 60 kg (k_m = 5/6), an 18 deg (0.31416 rad) plane:
    #   A = a1 tan(a2 g) exp(-a4 k_m) = 0.3988 tan(1.14593) exp(-1.30492) = 0.3988 * 2.21031 * 0.27120 = 0.2391
    #   B = b1 tan(b2 g) exp(-b4 k_m) = 0.4255 tan(-1.05727) exp(-0.93692) = 0.4255 * -1.77306 * 0.39183 = -0.2956
    # Table 3 at alpha = 0.7: U = L = 0.1 (1 - 0.11590) = 0.08841, Bt = 0.08841 rad.
    # Straight up (psi = 0, climbing): s = A tanh(a3 w) + a5 < U, tanh < (0.08841 + 0.0335) / 0.2391
    #   = 0.5100, w_s = atanh(0.5100) / 1.4396 = 0.391 rad/s; beta = b5 there: w_beta = w_max.
    # Straight down (psi = 0, descending): -A tanh + a5 > -L, tanh < (0.08841 - 0.0335) / 0.2391
    #   = 0.2297, w_s = atanh(0.2297) / 1.4396 = 0.162 rad/s: slower than up (a5 < 0 pushes s to -L).
    # Across (psi = pi/2, climbing): cos = 0, w_s = w_max; beta = B tanh(b3 w) + b5 > -Bt,
    #   tanh < (0.08841 - 0.0065) / 0.2956 = 0.2771, w_beta = atanh(0.2771) / 1.3634 = 0.209 rad/s.
    sm, rk = SlipModel(), RiskModel()
    limits = risk_limits(sm, rk)
    g, k_m, w_max = math.radians(18.0), 50.0 / 60.0, V_MAX / 0.168
    a, b = sm.a, sm.b
    A = a[0] * math.tan(a[1] * g) * math.exp(-a[3] * k_m)
    B = b[0] * math.tan(b[1] * g) * math.exp(-b[3] * k_m)
    U = rk.s_th_up * (1.0 - rk.slip_ratio_bias)
    Bt = rk.beta_th * (1.0 - rk.slip_angle_bias)
    assert math.isclose(A, 0.2391, abs_tol=1e-4) and math.isclose(B, -0.2956, abs_tol=1e-4)
    w_s, w_b = heading_omega_limits([A], [B], [0.0, 0.5 * math.pi], w_max, limits)
    assert w_s.shape == w_b.shape == (1, 2, 2)
    up = math.atanh((U - a[4]) / A) / a[2]
    down = math.atanh((U + a[4]) / A) / a[2]             # L = U here (s_th_low = s_th_up)
    across = math.atanh((Bt + b[4]) / -B) / b[2]
    assert math.isclose(up, 0.391, abs_tol=1e-3) and math.isclose(down, 0.162, abs_tol=1e-3)
    assert math.isclose(across, 0.209, abs_tol=1e-3)
    np.testing.assert_allclose(w_s[0, :, 0], [up, down], rtol=1e-12)
    np.testing.assert_allclose(w_b[0, :, 0], [w_max, w_max], rtol=1e-12)
    np.testing.assert_allclose(w_s[0, :, 1], [w_max, w_max], atol=1e-9)
    assert math.isclose(w_b[0, 0, 1], across, rel_tol=1e-12)
    # the top safe speed is max over psi of min(w_s, w_beta) (w_s rises, w_beta falls): at
    # least straight up's 0.391 rad/s, and on a fine grid of headings no heading does better
    top = top_safe_omega(np.array([A]), np.array([B]), w_max, limits, 1e-12)[0]
    psi = np.linspace(0.0, 0.5 * math.pi, 20001)
    gs, gb = heading_omega_limits([A], [B], psi, w_max, limits)
    best = np.minimum(gs, gb)[0].max()                   # over both branches and the grid
    assert top >= up
    assert best <= top + 1e-12 and top - best < 1e-4
