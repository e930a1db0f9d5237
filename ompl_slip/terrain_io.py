"""Reading terrains from files and writing them back: meshes, DEM rasters, shipped scenarios.

Everything that touches trimesh, tifffile or the file system lives here, and every failure is
turned into a one-line :class:`~ompl_slip.errors.TerrainError` that names the file and the
problem. :class:`ompl_slip.Terrain` calls these functions; users normally go through it.

- :func:`read_mesh` loads anything trimesh loads (a scene is flattened), checks it, drops
  degenerate faces and turns it so that ``up_axis`` points along +z.
- :func:`rasterize_mesh` casts one downward ray per raster cell centre (trimesh's ray API,
  rtree backend) and keeps the highest hit: heights, and the normal of the face hit.
- :func:`read_dem` reads a ``.npy`` array or a GeoTIFF (through tifffile, the ``geotiff`` extra).
- :func:`heightmap_mesh` turns a raster into a triangle mesh for export.
- :func:`load_scenario` reads ``terrains/scenarios.json``: the shipped terrains with their start,
  goal and goal tolerance.
"""

from __future__ import annotations

import json
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_slip.errors import TerrainError, unknown_name
from ompl_slip.raster import BYTES_PER_CELL
from ompl_slip.tolerances import TOL

if TYPE_CHECKING:  # pragma: no cover
    import trimesh

    from ompl_slip.terrain import Terrain

__all__ = [
    "DEFAULT_MAX_CELLS",
    "DEM_EXTENSIONS",
    "TERRAINS_DIR",
    "UP_AXES",
    "Scenario",
    "describe_source",
    "grid_mesh",
    "heightmap_mesh",
    "load_scenario",
    "mesh_extensions",
    "raster_geometry",
    "rasterize_mesh",
    "read_dem",
    "read_mesh",
    "scenario_names",
    "write_ply",
]

log = logging.getLogger(__name__)

#: The repository's ``terrains/`` folder (found next to the package in a checkout).
TERRAINS_DIR = Path(__file__).resolve().parent.parent / "terrains"

#: File extensions read as DEM rasters by :func:`read_dem`; everything else is a mesh.
DEM_EXTENSIONS = (".npy", ".tif", ".tiff")

#: Largest raster :func:`raster_geometry` agrees to build, cells (4096 x 4096, about 2.6 GB).
DEFAULT_MAX_CELLS = 4096 * 4096

#: Rotations that turn each supported up axis into +z, right-handed.
#: "y" (glTF, Blender exports): +90 deg about x, (x, y, z) -> (x, -z, y), so glTF's forward -z
#: becomes +y. "x": -90 deg about y, (x, y, z) -> (-z, y, x).
UP_AXES: dict[str, NDArray[np.float64]] = {
    "z": np.eye(3),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "x": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
}


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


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


def _check_path(path: Path) -> None:
    if not path.exists():
        raise TerrainError(f"{path}: no such file")
    if path.is_dir():
        raise TerrainError(f"{path}: is a directory, not a terrain file")


# --------------------------------------------------------------------------------------------
# meshes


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
        _check_path(path)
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
        except Exception as exc:  # trimesh raises many types on bad data
            raise TerrainError(f"{name}: cannot read as a mesh ({_one_line(exc)})") from None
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
            raise TerrainError(f"{name}: cannot flatten the scene into one mesh ({_one_line(exc)})") from None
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

    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    extent = float(np.linalg.norm(np.ptp(vertices[used], axis=0)))
    degenerate = area2 <= TOL.degenerate_face_area * max(extent, TOL.zero) ** 2
    if degenerate.all():
        raise TerrainError(f"{name}: all {len(faces)} faces are degenerate (zero area)")
    if degenerate.any():
        log.info("%s: dropped %d degenerate (zero-area) faces of %d", name, int(degenerate.sum()), len(faces))
        faces = faces[~degenerate]
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False, validate=False)


def _up_facing_fraction(mesh: "trimesh.Trimesh") -> float:
    tri = mesh.triangles
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    return float(np.abs(cross[:, 2]).sum() / area2.sum())


