"""A triangle mesh's top surface and where it is not continuous (:mod:`ompl_slip.ground` has the
definition, "Continuity" the rule for walls and steps)."""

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
        Face vertices, z up. Faces with ``|n_z| <= TOL.zero`` (vertical) have no area from
        above: they are no ground, and they are walls (:attr:`breaks`).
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
        self._wall = np.ascontiguousarray(tri[~keep])
        self._index = None
        self._breaks = None          # computed on demand (:attr:`breaks`)
        self._break_index = None

    def describe(self) -> str:
        return f"mesh faces ({len(self.tri)} faces)"

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_index"] = None     # rebuilt on demand
        state["_break_index"] = None
        return state

    # ---------------------------------------------------------------- point location
    def _build_index(self):
        tri = self.tri
        self._index = _buckets(tri[:, :, :2].min(axis=1), tri[:, :, :2].max(axis=1))

    def face_at(self, x, y) -> NDArray[np.int64]:
        """Index (into :attr:`tri`) of the highest face whose projection contains each point
        (a point on a shared edge: any of them); -1 where none does."""
        x = np.asarray(x, dtype=float).reshape(-1)
        out = np.full(x.size, -1, dtype=np.int64)
        pq, f, z, best = self._containing(x, y)
        top = z >= best[pq]
        out[pq[top]] = f[top]
        return out

    def lower_gradients_at(self, x, y):
        """(k, dz/dx, dz/dy) of the faces containing point ``k`` more than ``TOL.ground_weld``
        below its top face (an overhang's floor, a closed solid's bottom), one row per face."""
        pq, f, z, best = self._containing(x, y)
        low = z < best[pq] - TOL.ground_weld
        g = self.grad[f[low]]
        return pq[low], g[:, 0], g[:, 1]

    def _containing(self, x, y):
        """(point, face, the face's height there, each point's top height) for every face whose
        closed projection contains a point (1e-9 in barycentric coordinates)."""
        if self._index is None:
            self._build_index()
        org, b, nbx, nby, faces, start = self._index
        x = np.asarray(x, dtype=float).reshape(-1)
        y = np.asarray(y, dtype=float).reshape(-1)
        best = np.full(x.size, -np.inf)
        empty = np.zeros(0, dtype=np.int64)
        bj = np.floor((np.nan_to_num(x, nan=-1e300) - org[0]) / b)
        bi = np.floor((np.nan_to_num(y, nan=-1e300) - org[1]) / b)
        ok = (bj >= 0) & (bj < nbx) & (bi >= 0) & (bi < nby)
        q = np.flatnonzero(ok)
        if q.size == 0:
            return empty, empty, np.zeros(0), best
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
        np.maximum.at(best, pq, z)
        return pq, f, z, best

    def height_at(self, x, y) -> NDArray[np.float64]:
        """Height (m) of the ground under points: the plane of :meth:`face_at`'s face; NaN where
        there is none."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        f = self.face_at(x, y).reshape(x.shape)
        k = np.maximum(f, 0)
        t, nf = self.tri[k, 0], self._n[k]
        z = t[..., 2] - (nf[..., 0] * (x - t[..., 0]) + nf[..., 1] * (y - t[..., 1])) / nf[..., 2]
        return np.where(f >= 0, z, np.nan)

    def gradient_at(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        f = self.face_at(x, y).reshape(x.shape)
        g = self.grad[np.maximum(f, 0)]
        return np.where(f >= 0, g[..., 0], np.nan), np.where(f >= 0, g[..., 1], np.nan)

    # ---------------------------------------------------------------- continuity
    @property
    def breaks(self) -> NDArray[np.float64]:
        """(k, 2, 2) x-y segments, m, where the ground is not continuous (:mod:`ompl_slip.ground`,
        "Continuity"): the projections of the vertical faces, and the *step edges*: edges of
        faces that no face continues on the other side (same edge in 3-D, vertices welded within
        ``TOL.ground_weld``) and that another face's projection meets (a lower or a higher
        ground beyond: a step, a cliff, the edge of an overhang). Free edges that nothing else
        meets are the ground's own border (a hole, the mesh's edge), not breaks."""
        if self._breaks is None:
            self._breaks = self._find_breaks()
        return self._breaks

    def _find_breaks(self) -> NDArray[np.float64]:
        tol = TOL.ground_weld
        segs = []
        w = self._wall[:, :, :2]
        for a in range(3):             # a vertical face's projection: its (non-degenerate) edges
            p, q = w[:, a], w[:, (a + 1) % 3]
            ok = np.hypot(*(q - p).T) > tol
            segs.append(np.stack([p[ok], q[ok]], axis=1))
        m = len(self.tri)
        if m:
            ids = _weld(self.tri.reshape(-1, 3), tol).reshape(m, 3)
            f = np.repeat(np.arange(m), 3)
            a = np.tile(np.arange(3), m)
            b, c = (a + 1) % 3, (a + 2) % 3
            va, vb = ids[f, a], ids[f, b]
            P, Q, C = self.tri[f, a, :2], self.tri[f, b, :2], self.tri[f, c, :2]
            # the side of the opposite vertex, seen along the edge from its lower to its higher id
            flip = np.where(va > vb, -1.0, 1.0)
            d = Q - P
            side = np.sign(flip * (d[:, 0] * (C[:, 1] - P[:, 1]) - d[:, 1] * (C[:, 0] - P[:, 0])))
            key = np.minimum(va, vb) * (int(ids.max()) + 1) + np.maximum(va, vb)
            _, inv = np.unique(key, return_inverse=True)
            inv = inv.reshape(-1)
            pos = np.zeros(inv.max() + 1, dtype=bool)
            neg = np.zeros(inv.max() + 1, dtype=bool)
            pos[inv[side > 0]] = True
            neg[inv[side < 0]] = True
            free = ~np.where(side > 0, neg[inv], np.where(side < 0, pos[inv], False))
            k = np.flatnonzero(free)
            step = self._met_by_others(f[k], P[k], Q[k], va[k], vb[k], ids)
            segs.append(np.stack([P[k[step]], Q[k[step]]], axis=1))
        return np.ascontiguousarray(np.concatenate(segs, axis=0)) if segs else np.zeros((0, 2, 2))

    def _met_by_others(self, owner, P, Q, va, vb, ids) -> NDArray[np.bool_]:
        """For free edges P -> Q of faces ``owner``: does another face's closed projection meet
        the edge anywhere but at an end vertex it shares (welded ids ``va``, ``vb``)?"""
        tol = TOL.ground_weld
        out = np.zeros(len(P), dtype=bool)
        if len(P) == 0:
            return out
        if self._index is None:
            self._build_index()
        e, g = _pairs(self._index, np.minimum(P, Q) - tol, np.maximum(P, Q) + tol)
        pair = np.unique(e * len(self.tri) + g)
        e, g = pair // len(self.tri), pair % len(self.tri)
        other = g != owner[e]
        e, g = e[other], g[other]
        T = self.tri[g, :, :2]
        A = P[e]
        D = Q[e] - A
        area2 = ((T[:, 1, 0] - T[:, 0, 0]) * (T[:, 2, 1] - T[:, 0, 1])
                 - (T[:, 1, 1] - T[:, 0, 1]) * (T[:, 2, 0] - T[:, 0, 0]))
        o = np.where(area2 >= 0.0, 1.0, -1.0)
        t0, t1 = np.zeros(len(e)), np.ones(len(e))
        empty = np.zeros(len(e), dtype=bool)
        for i in range(3):             # clip the edge's parameter to the triangle (inside: f >= 0)
            p, q = T[:, i], T[:, (i + 1) % 3]
            ex = q - p
            f0 = o * (ex[:, 0] * (A[:, 1] - p[:, 1]) - ex[:, 1] * (A[:, 0] - p[:, 0])) + tol * np.hypot(ex[:, 0], ex[:, 1])
            f1 = o * (ex[:, 0] * D[:, 1] - ex[:, 1] * D[:, 0])
            with np.errstate(divide="ignore", invalid="ignore"):
                tc = -f0 / f1
            t0 = np.where(f1 > 0.0, np.maximum(t0, tc), t0)
            t1 = np.where(f1 < 0.0, np.minimum(t1, tc), t1)
            empty |= (f1 == 0.0) & (f0 < 0.0)
        meet = ~empty & (t0 <= t1)
        gi = ids[g]
        rows = np.arange(len(e))

        def only_at(v, d):
            """The face has the edge's end vertex v and the edge leaves it (direction d)
            outside the face's corner there: they meet only at v."""
            has = gi == v[:, None]
            k = np.argmax(has, axis=1)
            u = T[rows, (k + 1) % 3] - T[rows, k]
            w = T[rows, (k + 2) % 3] - T[rows, k]
            cu = o * (u[:, 0] * d[:, 1] - u[:, 1] * d[:, 0]) / np.hypot(u[:, 0], u[:, 1])
            cw = o * (d[:, 0] * w[:, 1] - d[:, 1] * w[:, 0]) / np.hypot(w[:, 0], w[:, 1])
            return has.any(axis=1) & ((cu < -tol) | (cw < -tol))

        benign = only_at(va[e], D) | only_at(vb[e], -D)
        out[e[meet & ~benign]] = True
        return out

    def continuous(self, x0, y0, x1, y1, pad=0.0, length=None, max_grade=None) -> NDArray[np.bool_]:
        """Whether the ground is continuous along segments (:meth:`Ground.continuous`): no
        :attr:`breaks` within ``pad`` (m, scalar or per segment; + ``TOL.ground_weld``) of the
        segment, and with
        ``max_grade`` a height change of at most ``max_grade * length + TOL.ground_weld``
        between the ends."""
        x0, y0, x1, y1 = (np.asarray(v, dtype=float).reshape(-1) for v in np.broadcast_arrays(x0, y0, x1, y1))
        ok = np.ones(x0.size, dtype=bool)
        br = self.breaks
        if len(br) and x0.size:
            if self._break_index is None:
                self._break_index = _buckets(br.min(axis=1), br.max(axis=1))
            P = np.stack([x0, y0], axis=1)
            Q = np.stack([x1, y1], axis=1)
            r = np.broadcast_to(np.asarray(pad, dtype=float), x0.shape) + TOL.ground_weld
            for k0 in range(0, x0.size, _CHUNK >> 4):
                sl = slice(k0, k0 + (_CHUNK >> 4))
                rr = r[sl, None]
                q, b = _pairs(self._break_index, np.minimum(P[sl], Q[sl]) - rr, np.maximum(P[sl], Q[sl]) + rr)
                near = _segment_distance(P[sl][q], Q[sl][q], br[b, 0], br[b, 1]) <= r[sl][q]
                ok[k0 + q[near]] = False
        if max_grade is not None:
            if x0.size > 1 and np.array_equal(x0[1:], x1[:-1]) and np.array_equal(y0[1:], y1[:-1]):
                z = self.height_at(np.append(x0[:1], x1), np.append(y0[:1], y1))    # a chain of samples
                z0, z1 = z[:-1], z[1:]
            else:
                z0, z1 = self.height_at(x0, y0), self.height_at(x1, y1)
            run = np.hypot(x1 - x0, y1 - y0) if length is None else np.asarray(length, dtype=float).reshape(-1)
            ok &= ~(np.abs(z1 - z0) > float(max_grade) * run + TOL.ground_weld)
        return ok

    # ---------------------------------------------------------------- cell sets
    def _fold_cells(self, fold, origin, shape, h, pad, own):
        ny, nx = shape
        x0, y0 = origin
        self._kill_broken(fold, origin, shape, h, pad)
        tri = self.tri
        if own:   # a cell is ground only if its four corners are on the mesh (module docstring)
            from ompl_slip.terrain.rasterize import rasterize_triangles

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
        # edge normals (pointing out of the triangle whatever its winding)
        a2 = tri[:, :, :2]
        area2 = ((a2[:, 1, 0] - a2[:, 0, 0]) * (a2[:, 2, 1] - a2[:, 0, 1])
                 - (a2[:, 1, 1] - a2[:, 0, 1]) * (a2[:, 2, 0] - a2[:, 0, 0]))
        orient = np.where(area2 >= 0.0, 1.0, -1.0)
        seen = np.zeros(ny * nx, dtype=np.int64)     # faces folded into each cell so far: its part
        for f, i, j in _cell_pairs(i_lo, i_hi, j_lo, j_hi, outside):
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

    def _kill_broken(self, fold, origin, shape, h: float, pad: float) -> None:
        """Cells whose closed square (dilated by ``pad``, within the raster) meets a break are
        not ground ("Continuity": a wall on a cell edge kills both cells)."""
        br = self.breaks
        if not len(br):
            return
        ny, nx = shape
        x0, y0 = origin
        e = 1e-9 * h
        u = (br[:, :, 0] - x0) / h
        v = (br[:, :, 1] - y0) / h
        p = pad / h + 1e-6
        j_lo = np.clip(np.floor(u.min(axis=1) - p), 0, nx - 1).astype(np.int64)
        j_hi = np.clip(np.floor(u.max(axis=1) + p), 0, nx - 1).astype(np.int64)
        i_lo = np.clip(np.floor(v.min(axis=1) - p), 0, ny - 1).astype(np.int64)
        i_hi = np.clip(np.floor(v.max(axis=1) + p), 0, ny - 1).astype(np.int64)
        outside = (u.max(axis=1) + p < 0) | (u.min(axis=1) - p > nx) | (v.max(axis=1) + p < 0) | (v.min(axis=1) - p > ny)
        for f, i, j in _cell_pairs(i_lo, i_hi, j_lo, j_hi, outside):
            # the closed cell, grown by e, but never past the raster's own border (shrunk by e
            # there: what lies on or beyond it is not driven over)
            xl = np.maximum(x0 + j * h - pad - e, x0 + e)
            xh = np.minimum(x0 + (j + 1) * h + pad + e, x0 + nx * h - e)
            yl = np.maximum(y0 + i * h - pad - e, y0 + e)
            yh = np.minimum(y0 + (i + 1) * h + pad + e, y0 + ny * h - e)
            a, b = br[f, 0], br[f, 1]
            sep = ((np.maximum(a[:, 0], b[:, 0]) < xl) | (np.minimum(a[:, 0], b[:, 0]) > xh)
                   | (np.maximum(a[:, 1], b[:, 1]) < yl) | (np.minimum(a[:, 1], b[:, 1]) > yh))
            nxe, nye = b[:, 1] - a[:, 1], a[:, 0] - b[:, 0]        # the segment's line normal
            sx = (nxe * (xl - a[:, 0]), nxe * (xh - a[:, 0]))
            sy = (nye * (yl - a[:, 1]), nye * (yh - a[:, 1]))
            dmin = np.minimum(*sx) + np.minimum(*sy)
            dmax = np.maximum(*sx) + np.maximum(*sy)
            sep |= (dmin > 0.0) | (dmax < 0.0)                    # the whole cell on one side
            fold.dead[(i * nx + j)[~sep]] = True


