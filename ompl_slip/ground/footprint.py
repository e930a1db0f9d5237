"""The footprint's fitted plane on a DEM's surface: its gradient at a point, enclosed with a proven
error, and each cell's set from those values and their variation (:mod:`ompl_slip.ground` has the
definition; docs/ground.md, "Footprints that smooth").

The fitted plane's gradient at p is ``g(p) = (1 / W) int w(x - p) grad z(x) dx`` with
``w(y) = max(R^2 - |y|^2, 0)`` and ``W = int w = pi R^4 / 2`` (where the whole disc has ground).

*At a point* (:func:`fitted_enclosure`). Each patch of the disc's window is cut into N x N squares
(N at least :data:`SQUARES_PER_PATCH`, so that a square is at most R / :data:`SQUARES_PER_RADIUS`);
over a square inside the disc ``int w``, ``int w x`` and ``int w y`` are exact polynomial integrals
(and over the triangles a diagonal cuts a square into, ``int w`` by the edge-midpoint rule, exact for
degree 2), so ``S = sum over inner squares of int w grad z`` is exact: on a patch gx is linear in v
and gy in u (bilinear), one constant per triangle (a triangulation), or anywhere in the patch's
gradient box ("any": S is then a box, at most ``sum m_k box_k``: "The patch's mean" below). The squares that meet the circle carry
the rest of the weight, ``m = W - sum of the inner squares' int w``, with gradients in the hull G
of the ground's within R: so ``g(p)`` lies in ``(S + m g*) / W`` widened by ``(m / W) rho``, for any
g* and rho with ``|q - g*| <= rho`` on G (g* the centre of the bounding box of the patches'
gradient boxes, rho its half diagonal).

*The patch's mean* ("any"). A surface linear along the patch's edges has a fixed mean gradient
over the patch whatever it does inside: ``int_patch dz/dx = int (z(right edge) - z(left edge)) dv
= h^2 (x0 + x1) / 2`` (x0, x1 its lower and upper x-edges' gradients; gy likewise), the centre of its
gradient box [lo, hi]. So for any constant c, ``int_patch w dz/dx = c h^2 (lo + hi) / 2 +
int_patch (w - c) dz/dx``, and with ``lo <= dz/dx <= hi`` the last term lies in
``[D lo - N (hi - lo), D hi + N (hi - lo)]`` over the inner squares (``D = int (w - c)`` exact, ``N``
at least ``int (w - c)^-``: 0 on a square where w >= c, ``-D`` where w <= c, else the smaller of
``(c - w_min) A`` and ``(w_max - c) A - D``), plus ``-c A_out [lo, hi]`` over the rest of the patch
(its ``int w dz/dx`` on the circle's squares is the unknown weight above). That is ``a lo + b hi``
to ``a hi + b lo`` with ``a = c h^2 / 2 + D + N``, ``b = c h^2 / 2 - N - c A_out``: c = 0 gives the
box ``m [lo, hi]``; c the median of w over the patch narrows it (about 30 % on a DEM-like field).

*Across a cell* (:func:`narrow_cell_sets`). For one surface of the promise (on "any" each of its
members), each component of g is a mean ``F(p) = (1 / W) int w(x - p) f(x) dx`` of a bounded f (that
surface's gradient component) with ``|f - f*| <= rho`` on every disc concerned (f* the component of
g*; the constant drops out of both derivatives below); the bounds below hold for every member, so
the box of the corners' enclosures (which hold every member's value) holds them all. w is Lipschitz, so
``dF(p + t e) / dt = (1 / W) int 2 (x - p).e (f(x) - f*) dx`` and
``|F(p) - F(c)| <= (2 / W) (int_D |y.e| dy) rho |p - c| = 16 rho |p - c| / (3 pi R)``
(``int_D |y.e| dy = 4 R^3 / 3``; :data:`LIPSCHITZ`). Its derivative is the mean of f against
``2 y.e`` on the disc, a kernel of bounded variation: ``-2 (e.e)`` inside and a jump of ``2 R (n.e)``
across the circle, so ``|d^2 F / dt^2| <= (1 / W) (2 pi R^2 + 2 R^2 int cos^2) rho = 8 rho / R^2``
(:data:`CURVATURE`): along a segment of length l, F is at least the smaller end value less
``8 rho l^2 / (8 R^2)``, and over a rectangle a x b (along x on two sides, then along y) at least its
smallest corner value less ``rho (a^2 + b^2) / R^2``. A cell is cut into k x k sub-cells of side
s at most R / :data:`SUBCELLS_PER_RADIUS` (k even, at least 2): the fitted gradients over a
sub-cell lie in the box from its four corners' enclosures (the smallest low, the largest high,
per component) widened by ``2 rho s^2 / R^2``. The corners are the points of one grid, so their
enclosures are correlations: every corner at one offset within its patch (snapped to 1 /
:data:`SNAP_PER_PATCH` of a patch; the 0.025 m corners of 0.1 m cells on 0.5 m posts fall on it
exactly, and the snap's distance widens by the Lipschitz bound otherwise) has the same window of
weights, so its sums are a few whole-grid gathers of the patches' edge gradients (no per-point
work). The cell's four parts: the boxes of the sub-cells of each quarter of the cell (every rover
position is in one sub-cell); for "any", whose boxes are wide, the pieces the lines through the
centre of the cell's box cut each sub-cell's box into, by quadrant (a gradient in a sub-cell's box
is in one piece). Each part is a polar box (:func:`rounded_box_polar`), intersected with the hull's
box (both hold every fitted gradient of the cell). Where the dilated cell is not all ground inside
the posts' hull (the raster's rim, next to a missing post) the hull's box stays.

``g`` needs the whole disc on ground for W to be constant; every disc centred in the cell or at a
snapped corner lies in the cell dilated by R plus the snap (at most half of 1 / :data:`SNAP_PER_PATCH`
of a patch per axis), over which rho and g* are taken and the posts are checked.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from ompl_slip.tolerances import TOL

__all__ = ["LIPSCHITZ", "fitted_enclosure", "narrow_cell_sets", "rounded_box_polar"]

#: |g(p) - g(c)| <= LIPSCHITZ * rho * |p - c| / R (module docstring): 16 / (3 pi).
LIPSCHITZ = 16.0 / (3.0 * math.pi)
#: |d^2 g(p + t e) / dt^2| <= CURVATURE * rho / R^2 (module docstring): 8.
CURVATURE = 8.0
#: Squares per patch side for the exact integrals, at least (finer so that a square is at most
#: R / :data:`SQUARES_PER_RADIUS`).
SQUARES_PER_PATCH = 2
#: A square's side is at most R / this: the weight left to the squares on the circle is then
#: about 0.1 % of W (0.09 % at R = 0.39 m on 0.5 m posts; :func:`fitted_enclosure` returns it).
SQUARES_PER_RADIUS = 48
#: A cell's sub-cells have a side of at most R / this (4 x 4 in a 0.1 m cell at R = 0.39 m; at least
#: 2 x 2, an even number): a sub-cell's fitted gradients lie between its corners' values widened by
#: the curvature's 2 rho s^2 / R^2 (s its side: 0.008 rho at s = 0.025 m, R = 0.39 m). Set to 6
#: (2 x 2 sub-cells of a 0.1 m cell): a quarter of the corners, sets about 0.16 deg steeper
#: (benchmarks/RESULTS.md).
SUBCELLS_PER_RADIUS = 8
#: At most this many sub-cells per cell side (the work grows with their square): a cell much
#: larger than R (0.5 m cells at R = 0.39 m) gets 8 x 8.
MAX_SUBCELLS = 8
#: Sub-cell corners per block of rows whose sums are computed at once (memory: about 100 bytes each).
BLOCK_POINTS = 6_000_000
#: Positions of the points whose enclosures are computed are snapped to 1 / this of a patch
#: (a raster whose cells are a simple fraction of the post spacing has a few such offsets: the
#: 0.025 m sub-cell corners of 0.1 m cells on 0.5 m posts fall on it exactly); the snap's distance is
#: part of the variation bound, so it costs tightness only.
SNAP_PER_PATCH = 120


def _squares(hd: float, radius: float) -> int:
    return max(SQUARES_PER_PATCH, int(math.ceil(SQUARES_PER_RADIUS * hd / radius)))


def _window_weights(fu: float, fv: float, hd: float, radius: float, n: int, triangles: str | None = None):
    """Exact weights of the patches round a point at patch coordinates (fu, fv) in [0, 1]^2 of
    patch (0, 0) (module docstring): ``(di0, dj0, m0, mu, mv, m_sw_lo, m_nw_lo, inner)`` with
    ``m0[a, b] = int w`` over the inner squares of patch (di0 + a, dj0 + b), ``mu``, ``mv`` the
    integrals of w times the patch's local u, v, ``m_sw_lo`` and ``m_nw_lo`` of w over the
    part below the sw-ne and nw-se diagonals (for ``triangles`` = that one, else None),
    ``inner`` the total of ``m0``, and for ``triangles`` = "any" its coefficients (a, b) per patch
    (module docstring), else None."""
    rd = radius / hd
    dj0, dj1 = int(math.floor(fu - rd)), int(math.floor(fu + rd))
    di0, di1 = int(math.floor(fv - rd)), int(math.floor(fv + rd))
    nj, ni = dj1 - dj0 + 1, di1 - di0 + 1
    s = np.arange(n + 1) / n
    ex = ((dj0 + np.arange(nj)[:, None] + s[None, :]) - fu) * hd      # square edges, physical, from p
    ey = ((di0 + np.arange(ni)[:, None] + s[None, :]) - fv) * hd
    x0, x1 = ex[:, :-1].reshape(-1), ex[:, 1:].reshape(-1)
    y0, y1 = ey[:, :-1].reshape(-1), ey[:, 1:].reshape(-1)
    X0, X1 = x0[None, :], x1[None, :]
    Y0, Y1 = y0[:, None], y1[:, None]
    far = np.maximum(X0**2, X1**2) + np.maximum(Y0**2, Y1**2)
    inside = far <= radius**2
    r2 = radius**2
    Xa, Xb, Xc, Xd = X1 - X0, (X1**2 - X0**2) / 2, (X1**3 - X0**3) / 3, (X1**4 - X0**4) / 4
    Ya, Yb, Yc, Yd = Y1 - Y0, (Y1**2 - Y0**2) / 2, (Y1**3 - Y0**3) / 3, (Y1**4 - Y0**4) / 4
    m0 = np.where(inside, r2 * Xa * Ya - Xc * Ya - Xa * Yc, 0.0)
    mx = np.where(inside, r2 * Xb * Ya - Xd * Ya - Xb * Yc, 0.0)
    my = np.where(inside, r2 * Xa * Yb - Xa * Yd - Xc * Yb, 0.0)

    def tri(ax, ay, bx, by, cx, cy):
        """int w over triangles (edge-midpoint rule: exact for the quadratic w)."""
        area = 0.5 * np.abs((bx - ax) * (cy - ay) - (cx - ax) * (by - ay))
        mids = ((ax + bx) / 2, (ay + by) / 2), ((bx + cx) / 2, (by + cy) / 2), ((cx + ax) / 2, (cy + ay) / 2)
        return area / 3.0 * sum(r2 - mx_**2 - my_**2 for mx_, my_ in mids)

    def per_patch(q):
        return q.reshape(ni, n, nj, n).sum(axis=(1, 3))

    # local square indices: column a within its patch, row b
    a = np.tile(np.arange(n), nj)[None, :]
    b = np.tile(np.arange(n), ni)[:, None]
    SW = NW = None
    if triangles in ("sw-ne", "nw-se"):
        # the squares a diagonal cuts (b == a for sw-ne, a + b == n - 1 for nw-se), and only those
        X0b, X1b, Y0b, Y1b = np.broadcast_arrays(X0, X1, Y0, Y1)
        cut = inside & ((b == a) if triangles == "sw-ne" else (a + b == n - 1))
        half = np.zeros(m0.shape)
        if triangles == "sw-ne":   # below v <= u: squares with b < a wholly, b == a their lower triangle
            half[cut] = tri(X0b[cut], Y0b[cut], X1b[cut], Y0b[cut], X1b[cut], Y1b[cut])
            SW = per_patch(np.where(b < a, m0, 0.0) + half)
        else:                      # below u + v <= 1: squares with a + b < n - 1 wholly, == n - 1 split
            half[cut] = tri(X0b[cut], Y0b[cut], X1b[cut], Y0b[cut], X0b[cut], Y1b[cut])
            NW = per_patch(np.where(a + b < n - 1, m0, 0.0) + half)

    M0, MX, MY = (per_patch(q) for q in (m0, mx, my))
    # local u of a point: x / hd + fu - (dj0 + column); v likewise
    cu = fu - (dj0 + np.arange(nj))[None, :]
    cv = fv - (di0 + np.arange(ni))[:, None]
    MU = MX / hd + cu * M0
    MV = MY / hd + cv * M0
    spread = None
    if triangles == "any":
        # "any" (module docstring, "The patch's mean"): per patch the coefficients (a, b) of its
        # sums' bounds a lo + b hi, a hi + b lo, round the median c of w over it
        area = Xa * Ya
        near = np.maximum(np.maximum(X0, -X1), 0.0) ** 2 + np.maximum(np.maximum(Y0, -Y1), 0.0) ** 2
        w_lo, w_hi = np.where(inside, r2 - far, 0.0), np.where(inside, r2 - near, 0.0)
        centre = np.where(inside, r2 - (0.5 * (X0 + X1)) ** 2 - (0.5 * (Y0 + Y1)) ** 2, 0.0)
        c = np.median(centre.reshape(ni, n, nj, n).transpose(0, 2, 1, 3).reshape(ni, nj, n * n), axis=-1)
        c_sq = np.repeat(np.repeat(c, n, axis=0), n, axis=1)
        d = m0 - c_sq * area                                   # int (w - c) over an inner square, exact
        neg = np.where(w_lo >= c_sq, 0.0, np.where(w_hi <= c_sq, -d,
                                                   np.minimum((c_sq - w_lo) * area, (w_hi - c_sq) * area - d)))
        neg = np.where(inside, np.maximum(neg, 0.0), 0.0)      # int (w - c)^- over it, at most
        d_in, neg_in = per_patch(np.where(inside, d, 0.0)), per_patch(neg)
        out_area = hd * hd - per_patch(np.where(inside, area, 0.0))
        spread = (0.5 * c * hd * hd + d_in + neg_in, 0.5 * c * hd * hd - neg_in - c * out_area)
    return di0, dj0, M0, MU, MV, SW, NW, float(M0.sum()), spread


def _patch_edges(z: NDArray[np.float64], hd: float):
    """Per patch (npy, npx): gx on the lower and upper x-edges, gy on the left and right y-edges."""
    return ((z[:-1, 1:] - z[:-1, :-1]) / hd, (z[1:, 1:] - z[1:, :-1]) / hd,
            (z[1:, :-1] - z[:-1, :-1]) / hd, (z[1:, 1:] - z[:-1, 1:]) / hd)


def _window_sums(surface: str, edges, m0: float, mu: float, mv: float, lo: float | None, spread=None):
    """One patch's share of the sums S (module docstring): ``(sx_lo, sx_hi, sy_lo, sy_hi)`` from
    its edge gradients ``edges`` = (gx lower, gx upper, gy left, gy right) and the exact weights of
    the part of the disc over it (``lo``: the weight below the triangulation's diagonal; ``spread``:
    "any"'s coefficients (a, b))."""
    x0, x1, y0, y1 = edges
    if surface == "any":
        a, b = spread
        xl, xh, yl, yh = np.minimum(x0, x1), np.maximum(x0, x1), np.minimum(y0, y1), np.maximum(y0, y1)
        return a * xl + b * xh, a * xh + b * xl, a * yl + b * yh, a * yh + b * yl
    if surface == "bilinear":
        sx = x0 * (m0 - mv) + x1 * mv
        sy = y0 * (m0 - mu) + y1 * mu
    elif surface == "sw-ne":   # below: lower x-edge, right y-edge; above: the others
        sx = x0 * lo + x1 * (m0 - lo)
        sy = y1 * lo + y0 * (m0 - lo)
    else:                      # nw-se: below: lower x-edge, left y-edge
        sx = x0 * lo + x1 * (m0 - lo)
        sy = y0 * lo + y1 * (m0 - lo)
    return sx, sx, sy, sy


def _enclose(ground, px: NDArray[np.float64], py: NDArray[np.float64], radius: float):
    """The sums S of :func:`fitted_enclosure` at points in patch coordinates (px, py) (posts at
    integers), one window each: (Sx_lo, Sx_hi, Sy_lo, Sy_hi, inner) per point (physical
    integrals, not yet divided by W)."""
    hd = ground.h
    n = _squares(hd, radius)
    gxl, gxu, gyl, gyr = (np.nan_to_num(e) for e in _patch_edges(ground.z, hd))
    npy, npx = gxl.shape
    pj0, pi0 = np.floor(px).astype(np.int64), np.floor(py).astype(np.int64)
    fu, fv = px - pj0, py - pi0
    out = np.zeros((5, px.size))
    surface = ground.surface
    for idx in range(px.size):
        di0, dj0, M0, MU, MV, SW, NW, inner, spread = _window_weights(
            float(fu[idx]), float(fv[idx]), hd, radius, n, surface if surface in ("sw-ne", "nw-se", "any") else None)
        for a in range(M0.shape[0]):
            for b in range(M0.shape[1]):
                if M0[a, b] == 0.0:
                    continue
                P = np.clip(pi0[idx] + di0 + a, 0, npy - 1)
                Q = np.clip(pj0[idx] + dj0 + b, 0, npx - 1)
                lo = (SW if surface == "sw-ne" else NW)[a, b] if surface in ("sw-ne", "nw-se") else None
                sx_lo, sx_hi, sy_lo, sy_hi = _window_sums(surface, (gxl[P, Q], gxu[P, Q], gyl[P, Q], gyr[P, Q]),
                                                          M0[a, b], MU[a, b], MV[a, b], lo,
                                                          spread and (spread[0][a, b], spread[1][a, b]))
                out[0, idx] += sx_lo
                out[1, idx] += sx_hi
                out[2, idx] += sy_lo
                out[3, idx] += sy_hi
        out[4, idx] = inner
    return out


def _hull_centre(ground, px0, px1, py0, py1):
    """g* and rho over the patches meeting the patch-coordinate rectangles [px0, px1] x [py0, py1]
    (arrays): the centre of the bounding box of their gradient-box corners (a triangulation: its
    two triangles' gradients) and its half diagonal (every corner is within it of g*); and
    whether every such patch has ground and the rectangles lie in the posts' hull."""
    gxl, gxu, gyl, gyr = _patch_edges(ground.z, ground.h)
    npy, npx = gxl.shape
    # per patch: its gradient box (a triangulation's two gradients are two of its corners), NaN
    # where a post is missing
    per_patch = [np.minimum(gxl, gxu), np.maximum(gxl, gxu), np.minimum(gyl, gyr), np.maximum(gyl, gyr)]
    e = 1e-9
    ok = (px0 >= 0.0) & (py0 >= 0.0) & (px1 <= npx) & (py1 <= npy)
    j_lo = np.clip(np.floor(px0 + e), 0, npx - 1).astype(np.int64)
    j_hi = np.clip(np.ceil(px1 - e) - 1, 0, npx - 1).astype(np.int64)
    i_lo = np.clip(np.floor(py0 + e), 0, npy - 1).astype(np.int64)
    i_hi = np.clip(np.ceil(py1 - e) - 1, 0, npy - 1).astype(np.int64)
    span_j, span_i = int((j_hi - j_lo).max()) + 1, int((i_hi - i_lo).max()) + 1
    lo = np.full((2, px0.size), np.inf)
    hi = np.full((2, px0.size), -np.inf)
    for di in range(span_i):
        P = np.minimum(i_lo + di, i_hi)
        for dj in range(span_j):
            flat = P * npx + np.minimum(j_lo + dj, j_hi)      # repeats a patch: harmless
            x0, x1, y0, y1 = (v.ravel()[flat] for v in per_patch)
            ok &= np.isfinite(x0) & np.isfinite(y0)
            lo[0], hi[0] = np.fmin(lo[0], x0), np.fmax(hi[0], x1)
            lo[1], hi[1] = np.fmin(lo[1], y0), np.fmax(hi[1], y1)
    centre = 0.5 * (lo + hi)
    rho = 0.5 * np.hypot(hi[0] - lo[0], hi[1] - lo[1])
    return centre, rho, ok & np.isfinite(rho)


def fitted_enclosure(ground, x, y, radius: float):
    """The footprint's fitted gradient at points, enclosed (module docstring): ``(gx_lo, gx_hi,
    gy_lo, gy_hi, r, unknown)``, every exact fitted gradient at (x, y) within ``r`` of the box
    ``[gx_lo, gx_hi] x [gy_lo, gy_hi]`` (a point on "bilinear" and the triangulations);
    ``unknown`` the fraction of W left to the squares on the circle. NaN where the disc is not
    all ground inside the posts' hull.

    Parameters
    ----------
    ground : DemGround
    x, y : arrays, m
    radius : float, m
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float).reshape(-1)
    hd = ground.h
    px = (x - ground.origin[0]) / hd - 0.5
    py = (y - ground.origin[1]) / hd - 0.5
    rd = radius / hd
    centre, rho, ok = _hull_centre(ground, px - rd, px + rd, py - rd, py + rd)
    s = _enclose(ground, np.where(ok, px, 0.0), np.where(ok, py, 0.0), radius)
    return _finish(s, centre, rho, radius, ok)


def _finish(s, centre, rho, radius, ok):
    w = 0.5 * math.pi * radius**4
    unknown = np.maximum(w - s[4], 0.0) / w
    box = [s[k] / w + unknown * centre[k // 2] for k in range(4)]
    r = unknown * rho + 1e-12 * (1.0 + rho)        # + rounding of the sums (relative 1e-12 of the range)
    return tuple(np.where(ok, v, np.nan) for v in (*box, r, unknown))


def rounded_box_polar(gx_lo, gx_hi, gy_lo, gy_hi, r, ref) -> NDArray[np.float64]:
    """The polar box (gamma_lo, gamma_hi, az_lo, az_hi; rad, (n, 4)) of the box
    ``[gx_lo, gx_hi] x [gy_lo, gy_hi]`` widened by ``r`` (the set of points within r of it), its
    azimuths within half a turn of ``ref`` where it spans less than a whole one.

    ``max |g|`` is the farthest corner's plus r; ``min |g|`` the distance from the origin to the box
    less r (0 and the whole turn if that is not positive: the origin is in the set); otherwise the
    set is convex and misses the origin, so its directions span less than half a turn round that of
    the box's centre, and they are the union of the four corner discs' ``angle(q) +- asin(r / |q|)``
    (the hull of four discs: its tangents from the origin touch one of them)."""
    gx_lo, gx_hi, gy_lo, gy_hi, r, ref = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                                                for v in (gx_lo, gx_hi, gy_lo, gy_hi, r, ref)))
    corners = [(a, b) for a in (gx_lo, gx_hi) for b in (gy_lo, gy_hi)]
    m_hi = np.max([np.hypot(a, b) for a, b in corners], axis=0) + r
    dx = np.maximum(np.maximum(gx_lo, -gx_hi), 0.0)
    dy = np.maximum(np.maximum(gy_lo, -gy_hi), 0.0)
    m_lo = np.hypot(dx, dy) - r
    whole = m_lo <= TOL.zero
    cx, cy = 0.5 * (gx_lo + gx_hi), 0.5 * (gy_lo + gy_hi)
    base = np.arctan2(cy, cx)
    lo = np.full(base.shape, np.inf)
    hi = np.full(base.shape, -np.inf)
    with np.errstate(invalid="ignore"):
        for a, b in corners:
            off = np.arctan2(cx * b - cy * a, cx * a + cy * b)
            half = np.arcsin(np.clip(r / np.maximum(np.hypot(a, b), TOL.zero), 0.0, 1.0))
            lo, hi = np.minimum(lo, off - half), np.maximum(hi, off + half)
    rel = (base - ref + math.pi) % (2.0 * math.pi) - math.pi
    out = np.stack([np.arctan(np.where(whole, 0.0, m_lo)), np.arctan(m_hi),
                    np.where(whole, ref - math.pi, ref + rel + lo), np.where(whole, ref + math.pi, ref + rel + hi)], -1)
    bad = ~(np.isfinite(m_hi) & np.isfinite(gx_lo))
    out[bad] = np.nan
    return out


def _intersect(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows of polar boxes a and b (n, 4) intersected where both hold the same set (a's row where
    b's is NaN or the intersection comes out empty: never, but rounding)."""
    out = a.copy()
    ok = np.isfinite(b).all(-1) & np.isfinite(a).all(-1)
    g_lo, g_hi = np.maximum(a[:, 0], b[:, 0]), np.minimum(a[:, 1], b[:, 1])
    a_whole = a[:, 3] - a[:, 2] >= 2.0 * math.pi - 1e-12
    b_whole = b[:, 3] - b[:, 2] >= 2.0 * math.pi - 1e-12
    ac, ah = 0.5 * (a[:, 2] + a[:, 3]), 0.5 * (a[:, 3] - a[:, 2])
    bc, bh = 0.5 * (b[:, 2] + b[:, 3]), 0.5 * (b[:, 3] - b[:, 2])
    bc = ac + (bc - ac + math.pi) % (2.0 * math.pi) - math.pi        # b's arc nearest a's
    z_lo, z_hi = np.maximum(ac - ah, bc - bh), np.minimum(ac + ah, bc + bh)
    z_lo = np.where(a_whole, b[:, 2], np.where(b_whole, a[:, 2], z_lo))
    z_hi = np.where(a_whole, b[:, 3], np.where(b_whole, a[:, 3], z_hi))
    ok &= (g_lo <= g_hi) & (z_lo <= z_hi)
    out[ok] = np.stack([g_lo, g_hi, z_lo, z_hi], -1)[ok]
    return out


def _enclose_grid(ground, gu: NDArray[np.float64], gv: NDArray[np.float64], radius: float, snap: int,
                  cache: dict) -> tuple[NDArray[np.float64], float]:
    """The sums S of :func:`fitted_enclosure` on the grid of points (gv[i], gu[j]) in patch
    coordinates, each snapped to 1 / ``snap`` of a patch: the points at one offset within their
    patch share one window of weights, so their sums are a correlation of the patches' edge
    gradients with that small kernel (gathers of whole sub-grids, no per-point work).
    Returns (Sx_lo, Sx_hi, Sy_lo, Sy_hi, inner) as (5, gv.size, gu.size) and the largest snap
    distance (m). ``cache`` keeps the windows by offset across calls."""
    hd = ground.h
    n = _squares(hd, radius)
    surface = ground.surface
    tri = surface if surface in ("sw-ne", "nw-se", "any") else None
    edges = [np.nan_to_num(e) for e in _patch_edges(ground.z, hd)]
    if surface == "any":          # the sums' bounds: sum m centre -+ sum (a - b) / 2 width (a + b = m)
        edges = [0.5 * (edges[0] + edges[1]), np.abs(edges[1] - edges[0]),
                 0.5 * (edges[2] + edges[3]), np.abs(edges[3] - edges[2])]
    pad = int(math.ceil(radius / hd)) + 2        # a border of zeros: every window's patches are in range
    edges = [np.pad(e, pad) for e in edges]

    def on_snap(p):
        p0 = np.floor(p).astype(np.int64)
        q = np.rint((p - p0) * snap).astype(np.int64)
        p0, q = p0 + (q == snap), q % snap
        return p0 + pad, q, float(np.max(np.abs(p0 + q / snap - p), initial=0.0))

    def index(i0, extent):
        """The patches of a row (column) of window cells, from the first one: a slice where they are
        consecutive and on the posts (a raster aligned to the patches), else their indices
        (clipped: off the posts the cells keep the hull)."""
        if i0.size and np.all(np.diff(i0) == 1) and i0[0] >= pad and i0[-1] < extent - pad:
            return lambda d: slice(int(i0[0]) + d, int(i0[0]) + d + i0.size)
        return lambda d: np.clip(i0 + d, 0, extent - 1)

    cj0, cq, du = on_snap(gu)
    ri0, rq, dv = on_snap(gv)
    out = np.zeros((5, gv.size, gu.size))
    for qv in np.unique(rq):
        rows = np.flatnonzero(rq == qv)
        row_at = index(ri0[rows], edges[0].shape[0])
        for qu in np.unique(cq):
            cols = np.flatnonzero(cq == qu)
            col_at = index(cj0[cols], edges[0].shape[1])
            key = (int(qu), int(qv))
            if key not in cache:
                cache[key] = _window_weights(qu / snap, qv / snap, hd, radius, n, tri)
            di0, dj0, M0, MU, MV, SW, NW, inner, spread = cache[key]
            acc = np.zeros((4, rows.size, cols.size))
            for a in range(M0.shape[0]):
                P = row_at(di0 + a)
                for b in range(M0.shape[1]):
                    if M0[a, b] == 0.0:
                        continue
                    Q = col_at(dj0 + b)
                    ix = (P, Q) if isinstance(P, slice) and isinstance(Q, slice) else np.ix_(
                        np.arange(edges[0].shape[0])[P], np.arange(edges[0].shape[1])[Q])
                    if surface == "any":             # edges: the boxes' centres and widths in gx, gy
                        half = 0.5 * (spread[0][a, b] - spread[1][a, b])
                        for t, coef in enumerate((M0[a, b], half, M0[a, b], half)):
                            acc[t] += coef * edges[t][ix]
                        continue
                    lo = (SW if tri == "sw-ne" else NW)[a, b] if tri else None
                    for t, v in enumerate(_window_sums(surface, [e[ix] for e in edges], M0[a, b], MU[a, b], MV[a, b],
                                                       lo)):
                        acc[t] += v
            if surface == "any":                     # centre -+ half width
                acc = np.stack([acc[0] - acc[1], acc[0] + acc[1], acc[2] - acc[3], acc[2] + acc[3]])
            sel = np.ix_(rows, cols)
            for t in range(4):
                out[t][sel] = acc[t]
            out[4][sel] = inner
    return out, math.hypot(du, dv) * hd


def _subcells(cell_size: float, radius: float) -> int:
    """Sub-cells per cell side (even, so that the quarters' parts are whole sub-cells)."""
    k = max(2, int(math.ceil(cell_size * SUBCELLS_PER_RADIUS / radius)))
    return max(2, min(MAX_SUBCELLS - MAX_SUBCELLS % 2, k + k % 2))


def narrow_cell_sets(ground, hull: NDArray[np.float64], origin, shape, cell_size: float, radius: float,
                     reference: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The cells' footprint sets (module docstring, "Across a cell"): ``hull`` (n, 4), the polar
    boxes of the hull of the gradients within R of each cell, intersected with the polar box of
    the union of its sub-cells' boxes; and (n, 4, 4) its four parts. Rows of cells the bound does
    not reach (the rim, a missing post, no ground) keep ``hull``."""
    ny, nx = shape
    h, hd = float(cell_size), ground.h
    if ground.patches[0] == 0 or radius <= 0.0:
        return hull, hull[:, None, :].copy()
    k = _subcells(h, radius)
    s = h / k
    ref = np.asarray(reference, dtype=float).reshape(-1)
    out = hull.copy()
    parts = np.repeat(hull[:, None, :], 4, axis=1)
    weight = 0.5 * math.pi * radius**4
    gu = (origin[0] + np.arange(nx * k + 1) * s - ground.origin[0]) / hd - 0.5    # sub-cell corners
    cache: dict = {}
    pad, span = radius / hd + 1.0 / SNAP_PER_PATCH, h / hd         # + the snap: the discs at snapped corners
    rows_per = max(1, int(BLOCK_POINTS // max(1, (nx * k + 1) * k)))
    for r0 in range(0, ny, rows_per):
        nb = min(ny, r0 + rows_per) - r0
        ii, jj = np.meshgrid(np.arange(r0, r0 + nb), np.arange(nx), indexing="ij")
        cell = (ii * nx + jj).reshape(-1)
        # the cell dilated by R, in patch coordinates: g* and rho over it, and whether it is all ground
        cx0 = (origin[0] + jj.reshape(-1) * h - ground.origin[0]) / hd - 0.5
        cy0 = (origin[1] + ii.reshape(-1) * h - ground.origin[1]) / hd - 0.5
        centre, rho, ok = _hull_centre(ground, cx0 - pad, cx0 + span + pad, cy0 - pad, cy0 + span + pad)
        ok &= np.isfinite(hull[cell, 1])
        if not ok.any():
            continue
        gv = (origin[1] + (r0 * k + np.arange(nb * k + 1)) * s - ground.origin[1]) / hd - 0.5
        S, snap_d = _enclose_grid(ground, gu, gv, radius, SNAP_PER_PATCH, cache)

        def per_quarter(a, f):
            """(4, cells): f over the corners of each quarter of each cell (sliding windows of
            m + 1 corners, every m-th)."""
            m = k // 2
            a = functools.reduce(f, [a[:, d:a.shape[1] - m + d] for d in range(m + 1)])[:, ::m]
            a = functools.reduce(f, [a[d:a.shape[0] - m + d] for d in range(m + 1)])[::m]
            return a.reshape(nb, 2, nx, 2).transpose(1, 3, 0, 2).reshape(4, nb * nx)[:, ok]

        unknown = np.maximum(weight - S[4], 0.0) / weight
        u_lo, u_hi = per_quarter(unknown, np.minimum), per_quarter(unknown, np.maximum)
        cell, centre, rho, r_cell = cell[ok], centre[:, ok], rho[ok], ref[cell[ok]]
        # over a sub-cell the value lies between its corners' less the curvature's (rho (a^2 + b^2)
        # / R^2, module docstring), so over a quarter between its corners' (those of its sub-cells);
        # widened by the snap (Lipschitz) and the sums' rounding
        e = rho * (CURVATURE * 2.0 * s * s / (8.0 * radius**2) + LIPSCHITZ * snap_d / radius) + 1e-12 * (1.0 + rho)
        box = []
        for t, f in enumerate((np.minimum, np.maximum, np.minimum, np.maximum)):
            sign = 1.0 if t % 2 else -1.0
            edge = centre[t // 2] + sign * rho          # the squares on the circle: within rho of g*
            box.append(per_quarter(S[t] / weight, f) + f(u_lo * edge, u_hi * edge) + sign * e)
        x_lo, x_hi, y_lo, y_hi = box
        if ground.surface == "any":
            # its boxes are wide: parts by quadrant round the centre of the cell's box (every
            # fitted gradient of the cell is in one), each about half the box in each axis
            bx0, bx1, by0, by1 = x_lo.min(0), x_hi.max(0), y_lo.min(0), y_hi.max(0)
            mx, my = 0.5 * (bx0 + bx1), 0.5 * (by0 + by1)
            pieces = [(bx0, mx, by0, my), (bx0, mx, my, by1), (mx, bx1, by0, my), (mx, bx1, my, by1)]
        else:   # the quarters of the cell (every rover position is in one)
            pieces = [(x_lo[q], x_hi[q], y_lo[q], y_hi[q]) for q in range(4)]
        polar = np.stack([rounded_box_polar(*p_, 1e-12 * (1.0 + rho), r_cell) for p_ in pieces], 1)
        for q in range(4):
            parts[cell, q] = _intersect(hull[cell], polar[:, q])
        out[cell] = _intersect(hull[cell], _union(polar, r_cell))
    return out, parts


def _union(boxes: NDArray[np.float64], ref: NDArray[np.float64]) -> NDArray[np.float64]:
    """The polar box (n, 4) of the union of polar boxes (n, m, 4) whose azimuths are within half a
    turn of ``ref`` (n,): the smallest and largest of each column (a whole turn where that spans one);
    NaN rows are no set (all NaN: NaN)."""
    lo, hi = np.fmin.reduce, np.fmax.reduce
    union = np.stack([lo(boxes[..., 0], axis=1), hi(boxes[..., 1], axis=1), lo(boxes[..., 2], axis=1),
                      hi(boxes[..., 3], axis=1)], -1)
    whole = union[:, 3] - union[:, 2] >= 2.0 * math.pi
    union[whole, 2] = ref[whole] - math.pi
    union[whole, 3] = ref[whole] + math.pi
    return union
