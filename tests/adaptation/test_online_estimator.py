"""ompl_slip.adaptation.online_estimator: the Bayesian update of (a1, a5), (b1, b5), its uncertainty in the
risk, and bad telemetry rejected with a reason (pure: no OMPL)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ompl_slip import RiskModel, SlipModel
from ompl_slip.adaptation.online_estimator import OnlineSlipEstimator, Prior
from ompl_slip.adaptation.truth_world import looser

MODEL = SlipModel()


def _obs(truth, rng, n, noise=0.014):
    """n observations of a truth model on slopes 5-15 deg, headings 0-90 deg, speeds 0.3-1.8 rad/s."""
    g = np.radians(rng.uniform(5, 15, n)) * rng.choice([-1, 1], n)
    psi = np.radians(rng.uniform(0, 90, n))
    om = rng.uniform(0.3, 1.8, n)
    s, b = truth.slip(g, psi, om, np.full(n, 50.0))
    s = s + noise * rng.standard_normal(n)
    b = b + noise * rng.standard_normal(n)
    return [SimpleNamespace(slope=float(g[k]), heading=float(psi[k]), omega=float(om[k]), mass=50.0,
                            slip_ratio=float(s[k]), slip_angle=float(b[k])) for k in range(n)]


def test_one_update_is_the_closed_form_posterior():
    """Prior N((a1, a5), diag(sd1^2, sd5^2)) and one observation y = a1 phi + a5 + e, e ~ N(0, r):
    the posterior mean is prior + P h (y - h.theta) / (h P h + r), computed here by hand."""
    est = OnlineSlipEstimator(MODEL, RiskModel(), Prior(amplitude=0.3, offset_s=0.01, offset_beta=0.01),
                              measurement_noise=(0.01, 0.01))
    g, psi, om, m = math.radians(10.0), 0.3, 1.0, 50.0
    a = MODEL.a
    phi = math.tan(a[1] * g) * math.cos(psi) * math.tanh(a[2] * om) * math.exp(-a[3] * m / 60.0)
    p1, p5 = (0.3 * a[0]) ** 2, 0.01 ** 2
    r = (0.1 * 0.1) ** 2 + 0.01 ** 2                      # Eq. 13's sigma x threshold, and the sensor
    pred = a[0] * phi + a[4]
    y = pred + 0.05                                       # within the gate (6 predicted sd ~ 0.16)
    denom = phi * phi * p1 + p5 + r
    s, beta = MODEL.slip(g, psi, om, m)
    ok, why = est.update(SimpleNamespace(slope=g, heading=psi, omega=om, mass=m, slip_ratio=y, slip_angle=float(beta)))
    assert ok, why
    p = est.parameters
    assert p["a1"] == pytest.approx(a[0] + p1 * phi * (y - pred) / denom, rel=1e-12)
    assert p["a5"] == pytest.approx(a[4] + p5 * (y - pred) / denom, rel=1e-12)
    assert p["sd_a1"] ** 2 == pytest.approx(p1 - (p1 * phi) ** 2 / denom, rel=1e-9)


def test_learns_a_looser_soil_and_grows_certain():
    truth = looser(MODEL, 1.4)
    est = OnlineSlipEstimator(MODEL)
    before = est.uncertainty().slip_scale
    for tel in _obs(truth, np.random.default_rng(0), 400):
        assert est.update(tel)[0]
    p = est.parameters
    assert p["a1"] == pytest.approx(truth.a[0], rel=0.03)
    assert p["b1"] == pytest.approx(truth.b[0], rel=0.05)
    assert p["a5"] == pytest.approx(truth.a[4], abs=0.005)
    after = est.uncertainty()
    assert before == pytest.approx(0.3) and after.slip_scale < 0.05
    # the offsets' standard errors enter Eq. 13's sigma in quadrature: never below the model error
    assert est.risk().sigma_s >= RiskModel().sigma_s
    assert est.model.a[1:4] == MODEL.a[1:4]


@pytest.mark.parametrize("tel, reason", [
    (dict(slip_ratio=math.nan), "non-finite"),
    (dict(slope=math.radians(25.0)), "domain"),
    (dict(slip_ratio=1.0), "stuck or spinning"),
    (dict(omega=0.0), "standstill"),
    (dict(slip_ratio=0.6), "innovation"),
])
def test_bad_telemetry_is_rejected_with_a_reason_and_leaves_the_estimate(tel, reason):
    est = OnlineSlipEstimator(MODEL)
    base = dict(slope=math.radians(10.0), heading=0.2, omega=1.0, mass=50.0, slip_ratio=0.1, slip_angle=-0.02)
    before = est.parameters
    ok, why = est.update(SimpleNamespace(**{**base, **tel}))
    assert not ok and reason in why
    assert est.parameters == before
    assert sum(est.rejected.values()) == 1


def test_a_stuck_wheel_for_seconds_does_not_corrupt_the_estimate():
    truth = looser(MODEL, 1.2)
    est = OnlineSlipEstimator(MODEL)
    rng = np.random.default_rng(3)
    good = _obs(truth, rng, 200)
    for k, tel in enumerate(good):
        if 50 <= k < 90:                       # 10 s of a stuck wheel at 0.25 s steps
            tel = SimpleNamespace(**{**vars(tel), "slip_ratio": 1.0, "slip_angle": 0.0})
        est.update(tel)
    assert est.rejected and list(est.rejected.values())[0] == 40
    assert est.parameters["a1"] == pytest.approx(truth.a[0], rel=0.05)


def test_the_drive_judges_the_estimate_by_its_worst_soil():
    """The soil is one fixed unknown: the estimate's relative standard errors of a1, b1 put the
    amplitudes at 1 + k(alpha) sigma (a worst case the checker holds), not into the CVaR over
    per-instant input errors. k(0.7) = 2 phi(Phi^-1(0.85)) / 0.3 = 2 * 0.23316 / 0.3 = 1.5544:
    a1 = 0.5 with sigma 0.1 -> 0.5 * 1.15544 = 0.57772; b1 = 0.4 with 0.05 -> 0.4 * 1.07772."""
    from ompl_slip import RiskModel, SlipModel
    from ompl_slip.adaptation.drive import worst_soil
    from ompl_slip.safety.uncertainty import InputUncertainty

    m = SlipModel()
    m = SlipModel(a=(0.5,) + tuple(m.a[1:]), b=(0.4,) + tuple(m.b[1:]))
    unc = InputUncertainty(slope=2.0, slip_scale=0.1, angle_scale=0.05)
    cautious, rest = worst_soil(m, RiskModel(alpha=0.7), unc)
    assert cautious.a[0] == pytest.approx(0.5 * (1 + 0.1 * 1.5544), rel=1e-4)
    assert cautious.b[0] == pytest.approx(0.4 * (1 + 0.05 * 1.5544), rel=1e-4)
    assert tuple(cautious.a[1:]) == tuple(m.a[1:]) and tuple(cautious.b[1:]) == tuple(m.b[1:])
    assert rest.slip_scale == rest.angle_scale == 0.0 and rest.slope == 2.0    # declared errors stay
    assert worst_soil(m, RiskModel(), None) == (m, None)
