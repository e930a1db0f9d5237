"""Issue 34, classes 1 and 2, and issue 32 item 2: `ompl-slip robustness` and its plan file.

Wrong types in the file are one line naming the file and the key; bad options are blamed on the
option; the work asked for is estimated and refused beyond ompl_slip.safety.robustness.RobustnessCaps
before any draw; the terrain, models and declared errors default to the plan file's, and a
terrain of other content is refused unless --other-terrain.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ompl_slip.errors import ParameterError
from ompl_slip.safety.robustness import RobustnessCaps, check_path, robustness


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(start=["a", "b", "c"]), "key 'start' must be 3 finite numbers"),
    (lambda d: d.update(risk=[1, 2]), "key 'risk' must be a JSON object"),
    (lambda d: d.update(rover="heavy"), "key 'rover' must be a JSON object"),
    (lambda d: d.update(durations=[str(v) for v in d["durations"]]), "the path: durations must hold real numbers"),
    (lambda d: d["rover"].update(mass=-5), "key 'rover.mass' must be a finite number > 0"),
    (lambda d: d["risk"].update(alpha=True), "key 'risk.alpha' must be a finite number"),
    (lambda d: d.update(states=d["states"] * 3), "one state more than controls"),
    (lambda d: d["controls"].__setitem__(0, [1.0]), "the path: controls"),
    (lambda d: d["uncertainty"].update(mass_kg=1e308), "key 'uncertainty.mass_kg' must be a number in [0, 1e+06]"),
    (lambda d: d["terrain"].update(sha256=5), "key 'terrain.sha256' is malformed"),
])
def test_plan_file_types_name_the_file_and_key(edit, message, corrupt_plan, cli, usage_error):
    path = corrupt_plan(edit)
    code, _, err = cli(["robustness", str(path), "--runs", "10"])
    usage_error(code, err, message)
    assert str(path) in err


@pytest.mark.parametrize("argv, message", [
    (["--runs", "0"], "--runs must be an integer >= 10, got 0"),
    (["--seed", "-1"], "--seed must be an integer in [0, 4294967294], got -1"),
    (["--correlation-length", "nan"], "--correlation-length must be a finite real number"),
    (["--mass-sigma", "1e308"], "--mass-sigma must be at most 1e+06 kg"),
    (["--speed-sigma", "1e308"], "--speed-sigma must be at most 10"),
])
def test_bad_options_are_blamed_on_the_option(argv, message, aware_plan, cli, usage_error):
    code, _, err = cli(["robustness", str(aware_plan), *argv])
    usage_error(code, err, message)
    assert "malformed" not in err and "a1" not in err


@pytest.mark.parametrize("argv, message", [
    # 100,000 runs x 1436 samples x 4 x 8 bytes = 4.4 GiB of factors alone > 2 GiB
    (["--runs", "100000"], "memory needed"),
    # L = 1e-4 m: cells of 2.5e-5 m over a box of ~ 2 x 16 m: ~1e11 cells > 1.6e7
    (["--correlation-length", "1e-4"], "cells of the slope error field's grid"),
])
def test_work_beyond_the_caps_is_refused_with_the_estimate(argv, message, aware_plan, cli, usage_error):
    code, _, err = cli(["robustness", str(aware_plan), *argv])
    usage_error(code, err, message)
    assert "exceeds the limit" in err and "RobustnessCaps" in err


def test_long_plans_are_refused_before_the_work(corrupt_plan, cli, usage_error):
    """A 1e9 s step is 4e9 samples at 0.25 s (> 2e6); 60,000 controls are more than 50,000."""
    def long_step(d):
        d["durations"][0] = 1e9

    code, _, err = cli(["robustness", str(corrupt_plan(long_step)), "--runs", "10"])
    usage_error(code, err, "samples along the path 4e+09 exceeds the limit 2e+06")

    def many(d):
        n = 60_000
        d["states"] = [d["states"][0]] * (n + 1)
        d["controls"] = [[0.0, 0.0]] * n
        d["durations"] = [0.0] * n

    code, _, err = cli(["robustness", str(corrupt_plan(many)), "--runs", "10"])
    usage_error(code, err, "the path's controls 6e+04 exceed the limit 5e+04")


def test_defaults_come_from_the_plan_file(aware_plan, cli):
    """No --scenario and no sigma: the plan's terrain (its recorded file) and its declared errors."""
    code, out, err = cli(["robustness", str(aware_plan), "--runs", "40", "--json"])
    assert code == 0, err
    doc = json.loads(out)
    assert doc["uncertainty"] == {"slope_deg": 2.0, "heading_deg": 0.0, "mass_kg": 10.0, "speed_relative": 0.0}
    # the same as naming them: same seed, same draws
    code, out2, err = cli(["robustness", str(aware_plan), "--runs", "40", "--json", "--scenario", "slope15",
                           "--slope-sigma", "2", "--mass-sigma", "10"])
    assert code == 0, err
    assert json.loads(out2)["max_cvar"] == doc["max_cvar"]
    # one option overrides one error; the others stay the file's
    code, out3, err = cli(["robustness", str(aware_plan), "--runs", "40", "--json", "--mass-sigma", "0"])
    assert code == 0, err
    assert json.loads(out3)["uncertainty"]["mass_kg"] == 0.0 and json.loads(out3)["uncertainty"]["slope_deg"] == 2.0


