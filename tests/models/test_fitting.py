"""Fitting (Eqs. 9-10), the dataset CSV schema and its errors, the synthetic generator, the fit plot."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ompl_slip import (
    TABLE2_A,
    TABLE2_B,
    DatasetError,
    FitResult,
    ParameterError,
    SlipDataset,
    SlipModel,
    fit_slip_model,
    read_dataset,
    slip_angle,
    slip_ratio,
    synthetic_dataset,
    write_dataset,
)
from ompl_slip.models.dataset import DEFAULT_WHEEL_RADIUS, MIN_ROWS
from ompl_slip.tolerances import TOL

NOISE = 0.01
SEED = 20250


@pytest.fixture(scope="module")
def noisy() -> SlipDataset:
    return synthetic_dataset(SlipModel(), noise_sigma=NOISE, seed=SEED)


@pytest.fixture(scope="module")
def noisy_fit(noisy) -> FitResult:
    return fit_slip_model(noisy)


def _standard_errors(fn, params, ds, sigma):
    """sigma * sqrt(diag((J^T J)^-1)), J by central differences (independent of the fit's own)."""
    k_m = ds.mass / 60.0
    jac = np.empty((len(ds), 5))
    for i in range(5):
        h = 1e-6 * max(1.0, abs(params[i]))
        up, dn = list(params), list(params)
        up[i] += h
        dn[i] -= h
        jac[:, i] = (fn(ds.slope, ds.heading, ds.omega, k_m, up)
                     - fn(ds.slope, ds.heading, ds.omega, k_m, dn)) / (2 * h)
    return sigma * np.sqrt(np.diag(np.linalg.inv(jac.T @ jac)))


# ---- the synthetic generator ----------------------------------------------------------------


def test_synthetic_dataset_is_table1_grid():
    ds = synthetic_dataset()
    assert len(ds) == 840 == ds.n_samples            # 6 slopes x 7 headings x 4 speeds x 5 masses
    assert np.allclose(np.unique(np.degrees(ds.slope)), [-15, -10, -5, 0, 5, 10])
    assert np.allclose(np.unique(np.degrees(ds.heading)), np.arange(0, 91, 15))
    assert np.allclose(np.unique(ds.omega * DEFAULT_WHEEL_RADIUS), [0.05, 0.10, 0.15, 0.20])
    assert np.allclose(np.unique(ds.mass), [20, 40, 60, 80, 100])
    s, beta = SlipModel().slip(ds.slope, ds.heading, ds.omega, ds.mass)
    assert np.array_equal(ds.slip_ratio, s) and np.array_equal(ds.slip_angle, beta)


def test_synthetic_noise_is_seeded():
    a = synthetic_dataset(noise_sigma=NOISE, seed=1)
    b = synthetic_dataset(noise_sigma=NOISE, seed=np.random.default_rng(1))
    c = synthetic_dataset(noise_sigma=NOISE, seed=2)
    assert np.array_equal(a.slip_ratio, b.slip_ratio)
    assert not np.array_equal(a.slip_ratio, c.slip_ratio)
    resid = a.slip_ratio - synthetic_dataset().slip_ratio
    assert np.std(resid) == pytest.approx(NOISE, rel=0.1)
    with pytest.raises(ParameterError, match=r"seed must be given .* randomness is explicit"):
        synthetic_dataset(noise_sigma=NOISE)
    with pytest.raises(ParameterError, match=r"noise_sigma must be >= 0"):
        synthetic_dataset(noise_sigma=-1.0, seed=1)


# ---- fits -----------------------------------------------------------------------------------


def test_noise_free_fit_recovers_table2():
    result = fit_slip_model(synthetic_dataset())
    assert result.success, result.messages
    np.testing.assert_allclose(result.model.a, TABLE2_A, rtol=TOL.fit_noise_free_rel)
    np.testing.assert_allclose(result.model.b, TABLE2_B, rtol=TOL.fit_noise_free_rel)
    assert result.rmse_slip_ratio < 1e-6 and result.rmse_slip_angle < 1e-6
    assert result.n_samples == 840 and result.warnings == ()


def test_noisy_fit_recovers_table2_within_standard_errors(noisy, noisy_fit):
    assert noisy_fit.success, noisy_fit.messages
    for name, fn, true, fitted in (("a", slip_ratio, TABLE2_A, noisy_fit.model.a),
                                   ("b", slip_angle, TABLE2_B, noisy_fit.model.b)):
        se = _standard_errors(fn, true, noisy, NOISE)
        # a: se ~ (0.015, 0.068, 0.047, 0.024, 0.00036); b: ~ (0.016, 0.070, 0.040, 0.017, 0.00037)
        assert np.all(se < 0.1)
        err = np.abs(np.array(fitted) - np.array(true))
        assert np.all(err <= TOL.fit_recovery_se * se), (name, err / se)


def test_noisy_fit_rmse_matches_noise(noisy, noisy_fit):
    assert noisy_fit.rmse_slip_ratio == pytest.approx(NOISE, rel=TOL.fit_rmse_rel)
    assert noisy_fit.rmse_slip_angle == pytest.approx(NOISE, rel=TOL.fit_rmse_rel)
    # a least-squares optimum fits its own data at least as well as the generating parameters
    s_true, beta_true = SlipModel().slip(noisy.slope, noisy.heading, noisy.omega, noisy.mass)
    assert noisy_fit.rmse_slip_ratio <= np.sqrt(np.mean((s_true - noisy.slip_ratio) ** 2))
    assert noisy_fit.rmse_slip_angle <= np.sqrt(np.mean((beta_true - noisy.slip_angle) ** 2))


def test_fit_reports_canonical_signs_from_a_mirrored_start(noisy, noisy_fit):
    # Start from the sign-mirrored Table 2 ((-a1, -a2), (-b1, -b2)): same functions, so the fit
    # must land on the same optimum and report it with a1, b1 >= 0 and a3, b3 >= 0.
    a, b = list(TABLE2_A), list(TABLE2_B)
    a[0], a[1], b[0], b[1] = -a[0], -a[1], -b[0], -b[1]
    result = fit_slip_model(noisy, initial=(a, b))
    assert result.model.a[0] > 0 and result.model.a[2] > 0 and result.model.a[1] > 0
    assert result.model.b[0] > 0 and result.model.b[2] > 0 and result.model.b[1] < 0
    np.testing.assert_allclose(result.model.a, noisy_fit.model.a, rtol=1e-4)
    np.testing.assert_allclose(result.model.b, noisy_fit.model.b, rtol=1e-4)
    assert result.slip_ratio_fit.n_starts == noisy_fit.slip_ratio_fit.n_starts + 1


def test_fit_bounds_keep_model_valid():
    # Data up to 22 deg with max_slope 20 deg: |a2| is bounded by (pi/2) / 22 deg, not 20 deg
    ds = synthetic_dataset(SlipModel(max_slope=math.radians(22)), slopes_deg=(-22, -10, 0, 10, 22))
    result = fit_slip_model(ds)
    assert abs(result.model.a[1]) * math.radians(22) < math.pi / 2
    assert any("beyond the fitted model's domain" in w for w in result.warnings)


def test_fit_from_csv_path_equals_fit_from_dataset(tmp_path, noisy, noisy_fit):
    path = tmp_path / "data.csv"
    write_dataset(noisy, path, speed=True)
    result = fit_slip_model(path)
    assert result.source == str(path)
    np.testing.assert_allclose(result.model.a, noisy_fit.model.a, rtol=1e-6)
    np.testing.assert_allclose(result.model.b, noisy_fit.model.b, rtol=1e-6)


def test_fit_result_save_loads_back(tmp_path, noisy_fit):
    from ompl_slip.models.slip_model import read_model_file

    path = tmp_path / "fit.json"
    noisy_fit.save(path)
    model, meta = read_model_file(path)
    assert model == noisy_fit.model
    assert meta["fit"]["rmse_slip_ratio"] == noisy_fit.rmse_slip_ratio
    assert meta["fit"]["n_samples"] == 840 and meta["fit"]["success"] is True


def test_single_mass_data_warns(caplog):
    ds = synthetic_dataset(masses_kg=(60.0,))
    with caplog.at_level("WARNING", logger="ompl_slip.models.fitting"):
        result = fit_slip_model(ds)
    assert any("a single mass" in w for w in result.warnings)
    assert "a single mass" in caplog.text
    assert result.rmse_slip_ratio < 1e-6      # the fit still reproduces the data


@pytest.mark.parametrize("kwargs, message", [
    (dict(reference_mass=0.0), r"reference_mass must be > 0 kg"),
    (dict(max_slope=math.radians(95)), r"max_slope must be < pi/2"),
    (dict(initial=(1, 2)), r"a must be a sequence of 5 real numbers"),
])
def test_fit_bad_arguments(noisy, kwargs, message):
    with pytest.raises(ParameterError, match=message):
        fit_slip_model(noisy, **kwargs)


def test_fit_bad_data_type():
    with pytest.raises(ParameterError, match=r"data must be a SlipDataset or a path to a CSV file, got int"):
        fit_slip_model(42)  # type: ignore[arg-type]


# ---- CSV ------------------------------------------------------------------------------------

HEADER = "slope_deg,heading_deg,speed_mps,mass_kg,slip_ratio,slip_angle_rad"


def _rows(n: int = 12) -> list[str]:
    return [f"{-10 + 2 * i},{(15 * i) % 91},0.1,{20 + 5 * i},0.01,-0.002" for i in range(n)]


def _write(tmp_path: Path, lines: list[str], name: str = "d.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def _assert_one_line_error(path: Path, message: str, **kwargs) -> None:
    with pytest.raises(DatasetError, match=message) as info:
        read_dataset(path, **kwargs)
    text = str(info.value)
    assert text.startswith(str(path)) and "\n" not in text


def test_csv_round_trip_with_speed_and_omega(tmp_path, noisy):
    for speed in (False, True):
        path = tmp_path / f"rt{speed}.csv"
        write_dataset(noisy, path, speed=speed)
        back = read_dataset(path)
        assert len(back) == 840
        for name in ("slope", "heading", "omega", "mass", "slip_ratio", "slip_angle"):
            np.testing.assert_allclose(getattr(back, name), getattr(noisy, name), rtol=1e-13,
                                       atol=1e-15)


def test_csv_speed_converted_with_wheel_radius(tmp_path):
    path = _write(tmp_path, [HEADER] + _rows())
    assert read_dataset(path).omega[0] == pytest.approx(0.1 / 0.168)
    assert read_dataset(path, wheel_radius=0.2).omega[0] == pytest.approx(0.5)
    with pytest.raises(ParameterError, match=r"wheel_radius must be > 0 m"):
        read_dataset(path, wheel_radius=0.0)


def test_csv_extra_columns_order_and_blank_lines(tmp_path):
    lines = ["note, slip_angle_rad ,mass_kg,omega_radps,heading_deg,slip_ratio,slope_deg"]
    lines += [f"x{i},-0.002,{20 + i},1.0,{i},0.01,{i - 5}" for i in range(12)] + ["", ""]
    ds = read_dataset(_write(tmp_path, lines))
    assert len(ds) == 12
    assert ds.omega[0] == 1.0 and ds.mass[3] == 23.0
    assert ds.slope[0] == pytest.approx(math.radians(-5))


def test_csv_missing_file(tmp_path):
    _assert_one_line_error(tmp_path / "nope.csv", r"nope.csv: no such dataset file")


def test_csv_empty_file(tmp_path):
    _assert_one_line_error(_write(tmp_path, [""]), r"empty file; expected a header row")


def test_csv_missing_columns_listed(tmp_path):
    lines = ["slope_deg,heading_deg,speed_mps,slip_angle_rad"] + ["1,2,0.1,0.0"] * 12
    _assert_one_line_error(_write(tmp_path, lines), r"missing column\(s\) mass_kg, slip_ratio")


def test_csv_neither_speed_column(tmp_path):
    lines = ["slope_deg,heading_deg,mass_kg,slip_ratio,slip_angle_rad"] + ["1,2,60,0.1,0.0"] * 12
    _assert_one_line_error(_write(tmp_path, lines), r"missing column\(s\) speed_mps or omega_radps")


def test_csv_both_speed_columns(tmp_path):
    lines = [HEADER + ",omega_radps"] + [r + ",1.0" for r in _rows()]
    _assert_one_line_error(_write(tmp_path, lines), r"both speed_mps and omega_radps are present")


def test_csv_non_numeric_cell_names_row_and_column(tmp_path):
    rows = _rows()
    rows[2] = "0,30,0.1,heavy,0.01,-0.002"
    _assert_one_line_error(_write(tmp_path, [HEADER] + rows),
                           r"row 3 \(line 4\), column mass_kg: not a number: 'heavy'")


@pytest.mark.parametrize("cell", ["nan", "inf", "-Infinity"])
def test_csv_nonfinite_cell(tmp_path, cell):
    rows = _rows()
    rows[4] = f"0,30,0.1,60,{cell},-0.002"
    _assert_one_line_error(_write(tmp_path, [HEADER] + rows),
                           rf"row 5 \(line 6\), column slip_ratio: '{cell}' is not a finite number")


def test_csv_short_row(tmp_path):
    rows = _rows()
    rows[0] = "0,30,0.1,60"
    _assert_one_line_error(_write(tmp_path, [HEADER] + rows),
                           r"row 1 \(line 2\), column slip_ratio: empty cell")


def test_csv_too_few_rows(tmp_path):
    _assert_one_line_error(_write(tmp_path, [HEADER] + _rows(MIN_ROWS - 1)),
                           r"9 data row\(s\); need at least 10 to fit the 5 hyperparameters")
    assert len(read_dataset(_write(tmp_path, [HEADER] + _rows(MIN_ROWS), "ok.csv"))) == 10


@pytest.mark.parametrize("heading", ["95", "-1"])
def test_csv_heading_out_of_range(tmp_path, heading):
    rows = _rows()
    rows[6] = f"0,{heading},0.1,60,0.01,-0.002"
    _assert_one_line_error(_write(tmp_path, [HEADER] + rows),
                           rf"row 7 \(line 8\), column heading_deg: {float(heading)!r} is outside "
                           r"\[0, 90\]")


@pytest.mark.parametrize("col, value, message", [
    (3, "0", r"column mass_kg: 0.0 is not > 0"),
    (2, "-0.1", r"column speed_mps: -0.1 is negative"),
    (0, "95", r"column slope_deg: 95.0 is outside \(-90, 90\)"),
])
def test_csv_value_out_of_range(tmp_path, col, value, message):
    rows = _rows()
    cells = rows[1].split(",")
    cells[col] = value
    rows[1] = ",".join(cells)
    _assert_one_line_error(_write(tmp_path, [HEADER] + rows), r"row 2 \(line 3\), " + message)


def test_dataset_arrays_checked():
    with pytest.raises(DatasetError, match=r"dataset: mass has 2 values, slope has 3"):
        SlipDataset(slope=[0, 0, 0], heading=[0, 0, 0], omega=[1, 1, 1], mass=[60, 60],
                    slip_ratio=[0, 0, 0], slip_angle=[0, 0, 0])
    with pytest.raises(DatasetError, match=r"dataset: slip_ratio\[1\] is not finite"):
        SlipDataset(slope=[0, 0], heading=[0, 0], omega=[1, 1], mass=[60, 60],
                    slip_ratio=[0, np.nan], slip_angle=[0, 0])


# ---- fit plot -------------------------------------------------------------------------------


def test_plot_fit_draws_model_and_data(noisy, noisy_fit):
    from ompl_slip.plotting import plot_fit

    out = plot_fit(noisy_fit.model, noisy)
    assert out["mass"] == 60.0 and out["omega"] == pytest.approx(0.2 / 0.168)
    for quantity, fn in (("slip_ratio", noisy_fit.model.slip_ratio),
                         ("slip_angle", noisy_fit.model.slip_angle)):
        panel = out[quantity]
        assert len(panel["model"]) == 7 and len(panel["data"]) == 7     # one per heading
        for psi, line in zip(panel["headings_deg"], panel["model"]):
            x, y = line.get_data()
            np.testing.assert_allclose(y, fn(np.radians(x), math.radians(psi), out["omega"], 60.0))
        # the dashed data line of heading 0 holds the 6 cases at 60 kg, 0.2 m/s
        x, y = panel["data"][0].get_data()
        rows = (noisy.mass == 60.0) & np.isclose(noisy.omega, out["omega"]) & (noisy.heading == 0.0)
        assert len(x) == 6
        np.testing.assert_allclose(np.sort(x), np.sort(np.degrees(noisy.slope[rows])))
        np.testing.assert_allclose(np.sort(y), np.sort(getattr(noisy, quantity)[rows]))
