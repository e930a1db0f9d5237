"""Risk tables: exact per-cell values, agreement with the models, soundness of the step bound."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import RiskModel, SlipModel, Terrain
from ompl_slip.safety.risk_table import STRIDE, build_risk_table, slip_amplitudes

A2 = (0.3988, 3.6476, 1.4396, 1.5659, -0.0335)
B2 = (0.4255, -3.3654, 1.3634, 1.1243, -0.0065)


def table_for(terrain: Terrain, mass=50.0, risk=None, model=None):
    risk = risk or RiskModel()
    model = model or SlipModel()
    return build_risk_table(
        terrain.slope_magnitude, terrain.uphill_azimuth, terrain.mask, terrain.origin, terrain.cell_size,
        a=model.a, b=model.b, k_m=mass / model.reference_mass, max_slope=model.max_slope,
        s_th_up=risk.s_th_up, s_th_low=risk.s_th_low, beta_th=risk.beta_th,
        bias_s=risk.slip_ratio_bias, bias_beta=risk.slip_angle_bias)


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
    A, B, ca, sa = t.cells[t.index(10.0, 10.0), :4]
    assert (A, B) == pytest.approx((0.152829, -0.202118), abs=1e-6)   # test above
    assert (ca, sa) == pytest.approx((0.0, 1.0), abs=1e-9)            # uphill = +y
    # straight up (travel yaw = uphill azimuth = pi/2) at top speed omega = 0.3 / 0.168 = 1.785714:
    # tanh(1.4396 * 1.785714) = tanh(2.570714) = 0.988369
    # s = 0.152829 * 1 * 0.988369 + (-0.0335) = 0.117551; R_s = 1.17551
    # CVaR term at alpha = 0.7: 0.1 * phi(0.524401) / 0.3 = 0.1 * 0.347693 / 0.3 = 0.115898
    rs, rb = t.point_risk(10.0, 10.0, math.pi / 2, 0.3 / 0.168)
    assert rs == pytest.approx(1.17551 + 0.115898, abs=1e-5)
    # psi = 0: beta = b5 -> R_beta = 0.065, rho = 0.065 + 0.115898
    assert rb == pytest.approx(0.065 + 0.115898, abs=1e-6)


def test_flat_ground_risk_is_the_offsets(flat_terrain):
    t = table_for(flat_terrain)
    rs, rb = t.point_risk(5.0, 5.0, 0.3, 1.5)
    # s = a5 = -0.0335 -> R_s = 0.335; beta = b5 -> R_beta = 0.065 (Sec. 4.3: the bias on flat ground)
    assert rs == pytest.approx(0.335 + t.bias_s) and rb == pytest.approx(0.065 + t.bias_beta)


@pytest.mark.parametrize("name", ["slope15", "cross_slope", "crater", "rough"])
def test_kernel_risk_matches_models(name, request):
    terrain = request.getfixturevalue(name)
    model, risk, mass = SlipModel(), RiskModel(alpha=0.9), 35.0
    t = table_for(terrain, mass=mass, risk=risk, model=model)
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = terrain.bounds
    n = 0
    for _ in range(3000):
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        if not t.traversable(x, y):
            continue
        yaw, omega = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 1.8)
        rs, rb = t.point_risk(x, y, yaw, omega)
        es, eb = exact_risks(terrain, model, risk, x, y, yaw, omega, mass)
        assert (rs, rb) == pytest.approx((es, eb), abs=1e-9)
        n += 1
    assert n > 500


def test_untraversable_cells_are_nan(crater):
    t = table_for(crater)
    steep = crater.slope_magnitude > SlipModel().max_slope
    assert steep.any()
    assert np.array_equal(~t.traversable_mask, steep | ~crater.mask)
    i, j = np.argwhere(steep)[0]
    cx, cy = crater.origin[0] + (j + 0.5) * crater.cell_size, crater.origin[1] + (i + 0.5) * crater.cell_size
    assert not t.traversable(cx, cy) and t.point_risk(cx, cy, 0.0, 1.0) == (math.inf, math.inf)
    assert not t.traversable(-1.0, 0.5)  # off the raster


def test_table_is_arrays_not_a_python_list(rough):
    t = table_for(rough)
    assert isinstance(t.cells, np.ndarray) and t.cells.dtype == np.float64
    assert t.cells.shape == (t.nx * t.ny, STRIDE) and not t.cells.flags.writeable


def test_a_cell_of_two_planes_is_bounded_by_the_two_planes():
    """Issue 36: a cell holding two 15 deg planes rising along +x and along +y. As one polar box
    the set is slopes [atan(tan 15 cos 45), 15] = [10.73, 15] deg at azimuths [0, 90] deg, which
    holds the 15 deg plane rising along 45 deg (not there); as two parts (one plane each) the
    bound is the larger of the two planes' risks, exactly. Travelling at 45 deg (delta 45 deg from
    either plane) at top speed: on each plane s = A cos 45 tanh(a3 omega) + a5 = 0.152829 * 0.707107
    * 0.988369 - 0.0335 = 0.106810 - 0.0335 = 0.073310 -> rho_s = 0.73310 + 0.115898; the box's worst (delta 0) is the
    ramp's straight-up 1.17551 + 0.115898 (test above)."""
    from ompl_slip.safety.step_check import kernels

    g = math.radians(15.0)
    planes = np.array([[g, g, 0.0, 0.0], [g, g, math.pi / 2, math.pi / 2]])[None, None]   # (1, 1, 2, 4)
    model, risk = SlipModel(), RiskModel()
    kw = dict(a=model.a, b=model.b, k_m=50.0 / 60.0, max_slope=model.max_slope, s_th_up=risk.s_th_up,
              s_th_low=risk.s_th_low, beta_th=risk.beta_th, bias_s=risk.slip_ratio_bias,
              bias_beta=risk.slip_angle_bias)
    args = (np.array([[g]]), np.array([[math.pi / 4]]), np.array([[True]]), (0.0, 0.0), 1.0)
    parts = build_risk_table(*args, slope_sets=planes, **kw)
    box = build_risk_table(*args, slope_sets=np.array([[[math.atan(math.tan(g) * math.cos(math.pi / 4)), g,
                                                         0.0, math.pi / 2]]]), **kw)
    assert parts.slots == 2 and parts.cells.shape == (2, STRIDE) and box.slots == 1
    results = []
    for t in (parts, box):
        m = kernels.model_for(t, bounds=(0.0, 0.0, 1.0, 1.0), wheel_radius=0.168, track=0.5, step_size=1.0,
                              max_length=1.0, slip_mode=False, nominal_speed=0.3, both=False, straight=1e-6, zero=1e-12)
        cells = memoryview(t.cells).cast("B").cast("d")
        ts, tb = kernels.speed_factors(m, 0.3 / 0.168, 0.3 / 0.168)
        c = math.cos(math.pi / 4)
        results.append(kernels.pose_risks(m, cells, 0.5, 0.5, c, c, ts, tb))
    (rs_parts, _), (rs_box, _) = results
    assert rs_parts == pytest.approx(0.73310 + 0.115898, abs=1e-5)
    assert rs_box == pytest.approx(1.17551 + 0.115898, abs=1e-5)
