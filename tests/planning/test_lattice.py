"""ompl_slip.planning.lattice: routes over the speed cap, other homotopy classes, and the anytime
plan that seeds from them (real OMPL RRT on a real mesh, every path re-checked on the source)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import Rover, Terrain, plan
from ompl_slip.errors import ParameterError
from ompl_slip.exchange.mesh import heightmap_mesh
from ompl_slip.planning.anytime import AnytimeOptions, route_poses
from ompl_slip.planning.lattice import lattice_routes

V = Rover().max_speed          # 0.3 m/s


def _free(x, y, heading):
    return np.full(np.broadcast_shapes(np.shape(x), np.shape(y), np.shape(heading)), V)


def _disc(cx, cy, radius):
    """A speed cap of V everywhere but 0 inside a disc (an obstacle)."""
    def speed(x, y, heading):
        return np.where(np.hypot(x - cx, y - cy) < radius, 0.0, _free(x, y, heading))
    return speed


def test_a_free_plane_gives_the_straight_route_and_its_time():
    # lattice of 1 m through (0, 0); the goal (10, 0) within 0.5 m. The route stops at the first
    # lattice point within one spacing of the rim 0.8 x 0.5 = 0.4 m inside the disc: (9, 0), 0.6 m
    # from it; 9 moves of 1 m at 0.3 m/s = 30 s, then 0.6 m at 0.3 m/s = 2 s: 32 s (against
    # 10 x 1 / 0.3 = 33.3 s to (10, 0))
    (pts, est), = lattice_routes(_free, (-1.0, -3.0, 12.0, 3.0), (0.0, 0.0, 0.0), (10.0, 0.0), 0.5, rover=Rover())
    np.testing.assert_allclose(pts, np.column_stack([np.arange(10.0), np.zeros(10)]), atol=1e-12)
    assert est == pytest.approx(32.0, abs=1e-9)
    # the poses: every 2 m of the 9 m route and the rim point 0.4 m before the goal
    poses = route_poses(pts, (10.0, 0.0), 0.5, spacing=2.0)
    assert poses.shape == (5, 3) and poses[-1, 0] == pytest.approx(9.6) and np.allclose(poses[:, 2], 0.0)


def test_routes_round_both_sides_of_an_obstacle():
    """An obstacle of radius 1.5 m at (5, 0.8) across the line (0, 0) -> (10, 0): the fastest route
    passes below it (0.7 m off the line, against 2.3 m above); with its 2 m corridor penalised
    threefold the second goes round the top."""
    routes = lattice_routes(_disc(5.0, 0.8, 1.5), (-1.0, -4.0, 12.0, 6.0), (0.0, 0.0, 0.0), (10.0, 0.0), 0.5,
                            rover=Rover(), routes=2)
    (low, t_low), (high, t_high) = routes
    at5 = [p[np.argmin(np.abs(p[:, 0] - 5.0)), 1] for p in (low, high)]
    assert at5[0] < 0.8 - 1.5 and at5[1] > 0.8 + 1.5
    assert 32.0 < t_low < t_high                # round the obstacle is longer than 32 s, above longer still
    for p in (low, high):                       # no sample of any move inside the obstacle
        s = np.linspace(0.0, 1.0, 50)[:, None]
        seg = p[:-1, None, :] + s[None] * (p[1:] - p[:-1])[:, None, :]
        assert np.hypot(seg[..., 0] - 5.0, seg[..., 1] - 0.8).min() >= 1.5
    # no penalty (a factor of 1): the second search is the first one again, the same route
    same = lattice_routes(_disc(5.0, 0.8, 1.5), (-1.0, -4.0, 12.0, 6.0), (0.0, 0.0, 0.0), (10.0, 0.0), 0.5,
                          rover=Rover(), routes=2, penalty=1.0)
    np.testing.assert_array_equal(same[0][0], same[1][0])
    np.testing.assert_array_equal(same[0][0], low)


def test_no_route_and_bad_arguments():
    wall = lambda x, y, h: np.where(np.abs(x - 5.0) < 0.6, 0.0, _free(x, y, h))   # noqa: E731
    assert lattice_routes(wall, (-1.0, -3.0, 12.0, 3.0), (0.0, 0.0, 0.0), (10.0, 0.0), 0.5, rover=Rover()) == []
    with pytest.raises(ParameterError, match="spacing must be > 0"):
        lattice_routes(_free, (0.0, 0.0, 1.0, 1.0), (0.0, 0.0, 0.0), (1.0, 0.0), 0.5, rover=Rover(), spacing=0.0)
    with pytest.raises(ParameterError, match="lattice_routes"):
        AnytimeOptions(lattice_routes=-1)
    with pytest.raises(ParameterError, match="lattice_penalty must be at least 1"):
        AnytimeOptions(lattice_penalty=0.5)
    with pytest.raises(ParameterError, match="lattice_corridor"):
        AnytimeOptions(lattice_corridor=0.0)
    o = AnytimeOptions()
    assert (o.lattice_corridor, o.lattice_penalty) == (2.0, 3.0)


@pytest.fixture(scope="module")
def cone():
    """12 m x 8 m flat ground with a cone of 50 deg walls (base radius 1.5 m, untraversable) at
    (6, 5), 1 m off the line from (1, 4) to (11, 4): round its bottom the rover leaves the line by
    0.5 m, round its top by 2.5 m. The mesh of 0.25 m posts (sw-ne triangles)."""
    h = 0.25
    x, y = np.meshgrid(np.arange(49) * h, np.arange(33) * h)
    z = 1.2 * np.clip(1.5 - np.hypot(x - 6.0, y - 5.0), 0.0, None)
    return Terrain.from_mesh(heightmap_mesh(z, h, (0.0, 0.0)), 0.1)


def _side(result):
    """Which side of the cone a path passes: the angle it sweeps round the cone's centre (6, 5),
    from atan2(-1, -5) = -168.7 deg at the start to atan2(-1, 5) = -11.3 deg at the goal, is
    +157.4 deg round the bottom and -202.6 deg round the top (whatever it wanders on the way)."""
    traj = result.trajectory(dt=0.05)
    a = np.unwrap(np.arctan2(traj.y - 5.0, traj.x - 6.0))
    return "below" if a[-1] > a[0] else "above"


def test_the_anytime_plan_leaves_rrts_class_for_the_lattice_route(cone):
    """Seed 5: RRT's first path goes round the top of the cone; the lattice's first route over the
    problem's own speed cap goes round the bottom, its seed (driven through the step check) is a
    candidate less than half as long as RRT's path re-timed, and the plan ends round the bottom:
    exact, and re-checked here on the mesh's faces (each sample's slope from the face under it,
    not the checker's raster) and by verify()."""
    from ompl_slip.planning.problem import Problem
    from ompl_slip.planning.steering import heading_speed_cap

    start, goal = (1.0, 4.0, 0.0), (11.0, 4.0)
    problem = Problem(cone, start, goal, 0.5)
    cap = heading_speed_cap(cone, problem.rover, problem.slip_model, problem.risk)
    (pts, _), = lattice_routes(cap.many, cone.bounds, start, goal, 0.5, rover=problem.rover)
    a = np.unwrap(np.arctan2(pts[:, 1] - 5.0, pts[:, 0] - 6.0))
    assert a[-1] > a[0]                                              # round the bottom
    first = plan(problem, seed=5, time_limit=4.0, first_solution=True)
    assert first.status == "Exact solution" and _side(first) == "above"
    # half the budget for seeds (the default 15 %: 0.6 s, which a loaded machine can spend on RRT)
    r = plan(problem, seed=5, time_limit=6.0, anytime=AnytimeOptions(seed_share=0.5))
    assert r.status == "Exact solution" and r.solved
    cands = dict(r.anytime.candidates)
    assert cands["lattice seed"] < 0.5 * cands["planner"]
    assert _side(r) == "below" and r.duration < 0.75 * first.duration
    traj = r.trajectory(dt=0.01)
    gx, gy = cone.ground.gradient_at(traj.x, traj.y)
    assert np.all(np.isfinite(gx)) and np.degrees(np.arctan(np.hypot(gx, gy))).max() < 20.0   # off the cone's walls
    ver = r.verify(dt=0.01)
    assert ver.passed and max(ver.max_rho_s, ver.max_rho_beta) < 1.0
    assert math.hypot(r.states[-1, 0] - goal[0], r.states[-1, 1] - goal[1]) <= 0.5


