"""Fleet specs (ompl_slip.fleet.spec): defaults, files, and one-line errors naming the rover and leg."""

import json
import math

import numpy as np
import pytest

from ompl_slip import Terrain
from ompl_slip.errors import ModelDomainError, ParameterError, PlanningError, UnknownNameError
from ompl_slip.fleet import fleet_spec_from_dict, load_fleet_spec
from ompl_slip.fleet.spec import DEFAULTS, LEG_KEYS, ROVER_KEYS, SPEC_KEYS


@pytest.fixture(scope="module")
def flat():
    return Terrain.from_heightmap(np.zeros((40, 40)), 0.5)      # level ground, [0, 20) x [0, 20)


def two_rovers(**top):
    return {"rovers": [
        {"name": "a", "start": [2, 10, 0], "mass": 30,
         "legs": [{"goal": [18, 10], "cargo": 30}, {"goal": [2, 10], "cargo": 0}]},
        {"name": "b", "start": [10, 2, 90], "legs": [{"goal": [10, 18]}]}], **top}


def test_defaults_and_masses(flat):
    spec = fleet_spec_from_dict(two_rovers(), terrain=flat)
    assert spec.separation == DEFAULTS["separation"] == 1.5 and spec.risk_model.alpha == 0.7
    a, b = spec.rovers
    assert a.start == (2.0, 10.0, 0.0) and b.start[2] == pytest.approx(math.pi / 2)   # yaw in degrees
    assert a.leg_mass(0) == 60.0 and a.leg_mass(1) == 30.0                       # 30 kg + 30 kg cargo
    assert b.mass == DEFAULTS["mass"] == 50.0 and b.leg_mass(0) == 50.0
    assert spec.delivered_kg == 30.0
    assert spec.problem(a, 0, a.start).rover.mass == 60.0
    assert spec.leg_seed(1, 0) == 1000


@pytest.mark.parametrize("doc, cls, message", [
    (dict(two_rovers(), speed=1), ParameterError, f"fleet spec: unknown key 'speed'; valid: {', '.join(SPEC_KEYS)}"),
    ({"rovers": [{"name": "a", "start": [2, 10, 0], "legs": [{"goal": [5, 5]}], "cargo": 3}]}, ParameterError,
     f"rover 'a': unknown key 'cargo'; valid: {', '.join(ROVER_KEYS)}"),
    ({"rovers": [{"name": "a", "start": [2, 10, 0], "legs": [{"goal": [5, 5]}, {"goal": [6, 6], "mass": 3}]}]},
     ParameterError, f"rover 'a' leg 2: unknown key 'mass'; valid: {', '.join(LEG_KEYS)}"),
    ({"rovers": [{"name": "a", "start": [2, 10, 0], "legs": [{"goal": [5, 5]}, {"goal": [25, 6]}]}]},
     PlanningError, "rover 'a' leg 2: goal (25, 6) is outside the terrain's bounds"),
    ({"rovers": [{"name": "a", "start": [2, 10, 0], "legs": [{"goal": [5, 5], "cargo": -1}]}]},
     ParameterError, "rover 'a' leg 1 cargo must be >= 0 kg"),
    ({"rovers": [{"name": "a", "start": [2, 10, 0], "legs": [{"goal": [5, 5]}]},
                 {"name": "b", "start": [3, 10.5, 0], "legs": [{"goal": [5, 9]}]}]},
     PlanningError, "rover 'b' start (3, 10.5) is 1.12 m from rover 'a''s start, within the separation 1.5 m"),
    ({"rovers": [{"name": "a", "start": [2, 10, 0], "legs": [{"goal": [5, 5]}]},
                 {"name": "a", "start": [9, 10, 0], "legs": [{"goal": [5, 9]}]}]},
     ParameterError, "rover 'a': the name is used twice"),
    ({"rovers": [{"name": "a", "start": [2, 10], "legs": [{"goal": [5, 5]}]}]},
     ParameterError, "rover 'a' start: expected [x m, y m, yaw deg]"),
    ({"rovers": [{"name": "a", "start": [2, 10, 0], "legs": []}]}, ParameterError, "rover 'a': legs: a rover needs"),
    ({"rovers": [{"name": "a", "start": [2, 10, 0], "mass": 700, "legs": [{"goal": [5, 5]}]}]},
     ModelDomainError, "rover 'a' leg 1: rover mass 700 kg is outside the slip model's domain"),
    (dict(two_rovers(), planner="RRTX"), UnknownNameError, "unknown planner 'RRTX'; valid: RRT"),
    (dict(two_rovers(), separation=0), ParameterError, "separation must be > 0 m"),
])
def test_bad_specs_name_the_rover_and_leg(flat, doc, cls, message):
    with pytest.raises(cls) as info:
        fleet_spec_from_dict(doc, terrain=flat)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_files_json_and_yaml(tmp_path, terrains_dir):
    doc = {"terrain": str(terrains_dir / "slope15.ply"), **two_rovers()}
    (tmp_path / "f.json").write_text(json.dumps(doc))
    spec = load_fleet_spec(tmp_path / "f.json")
    assert [r.name for r in spec.rovers] == ["a", "b"] and spec.terrain.shape == (200, 200)
    pytest.importorskip("yaml")
    (tmp_path / "f.yaml").write_text("terrain: slope15.ply\nseparation: 2\nrovers:\n"
                                     "  - {name: a, start: [2, 3, 0], legs: [{goal: [12, 3], cargo: 30}]}\n")
    (tmp_path / "slope15.ply").symlink_to(terrains_dir / "slope15.ply")     # relative to the spec's folder
    assert load_fleet_spec(tmp_path / "f.yaml").separation == 2.0


def test_file_errors_name_the_file(tmp_path):
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ParameterError, match=r"bad\.json: malformed JSON"):
        load_fleet_spec(tmp_path / "bad.json")
    with pytest.raises(ParameterError, match=r"f\.txt: unknown fleet spec type '\.txt'"):
        load_fleet_spec(tmp_path / "f.txt")
    (tmp_path / "nt.json").write_text(json.dumps(two_rovers()))
    with pytest.raises(ParameterError, match=r"nt\.json: fleet spec: missing key 'terrain'"):
        load_fleet_spec(tmp_path / "nt.json")
