"""Pure array functions on a regular terrain raster: gradients, normals, slopes, headings.

The raster convention used throughout: cell ``(i, j)`` of a raster with lower-left corner
``(x0, y0)`` and cell size ``h`` covers ``x0 + j*h <= x < x0 + (j+1)*h`` and
``y0 + i*h <= y < y0 + (i+1)*h``; row ``i`` goes with y, column ``j`` with x, and values are
sampled at the cell centre ``(x0 + (j+0.5)*h, y0 + (i+0.5)*h)``.

Each cell carries a plane: its centre height and the gradient ``(dz/dx, dz/dy)``. Slope, normal
and uphill azimuth are constant per cell; :class:`ompl_slip.Terrain` holds the arrays and does
the lookups, these functions compute them. Nothing here knows about meshes or files.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ompl_slip.motion.rover import wrap_angle  # the one wrap: OMPL's SO2 enforceBounds, [-pi, pi)
from ompl_slip.tolerances import TOL

__all__ = [
    "azimuth_from_normals",
    "footprint_gradient",
    "masked_gradient",
    "normals_from_gradient",
    "slope_and_heading",
    "slope_and_heading_scalar",
    "slope_from_normals",
    "wrap_angle",
]

TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi


def masked_gradient(z: NDArray[np.float64], mask: NDArray[np.bool_], cell_size: float) -> NDArray[np.float64]:
    """Gradient of a height raster using only cells that have ground.

    Central differences where both neighbours along an axis have ground, one-sided differences
    where only one has, and zero where neither has (an isolated cell or a one-cell-wide strip is
    taken as level along that axis). Exact on a planar raster, including next to holes.

    Parameters
    ----------
    z : (ny, nx) array, m
        Heights at cell centres; values where ``mask`` is False are ignored.
    mask : (ny, nx) bool array
        True where there is ground.
    cell_size : float, m

    Returns
    -------
    gradient : (ny, nx, 2) array, m/m
        ``(dz/dx, dz/dy)`` per cell; NaN where ``mask`` is False.
    """
    z = np.where(mask, z, 0.0)
    grad = np.zeros(z.shape + (2,))
    for axis, out in ((1, 0), (0, 1)):  # x is axis 1 (columns), y is axis 0 (rows)
        zf = np.moveaxis(z, axis, 0)
        mf = np.moveaxis(mask, axis, 0)
        g = np.zeros_like(zf)
        if zf.shape[0] > 1:
            has_next = np.zeros_like(mf)
            has_prev = np.zeros_like(mf)
            has_next[:-1] = mf[1:]
            has_prev[1:] = mf[:-1]
            z_next = np.zeros_like(zf)
            z_prev = np.zeros_like(zf)
            z_next[:-1] = zf[1:]
            z_prev[1:] = zf[:-1]
            both = has_next & has_prev
            only_next = has_next & ~has_prev
            only_prev = has_prev & ~has_next
            g = np.where(both, (z_next - z_prev) / (2.0 * cell_size), g)
            g = np.where(only_next, (z_next - zf) / cell_size, g)
            g = np.where(only_prev, (zf - z_prev) / cell_size, g)
        grad[..., out] = np.moveaxis(g, 0, axis)
    grad[~mask] = np.nan
    return grad


def normals_from_gradient(gradient: NDArray[np.float64]) -> NDArray[np.float64]:
    """Upward unit normals of the planes ``z = gx*x + gy*y + c``.

    Parameters
    ----------
    gradient : (..., 2) array, m/m

    Returns
    -------
    normals : (..., 3) array
        ``(-gx, -gy, 1) / sqrt(1 + gx**2 + gy**2)``; NaN where the gradient is NaN.
    """
    gradient = np.asarray(gradient, dtype=float)
    n = np.concatenate([-gradient, np.ones(gradient.shape[:-1] + (1,))], axis=-1)
    n[np.isnan(gradient).any(axis=-1)] = np.nan
    # divided by its largest component first, so that a huge gradient (a 1e200 m cliff) gives a
    # vertical normal instead of squaring into inf and coming out level
    with np.errstate(invalid="ignore"):   # an infinite gradient: NaN, not a guess
        n = n / np.max(np.abs(n), axis=-1, keepdims=True)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def gradient_from_normals(normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """Gradient ``(dz/dx, dz/dy) = -(nx, ny) / nz`` of the planes with upward ``normals`` (..., 3)."""
    normals = np.asarray(normals, dtype=float)
    return -normals[..., :2] / normals[..., 2:3]


def slope_from_normals(normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """Slope magnitude gamma_m (rad) of planes with upward unit ``normals`` (..., 3).

    ``atan2(hypot(nx, ny), nz)``, which is accurate for small and large slopes alike (``acos(nz)``
    loses precision near 0). NaN stays NaN.
    """
    normals = np.asarray(normals, dtype=float)
    return np.arctan2(np.hypot(normals[..., 0], normals[..., 1]), normals[..., 2])


def azimuth_from_normals(normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """Uphill azimuth (rad, in (-pi, pi]) of planes with upward unit ``normals`` (..., 3).

    The uphill direction in the x-y plane is the gradient, ``-(nx, ny)``; its yaw is
    ``atan2(-ny, -nx)``. Where the plane is level (horizontal part of the normal below
    ``TOL.zero``) the azimuth is 0, not the arbitrary ``atan2(-0, -0) = -pi``. NaN stays NaN.
    """
    normals = np.asarray(normals, dtype=float)
    nx, ny = normals[..., 0], normals[..., 1]
    level = np.hypot(nx, ny) <= TOL.zero
    return np.where(level, 0.0, np.arctan2(-ny, -nx) + 0.0)  # + 0.0 turns -0.0 into 0.0


def slope_and_heading(
    slope_magnitude: ArrayLike, uphill_azimuth: ArrayLike, yaw: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Signed slope gamma and heading psi the slip model takes, for travel at ``yaw``.

    Table 1's convention (Nishishita & Ishigami 2025): ``delta = wrap(yaw - uphill_azimuth)``
    into [-pi, pi); if ``|delta| <= pi/2`` the rover climbs: ``gamma = +gamma_m``,
    ``psi = |delta|``; otherwise it descends: ``gamma = -gamma_m``, ``psi = pi - |delta|``.
    So psi is in [0, pi/2] (0 = straight up or down the fall line, pi/2 = along the contour).

    Parameters
    ----------
    slope_magnitude : float or array, rad
        gamma_m >= 0.
    uphill_azimuth : float or array, rad
    yaw : float or array, rad
        Direction of travel.

    Returns
    -------
    gamma : array, rad
        Signed slope (negative = descending). ``-0.0`` never appears: level ground gives ``0.0``.
    psi : array, rad
        Heading relative to the fall line, in [0, pi/2]. NaN inputs give NaN.
    """
    g = np.asarray(slope_magnitude, dtype=float)
    delta = np.abs(wrap_angle(np.asarray(yaw, dtype=float) - uphill_azimuth))
    up = delta <= HALF_PI
    gamma = np.where(up, g, 0.0 - g)
    psi = np.where(up, delta, math.pi - delta)
    nan = np.isnan(delta) | np.isnan(g)
    return np.where(nan, np.nan, gamma), np.where(nan, np.nan, psi)


