"""A triangle mesh's top surface (:mod:`ompl_slip.ground` has the definition)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ompl_slip.ground.base import _CHUNK, Ground
from ompl_slip.tolerances import TOL

__all__ = ["MeshGround"]


class MeshGround(Ground):
    """A triangle mesh's top surface (module docstring).

    Parameters
    ----------
    triangles : (m, 3, 3) array, m
        Face vertices, z up. Faces with ``|n_z| <= TOL.zero`` are dropped (no area from above).
    """

    kind = "mesh faces"
    #: A cell's parts: its first three faces one each, the rest together (:meth:`Ground.cell_parts`).
    parts = 4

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
        seen = np.zeros(ny * nx, dtype=np.int64)     # faces folded into each cell so far: its part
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
                order = np.argsort(cell, kind="stable")
                first = np.searchsorted(cell[order], cell[order], side="left")
                part = np.empty_like(cell)
                part[order] = np.arange(cell.size) - first
                part += seen[cell]
                np.add.at(seen, cell, 1)
                fold.add(cell, g[:, 0], g[:, 1], part=part)
