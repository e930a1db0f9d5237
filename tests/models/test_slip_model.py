"""Slip model, Eqs. 3-4: hand-computed values, properties, domain, validation, files."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from ompl_slip import (
    TABLE2_A,
    TABLE2_B,
    ModelDomainError,
    ModelFileError,
    ParameterError,
    SlipModel,
    slip_angle,
    slip_ratio,
)
from ompl_slip.errors import OutputError
from ompl_slip.models.slip_model import read_model_file
from ompl_slip.tolerances import TOL

RAD = math.radians


@pytest.fixture(scope="module")
def model() -> SlipModel:
    return SlipModel()


def test_defaults_are_table2_with_assumed_m0(model):
    assert model.a == (0.3988, 3.6476, 1.4396, 1.5659, -0.0335)
    assert model.b == (0.4255, -3.3654, 1.3634, 1.1243, -0.0065)
    assert model.reference_mass == 60.0
    assert model.max_slope == pytest.approx(RAD(20.0))
    assert TABLE2_A == model.a and TABLE2_B == model.b


# ---- hand-computed values -------------------------------------------------------------------


def test_slip_ratio_hand_value_10deg_uphill(model):
    # slope 10 deg = 0.174533 rad, heading 0, omega 1 rad/s, m = 60 kg -> k_m = 1
    # tan(3.6476 * 0.174533) = tan(0.636626) = 0.739313
    # cos(0) = 1;  tanh(1.4396 * 1) = 0.893617;  exp(-1.5659 * 1) = 0.208900
    # s = 0.3988 * 0.739313 * 1 * 0.893617 * 0.208900 - 0.0335
    #   = 0.055039 - 0.0335 = 0.021539
    expected = 0.3988 * 0.739313 * 1.0 * 0.893617 * 0.208900 - 0.0335
    assert expected == pytest.approx(0.021539, abs=1e-6)
    assert model.slip_ratio(RAD(10), 0.0, 1.0, 60.0) == pytest.approx(expected, abs=2e-6)
    assert slip_ratio(RAD(10), 0.0, 1.0, 1.0) == pytest.approx(expected, abs=2e-6)


def test_slip_ratio_hand_value_5deg_downhill(model):
    # slope -5 deg = -0.087266 rad, heading 60 deg, omega 0.5 rad/s, m = 30 kg -> k_m = 0.5
    # tan(3.6476 * -0.087266) = tan(-0.318313) = -0.329518
    # cos(60 deg) = 0.5;  tanh(1.4396 * 0.5) = tanh(0.7198) = 0.616785
    # exp(-1.5659 * 0.5) = exp(-0.78295) = 0.457056
    # s = 0.3988 * -0.329518 * 0.5 * 0.616785 * 0.457056 - 0.0335
    #   = -0.018523 - 0.0335 = -0.052023
    expected = 0.3988 * -0.329518 * 0.5 * 0.616785 * 0.457056 - 0.0335
    assert expected == pytest.approx(-0.052023, abs=1e-6)
    assert model.slip_ratio(RAD(-5), RAD(60), 0.5, 30.0) == pytest.approx(expected, abs=2e-6)


def test_slip_angle_hand_value_cross_slope(model):
    # slope 10 deg, heading 90 deg, omega 1 rad/s, m = 60 kg -> k_m = 1
    # tan(-3.3654 * 0.174533) = tan(-0.587373) = -0.665758
    # sin(90 deg) = 1;  tanh(1.3634) = 0.877179;  exp(-1.1243) = 0.324880
    # beta = 0.4255 * -0.665758 * 1 * 0.877179 * 0.324880 - 0.0065
    #      = -0.080729 - 0.0065 = -0.087229 rad
    expected = 0.4255 * -0.665758 * 1.0 * 0.877179 * 0.324880 - 0.0065
    assert expected == pytest.approx(-0.087229, abs=1e-6)
    assert model.slip_angle(RAD(10), RAD(90), 1.0, 60.0) == pytest.approx(expected, abs=2e-6)
    assert slip_angle(RAD(10), RAD(90), 1.0, 1.0) == pytest.approx(expected, abs=2e-6)


def test_slip_angle_hand_value_heavy_fast(model):
    # slope 15 deg = 0.261799 rad, heading 30 deg, omega 2 rad/s, m = 120 kg -> k_m = 2
    # tan(-3.3654 * 0.261799) = tan(-0.881060) = -1.212278
    # sin(30 deg) = 0.5;  tanh(1.3634 * 2) = tanh(2.7268) = 0.991475
    # exp(-1.1243 * 2) = exp(-2.2486) = 0.105547
    # beta = 0.4255 * -1.212278 * 0.5 * 0.991475 * 0.105547 - 0.0065
    #      = -0.026990 - 0.0065 = -0.033490 rad
    expected = 0.4255 * -1.212278 * 0.5 * 0.991475 * 0.105547 - 0.0065
    assert expected == pytest.approx(-0.033490, abs=1e-6)
    assert model.slip_angle(RAD(15), RAD(30), 2.0, 120.0) == pytest.approx(expected, abs=2e-6)


def test_slip_returns_both(model):
    s, beta = model.slip(RAD(10), RAD(40), 0.8, 55.0)
    assert s == model.slip_ratio(RAD(10), RAD(40), 0.8, 55.0)
    assert beta == model.slip_angle(RAD(10), RAD(40), 0.8, 55.0)


def test_reference_mass_scales_k_m():
    # k_m = m / m0: 30 kg with m0 = 30 kg is k_m = 1, like 60 kg with m0 = 60 kg
    a = SlipModel(reference_mass=30.0).slip_ratio(RAD(10), 0.0, 1.0, 30.0)
    b = SlipModel().slip_ratio(RAD(10), 0.0, 1.0, 60.0)
    assert a == pytest.approx(b, rel=1e-14)


# ---- properties -----------------------------------------------------------------------------


def test_flat_ground_gives_offsets_whatever_heading_speed_mass(model):
    psi, omega, mass = np.meshgrid(np.radians(np.arange(0, 91, 15)), [0.0, 0.3, 1.2, 5.0],
                                   [20.0, 60.0, 100.0, 500.0], indexing="ij")
    s, beta = model.slip(0.0, psi, omega, mass)
    assert np.all(s == TABLE2_A[4])            # tan(a2 * 0) = 0 exactly
    assert np.all(beta == TABLE2_B[4])


def test_fall_line_heading_gives_beta_offset_on_any_slope(model):
    slopes = np.radians(np.linspace(-20, 20, 41))
    beta = model.slip_angle(slopes, 0.0, 1.0, 50.0)     # sin(0) = 0
    assert np.all(beta == TABLE2_B[4])


def test_uphill_slip_ratio_monotone(model):
    base = dict(slope=RAD(10), heading=RAD(30), omega=1.0, mass=60.0)

    def s(**kw):
        return model.slip_ratio(**{**base, **kw})

    slopes = np.radians(np.linspace(0.5, 20, 40))
    assert np.all(np.diff(s(slope=slopes)) > 0), "s grows with the slope"
    assert np.all(np.diff(s(omega=np.linspace(0.05, 3, 40))) > 0), "s grows with omega"
    assert np.all(np.diff(s(mass=np.linspace(20, 120, 40))) < 0), "s falls with mass"
    assert np.all(np.diff(s(heading=np.radians(np.linspace(0, 90, 40)))) < 0), "s falls with psi"


def test_uphill_slip_angle_magnitude_grows_with_heading(model):
    # The paper: the slip-angle risk decreases as the heading angle decreases
    beta = model.slip_angle(RAD(10), np.radians(np.linspace(0, 90, 40)), 1.0, 60.0)
    assert np.all(np.diff(np.abs(beta)) > 0)


def test_scalar_and_array_paths_agree(model):
    rng = np.random.default_rng(7)
    n = 200
    g = rng.uniform(-model.max_slope, model.max_slope, n)
    psi = rng.uniform(0, math.pi / 2, n)
    w = rng.uniform(0, 2, n)
    m = rng.uniform(20, 100, n)
    s_arr, b_arr = model.slip(g, psi, w, m)
    s_sc = [model.slip_ratio(float(g[i]), float(psi[i]), float(w[i]), float(m[i])) for i in range(n)]
    b_sc = [model.slip_angle(g[i], psi[i], w[i], m[i]) for i in range(n)]   # numpy float64
    np.testing.assert_allclose(s_arr, s_sc, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(b_arr, b_sc, rtol=1e-13, atol=1e-15)
    # pure function path agrees with the model
    np.testing.assert_allclose(slip_ratio(g, psi, w, m / 60.0), s_arr, rtol=1e-13, atol=1e-15)


def test_output_types_and_broadcasting(model):
    assert type(model.slip_ratio(0.1, 0.2, 1, 60)) is float            # int inputs too
    assert type(model.slip_angle(np.float32(0.1), 0.2, 1.0, 60.0)) is float
    assert type(model.slip_ratio(np.array(0.1), 0.2, 1.0, 60.0)) is float   # 0-d array
    out = model.slip_ratio(np.zeros((3, 1)), np.zeros(4), 1.0, 60.0)
    assert isinstance(out, np.ndarray) and out.shape == (3, 4)
    one = model.slip_ratio(np.array([0.1]), 0.2, 1.0, 60.0)
    assert isinstance(one, np.ndarray) and one.shape == (1,)


def test_sign_symmetry_of_parameters():
    # a1 tan(a2 g) tanh(a3 w) is unchanged when two of a1, a2, a3 change sign
    a1, a2, a3, a4, a5 = TABLE2_A
    g = np.radians(np.linspace(-15, 15, 7))
    ref = slip_ratio(g, 0.3, 0.9, 1.2, TABLE2_A)
    np.testing.assert_allclose(slip_ratio(g, 0.3, 0.9, 1.2, (-a1, -a2, a3, a4, a5)), ref, rtol=1e-14)
    np.testing.assert_allclose(slip_ratio(g, 0.3, 0.9, 1.2, (-a1, a2, -a3, a4, a5)), ref, rtol=1e-14)


# ---- domain ---------------------------------------------------------------------------------


def test_slope_beyond_domain_raises_not_sign_flipped(model):
    # Unchecked, tan(3.6476 * 25 deg) = tan(1.5915) is -48.3: a sign-flipped, huge slip ratio
    assert slip_ratio(RAD(25), 0.0, 1.0, 1.0) < -1.0
    with pytest.raises(ModelDomainError, match=r"slope 0.436332 rad \(25 deg\) is outside the "
                                               r"model domain \|slope\| <= 0.349066 rad \(20 deg\)"):
        model.slip_ratio(RAD(25), 0.0, 1.0, 60.0)
    with pytest.raises(ModelDomainError, match=r"slope -0.436332 rad \(-25 deg\)"):
        model.slip_angle(RAD(-25), 0.0, 1.0, 60.0)
    with pytest.raises(ModelDomainError, match=r"slope: 2 of 3 values are outside .* \(largest 30 deg\)"):
        model.slip(np.radians([25.0, 10.0, 30.0]), 0.0, 1.0, 60.0)


def test_domain_boundary_is_inside(model):
    s = model.slip_ratio(model.max_slope, 0.0, 1.0, 60.0)
    assert math.isfinite(s) and s > model.slip_ratio(0.99 * model.max_slope, 0.0, 1.0, 60.0)


def test_in_domain_masks(model):
    assert model.in_domain(RAD(19.9)) is True
    assert model.in_domain(RAD(-20.1)) is False
    assert model.in_domain(np.float64(0.1)) is True
    mask = model.in_domain(np.radians([-21.0, 0.0, 15.0, 25.0, np.nan]))
    assert mask.tolist() == [False, True, True, False, False]
    g = np.radians(np.linspace(-30, 30, 61))
    ok = model.in_domain(g)
    assert np.all(np.isfinite(model.slip_ratio(g[ok], 0.0, 1.0, 60.0)))


@pytest.mark.parametrize("heading", [RAD(-1.0), RAD(91.0), 2.0])
def test_heading_outside_domain(model, heading):
    with pytest.raises(ModelDomainError, match=r"heading must lie in \[0, pi/2\] rad"):
        model.slip_ratio(0.1, heading, 1.0, 60.0)


def test_heading_slack_accepts_rounding(model):
    # pi/2 computed through arithmetic may land an ulp above pi/2
    assert math.isfinite(model.slip_angle(0.1, math.pi / 2 + 1e-15, 1.0, 60.0))
    assert TOL.heading_slack < 1e-6


def test_negative_omega_is_outside_domain(model):
    with pytest.raises(ModelDomainError, match=r"omega must be a finite wheel angular speed >= 0 "
                                               r"rad/s, got -1.0 \(for reversing, pass \|omega\|"):
        model.slip_ratio(0.1, 0.0, -1.0, 60.0)


@pytest.mark.parametrize("mass", [0.0, -5.0, math.inf])
def test_bad_mass(model, mass):
    with pytest.raises(ParameterError, match=r"mass must be finite and > 0 kg, got"):
        model.slip_angle(0.1, 0.0, 1.0, mass)


@pytest.mark.parametrize("name", ["slope", "heading", "omega", "mass"])
def test_nan_input_names_argument(model, name):
    args = dict(slope=0.1, heading=0.2, omega=1.0, mass=60.0)
    with pytest.raises(ParameterError, match=rf"^{name} is NaN; expected a real number$"):
        model.slip_ratio(**{**args, name: math.nan})
    with pytest.raises(ParameterError, match=rf"^{name} contains NaN \(1 of 2 values\)$"):
        model.slip(**{**args, name: np.array([args[name], np.nan])})


# ---- construction ---------------------------------------------------------------------------


def test_model_is_frozen(model):
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.reference_mass = 50.0  # type: ignore[misc]


@pytest.mark.parametrize("kwargs, message", [
    (dict(a=(1.0, 2.0, 3.0)), r"a must have 5 values \(a1..a5\), got 3"),
    (dict(b=(0.4, math.nan, 1.0, 1.0, 0.0)), r"b2 must be a finite real number, got nan"),
    (dict(a="abcde"), r"a1 must be a finite real number, got 'a'"),
    (dict(reference_mass=0.0), r"reference_mass must be > 0 kg, got 0.0"),
    (dict(reference_mass=math.inf), r"reference_mass must be a finite real number \(in kg\), got inf"),
    (dict(max_slope=-0.1), r"max_slope must be > 0 rad, got -0.1"),
    (dict(max_slope=2.0), r"max_slope must be < pi/2 rad"),
    (dict(max_slope=RAD(25)), r"\|a2\| \* max_slope must be < pi/2 so that tan\(a2\*slope\) stays "
                              r"finite inside the domain; .* reduce max_slope below 24.67 deg"),
    (dict(a=(0.4, 1.0, 1.0, 1.0, 0.0), max_slope=RAD(27)), r"\|b2\| \* max_slope .* below 26.74 deg"),
])
def test_bad_construction(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        SlipModel(**kwargs)


def test_sequences_become_tuples():
    m = SlipModel(a=list(TABLE2_A), b=np.array(TABLE2_B))
    assert m.a == TABLE2_A and isinstance(m.b, tuple) and m == SlipModel()
    assert hash(m) == hash(SlipModel())


# ---- files ----------------------------------------------------------------------------------


def test_save_load_round_trip(tmp_path):
    m = SlipModel(a=(0.5, 3.0, 1.0, 1.2, -0.02), b=(0.4, -3.0, 1.1, 1.0, -0.01),
                  reference_mass=45.0, max_slope=RAD(18.0))
    path = tmp_path / "m.json"
    m.save(path, metadata={"fit": {"rmse_slip_ratio": 0.01}})
    doc = json.loads(path.read_text())
    assert doc["format"] == "ompl-slip-model" and doc["version"] == 1
    assert doc["max_slope_deg"] == pytest.approx(18.0) and doc["reference_mass_kg"] == 45.0
    back = SlipModel.load(path)
    assert back.a == m.a and back.b == m.b and back.reference_mass == m.reference_mass
    assert back.max_slope == pytest.approx(m.max_slope, rel=1e-15)
    loaded, meta = read_model_file(path)
    assert meta == {"fit": {"rmse_slip_ratio": 0.01}}


_MODEL = ('{{"format": "ompl-slip-model", "version": 1, "a": [0.4, 3.6, 1.4, {a4}, 0], '
          '"b": [0.4, -3.3, 1.3, 1.1, 0], "reference_mass_kg": 60, "max_slope_deg": 20}}')


@pytest.mark.parametrize("content, message", [
    (None, r"no such model file"),
    ("{not json", r"not a JSON model file"),
    ('{"format": "other"}', r"not an ompl-slip model file"),
    ('{"format": "ompl-slip-model", "version": 7}', r"unsupported model file version 7"),
    ('{"format": "ompl-slip-model", "version": 1, "a": [1, 2, 3, 4, 5]}',
     r"model file lacks field\(s\) b, reference_mass_kg, max_slope_deg"),
    ('{"format": "ompl-slip-model", "version": 1, "a": [0.4, 3.6, 1.4, 1.5, 0], '
     '"b": [0.4, -3.3, 1.3, 1.1, 0], "reference_mass_kg": -1, "max_slope_deg": 20}',
     r"reference_mass must be > 0 kg, got -1"),
    ('{"format": "ompl-slip-model", "version": 1, "a": [0.4, 3.6, 1.4, 1.5, 0], '
     '"b": [0.4, -3.3, 1.3, 1.1, 0], "reference_mass_kg": 60, "max_slope_deg": "x"}',
     r"max_slope_deg must be a finite real number, got 'x'"),
    # issue 13.5: files that made model/riskmap/plan die with a traceback
    (_MODEL.format(a4="-1000"), r"a4 = -1000.0 makes exp\(-a4 \* m/m0\) overflow inside the model's "
                                r"mass domain \(m/m0 up to max_mass_ratio = 10; it overflows from m/m0 = 0.71\)"),
    (_MODEL.format(a4="1.5") .replace('"max_slope_deg": 20', '"max_slope_deg": true'),
     r"max_slope_deg must be a finite real number, got True"),
    (_MODEL.format(a4="1" + "0" * 5000), r"not a model file \(Exceeds the limit \(4300 digits\)"),
    ("[" * 100_000, r"not a model file \(JSON nested too deeply\)"),
    (" " * (1 << 20) + "{}", r"not a model file \(larger than 1048576 bytes"),
    (_MODEL.format(a4="1e400"), r"a4 must be a finite real number, got inf"),
])
def test_bad_model_file(tmp_path, content, message):
    path = tmp_path / "bad.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ModelFileError, match=message) as info:
        SlipModel.load(path)
    text = str(info.value)
    assert text.startswith(str(path)) and "\n" not in text


def test_save_to_missing_directory(tmp_path):
    with pytest.raises(OutputError, match=r"cannot write model file"):
        SlipModel().save(tmp_path / "no" / "such" / "m.json")


# ---- overflow and the mass domain (issue 13.5) ------------------------------------------------


@pytest.mark.parametrize("kwargs, message", [
    # exp(-a4 * k_m) <= exp(709.78): a4 = -71 at k_max = 10 overflows (710 > 709.78), -70 does not
    (dict(a=(0.4, 3.6, 1.4, -71.0, 0.0)), r"^a4 = -71.0 makes exp\(-a4 \* m/m0\) overflow"),
    (dict(b=(1e308, -3.3, 1.3, -0.1, 0.0)), r"^b1 = 1e\+308 makes the b-term overflow"),
    # 1e308 * tan(1.0 * 20 deg) = 3.6e307, + 1.79e308 > 1.797e308 = the largest float
    (dict(a=(1e308, 1.0, 1.0, 0.0, 1.79e308)), r"^a5 = 1.79e\+308 makes the a-model overflow"),
    (dict(max_mass_ratio=0.0), r"^max_mass_ratio must be > 0"),
])
def test_models_that_overflow_in_their_domain_are_refused(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        SlipModel(**kwargs)


def test_the_largest_model_that_does_not_overflow_evaluates_finitely():
    m = SlipModel(a=(0.4, 3.6, 1.4, -70.0, 0.0))
    top = m.max_mass_ratio * m.reference_mass                  # 10 x 60 kg = 600 kg
    assert math.isfinite(m.slip_ratio(m.max_slope, 0.0, 10.0, top))          # exp(700) ~ 1e304


def test_mass_beyond_the_domain_is_a_domain_error_not_an_overflow():
    m = SlipModel(a=(0.4, 3.6, 1.4, -1.0, 0.0), max_mass_ratio=2.0)         # up to 120 kg
    assert m.check_mass(120.0) == 120.0
    for value in (121.0, np.array([50.0, 121.0])):
        with pytest.raises(ModelDomainError, match=r"mass 121 kg is outside the slip model's domain: "
                                                   r"at most max_mass_ratio x reference_mass = 2 x 60 = 120 kg"):
            m.slip(0.1, 0.0, 1.0, value)


def test_max_mass_ratio_round_trips_through_the_file(tmp_path):
    path = tmp_path / "m.json"
    SlipModel(max_mass_ratio=3.0).save(path)
    assert json.loads(path.read_text())["max_mass_ratio"] == 3.0
    assert SlipModel.load(path).max_mass_ratio == 3.0
