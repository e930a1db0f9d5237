"""Prioritised planning of a fleet (ompl_slip.fleet.prioritized) and its independent check
(ompl_slip.fleet.verify): a hand-built crossing on level ground (no planner: the schedule's
numbers are worked by hand), then two rovers planned for real on the shipped slope15."""

import math

import numpy as np
import pytest

from ompl_slip import Rover, Terrain
from ompl_slip.errors import PlanningError
from ompl_slip.fleet import coordinate, fleet_spec_from_dict, plan_fleet, verify_fleet
from ompl_slip.fleet.prioritized import AloneLeg, standing_risk

W = Rover().max_speed / Rover().wheel_radius


def straight_leg(x0, y0, yaw, length, mass):
    d = length / 0.3
    states = np.array([(x0, y0, yaw), (x0 + length * math.cos(yaw), y0 + length * math.sin(yaw), yaw)])
    return AloneLeg(mass, 0.0, states, np.array([[W, W]]), np.array([d]), d, 0, "hand", 0.0)


@pytest.fixture(scope="module")
def crossing():
    """A (1, 5) -> (9, 5) and B (5, 1) -> (5, 9) at 0.3 m/s on level ground: both at (5, 5) at 13.33 s."""
    terrain = Terrain.from_heightmap(np.zeros((40, 40)), 0.5)
    doc = {"rovers": [{"name": "A", "start": [1, 5, 0], "legs": [{"goal": [9, 5]}]},
                      {"name": "B", "start": [5, 1, 90], "legs": [{"goal": [5, 9]}]}]}
    spec = fleet_spec_from_dict(doc, terrain=terrain)
    alone = [[straight_leg(1, 5, 0.0, 8.0, 50.0)], [straight_leg(5, 1, math.pi / 2, 8.0, 50.0)]]
    return spec, alone


def test_the_second_rover_waits_at_its_start(crossing):
    spec, alone = crossing
    fleet = coordinate(spec, alone, order=["A", "B"])
    a, b = fleet.rovers
    # the worked crossing of tests/fleet/test_reservations.py: B sets off 7.3 s late
    assert a.legs[0].t0 == 0.0 and b.legs[0].t0 == pytest.approx(7.3)
    assert b.waiting_s == pytest.approx(7.3) and a.waiting_s == 0.0
    assert fleet.makespan == pytest.approx(7.3 + 8 / 0.3)
    s = fleet.summary()
    assert s["makespan_over_alone"] == pytest.approx((7.3 + 8 / 0.3) / (8 / 0.3))
    assert b.timeline() == [(0.0, pytest.approx(7.3), "stand", 0), (pytest.approx(7.3), pytest.approx(7.3 + 8 / 0.3),
                                                                    "drive", 0)]
    ver = verify_fleet(fleet, dt=0.01)
    assert ver.passed and ver.legs_passed == 2 and ver.min_separation_m >= 1.5
    # the other order: A waits the same 7.3 s (the crossing is symmetric)
    assert coordinate(spec, alone, order=["B", "A"]).rovers[0].legs[0].t0 == pytest.approx(7.3)


def test_verify_fleet_catches_a_collision(crossing):
    from dataclasses import replace

    spec, alone = crossing
    fleet = coordinate(spec, alone, order=["A", "B"])
    b = fleet.rovers[1]
    early = replace(fleet, rovers=(fleet.rovers[0], replace(b, legs=(replace(b.legs[0], t0=3.0),))))
    ver = verify_fleet(early)
    assert not ver.passed and ver.min_separation_m < 1.5
    assert any("within the separation 1.5 m" in p for p in ver.problems)


def test_a_rover_that_cannot_be_scheduled_goes_first(crossing):
    # C stands for good at (5, 7) after a short leg: B (scheduled after C) could never pass, so
    # B moves to the front of the order (one re-ordering) and C waits for B to go by
    spec, alone = crossing
    doc = {"rovers": [{"name": "B", "start": [5, 1, 90], "legs": [{"goal": [5, 9]}]},
                      {"name": "C", "start": [8, 7, 180], "legs": [{"goal": [5, 7]}]}]}
    spec2 = fleet_spec_from_dict(doc, terrain=spec.terrain)
    fleet = coordinate(spec2, [alone[1], [straight_leg(8, 7, math.pi, 3.0, 50.0)]], order=["C", "B"])
    assert fleet.order == ("B", "C") and fleet.stats["reorders"] == 1
    assert verify_fleet(fleet).passed


def test_standing_still_is_safe_on_any_slope_of_the_domain(crossing, slope15):
    # zero wheel speed: s and beta do not depend on slope or mass (Eqs. 3-4 at omega = 0), and
    # their CVaRs are 0.451 and 0.181 (`ompl-slip model --speed 0`)
    spec, _ = crossing
    ramp = slope15
    p = fleet_spec_from_dict({"rovers": [{"start": [10, 10, 0], "mass": 30, "legs": [{"goal": [10, 12],
                                                                                      "cargo": 70}]}]},
                             terrain=ramp).problem(spec.rovers[0], 0, (10, 10, 0))
    rs, rb = standing_risk(p, [(10, 10, 0.0), (10, 10, 1.0), (10, 3, 0.0)])    # on the 15 deg ramp, and flat
    assert rs == pytest.approx(0.4509, abs=1e-4) and rb == pytest.approx(0.1809, abs=1e-4)


