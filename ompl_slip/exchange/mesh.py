"""Meshes in and out: reading any mesh trimesh loads, rasterising it, writing rasters back as meshes.

- :func:`read_mesh` loads anything trimesh loads (a scene is flattened), checks it, drops
  degenerate faces and turns it so that ``up_axis`` points along +z.
- :func:`rasterize_mesh` finds the highest face over each raster cell centre (vectorised, see
  :mod:`ompl_slip.terrain.rasterize`): heights, and the normal of that face.
- :func:`heightmap_mesh` and :func:`grid_mesh` turn rasters into triangle meshes;
  :func:`write_ply` writes them with float64 vertices.

Every failure is a one-line :class:`~ompl_slip.errors.TerrainError` that names the source.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_slip.errors import TerrainError
from ompl_slip.terrain.loading import DEM_EXTENSIONS, check_path, one_line
from ompl_slip.tolerances import TOL

if TYPE_CHECKING:  # pragma: no cover
    import trimesh

__all__ = [
    "UP_AXES",
    "check_up_facing",
    "describe_source",
    "grid_mesh",
    "heightmap_mesh",
    "mesh_extensions",
    "rasterize_mesh",
    "read_mesh",
    "write_ply",
]

log = logging.getLogger(__name__)

#: Rotations that turn each supported up axis into +z, right-handed.
#: "y" (glTF, Blender exports): +90 deg about x, (x, y, z) -> (x, -z, y), so glTF's forward -z
#: becomes +y. "x": -90 deg about y, (x, y, z) -> (-z, y, x).
UP_AXES: dict[str, NDArray[np.float64]] = {
    "z": np.eye(3),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "x": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
}



def describe_source(source: Any) -> str:
    """Short name of a terrain source for messages and ``Terrain.source``: a path, or a description."""
    if isinstance(source, (str, os.PathLike)):
        return str(source)
    faces = getattr(source, "faces", None)
    if faces is not None:
        return f"<{type(source).__name__} with {len(faces)} faces>"
    return f"<{type(source).__name__}>"


def mesh_extensions() -> tuple[str, ...]:
    """File extensions trimesh can load here (with the dot), sorted."""
    import trimesh

    return tuple(sorted("." + f for f in trimesh.available_formats()))


def read_mesh(source: Any, up_axis: str = "z") -> "trimesh.Trimesh":
    """Load and check a terrain mesh, turned so that ``up_axis`` points along +z.

    Parameters
    ----------
    source : str, os.PathLike, trimesh.Trimesh or trimesh.Scene
        A file trimesh loads (STL, OBJ, PLY, OFF, GLB/glTF, ...) or a mesh object. Scenes are
        flattened into one surface with their node transforms applied. Objects are copied.
    up_axis : {"z", "y", "x"}
        Which of the mesh's axes points up (see :data:`UP_AXES`).

    Returns
    -------
    mesh : trimesh.Trimesh
        Finite vertices, no degenerate faces (those are dropped and logged), z up.

    Raises
    ------
    TerrainError
        Missing or unreadable file, no faces (a point cloud, an empty file), non-finite vertices,
        only degenerate faces, or an unknown ``up_axis``.
    """
    import trimesh

    name = describe_source(source)
    if up_axis not in UP_AXES:
        raise TerrainError(f"{name}: unknown up_axis {up_axis!r}; valid: {', '.join(UP_AXES)}")
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        check_path(path)
        suffix = path.suffix.lower()
        if suffix in DEM_EXTENSIONS:
            raise TerrainError(f"{name}: is a DEM raster, not a mesh; use Terrain.from_dem or Terrain.load")
        if suffix not in mesh_extensions():
            raise TerrainError(
                f"{name}: unknown mesh format {suffix or '(no extension)'!r}; "
                f"valid: {', '.join(mesh_extensions() + DEM_EXTENSIONS)}"
            )
        try:
            loaded = trimesh.load_scene(str(path), process=False)
        except ModuleNotFoundError:
            # trimesh guesses the text encoding of bytes that are not UTF-8 with an optional
            # module: for a mesh file that means the content is neither its binary nor its text form
            raise TerrainError(f"{name}: cannot read as a mesh: the file is corrupt or not a "
                               f"{suffix.lstrip('.').upper()} file (neither its binary nor its text form)") from None
        except FileNotFoundError as exc:
            # the file exists (check_path): trimesh's loader looked for another one, which text
            # glTF does for its buffers and for garbage it took as JSON ("model.gltf")
            raise TerrainError(f"{name}: cannot read as a mesh: the file is corrupt or refers to a "
                               f"file that is missing (trimesh: {one_line(exc)})") from None
        except Exception as exc:  # trimesh raises many types on bad data
            raise TerrainError(f"{name}: cannot read as a mesh ({one_line(exc)})") from None
    elif isinstance(source, (trimesh.Trimesh, trimesh.Scene)):
        loaded = source
    elif isinstance(source, trimesh.PointCloud):
        raise TerrainError(f"{name}: mesh has no faces (a point cloud: triangulate it first)")
    else:
        raise TerrainError(
            f"{name}: expected a file path, trimesh.Trimesh or trimesh.Scene, got {type(source).__name__}"
        )

    if isinstance(loaded, trimesh.Scene):
        geoms = list(loaded.geometry.values())
        if not any(isinstance(g, trimesh.Trimesh) and len(g.faces) > 0 for g in geoms):
            kinds = sorted({type(g).__name__ for g in geoms})
            what = f" (only {', '.join(kinds)}: a point cloud?)" if kinds else " (the file holds no geometry)"
            raise TerrainError(f"{name}: mesh has no faces{what}")
        try:
            mesh = loaded.to_mesh()
        except Exception as exc:
            raise TerrainError(f"{name}: cannot flatten the scene into one mesh ({one_line(exc)})") from None
    else:
        mesh = loaded

    vertices = np.array(mesh.vertices, dtype=np.float64)
    faces = np.array(mesh.faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise TerrainError(f"{name}: mesh has no faces (a point cloud?)")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise TerrainError(f"{name}: faces refer to vertices that do not exist")
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.ravel()] = True
    bad = ~np.isfinite(vertices[used]).all(axis=1)
    if bad.any():
        raise TerrainError(f"{name}: {int(bad.sum())} vertices are not finite (NaN or inf)")
    vertices = vertices @ UP_AXES[up_axis].T

    with np.errstate(over="ignore", invalid="ignore"):     # an overflow is reported just below
        span = np.ptp(vertices[used], axis=0)
    if not np.isfinite(span).all():
        raise TerrainError(f"{name}: coordinates up to {float(np.abs(vertices[used]).max()):.3g} m: their "
                           "differences overflow; not a terrain in metres")
    # degenerate faces in coordinates divided by the extent: no square of a huge coordinate
    # (a 1e300 m triangle) overflows into "degenerate"
    top = float(span.max())
    extent = max(top * float(np.linalg.norm(span / top)) if top > 0.0 else 0.0, TOL.zero)
    tri = vertices[faces] / extent
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    degenerate = area2 <= TOL.degenerate_face_area
    if degenerate.all():
        raise TerrainError(f"{name}: all {len(faces)} faces are degenerate (zero area)")
    if degenerate.any():
        log.info("%s: dropped %d degenerate (zero-area) faces of %d", name, int(degenerate.sum()), len(faces))
        faces = faces[~degenerate]
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False, validate=False)


def _up_facing_fraction(mesh: "trimesh.Trimesh") -> float:
    tri = mesh.triangles
    tri = tri / max(float(np.ptp(tri.reshape(-1, 3), axis=0).max()), TOL.zero)  # a ratio: scale-free
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    return float(np.abs(cross[:, 2]).sum() / area2.sum())


def rasterize_mesh(
    mesh: "trimesh.Trimesh",
    origin: tuple[float, float],
    shape: tuple[int, int],
    cell_size: float,
    name: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Top surface of a mesh at the raster's cell centres: heights and the normals of the faces.

    :func:`ompl_slip.terrain.rasterize.rasterize_triangles` finds, for every cell centre, the highest
    face whose x-y projection covers it (what a downward ray through the centre hits first), in
    float64 and without a ray per cell; the cell takes that face's height at the centre and its
    normal, turned up. Vertical faces have no area seen from above and are left out here; they
    are walls (:attr:`ompl_slip.ground.MeshGround.breaks`: the cells they touch are not traversable).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        z up, as from :func:`read_mesh`.
    origin : (x0, y0), m
    shape : (ny, nx)
    cell_size : float, m
    name : str
        For messages.

    Returns
    -------
    heights : (ny, nx) array, m
        NaN where no face covers the centre (no ground).
    normals : (ny, nx, 3) array
        Unit, ``n_z > 0``; NaN where there is no ground.
    """
    from ompl_slip.terrain.rasterize import rasterize_triangles

    face_normals = np.asarray(mesh.face_normals, dtype=np.float64)
    heights, face = rasterize_triangles(mesh.triangles, face_normals, origin, shape, cell_size)
    hit = face >= 0
    normals = np.full(face.shape + (3,), np.nan)
    n = face_normals[face[hit]]
    normals[hit] = np.where(n[:, 2:3] < 0.0, -n, n)
    log.debug("%s: rasterised %d faces onto %d x %d cells", name, len(face_normals), *face.shape)
    return heights, normals


