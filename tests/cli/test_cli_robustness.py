"""`ompl-slip plan` with input errors and `ompl-slip robustness`, in-process through main()."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ompl_slip.cli import COMMANDS, main


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """A nominal and an aware plan of slope15 (seeded), written by `ompl-slip plan`."""
    d = tmp_path_factory.mktemp("robust")
    nominal, aware = d / "nominal.json", d / "aware.json"
    assert main(["plan", "--scenario", "slope15", "--seed", "3", "--first-solution", "-o", str(nominal)]) == 0
    assert main(["plan", "--scenario", "slope15", "--seed", "3", "--first-solution", "--slope-sigma", "2",
                 "--mass-sigma", "10", "-o", str(aware)]) == 0
    return nominal, aware


def test_registered():
    assert "robustness" in COMMANDS


def test_plan_file_records_the_declared_errors(plans):
    nominal, aware = (json.loads(p.read_text()) for p in plans)
    assert "uncertainty" not in nominal
    assert aware["uncertainty"] == {"slope_deg": 2.0, "heading_deg": 0.0, "mass_kg": 10.0, "speed_relative": 0.0}
    assert aware["verification"]["passed"]
    # the bound under the errors relaxes the moment bound (docs/lower_bound.md): above the exact one
    assert aware["duration_lower_bound_s"] > nominal["duration_lower_bound_s"]


def test_robustness_nominal_vs_aware(plans, cli, tmp_path):
    nominal, aware = plans
    out_file = tmp_path / "r.json"
    code, out, err = cli(["robustness", str(nominal), "--scenario", "slope15", "--slope-sigma", "2",
                                   "--mass-sigma", "10", "--runs", "400", "--json"])
    assert code == 0, err
    doc = json.loads(out)
    assert doc["runs"] == 400 and not doc["cvar_below_one"] and doc["exceed_runs"] > 0.5
    code, out, err = cli(["robustness", str(aware), "--scenario", "slope15", "--slope-sigma", "2",
                                   "--mass-sigma", "10", "--runs", "400", "-o", str(out_file)])
    assert code == 0, err
    assert "below 1 within Monte-Carlo error" in out
    saved = json.loads(out_file.read_text())
    assert saved["cvar_below_one"] and len(saved["cvar_s"]) == saved["n_samples"]
    assert max(max(saved["cvar_s"]), max(saved["cvar_beta"])) == pytest.approx(saved["max_cvar"])
    assert saved["unused_margin"] == pytest.approx(1.0 - saved["max_cvar"]) and saved["unused_margin"] > 0.0
    assert f"unused margin 1 - {saved['max_cvar']:.3f} = {saved['unused_margin']:.3f}" in out


def test_robustness_needs_declared_errors(plans, cli, usage_error):
    code, _, err = cli(["robustness", str(plans[0]), "--scenario", "slope15"])
    usage_error(code, err, "declare the world's input errors")


def test_robustness_bad_plan_file_and_output_over_input(plans, cli, usage_error, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    code, _, err = cli(["robustness", str(bad), "--scenario", "slope15", "--slope-sigma", "2"])
    usage_error(code, err, "not a readable plan file")
    bad.write_text(json.dumps({"format": "something-else"}))
    code, _, err = cli(["robustness", str(bad), "--scenario", "slope15", "--slope-sigma", "2"])
    usage_error(code, err, "not a plan file")
    before = plans[0].read_bytes()
    code, _, err = cli(["robustness", str(plans[0]), "--scenario", "slope15", "--slope-sigma", "2",
                                 "-o", str(plans[0])])
    assert code == 2 and "Traceback" not in err
    assert plans[0].read_bytes() == before


@pytest.mark.parametrize("argv, message", [
    (["--slope-sigma", "-1"], "--slope-sigma must be >= 0"),
    (["--heading-sigma", "nan"], "--heading-sigma must be a finite"),
    (["--slope-sigma", "1", "--dem-error", "0.1"], "give one of --slope-sigma, --dem-error"),
    (["--speed-sigma", "inf"], "--speed-sigma must be a finite"),
])
def test_plan_bad_sigmas_write_nothing(argv, message, cli, usage_error, tmp_path):
    out_file = tmp_path / "p.json"
    code, _, err = cli(["plan", "--scenario", "slope15", *argv, "-o", str(out_file)])
    usage_error(code, err, message)
    assert not out_file.exists()


def test_plan_slope_sigma_raster_of_the_wrong_shape(cli, usage_error, tmp_path):
    raster = tmp_path / "sigma.npy"
    np.save(raster, np.ones((3, 4)))
    code, _, err = cli(["plan", "--scenario", "slope15", "--slope-sigma-raster", str(raster)])
    usage_error(code, err, "shape (3, 4)")
    raster.write_bytes(b"not an array")
    code, _, err = cli(["plan", "--scenario", "slope15", "--slope-sigma-raster", str(raster)])
    usage_error(code, err, "not a readable .npy array")


def test_riskmap_with_errors_is_slower(cli, tmp_path):
    dem = tmp_path / "ramp.npy"
    c = (np.arange(20) + 0.5) * 0.5
    np.save(dem, np.tile((np.clip(c - 3.0, 0.0, 4.0) * 0.2679)[:, None], (1, 20)))
    base = ["riskmap", "--terrain", str(dem), "--cell-size", "0.5", "--json"]
    code, out, err = cli(base)
    assert code == 0, err
    exact = json.loads(out)
    code, out, err = cli(base + ["--dem-error", "0.02", "--mass-sigma", "10"])
    assert code == 0, err
    aware = json.loads(out)
    key = next(k for k in exact if "speed" in k and isinstance(exact[k], (int, float)))
    assert aware[key] <= exact[key]


def test_errors_that_leave_no_safe_path_say_so_and_write_nothing(cli, tmp_path):
    """8 deg of slope error widens the 15 deg ramp's cells beyond the 20 deg domain: the lower
    bound is infinite, so no safe path exists; one line, exit 1, no file."""
    out = tmp_path / "p.json"
    code, _, err = cli(["plan", "--scenario", "slope15", "--slope-sigma", "8", "-o", str(out)])
    assert code == 1 and "no safe path from the start to the goal exists" in err and "Traceback" not in err
    assert not out.exists()
