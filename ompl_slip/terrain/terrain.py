"""The ground the rover plans over: a regular raster of planes, built once, queried in O(1).

A :class:`Terrain` is a raster of square cells. Cell ``(i, j)`` covers
``x0 + j*h <= x < x0 + (j+1)*h`` and ``y0 + i*h <= y < y0 + (i+1)*h`` (row ``i`` goes with y),
and carries one plane: the ground height at the cell centre and the ground's gradient there.

Lookups (the contract the planner and the path verifier share):

- **Slope, normal, uphill azimuth are piecewise constant per cell**: a query returns the value
  of the cell that contains the point, nothing interpolated. A planner that tabulates per cell
  and a verifier that queries points therefore agree exactly.
- **Height is the cell's plane evaluated at the point**: ``z_c + gx*(x - x_c) + gy*(y - y_c)``.
  For a mesh the plane is the plane of the highest face over the cell centre, so height is exact on
  planar faces (and continuous wherever neighbouring cells lie on one face); across a crease it
  steps at the cell edge. For a heightmap the gradient is the finite-difference one.
- **No ground is NaN**: off the raster and in holes, ``contains`` is False and every other query
  gives NaN (``cell_index`` gives -1 off the raster). Never 0.
- Points exactly on a cell edge belong to the upper/right cell, up to rounding of
  ``(x - x0) / h``; the scalar and array paths do the same arithmetic and agree.

Queries take Python floats (a fast path with plain arithmetic and array item lookups, for OMPL's
callbacks) or numpy arrays (broadcast, vectorised; arrays out).
"""

from __future__ import annotations

import copy

import logging
import math
import os
from array import array
from pathlib import Path
from typing import Any, Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ompl_slip.terrain import loading, raster
from ompl_slip.errors import TerrainError
from ompl_slip.ground import DemGround, Ground, MeshGround, RasterGround
from ompl_slip.ground.dem import DEFAULT_SURFACE, TRIANGULATIONS, check_surface
from ompl_slip.exchange import dem as dem_io
from ompl_slip.exchange import mesh as mesh_io
from ompl_slip.terrain.georef import Georeference
from ompl_slip.terrain.loading import DEFAULT_MAX_CELLS, DEM_EXTENSIONS

__all__ = ["Terrain"]

log = logging.getLogger(__name__)

#: Types that take the scalar fast path (Python and numpy scalars); anything else is an array.
_SCALAR = frozenset((float, int, bool, np.float64, np.float32, np.int64, np.int32))
_NAN = math.nan


def _readonly(a: NDArray[Any]) -> NDArray[Any]:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


#: A DEM loaded with a footprint and no ``resolution`` is planned on cells of about R / this (R =
#: hypot / 2, the footprint's radius): the post spacing divided by the nearest whole number, so
#: that the cells tile the patches (0.5 m posts under a 0.6 m x 0.5 m rover, R = 0.39 m: 0.1 m
#: cells). The footprint's sets are tight on such cells only: on the posts' own 0.5 m cells plans
#: took 1.54-1.56x the point plan's time; on the cells chosen here 0.98-1.01x the point plan on the
#: posts' cells, 0.988x on a 200 m x 170 m site (benchmarks/RESULTS.md, "Footprints on their own
#: cells" and "The merged code on a quiet machine"). 0 keeps the posts' cells. The point plan keeps them always.
FOOTPRINT_CELLS_PER_RADIUS = 4.0
#: A DEM cell wider than this share of R, asked for explicitly (``resolution=``), gets a footprint
#: set loose enough to slow plans: the load says so once, with the resolution that helps.
FOOTPRINT_CELL_HINT = 0.5


def footprint_resolution(post: float, footprint: Any, max_cells: int | None = None,
                         patches: tuple[int, int] | None = None) -> float | None:
    """The cell size a DEM with posts ``post`` m apart is planned on under ``footprint`` when no
    resolution is given (:data:`FOOTPRINT_CELLS_PER_RADIUS`): ``post / k``, k the nearest whole
    number to ``post * FOOTPRINT_CELLS_PER_RADIUS / R``, lowered until ``patches`` (ny, nx) of
    them per patch fit in ``max_cells``; None where that is the posts' own cells (k <= 1).

    Parameters
    ----------
    post : float, m
        The DEM's post spacing.
    footprint : (length, width), m
    max_cells : int, optional
        The largest raster to build.
    patches : (ny, nx), optional
        The patches between the posts.

    Returns
    -------
    float, m, or None
    """
    fp = _check_footprint(footprint, "footprint")
    if fp is None or FOOTPRINT_CELLS_PER_RADIUS <= 0.0:
        return None
    radius = 0.5 * math.hypot(*fp)
    k = max(1, int(round(post * FOOTPRINT_CELLS_PER_RADIUS / radius)))
    while max_cells is not None and patches is not None and k > 1 and patches[0] * patches[1] * k * k > max_cells:
        k -= 1
    return post / k if k > 1 else None


def _hint_footprint_cells(footprint: Any, cell: float, source: str) -> None:
    fp = _check_footprint(footprint, source)
    if fp is None:
        return
    radius = 0.5 * math.hypot(*fp)
    if cell > FOOTPRINT_CELL_HINT * radius:
        log.warning("%s: %.3g m cells under a footprint of radius %.3g m give loose footprint sets (slower "
                    "plans); resample to about %.2g m cells (resolution=, --resolution) to plan faster",
                    source, cell, radius, radius / 4.0)


def _check_footprint(footprint: Any, name: str) -> tuple[float, float] | None:
    if footprint is None:
        return None
    try:
        length, width = (float(v) for v in footprint)
    except (TypeError, ValueError):
        raise TerrainError(f"{name}: footprint must be (length, width) in metres, got {footprint!r}") from None
    if not (math.isfinite(length) and math.isfinite(width) and length > 0 and width > 0):
        raise TerrainError(f"{name}: footprint length and width must be positive and finite, got {footprint!r}")
    return (length, width)