def check_up_facing(mesh: "trimesh.Trimesh", name: str, up_axis: str) -> None:
    """Raise a TerrainError suggesting another ``up_axis`` if the mesh is (nearly) vertical."""
    frac = _up_facing_fraction(mesh)
    if frac < TOL.min_up_facing_fraction:
        others = [a for a in UP_AXES if a != up_axis]
        raise TerrainError(
            f"{name}: with up_axis={up_axis!r} the mesh is nearly vertical (area-weighted mean |n_z| "
            f"{frac:.3f}); if another axis points up (glTF and Blender exports are Y-up), pass "
            f"up_axis={others[0]!r} or {others[1]!r}"
        )


def grid_mesh(xs: NDArray[np.float64], ys: NDArray[np.float64], z: NDArray[np.float64]) -> "trimesh.Trimesh":
    """Mesh of a full grid of heights ``z[i, j]`` at ``(xs[j], ys[i])``.

    Two triangles per grid square (split along the diagonal from ``(i, j)`` to ``(i+1, j+1)``),
    counter-clockwise seen from above. For building test and example terrains; rasters with holes
    go through :func:`heightmap_mesh`.
    """
    import trimesh

    gx, gy = np.meshgrid(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float))
    vertices = np.column_stack([gx.ravel(), gy.ravel(), np.asarray(z, dtype=float).ravel()])
    idx = np.arange(gx.size).reshape(gx.shape)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    d, c = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False, validate=False)