def _cell_pairs(i_lo, i_hi, j_lo, j_hi, outside):
    """``(item, i, j)`` arrays of every pair of an item (a face, a break) and a cell of its box
    ``[i_lo, i_hi] x [j_lo, j_hi]`` (items ``outside`` have none), in chunks of ``_CHUNK`` pairs."""
    width = j_hi - j_lo + 1
    counts = np.where(outside, 0, width * (i_hi - i_lo + 1))
    ends = np.cumsum(counts)
    total = int(ends[-1]) if len(ends) else 0
    for k0 in range(0, total, _CHUNK):
        k = np.arange(k0, min(k0 + _CHUNK, total), dtype=np.int64)
        f = np.searchsorted(ends, k, side="right")
        local = k - (ends[f] - counts[f])
        yield f, i_lo[f] + local // width[f], j_lo[f] + local % width[f]


def _weld(points: NDArray[np.float64], tol: float) -> NDArray[np.int64]:
    """One id per point, equal for points within ``tol`` (m) of each other (chained)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    order = np.lexsort(points.T[::-1])             # equal points first (faster than unique(axis=0))
    ordered = points[order]
    new = np.ones(len(points), dtype=bool)
    new[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    inv = np.empty(len(points), dtype=np.int64)
    inv[order] = np.cumsum(new) - 1
    uniq = ordered[new]
    pairs = cKDTree(uniq).query_pairs(tol, output_type="ndarray")
    if len(pairs) == 0:
        return inv
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(uniq), len(uniq)))
    _, label = connected_components(graph, directed=False)
    return label[inv].astype(np.int64)


def _buckets(lo: NDArray[np.float64], hi: NDArray[np.float64]):
    """A uniform grid of buckets over boxes ``[lo, hi]`` ((k, 2) each, m): (origin, bucket size,
    nbx, nby, items sorted by bucket, start of each bucket in them)."""
    ext = np.median(np.max(hi - lo, axis=1)) if len(lo) else 1.0
    b = float(max(ext, 1e-9)) * 2.0
    org = lo.min(axis=0) if len(lo) else np.zeros(2)
    if len(lo):                       # at most ~4 M buckets, whatever the boxes' sizes
        b = max(b, float(np.max(hi.max(axis=0) - org)) / 2048.0)
    jlo = np.floor((lo[:, 0] - org[0]) / b).astype(np.int64)
    jhi = np.floor((hi[:, 0] - org[0]) / b).astype(np.int64)
    ilo = np.floor((lo[:, 1] - org[1]) / b).astype(np.int64)
    ihi = np.floor((hi[:, 1] - org[1]) / b).astype(np.int64)
    nbx = int(jhi.max()) + 1 if len(lo) else 1
    nby = int(ihi.max()) + 1 if len(lo) else 1
    wj, wi = jhi - jlo + 1, ihi - ilo + 1
    counts = wj * wi
    f = np.repeat(np.arange(len(lo)), counts)
    local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    bi = ilo[f] + local // wj[f]
    bj = jlo[f] + local % wj[f]
    key = bi * nbx + bj
    order = np.argsort(key, kind="stable")
    start = np.searchsorted(key[order], np.arange(nbx * nby + 1))
    return org, b, nbx, nby, f[order], start


def _pairs(index, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(query, item) pairs whose buckets meet the query boxes ``[lo, hi]`` (a superset of the
    boxes that meet; an item may come more than once)."""
    org, b, nbx, nby, items, start = index
    with np.errstate(invalid="ignore"):
        jlo = np.clip(np.floor((np.nan_to_num(lo[:, 0], nan=np.inf) - org[0]) / b), 0, nbx).astype(np.int64)
        jhi = np.clip(np.floor((np.nan_to_num(hi[:, 0], nan=-np.inf) - org[0]) / b), -1, nbx - 1).astype(np.int64)
        ilo = np.clip(np.floor((np.nan_to_num(lo[:, 1], nan=np.inf) - org[1]) / b), 0, nby).astype(np.int64)
        ihi = np.clip(np.floor((np.nan_to_num(hi[:, 1], nan=-np.inf) - org[1]) / b), -1, nby - 1).astype(np.int64)
    wj, wi = np.maximum(jhi - jlo + 1, 0), np.maximum(ihi - ilo + 1, 0)
    counts = wj * wi
    q = np.repeat(np.arange(len(lo)), counts)
    local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    key = (ilo[q] + local // np.maximum(wj[q], 1)) * nbx + jlo[q] + local % np.maximum(wj[q], 1)
    n = start[key + 1] - start[key]
    pq = np.repeat(q, n)
    pos = np.repeat(start[key], n) + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))
    return pq, items[pos]


def _segment_distance(p, q, a, b) -> NDArray[np.float64]:
    """Distance (m) between segments p-q and a-b ((k, 2) arrays each)."""
    def cross(o, u, v):
        return (u[:, 0] - o[:, 0]) * (v[:, 1] - o[:, 1]) - (u[:, 1] - o[:, 1]) * (v[:, 0] - o[:, 0])

    def to_segment(x, s, t):
        d = t - s
        dd = (d * d).sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.clip(((x - s) * d).sum(axis=1) / dd, 0.0, 1.0)
        w = np.where(dd > 0.0, w, 0.0)
        return np.hypot(*(s + w[:, None] * d - x).T)

    d1, d2 = cross(a, b, p), cross(a, b, q)
    d3, d4 = cross(p, q, a), cross(p, q, b)
    crossing = (d1 * d2 < 0.0) & (d3 * d4 < 0.0)
    dist = np.minimum(np.minimum(to_segment(p, a, b), to_segment(q, a, b)),
                      np.minimum(to_segment(a, p, q), to_segment(b, p, q)))
    return np.where(crossing, 0.0, dist)
