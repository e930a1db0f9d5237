"""ompl_slip.terrain.rasterize: the vectorised top-surface rasteriser, against trimesh's ray casting."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_slip.exchange.mesh import read_mesh
from ompl_slip.terrain.rasterize import rasterize_triangles
from ompl_slip.terrain.scenarios import load_scenario, scenario_names
from ompl_slip.terrain.loading import raster_geometry
from ompl_slip.tolerances import TOL


def _ray_cast_reference(mesh, origin, shape, h):
    """The independent reference: one downward ray per cell centre through trimesh's ray API
    (rtree backend, every hit), the rule the package used before the rasteriser. Returns the top
    height per cell (NaN on a miss) and, per cell, the set of faces hit within 1e-9 m of it."""
    from trimesh.ray.ray_triangle import ray_triangle_id

    ny, nx = shape
    xc = origin[0] + (np.arange(nx) + 0.5) * h
    yc = origin[1] + (np.arange(ny) + 0.5) * h
    gx, gy = np.meshgrid(xc, yc)
    top = float(mesh.bounds[1, 2]) + 1.0
    o = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, top)])
    d = np.tile([0.0, 0.0, -1.0], (gx.size, 1))
    tri, ray, _ = ray_triangle_id(mesh.triangles, o, d, triangles_normal=mesh.face_normals, multiple_hits=True)
    n = mesh.face_normals[tri]
    n = np.where(n[:, 2:3] < 0, -n, n)
    p0 = mesh.vertices[mesh.faces[tri, 0]]
    z = p0[:, 2] - (n[:, 0] * (o[ray, 0] - p0[:, 0]) + n[:, 1] * (o[ray, 1] - p0[:, 1])) / n[:, 2]
    heights = np.full(gx.size, -np.inf)
    np.maximum.at(heights, ray, z)
    tied: dict[int, set[int]] = {}
    near = z >= heights[ray] - TOL.terrain_height
    for r, f in zip(ray[near], tri[near]):
        tied.setdefault(int(r), set()).add(int(f))
    heights[np.isinf(heights)] = np.nan
    return heights.reshape(shape), tied


@pytest.mark.parametrize("shift, share", [((0.0, 0.0), 0.5), ((0.0137, 0.0291), 0.99)])
@pytest.mark.parametrize("name", scenario_names())
def test_equals_ray_casting_on_every_shipped_terrain(name, shift, share):
    # shift 0: the scenario's own raster, where the grid diagonals of the curved terrains pass
    # through half the cell centres; shifted by (0.0137, 0.0291) m, almost no centre lies on an edge.
    scenario = load_scenario(name)
    mesh = read_mesh(scenario.terrain_file)
    h = scenario.resolution
    lo, hi = mesh.bounds
    origin, shape = raster_geometry((lo[0] + shift[0], lo[1] + shift[1]), (hi[0], hi[1]), h, name)
    ref, tied = _ray_cast_reference(mesh, origin, shape, h)
    heights, face = rasterize_triangles(mesh.triangles, mesh.face_normals, origin, shape, h)

    np.testing.assert_array_equal(np.isnan(heights), np.isnan(ref))  # same holes (none here)
    np.testing.assert_allclose(heights, ref, atol=TOL.terrain_height, rtol=0)
    # Where one face alone is under the centre, it is the face the ray hit; where several meet at
    # the centre (a shared edge or vertex: the diagonals of the grid pass through cell centres),
    # the face chosen is one of them.
    flat = face.ravel()
    unambiguous = [r for r, faces in tied.items() if len(faces) == 1]
    assert len(unambiguous) >= share * flat.size  # the comparison is not vacuous
    assert all(flat[r] in faces for r, faces in tied.items())
    assert all(flat[r] == next(iter(tied[r])) for r in unambiguous)


def test_one_triangle_by_hand():
    # Triangle (0,0,1), (4,0,1), (0,4,5) on 1 m cells from (0, 0): the plane z = 1 + y. Centres
    # (j + 0.5, i + 0.5) are inside where x + y <= 4: (0.5,0.5) .. (0.5,3.5) in column 0 (4
    # cells), 3 in column 1, 2 in column 2, 1 in column 3 (3.5 + 0.5 = 4: on the edge, inside).
    tri = np.array([[[0.0, 0.0, 1.0], [4.0, 0.0, 1.0], [0.0, 4.0, 5.0]]])
    normal = np.cross(tri[0, 1] - tri[0, 0], tri[0, 2] - tri[0, 0])
    heights, face = rasterize_triangles(tri, (normal / np.linalg.norm(normal))[None], (0.0, 0.0), (4, 4), 1.0)
    expected_inside = np.array([[1, 1, 1, 1], [1, 1, 1, 0], [1, 1, 0, 0], [1, 0, 0, 0]], dtype=bool)
    np.testing.assert_array_equal(face >= 0, expected_inside)
    yc = np.arange(4) + 0.5
    np.testing.assert_allclose(heights[expected_inside], np.broadcast_to((1.0 + yc)[:, None], (4, 4))[expected_inside])


def test_highest_face_wins_vertical_faces_are_ignored_and_chunking_does_not_matter():
    # Two horizontal squares (z = 0 over [0, 4]^2 and z = 2 over [1, 3]^2, each two triangles)
    # and a vertical wall: the inner cells take z = 2, the others 0; the wall covers nothing.
    def square(x0, x1, z):
        a, b, c, d = (x0, x0, z), (x1, x0, z), (x1, x1, z), (x0, x1, z)
        return [[a, b, c], [a, c, d]]

    wall = [[(2.0, 0.0, 0.0), (2.0, 4.0, 0.0), (2.0, 4.0, 3.0)]]
    tri = np.array(square(0.0, 4.0, 0.0) + square(1.0, 3.0, 2.0) + wall)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    heights, face = rasterize_triangles(tri, normals, (0.0, 0.0), (8, 8), 0.5)
    inner = np.zeros((8, 8), dtype=bool)
    inner[2:6, 2:6] = True
    np.testing.assert_array_equal(heights, np.where(inner, 2.0, 0.0))
    assert set(np.unique(face[inner])) <= {2, 3} and set(np.unique(face[~inner])) <= {0, 1}
    small_chunks = rasterize_triangles(tri, normals, (0.0, 0.0), (8, 8), 0.5, chunk=7)
    np.testing.assert_array_equal(small_chunks[0], heights)
    np.testing.assert_array_equal(small_chunks[1], face)  # ties resolve to the lowest face index


def test_cells_no_face_covers_are_holes():
    tri = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    heights, face = rasterize_triangles(tri, np.array([[0.0, 0.0, 1.0]]), (0.0, 0.0), (4, 4), 0.5)
    assert face[0, 0] == 0 and heights[0, 0] == 0.0  # centre (0.25, 0.25) is inside
    assert np.isnan(heights[1:, 1:]).all() and (face[1:, 1:] == -1).all()
