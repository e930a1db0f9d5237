"""`ompl-slip model` and `ompl-slip fit`, run in-process through main()."""

from __future__ import annotations

import json
import math

import pytest

from ompl_slip import RiskModel, SlipModel, synthetic_dataset, write_dataset
from ompl_slip.cli import COMMANDS, build_parser


@pytest.fixture(scope="module")
def data_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "data.csv"
    write_dataset(synthetic_dataset(noise_sigma=0.01, seed=4), path, speed=True)
    return path


# ---- model ----------------------------------------------------------------------------------


def test_model_prints_slip_and_risks(cli):
    code, out, err = cli(["model", "--slope", "10", "--heading", "30", "--speed", "0.2",
                                   "--mass", "60"])
    assert code == 0 and err == ""
    s, beta = SlipModel().slip(math.radians(10), math.radians(30), 0.2 / 0.168, 60.0)
    rho_s, rho_b = RiskModel().risks(s, beta)
    assert f"slip ratio s      = {s:.6g}" in out
    assert f"slip angle beta   = {beta:.6g} rad" in out
    assert f"rho(R_s)          = {rho_s:.6g}" in out
    assert f"rho(R_beta)       = {rho_b:.6g}" in out
    assert "traversable       = yes" in out


def test_model_json_and_omega(cli):
    # --omega 1 is --speed 0.168 with the default wheel radius 0.168 m
    code, out, _ = cli(["model", "--slope", "15", "--heading", "60", "--omega", "1",
                                 "--mass", "40", "--alpha", "0.95", "--json"])
    assert code == 0
    doc = json.loads(out)
    s, beta = SlipModel().slip(math.radians(15), math.radians(60), 1.0, 40.0)
    risk = RiskModel(alpha=0.95)
    assert doc["slip_ratio"] == pytest.approx(s, rel=1e-15)
    assert doc["slip_angle_rad"] == pytest.approx(beta, rel=1e-15)
    assert doc["rho_slip_ratio"] == pytest.approx(risk.slip_ratio_risk(s), rel=1e-15)
    assert doc["rho_slip_angle"] == pytest.approx(risk.slip_angle_risk(beta), rel=1e-15)
    assert doc["traversable"] is risk.traversable(s, beta) and doc["alpha"] == 0.95
    code, out2, _ = cli(["model", "--slope", "15", "--heading", "60", "--speed", "0.168",
                                  "--mass", "40", "--alpha", "0.95", "--json"])
    assert json.loads(out2)["slip_ratio"] == pytest.approx(s, rel=1e-12)


def test_model_not_traversable(cli):
    code, out, _ = cli(["model", "--slope", "20", "--heading", "0", "--speed", "0.2",
                                 "--mass", "60"])
    assert code == 0 and "traversable       = no" in out


@pytest.mark.parametrize("args, message", [
    # the options are named as typed (issue 13.8: not the model's slope/omega/mass)
    (["--slope", "25", "--heading", "0", "--speed", "0.2", "--mass", "60"],
     "--slope 25 deg is outside the model's domain |slope| <= 20 deg"),
    (["--slope", "5", "--heading", "100", "--speed", "0.2", "--mass", "60"],
     "--heading must lie in [0, 90] deg (relative to the fall line), got 100"),
    (["--slope", "5", "--heading", "0", "--speed", "0.2", "--mass", "-1"],
     "--mass must be > 0 kg, got -1.0"),
    (["--slope", "5", "--heading", "0", "--speed", "0.2", "--mass", "601"],
     "--mass 601 kg is outside the slip model's domain: at most max_mass_ratio x reference_mass"),
    (["--slope", "5", "--heading", "0", "--speed", "-0.2", "--mass", "60"], "--speed must be >= 0 m/s"),
    (["--slope", "5", "--heading", "0", "--omega", "inf", "--mass", "60"],
     "--omega must be a finite real number (in rad/s), got inf"),
    (["--slope", "nan", "--heading", "0", "--speed", "0.2", "--mass", "60"],
     "--slope must be a finite real number (in deg), got nan"),
    (["--slope", "5", "--heading", "0", "--speed", "0.2", "--mass", "60", "--alpha", "1"],
     "alpha must lie in the open interval (0, 1)"),
    (["--slope", "5", "--heading", "0", "--speed", "0.2", "--mass", "60", "--wheel-radius", "0"],
     "--wheel-radius must be > 0 m"),
])
def test_model_bad_input_exits_2(cli, args, message, usage_error):
    code, out, err = cli(["model"] + args)
    usage_error(code, err, message)
    assert out == ""


def test_model_usage_errors_exit_2(cli):
    code, _, err = cli(["model", "--slope", "5", "--heading", "0", "--speed", "0.2",
                                 "--omega", "1", "--mass", "60"])
    assert code == 2 and "not allowed with argument" in err
    code, _, err = cli(["model", "--slope", "5", "--heading", "0", "--mass", "60"])
    assert code == 2 and "one of the arguments --speed --omega is required" in err
    code, _, err = cli(["model", "--slope", "x"])
    assert code == 2 and "invalid float value" in err


def test_model_with_missing_model_file(cli, tmp_path, usage_error):
    code, _, err = cli(["model", "--slope", "5", "--heading", "0", "--speed", "0.2",
                                 "--mass", "60", "--slip-model", str(tmp_path / "none.json")])
    usage_error(code, err, "none.json: no such model file")


# ---- fit ------------------------------------------------------------------------------------


