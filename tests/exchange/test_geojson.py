"""Plans on georeferenced DEMs: the CRS in JSON/CSV, map coordinates in, GeoJSON out (the CLI)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ompl_slip.cli import main

rasterio = pytest.importorskip("rasterio")
from rasterio.transform import from_origin  # noqa: E402

UTM_X, UTM_Y = 500000.0, 4200000.0  # north-west corner of the test DEMs, m


def _write(path, z_north_first, transform, crs):
    with rasterio.open(path, "w", driver="GTiff", height=z_north_first.shape[0], width=z_north_first.shape[1],
                       count=1, dtype="float64", crs=crs, transform=transform) as dst:
        dst.write(z_north_first, 1)


@pytest.fixture(scope="module")
def utm_dem(tmp_path_factory):
    """40 m x 40 m of gentle 3 deg ground rising east, at 0.5 m, in UTM zone 33N (EPSG:32633)."""
    path = tmp_path_factory.mktemp("dem") / "utm.tif"
    x = (np.arange(80) + 0.5) * 0.5
    _write(path, np.tile(math.tan(math.radians(3.0)) * x, (80, 1)), from_origin(UTM_X, UTM_Y, 0.5, 0.5), "EPSG:32633")
    return path


def _plan(capsys, argv):
    code = main(["plan", *argv, "--seed", "1", "--time", "10", "--first-solution"])
    return code, capsys.readouterr()


def test_plan_on_a_utm_dem_keeps_its_crs_in_every_output(tmp_path, capsys, utm_dem):
    # Start and goal are UTM coordinates: a projected DEM's x, y are its map coordinates. The
    # window cuts the 20 m x 20 m south-west quarter out of the DEM.
    sx, sy, gx, gy = UTM_X + 3.0, UTM_Y - 37.0, UTM_X + 3.0, UTM_Y - 27.0
    box = [str(v) for v in (UTM_X, UTM_Y - 40.0, UTM_X + 20.0, UTM_Y - 20.0)]
    common = ["--terrain", str(utm_dem), "--bounds", *box, "--start", str(sx), str(sy), "90", "--goal", str(gx), str(gy)]
    code, out = _plan(capsys, [*common, "--output", str(tmp_path / "p.geojson")])
    assert code == 0, out.err
    # the window's 40 x 40 posts (pixel centres) have 39 x 39 patches between them: the cells
    assert "39 x 39 cells of 0.5 m" in out.out and "x, y in EPSG:32633" in out.out
    doc = json.loads((tmp_path / "p.geojson").read_text())
    assert doc["crs"] == {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32633"}}
    assert rasterio.crs.CRS.from_wkt(doc["crs_wkt"]).to_epsg() == 32633
    feature = doc["features"][0]
    line = np.array(feature["geometry"]["coordinates"])
    assert feature["geometry"]["type"] == "LineString" and feature["properties"]["solved"] is True
    assert line[0] == pytest.approx([sx, sy]) and np.hypot(*(line[-1] - [gx, gy])) <= 0.5  # UTM metres

    code, out = _plan(capsys, [*common, "--output", str(tmp_path / "p.json")])
    assert code == 0, out.err
    plan = json.loads((tmp_path / "p.json").read_text())
    assert plan["terrain"]["crs"]["name"] == "EPSG:32633" and "map_crs" not in plan["terrain"]["crs"]
    assert plan["states"][0][:2] == pytest.approx([sx, sy])
    code, out = _plan(capsys, [*common, "--output", str(tmp_path / "p.csv")])
    assert code == 0, out.err
    header = [ln for ln in (tmp_path / "p.csv").read_text().splitlines() if ln.startswith("# terrain:")]
    assert json.loads(header[0][len("# terrain: "):])["crs"]["name"] == "EPSG:32633"


def test_map_coordinates_on_a_reprojected_geographic_dem(tmp_path, capsys):
    # 0.0006 deg x 0.0006 deg of level ground near (10 E, 45 N) at 0.00001 deg (~0.8 m x 1.1 m).
    path = tmp_path / "lonlat.tif"
    _write(path, np.zeros((60, 60)), from_origin(10.0, 45.0006, 0.00001, 0.00001), "EPSG:4326")
    lon0, lat0, lat1 = 10.0003, 45.0001, 45.0002  # start and goal 0.0001 deg of latitude apart: 11.1 m
    common = ["--terrain", str(path), "--reproject", "--map-coordinates",
              "--start", str(lon0), str(lat0), "90", "--goal", str(lon0), str(lat1)]
    code, out = _plan(capsys, [*common, "--output", str(tmp_path / "p.geojson")])
    assert code == 0, out.err
    assert "x, y in local transverse Mercator at (10.000300, 45.000300) on EPSG:4326" in out.out
    doc = json.loads((tmp_path / "p.geojson").read_text())
    assert doc["crs"]["properties"]["name"] == "urn:ogc:def:crs:EPSG::4326"  # back in the file's lon/lat
    line = np.array(doc["features"][0]["geometry"]["coordinates"])
    assert line[0] == pytest.approx([lon0, lat0], abs=1e-9)
    # Within the goal tolerance (0.5 m = 4.5e-6 deg of latitude) of the goal, in degrees.
    assert abs(line[-1][1] - lat1) < 4.6e-6 and abs(line[-1][0] - lon0) < 6.4e-6
    code, out = _plan(capsys, [*common, "--output", str(tmp_path / "p.json")])
    crs = json.loads((tmp_path / "p.json").read_text())["terrain"]["crs"]
    assert crs["map_crs"]["name"] == "EPSG:4326" and crs["name"].startswith("local transverse Mercator")


def test_geojson_and_map_coordinates_need_a_crs(tmp_path, capsys):
    np.save(tmp_path / "d.npy", np.zeros((40, 40)))
    common = ["--terrain", str(tmp_path / "d.npy"), "--cell-size", "0.5", "--start", "3", "3", "90", "--goal", "3", "8"]
    code, out = _plan(capsys, [*common, "--output", str(tmp_path / "p.geojson")])
    assert code == 2 and "GeoJSON needs a georeferenced terrain" in out.err and len(out.err.strip().splitlines()) == 1
    assert not (tmp_path / "p.geojson").exists()
    code, out = _plan(capsys, [*common, "--map-coordinates"])
    assert code == 2 and "--map-coordinates" in out.err and "has no CRS" in out.err