def _check_grid(heights: Any, cell_size: Any, origin: Any, source: str | None):
    """(z, name, h, (x0, y0)): ``heights`` as a float array with ground somewhere, and the cell
    size and origin, checked; a :class:`TerrainError` naming the argument otherwise."""
    try:
        z = np.array(heights, dtype=np.float64)
    except (TypeError, ValueError):
        name = source or "heightmap"
        raise TerrainError(f"{name}: heights must be a 2-D array of numbers, got {type(heights).__name__}") from None
    name = source or f"heightmap array {'x'.join(map(str, z.shape))}"
    if z.ndim != 2 or z.shape[0] < 1 or z.shape[1] < 1:
        raise TerrainError(f"{name}: heights must be a non-empty 2-D array (ny, nx), got shape {z.shape}")
    if np.isinf(z).any():
        raise TerrainError(f"{name}: heights contain inf; use NaN to mark holes")
    if np.isnan(z).all():
        raise TerrainError(f"{name}: heights are all NaN: no ground")
    if isinstance(cell_size, bool) or not isinstance(cell_size, (int, float, np.integer, np.floating)) or not (
        math.isfinite(cell_size) and cell_size > 0
    ):
        raise TerrainError(f"{name}: cell_size must be a positive finite number of metres, got {cell_size!r}")
    try:
        x0, y0 = (float(v) for v in origin)
    except (TypeError, ValueError):
        raise TerrainError(f"{name}: origin must be (x0, y0) in metres, got {origin!r}") from None
    if not (math.isfinite(x0) and math.isfinite(y0)):
        raise TerrainError(f"{name}: origin must be finite, got {origin!r}")
    return z, name, float(cell_size), (x0, y0)


