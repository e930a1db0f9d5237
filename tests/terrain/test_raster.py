"""ompl_slip.terrain.raster: the pure array functions behind Terrain (gradients, normals, slopes, headings)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip.terrain import raster
from ompl_slip.tolerances import TOL


def test_wrap_angle_range_and_values():
    a = np.linspace(-20, 20, 4001)
    w = raster.wrap_angle(a)
    assert (w >= -math.pi).all() and (w < math.pi).all()
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    assert raster.wrap_angle(math.pi) == -math.pi  # [-pi, pi): pi maps to -pi
    assert raster.wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_one_wrap_angle_for_states_and_headings():
    # the raster's headings and the rover's states wrap with the same function (OMPL's SO2
    # enforceBounds: fmod, then one shift), so a yaw and its heading difference never round
    # apart; its float and array paths agree bit for bit, at the ends of [-pi, pi) too
    from ompl_slip.motion import rover
    assert raster.wrap_angle is rover.wrap_angle
    edges = [math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 2 * math.pi, math.nextafter(math.pi, 0.0),
             math.nextafter(-math.pi, -4.0), 1e-300, -0.0, 7.5, -7.5]
    assert [rover.wrap_angle(float(a)) for a in edges] == rover.wrap_angle(np.array(edges)).tolist()


def test_scalar_and_array_slope_and_heading_agree_exactly():
    rng = np.random.default_rng(3)
    g = rng.uniform(0, 0.5, 2000)
    az = rng.uniform(-math.pi, math.pi, 2000)
    yaw = rng.uniform(-10, 10, 2000)
    gv, pv = raster.slope_and_heading(g, az, yaw)
    for k in range(len(g)):
        assert raster.slope_and_heading_scalar(float(g[k]), float(az[k]), float(yaw[k])) == (gv[k], pv[k])
    nan = raster.slope_and_heading_scalar(math.nan, 0.0, 0.0)
    assert all(math.isnan(v) for v in nan)
    assert np.isnan(raster.slope_and_heading(np.nan, 0.0, 0.0)).all()


def test_slope_and_heading_against_a_vector_construction():
    # second implementation: psi from the angle between the travel direction and the fall line,
    # sign from the dot product with the uphill direction
    rng = np.random.default_rng(4)
    az, yaw = rng.uniform(-math.pi, math.pi, 500), rng.uniform(-math.pi, math.pi, 500)
    gamma, psi = raster.slope_and_heading(0.3, az, yaw)
    dot = np.cos(yaw) * np.cos(az) + np.sin(yaw) * np.sin(az)  # cos of the angle to uphill
    np.testing.assert_array_equal(np.sign(gamma), np.where(dot >= 0, 1.0, -1.0))
    np.testing.assert_allclose(psi, np.arccos(np.clip(np.abs(dot), 0, 1)), atol=1e-7)


def test_normals_slope_azimuth_of_a_gradient():
    grad = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, -1.0], [math.tan(0.2) * math.cos(2.0), math.tan(0.2) * math.sin(2.0)], [np.nan, np.nan]])
    n = raster.normals_from_gradient(grad)
    np.testing.assert_allclose(np.linalg.norm(n[:4], axis=1), 1.0)
    np.testing.assert_allclose(raster.slope_from_normals(n)[:4], [0.0, math.pi / 4, math.pi / 4, 0.2], atol=1e-15)
    np.testing.assert_allclose(raster.azimuth_from_normals(n)[:4], [0.0, 0.0, -math.pi / 2, 2.0], atol=1e-15)
    np.testing.assert_allclose(raster.gradient_from_normals(n[:4]), grad[:4], atol=1e-15)
    assert np.isnan(n[4]).all() and np.isnan(raster.slope_from_normals(n)[4])


def test_masked_gradient_is_exact_on_a_plane_with_holes_and_strips():
    h = 0.5
    ny, nx = 7, 9
    jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
    z = 0.3 * (jj + 0.5) * h - 0.2 * (ii + 0.5) * h
    mask = np.ones((ny, nx), dtype=bool)
    mask[3, 2:6] = False  # a slot: cells above and below it have one neighbour along y
    mask[0, 0] = mask[1, 0] = False
    z = np.where(mask, z, 1e9)  # values in holes must be ignored
    g = raster.masked_gradient(z, mask, h)
    np.testing.assert_allclose(g[mask], np.broadcast_to([0.3, -0.2], (int(mask.sum()), 2)), atol=1e-12)
    assert np.isnan(g[~mask]).all()
    # a one-cell-wide strip along x is level along y (no neighbour), still sloped along x
    strip = raster.masked_gradient(np.array([[0.0, 1.0, 2.0]]), np.ones((1, 3), dtype=bool), 1.0)
    np.testing.assert_allclose(strip[0], [[1.0, 0.0]] * 3)


def test_footprint_gradient_is_exact_on_a_plane_and_ignores_holes():
    h = 0.1
    ny, nx = 30, 40
    jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
    z = 0.25 * (jj + 0.5) * h + 0.1 * (ii + 0.5) * h
    mask = np.ones((ny, nx), dtype=bool)
    mask[10:14, 10:20] = False
    g = raster.footprint_gradient(np.where(mask, z, -5.0), mask, h, radius=0.45)
    np.testing.assert_allclose(g[mask], np.broadcast_to([0.25, 0.1], (int(mask.sum()), 2)), atol=1e-9)
    # a radius below one cell is the plain gradient
    np.testing.assert_array_equal(raster.footprint_gradient(z, mask, h, 0.05), raster.masked_gradient(z, mask, h))


def test_footprint_gradient_averages_a_crease():
    # a ramp start at x = 2: left level, right 10 deg; a wide footprint at the crease sees in between
    h = 0.1
    xc = (np.arange(40) + 0.5) * h
    z = np.tile(np.maximum(xc - 2.0, 0.0) * math.tan(math.radians(10)), (20, 1))
    g = raster.footprint_gradient(z, np.ones_like(z, dtype=bool), h, radius=0.5)
    slope = np.degrees(np.arctan(g[10, :, 0]))
    assert 3.0 < slope[20] < 7.0
    assert (slope >= -TOL.terrain_slope).all() and (slope <= 10 + 1e-9).all()


def test_a_huge_gradient_is_vertical_not_level():
    """Issue 13: heights in 1e200 m steps planned as flat ground (the squares overflowed to inf)."""
    n = raster.normals_from_gradient(np.array([[1e200, 0.0], [0.0, 1e-3], [math.inf, 0.0], [math.nan, 0.0]]))
    slope = raster.slope_from_normals(n)
    assert slope[0] == pytest.approx(math.pi / 2, abs=1e-12)          # atan(1e200) = 90 deg
    assert slope[1] == pytest.approx(math.atan(1e-3), rel=1e-12)
    assert np.isnan(slope[2]) and np.isnan(slope[3])                   # cannot see: says NaN


def test_a_terrain_of_huge_steps_is_not_traversable(tmp_path):
    from ompl_slip import Terrain

    t = Terrain.from_heightmap(np.arange(100.0).reshape(10, 10) * 1e200, 0.5)
    assert np.nanmin(t.slope_magnitude) > math.radians(89.0)
