"""DEM rasters in: ``.npy`` arrays, and every raster format GDAL reads through rasterio.

GeoTIFF, PDS3 ``.IMG`` (HiRISE and CTX DTMs), ISIS3 cubes, VRT, ...: :func:`read_dem` opens the
file with rasterio (the ``dem`` extra), reads only the window a ``bounds`` asks for, applies the
band's scale and offset, turns nodata into holes, and takes the origin and cell size from the
geotransform. Coordinates stay in the file's CRS when it is projected (metres); a geographic CRS
(degrees) is refused unless ``reproject=True``, which warps the window onto a local transverse
Mercator (metres, centred on the window, on the file's own body: Mars stays Mars).

Every failure is a one-line :class:`~ompl_slip.errors.TerrainError` naming the file.
"""

from __future__ import annotations

import logging
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from ompl_slip.errors import TerrainError
from ompl_slip.terrain.loading import DEFAULT_MAX_CELLS, check_cells, check_path, one_line
from ompl_slip.tolerances import TOL

__all__ = ["DemData", "DemWindow", "check_bounds", "crs_name", "crs_name_of_wkt", "local_metric_crs", "read_dem"]

log = logging.getLogger(__name__)

#: How the heights of a geographic DEM are resampled onto the local metric grid (rasterio.warp).
REPROJECT_RESAMPLING = "bilinear"

#: A window or a raster's extent, (xmin, ymin, xmax, ymax) in the file's coordinates.
Bounds = tuple[float, float, float, float]


@dataclass(frozen=True)
class DemData:
    """A DEM as read from a file: heights with row ``i`` going with +y, cell size and origin.

    Attributes
    ----------
    heights : (ny, nx) array, m
        NaN where the file has nodata.
    cell_size : float, m
    origin : (x0, y0), m
        Lower-left corner of cell (0, 0), in ``crs``.
    crs : str or None
        WKT of the CRS the x, y are in; None when the file has none (``.npy``).
    crs_name : str or None
        Short name of ``crs`` for messages and outputs ("EPSG:32633", or the CRS's own name).
    source_crs : str or None
        WKT of the file's CRS when it differs from ``crs`` (a geographic DEM reprojected).
    """

    heights: NDArray[np.float64]
    cell_size: float
    origin: tuple[float, float]
    crs: str | None = None
    crs_name: str | None = None
    source_crs: str | None = None


def check_bounds(bounds: Any, name: str) -> Bounds:
    """``(xmin, ymin, xmax, ymax)`` as floats, or a one-line TerrainError naming ``bounds``."""
    try:
        xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    except (TypeError, ValueError):
        raise TerrainError(f"{name}: bounds must be (xmin, ymin, xmax, ymax), got {bounds!r}") from None
    if not all(math.isfinite(v) for v in (xmin, ymin, xmax, ymax)):
        raise TerrainError(f"{name}: bounds must be finite, got {bounds!r}")
    if not (xmax > xmin and ymax > ymin):
        raise TerrainError(
            f"{name}: empty window: bounds ({xmin:.10g}, {ymin:.10g}, {xmax:.10g}, {ymax:.10g}) need xmax > xmin and ymax > ymin"
        )
    return xmin, ymin, xmax, ymax


