"""`ompl-slip riskmap`, run in-process through main(): summary, files, exit codes, bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ompl_slip import RiskModel, SlipModel, Terrain
from ompl_slip.cli import COMMANDS
from ompl_slip.safety.riskmap import risk_map
from ompl_slip.motion.rover import Rover


@pytest.fixture(scope="module")
def ramp_npy(tmp_path_factory):
    """A small DEM (.npy, 0.5 m cells): flat for y < 3 m, 15 deg up to y = 7 m, then level."""
    c = (np.arange(20) + 0.5) * 0.5
    rise = np.clip(c - 3.0, 0.0, 4.0) * math.tan(math.radians(15.0))
    path = tmp_path_factory.mktemp("riskmap") / "ramp.npy"
    np.save(path, np.tile(rise[:, None], (1, 20)))
    return path


def test_registered():
    assert "riskmap" in COMMANDS


def test_summary_matches_the_library(cli, ramp_npy):
    code, out, err = cli(["riskmap", "--terrain", str(ramp_npy), "--cell-size", "0.5",
                                   "--speed", "0.1", "--json"])
    assert code == 0 and err == ""
    doc = json.loads(out)
    rm = risk_map(Terrain.load(ramp_npy, cell_size=0.5), speed=0.1)
    st = rm.summary()
    assert doc["shape"] == [19, 19] and doc["alpha"] == 0.7 and doc["mass_kg"] == 50.0
    assert doc["traversable_fraction"] == st["traversable"] == 1.0
    assert doc["top_safe_speed_mps"] == {"median": st["top_speed_median"],
                                         "min": st["top_speed_min"], "max": st["top_speed_max"]}
    assert doc["top_safe_speed_mps"]["max"] == 0.3 and doc["top_safe_speed_mps"]["min"] < 0.2
    assert doc["safe_at_speed_fraction"] == st["safe_at_speed"]


def test_text_summary_and_options(cli, ramp_npy, tmp_path):
    model = tmp_path / "model.json"
    SlipModel().save(model)
    code, out, err = cli(["riskmap", "--terrain", str(ramp_npy), "--cell-size", "0.5",
                                   "--alpha", "0.9", "--mass", "80", "--speed", "0.05",
                                   "--slip-model", str(model)])
    assert code == 0 and err == ""
    rm = risk_map(Terrain.load(ramp_npy, cell_size=0.5), Rover(mass=80.0), SlipModel(),
                  RiskModel(alpha=0.9), speed=0.05)
    st = rm.summary()
    assert "alpha 0.9, mass 80 kg, max speed 0.3 m/s" in out
    assert "traversable       : 100.0 % of the ground" in out
    assert (f"top safe speed    : median {st['top_speed_median']:.3f}, min "
            f"{st['top_speed_min']:.3f}, max {st['top_speed_max']:.3f} m/s") in out
    assert "safe at 0.05 m/s  : 100.0 % of the ground at some heading" in out


def test_writes_plot_and_arrays(cli, tmp_path):
    from ompl_slip.terrain.scenarios import SCENARIOS_DIR as TERRAINS_DIR

    png, npz = tmp_path / "map.png", tmp_path / "map.npz"
    code, out, _ = cli(["riskmap", "--terrain", str(TERRAINS_DIR / "slope15.ply"),
                                 "--resolution", "0.25", "--plot", str(png), "--output", str(npz)])
    assert code == 0
    assert f"wrote plot to {png}" in out and f"wrote arrays to {npz}" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    with np.load(npz) as data:
        top = data["top_safe_speed"]
        assert top.shape == (80, 80) and float(data["cell_size"]) == 0.25
        assert top.max() == 0.3 and 0.1 < top.min() < 0.2         # the ramp is slower
        assert data["safe_headings"].shape == (80, 80, 72)


@pytest.mark.parametrize("args, message", [
    (["--alpha", "1"], "--alpha must lie in the open interval (0, 1), got 1.0"),
    (["--alpha", "nan"], "--alpha must be a finite real number"),
    (["--speed", "-0.1"], "--speed must lie in [0, 0.3] m/s"),
    (["--speed", "0.5"], "--speed must lie in [0, 0.3] m/s"),
    (["--mass", "0"], "--mass must be > 0 kg, got 0.0"),
    (["--resolution", "-1"], "--resolution must be > 0 m"),
    (["--cell-size", "0"], "--cell-size must be > 0 m"),
])
def test_bad_numbers(cli, ramp_npy, args, message, usage_error):
    code, _, err = cli(["riskmap", "--terrain", str(ramp_npy), "--cell-size", "0.5",
                                 *args])
    usage_error(code, err, message)


def test_bad_files(cli, ramp_npy, tmp_path, usage_error):
    code, _, err = cli(["riskmap", "--terrain", str(tmp_path / "nope.ply")])
    usage_error(code, err, "nope.ply: no such file")
    code, _, err = cli(["riskmap", "--terrain", str(ramp_npy)])
    usage_error(code, err, "ramp.npy: a .npy DEM carries no cell size")
    text = tmp_path / "terrain.txt"
    text.write_text("not a mesh\n")
    code, _, err = cli(["riskmap", "--terrain", str(text)])
    usage_error(code, err, "terrain.txt: unknown mesh format '.txt'")
    code, _, err = cli(["riskmap", "--terrain", str(ramp_npy), "--slip-model",
                                 str(text)])
    usage_error(code, err, "terrain.txt: not a JSON model file")
    code, _, err = cli(["riskmap", "--terrain", str(ramp_npy), "--plot",
                                 str(tmp_path / "missing" / "map.png")])
    usage_error(code, err, "--plot")
    code, _, err = cli(["riskmap", "--terrain", str(ramp_npy), "--output",
                                 str(tmp_path / "missing" / "map.npz")])
    usage_error(code, err, "--output")


def test_missing_terrain_and_help(cli):
    code, _, err = cli(["riskmap"])
    assert code == 2 and "--terrain" in err
    code, out, _ = cli(["riskmap", "--help"])
    assert code == 0 and "--plot PNG" in out and "--speed M/S" in out


def test_surface_option(cli, ramp_npy, usage_error):
    """--surface declares a DEM's surface (issue 36): the map is the library's on that terrain;
    a bad name and a mesh are one-line usage errors naming the option or the file."""
    from ompl_slip.terrain.scenarios import SCENARIOS_DIR as TERRAINS_DIR

    code, out, err = cli(["riskmap", "--terrain", str(ramp_npy), "--cell-size", "0.5",
                                   "--surface", "sw-ne", "--speed", "0.1", "--json"])
    assert code == 0 and err == ""
    doc = json.loads(out)
    st = risk_map(Terrain.load(ramp_npy, cell_size=0.5, surface="sw-ne"), speed=0.1).summary()
    assert doc["shape"] == [19, 19]   # cells aligned to the patches: the posts' hull
    assert doc["top_safe_speed_mps"]["median"] == st["top_speed_median"]
    code, _, err = cli(["riskmap", "--terrain", str(ramp_npy), "--cell-size", "0.5", "--surface", "diag"])
    usage_error(code, err, "--surface must be one of any, bilinear, sw-ne, nw-se, got 'diag'")
    code, _, err = cli(["riskmap", "--terrain", str(TERRAINS_DIR / "slope15.ply"), "--surface", "bilinear"])
    usage_error(code, err, "applies to DEM rasters only")
