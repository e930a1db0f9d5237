"""The ground a terrain stands for: its source surface, and what each raster cell may hold of it.

A :class:`~ompl_slip.Terrain` is a raster of cells with one plane each (its *nominal* plane, what
:meth:`Terrain.slope` answers). The ground the user gave is finer: a mesh's faces, or the surface
a DEM's posts stand for. This module keeps that source and answers two questions about it:

- ``gradient_at(x, y)``: the source's gradient (dz/dx, dz/dy) under points, for verification;
- ``cell_sets(terrain geometry, reference azimuth, radius)``: for every raster cell, a *polar
  box* ``[gamma_lo, gamma_hi] x [az_lo, az_hi]`` (slope magnitude, uphill azimuth) that contains the slope and azimuth of the ground everywhere in the cell (dilated by
  ``radius`` for the footprint definition). The step check, the risk map and the lower bound
  take the worst case over that box.

The ground definition
---------------------
*Mesh.* The ground under a point is the highest face whose x-y projection contains it (what a
vertical ray hits first). A cell's set is every face with |n_z| > TOL.zero whose projection
meets the cell's interior (creases on a cell edge do not leak into the neighbour). A cell is
ground only if its centre and its four corners are on the mesh (a convex hole-free mesh is then
covered over the whole cell; a hole smaller than a cell that touches none of them is caught by
the verification, not by the raster).

*DEM.* Posts sit at the raster's cell centres. Between four posts the ground is any surface that
is linear along the patch's edges: the bilinear patch, or either triangulation. The bilinear
patch's gradient over the patch is the box ``gx in hull(gx on the two x-edges), gy in hull(gy on
the two y-edges)``, and both triangulations' gradients are corners of that box, so the box's
corners span all three. A cell meets up to four patches; its set is the union of their boxes
(on the raster whose cells are centred on the posts, a quarter of each: there the corner made of
the two edges away from the post is not reached, and each quarter gives the triangle of the
other three; :meth:`DemGround._post_cell_sets`).
Beyond the outermost posts (the raster's outer half cell) the ground keeps the gradient of the
nearest point of the posts' hull (the edge patch's box covers it). A patch with a missing post
(NaN) has no ground: a cell that meets one is not traversable.

*Footprint* (``footprint=(length, width)``, R = hypot / 2): the rover rests on the plane fitted
by least squares to the ground within R of its centre. For a continuous z over a full disc D
around p, integration by parts gives that fit's gradient as a weighted mean of the ground's
gradient: ``g_fit = int_D w grad z dA / int_D w dA`` with ``w = R^2 - |x - p|^2 >= 0`` (from
``int_D z (x - p) dA = int_D (R^2 - |x - p|^2) / 2 grad z dA``, the boundary term vanishing where
w = 0). That is the definition used (where part of the disc has no ground, the mean over the part
that has). It is a convex combination of gradients of the ground within R of p, so for p in a cell
it lies in the convex hull of the set of the cell dilated by R: the polar box of that hull is the
cell's set. :meth:`Ground.footprint_gradient_at` evaluates it by quadrature (positive weights: a
convex combination too, so the same box holds it).

The polar box of a set of gradients
-----------------------------------
For gradients g_k (|g| = tan(slope)) the box is: ``gamma_hi = atan(max |g_k|)``;
``[az_lo, az_hi]`` = ``az_ref +`` the range of ``angle(g_k) - az_ref`` (wrapped to (-pi, pi]) over
the non-level ones (level gradients have no direction and only lower gamma_lo; a range of pi or
more becomes the whole turn); ``gamma_lo = atan(min |g_k| cos(span / 2))`` with span the angular
extent of the g_k, or 0 when span >= pi. The last is the distance from the origin to the convex
hull of the g_k: the hull lies in the sector they span and on the far side of the chord at
``min |g_k| cos(span / 2)`` from the origin (every g_k does, and that half-plane is convex). So the
box contains the hull, hence every g_k and every convex combination of them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_slip.tolerances import TOL

__all__ = ["DemGround", "Ground", "MeshGround", "RasterGround", "polar_box"]

#: (pair) work items handled at once when enumerating faces or patches against cells.
_CHUNK = 1 << 20
#: Quadrature of the footprint's weighted mean gradient: rings x spokes of a polar rule.
_FOOT_RINGS = 6
_FOOT_SPOKES = 16


class _Fold:
    """Running polar-box statistics per cell: min/max |g| and min/max angle from a reference."""

    def __init__(self, n: int, ref: NDArray[np.float64]) -> None:
        self.ref_c, self.ref_s = np.cos(ref), np.sin(ref)
        self.m_lo = np.full(n, np.inf)
        self.m_hi = np.full(n, -np.inf)
        self.o_lo = np.full(n, np.inf)
        self.o_hi = np.full(n, -np.inf)
        self.dead = np.zeros(n, dtype=bool)

    def add(self, cell: NDArray[np.int64], gx: NDArray[np.float64], gy: NDArray[np.float64],
            unique: bool = False) -> None:
        """Fold gradients ``(gx, gy)`` into the cells ``cell`` (``unique``: no cell twice in
        this call, a faster path); NaN kills a cell."""
        bad = ~(np.isfinite(gx) & np.isfinite(gy))
        if bad.any():
            self.dead[cell[bad]] = True
            cell, gx, gy = cell[~bad], gx[~bad], gy[~bad]
        m = np.hypot(gx, gy)
        tilted = m > TOL.zero
        c, s = self.ref_c[cell], self.ref_s[cell]
        # uphill azimuth of g is angle(g); its offset from the reference, in (-pi, pi]; level: none
        off = np.arctan2(c * gy - s * gx, c * gx + s * gy)
        off_lo = np.where(tilted, off, np.inf)
        off_hi = np.where(tilted, off, -np.inf)
        if unique:
            self.m_lo[cell] = np.minimum(self.m_lo[cell], m)
            self.m_hi[cell] = np.maximum(self.m_hi[cell], m)
            self.o_lo[cell] = np.minimum(self.o_lo[cell], off_lo)
            self.o_hi[cell] = np.maximum(self.o_hi[cell], off_hi)
        else:
            np.minimum.at(self.m_lo, cell, m)
            np.maximum.at(self.m_hi, cell, m)
            np.minimum.at(self.o_lo, cell, off_lo)
            np.maximum.at(self.o_hi, cell, off_hi)

    def finish(self, ref: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n, 4): gamma_lo, gamma_hi, az_lo, az_hi (rad); NaN rows where no ground."""
        return polar_box(self.m_lo, self.m_hi, self.o_lo, self.o_hi, self.dead, ref)


