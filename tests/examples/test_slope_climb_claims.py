"""The paper's Section 4.3 claims, checked over several seeds on slope15 (SLOW: ~1 min).

Marked ``slow`` (``pytest -m "not slow"`` skips it). One sweep, run once for the module with
:func:`ompl_slip.campaign.sweep.run_sweep`: the ends of both of the paper's sweeps, alpha = 0.5 and 0.95 at
50 kg (Fig. 11) and 20 and 80 kg at alpha = 0.7 (Fig. 12), RRT with the example's defaults
(30 s limit, ideal propagator), seeds 0..4, each run in its own fresh process (reproducible: the
outcome of every assertion is fixed by the seeds).

What the paper says and what is asserted (statistics defined in :mod:`ompl_slip.campaign.sweep`):

- "paths were generated that climbed diagonally in sloped areas": at 50 kg, every run's
  time-weighted mean psi on the ramp (|slope| > 1 deg) exceeds ``DIAGONAL_PSI`` = 10 deg;
- "the linear velocity during slope climbing tends to become lower as alpha increases": the
  median over seeds of the top ramp speed, and of the mean ramp speed, is lower at alpha 0.95
  than at 0.5;
- "the velocity during climbing remains below 0.2 m/s" at alpha 0.5: every run. "decreases to below
  0.1 m/s" at 0.95 does NOT hold for the top ramp speed here (0.107..0.123 m/s over seeds 0..9, see
  the README); asserted instead: the median *mean* ramp speed is below 0.1 m/s, and every sample's
  speed is within the risk map's top safe speed of its cell (0.137 m/s on the ramp at 0.95);
- "as the mass increases ... the linear velocity while climbing a slope [becomes] faster": median
  top ramp speed at 80 kg above that at 20 kg;
- rho on flat ground "not zero", "becomes larger as the risk level alpha increases": exactly
  |a5| / s_th + sigma_s phi(Phi^-1(alpha)) / (1 - alpha) (arithmetic in the test);
- "the risk metrics remained below 1 in all cases", and every case reaches the goal (exact
  solutions that passed the independent re-simulation).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import RiskModel, SlipModel
from ompl_slip.campaign.sweep import Case, run_sweep
from ompl_slip.tolerances import TOL

pytestmark = pytest.mark.slow

SEEDS = 5                            # runs per case: seeds 0..4
DIAGONAL_PSI = math.radians(10.0)    # "diagonal": mean heading from the fall line above this
PAPER_SLOW_ALPHA_05 = 0.2            # m/s, Fig. 11b (i)
PAPER_SLOW_ALPHA_095 = 0.1           # m/s, Fig. 11b (iv)
CASES = (Case("α = 0.5", alpha=0.5, mass=50.0), Case("α = 0.95", alpha=0.95, mass=50.0),
         Case("m = 20 kg", alpha=0.7, mass=20.0), Case("m = 80 kg", alpha=0.7, mass=80.0))


@pytest.fixture(scope="module")
def sweep(slope15):
    return run_sweep(CASES, "slope15", runs=SEEDS, base_seed=0, terrain=slope15, first_solution=True)


@pytest.fixture(scope="module")
def by_label(sweep):
    return {c.case.label: c for c in sweep.cases}


def test_every_case_reaches_the_goal(sweep):
    for c in sweep.cases:
        assert c.n_solved == c.n_runs == SEEDS, [(r.seed, r.status, r.message) for r in c.runs]
        for r in c.runs:
            assert r.status == "Exact solution"
            end = r.trajectory.x[-1], r.trajectory.y[-1]
            assert math.hypot(end[0] - sweep.goal[0], end[1] - sweep.goal[1]) <= sweep.goal_tolerance + 1e-9


def test_every_risk_stays_below_one(sweep):
    for r in sweep.all_runs():
        assert np.all(r.trajectory.rho_s < 1.0) and np.all(r.trajectory.rho_beta < 1.0), (r.case.label, r.seed)
        assert r.metrics.max_rho_s < 1.0 and r.metrics.max_rho_beta < 1.0


def test_paths_climb_diagonally_at_50_kg(by_label):
    for label in ("α = 0.5", "α = 0.95"):
        psi = by_label[label].values("ramp_mean_psi")
        assert psi.size == SEEDS and np.all(psi > DIAGONAL_PSI), (label, np.degrees(psi))


def test_ramp_speed_falls_as_alpha_rises(by_label):
    low, high = by_label["α = 0.5"], by_label["α = 0.95"]
    assert high.ramp_top_speed < low.ramp_top_speed, (low.values("ramp_top_speed"), high.values("ramp_top_speed"))
    assert high.ramp_mean_speed < low.ramp_mean_speed, (low.values("ramp_mean_speed"), high.values("ramp_mean_speed"))


def test_paper_speed_bounds(by_label):
    """Below 0.2 m/s at alpha 0.5 (holds for the top speed); at 0.95 only the mean is below 0.1."""
    assert np.all(by_label["α = 0.5"].values("ramp_top_speed") < PAPER_SLOW_ALPHA_05)
    assert by_label["α = 0.95"].ramp_mean_speed < PAPER_SLOW_ALPHA_095


def test_speed_within_the_risk_maps_ceiling(sweep, slope15):
    """Every sample's speed is at most the top safe speed of its cell (a second implementation:
    the risk map's closed forms vs. the planner's checks); on the ramp that ceiling falls with alpha."""
    from ompl_slip.safety.riskmap import risk_map

    ceilings = {}
    for c in sweep.cases:
        rm = risk_map(slope15, c.case.rover(), SlipModel(), c.case.risk())
        ramp = np.nan_to_num(slope15.slope_magnitude, nan=0.0) > math.radians(1.0)
        ceilings[c.case.label] = float(rm.top_safe_speed[ramp].min())
        for r in c.runs:
            i, j = slope15.cell_index(r.trajectory.x, r.trajectory.y)
            limit = rm.top_safe_speed[i, j]
            assert np.all(r.trajectory.v <= limit + TOL.risk_map_speed), (c.case.label, r.seed)
    assert ceilings["α = 0.95"] < ceilings["α = 0.5"]
    assert ceilings["m = 20 kg"] < ceilings["m = 80 kg"]


def test_ramp_speed_rises_with_mass(by_label):
    light, heavy = by_label["m = 20 kg"], by_label["m = 80 kg"]
    assert light.ramp_top_speed < heavy.ramp_top_speed, (light.values("ramp_top_speed"), heavy.values("ramp_top_speed"))


def test_flat_ground_risk_is_the_cvar_bias_and_grows_with_alpha(by_label):
    """On level ground s = a5 and beta = b5 at any speed, so rho = |a5| / s_th + sigma phi(z_alpha) / (1 - alpha):

    alpha 0.5 : z = 0,        phi = 0.398942, / 0.5  = 0.797885, x 0.1 = 0.079788 ; + 0.335 = 0.414788
    alpha 0.95: z = 1.644854, phi = 0.103136, / 0.05 = 2.062713, x 0.1 = 0.206271 ; + 0.335 = 0.541271
    (|a5| / s_th = 0.0335 / 0.1 = 0.335; for rho(R_beta) |b5| / beta_th = 0.0065 / 0.1 = 0.065.)
    """
    a5, b5 = SlipModel().a[4], SlipModel().b[4]
    expected = {"α = 0.5": (0.414788, 0.144788), "α = 0.95": (0.541271, 0.271271)}
    for label, (rho_s, rho_b) in expected.items():
        c = by_label[label]
        risk = RiskModel(alpha=c.case.alpha)
        assert abs(a5) / risk.s_th_low + risk.slip_ratio_bias == pytest.approx(rho_s, abs=1e-6)
        assert abs(b5) / risk.beta_th + risk.slip_angle_bias == pytest.approx(rho_b, abs=1e-6)
        assert np.allclose(c.values("flat_rho_s"), rho_s, atol=1e-6)
        assert np.allclose(c.values("flat_rho_beta"), rho_b, atol=1e-6)
    low, high = by_label["α = 0.5"], by_label["α = 0.95"]
    assert 0.0 < low.flat_rho_s < high.flat_rho_s and 0.0 < low.flat_rho_beta < high.flat_rho_beta
