"""The ground definition (ompl_slip.ground): each cell's polar box holds the source's slope and
azimuth at every point of the cell, on terrains whose creases cross cells; the source lookups."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from ompl_slip import Terrain
from ompl_slip.ground import DemGround, MeshGround, polar_box
from ompl_slip.terrain.rasterize import rasterize_triangles
from ompl_slip.terrain.synthetic import dem_like_heights, offset_ramp, rotated_ramp, triangulated_mesh

#: Rounding slack of the containment checks (rad).
EPS = 1e-9


def _slope_az(gx, gy):
    return np.arctan(np.hypot(gx, gy)), np.arctan2(gy, gx)


def _inside(sets, g, az):
    """Is (slope g, azimuth az) inside the polar boxes ``sets`` (..., 4)? (level ground has no azimuth)"""
    lo, hi, az_lo, az_hi = np.moveaxis(sets, -1, 0)
    mid, half = 0.5 * (az_lo + az_hi), 0.5 * (az_hi - az_lo)
    off = np.abs((az - mid + math.pi) % (2 * math.pi) - math.pi)
    return (g >= lo - EPS) & (g <= hi + EPS) & ((off <= half + EPS) | (g <= 1e-9))


def assert_in_sets(terrain: Terrain, x, y, gx, gy):
    """Every (x, y) with ground has its gradient (gx, gy) inside its cell's polar box, and inside
    one of its parts' (:attr:`Terrain.ground_sets`, what the checker reads)."""
    i, j = terrain.cell_index(x, y)
    sets = terrain.slope_sets[i, j]
    has = np.isfinite(gx) & np.isfinite(sets[:, 1])
    g, az = _slope_az(gx[has], gy[has])
    assert np.all(_inside(sets[has], g, az))
    parts = terrain.ground_sets[i, j][has]                      # (n, P, 4)
    assert np.all(_inside(parts, g[:, None], az[:, None]).any(axis=1))
    return int(has.sum())


def random_points(terrain: Terrain, n: int, seed: int):
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = terrain.bounds
    return rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)


# ---- the polar box by hand -------------------------------------------------------------------


def test_polar_box_hand_computed():
    # gradients of two 10 deg planes, rising along +x and along +y, seen from reference azimuth 0:
    # |g| = tan 10 deg = 0.176327 for both; angles 0 and pi/2 -> az in [0, pi/2], span pi/2;
    # gamma_lo = atan(0.176327 * cos(pi/4)) = atan(0.124682) = 7.1072 deg (the hull's nearest
    # point to the origin, the chord's midpoint) = 7.1071 deg; gamma_hi = 10 deg
    t = math.tan(math.radians(10.0))
    out = polar_box(np.array([t]), np.array([t]), np.array([0.0]), np.array([math.pi / 2]),
                    np.array([False]), np.array([0.0]))
    lo, hi, az_lo, az_hi = out[0]
    assert math.degrees(lo) == pytest.approx(7.1071, abs=1e-4)
    assert math.degrees(hi) == pytest.approx(10.0)
    assert (az_lo, az_hi) == pytest.approx((0.0, math.pi / 2))
    # a span of pi or more is the whole turn, and the hull holds level ground: gamma_lo = 0
    out = polar_box(np.array([t]), np.array([t]), np.array([-2.0]), np.array([1.2]), np.array([False]),
                    np.array([0.5]))
    assert out[0, 0] == 0.0 and (out[0, 2], out[0, 3]) == pytest.approx((0.5 - math.pi, 0.5 + math.pi))


# ---- DEMs ------------------------------------------------------------------------------------


def test_planar_dem_is_one_plane_per_cell(plane_height):
    h = 0.5
    c = (np.arange(30) + 0.5) * h
    gx, gy = np.meshgrid(c, c)
    terrain = Terrain.from_heightmap(plane_height(gx, gy, 12.0, 40.0), h)
    s = terrain.slope_sets
    assert np.allclose(s[..., 0], math.radians(12.0), atol=1e-12)
    assert np.allclose(s[..., 1], math.radians(12.0), atol=1e-12)
    assert np.allclose(s[..., 2], math.radians(40.0), atol=1e-12) and np.allclose(s[..., 3], s[..., 2], atol=1e-12)
    x, y = random_points(terrain, 500, 1)
    for surface in ("bilinear", "lower", "upper"):
        g, az = _slope_az(*terrain.ground.gradient_at(x, y, surface))
        assert np.allclose(g, math.radians(12.0), atol=1e-12) and np.allclose(az, math.radians(40.0), atol=1e-12)