def polar_box(m_lo, m_hi, o_lo, o_hi, dead, ref) -> NDArray[np.float64]:
    """The polar box (module docstring) from folded statistics (min/max |g|, min/max angle from
    ``ref``): (n, 4) gamma_lo, gamma_hi, az_lo, az_hi, rad."""
    m_lo, m_hi, o_lo, o_hi = (np.asarray(a, dtype=float) for a in (m_lo, m_hi, o_lo, o_hi))
    out = np.empty((m_lo.size, 4))
    ok = np.isfinite(m_hi) & ~np.asarray(dead, dtype=bool)
    has_dir = np.isfinite(o_lo)
    lo_off = np.where(has_dir, o_lo, 0.0)
    hi_off = np.where(has_dir, o_hi, 0.0)
    span = hi_off - lo_off
    whole = span >= math.pi
    np.copyto(lo_off, -math.pi, where=whole)
    np.copyto(hi_off, math.pi, where=whole)
    m = np.where(np.isfinite(m_lo), m_lo, 0.0)
    np.multiply(m, np.cos(0.5 * np.minimum(span, math.pi)), out=m)
    np.copyto(m, 0.0, where=whole)
    nan = ~ok
    out[:, 0] = np.arctan(m)
    out[:, 1] = np.arctan(np.where(ok, m_hi, 0.0))
    out[:, 2] = ref + lo_off
    out[:, 3] = ref + hi_off
    out[nan] = np.nan
    return out