def raster_geometry(
    xy_min: tuple[float, float],
    xy_max: tuple[float, float],
    resolution: float,
    name: str,
    max_cells: int = DEFAULT_MAX_CELLS,
) -> tuple[tuple[float, float], tuple[int, int]]:
    """Origin and shape of the raster of cell size ``resolution`` that covers a rectangle.

    The raster starts at ``xy_min`` and has ``ceil(extent / resolution)`` cells along each axis
    (less ``TOL.terrain_grid_snap`` cells of slack, so 20 m at 0.1 m is 200 cells).

    Raises
    ------
    TerrainError
        ``resolution`` not a positive finite number; a rectangle smaller than one cell; a raster
        of more than ``max_cells`` cells (the message gives its size in cells and bytes).
    """
    if isinstance(resolution, bool) or not isinstance(resolution, (int, float, np.floating, np.integer)) or not (
        math.isfinite(resolution) and resolution > 0
    ):
        raise TerrainError(f"{name}: resolution must be a positive finite number of metres, got {resolution!r}")
    ex, ey = xy_max[0] - xy_min[0], xy_max[1] - xy_min[1]
    if ex < resolution or ey < resolution:
        raise TerrainError(
            f"{name}: mesh spans {ex:.6g} m x {ey:.6g} m in x-y, smaller than one raster cell "
            f"(resolution {resolution:g} m); use a finer resolution"
        )
    counts = []
    for e in (ey, ex):
        q = e / resolution
        counts.append(max(1, math.ceil(q - TOL.terrain_grid_snap)))
    ny, nx = counts
    cells = nx * ny
    if cells > max_cells:
        raise TerrainError(
            f"{name}: resolution {resolution:g} m over {ex:.6g} m x {ey:.6g} m would make a raster of "
            f"{ny} x {nx} = {cells:,} cells (~{_human_bytes(cells * BYTES_PER_CELL)}), more than "
            f"max_cells={max_cells:,} (~{_human_bytes(max_cells * BYTES_PER_CELL)}); "
            f"use a coarser resolution or raise max_cells"
        )
    return (float(xy_min[0]), float(xy_min[1])), (ny, nx)


def _human_bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000.0 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} PB"  # pragma: no cover