@pytest.mark.parametrize("surface", ["bilinear", "lower", "upper"])
def test_dem_sets_hold_every_surface_through_the_posts(surface):
    """A DEM-like field at 0.5 m posts: the bilinear surface and both triangulations, at 20k
    random points (creases everywhere), lie in their cells' boxes."""
    terrain = Terrain.from_heightmap(dem_like_heights(60, 0.5, seed=5), 0.5)
    x, y = random_points(terrain, 20000, 2)
    assert assert_in_sets(terrain, x, y, *terrain.ground.gradient_at(x, y, surface)) > 19000


def test_dem_raster_cells_hold_every_surface_on_its_creases():
    """A DEM's raster (cells aligned to the patches, the default "any"): on both diagonals of every
    patch (the creases of the two triangulations) and just inside its four edges (where the next
    patch's planes begin), 1e-7 m to either side, the bilinear patch's and both triangulations'
    gradients lie in the set of the cell that holds the point (and in one of its parts)."""
    z = dem_like_heights(16, 0.5, seed=11)
    terrain = Terrain.from_heightmap(z, 0.5)
    assert terrain.shape == (15, 15) and terrain.origin == (0.25, 0.25)
    t = np.linspace(0.02, 0.98, 9)
    i, j = np.meshgrid(np.arange(15), np.arange(15), indexing="ij")
    u = (j.ravel()[:, None] + t[None, :]).ravel()           # along every patch, in cells
    v0 = i.ravel()[:, None] + np.zeros_like(t)[None, :]
    x0, y0 = terrain.origin
    e = 1e-7 / 0.5                                           # 1e-7 m in cells
    lines = {"sw-ne diagonal": (u, v0.ravel() + (u - np.floor(u)), (e, -e)),
             "nw-se diagonal": (u, v0.ravel() + 1.0 - (u - np.floor(u)), (e, e)),
             "lower edge": (u, v0.ravel() + e, (0.0, 0.0)), "upper edge": (u, v0.ravel() + 1.0 - e, (0.0, 0.0))}
    for name, (cu, cv, (du, dv)) in lines.items():
        for side in (1.0, -1.0):
            x, y = x0 + 0.5 * (cu + side * du), y0 + 0.5 * (cv + side * dv)
            for surface in ("bilinear", "sw-ne", "nw-se"):
                gx, gy = terrain.ground.gradient_at(x, y, surface)
                assert assert_in_sets(terrain, x, y, gx, gy) == x.size, (name, side, surface)
    # the edges along y too (x just inside a patch's left and right edges)
    for du in (e, 1.0 - e):
        x, y = x0 + 0.5 * (v0.ravel() + du), y0 + 0.5 * u
        for surface in ("bilinear", "sw-ne", "nw-se"):
            assert assert_in_sets(terrain, x, y, *terrain.ground.gradient_at(x, y, surface)) == x.size


def test_dem_triangulations_are_corners_of_the_bilinear_box():
    # one patch: posts z00 = 0, z01 = 1, z10 = 0, z11 = 3 at h = 1 (x along columns):
    # gx on the lower edge 1, on the upper edge 3; gy on the left edge 0, on the right edge 2.
    # bilinear at the centre (u = v = 0.5): (2, 1); "lower" (diagonal 00-11): below it (v < u)
    # the triangle 00, 01, 11: (1, 2); "upper" (diagonal 01-10): below it the triangle 00, 01, 10: (1, 0)
    g = DemGround(np.array([[0.0, 1.0], [0.0, 3.0]]), 1.0, (0.0, 0.0))
    assert np.allclose(g.gradient_at(1.0, 1.0), (2.0, 1.0))
    assert np.allclose(g.gradient_at(1.3, 0.7, "lower"), (1.0, 2.0))
    assert np.allclose(g.gradient_at(0.7, 0.7, "upper"), (1.0, 0.0))
    # beyond the posts (the raster's outer half cell) the gradient of the nearest hull point
    assert np.allclose(g.gradient_at(0.1, 0.1), (1.0, 0.0))


