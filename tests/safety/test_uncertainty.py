"""ompl_slip.safety.uncertainty: the declared input errors, the box's risk against Monte Carlo, and the
risk map, the lower bound and the verification under it (pure: no OMPL)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import RiskModel, Rover, SlipModel
from ompl_slip.errors import ParameterError
from ompl_slip.safety.lower_bound import lower_bound
from ompl_slip.safety.risk_table import slip_amplitudes
from ompl_slip.safety.riskmap import risk_map
from ompl_slip.safety.riskmap import point_risks
from ompl_slip.safety.robustness import point_cvar
from ompl_slip.safety.uncertainty import (InputUncertainty, amplitude_factors, as_uncertainty, box_width,
                                   widened_sets)

MODEL = SlipModel()


# ---------------------------------------------------------------- the value type


@pytest.mark.parametrize("kw, match", [
    ({"slope": -1.0}, "slope sigma"), ({"heading": float("nan")}, "heading sigma"),
    ({"mass": float("inf")}, "mass sigma"), ({"speed": -0.1}, "speed sigma"),
    ({"slope": np.ones(3)}, "2-d"), ({"slope": -np.ones((2, 2))}, ">= 0"), ({"slope": "x"}, "slope sigma"),
])
def test_bad_sigmas_are_one_clear_error(kw, match):
    with pytest.raises(ParameterError, match=match):
        InputUncertainty(**kw)


def test_none_declared_is_the_exact_input_path():
    assert as_uncertainty(None) is None
    assert as_uncertainty(InputUncertainty()) is None
    assert as_uncertainty(InputUncertainty(slope=np.zeros((2, 2)))) is None
    assert as_uncertainty(InputUncertainty(mass=1.0)) == InputUncertainty(mass=1.0)
    with pytest.raises(ParameterError, match="uncertainty must be"):
        as_uncertainty({"slope": 2})


def test_raster_of_the_wrong_shape_or_nan_on_ground_is_refused():
    with pytest.raises(ParameterError, match=r"shape \(3, 4\).*\(5, 5\)"):
        InputUncertainty(slope=np.ones((3, 4))).slope_raster((5, 5))
    raster = np.ones((2, 2))
    raster[1, 0] = np.nan
    ground = np.array([[True, True], [True, False]])
    with pytest.raises(ParameterError, match="NaN at 1 cells with ground .first: row 1, column 0"):
        InputUncertainty(slope=raster).slope_raster((2, 2), ground)
    ok = InputUncertainty(slope=raster).slope_raster((2, 2), ground=~np.isnan(raster))   # NaN off the ground
    assert ok[1, 0] == 0.0 and ok[0, 0] == pytest.approx(math.radians(1.0))


def test_dem_error_to_slope_sigma_by_hand():
    # sigma_z = 0.1 m, h = 0.5 m: atan(0.1 / (sqrt(2) * 0.5)) = atan(0.141421) = 8.0495 deg
    u = InputUncertainty.from_dem_error(0.1, 0.5, mass=5.0)
    assert u.slope == pytest.approx(8.0495, abs=1e-4) and u.mass == 5.0
    with pytest.raises(ParameterError, match="post spacing"):
        InputUncertainty.from_dem_error(0.1, 0.0)


def test_box_width_by_hand():
    # alpha = 0.7: Phi^-1(0.85) = 1.036433, phi(1.036433) = 0.233159; 2 * 0.233159 / 0.3 = 1.554393
    assert box_width(0.7) == pytest.approx(1.554393, abs=1e-5)
    # it exceeds Eq. 13's coefficient phi(Phi^-1(a)) / (1 - a) (1.159 at 0.7): a fold needs more
    assert box_width(0.7) > RiskModel(alpha=0.7).cvar_coefficient


def test_amplitude_factors_by_hand():
    # mass 10 kg at k = 1.554393: e_k = 15.54393 / 60 = 0.259066; exp(1.5659 * 0.259066) = exp(0.405671) = 1.500309
    # speed 0.1: (1 - 0.155439, 1 + 0.155439)
    (a_lo, a_hi), _ = amplitude_factors(InputUncertainty(mass=10.0, speed=0.1), box_width(0.7), MODEL)
    assert a_hi == pytest.approx(1.500309 * 1.155439, rel=1e-5)
    assert a_lo == pytest.approx(0.844561 / 1.500309, rel=1e-5)


def test_widened_sets_flip_a_near_level_cell_to_every_azimuth():
    sets = np.array([[[0.01, 0.02, 1.0, 1.0], [0.2, 0.25, 0.5, 0.7]]])
    k = box_width(0.7)
    w = widened_sets(sets, InputUncertainty(slope=1.0, heading=2.0), k)
    dg, da = k * math.radians(1.0), k * math.radians(2.0)
    assert w[0, 0, 0] == 0.0 and w[0, 0, 1] == pytest.approx(0.02 + dg)
    assert w[0, 0, 3] - w[0, 0, 2] == pytest.approx(2 * math.pi)        # 0.01 < dg: any azimuth
    assert w[0, 1, 0] == pytest.approx(0.2 - dg) and w[0, 1, 1] == pytest.approx(0.25 + dg)
    assert w[0, 1, 2] == pytest.approx(0.5 - da) and w[0, 1, 3] == pytest.approx(0.7 + da)


# ---------------------------------------------------------------- the risk against Monte Carlo


SIGMAS = [InputUncertainty(slope=3.0), InputUncertainty(heading=5.0), InputUncertainty(mass=20.0),
          InputUncertainty(speed=0.1), InputUncertainty(3.0, 5.0, 20.0, 0.1)]     # the validated maxima


@pytest.mark.parametrize("alpha", [0.1, 0.7, 0.95])
@pytest.mark.parametrize("unc", SIGMAS, ids=["slope", "heading", "mass", "speed", "all"])
def test_box_risk_is_never_below_a_monte_carlo_cvar(alpha, unc):
    """On a grid of slopes, headings (fall line, across, diagonal), speeds and masses, a
    Monte-Carlo CVaR of 1e5 draws never exceeds the package's value by more than 0.01 (1 % of the
    threshold rho = 1) with Table 3's model error, 0.02 without (docs/uncertainty.md has the
    whole-domain table: 0.003 and 0.018)."""
    z = np.random.default_rng(7).standard_normal((5, 100_000))
    for sigma, allowed in ((0.0, 0.02), (0.1, 0.01)):
        worst = -math.inf
        risk = RiskModel(alpha=alpha, sigma_s=sigma, sigma_beta=sigma)
        for gdeg in (0.0, 5.0, 15.0):
            for delta in (0.0, 0.5, math.pi / 2, 2.0, math.pi):
                for omega, mass in ((0.3, 80.0), (2.0, 40.0)):
                    g = math.radians(gdeg)
                    ps, pb = point_risks(MODEL, risk, unc, g, delta, omega, mass)
                    if not math.isfinite(ps):
                        continue
                    ms, mb = point_cvar(MODEL, risk, unc, g, delta, omega, mass, z)
                    worst = max(worst, ms - float(ps), mb - float(pb))
        assert worst <= allowed, (sigma, worst)


def test_fold_on_the_fall_line_is_covered_without_an_allowance():
    """Downhill on the fall line with a heading error, beta = b5 + |B| tanh |sin e| dips through 0
    (b5 < 0): the old box missed the CVaR there without its fold allowance; the moment bound reads
    |beta| <= |B'| |sin delta'| tanh + |b5| and covers it as it is."""
    unc = InputUncertainty(heading=5.0)
    risk = RiskModel(alpha=0.1, sigma_s=0.0, sigma_beta=0.0)
    z = np.random.default_rng(1).standard_normal((5, 200_000))
    g, delta, omega, mass = math.radians(18.0), math.pi, 2.0, 80.0
    _, mb = point_cvar(MODEL, risk, unc, g, delta, omega, mass, z)
    _, pb = point_risks(MODEL, risk, unc, g, delta, omega, mass)
    assert mb <= float(pb)


def test_no_uncertainty_is_eqs_3_4_and_13_at_the_point():
    risk = RiskModel()
    g, delta, omega, mass = math.radians(12.0), 0.4, 1.5, 50.0
    ps, pb = point_risks(MODEL, risk, None, g, delta, omega, mass)
    s, beta = MODEL.slip(g, delta, omega, mass)
    assert float(ps) == pytest.approx(risk.slip_ratio_risk(s), abs=1e-12)
    assert float(pb) == pytest.approx(risk.slip_angle_risk(beta), abs=1e-12)


def test_standing_still_the_errors_change_nothing():
    """At omega = 0 every slip term is 0 whatever the drawn inputs (tanh(0) = 0): the realised
    factors are |a5| / s_th and |b5| / beta_th plus the model error, and the bound is the exact
    risk: 0.335 + 0.1159 and 0.065 + 0.1159 at alpha = 0.7 (c = phi(0.5244) / 0.3 = 1.1590)."""
    risk = RiskModel()
    big = InputUncertainty(3.0, 30.0, 20.0, 0.1)
    ps, pb = point_risks(MODEL, risk, big, math.radians(15.0), 1.0, 0.0, 50.0)
    assert float(ps) == pytest.approx(0.335 + 0.1 * 1.1590, abs=1e-4)
    assert float(pb) == pytest.approx(0.065 + 0.1 * 1.1590, abs=1e-4)


def test_box_leaving_the_domain_is_not_traversable():
    ps, pb = point_risks(MODEL, RiskModel(), InputUncertainty(slope=2.0), math.radians(19.0), 0.0, 1.0, 50.0)
    assert ps == math.inf and pb == math.inf      # 19 + 1.55 * 2 > 20 deg


# ---------------------------------------------------------------- risk map and lower bound


def test_risk_map_under_errors_is_the_exact_inputs_relaxation(rough):
    """The checker's risk under errors is the larger of the exact one and the moment bound: the
    exact-input map bounds its speeds from above (what the speed cap and the lower bound need)."""
    rover = Rover()
    exact = risk_map(rough, rover)
    aware = risk_map(rough, rover, uncertainty=InputUncertainty(slope=1.0, heading=3.0, mass=5.0))
    inside = rough.slope_sets[..., 1] + box_width(0.7) * math.radians(1.0) <= MODEL.max_slope
    a, e = aware.top_safe_speed, exact.top_safe_speed
    np.testing.assert_array_equal(a[inside], e[inside])
    beyond = ~inside & rough.mask      # the domain rule: the checker's cells there are not traversable
    assert beyond.any() and not (np.nan_to_num(a[beyond]) > 0.0).any()


def test_exact_inputs_give_the_same_risk_map(rough):
    exact = risk_map(rough)
    none = risk_map(rough, uncertainty=InputUncertainty())
    np.testing.assert_array_equal(exact.top_safe_speed, none.top_safe_speed)


def test_lower_bound_under_errors_relaxes_the_moment_bound(slope15):
    args = (slope15, (10.0, 3.0), (10.0, 17.0), 0.5)
    exact = lower_bound(*args)
    aware = lower_bound(*args, uncertainty=InputUncertainty(slope=2.0, mass=10.0))
    # the moment bound's speed limits (tests/safety/test_lower_bound_errors.py): slower safe speeds
    assert aware.seconds > exact.seconds
    assert lower_bound(*args, uncertainty=InputUncertainty()) is exact
    # slip-aware motion: the exact-input bound (still a bound; docstring)
    assert (lower_bound(*args, motion="slip", uncertainty=InputUncertainty(slope=2.0)).seconds
            == lower_bound(*args, motion="slip").seconds)


def test_verification_reads_the_box_on_the_source(slope15):
    """Problem.verify with errors: the risks at each sample are point_risks on the source plane."""
    from ompl_slip import Problem

    unc = InputUncertainty(slope=2.0)
    p = Problem(slope15, (10.0, 8.0, math.pi / 2), (10.0, 12.0), uncertainty=unc)
    controls, durations = np.array([[0.6, 0.6]]), np.array([2.0])
    states = np.array([[10.0, 8.0, math.pi / 2], [10.0, 8.0 + 0.6 * 0.168 * 2.0, math.pi / 2]])
    tr = p.trajectory(states, controls, durations)
    ps, pb = point_risks(MODEL, p.risk, unc, math.radians(15.0), 0.0, 0.6, p.rover.mass)
    np.testing.assert_allclose(tr.rho_s, float(ps), atol=1e-9)
    np.testing.assert_allclose(tr.rho_beta, float(pb), atol=1e-9)
    exact = Problem(slope15, (10.0, 8.0, math.pi / 2), (10.0, 12.0)).trajectory(states, controls, durations)
    assert (tr.rho_s > exact.rho_s + 0.1).all()
    A, _ = slip_amplitudes(math.radians(15.0), MODEL.a, MODEL.b, 50.0 / 60.0)
    assert exact.rho_s[0] == pytest.approx((A * math.tanh(MODEL.a[2] * 0.6) + MODEL.a[4]) / 0.1 + p.risk.slip_ratio_bias)


# ---------------------------------------------------------------- the moment bound over the domain


def _mc_cvar(risk, unc, slope, delta, omega, mass, z):
    """Per point: the Monte-Carlo CVaR of the realised (R_s, R_beta) (robustness.realised_factors
    at inputs drawn as point_cvar draws them, vectorised over points) and its standard error."""
    from ompl_slip.safety.robustness import realised_factors

    g = np.clip(slope[:, None] + math.radians(unc.slope) * z[0], -MODEL.max_slope, MODEL.max_slope)
    d = delta[:, None] + math.radians(unc.heading) * z[1]
    om = omega[:, None] * (1.0 + unc.speed * z[2])
    m = np.clip(mass[:, None] + unc.mass * z[3], 1e-9, None)
    out = []
    n = z.shape[1]
    k = int(math.ceil((1.0 - risk.alpha) * n))
    for r in realised_factors(MODEL, risk, g, d, om, m, z[4][None, :]):
        tail = np.partition(r, n - k, axis=1)[:, n - k:]
        out.append((tail.mean(axis=1), tail.std(axis=1, ddof=1) / math.sqrt(k)))
    return out


def test_moment_bound_is_never_below_a_monte_carlo_cvar_over_the_domain():
    """Over a grid of the model's domain (slopes 0-17 deg, 7 headings over [0, pi], two speeds, two
    masses; the issue's sigmas, the validated maxima and a small set; alpha 0.3, 0.7, 0.9; model
    error 0.1 and 0.05) the checker's point value is never below the Monte-Carlo CVaR of 20 000
    draws by more than 3 of its standard errors, and its median over the MC value is 1.107 here
    (benchmarks/bench_uncertainty.py --arm domain sweeps a larger grid: median 1.085)."""
    z = np.random.default_rng(11).standard_normal((5, 20_000))
    g, d, om, ms = (a.ravel() for a in np.meshgrid(np.radians([0.0, 5.0, 12.0, 17.0]), np.linspace(0.0, math.pi, 7),
                                                   [0.3, 1.5], [40.0, 80.0], indexing="ij"))
    ratios, worst = [], -math.inf
    for alpha in (0.3, 0.7, 0.9):
        for sigma in (0.1, 0.05):
            risk = RiskModel(alpha=alpha, sigma_s=sigma, sigma_beta=sigma)
            for unc in (InputUncertainty(2.0, 3.0, 10.0, 0.05), InputUncertainty(3.0, 5.0, 20.0, 0.1),
                        InputUncertainty(1.0, 2.0, 5.0, 0.02)):
                for mass in (40.0, 80.0):
                    sel = ms == mass
                    ps, pb = point_risks(MODEL, risk, unc, g[sel], d[sel], om[sel], mass)
                    ok = np.isfinite(ps)
                    (cs, ss), (cb, sb) = _mc_cvar(risk, unc, g[sel][ok], d[sel][ok], om[sel][ok], ms[sel][ok], z)
                    for bound, mc, se in ((ps[ok], cs, ss), (pb[ok], cb, sb)):
                        worst = max(worst, float(np.max(mc - 3.0 * se - bound)))
                        ratios.append(bound / mc)
    ratios = np.concatenate(ratios)
    assert ratios.size > 2000
    assert worst <= 0.0, worst
    assert np.median(ratios) <= 1.12, np.median(ratios)   # measured 1.107 on this grid