def rasterize_mesh(
    mesh: "trimesh.Trimesh",
    origin: tuple[float, float],
    shape: tuple[int, int],
    cell_size: float,
    name: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Top surface of a mesh at the raster's cell centres, by downward ray casting.

    One ray per cell centre, cast down from above the mesh with trimesh's ray API
    (``ray_triangle_id``, the rtree backend; embreex casts in float32 and is not used). Of all the faces a ray hits, the highest
    hit wins, so overhangs give their top surface. Vertical faces (``|n_z|`` below ``TOL.zero``)
    are left out: they have no area seen from above. The height is recomputed in float64 on the
    plane of the face hit, and the cell takes that face's normal.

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
        NaN where the ray missed (no ground).
    normals : (ny, nx, 3) array
        Unit, ``n_z > 0``; NaN where the ray missed.
    """
    import trimesh
    from trimesh.ray.ray_triangle import ray_triangle_id

    ny, nx = shape
    normals_all = np.array(mesh.face_normals, dtype=np.float64)
    steep = np.abs(normals_all[:, 2]) <= TOL.zero
    if steep.any():
        keep = np.flatnonzero(~steep)
        mesh = trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces[keep], process=False, validate=False)
        normals_all = normals_all[keep]
    xc = origin[0] + (np.arange(nx) + 0.5) * cell_size
    yc = origin[1] + (np.arange(ny) + 0.5) * cell_size
    gx, gy = np.meshgrid(xc, yc)
    top = float(mesh.bounds[1, 2]) + 1.0 + abs(float(mesh.bounds[1, 2]))
    origins = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, top)])
    directions = np.tile([0.0, 0.0, -1.0], (gx.size, 1))
    try:
        index_tri, index_ray, _ = ray_triangle_id(
            triangles=mesh.triangles,
            ray_origins=origins,
            ray_directions=directions,
            triangles_normal=normals_all,
            tree=_triangle_tree(mesh),
            multiple_hits=True,
        )
    except ModuleNotFoundError as exc:
        raise TerrainError(f"{name}: ray casting needs the rtree package ({_one_line(exc)})") from None
    except Exception as exc:
        raise TerrainError(f"{name}: ray casting failed ({_one_line(exc)})") from None

    heights = np.full(gx.size, np.nan)
    normals = np.full((gx.size, 3), np.nan)
    if len(index_ray):
        n = normals_all[index_tri]
        n = np.where(n[:, 2:3] < 0.0, -n, n)
        p0 = mesh.vertices[mesh.faces[index_tri, 0]]
        o = origins[index_ray]
        z = p0[:, 2] - (n[:, 0] * (o[:, 0] - p0[:, 0]) + n[:, 1] * (o[:, 1] - p0[:, 1])) / n[:, 2]
        order = np.lexsort((z, index_ray))  # by ray, then height: the last of each ray is the top
        last = np.ones(len(order), dtype=bool)
        last[:-1] = index_ray[order][1:] != index_ray[order][:-1]
        best = order[last]
        heights[index_ray[best]] = z[best]
        normals[index_ray[best]] = n[best]
    return heights.reshape(ny, nx), normals.reshape(ny, nx, 3)


def _triangle_tree(mesh: "trimesh.Trimesh") -> Any:
    """rtree index of the faces' bounding boxes, bulk-loaded from numpy arrays.

    The same tree as trimesh's ``mesh.triangles_tree``, built about 8x faster (2 s instead of 15 s
    for 1M faces here): trimesh streams the boxes through a Python generator. Needs rtree >= 1.3
    (libspatialindex >= 2.1); older versions fall back to trimesh's tree.
    """
    import rtree

    tri = mesh.triangles
    try:
        return rtree.index.Index(
            (np.arange(len(tri), dtype=np.int64), tri.min(axis=1), tri.max(axis=1)),
            properties=rtree.index.Property(dimension=3),
        )
    except Exception:  # old rtree without bulk array loading
        return mesh.triangles_tree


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


# --------------------------------------------------------------------------------------------
# DEM rasters


@dataclass(frozen=True)
class DemData:
    """A DEM as read from a file: heights with row ``i`` going with +y, cell size and origin."""

    heights: NDArray[np.float64]
    cell_size: float
    origin: tuple[float, float]


def read_dem(
    path: str | os.PathLike[str],
    cell_size: float | None = None,
    origin: tuple[float, float] | None = None,
) -> DemData:
    """Read a DEM raster file.

    Parameters
    ----------
    path : str or os.PathLike
        ``.npy``: a 2-D float array ``z[i, j]`` with row ``i`` going with +y (row 0 is the lowest
        y, as in :meth:`Terrain.from_heightmap`); needs ``cell_size``. ``.tif``/``.tiff``: a
        GeoTIFF in a projected (metric) CRS; row 0 is north (top), as in every image, and is flipped
        here. Cell size and origin come from the ModelPixelScale and ModelTiepoint tags (both
        PixelIsArea and PixelIsPoint rasters); GDAL's nodata value becomes NaN (a hole).
    cell_size : float, m, optional
        Required for ``.npy``; for a GeoTIFF it overrides the file's pixel scale.
    origin : (x0, y0), m, optional
        Lower-left corner of cell (0, 0). Default (0, 0) for ``.npy``, the file's for a GeoTIFF.

    Raises
    ------
    TerrainError
        Missing or unreadable file, not a 2-D array, missing cell size, missing or unsupported
        geo tags, tifffile not installed (names the ``geotiff`` extra).
    """
    p = Path(path)
    _check_path(p)
    suffix = p.suffix.lower()
    if suffix == ".npy":
        try:
            z = np.load(p, allow_pickle=False)
        except Exception as exc:
            raise TerrainError(f"{p}: cannot read as a .npy array ({_one_line(exc)})") from None
        if cell_size is None:
            raise TerrainError(f"{p}: a .npy DEM carries no cell size; pass cell_size (m)")
        return DemData(z, cell_size, (0.0, 0.0) if origin is None else origin)
    if suffix in (".tif", ".tiff"):
        z, file_cell, file_origin = _read_geotiff(p)
        return DemData(
            z,
            file_cell if cell_size is None else cell_size,
            file_origin if origin is None else origin,
        )
    raise TerrainError(f"{p}: unknown DEM format {suffix or '(no extension)'!r}; valid: {', '.join(DEM_EXTENSIONS)}")


_TAG_PIXEL_SCALE = 33550
_TAG_TIEPOINT = 33922
_TAG_TRANSFORMATION = 34264
_TAG_GEOKEYS = 34735
_TAG_GDAL_NODATA = 42113
_KEY_MODEL_TYPE = 1024  # 1 projected, 2 geographic, 3 geocentric
_KEY_RASTER_TYPE = 1025  # 1 PixelIsArea, 2 PixelIsPoint


def _geokeys(directory: Any) -> dict[int, int]:
    """Inline (short-valued) keys of a GeoKeyDirectory tag value."""
    d = [int(v) for v in directory]
    keys = {}
    for k in range(d[3] if len(d) >= 4 else 0):
        key_id, location, _count, value = d[4 + 4 * k : 8 + 4 * k]
        if location == 0:
            keys[key_id] = value
    return keys


def _read_geotiff(p: Path) -> tuple[NDArray[np.float64], float, tuple[float, float]]:
    try:
        import tifffile
    except ModuleNotFoundError:
        raise TerrainError(
            f"{p}: reading GeoTIFF needs tifffile, which is not installed; "
            f"install the geotiff extra: pip install 'ompl-slip[geotiff]'"
        ) from None
    try:
        with tifffile.TiffFile(p) as tif:
            page = tif.pages[0]
            tags = {t.code: t.value for t in page.tags.values()}
            z = page.asarray()
    except Exception as exc:
        raise TerrainError(f"{p}: cannot read as a TIFF ({_one_line(exc)})") from None
    z = np.asarray(z)
    if z.ndim == 3 and 1 in (z.shape[0], z.shape[-1]):
        z = z.reshape(z.shape[1:] if z.shape[0] == 1 else z.shape[:-1])
    if z.ndim != 2:
        raise TerrainError(f"{p}: expected one band of heights, got an image of shape {z.shape}")
    if _TAG_TRANSFORMATION in tags:
        raise TerrainError(f"{p}: rasters placed by a ModelTransformation (rotated or sheared) are not supported")
    if _TAG_PIXEL_SCALE not in tags or _TAG_TIEPOINT not in tags:
        raise TerrainError(
            f"{p}: no GeoTIFF georeferencing (ModelPixelScale and ModelTiepoint tags); "
            f"save it as .npy and pass cell_size instead"
        )
    keys = _geokeys(tags.get(_TAG_GEOKEYS, ()))
    if keys.get(_KEY_MODEL_TYPE) == 2:
        raise TerrainError(f"{p}: coordinates are geographic (degrees); reproject to a metric (projected) CRS")
    sx, sy = float(tags[_TAG_PIXEL_SCALE][0]), float(tags[_TAG_PIXEL_SCALE][1])
    if not (sx > 0 and sy > 0) or abs(sx - sy) > TOL.terrain_grid_snap * max(sx, sy):
        raise TerrainError(f"{p}: pixels must be square, got pixel scale {sx:g} x {sy:g}; resample the DEM")
    ti, tj, _tk, tx, ty = (float(v) for v in tags[_TAG_TIEPOINT][:5])
    # Model coordinates of the centre of pixel (column c, row r): PixelIsArea ties pixel corners,
    # PixelIsPoint ties pixel centres.
    off = 0.0 if keys.get(_KEY_RASTER_TYPE) == 2 else 0.5
    rows = z.shape[0]
    x0 = tx + (0 - ti + off) * sx - 0.5 * sx
    y0 = ty - (rows - 1 - tj + off) * sy - 0.5 * sy
    z = np.array(z[::-1], dtype=np.float64)
    nodata = tags.get(_TAG_GDAL_NODATA)
    if nodata is not None:
        try:
            z[z == float(str(nodata).strip().strip("\x00"))] = np.nan
        except ValueError:
            log.warning("%s: ignoring unparseable GDAL nodata value %r", p, nodata)
    return z, sx, (x0, y0)


# --------------------------------------------------------------------------------------------
# export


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
    heights: NDArray[np.float64], cell_size: float, origin: tuple[float, float]
) -> "trimesh.Trimesh":
    """Triangle mesh through the cell centres of a height raster.

    One vertex per cell with ground, at its centre; two triangles per 2 x 2 block of cells with
    ground, one where only three have. The mesh therefore spans the cell centres: half a cell
    less than the raster on each side. Faces wind counter-clockwise seen from above (normals up).
    """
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
    faces += [np.column_stack([a, b, c])[full], np.column_stack([a, c, d])[full]]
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


# --------------------------------------------------------------------------------------------
# scenarios

#: Goal tolerance used when a scenario gives none, m.
DEFAULT_GOAL_TOLERANCE = 0.5


@dataclass(frozen=True)
class Scenario:
    """A shipped terrain with the start and goal that go with it (``terrains/scenarios.json``).

    Attributes
    ----------
    name : str
    terrain_file : pathlib.Path
        Mesh file, absolute.
    start : (x, y, yaw_deg) : (m, m, deg)
        Yaw is the direction of travel, counter-clockwise from +x.
    goal : (x, y) : (m, m)
    goal_tolerance : float, m
        Radius around the goal within which a path counts as arriving.
    resolution : float, m
        Raster cell size to build the terrain at.
    description : str
        What the scenario tests.
    """

    name: str
    terrain_file: Path
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_tolerance: float
    resolution: float
    description: str

    @property
    def start_yaw(self) -> float:
        """Start yaw, rad."""
        return math.radians(self.start[2])

    def terrain(self, **kwargs: Any) -> "Terrain":
        """Build the scenario's terrain (``Terrain.load(terrain_file, resolution=..., **kwargs)``)."""
        from ompl_slip.terrain import Terrain

        kwargs.setdefault("resolution", self.resolution)
        return Terrain.load(self.terrain_file, **kwargs)


