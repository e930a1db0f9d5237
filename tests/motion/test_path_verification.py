"""Verification of a user's path: control paths in any convention, geometric paths at their speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import ParameterError, RiskModel, Rover, SlipModel
from ompl_slip.motion.path_verification import verify_geometric_path, verify_path, wheel_controls
from ompl_slip.motion.rover import arc_displacement

UP = math.pi / 2
DEMO = Rover(omega_min=-0.125 / 0.168, omega_max=0.425 / 0.168)  # drives v <= 0.3 m/s with |omega| <= 0.5 rad/s


def ramp_risks(speed, slope_deg=15.0):
    """Both risks straight up slope15's ramp (psi = 0) at ``speed``, from the models' own API."""
    s, beta = SlipModel().slip(math.radians(slope_deg), 0.0, speed / 0.168, 50.0)
    return RiskModel().risks(s, beta)


def climb_max_rho_s(speed):
    """Largest rho(R_s) of a climb over slope15: the flat parts' (slope 0) or the ramp's."""
    return max(float(ramp_risks(speed)[0]), float(ramp_risks(speed, 0.0)[0]))


def straight_up(v, y0=3.0, y1=17.0):
    """States and one unicycle control per metre driving straight up x = 10 at v."""
    ys = np.arange(y0, y1 + 1e-9, 1.0)
    states = np.column_stack([np.full(ys.size, 10.0), ys, np.full(ys.size, UP)])
    n = ys.size - 1
    return states, [(v, 0.0)] * n, np.full(n, 1.0 / v)


def test_climbing_the_ramp_at_top_speed_fails_where_the_ramp_starts(slope15):
    states, controls, durations = straight_up(0.3)
    ver = verify_path(slope15, states, controls, durations, control="unicycle", goal=(10.0, 17.0))
    assert not ver.passed
    rs, rb = ramp_risks(0.3)
    assert rs > 1.0 and ver.max_rho_s == pytest.approx(float(rs), rel=1e-9)
    assert ver.max_rho_beta == pytest.approx(float(rb), rel=1e-9) and rb < 1.0
    t, x, y = ver.first_unsafe
    assert x == pytest.approx(10.0) and 6.0 <= y <= 6.0 + 0.3 * ver.dt + 1e-9  # the ramp begins at y = 6
    assert t == pytest.approx((y - 3.0) / 0.3)
    # segment k covers y in [3 + k, 4 + k], both ends sampled; the ramp's cells span y in [6, 14):
    # segment 2 (ending at y = 6) through segment 10 (ending at y = 14, the plateau's first cell)
    assert ver.unsafe_segments == tuple(range(2, 11))
    assert ver.unsafe_fraction == pytest.approx(8.0 / 14.0, abs=0.01)
    assert ver.goal_distance == pytest.approx(0.0, abs=1e-9) and ver.max_state_error < 1e-9


def test_the_same_climb_slowly_passes(slope15):
    states, controls, durations = straight_up(0.05)
    ver = verify_path(slope15, states, controls, durations, control="unicycle")
    assert ver.passed and ver.unsafe_segments == () and ver.first_unsafe is None
    assert ver.max_rho_s == pytest.approx(climb_max_rho_s(0.05), rel=1e-9) and math.isnan(ver.goal_distance)


def test_conventions_agree_on_the_same_motion(slope15):
    states = np.array([[10.0, 3.0, 0.3], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    unicycle = [(0.25, 0.4), (0.1, -0.3)]
    wheels = wheel_controls(unicycle, "unicycle", DEMO)
    a = verify_path(slope15, states, unicycle, [2.0, 3.0], control="unicycle", rover=DEMO)
    b = verify_path(slope15, states, wheels, [2.0, 3.0], control="wheels", rover=DEMO)
    c = verify_path(slope15, states, [(0.25, 1.6), (0.1, -3.0)], [2.0, 3.0], rover=DEMO,
                    control=lambda q: (q[0], q[0] * q[1]))  # (speed, curvature)
    assert a == b
    assert c.max_rho_s == pytest.approx(a.max_rho_s, rel=1e-12)


def test_state_error_measures_an_euler_propagator(slope15):
    # one control (v, omega) = (0.3, 0.5) for 1 s from (5, 3, 0), planned with ten Euler steps of 0.1 s
    x, y, th = 5.0, 3.0, 0.0
    for _ in range(10):
        x, y, th = x + 0.3 * 0.1 * math.cos(th), y + 0.3 * 0.1 * math.sin(th), th + 0.5 * 0.1
    dx, dy = arc_displacement(0.0, 0.3, 0.0, 0.5, 1.0)  # the arc's end: (0.6 sin 0.5, 0.6 (1 - cos 0.5))
    assert (dx, dy) == pytest.approx((0.6 * math.sin(0.5), 0.6 * (1.0 - math.cos(0.5))))
    ver = verify_path(slope15, [[5.0, 3.0, 0.0], [x, y, th]], [(0.3, 0.5)], [1.0], control="unicycle", rover=DEMO)
    assert ver.max_state_error == pytest.approx(math.hypot(5.0 + dx - x, 3.0 + dy - y), rel=1e-9)
    assert 1e-3 < ver.max_state_error < 1e-2 and ver.passed


def test_a_control_the_rover_cannot_drive_fails_verification_naming_its_index(slope15):
    states = np.zeros((3, 3)) + (10.0, 3.0, 0.0)
    ver = verify_path(slope15, states, [(0.1, 0.0), (0.3, 0.5)], [1.0, 1.0], control="unicycle")
    assert not ver.passed and ver.samples == 0 and ver.max_rho_s == math.inf
    assert ver.reason.startswith("controls[1]: control (v = 0.3 m/s, omega = 0.5 rad/s) needs wheel")
    with pytest.raises(ParameterError, match=r"controls\[1\]: control \(v = 0.3 m/s, omega = 0.5 rad/s\) needs wheel"):
        verify_path(slope15, states, [(0.1, 0.0), (0.3, 0.5)], [1.0, 1.0], control="unicycle", unreachable="error")


@pytest.mark.parametrize("kwargs, match", [
    (dict(states=np.zeros((2, 2))), r"states must be an \(n, 3\) array"),
    (dict(states=[[10.0, 3.0, math.nan], [10.0, 3.0, 0.0]]), "states must be finite; row 0"),
    (dict(durations=[1.0, 1.0]), "a path of n states has n - 1 controls and durations; got 2 states, 1 controls, 2"),
    (dict(durations=[-1.0]), "durations must be finite and >= 0 s"),
    (dict(dt=0.0), "dt must be > 0"),
])
def test_bad_paths_are_refused(slope15, kwargs, match):
    args = dict(states=[[10.0, 3.0, 0.0], [10.1, 3.0, 0.0]], controls=[(0.1, 0.1)], durations=[1.0 * 0.168])
    args.update(kwargs)
    with pytest.raises(ParameterError, match=match):
        verify_path(slope15, **args)


def test_a_single_state_path_is_the_rover_standing_there(slope15):
    ver = verify_path(slope15, [[10.0, 3.0, UP]], [], [])
    assert ver.passed and ver.max_rho_s == pytest.approx(float(ramp_risks(0.0, 0.0)[0]), rel=1e-9)
    assert ver.max_state_error == 0.0 and ver.unsafe_fraction == 0.0


# -- geometric paths ---------------------------------------------------------------------------

def test_a_geometric_path_is_checked_at_its_speed(slope15):
    line = [[10.0, 3.0, UP], [10.0, 17.0, UP]]
    fast = verify_geometric_path(slope15, line, speed=0.3, goal=(10.0, 17.0))
    slow = verify_geometric_path(slope15, line, speed=0.05)
    # the control path up the same line at the same speed gives the same largest risks
    states, controls, durations = straight_up(0.3)
    control = verify_path(slope15, states, controls, durations, control="unicycle")
    assert not fast.passed and fast.max_rho_s == pytest.approx(control.max_rho_s, rel=1e-9)
    assert fast.first_unsafe[2] == pytest.approx(6.0, abs=0.05) and fast.unsafe_segments == (0,)
    assert fast.goal_distance == 0.0 and fast.max_state_error == 0.0
    assert slow.passed and slow.max_rho_s == pytest.approx(climb_max_rho_s(0.05), rel=1e-9)
    # 14 m sampled every half cell (0.05 m): 280 pieces, 281 samples, 1/6 s apart at 0.3 m/s
    assert fast.samples == 281 and fast.dt == pytest.approx(0.05 / 0.3)


def test_both_directions_take_the_worse_one(slope15):
    line = [[10.0, 3.0, UP], [10.0, 17.0, UP]]
    fwd = verify_geometric_path(slope15, line, speed=0.1)
    both = verify_geometric_path(slope15, line, speed=0.1, direction="both")
    # backward along +y means descending the ramp, where slip drives the slip angle's kink at b5
    assert both.max_rho_s >= fwd.max_rho_s and both.max_rho_beta >= fwd.max_rho_beta
    assert (both.max_rho_s, both.max_rho_beta) != (fwd.max_rho_s, fwd.max_rho_beta)


def test_a_turn_on_the_spot_is_sampled_in_heading(slope15):
    ver = verify_geometric_path(slope15, [[10.0, 3.0, 0.0], [10.0, 3.0, 1.0]], speed=0.1, heading_step=0.01)
    assert ver.samples == 101  # 1 rad in steps of at most 0.01 rad


# ---- verification reads the source, not the raster ------------------------------------------


def _ridge_mesh():
    """Level ground with a 0.15 m wide, 35 deg ridge at 4.30 <= x <= 4.45 m, 0 <= y <= 10 m: at a
    0.5 m raster no cell centre (x = 4.25, 4.75) lies on it, so the raster is level everywhere."""
    import trimesh

    t = math.tan(math.radians(35.0))
    xs = np.array([0.0, 4.30, 4.375, 4.45, 10.0])
    zs = np.array([0.0, 0.0, 0.075 * t, 0.0, 0.0])
    ys = np.array([0.0, 10.0])
    v = np.array([[x, y, z] for y in ys for x, z in zip(xs, zs)])
    n = xs.size
    faces = []
    for k in range(n - 1):
        a, b, c, d = k, k + 1, n + k + 1, n + k
        faces += [[a, b, c], [a, c, d]]
    return trimesh.Trimesh(v, faces, process=False)


def test_a_path_safe_on_the_raster_but_not_on_the_mesh_fails():
    from ompl_slip import Terrain

    terrain = Terrain.from_mesh(_ridge_mesh(), 0.5)
    assert np.nanmax(terrain.slope_magnitude) == 0.0                 # the raster sees no ridge
    states = np.array([[1.0, 5.0, 0.0], [8.0, 5.0, 0.0]])
    ver = verify_path(terrain, states, [(0.1, 0.0)], [70.0], control="unicycle")
    # on the mesh the ridge's 35 deg faces are outside the model's 20 deg domain
    assert not ver.passed and ver.off_domain_samples > 0 and ver.surface.startswith("mesh faces")
    assert 4.25 <= ver.first_unsafe[1] <= 4.45
    # and the checker's ground sets see it too: the ridge's cells are not traversable
    i, j = terrain.cell_index(np.array([4.35, 4.35]), np.array([2.0, 8.0]))
    assert np.all(terrain.slope_sets[i, j, 1] > math.radians(34.9))


def test_verification_names_the_surface(slope15):
    from ompl_slip import Terrain

    states, controls, durations = straight_up(0.05)
    assert verify_path(slope15, states, controls, durations, control="unicycle").surface == "mesh faces (800 faces)"
    dem = Terrain.from_heightmap(np.zeros((40, 40)), 0.5)
    ver = verify_path(dem, np.array([[5.0, 5.0, 0.0], [9.0, 5.0, 0.0]]), [(0.1, 0.0)], [40.0], control="unicycle")
    assert ver.passed and "between posts" in ver.surface