class Ground:
    """A terrain's source surface (base class; see the module docstring).

    Subclasses implement :meth:`gradient_at` and :meth:`_fold_cells`.
    """

    #: What the surface is, for reports ("mesh faces", "DEM posts (bilinear and triangulations)").
    kind: str = "surface"

    def describe(self) -> str:
        """One line naming the surface, for :class:`~ompl_slip.trajectory.Verification`."""
        return self.kind

    def gradient_at(self, x: Any, y: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(dz/dx, dz/dy) of the ground under points (arrays), NaN where there is none."""
        raise NotImplementedError

    def footprint_gradient_at(self, x: Any, y: Any, radius: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The footprint plane's gradient at points: the (R^2 - r^2)-weighted mean of
        :meth:`gradient_at` over the disc of ``radius`` (m) around each, by a polar quadrature
        (mid-point rings and spokes; samples without ground left out; NaN where the centre has
        no ground)."""
        x = np.asarray(x, dtype=float).reshape(-1)
        y = np.asarray(y, dtype=float).reshape(-1)
        rings = (np.arange(_FOOT_RINGS) + 0.5) / _FOOT_RINGS * radius
        spokes = (np.arange(_FOOT_SPOKES) + 0.5) / _FOOT_SPOKES * 2.0 * math.pi
        rr, aa = np.meshgrid(rings, spokes, indexing="ij")
        w = ((radius**2 - rr**2) * rr).reshape(-1)               # weight x the ring's r (area element)
        dx, dy = (rr * np.cos(aa)).reshape(-1), (rr * np.sin(aa)).reshape(-1)
        gx, gy = self.gradient_at((x[:, None] + dx).reshape(-1), (y[:, None] + dy).reshape(-1))
        gx, gy = gx.reshape(x.size, -1), gy.reshape(x.size, -1)
        has = np.isfinite(gx) & np.isfinite(gy)
        wt = np.where(has, w, 0.0)
        tot = wt.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            fx = (np.where(has, gx, 0.0) * wt).sum(axis=1) / tot
            fy = (np.where(has, gy, 0.0) * wt).sum(axis=1) / tot
        cx, cy = self.gradient_at(x, y)
        centre = np.isfinite(cx) & (tot > 0.0)
        return np.where(centre, fx, np.nan), np.where(centre, fy, np.nan)

    def cell_sets(self, origin: tuple[float, float], shape: tuple[int, int], cell_size: float,
                  reference: NDArray[np.float64], radius: float = 0.0) -> NDArray[np.float64]:
        """Polar boxes of the raster's cells: (ny, nx, 4) gamma_lo, gamma_hi, az_lo, az_hi (rad).

        Parameters
        ----------
        origin, shape, cell_size
            The raster (lower-left corner, m; (ny, nx); m).
        reference : (ny, nx) array, rad
            Azimuth the angles are measured from (the cell's nominal uphill azimuth); a set
            that spans less than half a turn comes out within half a turn of it.
        radius : float, m
            0: the cell itself; > 0: the footprint definition (the cell dilated by ``radius``).

        Returns
        -------
        (ny, nx, 4) array; NaN rows where the definition gives no ground (not traversable).
        """
        ny, nx = shape
        ref = np.nan_to_num(np.asarray(reference, dtype=float), nan=0.0).reshape(-1)
        fold = _Fold(ny * nx, ref)
        self._fold_cells(fold, origin, shape, float(cell_size), 0.0, own=True)
        if radius > 0.0:
            own_dead = fold.dead | ~np.isfinite(fold.m_hi)
            fold = _Fold(ny * nx, ref)
            self._fold_cells(fold, origin, shape, float(cell_size), float(radius), own=False)
            fold.dead |= own_dead
        return fold.finish(ref).reshape(ny, nx, 4)

    def _fold_cells(self, fold: _Fold, origin, shape, h: float, pad: float, own: bool) -> None:
        raise NotImplementedError


class RasterGround(Ground):
    """The raster's own planes as the ground (a terrain built from heights and normals arrays:
    nothing finer is known). Each cell's set is its nominal plane."""

    kind = "raster planes (no finer source was given)"

    def __init__(self, origin, cell_size: float, gradient: NDArray[np.float64]) -> None:
        self.origin = (float(origin[0]), float(origin[1]))
        self.h = float(cell_size)
        self.gradient = np.asarray(gradient, dtype=float)

    def gradient_at(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        ny, nx = self.gradient.shape[:2]
        u = (x - self.origin[0]) / self.h
        v = (y - self.origin[1]) / self.h
        inside = (u >= 0) & (u < nx) & (v >= 0) & (v < ny)
        j = np.where(inside, u, 0).astype(np.int64)
        i = np.where(inside, v, 0).astype(np.int64)
        g = self.gradient[i, j]
        return np.where(inside, g[..., 0], np.nan), np.where(inside, g[..., 1], np.nan)

    def _fold_cells(self, fold, origin, shape, h, pad, own):
        ny, nx = shape
        r = int(math.ceil(pad / h - 1e-9)) if pad > 0 else 0
        g = self.gradient
        for di in range(-r, r + 1):
            for dj in range(-r, r + 1):
                i = np.arange(ny)[:, None] + np.zeros((1, nx), dtype=np.int64)
                j = np.arange(nx)[None, :] + np.zeros((ny, 1), dtype=np.int64)
                si, sj = i + di, j + dj
                ok = (si >= 0) & (si < ny) & (sj >= 0) & (sj < nx)
                cell = (i * nx + j)[ok]
                gg = g[si[ok], sj[ok]]
                if not own:  # footprint: cells without ground are left out of the mean
                    fin = np.isfinite(gg).all(axis=-1)
                    cell, gg = cell[fin], gg[fin]
                fold.add(cell, gg[:, 0], gg[:, 1], unique=True)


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


class MeshGround(Ground):
    """A triangle mesh's top surface (module docstring).

    Parameters
    ----------
    triangles : (m, 3, 3) array, m
        Face vertices, z up. Faces with ``|n_z| <= TOL.zero`` are dropped (no area from above).
    """

    kind = "mesh faces"

    def __init__(self, triangles, normals=None) -> None:
        tri = np.asarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
        if normals is None:
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        else:
            n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        n = np.where(n[:, 2:3] < 0.0, -n, n)
        keep = n[:, 2] > TOL.zero
        self.tri = np.ascontiguousarray(tri[keep])
        self.grad = np.ascontiguousarray(-n[keep, :2] / n[keep, 2:3])
        self._n = np.ascontiguousarray(n[keep])
        self._index = None

    def describe(self) -> str:
        return f"mesh faces ({len(self.tri)} faces)"

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_index"] = None     # rebuilt on demand
        return state

    # ---------------------------------------------------------------- point location
    def _build_index(self):
        tri = self.tri
        lo = tri[:, :, :2].min(axis=1)
        hi = tri[:, :, :2].max(axis=1)
        ext = np.median(np.max(hi - lo, axis=1)) if len(tri) else 1.0
        b = float(max(ext, 1e-9)) * 2.0
        org = lo.min(axis=0) if len(tri) else np.zeros(2)
        jlo = np.floor((lo[:, 0] - org[0]) / b).astype(np.int64)
        jhi = np.floor((hi[:, 0] - org[0]) / b).astype(np.int64)
        ilo = np.floor((lo[:, 1] - org[1]) / b).astype(np.int64)
        ihi = np.floor((hi[:, 1] - org[1]) / b).astype(np.int64)
        nbx = int(jhi.max()) + 1 if len(tri) else 1
        nby = int(ihi.max()) + 1 if len(tri) else 1
        wj, wi = jhi - jlo + 1, ihi - ilo + 1
        counts = wj * wi
        f = np.repeat(np.arange(len(tri)), counts)
        local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
        bi = ilo[f] + local // wj[f]
        bj = jlo[f] + local % wj[f]
        key = bi * nbx + bj
        order = np.argsort(key, kind="stable")
        start = np.searchsorted(key[order], np.arange(nbx * nby + 1))
        self._index = (org, b, nbx, nby, f[order], start)

    def face_at(self, x, y) -> NDArray[np.int64]:
        """Index (into :attr:`tri`) of the highest face whose projection contains each point
        (a point on a shared edge: any of them); -1 where none does."""
        if self._index is None:
            self._build_index()
        org, b, nbx, nby, faces, start = self._index
        x = np.asarray(x, dtype=float).reshape(-1)
        y = np.asarray(y, dtype=float).reshape(-1)
        out = np.full(x.size, -1, dtype=np.int64)
        bj = np.floor((np.nan_to_num(x, nan=-1e300) - org[0]) / b)
        bi = np.floor((np.nan_to_num(y, nan=-1e300) - org[1]) / b)
        ok = (bj >= 0) & (bj < nbx) & (bi >= 0) & (bi < nby)
        q = np.flatnonzero(ok)
        if q.size == 0:
            return out
        key = (bi[q] * nbx + bj[q]).astype(np.int64)
        n = start[key + 1] - start[key]
        pq = np.repeat(q, n)
        pos = np.repeat(start[key], n) + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))
        f = faces[pos]
        t = self.tri[f]
        px, py = x[pq], y[pq]
        dx, dy = px - t[:, 0, 0], py - t[:, 0, 1]
        e1 = t[:, 1, :2] - t[:, 0, :2]
        e2 = t[:, 2, :2] - t[:, 0, :2]
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (dx * e2[:, 1] - dy * e2[:, 0]) / det
            tt = (e1[:, 0] * dy - e1[:, 1] * dx) / det
        tol = 1e-9
        inside = (s > -tol) & (tt > -tol) & (1.0 - s - tt > -tol)
        pq, f, dx, dy = pq[inside], f[inside], dx[inside], dy[inside]
        nf = self._n[f]
        z = self.tri[f, 0, 2] - (nf[:, 0] * dx + nf[:, 1] * dy) / nf[:, 2]
        best = np.full(x.size, -np.inf)
        np.maximum.at(best, pq, z)
        top = z >= best[pq]
        out[pq[top]] = f[top]
        return out

    def gradient_at(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        f = self.face_at(x, y).reshape(x.shape)
        g = self.grad[np.maximum(f, 0)]
        return np.where(f >= 0, g[..., 0], np.nan), np.where(f >= 0, g[..., 1], np.nan)

    # ---------------------------------------------------------------- cell sets
    def _fold_cells(self, fold, origin, shape, h, pad, own):
        ny, nx = shape
        x0, y0 = origin
        tri = self.tri
        if own:   # a cell is ground only if its four corners are on the mesh (module docstring)
            from ompl_slip.rasterize import rasterize_triangles

            _, top = rasterize_triangles(tri, self._n, (x0 - 0.5 * h, y0 - 0.5 * h), (ny + 1, nx + 1), h)
            bare = top < 0
            fold.dead |= (bare[:-1, :-1] | bare[:-1, 1:] | bare[1:, :-1] | bare[1:, 1:]).reshape(-1)
        e = 1e-9 * h                                   # the cell's interior: shrunk by e
        u = (tri[:, :, 0] - x0) / h
        v = (tri[:, :, 1] - y0) / h
        p = pad / h
        j_lo = np.clip(np.floor(u.min(axis=1) - p), 0, nx - 1).astype(np.int64)
        j_hi = np.clip(np.floor(u.max(axis=1) + p), 0, nx - 1).astype(np.int64)
        i_lo = np.clip(np.floor(v.min(axis=1) - p), 0, ny - 1).astype(np.int64)
        i_hi = np.clip(np.floor(v.max(axis=1) + p), 0, ny - 1).astype(np.int64)
        outside = (u.max(axis=1) + p < 0) | (u.min(axis=1) - p >= nx) | (v.max(axis=1) + p < 0) | (v.min(axis=1) - p >= ny)
        width = j_hi - j_lo + 1
        counts = np.where(outside, 0, width * (i_hi - i_lo + 1))
        ends = np.cumsum(counts)
        total = int(ends[-1]) if len(ends) else 0
        # edge normals (pointing out of the triangle whatever its winding)
        a2 = tri[:, :, :2]
        area2 = ((a2[:, 1, 0] - a2[:, 0, 0]) * (a2[:, 2, 1] - a2[:, 0, 1])
                 - (a2[:, 1, 1] - a2[:, 0, 1]) * (a2[:, 2, 0] - a2[:, 0, 0]))
        orient = np.where(area2 >= 0.0, 1.0, -1.0)
        for k0 in range(0, total, _CHUNK):
            k = np.arange(k0, min(k0 + _CHUNK, total), dtype=np.int64)
            f = np.searchsorted(ends, k, side="right")
            local = k - (ends[f] - counts[f])
            i = i_lo[f] + local // width[f]
            j = j_lo[f] + local % width[f]
            xl = x0 + j * h - pad + e
            xh = x0 + (j + 1) * h + pad - e
            yl = y0 + i * h - pad + e
            yh = y0 + (i + 1) * h + pad - e
            t = a2[f]
            sep = (t[:, :, 0].max(1) <= xl) | (t[:, :, 0].min(1) >= xh) | (t[:, :, 1].max(1) <= yl) | (t[:, :, 1].min(1) >= yh)
            o = orient[f]
            for ea in range(3):
                pa, pb = t[:, ea], t[:, (ea + 1) % 3]
                # outward normal of edge a->b for a counter-clockwise triangle: (dy, -dx)
                nxe = (pb[:, 1] - pa[:, 1]) * o
                nye = -(pb[:, 0] - pa[:, 0]) * o
                dmin = (np.minimum(nxe * (xl - pa[:, 0]), nxe * (xh - pa[:, 0]))
                        + np.minimum(nye * (yl - pa[:, 1]), nye * (yh - pa[:, 1])))
                sep |= dmin >= 0.0       # every corner of the cell on the outer side of the edge
            keep = ~sep
            if keep.any():
                cell = i[keep] * nx + j[keep]
                g = self.grad[f[keep]]
                fold.add(cell, g[:, 0], g[:, 1])
