"""ompl_slip.campaign.spec_file: campaign files and parsed specs, every error naming its file and entry."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ompl_slip import ParameterError, Problem, Terrain, UnknownNameError
from ompl_slip.campaign.spec_file import campaign_from_dict, load_campaign
from ompl_slip.errors import OmplSlipError
from ompl_slip.safety.uncertainty import InputUncertainty


def _problems(campaign):
    flat = Terrain.from_heightmap(np.zeros((8, 8)), 1.0)
    return {s.name: Problem(flat, (1.0, 1.0, 0.0), (6.0, 6.0), 0.5) for s in campaign.sites}


def test_json_and_yaml_files_and_relative_terrain_paths(tmp_path):
    doc = {"terrains": [{"file": "dem.npy", "cell_size": 0.5, "start": [1, 2, 90], "goal": [5, 6]}],
           "planners": ["RRT", "KPIECE1"], "seeds": [3, 1]}
    (tmp_path / "c.json").write_text(json.dumps(doc))
    yaml = pytest.importorskip("yaml")
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(doc))
    for name in ("c.json", "c.yaml"):
        c = load_campaign(tmp_path / name)
        (site,) = c.sites
        assert site.name == "dem" and site.file == str(tmp_path / "dem.npy")
        assert site.start == (1.0, 2.0, 90.0) and c.seeds == (3, 1) and c.planners == ("RRT", "KPIECE1")
    np.save(tmp_path / "dem.npy", np.zeros((14, 14)))     # 7 m x 7 m at 0.5 m: the goal is on it
    problem = site.load()
    assert problem.terrain.cell_size == 0.5 and problem.start == (1.0, 2.0, math.pi / 2)
    assert problem.goal == (5.0, 6.0)
    assert problem.goal_tolerance == 0.5              # DEFAULT_GOAL_TOLERANCE without a scenario


@pytest.mark.parametrize("doc, error, match", [
    ({"scenarios": ["slope15"], "mass": [1]}, ParameterError, "unknown key 'mass'; valid: name, scenarios"),
    ({"masses": [50]}, ParameterError, "needs at least one site"),
    ({"scenarios": ["slope15"], "alphas": [1.0]}, ParameterError, "alpha must lie in the open interval"),
    ({"scenarios": ["slope15"], "masses": [50, 50]}, ParameterError, "masses has 50.0 twice"),
    ({"scenarios": ["slope15"], "masses": [-1]}, ParameterError, "masses must be > 0 kg"),
    ({"scenarios": ["slope15"], "planners": ["RTT"]}, UnknownNameError, "unknown planner 'RTT'; valid: RRT"),
    ({"scenarios": ["slope15"], "seeds": 0}, ParameterError, "seeds must be an integer >= 1"),
    ({"scenarios": ["slope15"], "seeds": [1, -2]}, ParameterError, r"seeds must be an integer in \[0, 4294967294\], got -2"),
    ({"scenarios": ["slope15"], "time_limit": "5"}, ParameterError, "time_limit must be a finite real"),
    ({"terrains": [{"file": "x.ply", "goal": [1, 2]}]}, ParameterError, "needs a 'start'"),
    ({"terrains": [{"file": "x.ply", "start": [1, 2], "goal": [1, 2]}]}, ParameterError,
     r"terrains\[0\] start: expected 3 finite numbers"),
    ({"scenarios": ["slope15", "slope15"]}, ParameterError, "two sites are named 'slope15'"),
])
def test_bad_specs_are_named(doc, error, match):
    with pytest.raises(error, match=match):
        campaign_from_dict(doc, where="c.json")


@pytest.mark.parametrize("name, text, match", [
    ("bad.json", "{", r"bad\.json: malformed JSON"),
    ("missing.json", None, r"missing\.json: cannot read"),
    ("c.txt", "{}", r"unknown campaign file type '\.txt'"),
])
def test_bad_files(tmp_path, name, text, match):
    if text is not None:
        (tmp_path / name).write_text(text)
    with pytest.raises(ParameterError, match=match):
        load_campaign(tmp_path / name)


def test_a_yaml_alias_bomb_is_a_short_message(tmp_path):
    """Issue 19.4: masses holding 10**7 aliased numbers; the message names the container, it does
    not expand it (82 s and 11 GB before)."""
    pytest.importorskip("yaml")
    from ompl_slip.campaign.spec_file import load_campaign

    lines = ["scenarios: [slope15]", "masses:", "  - &a [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]"]
    for prev, name in zip("abcdef", "bcdefg"):
        lines.append(f"  - &{name} [{', '.join(['*' + prev] * 10)}]")
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ParameterError, match=r"masses must be a finite real number, got \[1, 2, 3") as info:
        load_campaign(path)
    assert len(str(info.value)) < 300
    from ompl_slip.campaign.spec import _short

    nest = [[1, 2]] * 10
    for _ in range(6):
        nest = [nest] * 10          # 10**7 leaves, shared: repr() of it would not end in minutes
    assert _short(nest) == "a list of 10 items" and _short([1, 2.5, "a"]) == "[1, 2.5, 'a']"


def test_listed_cases_from_a_file_take_the_campaigns_defaults():
    """Two sites x two listed cases = 4 cases; a case without a time limit takes the campaign's
    (4 s), one without a label gets one made of its parameters, labels get the site's name."""
    c = campaign_from_dict({"scenarios": ["slope15", "crater"], "time_limit": 4, "seeds": 2,
                            "cases": [{"label": "light", "mass": 20},
                                      {"mass": 80, "alpha": 0.9, "planner": "KPIECE1", "time_limit": 9}]})
    assert c.n_cases == 4 and c.masses == (20.0, 80.0) and c.planners == ("RRT", "KPIECE1")
    runs = c.runs(_problems(c))
    assert len(runs) == 8 and [r.case_index for r in runs[:4]] == [0, 1, 2, 3]
    assert [r.case for r in runs[:4]] == ["slope15 light", "slope15 m=80 a=0.9 KPIECE1 ideal t=9",
                                          "crater light", "crater m=80 a=0.9 KPIECE1 ideal t=9"]
    light, heavy = runs[0], runs[1]
    assert (light.rover.mass, light.risk.alpha, light.planner, light.time_limit) == (20.0, 0.7, "RRT", 4.0)
    assert (heavy.rover.mass, heavy.risk.alpha, heavy.planner, heavy.time_limit) == (80.0, 0.9, "KPIECE1", 9.0)
    assert heavy.timeout == 9.0 + 60.0               # its own limit + the default margin
    assert len({r.run_id for r in runs}) == 8


