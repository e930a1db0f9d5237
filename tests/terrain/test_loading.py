"""Terrain files: every mesh format, scenes, DEMs (.npy, GeoTIFF), export, scenarios, bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from ompl_slip import Terrain, TerrainError, UnknownNameError
from ompl_slip.terrain.scenarios import load_scenario, scenario_names
from ompl_slip.tolerances import TOL

DEG = math.pi / 180.0

# ------------------------------------------------------------------------------------------
# mesh formats


@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "off", "glb", "gltf"])
def test_every_mesh_format_round_trips(tmp_path, ext, plane_mesh, plane_height):
    path = tmp_path / f"plane.{ext}"
    data = plane_mesh(8.0, -30.0).export(file_type=ext)  # trimesh's own writer
    files = data if isinstance(data, dict) else {path.name: data}  # glTF: model.gltf plus buffers
    for name, blob in files.items():
        target = path if name.endswith(".gltf") else tmp_path / name
        target.write_bytes(blob if isinstance(blob, bytes) else blob.encode())
    for t in (Terrain.from_mesh(path, 0.1), Terrain.load(path, 0.1)):
        assert t.source == str(path)
        assert t.shape == (40, 40) and t.mask.all()
        # STL and GLB store float32 vertices: slopes still within 0.05 deg
        np.testing.assert_allclose(t.slope_magnitude, 8 * DEG, atol=TOL.terrain_slope)
        assert t.height(2.0, 3.0) == pytest.approx(plane_height(2.0, 3.0, 8.0, -30.0), abs=1e-5)


def test_scene_is_flattened_with_node_transforms(tmp_path, plane_mesh):
    scene = trimesh.Scene()
    scene.add_geometry(plane_mesh(0.0, 0.0, size=2.0), node_name="a")
    moved = np.eye(4)
    moved[:3, 3] = [3.0, 0.0, 0.5]  # second tile 3 m along x, 0.5 m up
    scene.add_geometry(plane_mesh(0.0, 0.0, size=2.0), node_name="b", transform=moved)
    scene.export(tmp_path / "tiles.glb")
    t = Terrain.from_mesh(tmp_path / "tiles.glb", 0.1)
    assert t.bounds == pytest.approx((0.0, 0.0, 5.0, 2.0))
    assert t.height(1.0, 1.0) == 0.0 and t.height(4.0, 1.0) == pytest.approx(0.5)
    assert not t.contains(2.5, 1.0)  # the gap between the tiles is no ground
    t2 = Terrain.from_mesh(scene, 0.1)  # a Scene object too
    np.testing.assert_array_equal(t2.mask, t.mask)


def test_trimesh_object_is_not_modified_and_is_described(plane_mesh):
    m = plane_mesh(5.0, 0.0)
    m.vertices = m.vertices[:, [0, 2, 1]] * [1, 1, -1]  # the plane, Y-up
    v, f = m.vertices.copy(), m.faces.copy()
    t = Terrain.from_mesh(m, 0.1, up_axis="y")  # rotates a copy
    np.testing.assert_array_equal(m.vertices, v)
    np.testing.assert_array_equal(m.faces, f)
    assert t.source == "<Trimesh with 32 faces>"
    np.testing.assert_allclose(t.slope_magnitude, 5 * DEG, atol=TOL.terrain_slope)


def test_a_few_degenerate_faces_are_dropped_and_logged(caplog, plane_mesh):
    m = plane_mesh(10.0, 0.0)
    faces = np.vstack([m.faces, [[0, 0, 1], [2, 2, 2]]])
    with caplog.at_level("INFO", logger="ompl_slip"):
        t = Terrain.from_mesh(trimesh.Trimesh(m.vertices, faces, process=False), 0.1)
    assert "dropped 2 degenerate" in caplog.text
    np.testing.assert_allclose(t.slope_magnitude, 10 * DEG, atol=TOL.terrain_slope)


# ------------------------------------------------------------------------------------------
# DEMs


def test_npy_dem(tmp_path, plane_height):
    h, x0, y0 = 0.5, 100.0, -20.0
    xc = x0 + (np.arange(30) + 0.5) * h
    yc = y0 + (np.arange(20) + 0.5) * h
    z = plane_height(xc[None, :], yc[:, None], 7.0, 120.0)
    np.save(tmp_path / "dem.npy", z)
    for t in (
        Terrain.from_dem(tmp_path / "dem.npy", cell_size=h, origin=(x0, y0)),
        Terrain.load(tmp_path / "dem.npy", cell_size=h, origin=(x0, y0)),
    ):
        # cells aligned to the patches: from the first post x0 + h / 2 = 100.25 to the last,
        # 100 + 29.5 h = 114.75; y from -20 + h / 2 = -19.75 to -20 + 19.5 h = -10.25
        assert t.bounds == (100.25, -19.75, 114.75, -10.25) and t.shape == (19, 29)
        np.testing.assert_allclose(t.slope_magnitude, 7 * DEG, atol=1e-12)
        assert t.height(107.3, -12.2) == pytest.approx(plane_height(107.3, -12.2, 7.0, 120.0), abs=TOL.terrain_height)
    with pytest.raises(TerrainError, match=r"dem\.npy: a \.npy DEM carries no cell size; pass cell_size"):
        Terrain.from_dem(tmp_path / "dem.npy")


# ------------------------------------------------------------------------------------------
# export


@pytest.mark.parametrize("ext", ["ply", "obj", "stl", "glb"])
def test_export_round_trip(tmp_path, ext):
    h = 0.2
    xc = (np.arange(25) + 0.5) * h
    yc = (np.arange(20) + 0.5) * h
    z = 0.3 * np.sin(xc[None, :]) * np.cos(yc[:, None]) + 0.1 * xc[None, :]
    z[5, 7] = np.nan
    t = Terrain.from_heightmap(z, h)
    path = tmp_path / f"dem.{ext}"
    t.export(path)
    m = trimesh.load_mesh(path, process=False)
    exact = ext == "ply"  # float64 vertices
    if ext in ("ply", "obj"):  # one vertex per post with ground: 20 x 25 - 1
        assert len(m.vertices) == 499
    back = Terrain.from_mesh(path, h)
    # the mesh spans the posts, as the DEM's raster does (one cell less per axis than posts,
    # from the first post): the same raster
    assert back.shape == t.shape == (19, 24) and back.origin == pytest.approx(t.origin) == (h / 2, h / 2)
    gx, gy = np.meshgrid(xc, yc)
    ok = np.isfinite(z) & (gx > xc[0]) & (gy > yc[0]) & (gx < xc[-1]) & (gy < yc[-1])  # not on the mesh's edge
    ok &= np.hypot(gx - xc[7], gy - yc[5]) > 1.5 * h  # nor on the hole's rim
    vals = back.height(gx[ok], gy[ok])  # at the old centres = the mesh's vertices
    # a vertex is exact on the faces that contain it; the cell's face may be the neighbour one
    np.testing.assert_allclose(vals, z[ok], atol=0.02)
    if exact:
        v = m.vertices
        np.testing.assert_array_equal(np.sort(v[:, 2]), np.sort(z[np.isfinite(z)]))
    with pytest.raises(TerrainError, match=r"dem\.xyz1: unknown mesh format '\.xyz1'"):
        t.export(tmp_path / "dem.xyz1")


def test_plane_dem_to_mesh_and_back_is_exact(tmp_path, plane_height):
    h = 0.25
    xc = (np.arange(16) + 0.5) * h
    z = np.tile(plane_height(xc, 0.0, 11.0, 0.0), (12, 1))
    Terrain.from_heightmap(z, h).export(tmp_path / "p.ply")
    back = Terrain.load(tmp_path / "p.ply", resolution=h)
    np.testing.assert_allclose(back.slope_magnitude, 11 * DEG, atol=TOL.terrain_slope)
    assert back.height(2.0, 1.5) == pytest.approx(plane_height(2.0, 1.5, 11.0, 0.0), abs=TOL.terrain_height)


def test_load_resamples_a_dem_to_another_resolution(tmp_path, plane_height):
    xc = (np.arange(40) + 0.5) * 0.5
    np.save(tmp_path / "d.npy", np.tile(plane_height(xc, 0.0, 9.0, 0.0), (30, 1)))
    t = Terrain.load(tmp_path / "d.npy", resolution=0.25, cell_size=0.5)
    assert t.cell_size == 0.25 and t.source == str(tmp_path / "d.npy")
    np.testing.assert_allclose(t.slope_magnitude, 9 * DEG, atol=TOL.terrain_slope)


# ------------------------------------------------------------------------------------------
# scenarios


def test_scenarios_file_and_loader(terrains_dir, request):
    doc = json.loads((terrains_dir / "scenarios.json").read_text())
    names = [s["name"] for s in doc["scenarios"]]
    assert names == list(scenario_names()) and {"slope15", "cross_slope", "crater", "rough"} <= set(names)
    s = load_scenario("slope15")
    assert s.start == (10.0, 3.0, 90.0) and s.goal == (10.0, 17.0)
    assert s.start_yaw == pytest.approx(math.pi / 2) and s.goal_tolerance == 0.5 and s.resolution == 0.1
    assert s.terrain_file == terrains_dir / "slope15.ply" and s.terrain_file.stat().st_size < 5e6
    for name in names:
        sc = load_scenario(name)
        t = request.getfixturevalue(name)  # built by sc.terrain() in conftest.py
        assert t.source == str(sc.terrain_file)
        assert t.contains(*sc.start[:2]) and t.contains(*sc.goal)
        assert sc.terrain_file.stat().st_size < 5e6
    with pytest.raises(UnknownNameError, match=r"unknown scenario 'nope'; valid: slope15, cross_slope"):
        load_scenario("nope")


def test_scenarios_missing_folder(tmp_path):
    with pytest.raises(TerrainError, match=r"scenarios\.json: no such file"):
        load_scenario("slope15", directory=tmp_path)


# ------------------------------------------------------------------------------------------
# bad input: one line, names the file and the problem


def _bad(tmp_path, name, data: bytes):
    p = tmp_path / name
    p.write_bytes(data)
    return p


def test_bad_files(tmp_path, plane_mesh):
    cases = []
    cases.append((tmp_path / "missing.stl", r"missing\.stl: no such file"))
    cases.append((_bad(tmp_path, "random.stl", np.random.default_rng(0).bytes(3000)), r"random\.stl: cannot read as a mesh"))
    ply = trimesh.util.concatenate([plane_mesh(5, 0)]).export(file_type="ply")
    cases.append((_bad(tmp_path, "truncated.ply", ply[: len(ply) // 2]), r"truncated\.ply: cannot read as a mesh"))
    pc = trimesh.PointCloud(np.random.default_rng(1).random((20, 3))).export(file_type="ply")
    cases.append((_bad(tmp_path, "cloud.ply", pc), r"cloud\.ply: mesh has no faces \(only PointCloud: a point cloud\?\)"))
    cases.append((_bad(tmp_path, "empty.obj", b""), r"empty\.obj: mesh has no faces"))
    cases.append((_bad(tmp_path, "nan.obj", b"v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n"), r"nan\.obj: 1 vertices are not finite"))
    cases.append((_bad(tmp_path, "flat.obj", b"v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\nf 1 1 2\n"), r"flat\.obj: all 2 faces are degenerate"))
    cases.append((_bad(tmp_path, "tiny.obj", b"v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 3\n"), r"tiny\.obj: mesh spans 0\.05 m x 0\.05 m in x-y, smaller than one raster cell"))
    cases.append((_bad(tmp_path, "terrain.xyz1", b"1 2 3\n"), r"terrain\.xyz1: unknown mesh format '\.xyz1'; valid: .*\.ply.*\.tif"))
    cases.append((_bad(tmp_path, "bad.npy", b"not numpy"), r"bad\.npy: cannot read as a \.npy array"))
    cases.append((tmp_path, r"is a directory"))
    for path, match in cases:
        with pytest.raises(TerrainError, match=match) as info:
            Terrain.load(path, cell_size=1.0) if str(path).endswith(".npy") else Terrain.load(path)
        msg = str(info.value)
        assert "\n" not in msg and str(path) in msg, msg
        assert "ModuleNotFoundError" not in msg, msg  # trimesh's optional encoding guesser
        err = info.value  # no chained traceback from inside trimesh
        assert err.__cause__ is None and (err.__context__ is None or err.__suppress_context__)


def test_bad_mesh_arguments(tmp_path, plane_mesh):
    plane = plane_mesh(5.0, 0.0)
    plane.export(tmp_path / "p.ply")
    p = tmp_path / "p.ply"
    for res in (0.0, -0.1, math.nan, math.inf, "0.1", True, None):
        with pytest.raises(TerrainError, match=r"p\.ply: resolution must be a positive finite number of metres"):
            Terrain.from_mesh(p, res)
    with pytest.raises(TerrainError, match=r"p\.ply: resolution 1e-06 m over 4 m x 4 m would make a raster of 4000000 x 4000000 = 16,000,000,000,000 cells, which needs ~[\d.]+ PB of memory to build and plan on, more than max_cells=16,777,216 \(~[\d.]+ GB\); use a coarser resolution, a window \(bounds=\.\.\., --bounds\) or raise max_cells"):
        Terrain.from_mesh(p, 1e-6)
    with pytest.raises(TerrainError, match=r"p\.ply: unknown up_axis 'w'; valid: z, y, x"):
        Terrain.from_mesh(p, up_axis="w")
    with pytest.raises(TerrainError, match=r"expected a file path, trimesh\.Trimesh or trimesh\.Scene, got int"):
        Terrain.from_mesh(42)
    with pytest.raises(TerrainError, match=r"<PointCloud>: mesh has no faces \(a point cloud"):
        Terrain.from_mesh(trimesh.PointCloud(np.random.default_rng(0).random((10, 3))))
    with pytest.raises(TerrainError, match=r"<Trimesh with 0 faces>: mesh has no faces"):
        Terrain.from_mesh(trimesh.Trimesh(np.zeros((3, 3)), np.zeros((0, 3), dtype=int), process=False))
    wall = trimesh.Trimesh([[0, 0, 0], [4, 0, 0], [0, 0, 3]], [[0, 1, 2]], process=False)
    with pytest.raises(TerrainError, match=r"nearly vertical .*pass up_axis='y' or 'x'"):
        Terrain.from_mesh(wall)
    with pytest.raises(TerrainError, match=r"cell_size and origin apply to DEM rasters only"):
        Terrain.load(p, cell_size=0.1)
    np.save(tmp_path / "d.npy", np.zeros((3, 3)))
    with pytest.raises(TerrainError, match=r"d\.npy: up_axis='y' does not apply to a DEM raster"):
        Terrain.load(tmp_path / "d.npy", up_axis="y", cell_size=1.0)


@pytest.mark.parametrize(
    "z, cell, match",
    [
        (np.zeros(5), 1.0, r"heights must be a non-empty 2-D array \(ny, nx\), got shape \(5,\)"),
        (np.zeros((2, 2, 2)), 1.0, r"got shape \(2, 2, 2\)"),
        (np.zeros((0, 3)), 1.0, r"got shape \(0, 3\)"),
        (np.full((3, 3), np.nan), 1.0, r"heights are all NaN: no ground"),
        (np.array([[0.0, np.inf]]), 1.0, r"heights contain inf; use NaN to mark holes"),
        ([["a", "b"]], 1.0, r"heights must be a 2-D array of numbers"),
        (np.zeros((3, 3)), 0.0, r"cell_size must be a positive finite number of metres, got 0\.0"),
        (np.zeros((3, 3)), -1.0, r"cell_size must be a positive finite number of metres, got -1\.0"),
        (np.zeros((3, 3)), math.nan, r"cell_size must be a positive finite number of metres, got nan"),
        (np.zeros((3, 3)), None, r"cell_size must be a positive finite number of metres, got None"),
        # DEM posts: the cells are the patches between four of them
        (np.zeros((1, 5)), 1.0, r"1 x 5 posts; a DEM needs at least 2 x 2 posts to have ground between them"),
        (np.array([[0.0, 1.0], [np.nan, 2.0]]), 1.0, r"no ground: every patch between four posts has a missing post"),
    ],
)
def test_bad_heightmaps(z, cell, match):
    with pytest.raises(TerrainError, match=match):
        Terrain.from_heightmap(z, cell)


def test_bad_origin():
    with pytest.raises(TerrainError, match=r"origin must be \(x0, y0\) in metres"):
        Terrain.from_heightmap(np.zeros((3, 3)), 1.0, origin=(1.0,))
    with pytest.raises(TerrainError, match=r"origin must be finite"):
        Terrain.from_heightmap(np.zeros((3, 3)), 1.0, origin=(math.nan, 0.0))


def test_mesh_window_by_bounds(plane_mesh, plane_height):
    mesh = plane_mesh(8.0, 30.0, size=4.0)
    part = Terrain.from_mesh(mesh, 0.1, bounds=(1.0, 2.0, 2.5, 3.0))  # 15 x 10 cells of 0.1 m
    assert part.shape == (10, 15) and part.origin == (1.0, 2.0)
    assert part.height(1.73, 2.41) == pytest.approx(plane_height(1.73, 2.41, 8.0, 30.0), abs=TOL.terrain_height)
    clipped = Terrain.from_mesh(mesh, 0.5, bounds=(-10.0, -10.0, 1.0, 1.0))  # clipped to the mesh
    assert clipped.shape == (2, 2) and clipped.origin == (0.0, 0.0)
    with pytest.raises(TerrainError, match=r"window \(5, 5, 6, 6\) is outside the mesh, which covers \(0, 0, 4, 4\) m"):
        Terrain.from_mesh(mesh, 0.1, bounds=(5.0, 5.0, 6.0, 6.0))
    with pytest.raises(TerrainError, match=r"empty window: bounds \(1, 1, 0, 2\) need xmax > xmin"):
        Terrain.from_mesh(mesh, 0.1, bounds=(1.0, 1.0, 0.0, 2.0))


# ---- messages that said the wrong thing (issue 13.8) ---------------------------------------------


def test_misleading_file_messages(tmp_path):
    from ompl_slip.exchange.mesh import read_mesh

    loop = tmp_path / "loop.ply"
    loop.symlink_to(loop)
    with pytest.raises(TerrainError, match=r"loop\.ply: cannot open: Too many levels of symbolic links"):
        Terrain.load(loop)
    garbage = tmp_path / "garbage.gltf"   # trimesh then looks for "model.gltf"
    garbage.write_text("this is not glTF")
    with pytest.raises(TerrainError, match=r"garbage\.gltf: cannot read as a mesh: the file is corrupt or "
                                           r"refers to a file that is missing"):
        Terrain.load(garbage)
    # a 1e300 m right triangle has area 5e599 m^2, not zero: the check works in units of its extent
    big = trimesh.Trimesh(vertices=[[0, 0, 0], [1e300, 0, 0], [0, 1e300, 0]], faces=[[0, 1, 2]], process=False)
    assert len(read_mesh(big).faces) == 1
    with pytest.raises(TerrainError, match=r"cells, which needs more of memory"):   # not an OverflowError
        Terrain.from_mesh(big, 0.1)
    huge = trimesh.Trimesh(vertices=[[0, 0, 0], [1e308, 0, 0], [-1e308, 1, 0]], faces=[[0, 1, 2]], process=False)
    with pytest.raises(TerrainError, match="coordinates up to 1e\\+308 m: their differences overflow"):
        read_mesh(huge)


def test_heightmap_memory_guard():
    # memory_needed = 15e6 + 1030 * 400 bytes = 15.4 MB for 400 cells; 15.1 MB for max_cells = 100.
    with pytest.raises(TerrainError, match=r"heightmap: the heightmap has 20 x 20 = 400 cells, which needs ~15\.4 MB "
                       r"of memory to build and plan on, more than max_cells=100 \(~15\.1 MB\); use a coarser "
                       r"resolution or raise max_cells"):
        Terrain.from_heightmap(np.zeros((20, 20)), 1.0, max_cells=100)
