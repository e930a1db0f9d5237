"""Where a terrain sits on its body: the CRS of its x, y, and map coordinates in and out.

A terrain read from a georeferenced DEM keeps the DEM's CRS: in a projected CRS (metres) its x, y
*are* the map coordinates (UTM eastings and northings, a Mars equirectangular projection...); a
geographic DEM (degrees) reprojected onto a local transverse Mercator has x, y in metres in that
projection, and :meth:`Georeference.to_terrain` / :meth:`Georeference.to_map` convert the file's
longitudes and latitudes. rasterio does the transforms (imported when one is asked for).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError
from numpy.typing import ArrayLike, NDArray

__all__ = ["Georeference"]


@dataclass(frozen=True)
class Georeference:
    """The CRS of a terrain's x, y and of the file it came from.

    Attributes
    ----------
    crs : str
        WKT of the CRS the terrain's x, y are in (metres).
    name : str
        Short name of ``crs`` ("EPSG:32633", "IAU_2015:49911", or the CRS's own name).
    map_crs : str
        WKT of the CRS of the file's coordinates ("map coordinates"): ``crs`` itself for a
        projected DEM, the geographic CRS (degrees) of a reprojected one.
    map_name : str
        Short name of ``map_crs``.
    """

    crs: str
    name: str
    map_crs: str
    map_name: str

    @property
    def reprojected(self) -> bool:
        """True when the terrain's x, y differ from the file's coordinates (a geographic DEM)."""
        return self.map_crs != self.crs

    def to_terrain(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Map coordinates (the file's CRS) -> the terrain's x, y (m)."""
        return self._transform(self.map_crs, self.crs, x, y)

    def to_map(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The terrain's x, y (m) -> map coordinates (the file's CRS)."""
        return self._transform(self.crs, self.map_crs, x, y)

    def yaw_to_terrain(self, x: float, y: float, yaw_map: float) -> float:
        """A heading given in map coordinates (counter-clockwise from the map's +x, rad) as a yaw
        in the terrain's x, y at the map point (x, y): the direction of a short step, transformed."""
        if not self.reprojected:
            return float(yaw_map)
        step = 1e-7  # degrees: ~1 cm on Mars
        xs = [x, x + step * math.cos(yaw_map)]
        ys = [y, y + step * math.sin(yaw_map)]
        tx, ty = self.to_terrain(xs, ys)
        return math.atan2(float(ty[1] - ty[0]), float(tx[1] - tx[0]))

    @staticmethod
    def _transform(src: str, dst: str, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if src == dst:
            return xa.astype(float), ya.astype(float)
        from rasterio.crs import CRS
        from rasterio.warp import transform

        try:
            tx, ty = transform(CRS.from_wkt(src), CRS.from_wkt(dst), xa.ravel().tolist(), ya.ravel().tolist())
        except Exception as exc:   # PROJ: an invalid latitude (lon and lat swapped), outside the projection
            raise ParameterError(f"cannot transform {_points(xa, ya)} from {CRS.from_wkt(src).to_string() or 'the map CRS'} "
                                 f"({' '.join(str(exc).split())})") from None
        tx, ty = np.asarray(tx, dtype=float).reshape(xa.shape), np.asarray(ty, dtype=float).reshape(ya.shape)
        if not (np.isfinite(tx).all() and np.isfinite(ty).all()):
            raise ParameterError(f"cannot transform {_points(xa, ya)}: outside the domain of the terrain's projection")
        return tx, ty

    def as_dict(self) -> dict[str, Any]:
        """What an output says about its coordinates: the CRS name and WKT of x, y, and of the map."""
        out: dict[str, Any] = {"name": self.name, "wkt": self.crs}
        if self.reprojected:
            out["map_crs"] = {"name": self.map_name, "wkt": self.map_crs}
        return out


def _points(x: NDArray[np.float64], y: NDArray[np.float64]) -> str:
    """The first few points, for a message."""
    pts = [f"({a:.8g}, {b:.8g})" for a, b in zip(x.ravel()[:3], y.ravel()[:3])]
    return ", ".join(pts) + (" ..." if x.size > 3 else "")