def test_dem_cells_meeting_a_missing_post_are_not_ground():
    z = np.zeros((6, 6))
    z[3, 3] = np.nan
    terrain = Terrain(z, 1.0)   # the raster centred on the posts
    dead = ~np.isfinite(terrain.slope_sets[..., 1])
    # the four patches around post (3, 3) span posts 2-4: cells 2-4 in rows and columns
    expected = np.zeros((6, 6), dtype=bool)
    expected[2:5, 2:5] = True
    assert np.array_equal(dead, expected)
    # a DEM's raster (cells aligned to the patches, 5 x 5): those four patches are cells 2-3
    dem = Terrain.from_heightmap(z, 1.0)
    expected = np.zeros((5, 5), dtype=bool)
    expected[2:4, 2:4] = True
    assert np.array_equal(~np.isfinite(dem.slope_sets[..., 1]), expected)
    assert np.array_equal(~dem.mask, expected)


def test_geotiff_posts_both_triangulations(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import from_origin

    z = dem_like_heights(50, 0.5, seed=9).astype("float32")
    path = tmp_path / "site.tif"
    with rasterio.open(path, "w", driver="GTiff", width=50, height=50, count=1, dtype="float32",
                       crs="EPSG:32633", transform=from_origin(500000.0, 4000025.0, 0.5, 0.5)) as f:
        f.write(z[::-1], 1)   # north-up: row 0 is the northern edge
    terrain = Terrain.load(path)
    assert isinstance(terrain.ground, DemGround) and "between posts" in terrain.ground.describe()
    x, y = random_points(terrain, 20000, 3)
    for surface in ("bilinear", "lower", "upper"):
        assert assert_in_sets(terrain, x, y, *terrain.ground.gradient_at(x, y, surface)) > 19000


# ---- meshes ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["rotated", "offset", "triangulated", "crater"])
def test_mesh_sets_hold_the_face_under_every_point(name, crater):
    if name == "crater":
        terrain = crater
    else:
        mesh = {"rotated": lambda: rotated_ramp(30.0),
                "offset": lambda: offset_ramp(0.05),
                "triangulated": lambda: triangulated_mesh(dem_like_heights(61, 0.4, seed=4), 0.4, seed=1)}[name]()
        terrain = Terrain.from_mesh(mesh, 0.1)
    x, y = random_points(terrain, 30000, 4)
    assert assert_in_sets(terrain, x, y, *terrain.ground.gradient_at(x, y)) > 15000


def test_rotated_ramp_crease_cells_hold_both_faces():
    """Cells on the rotated ramp's foot hold the level face and the 15 deg face: slope range
    [0, 15 deg], one azimuth (level ground has none); the raster's centre plane has only one."""
    terrain = Terrain.from_mesh(rotated_ramp(30.0), 0.1)
    s = terrain.slope_sets
    both = np.isfinite(s[..., 1]) & (s[..., 0] < 1e-9) & (np.abs(s[..., 1] - math.radians(15.0)) < 1e-9)
    assert both.sum() > 100
    assert np.allclose(s[both, 2], s[both, 3])                          # one uphill azimuth
    assert np.allclose(s[both, 2], math.radians(120.0), atol=1e-9)       # +y rotated by 30 deg


def test_cells_not_covered_by_the_mesh_are_not_ground():
    # the rotated square leaves the bounding box's corners uncovered; a cell whose corner is off
    # the mesh has no set, even where its centre is on it
    terrain = Terrain.from_mesh(rotated_ramp(30.0), 0.1)
    dead = terrain.mask & ~np.isfinite(terrain.slope_sets[..., 1])
    assert dead.any()
    i, j = np.argwhere(dead).T
    xc, yc = terrain.cell_centres()
    assert terrain.ground.face_at(xc[j], yc[i]).min() >= 0                # centres on the mesh
    h = terrain.cell_size
    corners = [terrain.ground.face_at(xc[j] + dx * h / 2, yc[i] + dy * h / 2)
               for dx in (-1, 1) for dy in (-1, 1)]
    assert np.all(np.min(corners, axis=0) < 0)                            # a corner off it


def test_face_at_is_the_top_face_the_rasteriser_sees(crater):
    """At 400 points the face face_at finds gives the height the rasteriser computes there (a
    point on a shared edge may get either face: the same height)."""
    g = crater.ground
    x, y = random_points(crater, 400, 8)
    top_z = np.empty(x.size)
    for k in range(x.size):   # a one-cell raster centred on each point
        z, _ = rasterize_triangles(g.tri, g._n, (x[k] - 0.05, y[k] - 0.05), (1, 1), 0.1)
        top_z[k] = z[0, 0]
    f = g.face_at(x, y)
    assert np.array_equal(f >= 0, np.isfinite(top_z))
    n, a = g._n[f], g.tri[f, 0]
    z = a[:, 2] - (n[:, 0] * (x - a[:, 0]) + n[:, 1] * (y - a[:, 1])) / n[:, 2]
    assert np.allclose(z, top_z, atol=1e-9)


def test_mesh_ground_pickles_without_its_index(crater):
    g = crater.ground
    g.face_at([10.0], [10.0])
    copy = pickle.loads(pickle.dumps(g))
    assert copy._index is None
    assert np.array_equal(copy.face_at([3.3, 10.0], [4.4, 10.0]), g.face_at([3.3, 10.0], [4.4, 10.0]))


def test_mesh_ground_drops_vertical_faces():
    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [1, 0, 0], [1, 0, 1]]], dtype=float)
    g = MeshGround(tri)
    assert len(g.tri) == 1