def slope_and_heading_scalar(slope_magnitude: float, uphill_azimuth: float, yaw: float) -> tuple[float, float]:
    """Scalar twin of :func:`slope_and_heading` on Python floats (no numpy), same arithmetic."""
    if slope_magnitude != slope_magnitude:  # NaN: no ground
        return math.nan, math.nan
    delta = abs(wrap_angle(yaw - uphill_azimuth))
    if delta <= HALF_PI:
        return slope_magnitude, delta
    if delta > HALF_PI:
        return 0.0 - slope_magnitude, math.pi - delta
    return math.nan, math.nan  # delta is NaN


def footprint_gradient(
    z: NDArray[np.float64], mask: NDArray[np.bool_], cell_size: float, radius: float
) -> NDArray[np.float64]:
    """Gradient of the plane fitted to the ground within ``radius`` of each cell centre.

    A weighted least-squares fit ``z = a + b*dx + c*dy`` over the cell centres with ground that lie
    within ``radius`` (m) of the cell's centre, computed for all cells at once with correlations
    of the raster with the disc and its moments. Where fewer than three non-collinear cells are
    in reach (a tiny radius, or the rim of a hole) the cell keeps its plain gradient
    (:func:`masked_gradient`). On a planar raster the fit is exact.

    Parameters
    ----------
    z : (ny, nx) array, m
    mask : (ny, nx) bool array
    cell_size : float, m
    radius : float, m

    Returns
    -------
    gradient : (ny, nx, 2) array, m/m
        NaN where ``mask`` is False.
    """
    from scipy import ndimage

    r_cells = int(math.floor(radius / cell_size + TOL.terrain_grid_snap))  # cells in reach
    plain = masked_gradient(z, mask, cell_size)
    if r_cells < 1:
        return plain
    off = np.arange(-r_cells, r_cells + 1) * cell_size
    dx, dy = np.meshgrid(off, off)  # dx varies along columns (x), dy along rows (y)
    disc = (np.hypot(dx, dy) <= radius + TOL.terrain_grid_snap * cell_size).astype(float)
    w = mask.astype(float)
    wz = np.where(mask, z, 0.0)

    def corr(a: NDArray[np.float64], k: NDArray[np.float64]) -> NDArray[np.float64]:
        return ndimage.correlate(a, k, mode="constant", cval=0.0)

    s0, sx, sy = corr(w, disc), corr(w, disc * dx), corr(w, disc * dy)
    sxx, sxy, syy = corr(w, disc * dx * dx), corr(w, disc * dx * dy), corr(w, disc * dy * dy)
    sz, sxz, syz = corr(wz, disc), corr(wz, disc * dx), corr(wz, disc * dy)
    a = np.stack(
        [np.stack([s0, sx, sy], -1), np.stack([sx, sxx, sxy], -1), np.stack([sy, sxy, syy], -1)], -2
    )
    rhs = np.stack([sz, sxz, syz], -1)
    # Well-posed where the cells in reach are not collinear: the covariance of their offsets has
    # a determinant well above rounding (three cells of a grid in an L give (h^2 / 9)^2 or so).
    n = np.maximum(s0, 1.0)
    cxx, cyy, cxy = sxx / n - (sx / n) ** 2, syy / n - (sy / n) ** 2, sxy / n - sx * sy / n**2
    ok = mask & (s0 >= 3.0) & (cxx * cyy - cxy**2 > 1e-6 * cell_size**4)
    out = plain.copy()
    if ok.any():
        sol = np.linalg.solve(a[ok], rhs[ok][..., None])[..., 0]
        out[ok] = sol[:, 1:3]
    return out
