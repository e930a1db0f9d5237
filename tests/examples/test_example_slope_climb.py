"""Smoke test of examples/slope_climb.py: one run per case under Agg, figures and table written."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "slope_climb.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("slope_climb_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_runs_and_draws(example, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    assert not example.can_show(False)                   # under pytest (and Agg): never show
    code = example.main(["--time", "20", "--runs", "1", "--out", str(tmp_path), "--no-show", "--optimize", "1"])
    out, err = capsys.readouterr()
    assert code == 0, err
    # the table: a header and one row per case, each solved 1/1
    rows = [ln for ln in out.splitlines() if ln.startswith("| ") and "RRT (native)" in ln]
    assert len(rows) == 8 and all("| 1/1 " in ln for ln in rows), out
    assert "| case " in out and "psi ramp [deg]" in out and "flat rho_s/rho_beta" in out
    assert "Section 4.3, measured here" in out
    assert "[8/8]" in err                                # progress lines
    from matplotlib.image import imread

    # --optimize: per Fig. 12 case the planner's and the optimised durations against the bound
    opt = [ln for ln in out.splitlines() if ln.startswith("| m = ")][-4:]
    assert "optimised / bound" in out and len(opt) == 4
    for ln in opt:
        cells = [c.strip() for c in ln.strip("|").split("|")]
        planned, optimised, bound = float(cells[1]), float(cells[2]), float(cells[3])
        assert bound <= optimised <= planned                # never faster than the bound
        assert float(cells[5]) >= 1.0
    for name in ("fig11_alpha.png", "fig12_mass.png", "fig13_optimized.png"):
        png = tmp_path / name
        assert png.stat().st_size > 50_000
        img = imread(png)
        assert img.shape[0] >= 400 and img.shape[1] >= 1200
        rgb = img[..., :3]
        assert float(rgb.std()) > 0.05                   # not blank
        assert (abs(rgb[..., 0] - rgb[..., 2]) > 0.3).mean() > 1e-3   # coloured lines drawn
    with open(tmp_path / "runs.csv", newline="") as fh:
        runs = list(csv.DictReader(fh))
    assert len(runs) == 8 and {r["solved"] for r in runs} == {"True"}
    assert {float(r["alpha"]) for r in runs} == {0.5, 0.7, 0.9, 0.95}


def test_example_bad_options(example, tmp_path, capsys):
    assert example.main(["--planner", "RTT", "--out", str(tmp_path)]) == 2
    assert "invalid choice: 'RTT'" in capsys.readouterr().err
    assert example.main(["--runs", "0", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == "slope_climb: error: --runs must be an integer >= 1, got 0"
    assert example.main(["--time", "nan", "--out", str(tmp_path)]) == 2
    assert "--time must be > 0 s" in capsys.readouterr().err
    assert example.main(["--optimize", "2", "--propagator", "slip", "--out", str(tmp_path)]) == 2
    assert "--optimize needs --propagator ideal" in capsys.readouterr().err
