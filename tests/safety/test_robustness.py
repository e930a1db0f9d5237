"""ompl_slip.robustness: the realised factors, the slope error field, and a path's Monte-Carlo
execution (pure: the path is a hand-made straight climb, no planner)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import Problem, RiskModel, SlipModel
from ompl_slip.errors import ParameterError
from ompl_slip.models.risk import slip_angle_risk_factor, slip_ratio_risk_factor
from ompl_slip.safety.robustness import _unit_field, realised_factors, robustness
from ompl_slip.safety.uncertainty import InputUncertainty

MODEL, RISK = SlipModel(), RiskModel()


def test_realised_factors_are_eqs_3_4_11_12_without_noise():
    g, delta, omega, mass = math.radians(12.0), 0.4, 1.5, 50.0
    rs, rb = realised_factors(MODEL, RISK, g, delta, omega, mass, 0.0)
    s, beta = MODEL.slip(g, delta, omega, mass)           # |delta| <= pi/2: gamma = +g, psi = delta
    assert float(rs) == pytest.approx(slip_ratio_risk_factor(s, 0.1, 0.1), abs=1e-12)
    assert float(rb) == pytest.approx(slip_angle_risk_factor(beta, 0.1), abs=1e-12)
    # descending (delta = pi - 0.4): Table 1 gives gamma = -g, psi = 0.4
    rs, _ = realised_factors(MODEL, RISK, g, math.pi - 0.4, omega, mass, 0.0)
    s, _ = MODEL.slip(-g, 0.4, omega, mass)
    assert float(rs) == pytest.approx(slip_ratio_risk_factor(s, 0.1, 0.1), abs=1e-12)


def test_slope_error_field_is_unit_variance_and_correlated_over_its_length():
    rng = np.random.default_rng(0)
    xy = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [3.0, 0.0]])
    f = _unit_field(rng, xy, 1.0, 3000)
    assert f.std() == pytest.approx(1.0, abs=0.02)
    corr = np.corrcoef(f.T)
    # exp(-d^2 / 2): d = 0.5 -> 0.882, d = 1 -> 0.607, d = 3 -> 0.011 (Monte-Carlo and bilinear error ~0.05)
    assert corr[0, 1] == pytest.approx(0.882, abs=0.05)
    assert corr[0, 2] == pytest.approx(0.607, abs=0.06)
    assert abs(corr[0, 3]) < 0.08


@pytest.fixture(scope="module")
def climb(slope15):
    """Straight up the 15 deg ramp at 0.6 rad/s for 20 s from (10, 7): 2.0 m of ramp."""
    p = Problem(slope15, (10.0, 7.0, math.pi / 2), (10.0, 12.0))
    return p, np.array([[10.0, 7.0, math.pi / 2], [10.0, 7.0 + 0.6 * 0.168 * 20.0, math.pi / 2]]), \
        np.array([[0.6, 0.6]]), np.array([20.0])


def test_same_seed_same_result_and_errors_raise_the_risk(climb):
    p, states, controls, durations = climb
    small = robustness(p, states, controls, durations, InputUncertainty(slope=0.5), runs=300, seed=4)
    again = robustness(p, states, controls, durations, InputUncertainty(slope=0.5), runs=300, seed=4)
    np.testing.assert_array_equal(small.cvar_s, again.cvar_s)
    big = robustness(p, states, controls, durations, InputUncertainty(slope=3.0, mass=20.0), runs=300, seed=4)
    assert big.max_cvar > small.max_cvar
    assert 0.0 <= big.exceed_samples <= big.exceed_runs <= 1.0
    doc = big.as_dict(samples=True)
    assert len(doc["cvar_s"]) == doc["n_samples"] == big.t.size


def test_cvar_per_sample_matches_eq_13_when_only_the_model_errs(climb):
    """With a negligible input error the realised R_s = R + sigma Z: its CVaR is Eq. 13's rho."""
    p, states, controls, durations = climb
    rb = robustness(p, states, controls, durations, InputUncertainty(speed=1e-9), runs=4000, seed=1)
    tr = p.trajectory(states, controls, durations, dt=p.step_size)
    on_ramp = (tr.y > 7.2) & (tr.y < 9.0)
    np.testing.assert_allclose(rb.cvar_s[on_ramp], tr.rho_s[on_ramp], atol=4 * rb.se_s.max())


def test_bad_arguments(climb):
    p, states, controls, durations = climb
    with pytest.raises(ParameterError, match="needs declared input errors"):
        robustness(p, states, controls, durations)
    with pytest.raises(ParameterError, match="runs"):
        robustness(p, states, controls, durations, InputUncertainty(slope=1.0), runs=2)
    with pytest.raises(ParameterError, match="correlation_length"):
        robustness(p, states, controls, durations, InputUncertainty(slope=1.0), correlation_length=-1.0)
