"""ompl_slip.exchange.dem: DEM rasters through rasterio (GeoTIFF, PDS3) and .npy, windows, CRS.

Every raster here is written by the test itself: GeoTIFFs with rasterio, a PDS3 DTM as a plain
text label followed by raw little-endian float32 samples (how HiRISE DTMs are stored).
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from ompl_slip import Terrain
from ompl_slip.errors import TerrainError

rasterio = pytest.importorskip("rasterio")
from rasterio.transform import Affine, from_origin  # noqa: E402

DEG = math.pi / 180.0
UTM_X, UTM_Y = 500000.0, 4200000.0  # a UTM-like north-west corner, m


def _write_tif(path, z_rows_as_stored, transform, crs="EPSG:32633", nodata=None, scale=1.0, offset=0.0, dtype=None):
    z = np.asarray(z_rows_as_stored)
    with rasterio.open(
        path, "w", driver="GTiff", height=z.shape[0], width=z.shape[1], count=1,
        dtype=dtype or z.dtype, crs=crs, transform=transform, nodata=nodata,
    ) as dst:
        dst.write(z.astype(dtype or z.dtype), 1)
        if scale != 1.0 or offset != 0.0:
            dst.scales, dst.offsets = (scale,), (offset,)


def _plane_north_up(rows, cols, s, gx=0.05, gy=0.02, z0=100.0):
    """Heights of z = z0 + gx (x - UTM_X) + gy (y - UTM_Y) at the pixel centres of a north-up
    raster with its north-west corner at (UTM_X, UTM_Y) and pixels of s m; row 0 is north."""
    cx = UTM_X + (np.arange(cols) + 0.5) * s
    cy = UTM_Y - (np.arange(rows) + 0.5) * s
    return z0 + gx * (cx[None, :] - UTM_X) + gy * (cy[:, None] - UTM_Y), cx, cy


def test_geotiff_north_up_with_nodata_scale_offset_and_crs(tmp_path):
    rows, cols, s = 16, 24, 2.0
    z, cx, cy = _plane_north_up(rows, cols, s)
    # Stored as int16 counts of 0.01 m above 90 m (z = 0.01 * raw + 90), nodata -32768.
    raw = np.round((z - 90.0) / 0.01).astype(np.int16)
    raw[3, 5] = -32768  # a hole at pixel (column 5, row 3)
    _write_tif(tmp_path / "dem.tif", raw, from_origin(UTM_X, UTM_Y, s, s), nodata=-32768, scale=0.01, offset=90.0)
    t = Terrain.from_dem(tmp_path / "dem.tif")
    # The posts are the pixel centres; the raster's cells are the patches between them: the
    # lower-left pixel's centre is the north-west corner less (rows - 0.5) s in y, plus s / 2 in x,
    # and there are (rows - 1) x (cols - 1) cells.
    assert t.origin == (UTM_X + s / 2, UTM_Y - (rows - 0.5) * s) and t.cell_size == s
    assert t.shape == (rows - 1, cols - 1)
    assert t.crs == "EPSG:32633" and not t.georef.reprojected
    # the missing post is the corner of four patches, none of them ground
    assert not t.contains(cx[5], cy[3]) and math.isnan(t.height(cx[5], cy[3]))
    assert t.mask.sum() == (rows - 1) * (cols - 1) - 4
    # Heights are the scaled counts: within half a count (0.005 m) of the plane.
    px, py = cx[10], cy[7]
    assert t.height(px, py) == pytest.approx(100.0 + 0.05 * (px - UTM_X) + 0.02 * (py - UTM_Y), abs=0.005)
    np.testing.assert_allclose(t.slope_magnitude[t.mask], math.atan(math.hypot(0.05, 0.02)), atol=2e-3)
    np.testing.assert_allclose(t.uphill_azimuth[t.mask], math.atan2(0.02, 0.05), atol=0.05)
    assert Terrain.load(tmp_path / "dem.tif").shape == (rows - 1, cols - 1)


def test_south_up_raster_gives_the_same_terrain(tmp_path):
    rows, cols, s = 8, 10, 1.0
    z, _, _ = _plane_north_up(rows, cols, s)
    _write_tif(tmp_path / "n.tif", z, from_origin(UTM_X, UTM_Y, s, s))
    # The same heights stored south row first, with a positive y pixel size from the south edge.
    _write_tif(tmp_path / "s.tif", z[::-1], Affine(s, 0.0, UTM_X, 0.0, s, UTM_Y - rows * s))
    north, south = Terrain.from_dem(tmp_path / "n.tif"), Terrain.from_dem(tmp_path / "s.tif")
    assert north.origin == south.origin == (UTM_X + s / 2, UTM_Y - (rows - 0.5) * s)   # the first post
    np.testing.assert_array_equal(north.heights, south.heights)


def test_window_by_bounds_reads_only_its_pixels(tmp_path):
    rows, cols, s = 40, 50, 1.0
    z, _, _ = _plane_north_up(rows, cols, s)
    _write_tif(tmp_path / "dem.tif", z, from_origin(UTM_X, UTM_Y, s, s))
    full = Terrain.from_dem(tmp_path / "dem.tif")
    # x from 10.5 to 20.2 m east of the corner touches columns 10..20 (11 columns); y from 5.5 to
    # 9.0 m above the south edge touches rows 5..8 counted from the south (4 rows).
    y_south = UTM_Y - rows * s
    box = (UTM_X + 10.5, y_south + 5.5, UTM_X + 20.2, y_south + 9.0)
    part = Terrain.load(tmp_path / "dem.tif", bounds=box)
    # those 4 x 11 posts: 3 x 10 patches from the first one's centre (10.5, 5.5)
    assert part.shape == (3, 10) and part.origin == (UTM_X + 10.5, y_south + 5.5)
    np.testing.assert_array_equal(part.heights, full.heights[5:8, 10:20])
    np.testing.assert_array_equal(part.ground.z, full.ground.z[5:9, 10:21])
    # A window half outside is clipped to the raster.
    clipped = Terrain.load(tmp_path / "dem.tif", bounds=(UTM_X - 100, y_south - 100, UTM_X + 3, y_south + 2))
    assert clipped.shape == (1, 2) and clipped.origin == (UTM_X + 0.5, y_south + 0.5)


def test_npy_window_and_memory_guard(tmp_path):
    z = np.arange(12 * 20, dtype=np.float32).reshape(12, 20)
    np.save(tmp_path / "d.npy", z)
    part = Terrain.load(tmp_path / "d.npy", cell_size=0.5, origin=(100.0, 50.0), bounds=(101.0, 51.0, 103.0, 52.0))
    # posts 2..3 x 2..5 (at 101.25 .. 102.75, 51.25 .. 51.75): 1 x 3 patches from the first post
    assert part.shape == (1, 3) and part.origin == (101.25, 51.25)
    np.testing.assert_array_equal(part.ground.z, z[2:4, 2:6])
    # The guard applies to .npy DEMs too, before reading: 240 cells against max_cells = 100.
    with pytest.raises(TerrainError, match=r"d\.npy: the DEM has 12 x 20 = 240 cells, which needs ~[\d.]+ [kMG]?B of memory to build "
                       r"and plan on, more than max_cells=100 \(~[\d.]+ [kMG]?B\); use a coarser resolution, "
                       r"a window \(bounds=\.\.\., --bounds\) or raise max_cells"):
        Terrain.load(tmp_path / "d.npy", cell_size=0.5, max_cells=100)


def test_geographic_dem_is_refused_or_reprojected_on_its_own_body(tmp_path):
    # 60 x 50 pixels of 0.0002 deg from (10 E, 45.01 N); heights rise 1 m per column (east).
    z = np.tile(np.arange(60, dtype=np.float64), (50, 1))
    transform = from_origin(10.0, 45.01, 0.0002, 0.0002)
    _write_tif(tmp_path / "earth.tif", z, transform, crs="EPSG:4326")
    with pytest.raises(TerrainError, match=r"earth\.tif: coordinates are geographic \(EPSG:4326, degrees\); pass "
                       r"reproject=True \(--reproject\) to warp it onto a local metric projection, or reproject "
                       r"it yourself \(gdalwarp -t_srs\)"):
        Terrain.load(tmp_path / "earth.tif")
    t = Terrain.load(tmp_path / "earth.tif", reproject=True)
    g = t.georef
    assert g.reprojected and g.map_name == "EPSG:4326" and t.crs.startswith("local transverse Mercator at (10.006")
    # A pixel is 0.0002 deg of longitude = 0.0002 * (pi / 180) * N cos(lat) on WGS84 at 45.005 N
    # (N = a / sqrt(1 - e^2 sin^2 lat) = 6388.8 km): 15.77 m. So the slope is atan(1 / 15.77), east.
    a, e2, lat = 6378137.0, 0.00669438, 45.005 * DEG
    pixel_east = 0.0002 * DEG * a / math.sqrt(1 - e2 * math.sin(lat) ** 2) * math.cos(lat)
    assert t.cell_size == pytest.approx(pixel_east, rel=1e-4)
    inner = t.mask & (t.heights > 2) & (t.heights < 57)
    np.testing.assert_allclose(np.median(t.slope_magnitude[inner]), math.atan(1 / pixel_east), rtol=1e-3)
    assert abs(np.median(t.uphill_azimuth[inner])) < 1e-3
    # Map coordinates go both ways; the window's centre is the projection's origin.
    x, y = g.to_terrain(10.006, 45.005)
    assert abs(float(x)) < 1e-6 and abs(float(y)) < 1e-6
    lon, lat_back = g.to_map(*g.to_terrain(10.001, 45.009))
    assert (float(lon), float(lat_back)) == pytest.approx((10.001, 45.009), abs=1e-10)

    # The same raster on a Mars sphere (R = 3396.19 km): the same 60 pixels span 3396190 / 6388800
    # of the width on Earth (cos(lat) aside): Mars stays Mars.
    mars = 'GEOGCS["Mars 2000",DATUM["D_Mars_2000",SPHEROID["Mars_2000_IAU_IAG",3396190.0,0.0]],PRIMEM["Greenwich",0],UNIT["Degree",0.0174532925199433]]'
    _write_tif(tmp_path / "mars.tif", z, transform, crs=rasterio.crs.CRS.from_wkt(mars))
    m = Terrain.load(tmp_path / "mars.tif", reproject=True)
    assert m.cell_size == pytest.approx(0.0002 * DEG * 3396190.0 * math.cos(lat), rel=1e-4)


def _write_pds3(path, z_north_first, scale=1.0, offset=0.0, missing_hex="FF7FFFFB", sample_offset=-20.5,
                line_offset=59274.5, map_scale=1.0, label_edit=None):
    """A PDS3 DTM as HiRISE ships it: an attached text label (fixed-length records, CRLF), then
    LINES x LINE_SAMPLES little-endian float32 samples (PC_REAL), north row first."""
    z = np.ascontiguousarray(z_north_first, dtype="<f4")
    ny, nx = z.shape
    rec = nx * 4
    template = (
        "PDS_VERSION_ID = PDS3\nRECORD_TYPE = FIXED_LENGTH\nRECORD_BYTES = {rec}\nFILE_RECORDS = {fr}\n"
        "LABEL_RECORDS = {lr}\n^IMAGE = {ip}\nOBJECT = IMAGE\n  LINES = {ny}\n  LINE_SAMPLES = {nx}\n"
        "  SAMPLE_TYPE = PC_REAL\n  SAMPLE_BITS = 32\n  BANDS = 1\n  MISSING_CONSTANT = 16#{missing}#\n"
        "  SCALING_FACTOR = {scale}\n  OFFSET = {offset}\nEND_OBJECT = IMAGE\n"
        "OBJECT = IMAGE_MAP_PROJECTION\n  MAP_PROJECTION_TYPE = \"EQUIRECTANGULAR\"\n"
        "  A_AXIS_RADIUS = 3396.19 <KM>\n  B_AXIS_RADIUS = 3396.19 <KM>\n  C_AXIS_RADIUS = 3396.19 <KM>\n"
        "  CENTER_LATITUDE = 0.0 <DEG>\n  CENTER_LONGITUDE = 180.0 <DEG>\n"
        "  LINE_FIRST_PIXEL = 1\n  LINE_LAST_PIXEL = {ny}\n  SAMPLE_FIRST_PIXEL = 1\n  SAMPLE_LAST_PIXEL = {nx}\n"
        "  MAP_SCALE = {map_scale} <METERS/PIXEL>\n  LINE_PROJECTION_OFFSET = {lo} <PIXEL>\n"
        "  SAMPLE_PROJECTION_OFFSET = {so} <PIXEL>\nEND_OBJECT = IMAGE_MAP_PROJECTION\nEND\n"
    )
    fields = dict(rec=rec, ny=ny, nx=nx, missing=missing_hex, scale=scale, offset=offset, map_scale=map_scale,
                  lo=line_offset, so=sample_offset)
    lr = 1
    while True:
        text = template.format(fr=lr + ny, lr=lr, ip=lr + 1, **fields)
        if label_edit:
            text = label_edit(text)
        text = text.replace("\n", "\r\n")
        if len(text) <= lr * rec:
            break
        lr += 1
    path.write_bytes(text.encode("ascii").ljust(lr * rec, b" ") + z.tobytes())


def test_pds3_dtm_label_and_raw_raster(tmp_path):
    ny, nx = 6, 8
    z = np.arange(ny * nx, dtype=np.float64).reshape(ny, nx)  # north row first
    missing = np.frombuffer(bytes.fromhex("FBFF7FFF"), "<f4")[0]  # 16#FF7FFFFB#, HiRISE's nodata
    stored = z.astype("<f4")
    stored[0, 0] = missing
    _write_pds3(tmp_path / "dtm.img", stored, scale=2.0, offset=-100.0)
    t = Terrain.load(tmp_path / "dtm.img")
    # The label's projection offsets count from the centre of sample/line 1 (PDS3), so the
    # north-west corner is x = -(SAMPLE_PROJECTION_OFFSET + 0.5) * MAP_SCALE = 20 m and
    # y = (LINE_PROJECTION_OFFSET + 0.5) * MAP_SCALE = 59275 m; 6 lines down: y0 = 59269 m.
    # the posts are the samples' centres, the cells the patches between them: from (20.5, 59269.5)
    assert t.origin == (20.5, 59269.5) and t.cell_size == 1.0 and t.shape == (ny - 1, nx - 1)
    assert t.crs.startswith("EQUIRECTANGULAR")
    north_first = t.ground.z[::-1]
    assert math.isnan(north_first[0, 0])  # the missing constant is a hole
    np.testing.assert_array_equal(north_first.ravel()[1:], 2.0 * z.ravel()[1:] - 100.0)  # scale, offset
    assert math.isnan(t.heights[-1, 0]) and t.mask.sum() == (ny - 1) * (nx - 1) - 1   # its one patch
    part = Terrain.load(tmp_path / "dtm.img", bounds=(21.2, 59270.5, 24.9, 59272.5))
    assert part.shape == (2, 3) and part.origin == (21.5, 59270.5)


def test_bad_inputs_have_one_line_errors(tmp_path, monkeypatch):
    s = 1.0
    z, _, _ = _plane_north_up(10, 10, s)
    _write_tif(tmp_path / "dem.tif", z, from_origin(UTM_X, UTM_Y, s, s))
    with pytest.raises(TerrainError, match=r"dem\.tif: empty window: bounds \(500000, 4200000, 500000, 4200000\) "
                       r"need xmax > xmin and ymax > ymin"):
        Terrain.load(tmp_path / "dem.tif", bounds=(UTM_X, UTM_Y, UTM_X, UTM_Y))
    with pytest.raises(TerrainError, match=r"dem\.tif: window \(0, 0, 10, 10\) is outside the raster, which covers "
                       r"\(500000, 4199990, 500010, 4200000\) m"):
        Terrain.load(tmp_path / "dem.tif", bounds=(0, 0, 10, 10))
    with pytest.raises(TerrainError, match=r"dem\.tif: bounds must be \(xmin, ymin, xmax, ymax\)"):
        Terrain.load(tmp_path / "dem.tif", bounds=(1, 2, 3))

    rotated = Affine(0.9, 0.1, UTM_X, 0.1, -0.9, UTM_Y)
    _write_tif(tmp_path / "rot.tif", z, rotated)
    with pytest.raises(TerrainError, match=r"rot\.tif: rotated or sheared geotransform \(0\.9, 0\.1, 0\.1, -0\.9\) "
                       r"is not supported; warp it north-up first \(gdalwarp\)"):
        Terrain.load(tmp_path / "rot.tif")

    holes = z.copy()
    holes[:, :5] = -9999.0  # the western half is nodata
    _write_tif(tmp_path / "holes.tif", holes, from_origin(UTM_X, UTM_Y, s, s), nodata=-9999.0)
    with pytest.raises(TerrainError, match=r"holes\.tif: the window holds nodata only: no ground"):
        Terrain.load(tmp_path / "holes.tif", bounds=(UTM_X + 1, UTM_Y - 5, UTM_X + 4, UTM_Y - 1))

    # A corrupt PDS3 label: the image pointer and sizes are not numbers.
    _write_pds3(tmp_path / "bad.img", np.zeros((4, 4)), label_edit=lambda t: t.replace("LINES = 4", "LINES = four"))
    with pytest.raises(TerrainError, match=r"bad\.img: cannot read as a DEM raster \(GDAL: .*\)$"):
        Terrain.load(tmp_path / "bad.img")
    (tmp_path / "garbage.img").write_bytes(b"PDS_VERSION_ID = PDS3\r\nOBJECT = IMA")
    with pytest.raises(TerrainError, match=r"garbage\.img: cannot read as a DEM raster \(GDAL: "):
        Terrain.load(tmp_path / "garbage.img")

    with pytest.warns(rasterio.errors.NotGeoreferencedWarning):
        with rasterio.open(tmp_path / "plain.tif", "w", driver="GTiff", height=4, width=4, count=1, dtype="float32") as d:
            d.write(np.zeros((4, 4), dtype=np.float32), 1)
    with pytest.raises(TerrainError, match=r"plain\.tif: the raster has no georeferencing \(geotransform\); pass cell_size"):
        Terrain.load(tmp_path / "plain.tif")
    assert Terrain.load(tmp_path / "plain.tif", cell_size=0.5).bounds == (0.25, 0.25, 1.75, 1.75)   # the posts' hull
    with pytest.raises(TerrainError, match=r"dem\.tif: the file's geotransform gives its cell size and origin"):
        Terrain.load(tmp_path / "dem.tif", cell_size=2.0)

    monkeypatch.setitem(sys.modules, "rasterio", None)  # as if not installed
    with pytest.raises(TerrainError, match=r"dem\.tif: reading DEM rasters .* needs rasterio.*ompl-slip\[dem\]"):
        Terrain.load(tmp_path / "dem.tif")


def test_resampled_dem_keeps_its_crs(tmp_path):
    z, _, _ = _plane_north_up(12, 12, 1.0)
    _write_tif(tmp_path / "dem.tif", z, from_origin(UTM_X, UTM_Y, 1.0, 1.0))
    t = Terrain.load(tmp_path / "dem.tif", resolution=0.5)
    assert t.cell_size == 0.5 and t.crs == "EPSG:32633" and t.source == str(tmp_path / "dem.tif")
    np.testing.assert_allclose(t.slope_magnitude[t.mask], math.atan(math.hypot(0.05, 0.02)), atol=1e-9)


# ---- issue 19: the Python API's own checks, and messages that name the file -------------------


def test_dem_arguments_are_checked_at_the_boundary(tmp_path):
    z = np.zeros((20, 20))
    npy = tmp_path / "d.npy"
    np.save(npy, z)
    tif = tmp_path / "g.tif"
    _write_tif(tif, z.astype("float32"), from_origin(UTM_X, UTM_Y, 0.5, 0.5))
    cases = [
        (lambda: Terrain.load(npy, cell_size="0.1"), r"d\.npy: cell_size must be a positive finite number of metres, got '0\.1'"),
        (lambda: Terrain.load(npy, cell_size=True), r"cell_size must be a positive finite number of metres, got True"),
        (lambda: Terrain.load(npy, cell_size=0.1, origin=("a", "b")), r"d\.npy: origin must be \(x0, y0\), two finite numbers"),
        (lambda: Terrain.load(npy, cell_size=0.1, origin=(0.0, math.nan)), r"origin must be \(x0, y0\)"),
        (lambda: Terrain.from_dem(tif, reproject=True, resolution=math.nan), r"g\.tif: resolution must be a positive finite"),
        (lambda: Terrain.from_dem(tif, reproject=True, resolution="1"), r"resolution must be a positive finite number of metres, got '1'"),
        (lambda: Terrain.from_dem(tif, reproject=True, resolution=-1), r"resolution must be a positive finite number of metres, got -1"),
    ]
    for call, match in cases:
        with pytest.raises(TerrainError, match=match):
            call()


def test_complex_and_overflowing_rasters_are_refused_without_warnings(tmp_path):
    import warnings

    cplx, huge = tmp_path / "c.tif", tmp_path / "h.tif"
    _write_tif(cplx, np.ones((4, 4)), from_origin(UTM_X, UTM_Y, 0.5, 0.5), dtype="complex64")
    _write_tif(huge, np.ones((4, 4), "float32"), from_origin(0.0, 4e298, 1e298, 1e298))
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # no ComplexWarning, no overflow RuntimeWarning
        with pytest.raises(TerrainError, match=r"c\.tif: the band holds complex numbers \(complex64\); heights are real"):
            Terrain.load(cplx)
        with pytest.raises(TerrainError, match=r"h\.tif: the raster spans .* beyond \+-1e\+09 m: check the pixel size"):
            Terrain.load(huge)


def test_messages_name_the_file_not_a_mesh_object(tmp_path):
    tif, row = tmp_path / "good.tif", tmp_path / "row.tif"
    _write_tif(tif, np.zeros((100, 100), "float32"), from_origin(UTM_X, UTM_Y, 0.5, 0.5))
    _write_tif(row, np.zeros((1, 50), "float32"), from_origin(UTM_X, UTM_Y, 0.5, 0.5))
    with pytest.raises(TerrainError, match=r"good\.tif resampled to 1e-06 m: resolution 1e-06 m over") as info:
        Terrain.load(tif, resolution=1e-6)
    assert "Trimesh" not in str(info.value)
    for kw in ({}, {"resolution": 0.2}):
        with pytest.raises(TerrainError, match=r"row\.tif: 1 x 50 posts; a DEM needs at least 2 x 2 posts"):
            Terrain.load(row, **kw)
