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


# ---------------------------------------------------------------------- the confidence sequence
def _climb(truth, rng, n, noise=0.014):
    """n observations of a drive up a 15 deg ramp: headings within 30 deg of the fall line, wheel
    speeds 0.5-0.9 rad/s (the safe climbing speeds on slope15), the truth world's noise."""
    g = np.full(n, math.radians(15.0))
    psi = np.radians(rng.uniform(0.0, 30.0, n))
    om = rng.uniform(0.5, 0.9, n)
    s, b = truth.slip(g, psi, om, np.full(n, 50.0))
    s, b = s + noise * rng.standard_normal(n), b + noise * rng.standard_normal(n)
    return [SimpleNamespace(slope=float(g[k]), heading=float(psi[k]), omega=float(om[k]), mass=50.0,
                            slip_ratio=float(s[k]), slip_angle=float(b[k])) for k in range(n)]


def test_the_sequence_bound_is_where_the_mixture_likelihood_ratio_reaches_two_over_delta():
    """The set is {theta: m / L(theta) < 2 / delta}, m the mixture's marginal likelihood; checked
    here without the closed form: m by a 2-D quadrature of N(theta; m0, M^-1) L(theta) over a
    grid, L(theta) from the observations themselves. Just above the bound on a1 every a5 gives a
    ratio above 2 / delta = 40; just below it some a5 gives one below."""
    from ompl_slip.adaptation.online_estimator import ConfidenceSequence

    cs = ConfidenceSequence(delta=0.05, amplitude=0.1, offset=0.003)
    est = OnlineSlipEstimator(MODEL, sequence=cs)
    obs = _climb(looser(MODEL, 1.2), np.random.default_rng(11), 30)
    for tel in obs:
        assert est.update(tel)[0]
    a = MODEL.a
    phi = np.array([math.tan(a[1] * t.slope) * math.cos(t.heading) * math.tanh(a[2] * t.omega) * math.exp(-a[3] * t.mass / 60.0)
                    for t in obs])
    y = np.array([t.slip_ratio for t in obs])
    r = est._s.noise                                          # (0.1 x 0.1)^2 + 0.01^2

    def log_l(a1, a5):                                        # log likelihood up to a constant
        return -0.5 * ((y[None, None, :] - a1[..., None] * phi - a5[..., None]) ** 2).sum(-1) / r

    sd1, sd5 = 0.1 * a[0], 0.003
    g1, g5 = np.linspace(a[0] - 8 * sd1, a[0] + 8 * sd1, 401), np.linspace(a[4] - 8 * sd5, a[4] + 8 * sd5, 401)
    A1, A5 = np.meshgrid(g1, g5, indexing="ij")
    ref = log_l(np.array([[a[0]]]), np.array([[a[4]]]))[0, 0]   # keeps the exponentials in range
    prior = np.exp(-0.5 * ((A1 - a[0]) / sd1) ** 2 - 0.5 * ((A5 - a[4]) / sd5) ** 2) / (2 * math.pi * sd1 * sd5)
    log_m = ref + math.log((prior * np.exp(log_l(A1, A5) - ref)).sum() * (g1[1] - g1[0]) * (g5[1] - g5[0]))
    bound = est.sequence_intervals()[0][1]
    assert est.amplitude_bounds()[0] == pytest.approx(min(bound, MODEL.a[0] * 1.466), rel=1e-3)
    a5s = np.linspace(a[4] - 0.5, a[4] + 0.5, 200001)        # a1 and a5 trade off along a climb
    for factor, outside in ((1.002, True), (0.998, False)):
        ratio = log_m - log_l(np.full((1, a5s.size), factor * bound), a5s[None, :])[0]   # log m / L
        assert bool(ratio.min() > math.log(40.0)) == outside


def test_the_sequence_holds_the_truth_at_every_update_where_the_posterior_box_does_not():
    """30 simulated climbs of 200 observations each (50 s on slope15's ramp) in the 45 % looser
    soil (a1, b1 1.45 x the prior's; the prior's box reaches 1 + k(0.7) 0.3 = 1.466 x): the bound
    on |a1| lies above the truth at every one of the 6000 updates but in at most delta = 5 % of
    the climbs (1.5; here none), and never increases; the posterior's box, 1 + k sigma at each
    instant, falls below the truth at some update in 5 of the 30 (the estimate, pulled towards
    the prior, crosses it on its way)."""
    from ompl_slip.adaptation.online_estimator import ConfidenceSequence

    k = 1.554391835024549
    truth = looser(MODEL, 1.45)
    rng = np.random.default_rng(2)
    crossed_sequence = crossed_posterior = 0
    for _ in range(30):
        est = OnlineSlipEstimator(MODEL, sequence=ConfidenceSequence())
        assert est.amplitude_bounds()[0] == pytest.approx(MODEL.a[0] * (1 + k * 0.3), rel=1e-12)
        seq = post = False
        last = math.inf
        for tel in _climb(truth, rng, 200):
            est.update(tel)
            bound = est.amplitude_bounds()[0]
            assert bound <= last
            last = bound
            p = est.parameters
            seq |= bound < truth.a[0]
            post |= p["a1"] + k * p["sd_a1"] < truth.a[0]
        crossed_sequence += seq
        crossed_posterior += post
    assert crossed_sequence <= 1
    assert crossed_posterior >= 4


def test_the_bounded_model_keeps_the_posterior_mean_where_the_prior_box_caps_below_it():
    """A soil 60 % looser than the model, beyond the prior's box (1.466 x): after 40 climbing
    observations (after 20 s on level ground) the posterior mean of a1 is above the box, the
    sequence has not yet refuted the box, and the model the checker judges by keeps the posterior
    mean (whose a5 was fitted with it), not the cap; after 600 more the data refute the box and
    the bound is the sequence's own, above the truth."""
    from ompl_slip.adaptation.online_estimator import ConfidenceSequence

    truth = looser(MODEL, 1.6)
    est = OnlineSlipEstimator(MODEL, sequence=ConfidenceSequence())
    rng = np.random.default_rng(5)
    for k in range(80):                       # 20 s on level ground first: it shows a5 (phi = 0)
        est.update(SimpleNamespace(slope=0.0, heading=0.0, omega=1.0, mass=50.0,
                                   slip_ratio=truth.a[4] + 0.014 * rng.standard_normal(),
                                   slip_angle=truth.b[4] + 0.014 * rng.standard_normal()))
    for tel in _climb(truth, rng, 40):
        est.update(tel)
    cap = MODEL.a[0] * (1 + 1.554391835024549 * 0.3)
    mean = est.parameters["a1"]
    assert mean > cap and est.amplitude_bounds()[0] == pytest.approx(cap)
    assert est.bounded_model().a[0] == pytest.approx(mean) and est.bounded_model().a[4] == est.model.a[4]
    for tel in _climb(truth, rng, 600):
        est.update(tel)
    assert est.sequence_intervals()[0][0] > cap
    assert est.amplitude_bounds()[0] > truth.a[0] > cap
