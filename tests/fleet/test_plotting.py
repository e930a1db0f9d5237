"""Fleet figures (ompl_slip.plotting: plot_fleet, plot_fleet_timeline, animate_fleet) on the hand-built crossing."""

import math

import numpy as np
import pytest

from ompl_slip import Rover, Terrain
from ompl_slip.fleet import coordinate, fleet_spec_from_dict
from ompl_slip.fleet.prioritized import AloneLeg
from ompl_slip.plotting import animate_fleet, plot_fleet, plot_fleet_timeline

W = Rover().max_speed / Rover().wheel_radius


def straight_leg(x0, y0, yaw, length, mass, cargo):
    d = length / 0.3                  # at 0.3 m/s, both wheels at W
    states = np.array([(x0, y0, yaw), (x0 + length * math.cos(yaw), y0 + length * math.sin(yaw), yaw)])
    return AloneLeg(mass, cargo, states, np.array([[W, W]]), np.array([d]), d, 0, "hand", 0.0)


@pytest.fixture(scope="module")
def fleet():
    terrain = Terrain.from_heightmap(np.zeros((40, 40)), 0.5)
    doc = {"rovers": [{"name": "A", "start": [1, 5, 0], "legs": [{"goal": [9, 5], "cargo": 20}]},
                      {"name": "B", "start": [5, 1, 90], "legs": [{"goal": [5, 9]}]}]}
    spec = fleet_spec_from_dict(doc, terrain=terrain)
    return coordinate(spec, [[straight_leg(1, 5, 0.0, 8.0, 70.0, 20.0)], [straight_leg(5, 1, math.pi / 2, 8.0, 50.0, 0.0)]],
                      order=["A", "B"])


def test_paths_by_rover(fleet):
    out = plot_fleet(fleet)
    (a,), (b,) = out["lines"]["A"], out["lines"]["B"]
    assert a.get_xdata()[[0, -1]] == pytest.approx([1, 9]) and a.get_linestyle() == "-"     # loaded
    assert b.get_ydata()[[0, -1]] == pytest.approx([1, 9]) and b.get_linestyle() == "--"    # empty
    assert a.get_color() != b.get_color()


def test_timeline_of_legs_and_waits(fleet):
    bars = plot_fleet_timeline(fleet)["bars"]
    assert bars["A"] == {"drive": [(0.0, pytest.approx(8 / 0.3))], "stand": []}
    assert bars["B"]["stand"] == [(0.0, pytest.approx(7.3))]                 # the worked 7.3 s wait
    assert bars["B"]["drive"] == [(pytest.approx(7.3), pytest.approx(8 / 0.3))]


def test_animation_frames(fleet, tmp_path):
    out = animate_fleet(fleet, fps=1, speedup=10.0, terrain=False)     # 5 frames: 0, 10, ..., 40 s
    assert out["times"][1] == pytest.approx(10.0) and out["times"][-1] >= fleet.makespan
    assert out["positions"][1, 0] == pytest.approx([5, 1])                   # B stands at its start at t = 0
    out["animation"].save(tmp_path / "a.gif", writer="pillow")
    assert (tmp_path / "a.gif").stat().st_size > 0