def heightmap_mesh(
    heights: NDArray[np.float64], cell_size: float, origin: tuple[float, float], diagonal: str = "sw-ne"
) -> "trimesh.Trimesh":
    """Triangle mesh through the cell centres of a height raster.

    One vertex per cell with ground, at its centre; two triangles per 2 x 2 block of cells with
    ground, split along the block's ``diagonal`` ("sw-ne": from its south-west centre (i, j) to
    (i + 1, j + 1); "nw-se": from (i + 1, j) to (i, j + 1)), one where only three have. The mesh
    therefore spans the cell centres: half a cell less than the raster on each side. Faces wind
    counter-clockwise seen from above (normals up).
    """
    if diagonal not in ("sw-ne", "nw-se"):
        raise ValueError(f"diagonal must be 'sw-ne' or 'nw-se', got {diagonal!r}")
    import trimesh

    ny, nx = heights.shape
    mask = np.isfinite(heights)
    index = np.full((ny, nx), -1, dtype=np.int64)
    index[mask] = np.arange(int(mask.sum()))
    xc = origin[0] + (np.arange(nx) + 0.5) * cell_size
    yc = origin[1] + (np.arange(ny) + 0.5) * cell_size
    gx, gy = np.meshgrid(xc, yc)
    vertices = np.column_stack([gx[mask], gy[mask], heights[mask]])
    a, b = index[:-1, :-1], index[:-1, 1:]
    d, c = index[1:, :-1], index[1:, 1:]
    a, b, c, d = (v.ravel() for v in (a, b, c, d))
    faces = []
    full = (a >= 0) & (b >= 0) & (c >= 0) & (d >= 0)
    if diagonal == "sw-ne":
        faces += [np.column_stack([a, b, c])[full], np.column_stack([a, c, d])[full]]
    else:
        faces += [np.column_stack([a, b, d])[full], np.column_stack([b, c, d])[full]]
    # Blocks with exactly one cell missing keep the triangle of the other three.
    for tri, missing in (((b, c, d), a), ((a, c, d), b), ((a, b, d), c), ((a, b, c), d)):
        sel = (missing < 0) & (tri[0] >= 0) & (tri[1] >= 0) & (tri[2] >= 0)
        faces.append(np.column_stack(tri)[sel])
    faces_arr = np.concatenate(faces) if faces else np.zeros((0, 3), dtype=np.int64)
    return trimesh.Trimesh(vertices=vertices, faces=faces_arr, process=False, validate=False)


def write_ply(mesh: "trimesh.Trimesh", path: str | os.PathLike[str]) -> None:
    """Write a mesh as binary little-endian PLY with float64 vertices.

    trimesh writes PLY vertices as float32, which rounds heights to about 1e-7 of their size and
    georeferenced coordinates (UTM eastings of 5e5 m) to centimetres; this keeps them exact.
    """
    vertices = np.ascontiguousarray(mesh.vertices, dtype="<f8")
    faces = np.asarray(mesh.faces, dtype="<i4")
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(vertices)}\n"
        "property double x\nproperty double y\nproperty double z\n"
        f"element face {len(faces)}\n"
        "property list uchar int vertex_indices\nend_header\n"
    ).encode("ascii")
    face_records = np.empty(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    face_records["n"] = 3
    face_records["v"] = faces
    with open(path, "wb") as f:
        f.write(header)
        f.write(vertices.tobytes())
        f.write(face_records.tobytes())


