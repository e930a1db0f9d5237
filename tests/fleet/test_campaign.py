"""Campaigns over fleets (ompl_slip.fleet.campaign): the crossing fleet's geometry, and rows of a small campaign."""

import numpy as np
import pytest

from ompl_slip import Terrain
from ompl_slip.errors import ParameterError
from ompl_slip.fleet import fleet_spec_from_dict
from ompl_slip.fleet.campaign import crossing_fleet, fleet_campaign


def test_crossing_fleet_lanes():
    doc = crossing_fleet(8, size=40.0, margin=4.0)
    starts = {r["name"]: r["start"] for r in doc["rovers"]}
    # 4 lanes evenly between 4 and 36 m: 4 + 32 k / 5 = 10.4, 16.8, 23.2, 29.6
    assert [starts[f"we{k}"][1] for k in range(1, 5)] == pytest.approx([10.4, 16.8, 23.2, 29.6])
    assert starts["sn1"] == pytest.approx([10.4, 4.0, 90.0])
    we1 = doc["rovers"][0]["legs"]
    assert we1 == [{"goal": [36.0, 10.4], "cargo": 30.0}, {"goal": [4.0, 10.4], "cargo": 0}]
    xy = np.array([s[:2] for s in starts.values()])
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    assert np.min(d[~np.eye(8, dtype=bool)]) == pytest.approx(6.4)     # neighbouring lanes; (4, 10.4) to (10.4, 4): 9.05
    with pytest.raises(ParameterError, match="n must be an even number of rovers >= 2"):
        crossing_fleet(3)


def test_a_small_campaign_gives_a_row_per_fleet():
    # one rover, one leg on level ground: the row of a fleet planned and checked where it runs
    flat = Terrain.from_heightmap(np.zeros((40, 40)), 0.5)
    specs = {f"n=1 seed {s}": fleet_spec_from_dict(
        {"time_limit": 1.0, "optimize": 0.0, "seed": s,
         "rovers": [{"name": "r", "start": [3, 3, 45], "legs": [{"goal": [6, 6], "cargo": 10}]}]}, terrain=flat)
        for s in (0,)}
    rows = fleet_campaign(specs, executor="local", workers=1)
    assert [r["label"] for r in rows] == list(specs)
    for r in rows:
        assert r["solved"] and r["legs_passed"] == 1 and r["delivered_kg"] == 10.0
        assert r["makespan_over_bound"] >= 1.0
