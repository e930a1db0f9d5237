"""``ompl-slip fleet``: end to end in-process, its outputs, and bad specs (exit 2, one line)."""

import json

import pytest


def spec_file(tmp_path, terrains_dir, **changes):
    doc = {"terrain": str(terrains_dir / "slope15.ply"), "time_limit": 1.0, "optimize": 0.3, "seed": 1,
           "rovers": [{"name": "a", "start": [4.5, 3, 0], "mass": 30, "legs": [{"goal": [10, 3], "cargo": 30}]},
                      {"name": "b", "start": [7, 0.8, 90], "mass": 30, "legs": [{"goal": [7, 5.5], "cargo": 20}]}]}
    doc.update(changes)
    path = tmp_path / "fleet.json"
    path.write_text(json.dumps(doc))
    return path


def test_fleet_end_to_end(cli, tmp_path, terrains_dir):
    out = tmp_path / "out" / "fleet.json"
    out.parent.mkdir()
    code, stdout, err = cli(["fleet", str(spec_file(tmp_path, terrains_dir)), "-o", str(out),
                             "--plot", str(tmp_path / "out" / "fleet.png")])
    assert code == 0, err
    assert "2 rovers, 2 legs: makespan" in stdout and "check passed: 2/2 legs" in stdout
    assert "re-orderings" in stdout and "re-plannings around reserved places" in stdout
    doc = json.loads(out.read_text())
    assert doc["verification"]["passed"] and doc["delivered_kg"] == 50.0
    assert [leg["mass"] for r in doc["rovers"] for leg in r["legs"]] == [60.0, 50.0]
    assert all(leg["status"] == "Exact solution" for r in doc["rovers"] for leg in r["legs"])
    assert sorted(p.name for p in out.parent.iterdir()) == ["fleet.json", "fleet.png"]   # no temporary left


@pytest.mark.parametrize("changes, message", [
    ({"speed": 2}, "fleet spec: unknown key 'speed'; valid: terrain, resolution,"),
    ({"rovers": [{"name": "a", "start": [4.5, 3, 0], "legs": [{"goal": [30, 3]}]}]},
     "rover 'a' leg 1: goal (30, 3) is outside the terrain's bounds"),
    ({"rovers": [{"name": "a", "start": [4.5, 3, 0], "legs": [{"goal": [9, 3]}]},
                 {"name": "b", "start": [5, 3.5, 0], "legs": [{"goal": [9, 5]}]}]},
     "rover 'b' start (5, 3.5) is 0.707 m from rover 'a''s start, within the separation 1.5 m"),
    ({"rovers": [{"name": "a", "start": [4.5, 3, 0], "legs": [{"goal": [9, 3]}, {"goal": [4, 3], "cargo": -5}]}]},
     "rover 'a' leg 2 cargo must be >= 0 kg"),
])
def test_bad_specs_exit_2_naming_the_rover_and_leg(cli, usage_error, tmp_path, terrains_dir, changes, message):
    out = tmp_path / "never.json"
    code, _, err = cli(["fleet", str(spec_file(tmp_path, terrains_dir, **changes)), "-o", str(out)])
    usage_error(code, err, message)
    assert not out.exists()


def test_outputs_are_checked_before_the_work(cli, usage_error, tmp_path, terrains_dir):
    code, _, err = cli(["fleet", str(spec_file(tmp_path, terrains_dir)), "-o", str(tmp_path / "f.csv")])
    usage_error(code, err, "--output")


def test_a_leg_without_a_safe_path_is_exit_1(cli, tmp_path, terrains_dir):
    # the crater's floor behind walls up to 42 deg: the certified lower bound is infinite, so the
    # leg is refused without planning (no seeds wasted)
    spec = tmp_path / "crater.json"
    spec.write_text(json.dumps({"terrain": str(terrains_dir / "crater.ply"), "time_limit": 1.0, "optimize": 0.0,
                                "rovers": [{"name": "a", "start": [10, 1, 90], "legs": [{"goal": [10, 10],
                                                                                      "cargo": 10}]}]}))
    code, _, err = cli(["fleet", str(spec), "-o", str(tmp_path / "f.json")])
    assert code == 1 and not (tmp_path / "f.json").exists()
    assert err.strip() == ("ompl-slip: no fleet plan: rover 'a' leg 1: no safe path exists at this mass "
                           "(the certified lower bound is infinite)")