# ---- footprint -------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["mesh", "dem"])
def test_footprint_sets_hold_the_fitted_plane(kind):
    """With a footprint the fitted plane's gradient (the weighted mean over the disc, by
    quadrature on the source) at random points lies in the cell's footprint box."""
    z = dem_like_heights(41, 0.5, seed=6)
    if kind == "mesh":
        terrain = Terrain.from_mesh(triangulated_mesh(z, 0.5, seed=2), 0.25, footprint=(0.8, 0.6))
    else:
        terrain = Terrain.from_heightmap(z, 0.5, footprint=(0.8, 0.6))
    x, y = random_points(terrain, 4000, 7)
    radius = 0.5 * math.hypot(0.8, 0.6)
    gx, gy = terrain.ground.footprint_gradient_at(x, y, radius)
    assert assert_in_sets(terrain, x, y, gx, gy) > 3000


def test_footprint_mean_of_a_plane_is_the_plane(plane_height):
    h = 0.5
    c = (np.arange(20) + 0.5) * h
    gx, gy = np.meshgrid(c, c)
    terrain = Terrain.from_heightmap(plane_height(gx, gy, 9.0, -60.0), h, footprint=(0.7, 0.5))
    g, az = terrain.source_slope(np.array([5.0, 3.3]), np.array([5.0, 6.1]))
    assert np.allclose(g, math.radians(9.0), atol=1e-12) and np.allclose(az, math.radians(-60.0), atol=1e-12)


def test_the_post_raster_fast_path_is_inside_the_general_one():
    """The fast path's quarter rule (three corners per patch) gives boxes inside the general
    path's (four corners), tighter on a rough field; both hold every surface (tests above)."""
    from ompl_slip.ground import Ground

    z = dem_like_heights(80, 0.5, seed=11)
    g = DemGround(z, 0.5, (0.0, 0.0))
    ref = np.random.default_rng(3).uniform(-math.pi, math.pi, z.shape)
    fast = g.cell_sets((0.0, 0.0), z.shape, 0.5, ref)
    slow = Ground.cell_parts(g, (0.0, 0.0), z.shape, 0.5, ref)[0]
    assert np.array_equal(np.isnan(fast[..., 1]), np.isnan(slow[..., 1]))
    ok = np.isfinite(slow[..., 1])
    assert np.all(fast[ok, 1] <= slow[ok, 1] + EPS) and np.all(fast[ok, 0] >= slow[ok, 0] - EPS)
    width_fast, width_slow = fast[ok, 3] - fast[ok, 2], slow[ok, 3] - slow[ok, 2]
    assert np.all(width_fast <= width_slow + EPS) and np.mean(width_fast) < 0.95 * np.mean(width_slow)


# ---- declared DEM surfaces (issue 36) --------------------------------------------------------