@pytest.mark.parametrize("doc, match", [
    ({"cases": [{"mas": 20}]}, r"cases\[0\]: unknown key 'mas'; valid: label, mass, alpha"),
    ({"cases": [{"mass": "20"}]}, r"cases\[0\] mass must be a finite real number"),
    ({"cases": [{"alpha": 1.5}]}, r"cases\[0\]: alpha must lie in the open interval"),
    ({"cases": [{"planner": "RTT"}]}, "unknown planner 'RTT'"),
    ({"cases": []}, "cases: expected a non-empty list"),
    ({"cases": [{"mass": 20}], "masses": [20, 40]}, "give the cases or the grid"),
    ({"cases": [{"label": "a", "mass": 20}, {"label": "a", "mass": 40}]}, "two cases are labelled 'a'"),
    ({"cases": [{"label": "a"}, {"label": "b"}]}, "cases 'a' and 'b' have the same parameters"),
])
def test_bad_listed_cases_are_named(doc, match):
    with pytest.raises(OmplSlipError, match=match):
        campaign_from_dict({"scenarios": ["slope15"], **doc}, where="c.json")


def test_input_errors_in_a_campaign_file():
    c = campaign_from_dict({"scenarios": ["slope15"], "uncertainty": {"slope_deg": 2, "mass_kg": 10},
                            "cases": [{"label": "campaign's"}, {"mass": 80, "uncertainty": {"heading_deg": 5}}]})
    assert c.uncertainty == InputUncertainty(slope=2.0, mass=10.0)
    assert c.cases[0].uncertainty is None and c.cases[1].uncertainty == InputUncertainty(heading=5.0)
    assert c.cases[1].label == "m=80 a=0.7 RRT ideal u=0,5,0,0"
    for doc, match in (({"uncertainty": {"slope": 2}}, r"uncertainty: unknown key 'slope'; valid: slope_deg"),
                       ({"uncertainty": {"mass_kg": -1}}, r"uncertainty: mass sigma \(kg\) must be"),
                       ({"uncertainty": 2}, "uncertainty: expected an object of sigmas")):
        with pytest.raises(ParameterError, match=match):
            campaign_from_dict({"scenarios": ["slope15"], **doc}, where="c.json")


@pytest.mark.parametrize("doc, match", [
    ([1, 2], r"c.json: expected an object of campaign keys, got \[1, 2\]"),
    ({"terrains": [{"file": "x.npy", "start": [1, 2, 0], "goal": [3, 4], "cellsize": 1}]},
     r"terrains\[0\]: unknown key 'cellsize'; valid: name, scenario, file"),
    ({"scenarios": ["slope15"], "cases": [3]}, r"cases\[0\]: expected an object of case keys, got 3"),
])
def test_every_object_of_a_campaign_file_names_its_keys(doc, match):
    with pytest.raises(ParameterError, match=match):
        campaign_from_dict(doc, where="c.json")