def test_fit_writes_model_and_plot(cli, tmp_path, data_csv):
    model_path, plot_path = tmp_path / "m.json", tmp_path / "fit.png"
    code, out, err = cli(["fit", str(data_csv), "--output", str(model_path),
                                   "--plot", str(plot_path)])
    assert code == 0, err
    fitted = SlipModel.load(model_path)
    assert "a = " + "  ".join(f"{v:.6g}" for v in fitted.a) in out
    assert "b = " + "  ".join(f"{v:.6g}" for v in fitted.b) in out
    assert f"fitted 840 cases from {data_csv}" in out and "RMSE slip ratio = 0.0" in out
    assert f"wrote model to {model_path}" in out and f"wrote plot to {plot_path}" in out
    assert fitted.a[1] == pytest.approx(3.6476, abs=0.35) and fitted.b[1] == pytest.approx(-3.3654, abs=0.35)
    assert plot_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and plot_path.stat().st_size > 10_000
    meta = json.loads(model_path.read_text())["metadata"]["fit"]
    assert meta["dataset"] == str(data_csv) and meta["n_samples"] == 840

    # the written model drives `ompl-slip model`
    code, out, _ = cli(["model", "--slope", "10", "--heading", "30", "--speed", "0.2",
                                 "--mass", "60", "--slip-model", str(model_path), "--json"])
    assert code == 0
    s = fitted.slip_ratio(math.radians(10), math.radians(30), 0.2 / 0.168, 60.0)
    assert json.loads(out)["slip_ratio"] == pytest.approx(s, rel=1e-15)


def test_fit_default_output_and_json(cli, tmp_path, data_csv):
    local = tmp_path / "set.csv"
    local.write_bytes(data_csv.read_bytes())
    code, out, _ = cli(["fit", str(local), "--json", "--max-slope", "18",
                                 "--reference-mass", "50"])
    assert code == 0
    doc = json.loads(out)
    assert doc["output"] == str(tmp_path / "set.model.json")
    m = SlipModel.load(tmp_path / "set.model.json")
    assert m.reference_mass == 50.0 and math.degrees(m.max_slope) == pytest.approx(18.0)
    assert doc["a"] == list(m.a) and doc["success"] is True
    assert doc["rmse_slip_ratio"] == pytest.approx(0.01, rel=0.1)


def test_fit_bad_dataset_exits_2(cli, tmp_path, usage_error):
    bad = tmp_path / "bad.csv"
    bad.write_text("slope_deg,heading_deg,speed_mps,mass_kg,slip_ratio\n1,2,0.1,60,0.0\n")
    code, out, err = cli(["fit", str(bad)])
    usage_error(code, err, f"{bad}: missing column(s) slip_angle_rad")
    code, _, err = cli(["fit", str(tmp_path / "none.csv")])
    usage_error(code, err, "none.csv: no such dataset file")
    assert not (tmp_path / "bad.model.json").exists()


def test_fit_unwritable_output_exits_2(cli, tmp_path, data_csv, usage_error):
    code, _, err = cli(["fit", str(data_csv), "--output",
                                 str(tmp_path / "no" / "dir" / "m.json")])
    usage_error(code, err, "m.json: no such directory")


# ---- parser ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_help_of_each_subcommand(cli, name):
    code, out, _ = cli([name, "--help"])
    assert code == 0 and out.startswith(f"usage: ompl-slip {name}")


def test_registry_is_the_parser_choices(cli):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert list(sub.choices) == list(COMMANDS)
    code, _, err = cli(["nope"])
    assert code == 2 and "invalid choice: 'nope'" in err
    code, _, _ = cli([])
    assert code == 2


def test_fit_not_converged_exits_1(cli, tmp_path, data_csv, monkeypatch):
    import dataclasses

    import ompl_slip.models.fitting as fitting

    real = fitting.fit_slip_model

    def not_converged(*args, **kwargs):
        result = real(*args, **kwargs)
        bad = dataclasses.replace(result.slip_angle_fit, success=False,
                                  message="Iteration limit reached")
        return dataclasses.replace(result, slip_angle_fit=bad)

    monkeypatch.setattr(fitting, "fit_slip_model", not_converged)
    model = tmp_path / "m.json"
    model.write_text("the user's good model\n")
    code, out, err = cli(["fit", str(data_csv), "--output", str(model)])
    assert code == 1
    assert "ompl-slip: warning: the fit did not converge (" in err and "Iteration limit" in err
    assert f"{model} was not written" in err
    assert model.read_text() == "the user's good model\n"    # issue 13.2: untouched
    assert "wrote model" not in out


def test_each_command_is_described_by_its_module_docstring():
    """Command.of: the docstring's first line is the one-line help, its next paragraph the
    description of NAME --help (one text, not two that drift apart)."""
    import importlib

    for name, cmd in COMMANDS.items():
        doc = importlib.import_module(f"ompl_slip.cli.{name}").__doc__
        assert doc.startswith(f"``ompl-slip {name}``: {cmd.help}.")
        assert len(cmd.description) > 80 and cmd.description.split()[0] in doc.split("\n\n")[1]


def test_a_reader_that_goes_away_is_exit_141_without_a_traceback():
    """``ompl-slip model ... | head -c0``: stdout is a pipe whose reader has closed; the command
    stops quietly with 141 (128 + SIGPIPE, what a shell tool reports), nothing on stderr."""
    import os
    import subprocess
    import sys

    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run([sys.executable, "-m", "ompl_slip.cli", "model", "--slope", "10", "--heading", "0",
                            "--speed", "0.1", "--mass", "50"], stdout=w, stderr=subprocess.PIPE, text=True,
                           timeout=120)
    finally:
        os.close(w)
    assert p.returncode == 141 and p.stderr == ""