@pytest.mark.parametrize("surface", ["any", "bilinear", "sw-ne", "nw-se"])
def test_declared_surface_sets_hold_it_and_are_tighter(surface):
    """A DEM's cells (aligned to the patches, whatever the surface) hold its surface at 20k random
    points ("any": the bilinear patch and both triangulations), and their azimuth intervals are
    much narrower than on the raster centred on the posts (``Terrain(z, h)``: each cell meets four
    patches). Measured on this field: mean widths 100 deg centred on the posts, 37 on the patches
    for "any" and "bilinear" (a whole patch's bilinear gradients are its whole box), 22-23 for
    each triangulation; asserted with slack."""
    z = dem_like_heights(60, 0.5, seed=5)
    on_posts = Terrain(z, 0.5)
    terrain = Terrain.from_heightmap(z, 0.5, surface=surface)
    assert terrain.surface == surface and on_posts.surface == "any"
    assert terrain.shape == (59, 59) and terrain.origin == (0.25, 0.25)   # the posts' hull
    assert surface == "any" or surface in terrain.ground.describe()
    x, y = random_points(terrain, 20000, 2)
    for s in (("bilinear", "sw-ne", "nw-se") if surface == "any" else (surface,)):
        assert assert_in_sets(terrain, x, y, *terrain.ground.gradient_at(x, y, s)) > 19000
    width = lambda t: np.nanmean(t.slope_sets[..., 3] - t.slope_sets[..., 2])   # noqa: E731
    assert width(terrain) < 0.5 * width(on_posts)


@pytest.mark.parametrize("surface", ["sw-ne", "nw-se"])
def test_declared_triangulation_is_the_mesh_of_that_triangulation(surface):
    """A DEM declared as a triangulation has the raster, planes and ground sets of the mesh of that
    triangulation (so it plans as that mesh does), and verification reads the same faces."""
    from ompl_slip.exchange.mesh import heightmap_mesh

    z = dem_like_heights(40, 0.5, seed=8)
    dem = Terrain.from_heightmap(z, 0.5, surface=surface)
    mesh = Terrain.from_mesh(heightmap_mesh(z, 0.5, (0.0, 0.0), diagonal=surface), 0.5)
    assert dem.shape == mesh.shape and dem.origin == mesh.origin
    assert np.allclose(dem.slope_sets, mesh.slope_sets, atol=1e-12, equal_nan=True)
    assert np.allclose(dem.normals, mesh.normals, atol=1e-12, equal_nan=True)
    x, y = random_points(dem, 5000, 4)
    off_diagonal = np.abs(((x - 0.25) % 0.5) - ((y - 0.25) % 0.5)) > 1e-6    # not on a sw-ne edge
    off_diagonal &= np.abs(((x - 0.25) % 0.5) + ((y - 0.25) % 0.5) - 0.5) > 1e-6
    g_dem = np.stack(dem.ground.gradient_at(x, y))[:, off_diagonal]
    g_mesh = np.stack(mesh.ground.gradient_at(x, y))[:, off_diagonal]
    assert np.allclose(g_dem, g_mesh, atol=1e-9)


def test_triangulation_quarters_on_the_post_raster_by_hand():
    """On the raster centred on the posts, a cell holds the triangles that meet its four quarters.
    Posts 3 x 3 at h = 1, z = x^2 (x = 0, 1, 2 columns), plus y on the upper row: the centre cell
    (1, 1) meets four patches. gx on x-edges: lower row (0 -> 1) 1, (1 -> 4) 3; upper row the same;
    gy on y-edges: 1 everywhere (z rises by 1 from row 1 to row 2, 0 from row 0 to 1 -> 0 there).
    So the gradients (gx, gy) of the sw-ne triangles around post (1, 1) are (1 or 3, 0 or 1); the
    set's largest |g| is hypot(3, 1) = 3.1623 -> 72.45 deg, its smallest hypot(1, 0) = 1 -> 45 deg
    (before the hull's chord correction, which only lowers gamma_lo)."""
    x = np.array([0.0, 1.0, 4.0])
    z = np.stack([x, x, x + 1.0])
    g = DemGround(z, 1.0, (0.0, 0.0), "sw-ne")
    s = g.cell_sets((0.0, 0.0), (3, 3), 1.0, np.zeros((3, 3)))[1, 1]
    assert math.degrees(s[1]) == pytest.approx(math.degrees(math.atan(math.hypot(3.0, 1.0))), abs=1e-9)
    assert s[0] <= math.atan(1.0) + EPS
    # the quarter rule is inside the general path (all four patches' both triangles)
    from ompl_slip.ground import Ground

    general = Ground.cell_parts(g, (0.0, 0.0), (3, 3), 1.0, np.zeros((3, 3)))[0][1, 1]
    assert s[1] <= general[1] + EPS and s[0] >= general[0] - EPS and s[3] - s[2] <= general[3] - general[2] + EPS


