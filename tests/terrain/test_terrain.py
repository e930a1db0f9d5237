"""Terrain queries: known slopes, heights, conventions, holes, overhangs, creases, up axes."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from ompl_slip import Terrain, TerrainError
from ompl_slip.terrain.raster import slope_and_heading, slope_and_heading_scalar, wrap_angle
from ompl_slip.tolerances import TOL

DEG = math.pi / 180.0


def angle_diff(a, b):
    return np.abs(wrap_angle(np.asarray(a) - np.asarray(b)))


# ------------------------------------------------------------------------------------------
# known slopes on planes


@pytest.mark.parametrize(
    "slope_deg, azimuth_deg",
    [(1.0, 45.0), (5.0, 0.0), (10.0, 30.0), (15.0, 90.0), (20.0, -135.0), (30.0, 180.0), (45.0, -60.0)],
)
def test_plane_mesh_gives_its_slope_azimuth_and_height_everywhere(
    slope_deg, azimuth_deg, plane_mesh, plane_height
):
    t = Terrain.from_mesh(plane_mesh(slope_deg, azimuth_deg), resolution=0.1)
    assert t.shape == (40, 40) and t.origin == (0.0, 0.0) and t.bounds == (0.0, 0.0, 4.0, 4.0)
    assert t.mask.all()
    np.testing.assert_allclose(t.slope_magnitude, slope_deg * DEG, atol=TOL.terrain_slope, rtol=0)
    assert angle_diff(t.uphill_azimuth, azimuth_deg * DEG).max() <= TOL.terrain_slope
    # heights exact on the planar face, anywhere in the cell (not only at centres)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0.0, 4.0, 500), rng.uniform(0.0, 4.0, 500)
    np.testing.assert_allclose(t.height(x, y), plane_height(x, y, slope_deg, azimuth_deg), atol=TOL.terrain_height)
    # normal: (-tan g cos a, -tan g sin a, 1) / sqrt(1 + tan^2 g)
    tg, a = math.tan(slope_deg * DEG), azimuth_deg * DEG
    expected = np.array([-tg * math.cos(a), -tg * math.sin(a), 1.0]) / math.sqrt(1 + tg * tg)
    np.testing.assert_allclose(t.normal(x, y), np.broadcast_to(expected, (500, 3)), atol=1e-9)


def test_level_ground_has_zero_slope_and_zero_azimuth(flat_terrain):
    assert (flat_terrain.slope_magnitude == 0.0).all()
    assert (flat_terrain.uphill_azimuth == 0.0).all()
    assert not np.signbit(flat_terrain.uphill_azimuth).any()  # no -0.0
    assert flat_terrain.height(3.3, 7.1) == 0.0


def test_heightmap_plane_gives_exact_slope_and_height():
    # z = 0.3 x - 0.1 y sampled at cell centres (0.25 m cells, origin (-1, 2))
    h, x0, y0 = 0.25, -1.0, 2.0
    xc = x0 + (np.arange(12) + 0.5) * h
    yc = y0 + (np.arange(9) + 0.5) * h
    z = 0.3 * xc[None, :] - 0.1 * yc[:, None]
    t = Terrain.from_heightmap(z, h, origin=(x0, y0))
    np.testing.assert_allclose(t.slope_magnitude, math.atan(math.hypot(0.3, 0.1)), atol=1e-12)
    np.testing.assert_allclose(t.uphill_azimuth, math.atan2(-0.1, 0.3), atol=1e-12)
    assert t.height(0.1, 3.0) == pytest.approx(0.3 * 0.1 - 0.1 * 3.0, abs=TOL.terrain_height)


# ------------------------------------------------------------------------------------------
# slope15, the paper's scenario


def test_slope15_flat_ramp_plateau(slope15):
    t = slope15
    assert t.shape == (200, 200) and t.bounds == (0.0, 0.0, 20.0, 20.0) and t.mask.all()
    _, yc = t.cell_centres()
    ramp = (yc > 6.0) & (yc < 14.0)
    g = t.slope_magnitude
    # the ramp's edges (y = 6, 14) are cell edges at 0.1 m: every cell is exact
    np.testing.assert_allclose(g[ramp], 15.0 * DEG, atol=TOL.terrain_slope)
    assert np.abs(g[~ramp]).max() <= TOL.terrain_slope
    np.testing.assert_allclose(t.uphill_azimuth[ramp], math.pi / 2, atol=TOL.terrain_slope)
    top = 8.0 * math.tan(15.0 * DEG)  # 2.144 m
    assert top == pytest.approx(2.1436, abs=1e-4)
    for (x, y), z in {(10.0, 3.0): 0.0, (10.0, 17.0): top, (10.0, 10.0): 4.0 * math.tan(15 * DEG), (3.3, 6.57): 0.57 * math.tan(15 * DEG)}.items():
        assert t.height(x, y) == pytest.approx(z, abs=TOL.terrain_height)
    # the paper's start: facing +y on flat ground, goal on the plateau, both flat
    assert t.slope_and_heading(10.0, 3.0, math.pi / 2)[0] == 0.0
    assert t.slope(10.0, 17.0)[0] <= TOL.terrain_slope
    # climbing the ramp straight up: gamma = +15 deg, psi = 0; diagonally at yaw 45 deg: psi = 45 deg
    gamma, psi = t.slope_and_heading(10.0, 10.0, math.pi / 2)
    assert gamma == pytest.approx(15 * DEG, abs=TOL.terrain_slope) and psi == pytest.approx(0.0, abs=TOL.terrain_slope)
    gamma, psi = t.slope_and_heading(10.0, 10.0, math.pi / 4)
    assert gamma == pytest.approx(15 * DEG, abs=TOL.terrain_slope) and psi == pytest.approx(math.pi / 4, abs=TOL.terrain_slope)


def test_cross_slope_along_the_contour_is_psi_90(cross_slope):
    gamma, psi = cross_slope.slope_and_heading(10.0, 2.0, math.pi / 2)  # the scenario's start
    assert abs(gamma) == pytest.approx(12 * DEG, abs=TOL.terrain_slope)
    assert psi == pytest.approx(math.pi / 2, abs=TOL.terrain_slope)


def test_crater_walls_exceed_and_surroundings_stay_within_the_model_domain(crater):
    g = np.degrees(crater.slope_magnitude)
    xc, yc = crater.cell_centres()
    r = np.hypot(xc[None, :] - 10.0, yc[:, None] - 10.0)
    assert g[(r > 3.0) & (r < 4.5)].max() > 30.0  # steep inner wall
    assert g[r > 5.5].max() < 20.0  # outer flank of the rim is traversable
    assert crater.height(10.0, 10.0) == pytest.approx(-1.0, abs=0.01)


def test_rough_is_mostly_within_20_deg_with_some_steeper_places(rough):
    g = np.degrees(rough.slope_magnitude)
    frac = float(np.mean(g > 20.0))
    assert 0.0 < frac < 0.05
    assert 20.0 < g.max() <= 26.0 + 0.05
    assert rough.slope(2.0, 2.0)[0] < 2 * DEG and rough.slope(18.0, 18.0)[0] < 2 * DEG


# ------------------------------------------------------------------------------------------
# slope_and_heading convention


@pytest.mark.parametrize(
    "yaw_deg, gamma_sign, psi_deg",
    [
        # uphill azimuth 30 deg: delta = wrap(yaw - 30)
        (30.0, +1, 0.0),  # straight up
        (75.0, +1, 45.0),  # delta = 45 -> climbing at 45
        (120.0, +1, 90.0),  # delta = 90 -> along the contour, counted as climbing (|delta| <= 90)
        (-60.0, +1, 90.0),  # delta = -90 -> contour the other way
        (165.0, -1, 45.0),  # delta = 135 -> descending, psi = 180 - 135
        (210.0, -1, 0.0),  # delta = 180 (wraps to -180) -> straight down
        (-150.0, -1, 0.0),  # same direction as 210
        (-120.0, -1, 30.0),  # delta = -150 -> descending, psi = 30
        (390.0, +1, 0.0),  # 390 = 30 + 360
        (-15.0, +1, 45.0),  # delta = -45
    ],
)
def test_slope_and_heading_hand_computed(yaw_deg, gamma_sign, psi_deg, plane_mesh):
    gm, az, yaw = 10 * DEG, 30 * DEG, yaw_deg * DEG
    gamma, psi = slope_and_heading_scalar(gm, az, yaw)
    assert gamma == pytest.approx(gamma_sign * gm, abs=1e-12)
    assert psi == pytest.approx(psi_deg * DEG, abs=1e-12)
    ga, pa = slope_and_heading(gm, az, yaw)
    assert float(ga) == gamma and float(pa) == pytest.approx(psi, abs=1e-15)
    # and through a terrain whose plane rises towards 30 deg
    t = Terrain.from_mesh(plane_mesh(10.0, 30.0), 0.1)
    gt, pt = t.slope_and_heading(2.0, 2.0, yaw)
    if psi_deg == 90.0:     # on the contour the sign hangs on the last bit of the fitted azimuth
        gt, gamma = abs(gt), abs(gamma)
    assert gt == pytest.approx(gamma, abs=TOL.terrain_slope) and pt == pytest.approx(psi, abs=TOL.terrain_slope)


def test_slope_and_heading_range_and_no_negative_zero(flat_terrain):
    yaws = np.linspace(-10, 10, 2001)
    gamma, psi = slope_and_heading(0.2, 1.0, yaws)
    assert (psi >= 0).all() and (psi <= math.pi / 2 + 1e-15).all()
    assert set(np.unique(gamma)) == {-0.2, 0.2}
    g, _ = flat_terrain.slope_and_heading(5.0, 5.0, math.pi)  # descending on level ground
    assert g == 0.0 and not math.copysign(1.0, g) < 0
    ga, _ = flat_terrain.slope_and_heading(np.array([5.0]), np.array([5.0]), np.array([math.pi]))
    assert not np.signbit(ga).any()


# ------------------------------------------------------------------------------------------
# scalar and vector paths agree


def test_scalar_and_vector_queries_agree(rough):
    rng = np.random.default_rng(7)
    # points inside, outside, on cell edges and NaN
    x = np.concatenate([rng.uniform(-1, 21, 300), np.arange(0, 20.01, 0.1), [np.nan, 20.0, 0.0]])
    y = np.concatenate([rng.uniform(-1, 21, 300), np.arange(0, 20.01, 0.1)[::-1], [1.0, 5.0, 0.0]])
    yaw = rng.uniform(-7, 7, len(x))
    hv, (gv, av), cv = rough.height(x, y), rough.slope(x, y), rough.contains(x, y)
    nv, (iv, jv), (sgv, spv) = rough.normal(x, y), rough.cell_index(x, y), rough.slope_and_heading(x, y, yaw)
    for k in range(len(x)):
        xs, ys = float(x[k]), float(y[k])
        np.testing.assert_equal(rough.height(xs, ys), hv[k])
        np.testing.assert_equal(rough.slope(xs, ys), (gv[k], av[k]))
        assert rough.contains(xs, ys) == cv[k]
        np.testing.assert_equal(rough.normal(xs, ys), tuple(nv[k]))
        assert rough.cell_index(xs, ys) == (iv[k], jv[k])
        np.testing.assert_equal(rough.slope_and_heading(xs, ys, float(yaw[k])), (sgv[k], spv[k]))
    assert isinstance(rough.height(1.0, 1.0), float) and isinstance(rough.contains(1.0, 1.0), bool)
    assert rough.height(np.ones((2, 3)), 1.0).shape == (2, 3)  # broadcast
    assert rough.normal(np.ones((2, 3)), np.ones((2, 3))).shape == (2, 3, 3)


def test_cell_index_and_bounds_convention():
    t = Terrain(np.zeros((3, 4)), 0.5, origin=(10.0, -2.0))   # the heights are the cells' centres
    assert t.shape == (3, 4) and t.bounds == (10.0, -2.0, 12.0, -0.5)
    # as DEM posts (at those centres) the cells are the patches between them: 2 x 3 cells from the
    # first post (10.25, -1.75) to the last (10 + 3.5 h, -2 + 2.5 h) = (11.75, -0.75)
    posts = Terrain.from_heightmap(np.zeros((3, 4)), 0.5, origin=(10.0, -2.0))
    assert posts.shape == (2, 3) and posts.bounds == (10.25, -1.75, 11.75, -0.75)
    assert t.cell_index(10.0, -2.0) == (0, 0)  # lower-left corner belongs to cell (0, 0)
    assert t.cell_index(10.49, -1.51) == (0, 0)
    assert t.cell_index(10.5, -2.0) == (0, 1)  # an edge belongs to the upper/right cell
    assert t.cell_index(11.99, -0.51) == (2, 3)
    assert t.cell_index(12.0, -1.0) == (-1, -1)  # xmax is outside (half-open)
    assert t.cell_index(9.99, -1.0) == (-1, -1)
    assert not t.contains(12.0, -1.0) and t.contains(11.99, -1.0)
    xc, yc = t.cell_centres()
    np.testing.assert_allclose(xc, [10.25, 10.75, 11.25, 11.75])
    np.testing.assert_allclose(yc, [-1.75, -1.25, -0.75])


def test_arrays_are_read_only(slope15):
    for a in (slope15.heights, slope15.mask, slope15.slope_magnitude, slope15.uphill_azimuth, slope15.normals):
        with pytest.raises(ValueError):
            a[0, 0] = 1


# ------------------------------------------------------------------------------------------
# holes, off the terrain, overhangs


def _holed_plane(plane_mesh):
    """Plane of slope 10 deg towards +x over [0, 4]^2 with the 1 m square [1, 2] x [1, 2] missing."""
    m = plane_mesh(10.0, 0.0)
    centres = m.triangles_center
    keep = ~((centres[:, 0] > 1) & (centres[:, 0] < 2) & (centres[:, 1] > 1) & (centres[:, 1] < 2))
    return trimesh.Trimesh(m.vertices, m.faces[keep], process=False)


def test_holes_have_no_ground_and_nan_queries(plane_mesh):
    t = Terrain.from_mesh(_holed_plane(plane_mesh), 0.1)
    xc, yc = t.cell_centres()
    inside_hole = ((xc[None, :] > 1) & (xc[None, :] < 2)) & ((yc[:, None] > 1) & (yc[:, None] < 2))
    np.testing.assert_array_equal(t.mask, ~inside_hole)
    assert np.isnan(t.heights[inside_hole]).all() and np.isnan(t.slope_magnitude[inside_hole]).all()
    assert np.isnan(t.normals[inside_hole]).all()
    assert not t.contains(1.5, 1.5) and t.contains(0.5, 1.5)
    assert math.isnan(t.height(1.5, 1.5))  # never 0
    assert all(math.isnan(v) for v in t.slope(1.5, 1.5) + t.normal(1.5, 1.5) + t.slope_and_heading(1.5, 1.5, 0.0))
    assert t.cell_index(1.55, 1.55) == (15, 15)  # a hole still has a cell
    # around the hole the ground keeps its exact slope
    np.testing.assert_allclose(t.slope_magnitude[~inside_hole], 10 * DEG, atol=TOL.terrain_slope)


@pytest.mark.parametrize("x, y", [(-0.01, 1.0), (4.0, 1.0), (1.0, 4.5), (1.0, -3.0), (math.nan, 1.0), (math.inf, 0.0)])
def test_off_the_terrain_is_nan_not_zero(x, y, plane_mesh):
    t = Terrain.from_mesh(plane_mesh(0.0, 0.0), 0.1)  # level ground at z = 0: 0 would look valid
    assert not t.contains(x, y)
    assert math.isnan(t.height(x, y))
    assert all(math.isnan(v) for v in t.slope(x, y))
    assert bool(np.isnan(t.height(np.array([x]), np.array([y]))).all())
    assert not t.contains(np.array([x]), np.array([y])).any()


def test_heightmap_nan_is_a_hole_and_neighbours_use_one_sided_differences():
    h = 1.0
    xc = np.arange(6) + 0.5
    z = np.tile(0.2 * xc, (5, 1))  # slope atan(0.2) towards +x
    z[2, 2] = np.nan
    t = Terrain(z, h)
    assert not t.mask[2, 2] and t.mask.sum() == 29
    assert not t.contains(2.5, 2.5) and math.isnan(t.height(2.5, 2.5))
    # the cells left and right of the hole have one neighbour along x: still exact
    np.testing.assert_allclose(t.slope_magnitude[t.mask], math.atan(0.2), atol=1e-12)
    # as DEM posts: the four patches around the missing post (2, 2) have no ground, 4 x 5 - 4 = 16
    # cells left, each exact; the post (2.5, 2.5) is the corner of patches (1..2, 1..2)
    dem = Terrain.from_heightmap(z, h)
    assert dem.shape == (4, 5) and dem.mask.sum() == 16 and not dem.mask[1:3, 1:3].any()
    assert not dem.contains(2.5, 2.5) and dem.contains(0.6, 0.6)
    np.testing.assert_allclose(dem.slope_magnitude[dem.mask], math.atan(0.2), atol=1e-12)


def test_overhang_top_surface_wins(plane_mesh):
    ground = plane_mesh(0.0, 0.0)  # z = 0 over [0, 4]^2
    shelf = plane_mesh(10.0, 90.0, size=1.0, z0=1.0)  # 10 deg towards +y, z = 1 + tan(10) y, over [0, 1]^2
    shelf.apply_translation([1.0, 1.0, 0.0])
    t = Terrain.from_mesh(trimesh.util.concatenate([ground, shelf]), 0.1)
    assert t.slope(1.5, 1.5)[0] == pytest.approx(10 * DEG, abs=TOL.terrain_slope)
    assert t.slope(1.5, 1.5)[1] == pytest.approx(math.pi / 2, abs=TOL.terrain_slope)
    assert t.height(1.5, 1.55) == pytest.approx(1.0 + math.tan(10 * DEG) * 0.55, abs=TOL.terrain_height)
    assert t.height(3.0, 3.0) == 0.0 and t.slope(3.0, 3.0)[0] == 0.0


def test_closed_solid_gives_its_top_with_upward_normals():
    box = trimesh.creation.box(extents=(2.0, 3.0, 1.0))  # z in [-0.5, 0.5], bottom faces point down
    t = Terrain.from_mesh(box, 0.1)
    assert t.shape == (30, 20) and t.mask.all()
    np.testing.assert_allclose(t.heights, 0.5)
    assert (t.normals[..., 2] == 1.0).all() and (t.slope_magnitude == 0.0).all()


# ------------------------------------------------------------------------------------------
# creases


@pytest.mark.parametrize(
    "crease_x, left, right",
    [
        (2.03, (5.0, 0.0), (20.0, 0.0)),  # slope break, both rising in +x
        (1.97, (12.0, 0.0), (8.0, 180.0)),  # ridge
        (2.51, (15.0, 180.0), (15.0, 0.0)),  # V valley
        (2.0, (0.0, 0.0), (15.0, 0.0)),  # ramp start on a cell edge: exact everywhere
    ],
)
def test_crease_exact_away_from_it_and_between_the_faces_near_it(
    crease_x, left, right, make_grid_mesh
):
    # a piecewise-planar surface z(x) continuous at crease_x, with vertices on the crease
    (g1, a1), (g2, a2) = left, right
    s1 = math.tan(g1 * DEG) * math.cos(a1 * DEG)  # dz/dx of each face
    s2 = math.tan(g2 * DEG) * math.cos(a2 * DEG)
    xs = np.unique(np.concatenate([np.linspace(0, 4, 9), [crease_x]]))
    ys = np.linspace(0, 4, 5)

    def z_of(x):
        return np.where(x < crease_x, s1 * (x - crease_x), s2 * (x - crease_x))

    t = Terrain.from_mesh(make_grid_mesh(xs, ys, np.tile(z_of(xs), (len(ys), 1))), 0.1)
    xc, _ = t.cell_centres()
    g = t.slope_magnitude
    dist = np.abs(xc - crease_x)
    far = dist > t.cell_size
    on_left = np.broadcast_to(xc < crease_x, g.shape)
    farm = np.broadcast_to(far, g.shape)
    np.testing.assert_allclose(g[farm & on_left], g1 * DEG, atol=TOL.terrain_slope)
    np.testing.assert_allclose(g[farm & ~on_left], g2 * DEG, atol=TOL.terrain_slope)
    lo, hi = min(g1, g2) * DEG - TOL.terrain_slope, max(g1, g2) * DEG + TOL.terrain_slope
    assert ((g >= lo) & (g <= hi)).all()  # never overshoots
    az = t.uphill_azimuth[~np.broadcast_to(t.slope_magnitude <= TOL.terrain_slope, g.shape)]
    allowed = [a * DEG for a, s in ((a1, g1), (a2, g2)) if s > 0]
    assert all(min(angle_diff(a, b) for b in allowed) <= TOL.terrain_slope for a in az.ravel())
    # heights: exact more than a cell from the crease; within h * |dz/dx jump| next to it
    x = np.linspace(0.0, 3.999, 4001)
    err = np.abs(t.height(x, np.full_like(x, 1.3)) - z_of(x))
    assert err[np.abs(x - crease_x) > t.cell_size].max() <= TOL.terrain_height
    assert err.max() <= t.cell_size * abs(s1 - s2) + TOL.terrain_height


# ------------------------------------------------------------------------------------------
# up axis


def test_up_axis_y_and_x_give_the_z_up_terrain(tmp_path, plane_mesh):
    ref = plane_mesh(12.0, 40.0)
    t_ref = Terrain.from_mesh(ref, 0.1)
    v = ref.vertices
    y_up = trimesh.Trimesh(np.column_stack([v[:, 0], v[:, 2], -v[:, 1]]), ref.faces, process=False)  # glTF
    x_up = trimesh.Trimesh(np.column_stack([v[:, 2], v[:, 1], -v[:, 0]]), ref.faces, process=False)
    y_up.export(tmp_path / "plane.glb")
    for source, axis in ((tmp_path / "plane.glb", "y"), (x_up, "x")):
        t = Terrain.from_mesh(source, 0.1, up_axis=axis)
        assert t.shape == t_ref.shape and t.bounds == pytest.approx(t_ref.bounds, abs=1e-6)
        np.testing.assert_allclose(t.slope_magnitude, 12 * DEG, atol=TOL.terrain_slope)
        assert angle_diff(t.uphill_azimuth, 40 * DEG).max() <= TOL.terrain_slope
        np.testing.assert_allclose(t.heights, t_ref.heights, atol=1e-6)  # GLB stores float32


def test_wrong_up_axis_is_an_error_that_suggests_up_axis(tmp_path, plane_mesh):
    v = plane_mesh(5.0, 0.0).vertices
    y_up = trimesh.Trimesh(np.column_stack([v[:, 0], v[:, 2], -v[:, 1]]), plane_mesh(5.0, 0.0).faces, process=False)
    y_up.export(tmp_path / "terrain.glb")
    with pytest.raises(TerrainError, match=r"terrain\.glb: .*nearly vertical.*up_axis='y'"):
        Terrain.from_mesh(tmp_path / "terrain.glb")


# ------------------------------------------------------------------------------------------
# footprint


def test_footprint_is_off_by_default_and_exact_on_a_plane(plane_mesh):
    assert Terrain.from_mesh(plane_mesh(10.0, 0.0), 0.1).footprint is None
    t = Terrain.from_mesh(plane_mesh(10.0, 60.0), 0.1, footprint=(0.8, 0.5))
    assert t.footprint == (0.8, 0.5)
    np.testing.assert_allclose(t.slope_magnitude, 10 * DEG, atol=TOL.terrain_slope)
    assert angle_diff(t.uphill_azimuth, 60 * DEG).max() <= TOL.terrain_slope


def test_footprint_smooths_small_bumps_but_keeps_heights():
    # corrugations of 0.4 m wavelength on level ground: the centre point sees up to ~17 deg,
    # a 1 m x 0.6 m rover straddles them and sees nearly level ground
    h = 0.05
    xc = (np.arange(120) + 0.5) * h
    z = np.tile(0.02 * np.sin(2 * np.pi * xc / 0.4), (60, 1))
    plain = Terrain.from_heightmap(z, h)
    wide = Terrain.from_heightmap(z, h, footprint=(1.0, 0.6))
    inner = (slice(15, 45), slice(15, 105))  # farther than the fit radius (0.58 m) from the edge
    assert np.degrees(plain.slope_magnitude[inner]).max() > 14.0
    assert np.degrees(wide.slope_magnitude[inner]).max() < 3.0
    np.testing.assert_array_equal(wide.heights, plain.heights)
    assert wide.height(1.234, 1.0) == plain.height(1.234, 1.0)


def test_bad_footprint():
    with pytest.raises(TerrainError, match=r"footprint length and width must be positive"):
        Terrain.from_heightmap(np.zeros((3, 3)), 1.0, footprint=(0.0, 1.0))
    with pytest.raises(TerrainError, match=r"footprint must be \(length, width\)"):
        Terrain.from_heightmap(np.zeros((3, 3)), 1.0, footprint=1.0)


def test_a_footprint_plans_a_dem_on_fine_cells_by_default(caplog, monkeypatch):
    """A 0.6 m x 0.5 m footprint has R = hypot(0.6, 0.5) / 2 = 0.3905 m: 0.5 m posts * 4 / R = 5.12,
    so a DEM loaded with it is planned on 0.5 / 5 = 0.1 m cells (the point plan keeps the posts');
    with at most 8 x 8 patches x 16 cells each it gets 4 per patch side (0.125 m). Asked to keep
    the posts' cells (0.5 m, wider than R / 2 = 0.195 m) the load says how to plan faster, naming
    the file and R / 4."""
    from ompl_slip.terrain import terrain as terrain_module
    from ompl_slip.terrain.terrain import footprint_resolution

    z = np.zeros((9, 9))
    with caplog.at_level("WARNING", logger="ompl_slip.terrain.terrain"):
        fine = Terrain.from_heightmap(z, 0.5, footprint=(0.6, 0.5), source="site.tif")
        point = Terrain.from_heightmap(z, 0.5, source="point.tif")
    assert caplog.records == []
    assert fine.cell_size == pytest.approx(0.1) and fine.shape == (40, 40)
    assert point.cell_size == 0.5 and point.shape == (8, 8)
    assert footprint_resolution(0.5, (0.6, 0.5), max_cells=8 * 8 * 16, patches=(8, 8)) == pytest.approx(0.125)
    assert footprint_resolution(0.05, (0.6, 0.5)) is None            # 0.05 * 4 / R = 0.51: the posts' cells
    monkeypatch.setattr(terrain_module, "FOOTPRINT_CELLS_PER_RADIUS", 0.0)
    with caplog.at_level("WARNING", logger="ompl_slip.terrain.terrain"):
        coarse = Terrain.from_heightmap(z, 0.5, footprint=(0.6, 0.5), source="site.tif")
    assert coarse.cell_size == 0.5 and len(caplog.records) == 1
    message = caplog.records[0].getMessage()
    assert message.startswith("site.tif: 0.5 m cells under a footprint of radius 0.391 m")
    assert "about 0.098 m cells (resolution=, --resolution)" in message