def _window(
    bounds: Bounds,
    raster: Bounds,
    pixel: tuple[float, float],
    name: str,
    units: str,
) -> tuple[int, int, int, int]:
    """Columns [c0, c1) and rows [r0, r1) of the pixels a ``bounds`` window touches, counted from
    the raster's (xmin, ymin) corner with pixels ``pixel`` = (dx, dy) > 0; errors for a window
    outside the raster or thinner than a pixel."""
    xmin, ymin, xmax, ymax = bounds
    rx0, ry0, rx1, ry1 = raster
    if xmax <= rx0 or xmin >= rx1 or ymax <= ry0 or ymin >= ry1:
        raise TerrainError(
            f"{name}: window ({xmin:.10g}, {ymin:.10g}, {xmax:.10g}, {ymax:.10g}) is outside the raster, which covers "
            f"({rx0:.10g}, {ry0:.10g}, {rx1:.10g}, {ry1:.10g}) {units}"
        )
    snap = TOL.terrain_grid_snap
    nx = round((rx1 - rx0) / pixel[0])
    ny = round((ry1 - ry0) / pixel[1])
    c0 = max(0, math.floor((xmin - rx0) / pixel[0] + snap))
    c1 = min(nx, math.ceil((xmax - rx0) / pixel[0] - snap))
    r0 = max(0, math.floor((ymin - ry0) / pixel[1] + snap))
    r1 = min(ny, math.ceil((ymax - ry0) / pixel[1] - snap))
    if c1 <= c0 or r1 <= r0:
        raise TerrainError(
            f"{name}: empty window: bounds ({xmin:.10g}, {ymin:.10g}, {xmax:.10g}, {ymax:.10g}) cover no whole "
            f"pixel centre of {pixel[0]:g} x {pixel[1]:g} {units} pixels"
        )
    if xmin < rx0 or ymin < ry0 or xmax > rx1 or ymax > ry1:
        log.info("%s: window clipped to the raster's extent", name)
    return c0, c1, r0, r1


class DemWindow(TypedDict, total=False):
    """The keyword options of :func:`read_dem` that the terrain's loaders pass on to it unchanged
    (``**window`` of :meth:`Terrain.from_dem <ompl_slip.terrain.terrain.Terrain.from_dem>`): their
    meaning and defaults are :func:`read_dem`'s, the one definition."""

    bounds: Bounds | None
    reproject: bool
    resolution: float | None
    max_cells: int


def read_dem(
    path: str | os.PathLike[str],
    cell_size: float | None = None,
    origin: tuple[float, float] | None = None,
    *,
    bounds: Bounds | None = None,
    reproject: bool = False,
    resolution: float | None = None,
    max_cells: int = DEFAULT_MAX_CELLS,
) -> DemData:
    """Read a DEM raster file, or the window of it that ``bounds`` asks for.

    Parameters
    ----------
    path : str or os.PathLike
        ``.npy``: a 2-D float array ``z[i, j]`` with row ``i`` going with +y (row 0 is the lowest
        y, as in :meth:`Terrain.from_heightmap`); needs ``cell_size``. Anything else is opened
        with rasterio (GDAL): band 1 holds the heights; row 0 of a north-up raster is north and
        is flipped here; the band's scale and offset are applied; nodata (and GDAL's mask)
        becomes NaN (a hole).
    cell_size : float, m, optional
        Required for ``.npy`` and for a raster without a geotransform; otherwise the file's pixel
        size is used and ``cell_size`` must not be given.
    origin : (x0, y0), m, optional
        Lower-left corner of cell (0, 0) for a ``.npy`` or ungeoreferenced raster (default (0, 0)).
    bounds : (xmin, ymin, xmax, ymax), optional
        Read only the pixels this window touches, in the file's coordinates (its CRS: metres, or
        degrees for a geographic DEM; the ``.npy`` frame given by ``cell_size`` and ``origin``).
        A window partly outside the raster is clipped to it.
    reproject : bool
        For a geographic DEM: warp it onto a local transverse Mercator (metres) centred on the
        window, with bilinear resampling. Without it a geographic DEM is refused.
    resolution : float, m, optional
        Cell size of the reprojected raster (default: the file's pixel size in metres at the
        window's centre, the smaller of its two sides). Ignored without reprojection (the caller
        resamples, see :meth:`Terrain.load`).
    max_cells : int
        Largest window to read (and raster to reproject onto), cells; see
        :func:`ompl_slip.terrain.loading.check_cells`.

    Raises
    ------
    TerrainError
        Missing or unreadable file (a corrupt label names GDAL's complaint), not one band of
        heights, missing cell size, a rotated or sheared geotransform, non-square pixels, a
        geographic CRS without ``reproject``, an empty window or one outside the raster, a window
        with nodata only, too many cells, rasterio not installed (names the ``dem`` extra).
    """
    p = Path(path)
    check_path(p)
    name = str(p)
    box = None if bounds is None else check_bounds(bounds, name)
    cell_size = _length(name, "cell_size", cell_size)
    resolution = _length(name, "resolution", resolution)
    if origin is not None:
        if isinstance(origin, str | bytes) or not hasattr(origin, "__len__") or len(origin) != 2 or not all(
                _real(v) and math.isfinite(v) for v in origin):
            raise TerrainError(f"{name}: origin must be (x0, y0), two finite numbers of metres, got {origin!r}")
        origin = (float(origin[0]), float(origin[1]))
    if p.suffix.lower() == ".npy":
        if reproject:
            raise TerrainError(f"{name}: a .npy DEM has no CRS to reproject from")
        return _read_npy(p, cell_size, origin, box, max_cells)
    return _read_gdal(p, cell_size, origin, box, reproject, resolution, max_cells)