@pytest.fixture(scope="module")
def planned(slope15):
    """Two rovers shuttling 30 kg across each other's way on slope15's level part (y < 6), planned for real."""
    doc = {"time_limit": 1.0, "optimize": 0.3, "seed": 3, "rovers": [
        {"name": "a", "start": [4.5, 3, 0], "mass": 30, "legs": [{"goal": [12, 3], "cargo": 30}, {"goal": [4.5, 3]}]},
        {"name": "b", "start": [7, 0.8, 90], "mass": 30, "legs": [{"goal": [7, 5.5], "cargo": 30}, {"goal": [7, 0.8]}]}]}
    spec = fleet_spec_from_dict(doc, terrain=slope15)
    return plan_fleet(spec, workers=2)


def test_every_leg_is_exact_and_safe_at_its_mass(planned):
    for r, rs in zip(planned.rovers, planned.spec.rovers):
        assert [leg.mass for leg in r.legs] == [60.0, 30.0]
        for k, leg in enumerate(r.legs):
            assert leg.status == "Exact solution"
            problem = planned.spec.problem(rs, k, tuple(leg.states[0]))
            ver = problem.verify(leg.states, leg.controls, leg.durations)   # on the mesh's faces
            assert ver.passed and ver.goal_distance <= 0.5
            assert leg.lower_bound_s <= leg.alone_s <= leg.duration + 1e-9


def test_the_plan_passes_the_independent_check(planned):
    ver = verify_fleet(planned, dt=0.05)
    assert ver.passed, ver.problems
    assert ver.legs_passed == 4 and ver.min_separation_m >= 1.5
    # separation by hand on the 0.1 s grid, from the re-simulated positions
    t = np.arange(0.0, planned.makespan + 0.1, 0.1)
    pos = planned.positions(t)
    assert np.min(np.hypot(*(pos[0] - pos[1]).T)) >= 1.5
    s = planned.summary()
    assert s["delivered_kg"] == 60.0 and s["kg_per_hour"] == pytest.approx(60.0 * 3600 / s["makespan_s"])
    assert s["makespan_over_bound"] >= s["makespan_over_alone"] >= 1.0


def test_the_fleet_file(planned, tmp_path):
    import json

    planned.to_json(tmp_path / "f.json", verification=verify_fleet(planned).as_dict())
    doc = json.loads((tmp_path / "f.json").read_text())
    assert doc["format"] == "ompl-slip-fleet" and doc["verification"]["passed"]
    leg = doc["rovers"][1]["legs"][0]
    assert {"t0", "mass", "states", "controls", "durations"} <= set(leg) and leg["mass"] == 60.0
    assert doc["makespan_s"] == pytest.approx(planned.makespan)
    assert [p.name for p in tmp_path.iterdir()] == ["f.json"]                 # written atomically


def test_an_unknown_order_is_refused(crossing):
    spec, alone = crossing
    with pytest.raises(PlanningError, match="order must list every rover once"):
        coordinate(spec, alone, order=["A"])


def test_holed_terrain_refuses_the_discs_only(crossing):
    from ompl_slip.fleet.prioritized import holed_terrain

    spec, _ = crossing
    t = holed_terrain(spec.terrain, [(5.0, 5.0)], 1.6)
    # 0.5 m cells aligned to the 40 x 40 posts' patches (39 x 39 from 0.25 m): the centre (5.0, 5.0)
    # is on (5, 5): a hole; the one of (6.8, 5.2), (7.0, 5.0), is 2 m away: ground
    assert not t.contains(5.2, 5.2) and t.contains(6.8, 5.2) and spec.terrain.contains(5.2, 5.2)
    assert t.ground is spec.terrain.ground and t.shape == spec.terrain.shape == (39, 39)
    assert int((~t.mask).sum()) == int(np.sum(np.hypot(*np.meshgrid(np.arange(39) * 0.5 + 0.5 - 5.0,
                                                                      np.arange(39) * 0.5 + 0.5 - 5.0)) < 1.6))


@pytest.mark.slow
def test_rovers_that_shut_each_other_in_are_re_planned_around_the_place(slope15):
    # seeded RRT paths without the optimiser wander: a's path sweeps b's start, and b's sweeps a's,
    # so neither order can be scheduled; a is planned again on slope15 with a hole at b's start
    doc = {"time_limit": 5.0, "optimize": 0.0, "first_solution": True, "seed": 1,
           "rovers": [{"name": "a", "start": [4.5, 3, 0], "mass": 30, "legs": [{"goal": [10, 3], "cargo": 30}]},
                      {"name": "b", "start": [7, 0.8, 90], "mass": 30, "legs": [{"goal": [7, 5.5], "cargo": 20}]}]}
    fleet = plan_fleet(fleet_spec_from_dict(doc, terrain=slope15), workers=2)
    assert fleet.stats["replans"] >= 1 and fleet.stats["replan_s"] > 0
    ver = verify_fleet(fleet)
    assert ver.passed and ver.min_separation_m >= 1.5
