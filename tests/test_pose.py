"""A pose carries its yaw's unit (ompl_slip.pose): a scenario's start (degrees, as its file
gives it) is passed to every Python entry point as it is, and a plain tuple stays radians."""

import math
import pickle
import warnings

import pytest

from ompl_slip import ParameterError, Problem
from ompl_slip.pose import Pose, as_radians
from ompl_slip.terrain.scenarios import load_scenario


def test_pose_carries_its_unit():
    p = Pose.degrees(10, 3, 90)
    assert p == (10.0, 3.0, 90.0) and p.unit == "deg"   # still the file's numbers: [2] is degrees
    assert p.yaw_rad == pytest.approx(math.pi / 2)        # 90 deg = pi/2 rad
    assert as_radians(p) == pytest.approx((10, 3, math.pi / 2))
    r = Pose(1, 2, math.pi)
    assert r.unit == "rad" and r.yaw_deg == pytest.approx(180.0)
    assert as_radians((1, 2, 0.5)) == (1, 2, 0.5)          # a plain tuple: radians, untouched
    q = pickle.loads(pickle.dumps(p))                      # crosses to workers intact
    assert q == p and q.unit == "deg"
    assert repr(p) == "Pose(10, 3, 90, unit='deg')"
    with pytest.raises(ParameterError, match="unit must be one of rad, deg, got 'grad'"):
        Pose(0, 0, 1, unit="grad")


def test_scenario_start_is_passed_as_it_is(slope15):
    """The bug: Problem(t, sc.start, sc.goal) read 90 as radians (90 rad wraps to 116.6 deg)."""
    sc = load_scenario("slope15")
    assert sc.start[2] == 90.0                                   # old code: math.radians(sc.start[2])
    as_is = Problem(slope15, sc.start, sc.goal)
    old = Problem(slope15, (sc.start[0], sc.start[1], math.radians(sc.start[2])), sc.goal)
    assert as_is.start == pytest.approx((10.0, 3.0, math.pi / 2))
    assert old.start == as_is.start
    assert type(as_is.start) is tuple                            # Problem holds plain radians


def test_campaign_site_start(slope15, tmp_path):
    from ompl_slip.campaign.spec import Site

    site = Site(name="s", scenario="slope15", start=Pose.degrees(10, 3, 45))
    assert site.load({site.terrain_key(): slope15}).start[2] == pytest.approx(math.pi / 4)
    with pytest.warns(DeprecationWarning, match="plain tuple is read in degrees"):
        old = Site(name="s", scenario="slope15", start=(10, 3, 45))
    assert old.load({old.terrain_key(): slope15}).start[2] == pytest.approx(math.pi / 4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                           # a file's start is a Pose: no warning
        from ompl_slip.campaign.spec_file import _site
        s = _site({"scenario": "slope15", "start": [10, 3, 45]}, "scenarios[0]", None, "scenario")
    assert s.start.unit == "deg"


def test_drive_and_sweep_convert(monkeypatch):
    import ompl_slip.adaptation.drive as d
    import ompl_slip.campaign.sweep as sw

    seen = {}
    monkeypatch.setattr(d, "_drive_here", lambda terrain, start, goal, truth, **kw: seen.setdefault("start", start))
    d.drive(None, Pose.degrees(10, 3, 90), (10, 17), None, isolate=False)   # what the loop receives
    assert seen["start"] == pytest.approx((10, 3, math.pi / 2))
    site = sw._site("slope15", None, None, None, None)
    assert site.problem.start[2] == pytest.approx(math.pi / 2)


def test_low_level_kinematics_read_the_unit_too():
    """simulate (and steering.drive) take a start pose as well: a Pose in degrees is converted."""
    from ompl_slip.motion.rover import Rover
    from ompl_slip.motion.trajectory import simulate

    w = 0.1 / Rover().wheel_radius
    deg, _ = simulate(Pose.degrees(0, 0, 90), [(w, w)], [1.0], Rover(), dt=0.5)
    rad, _ = simulate((0, 0, math.pi / 2), [(w, w)], [1.0], Rover(), dt=0.5)
    assert deg["y"][-1] == pytest.approx(0.1) and deg["x"][-1] == pytest.approx(0.0, abs=1e-12)   # 0.1 m/s x 1 s north
    assert list(deg["yaw"]) == list(rad["yaw"])
