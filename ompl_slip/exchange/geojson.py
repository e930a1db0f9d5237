"""A plan's path as GeoJSON, in the terrain's map coordinates, for QGIS and other GIS tools.

One Feature: the path's states as a LineString, with the plan's status, planner, duration and
goal distance as properties. Coordinates are in the terrain's map CRS (the DEM file's): a
projected DEM's own coordinates, or longitude/latitude for a geographic DEM that was reprojected
to plan on. The CRS is named in the (GeoJSON 2008) ``crs`` member that QGIS and GDAL read, by its
authority code when it has one ("urn:ogc:def:crs:EPSG::32633", "urn:ogc:def:crs:IAU_2015::49911");
``crs_wkt`` (a foreign member) always carries its full WKT. RFC 7946 readers that ignore ``crs``
take the coordinates as WGS84 longitude/latitude, which they are for an Earth DEM in EPSG:4326.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError

__all__ = ["path_geojson", "write_path_geojson"]


def _urn(crs_wkt: str) -> str | None:
    from rasterio.crs import CRS

    try:
        auth = CRS.from_wkt(crs_wkt).to_authority()
    except Exception:
        return None
    return f"urn:ogc:def:crs:{auth[0]}::{auth[1]}" if auth else None


def path_geojson(result: Any) -> dict[str, Any]:
    """The GeoJSON FeatureCollection of a :class:`~ompl_slip.planning.plan_result.PlanResult`'s path.

    Raises
    ------
    ParameterError
        The plan has no path, or its terrain has no CRS (not from a georeferenced DEM).
    """
    georef = result.problem.terrain.georef
    if georef is None:
        raise ParameterError(
            f"GeoJSON needs a georeferenced terrain; {result.problem.terrain.source} has no CRS (write .json or .csv)"
        )
    states = np.asarray(result.states, dtype=float)
    if len(states) == 0:
        raise ParameterError(f"the plan has no path to write as GeoJSON (status: {result.status})")
    x, y = georef.to_map(states[:, 0], states[:, 1])
    coords = [[float(a), float(b)] for a, b in zip(np.atleast_1d(x), np.atleast_1d(y))]
    if len(coords) == 1:
        coords.append(list(coords[0]))  # a LineString needs two positions: the rover stands still
    duration = float(result.duration)
    props = {
        "status": result.status, "solved": bool(result.solved), "planner": result.planner_ran,
        "duration_s": duration if math.isfinite(duration) else None,
        "goal_distance_m": float(result.goal_distance) if math.isfinite(result.goal_distance) else None,
        "terrain": result.problem.terrain.source, "crs": georef.map_name,
    }
    doc: dict[str, Any] = {
        "type": "FeatureCollection",
        "name": "ompl-slip plan",
        "features": [{"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
                      "properties": props}],
        "crs_wkt": georef.map_crs,
    }
    urn = _urn(georef.map_crs)
    if urn is not None:
        doc["crs"] = {"type": "name", "properties": {"name": urn}}
    return doc


def write_path_geojson(result: Any, path: str | os.PathLike[str]) -> None:
    """Write :func:`path_geojson` to ``path`` atomically (:func:`ompl_slip.outputs.atomic_write`)."""
    from ompl_slip.outputs import atomic_write

    doc = path_geojson(result)
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(doc, indent=1, allow_nan=False) + "\n")