class Terrain:
    """A terrain raster: heights, normals, slopes and uphill azimuths per cell, with fast lookups.

    Usually built with :meth:`from_mesh`, :meth:`from_heightmap`, :meth:`from_dem` or
    :meth:`load`; the constructor takes a height raster directly.

    Parameters
    ----------
    heights : (ny, nx) array, m
        Ground height at cell centres; NaN marks a hole (no ground). Row ``i`` goes with +y.
    cell_size : float, m
        Side of a square cell, > 0.
    origin : (x0, y0), m
        Lower-left corner of cell (0, 0).
    normals : (ny, nx, 3) array, optional
        Upward unit normal of each cell's ground plane (a mesh's face normals). Default: from the
        heights by central differences (one-sided next to holes and edges).
    footprint : (length, width), m, optional
        Off by default (the paper uses the rover's centre point). If given, slope, normal and
        azimuth of a cell are those of the least-squares plane through the ground within
        ``hypot(length, width) / 2`` of its centre: the circle that holds the rover's wheel contact
        points at any yaw, so it can be precomputed. Heights are not affected.
    source : str
        Where the terrain came from (file path or a description), for messages.
    georef : Georeference, optional
        The CRS of x, y (a georeferenced DEM's); None for a local frame.
    ground : ompl_slip.ground.Ground, optional
        The source surface the raster stands for (:mod:`ompl_slip.ground`). Default: the
        surface through the heights as DEM posts (:class:`~ompl_slip.ground.DemGround`), or the
        raster's own planes when ``normals`` are given. Each cell's :attr:`slope_sets` bound
        that ground; verification reads it.

    Raises
    ------
    TerrainError
        Heights not a 2-D numeric array, infinite heights, no ground at all, ``cell_size`` not
        positive and finite, a bad origin, normals of the wrong shape, a bad footprint.
    """

    def __init__(
        self,
        heights: ArrayLike,
        cell_size: float,
        origin: tuple[float, float] = (0.0, 0.0),
        *,
        normals: ArrayLike | None = None,
        footprint: tuple[float, float] | None = None,
        source: str | None = None,
        georef: Georeference | None = None,
        ground: Ground | None = None,
    ) -> None:
        z, name, h, (x0, y0) = _check_grid(heights, cell_size, origin, source)
        mask = ~np.isnan(z)
        self._footprint = _check_footprint(footprint, name)

        if normals is None:
            grad = raster.masked_gradient(z, mask, h)
        else:
            n = np.array(normals, dtype=np.float64)
            if n.shape != z.shape + (3,):
                raise TerrainError(f"{name}: normals must have shape {z.shape + (3,)}, got {n.shape}")
            n = np.where(n[..., 2:3] < 0.0, -n, n)
            bad = mask & ~(np.isfinite(n).all(axis=-1) & (n[..., 2] > 0.0))
            if bad.any():
                raise TerrainError(f"{name}: {int(bad.sum())} cells with ground have no finite, non-vertical normal")
            grad = np.full(z.shape + (2,), np.nan)
            grad[mask] = raster.gradient_from_normals(n[mask])
        surface_grad = grad
        if self._footprint is not None:
            grad = raster.footprint_gradient(z, mask, h, 0.5 * math.hypot(*self._footprint))
        normals_arr = raster.normals_from_gradient(grad)
        if normals is not None and self._footprint is None:
            normals_arr[mask] = n[mask] / np.linalg.norm(n[mask], axis=-1, keepdims=True)
        slope = raster.slope_from_normals(normals_arr)
        azimuth = raster.azimuth_from_normals(normals_arr)
        if ground is None:
            ground = DemGround(z, h, (x0, y0)) if normals is None else RasterGround((x0, y0), h, surface_grad)
        elif not isinstance(ground, Ground):
            raise TerrainError(f"{name}: ground must be an ompl_slip.ground.Ground, got {type(ground).__name__}")
        radius = 0.5 * math.hypot(*self._footprint) if self._footprint is not None else 0.0
        sets, parts = ground.cell_parts((x0, y0), z.shape, h, azimuth, radius)
        sets[~mask] = np.nan
        parts[~mask] = np.nan

        self._source = name
        self._georef = georef
        self._cell_size = h
        self._origin = (x0, y0)
        self._shape = (int(z.shape[0]), int(z.shape[1]))
        self._heights = _readonly(z)
        self._mask = _readonly(mask)
        self._gradient = _readonly(surface_grad)
        self._normals = _readonly(normals_arr)
        self._slope = _readonly(slope)
        self._azimuth = _readonly(azimuth)
        self._ground = ground
        self._slope_sets = _readonly(sets)
        self._ground_sets = _readonly(parts)
        self._build_scalar_tables()

    def _build_scalar_tables(self) -> None:
        # Flat copies for the scalar path: array('d') item lookup gives a Python float without
        # numpy's per-call overhead (measured in benchmarks/bench_terrain.py).
        ny, nx = self._shape
        h = self._cell_size
        # (x0, y0, 1/h, nx, ny, nx): one attribute lookup and an unpack per query.
        self._grid = (self._origin[0], self._origin[1], 1.0 / h, float(nx), float(ny), nx)
        # Each cell's plane in raster units u = (x - x0)/h, v = (y - y0)/h:
        # z = a + bu*u + bv*v with bu = h*dz/dx, bv = h*dz/dy, through the cell centre's height.
        bu = h * self._gradient[..., 0]
        bv = h * self._gradient[..., 1]
        jc = np.arange(nx)[None, :] + 0.5
        ic = np.arange(ny)[:, None] + 0.5
        a = self._heights - bu * jc - bv * ic
        self._plane = tuple(np.ascontiguousarray(p) for p in (a, bu, bv))
        self._build_flat_copies()

    _FLAT = ("_t_a", "_t_bu", "_t_bv", "_t_slope", "_t_az", "_t_n", "_t_mask")

    def _build_flat_copies(self) -> None:
        self._t_a, self._t_bu, self._t_bv = (array("d", p.ravel().tobytes()) for p in self._plane)
        self._t_slope = array("d", self._slope.ravel().tobytes())
        self._t_az = array("d", self._azimuth.ravel().tobytes())
        self._t_n = array("d", self._normals.ravel().tobytes())
        self._t_mask = bytes(self._mask.ravel().astype(np.uint8))

    # ---------------------------------------------------------------------------------------
    # builders

    @classmethod
    def from_heightmap(
        cls,
        z: ArrayLike,
        cell_size: float,
        origin: tuple[float, float] = (0.0, 0.0),
        *,
        footprint: tuple[float, float] | None = None,
        source: str | None = None,
        max_cells: int = DEFAULT_MAX_CELLS,
        surface: str = DEFAULT_SURFACE,
    ) -> "Terrain":
        """Terrain from a 2-D array of DEM posts ``z[i, j]`` at ``origin + ((j + 0.5) h, (i + 0.5) h)``
        (row ``i`` goes with +y), as :meth:`from_dem` reads a file.

        The raster's cells are aligned to the patches between the posts (:meth:`from_dem`):
        (ny - 1) x (nx - 1) cells of ``cell_size`` from ``origin + (h / 2, h / 2)``, each the
        patch's plane at its centre (a planar heightmap gives its exact slope). A patch with a
        missing post (NaN) is a hole (no ground). ``Terrain(z, cell_size, origin)`` instead takes
        ``z`` as the raster's own cell centres.

        Parameters
        ----------
        z : (ny, nx) array, m
        cell_size : float, m
        origin : (x0, y0), m
            Lower-left corner of cell (0, 0).
        footprint : (length, width), m, optional
            See :class:`Terrain`. The raster's cells are then :func:`footprint_resolution`'s
            (about R / 4, a whole fraction of ``cell_size``), on which the footprint's sets are tight.
        source : str, optional
            Description for messages.
        max_cells : int
            Largest raster to build (see :func:`ompl_slip.terrain.loading.check_cells`).
        surface : {"any", "bilinear", "sw-ne", "nw-se"}
            What the heights stand for between them, as DEM posts (:meth:`from_dem`).
        """
        shape = np.shape(z)
        if len(shape) == 2:
            ny, nx = int(shape[0]), int(shape[1])
            loading.check_cells(ny * nx, source or "heightmap", max_cells, f"the heightmap has {ny} x {nx} =",
                                   window_hint=False)
        surface = check_surface(surface)
        return cls._declared_dem(z, cell_size, origin, surface, footprint=footprint, source=source, max_cells=max_cells)

    @classmethod
    def _declared_dem(cls, heights, cell_size, origin, surface: str, *, footprint, source: str, max_cells: int,
                      resolution: float | None = None, georef=None, fine_cells: bool = True) -> "Terrain":
        """A DEM's posts with a declared ``surface``, or resampled to ``resolution``
        (:meth:`from_dem`), on a raster whose cells are aligned to the patches (one patch each at
        the post spacing; a cell then meets one patch instead of four quarters): a triangulation
        (or a resampling) on the raster of its mesh, the bilinear patch and "any" with each
        cell's plane the patch's at its centre (height the mean of the four posts, gradient the
        mean of the edges'). With a ``footprint`` and no ``resolution`` (``fine_cells``: the caller
        gave none) the cells are :func:`footprint_resolution`'s."""
        z, source, h, origin = _check_grid(heights, cell_size, origin, source)
        if resolution is None and fine_cells and footprint is not None:
            resolution = footprint_resolution(h, footprint, max_cells, (z.shape[0] - 1, z.shape[1] - 1))
            if resolution is not None:
                log.info("%s: planning the footprint on %.3g m cells (FOOTPRINT_CELLS_PER_RADIUS; resolution= "
                         "to choose)", source, resolution)
        _hint_footprint_cells(footprint, h if resolution is None else float(resolution), source)
        if z.shape[0] < 2 or z.shape[1] < 2:
            raise TerrainError(f"{source}: {z.shape[0]} x {z.shape[1]} posts; a DEM needs at least 2 x 2 posts to "
                               f"have ground between them (its cells are the patches between four posts)")
        ground = DemGround(z, h, origin, surface)
        if surface in TRIANGULATIONS or resolution is not None:
            mesh = mesh_io.heightmap_mesh(z, h, origin, diagonal=surface if surface in TRIANGULATIONS else "sw-ne")
            terrain = cls.from_mesh(mesh, h if resolution is None else float(resolution),
                                    footprint=footprint, max_cells=max_cells, ground=ground, name=source)
            terrain._georef = georef
            return terrain
        centre = 0.25 * (z[:-1, :-1] + z[:-1, 1:] + z[1:, :-1] + z[1:, 1:])
        if np.isnan(centre).all():
            raise TerrainError(f"{source}: no ground: every patch between four posts has a missing post (NaN)")
        grad = np.stack([0.5 * (z[:-1, 1:] - z[:-1, :-1] + z[1:, 1:] - z[1:, :-1]) / h,
                         0.5 * (z[1:, :-1] - z[:-1, :-1] + z[1:, 1:] - z[:-1, 1:]) / h], axis=-1)
        normals = raster.normals_from_gradient(grad)
        normals[~np.isfinite(centre)] = (0.0, 0.0, 1.0)    # holes: ignored, but checked finite
        return cls(centre, h, (float(origin[0]) + 0.5 * h, float(origin[1]) + 0.5 * h), normals=normals,
                   footprint=footprint, source=source, georef=georef, ground=ground)

    @classmethod
    def from_mesh(
        cls,
        source: Any,
        resolution: float = 0.1,
        up_axis: str = "z",
        *,
        bounds: tuple[float, float, float, float] | None = None,
        footprint: tuple[float, float] | None = None,
        max_cells: int = DEFAULT_MAX_CELLS,
        ground: Ground | None = None,
        name: str | None = None,
    ) -> "Terrain":
        """Terrain from a triangle mesh: the highest face over each cell centre, seen from above.

        The raster starts at the mesh's lower x-y corner (or at the window's) and has
        ``ceil(extent / resolution)`` cells per axis. Each cell takes the highest face whose x-y
        projection covers its centre (what a vertical ray through the centre hits first: the top
        surface where the mesh overhangs): the height of that face at the centre and its normal.
        Cells no face covers are holes. Building is vectorised (:mod:`ompl_slip.terrain.rasterize`: no
        Python call per cell or face); queries then touch only the raster, so they cost the same
        for 1k and 1M faces.

        Parameters
        ----------
        source : str, os.PathLike, trimesh.Trimesh or trimesh.Scene
            Anything trimesh loads (STL, OBJ, PLY, OFF, GLB/glTF...); a scene is flattened.
        resolution : float, m
            Raster cell size.
        up_axis : {"z", "y", "x"}
            The mesh's up axis; "y" for glTF and Blender exports (rotated +90 deg about x).
        bounds : (xmin, ymin, xmax, ymax), m, optional
            Rasterise only this window (after ``up_axis``), clipped to the mesh's extent.
        footprint : (length, width), m, optional
            See :class:`Terrain`.
        max_cells : int
            Largest raster to build; beyond it the error says how much memory it would need.
        ground : ompl_slip.ground.Ground, optional
            The source the raster stands for; default the mesh's faces
            (:class:`~ompl_slip.ground.MeshGround`).
        name : str, optional
            What messages call the source (default: the file, or a description of the object).

        Raises
        ------
        TerrainError
            See :func:`ompl_slip.exchange.mesh.read_mesh`; also a nearly vertical mesh or one with
            no ground seen from above (suggests another ``up_axis``), a mesh or window smaller than
            one cell, a window outside the mesh, a bad resolution or too many cells.
        """
        mesh = mesh_io.read_mesh(source, up_axis)
        name = name or mesh_io.describe_source(source)
        mesh_io.check_up_facing(mesh, name, up_axis)
        lo, hi = (float(mesh.bounds[0, 0]), float(mesh.bounds[0, 1])), (float(mesh.bounds[1, 0]), float(mesh.bounds[1, 1]))
        if bounds is not None:
            xmin, ymin, xmax, ymax = dem_io.check_bounds(bounds, name)
            if xmax <= lo[0] or xmin >= hi[0] or ymax <= lo[1] or ymin >= hi[1]:
                raise TerrainError(
                    f"{name}: window ({xmin:.10g}, {ymin:.10g}, {xmax:.10g}, {ymax:.10g}) is outside the mesh, which covers "
                    f"({lo[0]:.10g}, {lo[1]:.10g}, {hi[0]:.10g}, {hi[1]:.10g}) m"
                )
            lo, hi = (max(lo[0], xmin), max(lo[1], ymin)), (min(hi[0], xmax), min(hi[1], ymax))
        origin, shape = loading.raster_geometry(lo, hi, resolution, name, max_cells)
        heights, normals = mesh_io.rasterize_mesh(mesh, origin, shape, float(resolution), name)
        if np.isnan(heights).all():
            where = "in the window" if bounds is not None else f"with up_axis={up_axis!r}; try another up_axis"
            raise TerrainError(f"{name}: no ground seen from above {where}")
        log.debug("%s: %d faces -> raster %d x %d at %g m", name, len(mesh.faces), shape[0], shape[1], resolution)
        return cls(heights, float(resolution), origin, normals=normals, footprint=footprint, source=name,
                   ground=ground if ground is not None else MeshGround(mesh.triangles, mesh.face_normals))

    @classmethod
    def from_dem(cls, path: str | os.PathLike[str], cell_size: float | None = None,
                 origin: tuple[float, float] | None = None, *, footprint: tuple[float, float] | None = None,
                 surface: str = DEFAULT_SURFACE, **window: Unpack[dem_io.DemWindow]) -> "Terrain":
        """Terrain from a DEM raster file: ``.npy`` (needs ``cell_size``) or anything GDAL reads
        (GeoTIFF, PDS3 IMG, ISIS3 cubes, VRT, ...; the ``dem`` extra, rasterio).

        ``cell_size``, ``origin`` and the keywords of ``window`` (``bounds``, ``reproject``,
        ``resolution``, ``max_cells``: :class:`~ompl_slip.exchange.dem.DemWindow`) are
        :func:`ompl_slip.exchange.dem.read_dem`'s, passed on: see it for the orientation conventions,
        nodata, scale and offset, CRS handling, ``bounds`` (a window in the file's coordinates, read
        alone) and ``reproject`` (a geographic DEM onto a local transverse Mercator at
        ``resolution``). With a ``resolution`` other than the DEM's own (and no reprojection) the
        DEM is resampled: the mesh through its posts is rasterised at ``resolution``.
        The terrain keeps the DEM's CRS (:attr:`georef`). With a ``footprint`` and no ``resolution``
        the DEM is resampled to :func:`footprint_resolution`'s cells (about R / 4: 0.1 m for 0.5 m
        posts under a 0.6 m x 0.5 m rover), on which its sets are tight; ``resolution`` equal to
        the post spacing keeps the posts' cells.

        ``surface`` declares what the posts stand for between them (:data:`ompl_slip.ground.dem.SURFACES`,
        docs/ground.md): "any" (default) surface linear along the patches' edges; the "bilinear"
        patch; or the triangulation along the "sw-ne" or "nw-se" diagonals. The cells' ground sets,
        the risk map, the lower bound and verification all read the declared surface. The raster's
        cells are aligned to the patches between the posts, whatever the surface: (ny - 1) x
        (nx - 1) cells of the post spacing covering the posts' hull, from the first post (the
        file's pixel centre, half a pixel inside its corner), so each cell meets one patch. A
        triangulation is planned on the raster of its mesh (:meth:`from_mesh` of the posts'
        triangles at the post spacing: each cell holds the two triangles of one patch, as for the
        mesh file of that triangulation), the bilinear patch and "any" with each cell's plane the
        patch's at its centre.
        """
        p = Path(path)
        surface = check_surface(surface)
        dem = dem_io.read_dem(p, cell_size, origin, **window)
        resolution, max_cells = window.get("resolution"), window.get("max_cells", DEFAULT_MAX_CELLS)
        georef = None
        if dem.crs is not None:
            georef = Georeference(
                crs=dem.crs, name=dem.crs_name or "",
                map_crs=dem.source_crs or dem.crs,
                map_name=dem_io.crs_name_of_wkt(dem.source_crs) if dem.source_crs else (dem.crs_name or ""),
            )
        ny, nx = dem.heights.shape
        if ny < 2 or nx < 2:
            raise TerrainError(f"{p}: {ny} x {nx} posts; a DEM needs at least 2 x 2 posts to have ground "
                               f"between them (a wider window with bounds=, or another file)")
        resample = resolution is not None and not math.isclose(resolution, dem.cell_size, rel_tol=1e-9)
        if resample:
            log.info("%s: resampling the DEM from %g m to %g m cells", p, dem.cell_size, resolution)
        terrain = cls._declared_dem(dem.heights, dem.cell_size, dem.origin, surface, footprint=footprint,
                                    source=f"{p} resampled to {resolution:g} m" if resample else str(p),
                                    max_cells=max_cells, resolution=resolution if resample else None,
                                    georef=georef, fine_cells=resolution is None)
        terrain._source = str(p)
        return terrain

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        resolution: float | None = None,
        up_axis: str = "z",
        *,
        cell_size: float | None = None,
        origin: tuple[float, float] | None = None,
        bounds: tuple[float, float, float, float] | None = None,
        reproject: bool = False,
        footprint: tuple[float, float] | None = None,
        max_cells: int = DEFAULT_MAX_CELLS,
        surface: str | None = None,
    ) -> "Terrain":
        """Terrain from any file :meth:`from_mesh` or :meth:`from_dem` takes, chosen by extension.

        DEM extensions (:data:`ompl_slip.terrain.loading.DEM_EXTENSIONS`: ``.npy``, ``.tif``, ``.img``,
        ``.cub``, ``.vrt``, ...) go to :meth:`from_dem` (``cell_size``, ``origin``,
        ``reproject`` apply; ``up_axis`` must be "z"; ``resolution`` resamples). Everything else
        is a mesh (``resolution`` default 0.1 m, ``up_axis`` apply). ``bounds`` cuts a window out
        of either, in the file's coordinates. ``surface`` (a DEM's only; default "any") declares
        what the posts stand for between them (:meth:`from_dem`).
        """
        p = Path(path)
        if p.suffix.lower() in DEM_EXTENSIONS:
            if up_axis != "z":
                raise TerrainError(f"{p}: up_axis={up_axis!r} does not apply to a DEM raster (its heights are z)")
            return cls.from_dem(p, cell_size, origin, bounds=bounds, reproject=reproject, resolution=resolution,
                                footprint=footprint, max_cells=max_cells,
                                surface=DEFAULT_SURFACE if surface is None else surface)
        if surface is not None:
            raise TerrainError(f"{p}: surface={surface!r} applies to DEM rasters only; a mesh's surface is its faces")
        if cell_size is not None or origin is not None:
            raise TerrainError(f"{p}: cell_size and origin apply to DEM rasters only; a mesh takes resolution")
        if reproject:
            raise TerrainError(f"{p}: reproject applies to geographic DEM rasters only, not to a mesh")
        return cls.from_mesh(
            p, 0.1 if resolution is None else resolution, up_axis, bounds=bounds, footprint=footprint,
            max_cells=max_cells,
        )

    # ---------------------------------------------------------------------------------------
    # export

    def to_mesh(self) -> "Any":
        """The terrain as a trimesh.Trimesh (:func:`ompl_slip.exchange.mesh.heightmap_mesh`): a
        DEM's through its posts (its declared triangulation, else the sw-ne one), which span a
        raster aligned to the patches (:meth:`from_dem`); otherwise through the cell centres, half
        a cell smaller than the raster per side."""
        g = self._ground
        if isinstance(g, DemGround):
            return mesh_io.heightmap_mesh(np.array(g.z), g.h, g.origin,
                                          diagonal=g.surface if g.surface in TRIANGULATIONS else "sw-ne")
        return mesh_io.heightmap_mesh(np.array(self._heights), self._cell_size, self._origin)

    def export(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_mesh` to a mesh file; the format follows the extension (PLY, STL, OBJ,
        OFF, GLB, glTF...). PLY is written with float64 vertices (exact); the others as trimesh
        writes them (STL and GLB hold float32: about 1e-7 relative, centimetres on UTM
        coordinates). Coordinates are written as they are (z up): read a glTF back with
        ``up_axis="z"``, or rotate it for a Y-up viewer."""
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix not in mesh_io.mesh_extensions():
            raise TerrainError(
                f"{p}: unknown mesh format {suffix or '(no extension)'!r}; "
                f"valid: {', '.join(mesh_io.mesh_extensions())}"
            )
        try:
            if suffix == ".ply":
                mesh_io.write_ply(self.to_mesh(), p)
            else:
                self.to_mesh().export(str(p))
        except Exception as exc:
            raise TerrainError(f"{p}: cannot export the terrain ({loading.one_line(exc)})") from None

    #: A fresh worker process maps a terrain's arrays from memory instead of reading them
    #: through a pipe (:mod:`ompl_slip.ompl.planning.isolation`).
    _share_by_memory = True

    def __getstate__(self) -> dict:
        # the scalar path's flat copies are rebuilt from the arrays on first use (a fresh worker
        # maps the arrays from memory, while these would go through its pipe); the lower bounds
        # computed on it go along (a campaign's case bound reaches each run's process)
        state = self.__dict__.copy()
        for name in self._FLAT:
            state.pop(name, None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    def cache(self, name: str) -> dict:
        """The dict this terrain keeps for the results of ``name`` (``"lower_bounds"``,
        ``"uncertain_views"``): derived from the terrain, they go when it goes and go with its
        pickles to a fresh worker. The caller decides what it keeps there and how much."""
        return self.__dict__.setdefault("_caches", {}).setdefault(name, {})

    def with_sets(self, *, slope_sets=None, ground_sets=None) -> "Terrain":
        """A view of this terrain (every array shared, read-only) whose cells' ground sets are
        replaced (:attr:`slope_sets` ``(ny, nx, 4)``, :attr:`ground_sets` ``(ny, nx, P, 4)``, rad);
        it starts with no caches of its own (its lower bounds are not this terrain's)."""
        view = copy.copy(self)
        view.__dict__.pop("_caches", None)
        for attr, value in (("_slope_sets", slope_sets), ("_ground_sets", ground_sets)):
            if value is not None:
                value = np.array(value, dtype=float)
                value.flags.writeable = False
                setattr(view, attr, value)
        return view

    def __getattr__(self, name: str):
        # only for attributes not found: the flat copies, rebuilt on first use after unpickling
        if name in Terrain._FLAT and "_plane" in self.__dict__:
            self._build_flat_copies()
            return self.__dict__[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # ---------------------------------------------------------------------------------------
    # properties

    @property
    def source(self) -> str:
        """File path, or a short description of the array or mesh object the terrain came from."""
        return self._source

    @property
    def georef(self) -> Georeference | None:
        """The CRS of x, y and of the file's map coordinates (a georeferenced DEM), or None."""
        return self._georef

    @property
    def crs(self) -> str | None:
        """Short name of the CRS of x, y ("EPSG:32633", ...), or None for a local frame."""
        return None if self._georef is None else self._georef.name

    @property
    def origin(self) -> tuple[float, float]:
        """(x0, y0), m: lower-left corner of cell (0, 0)."""
        return self._origin

    @property
    def cell_size(self) -> float:
        """Side of a cell, m."""
        return self._cell_size

    @property
    def resolution(self) -> float:
        """Alias of :attr:`cell_size`, m."""
        return self._cell_size

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx): rows go with y, columns with x."""
        return self._shape

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the raster, m. ``xmax`` and ``ymax`` are outside (half-open)."""
        ny, nx = self._shape
        x0, y0 = self._origin
        return (x0, y0, x0 + nx * self._cell_size, y0 + ny * self._cell_size)

    @property
    def footprint(self) -> tuple[float, float] | None:
        """(length, width) of the rover footprint the slopes were fitted over, m, or None."""
        return self._footprint

    @property
    def ground(self) -> Ground:
        """The source surface the raster stands for (:mod:`ompl_slip.ground`)."""
        return self._ground

    @property
    def surface(self) -> str | None:
        """The declared surface between a DEM's posts ("any", "bilinear", "sw-ne", "nw-se"), or
        None when the ground is not a DEM's (a mesh's faces, the raster's own planes)."""
        return getattr(self._ground, "surface", None) if isinstance(self._ground, DemGround) else None

    @property
    def slope_sets(self) -> NDArray[np.float64]:
        """(ny, nx, 4) per cell: ``gamma_lo, gamma_hi, az_lo, az_hi`` (rad), a polar box that
        holds the ground's slope and uphill azimuth everywhere in the cell: slope in [gamma_lo,
        gamma_hi], azimuth in [az_lo, az_hi] (an interval of at most a whole turn, not wrapped;
        with ``footprint``: the fitted plane's at any rover position in the cell). NaN where the ground definition gives no ground (a hole, a
        DEM patch with a missing post, a cell not covered by the mesh). Read-only.
        See :mod:`ompl_slip.ground` for the definition and its proof."""
        return self._slope_sets

    @property
    def ground_sets(self) -> NDArray[np.float64]:
        """(ny, nx, P, 4) polar boxes of the parts of each cell's ground set, rad: every ground
        gradient of the cell lies in one part's box (a mesh cell's faces, a DEM patch's triangles
        or quarters; :meth:`Ground.cell_parts`). What the step check and the lower bound read:
        tighter than :attr:`slope_sets`, the box of their union, which joins one part's steepest
        slope with another's azimuths. NaN rows where there is no ground."""
        sets = self.__dict__.get("_ground_sets")
        return self._slope_sets[:, :, None, :] if sets is None else sets   # pickles of before the parts

    def source_slope(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Slope magnitude and uphill azimuth (rad) of the *source* ground at points (arrays):
        the face under each (a mesh), the DEM's bilinear surface between its posts, or with
        ``footprint`` the plane fitted under it (:mod:`ompl_slip.ground`). NaN where none.
        This is what verification reads; the planner reads the raster."""
        if self._footprint is not None:
            gx, gy = self._ground.footprint_gradient_at(x, y, 0.5 * math.hypot(*self._footprint))
            shape = np.broadcast(np.asarray(x), np.asarray(y)).shape
            gx, gy = gx.reshape(shape), gy.reshape(shape)
        else:
            gx, gy = self._ground.gradient_at(x, y)
        n = raster.normals_from_gradient(np.stack([gx, gy], axis=-1))
        return raster.slope_from_normals(n), raster.azimuth_from_normals(n)

    def source_continuous(self, x0: ArrayLike, y0: ArrayLike, x1: ArrayLike, y1: ArrayLike, pad: float | ArrayLike = 0.0,
                          length: ArrayLike | None = None, max_slope: float | None = None) -> NDArray[np.bool_]:
        """Whether the *source* ground is continuous along x-y segments (arrays, m): no wall or
        step within ``pad`` (m; with ``footprint`` plus its radius: the body would touch it) and,
        given ``max_slope`` (rad), no change of height between the ends that ground up to that
        slope cannot make over ``length`` (m, default the segment's; without ``footprint``).
        :meth:`ompl_slip.ground.Ground.continuous`; what verification asks between samples."""
        grade = None
        if self._footprint is not None:
            pad = np.asarray(pad, dtype=float) + 0.5 * math.hypot(*self._footprint)
        elif max_slope is not None:
            grade = math.tan(max_slope)
        return self._ground.continuous(x0, y0, x1, y1, pad=pad, length=length, max_grade=grade)

    @property
    def heights(self) -> NDArray[np.float64]:
        """(ny, nx) heights at cell centres, m; NaN where there is no ground. Read-only."""
        return self._heights

    @property
    def mask(self) -> NDArray[np.bool_]:
        """(ny, nx) bool, True where there is ground. Read-only."""
        return self._mask

    @property
    def content_hash(self) -> str:
        """SHA-256 (hex) of the terrain's content: raster shape, cell size, origin, mask and heights.

        Two loads of the same ground at the same resolution and window hash alike whatever the
        file is called; another ground, resolution or window does not. A plan file records it
        (``terrain.sha256``) so that ``ompl-slip robustness`` can tell the plan's terrain from another.
        """
        digest = self.__dict__.get("_content_hash")
        if digest is None:
            import hashlib

            h = hashlib.sha256(np.array([*self._shape, self._cell_size, *self._origin], dtype="<f8").tobytes())
            h.update(np.ascontiguousarray(self._mask, dtype=np.uint8).tobytes())
            h.update(np.ascontiguousarray(np.where(self._mask, self._heights, 0.0), dtype="<f8").tobytes())
            digest = self.__dict__["_content_hash"] = h.hexdigest()
        return digest

    @property
    def gradient(self) -> NDArray[np.float64]:
        """(ny, nx, 2) ground gradient (dz/dx, dz/dy) used by :meth:`height`; NaN in holes. Read-only.
        Not affected by ``footprint``."""
        return self._gradient

    @property
    def normals(self) -> NDArray[np.float64]:
        """(ny, nx, 3) upward unit normals (n_z > 0); NaN in holes. Read-only."""
        return self._normals

    @property
    def slope_magnitude(self) -> NDArray[np.float64]:
        """(ny, nx) slope gamma_m >= 0, rad; NaN in holes. Read-only."""
        return self._slope

    @property
    def uphill_azimuth(self) -> NDArray[np.float64]:
        """(ny, nx) yaw of the uphill direction, rad in (-pi, pi] (atan2 in x-y); 0 on level
        cells, NaN in holes. Read-only."""
        return self._azimuth

    def cell_centres(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """x of the column centres (nx,) and y of the row centres (ny,), m."""
        ny, nx = self._shape
        x0, y0 = self._origin
        h = self._cell_size
        return x0 + (np.arange(nx) + 0.5) * h, y0 + (np.arange(ny) + 0.5) * h

    def __repr__(self) -> str:
        xmin, ymin, xmax, ymax = self.bounds
        return (
            f"Terrain({self._source!r}, shape={self._shape}, cell_size={self._cell_size:g}, "
            f"bounds=({xmin:.10g}, {ymin:.10g}, {xmax:.10g}, {ymax:.10g}))"
        )

    # ---------------------------------------------------------------------------------------
    # lookups: the array path

    def _cells(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[Any], NDArray[Any]]:
        """Flat cell index (0 where outside), inside-the-raster flag, and the fractional
        positions u, v in cells, for arrays. Same arithmetic as the scalar path."""
        x0, y0, inv_h, nx_f, ny_f, nx = self._grid
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        u = (xa - x0) * inv_h
        v = (ya - y0) * inv_h
        inside = (u >= 0.0) & (u < nx_f) & (v >= 0.0) & (v < ny_f)
        j = np.where(inside, u, 0.0).astype(np.int64)
        i = np.where(inside, v, 0.0).astype(np.int64)
        return i * nx + j, inside, u, v

    def _cell_at(self, x: float, y: float) -> tuple[int, float, float]:
        """The scalar path's preamble, shared by every query: ``(k, u, v)``, the flat index of the
        cell holding (x, y) and its raster coordinates; k = -1 off the raster (and for NaN, for
        which every comparison is False). Plain float arithmetic: ~0.3-0.7 us a query instead
        of numpy's ~10 us, for single-point callers (the slip-aware re-simulation per step,
        :class:`~ompl_slip.planning.problem.Problem`'s checks, :meth:`RiskMap.bands_at`)."""
        x0, y0, inv_h, nx_f, ny_f, nx = self._grid
        u = (x - x0) * inv_h
        v = (y - y0) * inv_h
        if 0.0 <= u < nx_f and 0.0 <= v < ny_f:
            return int(v) * nx + int(u), u, v
        return -1, u, v

    def _gather(self, table: NDArray[np.float64], k: NDArray[np.int64], inside: NDArray[np.bool_]) -> NDArray[np.float64]:
        return np.where(inside, table.ravel()[k], np.nan)

    # ---------------------------------------------------------------------------------------
    # queries

    def contains(self, x: ArrayLike, y: ArrayLike) -> Any:
        """Is there ground under (x, y)? False off the raster, in holes and for NaN.

        Parameters
        ----------
        x, y : float or array, m

        Returns
        -------
        bool or bool array
        """
        if type(x) in _SCALAR and type(y) in _SCALAR:
            k = self._cell_at(x, y)[0]
            return k >= 0 and self._t_mask[k] == 1
        k, inside, _, _ = self._cells(x, y)
        return inside & self._mask.ravel()[k]

    def cell_index(self, x: ArrayLike, y: ArrayLike) -> tuple[Any, Any]:
        """Raster cell (i, j) that contains (x, y); (-1, -1) off the raster (holes still have cells).

        Parameters
        ----------
        x, y : float or array, m

        Returns
        -------
        i, j : int or int arrays
            Row (with y) and column (with x).
        """
        if type(x) in _SCALAR and type(y) in _SCALAR:
            k, u, v = self._cell_at(x, y)
            return (int(v), int(u)) if k >= 0 else (-1, -1)
        k, inside, _, _ = self._cells(x, y)
        nx = self._shape[1]
        return np.where(inside, k // nx, -1), np.where(inside, k % nx, -1)

    def height(self, x: ArrayLike, y: ArrayLike) -> Any:
        """Ground height at (x, y), m: the plane of the containing cell evaluated at the point.

        Exact on a planar mesh face or planar heightmap; NaN off the terrain and in holes.

        Parameters
        ----------
        x, y : float or array, m

        Returns
        -------
        z : float or array, m
        """
        if type(x) in _SCALAR and type(y) in _SCALAR:
            k, u, v = self._cell_at(x, y)
            return self._t_a[k] + self._t_bu[k] * u + self._t_bv[k] * v if k >= 0 else _NAN
        k, inside, u, v = self._cells(x, y)
        a = self._gather(self._plane[0], k, inside)
        u, v = np.where(inside, u, 0.0), np.where(inside, v, 0.0)  # no inf * 0 off the raster
        return a + self._plane[1].ravel()[k] * u + self._plane[2].ravel()[k] * v

    def normal(self, x: ArrayLike, y: ArrayLike) -> Any:
        """Upward unit normal of the containing cell (piecewise constant); NaN where no ground.

        Parameters
        ----------
        x, y : float or array, m

        Returns
        -------
        (nx, ny, nz) : tuple of floats, or (..., 3) array
        """
        if type(x) in _SCALAR and type(y) in _SCALAR:
            k = self._cell_at(x, y)[0]
            if k < 0:
                return (_NAN, _NAN, _NAN)
            t, k = self._t_n, 3 * k
            return (t[k], t[k + 1], t[k + 2])
        k, inside, _, _ = self._cells(x, y)
        n = self._normals.reshape(-1, 3)[k]
        return np.where(inside[..., None], n, np.nan)

    def slope(self, x: ArrayLike, y: ArrayLike) -> tuple[Any, Any]:
        """Slope magnitude gamma_m and uphill azimuth of the containing cell (piecewise constant).

        Parameters
        ----------
        x, y : float or array, m

        Returns
        -------
        gamma_m : float or array, rad
            >= 0; NaN where there is no ground.
        uphill_azimuth : float or array, rad
            Yaw of the uphill direction in (-pi, pi]; 0 on level cells; NaN where no ground.
        """
        if type(x) in _SCALAR and type(y) in _SCALAR:
            k = self._cell_at(x, y)[0]
            return (self._t_slope[k], self._t_az[k]) if k >= 0 else (_NAN, _NAN)
        k, inside, _, _ = self._cells(x, y)
        return self._gather(self._slope, k, inside), self._gather(self._azimuth, k, inside)

    def slope_and_heading(self, x: ArrayLike, y: ArrayLike, yaw: ArrayLike) -> tuple[Any, Any]:
        """Signed slope gamma and relative heading psi for travel at ``yaw`` from (x, y).

        ``delta = wrap(yaw - uphill_azimuth)`` into [-pi, pi); if ``|delta| <= pi/2``:
        ``gamma = +gamma_m``, ``psi = |delta|`` (climbing), else ``gamma = -gamma_m``,
        ``psi = pi - |delta|`` (descending): Table 1's convention, psi in [0, pi/2]. Per cell, like
        :meth:`slope`. On level cells gamma is 0 and psi follows the formula with azimuth 0.

        Parameters
        ----------
        x, y : float or array, m
        yaw : float or array, rad
            Direction of travel.

        Returns
        -------
        gamma : float or array, rad
            NaN where there is no ground.
        psi : float or array, rad
            NaN where there is no ground.
        """
        if type(x) in _SCALAR and type(y) in _SCALAR and type(yaw) in _SCALAR:
            k = self._cell_at(x, y)[0]
            if k >= 0:
                return raster.slope_and_heading_scalar(self._t_slope[k], self._t_az[k], yaw)
            return _NAN, _NAN
        g, az = self.slope(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        return raster.slope_and_heading(g, az, yaw)

