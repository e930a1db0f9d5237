"""DEM rasters in: ``.npy`` arrays and GeoTIFF files.

:func:`read_dem` returns heights with row ``i`` going with +y, the cell size and the origin;
every failure is a one-line :class:`~ompl_slip.errors.TerrainError` naming the file.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_slip.errors import TerrainError
from ompl_slip.terrain_io import DEM_EXTENSIONS, check_path, one_line
from ompl_slip.tolerances import TOL

__all__ = ["DemData", "read_dem"]

log = logging.getLogger(__name__)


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
    check_path(p)
    suffix = p.suffix.lower()
    if suffix == ".npy":
        try:
            z = np.load(p, allow_pickle=False)
        except Exception as exc:
            raise TerrainError(f"{p}: cannot read as a .npy array ({one_line(exc)})") from None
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
        raise TerrainError(f"{p}: cannot read as a TIFF ({one_line(exc)})") from None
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