@pytest.mark.parametrize("surface", ["any", "bilinear", "sw-ne", "nw-se"])
def test_declared_surface_on_the_post_raster_holds_it(surface):
    """A DemGround of any declared surface given to the raster centred on the posts (the quarter
    rule) holds that surface at random points, beyond the posts too, and sits inside the general path."""
    from ompl_slip.ground import Ground

    z = dem_like_heights(50, 0.5, seed=12)
    ground = DemGround(z, 0.5, (0.0, 0.0), surface)
    terrain = Terrain(z, 0.5, ground=ground)
    x, y = random_points(terrain, 20000, 6)
    assert assert_in_sets(terrain, x, y, *ground.gradient_at(x, y)) > 19000
    ref = np.nan_to_num(terrain.uphill_azimuth)
    fast = ground.cell_sets((0.0, 0.0), z.shape, 0.5, ref)
    slow = Ground.cell_parts(ground, (0.0, 0.0), z.shape, 0.5, ref)[0]
    ok = np.isfinite(slow[..., 1])
    assert np.all(fast[ok, 1] <= slow[ok, 1] + EPS)   # |g| is convex: largest at the box's corners
    if surface != "bilinear":   # subsets of the corners (bilinear's quarter adds the box's centre,
        assert np.all(fast[ok, 0] >= slow[ok, 0] - EPS)   # whose chord bound may lie lower: still sound)


def test_surface_errors_name_the_argument(tmp_path):
    from ompl_slip.errors import TerrainError
    from ompl_slip.terrain.scenarios import SCENARIOS_DIR as TERRAINS_DIR

    with pytest.raises(TerrainError, match="surface must be one of 'any', 'bilinear', 'sw-ne', 'nw-se', got 'diag'"):
        Terrain.from_heightmap(np.zeros((4, 4)), 1.0, surface="diag")
    with pytest.raises(TerrainError, match="applies to DEM rasters only"):
        Terrain.load(TERRAINS_DIR / "slope15.ply", surface="sw-ne")
    path = tmp_path / "z.npy"
    np.save(path, dem_like_heights(20, 0.5, seed=1))
    t = Terrain.load(path, cell_size=0.5, surface="nw-se")
    assert t.surface == "nw-se" and t.source == str(path) and t.shape == (19, 19)
    # pickles keep the declared surface
    assert pickle.loads(pickle.dumps(t)).ground.surface == "nw-se"


@pytest.mark.parametrize("surface", ["bilinear", "sw-ne", "nw-se"])
@pytest.mark.parametrize("resolution", [0.1, 0.3])
def test_resampled_declared_surface_holds_it(tmp_path, surface, resolution):
    """A declared DEM resampled finer (0.1 m: cells inside one patch) or across patches (0.3 m):
    every cell is ground and its parts hold the surface; at 0.1 m a triangulation's cell holds
    only the triangles it meets (most hold one: mean azimuth width 0) and the bilinear patch the
    sub-box of the part it covers."""
    path = tmp_path / "z.npy"
    np.save(path, dem_like_heights(24, 0.5, seed=4))
    t = Terrain.load(path, cell_size=0.5, resolution=resolution, surface=surface)
    assert t.surface == surface and not (t.mask & ~np.isfinite(t.slope_sets[..., 1])).any()
    x, y = random_points(t, 20000, 9)
    assert assert_in_sets(t, x, y, *t.ground.gradient_at(x, y)) > 18500   # 0.3 m: the raster's last
    if resolution == 0.1:                                                # 0.2 m are past the posts
        width = t.ground_sets[..., 3] - t.ground_sets[..., 2]
        assert np.nanmean(width) < math.radians(1.0 if surface != "bilinear" else 8.0)
