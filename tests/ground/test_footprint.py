"""The footprint's fitted plane on a DEM (ompl_slip.ground.footprint): its gradient at a point,
enclosed exactly, and the cells' sets built from it, which hold it at random points of cells
that creases cross."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import Terrain
from ompl_slip.ground import DemGround
from ompl_slip.ground.footprint import fitted_enclosure, rounded_box_polar
from ompl_slip.terrain.synthetic import dem_like_heights

from test_ground import EPS, _inside, _slope_az

H = 0.5


def _posts(n: int):
    c = (np.arange(n) + 0.5) * H
    return np.meshgrid(c, c)


def test_enclosure_of_a_plane_is_the_plane():
    # z = 0.1 x - 0.2 y: grad z = (0.1, -0.2) everywhere, so the weighted mean is exactly that;
    # the squares on the circle carry < 0.2 % of the weight, at the same gradient
    x, y = _posts(20)
    g = DemGround(0.1 * x - 0.2 * y, H, (0.0, 0.0), "any")
    gx_lo, gx_hi, gy_lo, gy_hi, r, unknown = fitted_enclosure(g, [5.1, 3.3], [5.0, 6.1], 0.39)
    assert np.allclose([gx_lo, gx_hi], 0.1, atol=1e-12) and np.allclose([gy_lo, gy_hi], -0.2, atol=1e-12)
    assert np.all(r < 1e-11) and np.all((unknown > 0) & (unknown < 2e-3))


@pytest.mark.parametrize("surface", ["any", "bilinear", "sw-ne", "nw-se"])
def test_enclosure_across_a_single_crease_by_hand(surface):
    """z = s |x - x_c|, the crease on a column of posts (every patch is planar, so every surface
    is this one). The disc's centre at d = R / 2 right of the crease: the weight beyond a chord at
    d is F(d) = (4/3) int_d^R (R^2 - x^2)^(3/2) dx, with the antiderivative
    (x/8)(5R^2 - 2x^2) sqrt(R^2 - x^2) + (3R^4/8) asin(x/R):
    int_{R/2}^R = 3 pi R^4/16 - 9 sqrt(3) R^4/64 - pi R^4/16 = (pi/8 - 9 sqrt(3)/64) R^4 = 0.149129 R^4,
    F = 0.198839 R^4, and over W = pi R^4 / 2 the fraction f = 1/3 - 3 sqrt(3)/(8 pi) = 0.126585.
    So gx = s (1 - f) - s f = s (1/3 + 3 sqrt(3)/(4 pi)) = 0.746830 s, gy = 0."""
    s, radius = 0.2, 0.39
    x, y = _posts(20)
    xc = x[0, 10]
    g = DemGround(s * np.abs(x - xc), H, (0.0, 0.0), surface)
    expect = s * (1.0 / 3.0 + 3.0 * math.sqrt(3.0) / (4.0 * math.pi))
    assert expect == pytest.approx(0.746830 * s, abs=1e-6)
    gx_lo, gx_hi, gy_lo, gy_hi, r, _ = (float(v[0]) for v in fitted_enclosure(g, [xc + radius / 2], [5.0], radius))
    assert gx_lo - r <= expect <= gx_hi + r and gy_lo - r <= 0.0 <= gy_hi + r
    assert r < 1e-3 * s and gx_hi - gx_lo < 1e-12          # tight: the weight on the circle is < 0.1 %


def test_rounded_box_polar_by_hand():
    # the point (0.1, 0) widened by 0.05: |g| in [0.05, 0.15], directions within asin(0.05 / 0.1)
    # = 30 deg of 0; the box [0, 0.1] x [0, 0] widened by 0.05 holds the origin: the whole turn
    b = rounded_box_polar([0.1, 0.0], [0.1, 0.1], [0.0, 0.0], [0.0, 0.0], [0.05, 0.05], [0.0, 0.0])
    assert b[0] == pytest.approx([math.atan(0.05), math.atan(0.15), -math.pi / 6, math.pi / 6])
    assert b[1] == pytest.approx([0.0, math.atan(0.15), -math.pi, math.pi])


def _terrain(surface: str, resolution: float | None):
    z = dem_like_heights(21, H, seed=6)
    if resolution is None:      # the default: R = hypot(0.8, 0.6) / 2 = 0.5 m, 0.5 m posts -> 0.5 / 4 = 0.125 m
        return Terrain.from_heightmap(z, H, footprint=(0.8, 0.6), surface=surface)
    return Terrain._declared_dem(z, H, (0.0, 0.0), surface, footprint=(0.8, 0.6), source="dem", max_cells=10**7,
                                 resolution=resolution)


@pytest.mark.parametrize("surface, resolution", [("any", 0.25), ("sw-ne", 0.25), ("bilinear", None),
                                                 ("nw-se", None), ("any", None)])
def test_footprint_sets_hold_the_exact_fitted_plane_at_random_points(surface, resolution):
    """A DEM-like field whose creases cross the cells (0.25 m: 4 x 4 sub-cells of R / 8; the
    default 0.125 m: 2 x 2): at random rover positions, a third of them on the cells' edges and
    corners, the exact fitted gradient (every corner of its enclosure, widened) is in one part of
    its cell's set and in the cell's box (fixed seed)."""
    terrain = _terrain(surface, resolution)
    assert terrain.cell_size == (0.125 if resolution is None else resolution)
    rng = np.random.default_rng(36)
    x, y = rng.uniform(1.0, 9.0, 90), rng.uniform(1.0, 9.0, 90)
    h = terrain.cell_size
    ox, oy = terrain.origin
    x[:30] = ox + np.round((x[:30] - ox) / h) * h + 1e-9      # on a cell's west edge, just inside
    y[:15] = oy + np.round((y[:15] - oy) / h) * h + 1e-9      # and on its south-west corner
    gx_lo, gx_hi, gy_lo, gy_hi, r, _ = fitted_enclosure(terrain.ground, x, y, 0.5)
    i, j = terrain.cell_index(x, y)
    parts = terrain.ground_sets[i, j]                                   # (n, P, 4)
    assert np.all(np.isfinite(gx_lo)) and np.all(np.isfinite(parts[:, 0, 1]))
    for gx in (gx_lo, gx_hi):
        for gy in (gy_lo, gy_hi):
            for ex, ey in ((r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r)):   # the box's corners widened by r
                g, az = _slope_az(gx + ex, gy + ey)
                assert np.all(_inside(parts, g[:, None], az[:, None]).any(axis=1))
                assert np.all(_inside(terrain.slope_sets[i, j], g, az))


def test_footprint_sets_are_narrower_than_the_hull(monkeypatch):
    """On 0.25 m cells the narrowed sets are inside the hull's boxes and their azimuth ranges
    less than 0.75 of the hull's on average (the hull: what a footprint's set was before)."""
    narrowed = _terrain("sw-ne", 0.25)
    monkeypatch.setattr(DemGround, "_footprint_narrowed", lambda self, hull, *a: (hull, hull[:, None, :].copy()))
    hull = _terrain("sw-ne", 0.25)
    a, b = narrowed.slope_sets, hull.slope_sets
    ok = np.isfinite(b[..., 1])
    assert np.array_equal(ok, np.isfinite(a[..., 1]))
    assert np.all(a[ok, 1] <= b[ok, 1] + EPS) and np.all(a[ok, 0] >= b[ok, 0] - EPS)
    width_a, width_b = a[ok, 3] - a[ok, 2], b[ok, 3] - b[ok, 2]
    assert np.all(width_a <= width_b + EPS) and np.mean(width_a) < 0.75 * np.mean(width_b)


def test_cells_next_to_a_missing_post_keep_the_hull(monkeypatch):
    """Where the disc may leave the ground (a missing post within R of the cell, the raster's rim)
    the weighted mean is over part of a disc and the bound does not hold: those cells keep the
    hull's box; the others are narrowed."""
    z = dem_like_heights(17, H, seed=4)
    z[8, 8] = np.nan
    narrowed = Terrain._declared_dem(z, H, (0.0, 0.0), "bilinear", footprint=(0.6, 0.5), source="dem",
                                     max_cells=10**6, resolution=0.25)
    monkeypatch.setattr(DemGround, "_footprint_narrowed", lambda self, hull, *a: (hull, hull[:, None, :].copy()))
    hull = Terrain._declared_dem(z, H, (0.0, 0.0), "bilinear", footprint=(0.6, 0.5), source="dem",
                                 max_cells=10**6, resolution=0.25)
    a, b = narrowed.slope_sets, hull.slope_sets
    assert np.array_equal(np.isnan(a[..., 1]), np.isnan(b[..., 1]))
    xc, yc = narrowed.cell_centres()
    post = ((8 + 0.5) * H, (8 + 0.5) * H)                   # the missing post; its patches reach H from it
    reach = H + 0.39 + 0.125 + 0.02                         # + R + half a cell + slack
    near = (np.abs(xc[None, :] - post[0]) < reach) & (np.abs(yc[:, None] - post[1]) < reach)
    live = np.isfinite(b[..., 1])
    rim = np.zeros_like(live)
    rim[:3, :], rim[-3:, :], rim[:, :3], rim[:, -3:] = True, True, True, True
    keep = live & near
    assert keep.any() and np.array_equal(a[keep], b[keep])
    inner = live & ~near & ~rim
    assert inner.sum() > 100 and np.mean(a[inner, 3] - a[inner, 2]) < np.mean(b[inner, 3] - b[inner, 2])


def test_grid_enclosures_are_the_pointwise_ones():
    """The corners' enclosures by correlation (every corner at one offset within its patch shares a
    window) equal the per-point integrals at the same points (on the snap grid: exact)."""
    from ompl_slip.ground.footprint import SNAP_PER_PATCH, _enclose, _enclose_grid

    z = dem_like_heights(13, H, seed=3)
    for surface in ("any", "bilinear", "sw-ne", "nw-se"):
        g = DemGround(z, H, (0.0, 0.0), surface)
        gu = np.array([2.0, 2.35, 3.0, 3.35, 4.0, 4.35])  # patch coordinates: two offsets, three patches each
        gv = gu + 1.05
        grid, snap = _enclose_grid(g, gu, gv, 0.39, SNAP_PER_PATCH, {})
        u, v = np.meshgrid(gu, gv)
        point = _enclose(g, u.ravel(), v.ravel(), 0.39).reshape(5, *u.shape)
        assert snap < 1e-12 and np.allclose(grid, point, rtol=0.0, atol=1e-13)


def test_the_fitted_plane_bends_no_more_than_its_curvature_bound():
    """|d^2 g / dt^2| <= 8 rho / R^2, so at the midpoint of a segment of length l, g is within
    8 rho / R^2 * l^2 / 8 = rho l^2 / R^2 of the mean of its ends (per component; on "bilinear" the
    enclosure is a point up to r). 200 random 0.2 m segments on a DEM-like field: the bound holds,
    and the field does bend (the largest second difference is over 2 % of the bound)."""
    from ompl_slip.ground.footprint import _hull_centre

    z = dem_like_heights(25, H, seed=5)
    g = DemGround(z, H, (0.0, 0.0), "bilinear")
    radius, l = 0.39, 0.2
    rng = np.random.default_rng(7)
    a = rng.uniform(2.0, 10.0, (200, 2))
    th = rng.uniform(0.0, 2.0 * math.pi, 200)
    b = a + l * np.stack([np.cos(th), np.sin(th)], -1)
    m = 0.5 * (a + b)
    ends = [fitted_enclosure(g, p[:, 0], p[:, 1], radius) for p in (a, b, m)]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    px = lambda v: v / H - 0.5                                    # noqa: E731 (patch coordinates)
    _, rho, ok = _hull_centre(g, px(lo[:, 0] - radius), px(hi[:, 0] + radius), px(lo[:, 1] - radius),
                              px(hi[:, 1] + radius))
    assert ok.all()
    bound = rho * l * l / radius**2
    worst = 0.0
    for k in (0, 2):                                              # gx, gy (lo == hi on bilinear)
        fa, fb, fm = (e[k] for e in ends)
        r = ends[0][4] + ends[1][4] + ends[2][4]
        second = np.abs(fm - 0.5 * (fa + fb))
        assert np.all(second <= bound + r)
        worst = max(worst, float(np.max(second / bound)))
    assert worst > 0.02


def test_any_holds_the_three_surfaces_and_is_narrower_than_the_weighted_boxes():
    """On "any" a patch's mean gradient is fixed by its edges (the centre of its box), so its sums
    are narrower than the weighted boxes ``sum m_k box_k``: at 60 random points of a DEM-like field
    the bilinear patch's and both triangulations' exact fitted gradients lie in the "any" enclosure,
    whose width is at most the weighted boxes' and its median under 0.9 of theirs (0.80 here: the
    median of w splits each patch)."""
    from ompl_slip.ground.footprint import _patch_edges, _squares, _window_weights

    z = dem_like_heights(25, H, seed=5)
    radius = 0.39
    rng = np.random.default_rng(3)
    x, y = rng.uniform(2.0, 10.0, 60), rng.uniform(2.0, 10.0, 60)
    wide = fitted_enclosure(DemGround(z, H, (0.0, 0.0), "any"), x, y, radius)
    for surface in ("bilinear", "sw-ne", "nw-se"):
        e = fitted_enclosure(DemGround(z, H, (0.0, 0.0), surface), x, y, radius)
        for lo, hi in ((0, 1), (2, 3)):
            assert np.all(e[lo] - e[4] >= wide[lo] - wide[4] - 1e-12) and np.all(e[hi] + e[4] <= wide[hi] + wide[4] + 1e-12)
    gxl, gxu = _patch_edges(z, H)[:2]
    boxes = np.empty(x.size)
    for k in range(x.size):                    # sum m_k |x1 - x0|_k / W, the weighted boxes' width in gx
        px, py = x[k] / H - 0.5, y[k] / H - 0.5
        di0, dj0, m0 = _window_weights(px % 1.0, py % 1.0, H, radius, _squares(H, radius))[:3]
        i0, j0 = int(py // 1) + di0, int(px // 1) + dj0
        width = np.abs(gxu - gxl)[i0:i0 + m0.shape[0], j0:j0 + m0.shape[1]]
        boxes[k] = np.sum(m0 * width) / (0.5 * math.pi * radius**4)
    ratio = (wide[1] - wide[0]) / boxes
    assert np.all(ratio <= 1.0 + 1e-9) and np.median(ratio) < 0.9