def test_the_32_headings_take_a_direction_the_16_cannot():
    """LATTICE_DIRECTIONS_FINE adds (3, 1), (3, 2), (2, 3), (1, 3) and their mirrors (the slip-aware
    plan's lattice). A cap that is fast only within 2 deg of atan(2/3) = 33.69 deg off +x (and 0.03
    m/s elsewhere): from (0, 0) to (6, 4) the 32 headings go straight, 2 moves of |(3, 2)| = 3.606 m
    at 0.3 m/s = 24.04 s, then the rim: (6, 4) is 0 m from the goal, 0.4 m inside the rim;
    the 16 headings cannot, and are much slower."""
    from ompl_slip.planning.lattice import LATTICE_DIRECTIONS, LATTICE_DIRECTIONS_FINE

    assert len(LATTICE_DIRECTIONS_FINE) == 32 and {(3, 2), (-1, 3), (2, -3)} <= {tuple(map(int, d)) for d in LATTICE_DIRECTIONS_FINE}
    angles = np.arctan2(LATTICE_DIRECTIONS_FINE[:, 1], LATTICE_DIRECTIONS_FINE[:, 0]) % (2 * math.pi)
    assert np.all(np.diff(angles) > 0)                        # counter-clockwise from +x

    def ridge(x, y, heading):
        good = np.abs(np.asarray(heading) - math.atan2(2.0, 3.0)) < math.radians(2.0)
        return np.broadcast_to(np.where(good, V, 0.03), np.broadcast_shapes(np.shape(x), np.shape(y), np.shape(heading)))

    args = (ridge, (-1.0, -1.0, 8.0, 6.0), (0.0, 0.0, math.atan2(2.0, 3.0)), (6.0, 4.0), 0.5)
    (pts, est), = lattice_routes(*args, rover=Rover(), directions=LATTICE_DIRECTIONS_FINE, max_turn=4)
    np.testing.assert_allclose(pts, [[0.0, 0.0], [3.0, 2.0], [6.0, 4.0]], atol=1e-12)
    assert est == pytest.approx(2 * math.hypot(3.0, 2.0) / V, rel=1e-9)
    (_, coarse), = lattice_routes(*args, rover=Rover())
    assert coarse > 2.0 * est
    # the default is the 16 headings
    assert lattice_routes(*args, rover=Rover())[0][1] == lattice_routes(*args, rover=Rover(),
                                                                         directions=LATTICE_DIRECTIONS)[0][1]
