"""A DEM's posts and the surfaces between them (:mod:`ompl_slip.ground` has the definition)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ompl_slip.ground.base import Ground, polar_box
from ompl_slip.tolerances import TOL

__all__ = ["DemGround"]


class DemGround(Ground):
    """A DEM's posts and the surfaces between them (module docstring).

    Parameters
    ----------
    heights : (ny, nx) array, m
        Posts at ``(x0 + (j + 0.5) h, y0 + (i + 0.5) h)``; NaN where there is none.
    cell_size : float, m
        Post spacing h.
    origin : (x0, y0), m
        Lower-left corner of the raster whose cell centres the posts are.
    """

    kind = "DEM surface between posts (bilinear and both triangulations)"

    def __init__(self, heights, cell_size: float, origin) -> None:
        self.z = np.asarray(heights, dtype=float)
        self.h = float(cell_size)
        self.origin = (float(origin[0]), float(origin[1]))

    @property
    def patches(self) -> tuple[int, int]:
        """(rows, columns) of patches between the posts (0 when fewer than 2 x 2 posts)."""
        ny, nx = self.z.shape
        return (ny - 1, nx - 1) if ny >= 2 and nx >= 2 else (0, 0)

    def edge_gradients(self, pi, pj):
        """Of patches (pi, pj) (arrays): gx on their lower and upper x-edges and gy on their left
        and right y-edges, each (..., 2); NaN where a post is missing."""
        z, h = self.z, self.h
        z00, z01, z10, z11 = z[pi, pj], z[pi, pj + 1], z[pi + 1, pj], z[pi + 1, pj + 1]
        return (np.stack([(z01 - z00) / h, (z11 - z10) / h], -1),
                np.stack([(z10 - z00) / h, (z11 - z01) / h], -1))

    def _patch(self, x, y):
        """Patch (pi, pj) under points (clamped to the posts' hull) and the clamped local u, v."""
        px = (np.asarray(x, dtype=float) - self.origin[0]) / self.h - 0.5
        py = (np.asarray(y, dtype=float) - self.origin[1]) / self.h - 0.5
        npy, npx = self.patches
        pj = np.clip(np.floor(np.nan_to_num(px, nan=-1.0)), 0, max(npx - 1, 0)).astype(np.int64)
        pi = np.clip(np.floor(np.nan_to_num(py, nan=-1.0)), 0, max(npy - 1, 0)).astype(np.int64)
        u = np.clip(px - pj, 0.0, 1.0)
        v = np.clip(py - pi, 0.0, 1.0)
        ny, nx = self.z.shape
        inside = (px >= -0.5) & (px < nx - 0.5) & (py >= -0.5) & (py < ny - 0.5) & (npx > 0) & (npy > 0)
        return pi, pj, u, v, inside

    def gradient_at(self, x, y, surface: str = "bilinear"):
        """Gradient of the DEM's ground at points; ``surface`` "bilinear" (default), "lower"
        (triangles split along the diagonal from the lower-left post) or "upper" (along the
        other diagonal)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        pi, pj, u, v, inside = self._patch(x, y)
        if self.patches[0] == 0:
            nan = np.full(x.shape, np.nan)
            return nan, nan.copy()
        gxe, gye = self.edge_gradients(pi, pj)   # (..., 2): lower, upper x-edge; left, right y-edge
        if surface == "bilinear":
            gx = gxe[..., 0] * (1.0 - v) + gxe[..., 1] * v
            gy = gye[..., 0] * (1.0 - u) + gye[..., 1] * u
        elif surface == "lower":   # diagonal (0,0)-(1,1): below it the triangle with the lower edge
            below = v <= u
            gx = np.where(below, gxe[..., 0], gxe[..., 1])
            gy = np.where(below, gye[..., 1], gye[..., 0])
        elif surface == "upper":   # diagonal (0,1)-(1,0)
            below = u + v <= 1.0
            gx = np.where(below, gxe[..., 0], gxe[..., 1])
            gy = np.where(below, gye[..., 0], gye[..., 1])
        else:
            raise ValueError(f"surface must be 'bilinear', 'lower' or 'upper', got {surface!r}")
        return np.where(inside, gx, np.nan), np.where(inside, gy, np.nan)

    def cell_sets(self, origin, shape, cell_size, reference, radius=0.0):
        if radius == 0.0 and self._is_post_raster(origin, shape, cell_size) and self.patches[0] > 0:
            return self._post_cell_sets(np.nan_to_num(np.asarray(reference, dtype=float), nan=0.0))
        return super().cell_sets(origin, shape, cell_size, reference, radius)

    def _is_post_raster(self, origin, shape, cell_size) -> bool:
        return (tuple(shape) == self.z.shape and float(cell_size) == self.h
                and (float(origin[0]), float(origin[1])) == self.origin)

    def _post_cell_sets(self, ref: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`cell_sets` of the raster whose cell centres are the posts, vectorised by patch.

        Cell (i, j) meets four patches, a quarter of each: (i - 1 .. i, j - 1 .. j). In the
        quarter next to post (i, j) the ground's gradient lies in the triangle of three of the
        patch box's four corners: the corner made of the two edges *away* from the post is
        missing. (Both triangulations' triangles there have gradients at the other three corners;
        the bilinear patch's gradients over the quarter form the sub-box between the post's two
        edges and the box's centre, which lies on the triangle's long side.) So each patch gives
        the |g| range and the azimuth interval (from its first tilted corner) of those three
        corners, and a cell takes the union over its quarters from its own reference. Where a
        patch is clamped (the raster's outer half cell, beyond the posts) all four corners are
        used. Sound like the general path, and tighter (tests compare the two)."""
        ny, nx = self.z.shape
        z, h = self.z, self.h
        gxe = ((z[:-1, 1:] - z[:-1, :-1]) / h, (z[1:, 1:] - z[1:, :-1]) / h)   # lower, upper x-edge
        gye = ((z[1:, :-1] - z[:-1, :-1]) / h, (z[1:, 1:] - z[:-1, 1:]) / h)   # left, right y-edge
        mags, angs = [], []
        for gx in gxe:            # corner 2 a + b: (gx of x-edge a, gy of y-edge b)
            for gy in gye:
                mags.append(np.hypot(gx, gy))
                angs.append(np.where(mags[-1] > TOL.zero, np.arctan2(gy, gx), np.nan))
        del gxe, gye

        def aggregate(corners):
            """|g| range and absolute azimuth interval of the given corners, per patch, padded
            (row/column k + 1 is patch k, the edge patches repeated: cell i sees i and i + 1)."""
            m = [mags[c] for c in corners]
            m_lo, m_hi = m[0], m[0]
            for v in m[1:]:
                m_lo, m_hi = np.minimum(m_lo, v), np.maximum(m_hi, v)   # NaN propagates
            base = angs[corners[0]]
            for c in corners[1:]:
                base = np.where(np.isnan(base), angs[c], base)            # the first tilted corner's
            p_lo = np.full(base.shape, np.nan)
            p_hi = np.full(base.shape, np.nan)
            for c in corners:
                d = angs[c] - base                                        # in (-2 pi, 2 pi): wrap once
                d -= 2.0 * math.pi * (d > math.pi)
                d += 2.0 * math.pi * (d <= -math.pi)
                np.fmin(p_lo, d, out=p_lo)
                np.fmax(p_hi, d, out=p_hi)
            return [np.pad(a, 1, mode="edge") for a in (m_lo, m_hi, p_lo + base, p_hi + base)]

        full = aggregate([0, 1, 2, 3])
        rows, cols = np.arange(ny)[:, None], np.arange(nx)[None, :]
        c_lo = np.full((ny, nx), np.inf)
        c_hi = np.full((ny, nx), -np.inf)
        o_lo = np.full((ny, nx), np.inf)
        o_hi = np.full((ny, nx), -np.inf)
        lo = np.empty((ny, nx))
        for di in (0, 1):          # 0: the patch below the post (the post on its upper edge), 1: above
            for dj in (0, 1):      # 0: left of the post, 1: right
                far = 2 * di + dj  # the corner of the two edges away from the post
                part = aggregate([c for c in range(4) if c != far])
                window = (slice(di, di + ny), slice(dj, dj + nx))
                clamped = (rows == (0 if di == 0 else ny - 1)) | (cols == (0 if dj == 0 else nx - 1))
                m_lo, m_hi, p_lo, p_hi = (np.where(clamped, f[window], q[window]) for f, q in zip(full, part))
                np.minimum(c_lo, m_lo, out=c_lo)
                np.maximum(c_hi, m_hi, out=c_hi)
                np.subtract(p_lo, ref, out=lo)                   # the interval from the cell's reference
                lo += math.pi
                np.mod(lo, 2.0 * math.pi, out=lo)
                lo -= math.pi
                np.fmin(o_lo, lo, out=o_lo)                      # fmin: a level patch has no direction
                lo += p_hi - p_lo
                np.fmax(o_hi, lo, out=o_hi)
        dead = ~np.isfinite(c_hi)
        return polar_box(c_lo.ravel(), c_hi.ravel(), o_lo.ravel(), o_hi.ravel(), dead.ravel(),
                         ref.ravel()).reshape(ny, nx, 4)

    def _fold_cells(self, fold, origin, shape, h, pad, own):
        ny, nx = shape
        npy, npx = self.patches
        if npy == 0 or npx == 0:
            fold.dead[:] = True
            return
        x0, y0 = origin
        hd = self.h
        # each raster cell [x0 + j h - pad, x0 + (j+1) h + pad) in patch coordinates
        e = 1e-9
        cx0 = (x0 - pad - self.origin[0]) / hd - 0.5
        cy0 = (y0 - pad - self.origin[1]) / hd - 0.5
        w = (h + 2 * pad) / hd
        j = np.arange(nx)
        i = np.arange(ny)
        pj_lo = np.clip(np.floor(cx0 + j * h / hd + e), 0, npx - 1).astype(np.int64)
        pj_hi = np.clip(np.ceil(cx0 + j * h / hd + w - e) - 1, 0, npx - 1).astype(np.int64)
        pi_lo = np.clip(np.floor(cy0 + i * h / hd + e), 0, npy - 1).astype(np.int64)
        pi_hi = np.clip(np.ceil(cy0 + i * h / hd + w - e) - 1, 0, npy - 1).astype(np.int64)
        span_j = int((pj_hi - pj_lo).max()) + 1
        span_i = int((pi_hi - pi_lo).max()) + 1
        cell = (i[:, None] * nx + j[None, :])
        for di in range(span_i):
            pi = pi_lo + di
            oki = pi <= pi_hi
            for dj in range(span_j):
                pj = pj_lo + dj
                ok = oki[:, None] & (pj <= pj_hi)[None, :]
                P, Q = np.broadcast_arrays(pi[:, None], pj[None, :])
                c, P, Q = cell[ok], P[ok], Q[ok]
                gxe, gye = self.edge_gradients(P, Q)
                if not own:   # footprint: patches without ground are left out of the mean
                    fin = np.isfinite(gxe).all(-1) & np.isfinite(gye).all(-1)
                    c, gxe, gye = c[fin], gxe[fin], gye[fin]
                for a in range(2):
                    for b in range(2):
                        fold.add(c, gxe[:, a], gye[:, b], unique=True)