def test_another_terrain_is_refused_unless_asked_for(aware_plan, cli, usage_error):
    argv = ["robustness", str(aware_plan), "--runs", "10", "--scenario", "crater"]
    code, _, err = cli(argv)
    usage_error(code, err, "is not the terrain")
    assert "--other-terrain" in err and "2026-12-22" not in err     # a mesh: its raster never changed
    code, _, err = cli(argv[:-2] + ["--scenario", "slope15", "--resolution", "0.2"])   # same ground, other raster
    usage_error(code, err, "is not the terrain")
    code, out, err = cli(argv + ["--other-terrain"])
    assert code != 2 or "is not the terrain" not in err


def test_a_dem_plan_of_the_older_raster_says_why_its_hash_differs(tmp_path):
    """A DEM's raster changed on 2026-12-22: a plan file of before has another hash for the same
    DEM file; the refusal says so (a mesh's, whose raster did not change, does not)."""
    import argparse

    from ompl_slip import Terrain
    from ompl_slip.cli.robustness import _check_terrain

    dem = Terrain.from_heightmap(np.zeros((5, 5)), 0.5)
    args = argparse.Namespace(other_terrain=False, plan=tmp_path / "old.json")
    doc = {"terrain": {"source": "site.npy", "sha256": "0" * 64}}
    with pytest.raises(ParameterError, match=r"window; a plan made on a DEM before 2026-12-22 hashed the older raster"):
        _check_terrain(args, doc, dem)
    _check_terrain(args, {"terrain": {"sha256": dem.content_hash}}, dem)      # the same raster: accepted
    args.other_terrain = True
    _check_terrain(args, doc, dem)


def test_the_api_checks_the_path():
    with pytest.raises(ParameterError, match="states must be an array of numbers, got None"):
        check_path(None, [[0.0, 0.0]], [1.0])
    with pytest.raises(ParameterError, match="ragged"):
        check_path([[0, 0, 0], [1, 1]], [[0.0, 0.0]], [1.0])
    with pytest.raises(ParameterError, match="2 states, 2 controls"):
        check_path(np.zeros((2, 3)), np.zeros((2, 2)), np.ones(2))
    with pytest.raises(ParameterError, match="durations must be >= 0"):
        check_path(np.zeros((2, 3)), np.zeros((1, 2)), [-1.0])


def test_the_api_refuses_beyond_its_caps(slope15):
    from ompl_slip import Problem
    from ompl_slip.safety.uncertainty import InputUncertainty

    problem = Problem(slope15, (10.0, 3.0, 1.5708), (10.0, 17.0), uncertainty=InputUncertainty(slope=2.0))
    states, controls, durations = [[10.0, 3.0, 1.5708], [10.0, 3.5, 1.5708]], [[1.0, 1.0]], [3.0]
    with pytest.raises(ParameterError, match=r"runs 100 exceeds the limit 50"):
        robustness(problem, states, controls, durations, runs=100, caps=RobustnessCaps(max_runs=50))
    with pytest.raises(ParameterError, match=r"states must be an array of numbers"):
        robustness(problem, None, controls, durations, runs=10)


def test_content_hash_is_the_ground_not_the_file_name(slope15, tmp_path):
    import shutil

    from ompl_slip import Terrain

    copy = tmp_path / "renamed.ply"
    shutil.copy(slope15.source, copy)
    same = Terrain.load(copy, resolution=0.1)
    assert same.content_hash == slope15.content_hash and len(slope15.content_hash) == 64
    assert Terrain.load(copy, resolution=0.2).content_hash != slope15.content_hash