def _read_scenarios(directory: str | os.PathLike[str] | None) -> tuple[Path, dict[str, dict[str, Any]]]:
    folder = TERRAINS_DIR if directory is None else Path(directory)
    path = folder / "scenarios.json"
    if not path.exists():
        raise TerrainError(f"{path}: no such file (the scenarios live in the repository's terrains/ folder)")
    try:
        doc = json.loads(path.read_text())
        entries = {e["name"]: e for e in doc["scenarios"]}
    except Exception as exc:
        raise TerrainError(f"{path}: malformed scenarios file ({_one_line(exc)})") from None
    return path, entries


def scenario_names(directory: str | os.PathLike[str] | None = None) -> tuple[str, ...]:
    """Names of the scenarios in ``terrains/scenarios.json``, in file order."""
    return tuple(_read_scenarios(directory)[1])


def load_scenario(name: str, directory: str | os.PathLike[str] | None = None) -> Scenario:
    """Read one scenario from ``scenarios.json`` in ``directory`` (default: the repository's terrains/).

    Raises
    ------
    UnknownNameError
        ``name`` is not in the file (the message lists the valid names).
    TerrainError
        The file is missing or malformed, or the scenario's terrain file is missing.
    """
    path, entries = _read_scenarios(directory)
    if name not in entries:
        raise unknown_name("scenario", name, tuple(entries))
    e = entries[name]
    try:
        sx, sy, syaw = (float(v) for v in e["start"])
        gx, gy = (float(v) for v in e["goal"])
        scenario = Scenario(
            name=name,
            terrain_file=(path.parent / e["file"]).resolve(),
            start=(sx, sy, syaw),
            goal=(gx, gy),
            goal_tolerance=float(e.get("goal_tolerance_m", DEFAULT_GOAL_TOLERANCE)),
            resolution=float(e.get("resolution_m", 0.1)),
            description=str(e.get("description", "")),
        )
    except Exception as exc:
        raise TerrainError(f"{path}: malformed scenario {name!r} ({_one_line(exc)})") from None
    if not scenario.terrain_file.exists():
        raise TerrainError(f"{scenario.terrain_file}: no such file (terrain of scenario {name!r})")
    return scenario
