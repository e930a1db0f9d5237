"""How a terrain source becomes a raster: which reader a file goes to, the raster's geometry, the
memory guard, and the one-line messages every reader gives.

The readers live in their own modules (one per family, like trimesh's ``exchange/``):
:mod:`ompl_slip.exchange.mesh` (meshes in and out) and :mod:`ompl_slip.exchange.dem` (DEM
rasters); the rasteriser in :mod:`ompl_slip.terrain.rasterize`; the shipped scenarios in
:mod:`ompl_slip.terrain.scenarios`. This module imports none of them, so they and
:mod:`ompl_slip.terrain.terrain` depend on it and not on each other in a cycle.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ompl_slip._compat import module_getattr
from ompl_slip.errors import TerrainError
from ompl_slip.tolerances import TOL

__all__ = [
    "DEFAULT_MAX_CELLS",
    "DEM_EXTENSIONS",
    "check_cells",
    "check_path",
    "memory_needed",
    "one_line",
    "raster_geometry",
]

#: File extensions read as DEM rasters by :func:`ompl_slip.exchange.dem.read_dem` (``.npy`` by
#: numpy, the others through GDAL: GeoTIFF, PDS3 IMG/LBL, ISIS3 cubes, VRT, USGS DEM, Esri ASCII
#: grids, JPEG 2000, netCDF, PDS4 XML labels); everything else is a mesh.
DEM_EXTENSIONS = (
    ".npy", ".tif", ".tiff", ".img", ".lbl", ".cub", ".vrt", ".dem", ".asc", ".jp2", ".nc", ".pds", ".xml",
)

#: Largest raster any terrain source agrees to build or read, cells (4096 x 4096); see
#: :func:`memory_needed` for what that costs.
DEFAULT_MAX_CELLS = 4096 * 4096

#: Measured peak memory per cell of building a terrain, its risk table and its risk map, bytes:
#: the slope of peak RSS against cells over 0.25M-4M cells (``benchmarks/bench_memory.py``,
#: benchmarks/RESULTS.md), where the checker's risk table dominates (the terrain alone peaks at
#: ~200 B/cell). See :func:`memory_needed`.
PEAK_BYTES_PER_CELL = 1030.0
#: Measured fixed part of that peak (the intercept of the same fit), bytes.
PEAK_BYTES_FIXED = 15e6


def one_line(exc: BaseException) -> str:
    """``"Type: message"`` of an exception on one line, for wrapping a dependency's error."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def check_path(path: Path) -> None:
    """Raise a TerrainError if ``path`` does not exist, is a directory or is a special file (a FIFO,
    ``/dev/zero``: :func:`ompl_slip.inputs.check_input_file`)."""
    from ompl_slip.inputs import check_input_file

    check_input_file(path, "terrain file", TerrainError)
    try:
        os.stat(path)
    except FileNotFoundError:
        raise TerrainError(f"{path}: no such file") from None
    except OSError as exc:              # a symbolic link loop, a permission problem...
        raise TerrainError(f"{path}: cannot open: {exc.strerror or exc}") from None
    if path.is_dir():
        raise TerrainError(f"{path}: is a directory, not a terrain file")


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
    check_cells(
        nx * ny, name, max_cells,
        f"resolution {resolution:g} m over {ex:.6g} m x {ey:.6g} m would make a raster of {_count(ny, 'd')} x {_count(nx, 'd')} =",
    )
    return (float(xy_min[0]), float(xy_min[1])), (ny, nx)


def memory_needed(cells: int) -> float:
    """Peak memory, bytes, to build a terrain of ``cells`` cells, its risk table and its risk map.

    The measured curve of ``benchmarks/bench_memory.py`` (peak RSS over the process's baseline,
    0.25M to 16M cells, a DEM and a mesh): :data:`PEAK_BYTES_PER_CELL` per cell plus
    :data:`PEAK_BYTES_FIXED`.
    """
    return PEAK_BYTES_FIXED + PEAK_BYTES_PER_CELL * float(cells)


def check_cells(cells: int, name: str, max_cells: int, what: str, *, window_hint: bool = True) -> None:
    """Raise a TerrainError if ``cells`` exceeds ``max_cells``, saying how much memory it needs.

    ``what`` starts the message ("read", "resolution 0.1 m over ... would make a raster of 4 x 4
    =", ...); the message ends with the options that reduce it: a coarser resolution, a window
    (``bounds``, ``--bounds``) where ``window_hint``, or a larger ``max_cells``.
    """
    if cells <= max_cells:
        return
    options = "use a coarser resolution" + (", a window (bounds=..., --bounds)" if window_hint else "")
    try:
        need = "~" + _human_bytes(memory_needed(cells))
    except OverflowError:               # a 1e300 m mesh: more cells than a float can count
        need = "more"
    raise TerrainError(
        f"{name}: {what} {_count(cells)} cells, which needs {need} of memory to build "
        f"and plan on, more than max_cells={max_cells:,} (~{_human_bytes(memory_needed(max_cells))}); "
        f"{options} or raise max_cells"
    )


def _count(n: int, spec: str = ",") -> str:
    """``n`` formatted with ``spec`` (``1,234,567``), or ``~1e+302`` for a count too long to read."""
    return format(n, spec) if n < 10**15 else f"~1e+{len(str(n)) - 1}"


def _human_bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000.0 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} PB"  # pragma: no cover


__getattr__, __dir__ = module_getattr(__name__)
