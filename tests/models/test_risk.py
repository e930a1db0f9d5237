"""Risk model, Eqs. 11-13: hand-computed CVaR, a Monte-Carlo check, properties, validation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ompl_slip import ParameterError, RiskModel, SlipModel, cvar_gaussian
from ompl_slip.models.risk import cvar_coefficient, slip_angle_risk_factor, slip_ratio_risk_factor


# ---- Eq. 13 by hand -------------------------------------------------------------------------


def test_cvar_coefficient_hand_values():
    # alpha = 0.5: Phi^-1(0.5) = 0, phi(0) = 1/sqrt(2 pi) = 0.398942, / (1 - 0.5) = 0.797885
    assert cvar_coefficient(0.5) == pytest.approx(0.797885, abs=1e-6)
    # alpha = 0.7: Phi^-1(0.7) = 0.524401, phi = exp(-0.524401^2 / 2) / 2.506628
    #            = exp(-0.137498) / 2.506628 = 0.871537 / 2.506628 = 0.347693, / 0.3 = 1.158975
    assert cvar_coefficient(0.7) == pytest.approx(1.158975, abs=1e-6)
    # alpha = 0.9: Phi^-1(0.9) = 1.281552, phi = exp(-0.821187) / 2.506628 = 0.439909 / 2.506628
    #            = 0.175498, / 0.1 = 1.754983
    assert cvar_coefficient(0.9) == pytest.approx(1.754983, abs=1e-5)


def test_cvar_gaussian_hand_value():
    # mean R = 0.5, sigma = 0.1, alpha = 0.7: 0.5 + 0.1 * 1.158975 = 0.615898
    assert cvar_gaussian(0.5, 0.1, 0.7) == pytest.approx(0.615898, abs=1e-6)
    # sigma = 0: CVaR is the mean
    assert cvar_gaussian(0.5, 0.0, 0.99) == 0.5


def _inv_cdf_by_bisection(alpha: float) -> float:
    """Phi^-1 by bisection on Phi(z) = (1 + erf(z / sqrt 2)) / 2: a second implementation."""
    lo, hi = -40.0, 40.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if 0.5 * (1.0 + math.erf(mid / math.sqrt(2.0))) < alpha:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def test_cvar_coefficient_matches_second_implementation():
    for alpha in (0.01, 0.3, 0.5, 0.7, 0.9, 0.95, 0.999):
        z = _inv_cdf_by_bisection(alpha)
        expected = math.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi) / (1.0 - alpha)
        assert cvar_coefficient(alpha) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(cvar_coefficient(np.array([[0.5, 0.7]])), [[0.797885, 1.158975]],
                               atol=1e-6)


def test_cvar_matches_monte_carlo_tail_mean():
    # CVaR_alpha = E[X | X >= VaR_alpha]; 400k seeded samples of N(0.3, 0.2^2)
    rng = np.random.default_rng(12345)
    x = rng.normal(0.3, 0.2, 400_000)
    for alpha in (0.5, 0.7, 0.9):
        tail = x[x >= np.quantile(x, alpha)]
        # standard error of the tail mean ~ 0.2 / sqrt(n (1 - alpha)) <= 0.0011
        assert cvar_gaussian(0.3, 0.2, alpha) == pytest.approx(tail.mean(), abs=0.005)


# ---- Eq. 13 properties ----------------------------------------------------------------------


def test_cvar_at_least_mean_and_grows_with_alpha_and_sigma():
    alphas = np.linspace(0.01, 0.99, 99)
    sigmas = np.array([0.0, 0.05, 0.1, 0.3])
    mean = -0.2
    rho = cvar_gaussian(mean, sigmas[:, None], alphas[None, :])
    assert rho.shape == (4, 99)
    assert np.all(rho >= mean)
    assert np.all(np.diff(rho[1:], axis=1) > 0), "grows with alpha (sigma > 0)"
    assert np.all(np.diff(rho, axis=0) > 0), "grows with sigma"


@pytest.mark.parametrize("alpha", [0.0, 1.0, -0.5, 1.5, math.nan])
def test_cvar_alpha_outside_open_interval(alpha):
    with pytest.raises(ParameterError, match=r"alpha must lie in the open interval \(0, 1\) "
                                             r"\(alpha = 1 makes the Gaussian CVaR infinite\), got"):
        cvar_gaussian(0.0, 0.1, alpha)


def test_cvar_bad_sigma():
    with pytest.raises(ParameterError, match=r"sigma must be finite and >= 0, got -0.1"):
        cvar_gaussian(0.0, -0.1, 0.7)


# ---- Eqs. 11-12 -----------------------------------------------------------------------------


def test_risk_factors_by_hand():
    # Eq. 11: s = 0.05 >= 0 -> |0.05 / 0.1| = 0.5;  s = -0.05 < 0 -> |-0.05 / 0.2| = 0.25
    assert slip_ratio_risk_factor(0.05, 0.1, 0.2) == pytest.approx(0.5)
    assert slip_ratio_risk_factor(-0.05, 0.1, 0.2) == pytest.approx(0.25)
    np.testing.assert_allclose(slip_ratio_risk_factor(np.array([0.05, -0.05, 0.0]), 0.1, 0.2),
                               [0.5, 0.25, 0.0])
    # Eq. 12: |beta / beta_th| = |-0.03 / 0.1| = 0.3
    assert slip_angle_risk_factor(-0.03, 0.1) == pytest.approx(0.3)


def test_risk_model_hand_values():
    r = RiskModel(alpha=0.7, s_th_up=0.1, s_th_low=0.2, sigma_s=0.1, beta_th=0.1, sigma_beta=0.05)
    # bias_s = 0.1 * 1.158975 = 0.115898;  bias_beta = 0.05 * 1.158975 = 0.057949
    assert r.slip_ratio_bias == pytest.approx(0.115898, abs=1e-6)
    assert r.slip_angle_bias == pytest.approx(0.057949, abs=1e-6)
    assert r.cvar_coefficient == pytest.approx(1.158975, abs=1e-6)
    # rho(R_s) at s = 0.05: 0.5 + 0.115898 = 0.615898; at s = -0.05: 0.25 + 0.115898 = 0.365898
    assert r.slip_ratio_risk(0.05) == pytest.approx(0.615898, abs=1e-6)
    assert r.slip_ratio_risk(-0.05) == pytest.approx(0.365898, abs=1e-6)
    # rho(R_beta) at beta = -0.03: 0.3 + 0.057949 = 0.357949
    assert r.slip_angle_risk(-0.03) == pytest.approx(0.357949, abs=1e-6)
    assert r.risks(0.05, -0.03) == (r.slip_ratio_risk(0.05), r.slip_angle_risk(-0.03))


def test_flat_ground_risk_is_the_positive_bias():
    # Fig. 11c: on flat ground rho is not zero, the bias grows with alpha
    biases = [RiskModel(alpha=a).slip_ratio_risk(0.0) for a in (0.5, 0.7, 0.9, 0.95)]
    assert biases[0] > 0 and np.all(np.diff(biases) > 0)


def test_traversable_threshold():
    r = RiskModel()
    # rho_s < 1  <=>  |s| < 0.1 * (1 - 0.115898) = 0.088410
    assert r.traversable(0.0884, 0.0) is True
    assert r.traversable(0.0885, 0.0) is False
    assert r.traversable(-0.0885, 0.0) is False
    assert r.traversable(0.0, -0.0885) is False
    assert r.traversable(0.0, 0.0884) is True


def test_traversable_scalar_and_array_agree():
    r = RiskModel(alpha=0.8, s_th_low=0.15)
    rng = np.random.default_rng(3)
    s = rng.uniform(-0.15, 0.15, 500)
    beta = rng.uniform(-0.12, 0.12, 500)
    arr = r.traversable(s, beta)
    assert arr.dtype == bool and arr.shape == (500,)
    expected = (r.slip_ratio_risk(s) < 1.0) & (r.slip_angle_risk(beta) < 1.0)
    assert np.array_equal(arr, expected)
    assert 0 < arr.sum() < 500
    scalar = [r.traversable(float(s[i]), float(beta[i])) for i in range(500)]
    assert all(type(v) is bool for v in scalar)
    assert scalar == arr.tolist()
    assert type(r.traversable(np.float64(0.01), np.float32(0.01))) is bool
    np.testing.assert_allclose(r.slip_ratio_risk(s), [r.slip_ratio_risk(float(v)) for v in s],
                               rtol=1e-15)


def test_slip_angle_risk_is_symmetric():
    r = RiskModel()
    beta = np.linspace(-0.3, 0.3, 61)
    np.testing.assert_array_equal(r.slip_angle_risk(beta), r.slip_angle_risk(-beta))


def test_uphill_state_risk_with_table2_and_table3():
    # Heading 0, 0.2 m/s (omega = 0.2 / 0.168 = 1.19 rad/s), 60 kg, beta = b5 = -0.0065:
    # s = 0.0242 at 10 deg and 0.0768 at 15 deg (both below 0.0884: traversable), 0.221 at 20 deg.
    m, r = SlipModel(), RiskModel()
    omega = 0.2 / 0.168
    assert r.traversable(*m.slip(math.radians(10), 0.0, omega, 60.0)) is True
    assert r.traversable(*m.slip(math.radians(15), 0.0, omega, 60.0)) is True
    s20, b20 = m.slip(math.radians(20), 0.0, omega, 60.0)
    assert s20 > 0.0885 and r.traversable(s20, b20) is False


# ---- validation -----------------------------------------------------------------------------


def test_risk_model_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        RiskModel().alpha = 0.5  # type: ignore[misc]


@pytest.mark.parametrize("kwargs, message", [
    (dict(alpha=1.0), r"alpha must lie in the open interval \(0, 1\) \(alpha = 1 makes the "
                      r"Gaussian CVaR infinite\), got 1.0"),
    (dict(alpha=0.0), r"alpha must lie in the open interval \(0, 1\).*got 0.0"),
    (dict(alpha=math.nan), r"alpha must be a finite real number, got nan"),
    (dict(s_th_up=0.0), r"s_th_up must be > 0, got 0.0"),
    (dict(s_th_low=-0.1), r"s_th_low must be > 0, got -0.1; pass the magnitude of the lower "
                          r"threshold .* s_th_low=0.1"),
    (dict(beta_th=math.inf), r"beta_th must be a finite real number, got inf"),
    (dict(sigma_s=-0.1), r"sigma_s must be >= 0 \(a standard deviation\), got -0.1"),
    (dict(sigma_beta="x"), r"sigma_beta must be a finite real number, got 'x'"),
])
def test_bad_risk_model(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        RiskModel(**kwargs)


def test_zero_sigma_allowed_and_variance_reading():
    assert RiskModel(sigma_s=0.0).slip_ratio_risk(0.05) == pytest.approx(0.5)
    # The "variance 0.1" reading of Table 3 is sigma = sqrt(0.1) = 0.316: a bias of 0.3665
    assert RiskModel(sigma_s=math.sqrt(0.1)).slip_ratio_bias == pytest.approx(0.366500, abs=1e-5)


def test_nan_inputs_raise():
    r = RiskModel()
    with pytest.raises(ParameterError, match=r"s \(slip ratio\) is NaN"):
        r.slip_ratio_risk(math.nan)
    with pytest.raises(ParameterError, match=r"beta \(slip angle\) is NaN"):
        r.slip_angle_risk(math.nan)
    with pytest.raises(ParameterError, match=r"s \(slip ratio\) contains NaN \(1 of 2 values\)"):
        r.traversable(np.array([0.0, np.nan]), 0.0)
    with pytest.raises(ParameterError, match=r"beta \(slip angle\) is NaN"):
        r.traversable(0.0, math.nan)