def _real(v: Any) -> bool:
    """A real number, not a string, boolean or complex (numpy reals included)."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _length(name: str, what: str, value: Any) -> float | None:
    """A positive finite length in metres (or None); strings are not numbers."""
    if value is None:
        return None
    if not (_real(value) and math.isfinite(value) and value > 0):
        raise TerrainError(f"{name}: {what} must be a positive finite number of metres, got {value!r}")
    return float(value)


#: Largest extent a DEM may span, m: more than any planetary body's circumference (Jupiter's is
#: 4.5e8 m); beyond it the pixel size is a unit or file error, and coordinates would overflow.
MAX_DEM_EXTENT_M = 1e9


def _check_extent(name: str, raster: Bounds, units: str) -> None:
    if units == "m" and not all(math.isfinite(v) and abs(v) <= MAX_DEM_EXTENT_M for v in raster):
        raise TerrainError(f"{name}: the raster spans ({raster[0]:.3g}, {raster[1]:.3g}) to ({raster[2]:.3g}, "
                           f"{raster[3]:.3g}) m, beyond +-{MAX_DEM_EXTENT_M:g} m: check the pixel size and units")


def _read_npy(p: Path, cell_size: float | None, origin: tuple[float, float] | None, box: Bounds | None,
              max_cells: int) -> DemData:
    name = str(p)
    try:
        z = np.load(p, mmap_mode="r", allow_pickle=False)
    except Exception as exc:
        raise TerrainError(f"{name}: cannot read as a .npy array ({one_line(exc)})") from None
    if cell_size is None:
        raise TerrainError(f"{name}: a .npy DEM carries no cell size; pass cell_size (m)")
    if z.ndim != 2 or z.shape[0] < 1 or z.shape[1] < 1:
        raise TerrainError(f"{name}: a .npy DEM must be a non-empty 2-D array (ny, nx), got shape {z.shape}")
    if not (np.issubdtype(z.dtype, np.floating) or np.issubdtype(z.dtype, np.integer)):
        raise TerrainError(f"{name}: a .npy DEM must hold numbers, got dtype {z.dtype}")
    h = float(cell_size)
    x0, y0 = (0.0, 0.0) if origin is None else (float(origin[0]), float(origin[1]))
    ny, nx = z.shape
    _check_extent(name, (x0, y0, x0 + nx * h, y0 + ny * h), "m")
    r0, r1, c0, c1 = 0, ny, 0, nx
    if box is not None:
        c0, c1, r0, r1 = _window(box, (x0, y0, x0 + nx * h, y0 + ny * h), (h, h), name, "m")
    _check_read(r1 - r0, c1 - c0, name, max_cells, box)
    heights = np.array(z[r0:r1, c0:c1], dtype=np.float64)
    _check_some_ground(heights, name, box)
    return DemData(heights, h, (x0 + c0 * h, y0 + r0 * h))


def _check_read(rows: int, cols: int, name: str, max_cells: int, box: Any) -> None:
    """The memory guard before reading: the DEM or its window must fit in ``max_cells``."""
    what = "the window holds" if box is not None else "the DEM has"
    check_cells(rows * cols, name, max_cells, f"{what} {rows} x {cols} =", window_hint=box is None)


def _check_some_ground(heights: NDArray[np.float64], name: str, box: Any) -> None:
    if np.isnan(heights).all():
        where = "the window holds" if box is not None else "the raster holds"
        raise TerrainError(f"{name}: {where} nodata only: no ground")


def _rasterio(name: str) -> Any:
    try:
        import rasterio
    except ModuleNotFoundError:
        raise TerrainError(
            f"{name}: reading DEM rasters (GeoTIFF, PDS3 IMG, ISIS3, ...) needs rasterio, which is not "
            f"installed; install the dem extra: pip install 'ompl-slip[dem]'"
        ) from None
    return rasterio


def crs_name(crs: Any) -> str:
    """Short name of a rasterio CRS: its authority code ("EPSG:32633", "IAU_2015:49900") when it
    has one, else its own name from the WKT."""
    try:
        auth = crs.to_authority()
    except Exception:
        auth = None
    if auth:
        return f"{auth[0]}:{auth[1]}"
    wkt = crs.to_wkt()
    start = wkt.find('"')
    return (wkt[start + 1 : wkt.find('"', start + 1)] if start >= 0 else wkt[:60]).strip() or "unnamed CRS"


def crs_name_of_wkt(wkt: str) -> str:
    """:func:`crs_name` of a CRS given as WKT."""
    from rasterio.crs import CRS

    return crs_name(CRS.from_wkt(wkt))


def _read_gdal(p: Path, cell_size: float | None, origin: tuple[float, float] | None, box: Bounds | None,
               reproject: bool, resolution: float | None, max_cells: int) -> DemData:
    name = str(p)
    rasterio = _rasterio(name)
    from rasterio.errors import NotGeoreferencedWarning
    from rasterio.windows import Window

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            src = rasterio.open(p)
    except Exception as exc:
        raise TerrainError(f"{name}: cannot read as a DEM raster (GDAL: {one_line(exc)})") from None
    with src:
        if src.count != 1:
            raise TerrainError(f"{name}: expected one band of heights, got {src.count} bands")
        t = src.transform
        georeferenced = not t.is_identity or src.crs is not None
        if not georeferenced:
            if cell_size is None:
                raise TerrainError(f"{name}: the raster has no georeferencing (geotransform); pass cell_size (m)")
            h = float(cell_size)
            x0, y0 = (0.0, 0.0) if origin is None else (float(origin[0]), float(origin[1]))
            rows_north_first = False  # an image without a geotransform: row 0 is y0, as for .npy
            dx = dy = h
            raster = (x0, y0, x0 + src.width * h, y0 + src.height * h)
        else:
            if cell_size is not None or origin is not None:
                raise TerrainError(
                    f"{name}: the file's geotransform gives its cell size and origin; cell_size and origin "
                    f"apply to .npy and ungeoreferenced rasters only"
                )
            if t.b != 0.0 or t.d != 0.0:
                raise TerrainError(
                    f"{name}: rotated or sheared geotransform ({t.a:g}, {t.b:g}, {t.d:g}, {t.e:g}) is not "
                    f"supported; warp it north-up first (gdalwarp)"
                )
            dx, dy = abs(t.a), abs(t.e)
            rows_north_first = t.e < 0.0
            xs = (t.c, t.c + t.a * src.width)
            ys = (t.f, t.f + t.e * src.height)
            raster = (min(xs), min(ys), max(xs), max(ys))
        crs = src.crs
        geographic = crs is not None and crs.is_geographic
        units = "deg" if geographic else "m"
        _check_extent(name, raster, units)
        if np.dtype(src.dtypes[0]).kind == "c":
            raise TerrainError(f"{name}: the band holds complex numbers ({src.dtypes[0]}); heights are real")
        if geographic and not reproject:
            raise TerrainError(
                f"{name}: coordinates are geographic ({crs_name(crs)}, degrees); pass reproject=True "
                f"(--reproject) to warp it onto a local metric projection, or reproject it yourself "
                f"(gdalwarp -t_srs)"
            )
        if crs is not None and not geographic and not _metres(crs):
            raise TerrainError(f"{name}: the CRS {crs_name(crs)} is not in metres; reproject it to a metric CRS")
        if not geographic and abs(dx - dy) > TOL.terrain_grid_snap * max(dx, dy):
            raise TerrainError(
                f"{name}: pixels must be square, got {dx:g} x {dy:g} m; resample the DEM (gdalwarp -tr)"
            )
        c0, c1, r0, r1 = 0, src.width, 0, src.height  # from the (xmin, ymin) corner
        if box is not None:
            c0, c1, r0, r1 = _window(box, raster, (dx, dy), name, units)
        _check_read(r1 - r0, c1 - c0, name, max_cells, box)
        # rasterio counts rows from the first stored row (north for a north-up raster) and
        # columns from the first stored column (west unless the x pixel size is negative).
        col_off = c0 if (not georeferenced or t.a > 0) else src.width - c1
        row_off = src.height - r1 if rows_north_first else r0
        window = Window(col_off, row_off, c1 - c0, r1 - r0)
        try:
            band = src.read(1, window=window, masked=True)
        except Exception as exc:
            raise TerrainError(f"{name}: cannot read the raster's pixels (GDAL: {one_line(exc)})") from None
        scale = src.scales[0] if src.scales else 1.0
        offset = src.offsets[0] if src.offsets else 0.0
        z = band.astype(np.float64).filled(np.nan) * scale + offset
        z[~np.isfinite(z)] = np.nan
        if rows_north_first:
            z = z[::-1]
        if georeferenced and t.a < 0:
            z = z[:, ::-1]
        z = np.ascontiguousarray(z)
        _check_some_ground(z, name, box)
        wx0, wy0 = raster[0] + c0 * dx, raster[1] + r0 * dy
        if not georeferenced:
            return DemData(z, dx, (wx0, wy0))
        if geographic:
            return _to_local_metric(z, (wx0, wy0), (dx, dy), crs, resolution, name, max_cells)
        if scale != 1.0 or offset != 0.0:
            log.info("%s: heights scaled by %g and offset by %g (the band's scale and offset)", name, scale, offset)
        return DemData(z, dx, (wx0, wy0), crs=None if crs is None else crs.to_wkt(),
                       crs_name=None if crs is None else crs_name(crs))


def _metres(crs: Any) -> bool:
    try:
        factor = crs.linear_units_factor[1]
    except Exception:  # no linear units reported: take the CRS's word for "metre" in its name
        return "metre" in (crs.linear_units or "").lower() or "meter" in (crs.linear_units or "").lower()
    return abs(float(factor) - 1.0) < 1e-12


def local_metric_crs(crs: Any, lon: float, lat: float) -> Any:
    """A transverse Mercator centred on (lon, lat), in metres, on the ellipsoid of the geographic
    ``crs`` (its PROJ definition with the projection swapped: Mars stays Mars).

    Conformal (slopes keep their directions), with a scale error below 1e-5 within 0.45 % of the
    body's radius of the centre (15 km on Mars, 28 km on Earth).
    """
    from rasterio.crs import CRS

    params = {k: v for k, v in CRS.from_user_input(crs).to_dict().items() if k not in ("proj", "no_defs", "type")}
    params.update(proj="tmerc", lat_0=float(lat), lon_0=float(lon), k_0=1.0, x_0=0.0, y_0=0.0, units="m")
    return CRS.from_dict(params)


def _to_local_metric(
    z: NDArray[np.float64],
    origin: tuple[float, float],
    pixel: tuple[float, float],
    crs: Any,
    resolution: float | None,
    name: str,
    max_cells: int,
) -> DemData:
    """The DEM warped onto a local transverse Mercator (m); any PROJ/GDAL failure is one line."""
    try:
        return _to_local_metric_checked(z, origin, pixel, crs, resolution, name, max_cells)
    except TerrainError:
        raise
    except Exception as exc:   # PROJ / GDAL: a window that leaves the projection's domain
        raise TerrainError(f"{name}: cannot reproject to a local metric CRS ({one_line(exc)}); "
                           f"cut a smaller window with bounds= (--bounds)") from None


def _to_local_metric_checked(z, origin, pixel, crs, resolution, name, max_cells) -> DemData:
    from affine import Affine
    from rasterio.warp import Resampling, reproject, transform

    ny, nx = z.shape
    lon_c = origin[0] + 0.5 * nx * pixel[0]
    lat_c = origin[1] + 0.5 * ny * pixel[1]
    dst_crs = local_metric_crs(crs, lon_c, lat_c)
    # The window's outline in the local projection (edges sampled: meridians converge).
    s = np.linspace(0.0, 1.0, 33)
    ex = np.concatenate([s * nx, np.full_like(s, nx), s[::-1] * nx, np.zeros_like(s)]) * pixel[0] + origin[0]
    ey = np.concatenate([np.zeros_like(s), s * ny, np.full_like(s, ny), s[::-1] * ny]) * pixel[1] + origin[1]
    px, py = transform(crs, dst_crs, ex.tolist(), ey.tolist())
    px, py = np.asarray(px, dtype=float), np.asarray(py, dtype=float)
    if not (np.isfinite(px).all() and np.isfinite(py).all()):
        raise TerrainError(f"{name}: the window leaves the domain of a local transverse Mercator; cut a smaller "
                           f"window with bounds= (--bounds)")
    if resolution is None:
        # the native pixel in metres at the centre: the smaller side
        cx, cy = transform(crs, dst_crs, [lon_c, lon_c + pixel[0], lon_c], [lat_c, lat_c, lat_c + pixel[1]])
        resolution = float(min(math.hypot(cx[1] - cx[0], cy[1] - cy[0]), math.hypot(cx[2] - cx[0], cy[2] - cy[0])))
    h = float(resolution)
    x0, y0 = float(px.min()), float(py.min())
    nxo = max(1, math.ceil((px.max() - x0) / h - TOL.terrain_grid_snap))
    nyo = max(1, math.ceil((py.max() - y0) / h - TOL.terrain_grid_snap))
    check_cells(nxo * nyo, name, max_cells, f"reprojecting at {h:g} m makes a raster of {nyo} x {nxo} =")
    out = np.full((nyo, nxo), np.nan)
    try:
        reproject(
            source=np.ascontiguousarray(z[::-1]),  # north row first, as GDAL stores it
            destination=out,
            src_transform=Affine(pixel[0], 0.0, origin[0], 0.0, -pixel[1], origin[1] + ny * pixel[1]),
            src_crs=crs,
            src_nodata=np.nan,
            dst_transform=Affine(h, 0.0, x0, 0.0, -h, y0 + nyo * h),
            dst_crs=dst_crs,
            dst_nodata=np.nan,
            resampling=getattr(Resampling, REPROJECT_RESAMPLING),
        )
    except Exception as exc:
        raise TerrainError(f"{name}: cannot reproject to a local metric CRS ({one_line(exc)})") from None
    out = np.ascontiguousarray(out[::-1])
    _check_some_ground(out, name, True)
    log.info("%s: reprojected from %s to a local transverse Mercator at %g m", name, crs_name(crs), h)
    local_name = f"local transverse Mercator at ({lon_c:.6f}, {lat_c:.6f}) on {crs_name(crs)}"
    return DemData(out, h, (x0, y0), crs=dst_crs.to_wkt(), crs_name=local_name, source_crs=crs.to_wkt())
