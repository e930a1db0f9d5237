"""Walls and steps are obstacles (issue 33; docs/ground.md, "Continuity"): the cells a mesh's
vertical face or step edge touches are not ground, and verification fails a path that crosses
one, naming where. Meshes from the ``scene`` fixture (tests/conftest.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import SlipModel, Terrain
from ompl_slip.errors import ParameterError
from ompl_slip.ground import MeshGround
from ompl_slip.motion.path_verification import verify_geometric_path, verify_path
from ompl_slip.planning.problem import Problem
from ompl_slip.safety.robustness import robustness
from ompl_slip.tolerances import TOL
from ompl_slip.motion.trajectory import ground_breaks
from ompl_slip.adaptation.truth_world import TruthWorld
from ompl_slip.safety.uncertainty import InputUncertainty

H = 0.1                      # m, the raster's cells
R = 0.168                    # m, the paper's wheel radius
SPEED = 0.2                  # m/s
W = SPEED / R                # rad/s, both wheels: straight at 0.2 m/s


class _Terrains(dict):
    """The scenes at 0.1 m, each built the first time a test asks for it."""

    def __init__(self, scene):
        super().__init__()
        self.scene = scene

    def __missing__(self, name):
        self[name] = Terrain.from_mesh(self.scene(name), resolution=H)
        return self[name]


@pytest.fixture(scope="module")
def terrains(scene):
    return _Terrains(scene)


def dead(t: Terrain) -> np.ndarray:
    return ~np.isfinite(t.slope_sets[..., 1])


def closed_cells_meeting(x0, x1, y0, y1, shape=(200, 200)) -> np.ndarray:
    """Cells whose closed square meets the axis-aligned segment/rectangle [x0, x1] x [y0, y1]."""
    i, j = np.indices(shape)
    return (j * H <= x1) & ((j + 1) * H >= x0) & (i * H <= y1) & ((i + 1) * H >= y0)


def straight(y: float, x0: float = 2.0, x1: float = 18.0):
    """A path straight along +x at height y, at 0.2 m/s."""
    return np.array([[x0, y, 0.0], [x1, y, 0.0]]), [[W, W]], [(x1 - x0) / SPEED]


def test_box_outline_is_not_ground_and_the_rest_is_unchanged(terrains):
    t = terrains["box"]
    # the outline x = 9, 11 (y in [9, 11]) and y = 9, 11 (x in [9, 11]): the closed cells meeting
    # x = 9 are columns 89 ([8.9, 9.0]) and 90 ([9.0, 9.1]), rows 89..110
    outline = np.zeros((200, 200), dtype=bool)
    for a in (9.0, 11.0):
        outline |= closed_cells_meeting(a, a, 9.0, 11.0) | closed_cells_meeting(9.0, 11.0, a, a)
    assert np.array_equal(dead(t), outline)
    assert outline[100, 89] and outline[100, 90] and not outline[100, 88] and not outline[100, 91]
    assert np.nanmax(t.slope_sets[..., 1]) == 0.0            # everything else: level ground
    g = t.ground
    assert len(g._wall) == 8                                   # the box's 4 sides, 2 triangles each
    on_outline = np.isin(g.breaks[..., 0], (9.0, 11.0)).all(axis=1) | np.isin(g.breaks[..., 1], (9.0, 11.0)).all(axis=1)
    assert on_outline.all()


@pytest.mark.parametrize("name, columns", [("wall_mid", (100,)), ("wall_edge", (99, 100))])
def test_a_thin_wall_kills_the_cells_it_touches(terrains, name, columns):
    # x = 10.05 is inside column 100 ([10.0, 10.1]); x = 10.0 is the edge of columns 99 and 100,
    # and both go (a wall on a cell edge must not be crossed from either side). Rows: y in
    # [0, 14], the closed cells of rows 0..140.
    want = np.zeros((200, 200), dtype=bool)
    want[:141, list(columns)] = True
    assert np.array_equal(dead(terrains[name]), want)


def test_a_step_without_a_riser_is_a_break(terrains):
    t = terrains["step"]
    want = np.zeros((200, 200), dtype=bool)
    want[:, [99, 100]] = True                                 # x = 10, the edge of columns 99, 100
    assert np.array_equal(dead(t), want)
    across = verify_path(t, *straight(10.0))
    assert not across.passed and across.ground_breaks >= 1
    t_hit, x_hit, y_hit = across.first_break                   # (10 - 2) m / 0.2 m/s = 40 s
    assert (t_hit, x_hit, y_hit) == pytest.approx((40.0, 10.0, 10.0), abs=0.06)
    assert "not continuous at x, y = 10.0" in across.reason
    along = verify_path(t, np.array([[5.0, 2.0, math.pi / 2], [5.0, 18.0, math.pi / 2]]), [[W, W]], [16.0 / SPEED])
    assert along.passed and along.ground_breaks == 0


def test_a_straight_path_over_the_box_fails_and_says_where(terrains):
    t = terrains["box"]
    over = verify_path(t, *straight(10.0))
    assert not over.passed
    # it reaches the box's side x = 9 after (9 - 2) / 0.2 = 35 s, and leaves at x = 11 (45 s)
    assert over.first_break == pytest.approx((35.0, 9.0, 10.0), abs=1e-9)
    assert over.ground_breaks == 4                             # the samples up to and from each side
    geometric = verify_geometric_path(t, np.array([[2.0, 10.0, 0.0], [18.0, 10.0, 0.0]]), speed=SPEED)
    assert not geometric.passed and geometric.first_break[1] == pytest.approx(9.0, abs=H)
    beside = verify_path(t, *straight(5.0))
    assert beside.passed and beside.ground_breaks == 0 and beside.first_break is None


def test_the_wall_is_seen_between_samples_and_by_the_arc_between_them(terrains):
    # samples far apart (a wall has no thickness): the segment between them is tested, not points
    t = terrains["wall_mid"]
    v = verify_path(t, *straight(5.0), dt=2.0)                 # samples 0.4 m apart
    assert not v.passed and 10.05 <= v.first_break[1] <= 10.45
    # two samples 1.1 m apart whose chord (y = 14.05) clears the wall's end (y = 14) by 5 cm;
    # driven straight they pass, but on an arc turning from yaw -0.5 to +0.5 rad the rover
    # bulges towards -y by up to the sagitta 1.1 / 2 * tan(1 / 4) = 0.14 m > 0.05 m: refused
    x, y = np.array([9.5, 10.6]), np.array([14.05, 14.05])
    assert not ground_breaks(t, x, y, np.zeros(2), math.radians(20.0)).any()
    assert ground_breaks(t, x, y, np.array([-0.5, 0.5]), math.radians(20.0))[1]
    g = t.ground
    assert not g.continuous([10.1], [13.0], [10.0], [13.0])[0]
    assert not g.continuous([10.1], [14.04], [10.0], [14.04], pad=0.05)[0]


def test_a_riser_thinner_than_the_samples_fails_by_its_height_jump(terrains):
    t = terrains["thin_riser"]
    assert len(t.ground.breaks) == 0                           # an 89.94 deg face is ground, not a wall...
    assert (t.slope_sets[:, 100, 1] > math.radians(89.9)).all()   # ...too steep for the model's domain
    # samples every 0.02 m from x = 2.005 land at 9.985 and 10.005, none on the 1 mm riser:
    # the height jumps 1 m over 0.02 m, more than tan(20 deg) * 0.02 = 0.0073 m
    path = np.array([[2.005, 10.0, 0.0], [18.005, 10.0, 0.0]])
    v = verify_geometric_path(t, path, speed=SPEED, spacing=0.02)
    assert not v.passed and v.ground_breaks == 1
    assert v.first_break[1] == pytest.approx(10.005, abs=1e-9)
    assert v.max_rho_s == math.inf


def test_bridge_the_floor_under_it_and_the_drop_off_it(terrains):
    t = terrains["bridge"]
    floor = math.radians(5.0)
    i, j = t.cell_index(10.0, 10.0)
    box = t.slope_sets[int(i), int(j)]
    # under the deck the cell holds the floor's face (5 deg) as well as the deck's (level)
    assert box[0] == 0.0 and box[1] == pytest.approx(floor, abs=1e-12)
    assert t.ground.face_at([10.0], [10.0])[0] >= 0
    # the deck's outline (x = 8, 12 for y in [6, 14]; y = 6, 14 for x in [8, 12]) is not ground
    outline = np.zeros((200, 200), dtype=bool)
    for a in (8.0, 12.0):
        outline |= closed_cells_meeting(a, a, 6.0, 14.0)
    for a in (6.0, 14.0):
        outline |= closed_cells_meeting(8.0, 12.0, a, a)
    assert np.array_equal(dead(t), outline)
    # on the deck: along it passes, off its end (y = 14, a 1.5 m drop) fails there
    on = verify_path(t, np.array([[10.0, 7.0, math.pi / 2], [10.0, 13.0, math.pi / 2]]), [[W, W]], [6.0 / SPEED])
    assert on.passed
    off = verify_path(t, np.array([[10.0, 7.0, math.pi / 2], [10.0, 16.0, math.pi / 2]]), [[W, W]], [9.0 / SPEED])
    assert not off.passed and off.first_break[2] == pytest.approx(14.0, abs=1e-9)
    # on the floor, across under the deck's edge: refused as well (one ground per cell: the
    # raster cannot tell a rover under the edge from one driving off it)
    assert not verify_path(t, *straight(10.0, 4.0, 16.0)).passed


def test_with_a_footprint_the_body_keeps_its_radius_from_the_box(scene, terrains):
    t = Terrain.from_mesh(scene("box"), resolution=H, footprint=(0.6, 0.5))   # R = hypot / 2 = 0.39 m
    # the cells whose closed square dilated by R meets the outline: 4 more columns on each side
    # (x = 9 - 0.39 = 8.61 is in column 86), so column 86 goes and column 85 stays at y = 10
    assert dead(t)[100, 86] and not dead(t)[100, 85] and dead(t)[100, 113] and not dead(t)[100, 114]
    # a path 0.2 m beside the box: the point rover passes, the body (R = 0.39 m) would touch it
    beside = straight(8.8)
    assert verify_path(terrains["box"], *beside).passed
    v = verify_path(t, *beside)
    assert not v.passed and v.first_break[1] == pytest.approx(9.0 - math.sqrt(0.39**2 - 0.2**2), abs=0.02)


def test_the_risk_map_and_the_lower_bound_see_the_wall(terrains):
    from ompl_slip.safety.lower_bound import lower_bound
    from ompl_slip.safety.riskmap import risk_map

    wall = terrains["wall_mid"]
    rm = risk_map(wall)
    assert np.all(rm.top_safe_speed[:141, 100] == 0.0) and np.all(rm.top_safe_speed[:141, 99] > 0.0)
    # from (5, 5) to (15, 5) the rover must go round the wall's end at y = 14: at least
    # 2 hypot(5, 9) - 0.5 = 20.1 m instead of 9.5 m (0.3 m/s: 67 s instead of 31.7 s)
    bound = lower_bound(wall, (5.0, 5.0, 0.0), (15.0, 5.0), 0.5).seconds
    assert bound > 1.5 * 9.5 / 0.3
    assert bound <= 20.1 / 0.3 + 1e-9


def test_welded_and_unwelded_meshes_of_one_surface_have_no_breaks(terrains):
    welded, unwelded = terrains["smooth"], terrains["smooth_unwelded"]
    assert len(welded.ground.breaks) == 0 and len(unwelded.ground.breaks) == 0
    assert np.array_equal(welded.slope_sets, unwelded.slope_sets)
    assert not dead(welded).any()


def test_unwelded_vertices_within_the_weld_tolerance_are_one(scene):
    # the unwelded surface with its vertices moved by up to TOL.ground_weld / 4: still no break;
    # by 10 TOL.ground_weld: every shared edge is a step
    mesh = scene("smooth_unwelded")
    rng = np.random.default_rng(1)
    for shift, broken in ((0.25, False), (10.0, True)):
        tri = mesh.triangles + rng.uniform(-1, 1, mesh.triangles.shape) * shift * TOL.ground_weld / math.sqrt(3)
        g = MeshGround(tri)
        assert (len(g.breaks) > 0) == broken


def test_shipped_and_generated_terrains_have_no_breaks(slope15, cross_slope, crater, rough):
    from ompl_slip.terrain import synthetic
    for t in (slope15, cross_slope, crater, rough):
        assert len(t.ground.breaks) == 0
    # a rotated ramp's border cuts cells diagonally: free edges that nothing else meets, no step
    for mesh in (synthetic.rotated_ramp(), synthetic.offset_ramp(),
                 synthetic.triangulated_mesh(synthetic.dem_like_heights(40, 0.5), 0.5)):
        assert len(MeshGround(mesh.triangles).breaks) == 0


def test_robustness_and_the_truth_world_refuse_a_wall(terrains):
    t = terrains["box"]
    problem = Problem(t, (2.0, 10.0, 0.0), (18.0, 10.0), uncertainty=InputUncertainty(slope=1.0))
    states, controls, durations = straight(10.0)
    with pytest.raises(ParameterError, match=r"crosses a wall or a step .* at x, y = 9.000, 10.000 m, t = 35.000 s"):
        robustness(problem, states, controls, durations, runs=10)
    world = TruthWorld(t, SlipModel())
    pose, tel = world.step((8.97, 10.0, 0.0), (W, W), 0.25, 0.0)       # would move 5 cm, into x = 9
    assert pose == (8.97, 10.0, 0.0) and tel.true_rho_s == math.inf and "wall or a step" in tel.fault
    pose, tel = world.step((8.0, 10.0, 0.0), (W, W), 0.25, 0.0)
    assert pose[0] > 8.0 and math.isfinite(tel.true_rho_s)


# ---- planning around them (real OMPL: Algorithm 1, then an independent re-check) -------------


def _chords_cross_rectangle(x, y, lo, hi) -> bool:
    """Does any segment between consecutive points meet the closed rectangle [lo, hi]^2
    (Liang-Barsky clipping, written here apart from the package's geometry)?"""
    for x0, y0, x1, y1 in zip(x[:-1], y[:-1], x[1:], y[1:]):
        t0, t1 = 0.0, 1.0
        for p, q in ((-(x1 - x0), x0 - lo), (x1 - x0, hi - x0), (-(y1 - y0), y0 - lo), (y1 - y0, hi - y0)):
            if p == 0.0:
                if q < 0.0:
                    break
            elif p < 0.0:
                t0 = max(t0, q / p)
            else:
                t1 = min(t1, q / p)
        else:
            if t0 <= t1:
                return True
    return False


def test_plans_go_round_the_box(terrains):
    import ompl_slip

    t = terrains["box"]                 # on main 0a8222c, seed 5 drove over the box, "verified"
    res = ompl_slip.plan(t, (2.0, 10.0, 0.0), (18.0, 10.0), "RRT", seed=5, time_limit=20.0)
    assert res.status == "Exact solution" and res.solved, res.message
    traj = res.trajectory(dt=0.05)
    assert not _chords_cross_rectangle(traj.x, traj.y, 9.0, 11.0)   # never over the box's footprint
    # the ground under the path (level outside the box, 1 m on it) is therefore continuous:
    z = np.where((np.abs(traj.x - 10.0) <= 1.0) & (np.abs(traj.y - 10.0) <= 1.0), 1.0, 0.0)
    assert np.all(z == 0.0)
    assert res.verify().passed and res.verify().ground_breaks == 0


def test_plans_go_round_a_wall_from_the_edge(terrains):
    import ompl_slip

    t = terrains["wall_mid"]            # on main 0a8222c, seed 1 drove through the wall, "verified"
    res = ompl_slip.plan(t, (5.0, 5.0, 0.0), (15.0, 5.0), "RRT", seed=1, time_limit=30.0)
    assert res.status == "Exact solution" and res.solved, res.message
    traj = res.trajectory(dt=0.05)
    x, y = traj.x, traj.y
    side = np.sign(x - 10.05)
    k = np.flatnonzero(side[1:] != side[:-1])                  # chords that cross the wall's plane
    assert k.size > 0
    w = (10.05 - x[k]) / (x[k + 1] - x[k])
    assert np.all(y[k] + w * (y[k + 1] - y[k]) > 14.0)         # past its end, never through it
    assert res.verify().passed


def test_under_the_deck_verification_reads_the_floor_too(scene, terrains):
    """The bridge's floor rises 5 deg in +x; under the deck (level) a rover on the floor drives
    across that slope. A path under the deck along +y at 0.2 m/s has, at every sample, the worse
    of the floor's and the deck's risks: those of the same path on the floor alone and on a level
    plate alone."""
    import trimesh

    from ompl_slip.exchange.mesh import grid_mesh

    xs = np.linspace(0.0, 20.0, 11)
    gx, _ = np.meshgrid(xs, xs)
    floor = Terrain.from_mesh(grid_mesh(xs, xs, math.tan(math.radians(5.0)) * gx), resolution=H)
    deck = trimesh.creation.box(extents=(20.0, 20.0, 0.2))        # a level plate alone
    deck.apply_translation((10.0, 10.0, 1.5))
    level = Terrain.from_mesh(deck, resolution=H)
    path = (np.array([[10.0, 8.0, math.pi / 2], [10.0, 12.0, math.pi / 2]]), [[W, W]], [4.0 / SPEED])
    under, on_floor, on_level = (verify_path(t, *path) for t in (terrains["bridge"], floor, level))
    assert under.passed
    assert on_floor.max_rho_beta > on_level.max_rho_beta          # the floor's cross slope matters
    assert under.max_rho_beta == pytest.approx(on_floor.max_rho_beta, rel=1e-12)
    assert under.max_rho_s == pytest.approx(max(on_floor.max_rho_s, on_level.max_rho_s), rel=1e-12)
