"""A DEM's posts and the surfaces between them (:mod:`ompl_slip.ground` has the definition)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ompl_slip.ground.base import Ground, polar_box
from ompl_slip.tolerances import TOL

__all__ = ["DEFAULT_SURFACE", "DemGround", "SURFACES", "TRIANGULATIONS", "check_surface"]

#: The surfaces a DEM's posts may be declared to stand for (``Terrain.load(..., surface=...)``):
#: "any" surface linear along the patches' edges (the default promise), the "bilinear" patch, or
#: the triangulation whose diagonals run south-west to north-east ("sw-ne": posts (i, j) and
#: (i + 1, j + 1)) or north-west to south-east ("nw-se": posts (i + 1, j) and (i, j + 1)).
SURFACES = ("any", "bilinear", "sw-ne", "nw-se")
#: The declared surfaces that are triangulations (planned on cells aligned to the patches).
TRIANGULATIONS = ("sw-ne", "nw-se")
DEFAULT_SURFACE = "any"
#: Former names of the triangulations (``gradient_at(..., "lower")``), kept working.
_ALIASES = {"lower": "sw-ne", "upper": "nw-se"}
#: Patch corners (2 a + b: gx of x-edge a, 0 lower / 1 upper; gy of y-edge b, 0 left / 1 right)
#: that are gradients of each triangulation's triangles: sw-ne's triangle below its diagonal
#: (v <= u) has the lower x-edge and the right y-edge (corner 1), the one above corner 2; nw-se's
#: below (u + v <= 1) corner 0, above corner 3.
_TRIANGLE_CORNERS = {"sw-ne": (1, 2), "nw-se": (0, 3)}


def check_surface(surface, name: str = "surface") -> str:
    """``surface`` as one of :data:`SURFACES` (the former "lower"/"upper" too); a clear error
    naming ``name`` and the valid ones otherwise."""
    from ompl_slip.errors import TerrainError

    s = _ALIASES.get(surface, surface) if isinstance(surface, str) else surface
    if s not in SURFACES:
        raise TerrainError(f"{name} must be one of {', '.join(repr(v) for v in SURFACES)}, got {surface!r}")
    return s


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
    surface : {"any", "bilinear", "sw-ne", "nw-se"}
        What the posts stand for between them (:data:`SURFACES`): the cell sets bound that
        surface, verification reads it ("any": the bilinear patch, whose gradients the sets of
        "any" hold with both triangulations').
    """

    kind = "DEM surface between posts (bilinear and both triangulations)"

    def __init__(self, heights, cell_size: float, origin, surface: str = DEFAULT_SURFACE) -> None:
        self.z = np.asarray(heights, dtype=float)
        self.h = float(cell_size)
        self.origin = (float(origin[0]), float(origin[1]))
        self.surface = check_surface(surface)

    def describe(self) -> str:
        if self.surface == "any":
            return self.kind
        what = "bilinear patches" if self.surface == "bilinear" else f"{self.surface} triangulation"
        return f"DEM surface between posts (declared: {what})"

    def __setstate__(self, state):
        state.setdefault("surface", DEFAULT_SURFACE)   # pickles of before the declared surfaces
        self.__dict__.update(state)

    def _corners(self) -> tuple[int, ...]:
        """The patch-box corners whose hull holds this surface's gradients over a whole patch."""
        return _TRIANGLE_CORNERS.get(self.surface, (0, 1, 2, 3))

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

    def gradient_at(self, x, y, surface: str | None = None):
        """Gradient of the DEM's ground at points, on ``surface``: "bilinear", "sw-ne"
        (triangles split along the diagonal from the patch's south-west post; former name
        "lower") or "nw-se" (along the other diagonal; "upper"). Default: the declared surface
        (the bilinear patch for "any")."""
        surface = self.surface if surface is None else _ALIASES.get(surface, surface)
        if surface == "any":
            surface = "bilinear"
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        pi, pj, u, v, inside = self._patch(x, y)
        if self.patches[0] == 0:
            nan = np.full(x.shape, np.nan)
            return nan, nan.copy()
        gxe, gye = self.edge_gradients(pi, pj)   # (..., 2): lower, upper x-edge; left, right y-edge
        if surface == "bilinear":
            gx = gxe[..., 0] * (1.0 - v) + gxe[..., 1] * v
            gy = gye[..., 0] * (1.0 - u) + gye[..., 1] * u
        elif surface == "sw-ne":   # diagonal (0,0)-(1,1): below it the triangle with the lower edge
            below = v <= u
            gx = np.where(below, gxe[..., 0], gxe[..., 1])
            gy = np.where(below, gye[..., 1], gye[..., 0])
        elif surface == "nw-se":   # diagonal (0,1)-(1,0)
            below = u + v <= 1.0
            gx = np.where(below, gxe[..., 0], gxe[..., 1])
            gy = np.where(below, gye[..., 0], gye[..., 1])
        else:
            raise ValueError(f"surface must be 'bilinear', 'sw-ne' or 'nw-se', got {surface!r}")
        return np.where(inside, gx, np.nan), np.where(inside, gy, np.nan)

    #: A cell's parts: the four quarters of patches it meets on the posts' raster; on a raster
    #: whose cells meet one patch each, the patch's four quarter gradient boxes ("any",
    #: "bilinear") or its two triangles (each one gradient: exact); else one part per patch met.
    parts = 4

    def cell_parts(self, origin, shape, cell_size, reference, radius=0.0):
        if radius == 0.0 and self._is_post_raster(origin, shape, cell_size) and self.patches[0] > 0:
            ref = np.nan_to_num(np.asarray(reference, dtype=float), nan=0.0)
            return self._post_cell_sets(ref)
        return super().cell_parts(origin, shape, cell_size, reference, radius)

    def _is_post_raster(self, origin, shape, cell_size) -> bool:
        return (tuple(shape) == self.z.shape and float(cell_size) == self.h
                and (float(origin[0]), float(origin[1])) == self.origin)

    def _post_cell_sets(self, ref: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`cell_sets` of the raster whose cell centres are the posts, vectorised by patch.

        Cell (i, j) meets four patches, a quarter of each: (i - 1 .. i, j - 1 .. j). Over the
        quarter next to post (i, j) the ground's gradients lie in the hull of a few points of the
        patch's gradient box (corners ``(gx of x-edge a, gy of y-edge b)``):

        - "any": the triangle of three of the box's four corners, the corner made of the two edges
          *away* from the post missing (both triangulations' triangles there have gradients at the
          other three corners; the bilinear patch's gradients over the quarter form the sub-box
          below, whose far corner, the box's centre, lies on the triangle's long side);
        - "bilinear": the sub-box between the post's two edges and the box's centre (gx is linear
          in v, gy in u, and the quarter spans half of each from the post);
        - a triangulation: the one or two triangles that meet the quarter (both where the post is
          an end of the patch's diagonal, else the one that holds the post), each one gradient.

        So each patch gives the |g| range and the azimuth interval (from its first tilted point) of
        those points, and a cell takes the union over its quarters from its own reference. Where a
        patch is clamped (the raster's outer half cell, beyond the posts) the whole patch's points
        are used (:meth:`_corners`). Sound like the general path, and tighter (tests compare the two)."""
        ny, nx = self.z.shape
        z, h = self.z, self.h
        gxe = ((z[:-1, 1:] - z[:-1, :-1]) / h, (z[1:, 1:] - z[1:, :-1]) / h)   # lower, upper x-edge
        gye = ((z[1:, :-1] - z[:-1, :-1]) / h, (z[1:, 1:] - z[:-1, 1:]) / h)   # left, right y-edge
        gx_mid, gy_mid = 0.5 * (gxe[0] + gxe[1]), 0.5 * (gye[0] + gye[1])
        corner = [(gxe[c >> 1], gye[c & 1]) for c in range(4)]

        def aggregate(points):
            """|g| range and absolute azimuth interval of the given (gx, gy) points, per patch,
            padded (row/column k + 1 is patch k, the edge patches repeated: cell i sees i and i + 1)."""
            mags = [np.hypot(gx, gy) for gx, gy in points]
            angs = [np.where(m > TOL.zero, np.arctan2(gy, gx), np.nan) for m, (gx, gy) in zip(mags, points)]
            m_lo, m_hi = mags[0], mags[0]
            for v in mags[1:]:
                m_lo, m_hi = np.minimum(m_lo, v), np.maximum(m_hi, v)   # NaN propagates
            base = angs[0]
            for a in angs[1:]:
                base = np.where(np.isnan(base), a, base)                  # the first tilted point's
            p_lo = np.full(base.shape, np.nan)
            p_hi = np.full(base.shape, np.nan)
            for a in angs:
                d = a - base                                              # in (-2 pi, 2 pi): wrap once
                d -= 2.0 * math.pi * (d > math.pi)
                d += 2.0 * math.pi * (d <= -math.pi)
                np.fmin(p_lo, d, out=p_lo)
                np.fmax(p_hi, d, out=p_hi)
            return [np.pad(a, 1, mode="edge") for a in (m_lo, m_hi, p_lo + base, p_hi + base)]

        def quarter(di, dj):
            """The points of the quarter of a patch next to its post at corner (a, b) = (1 - di, 1 - dj)."""
            a, b = 1 - di, 1 - dj
            if self.surface == "any":
                return [corner[c] for c in range(4) if c != 2 * di + dj]
            if self.surface == "bilinear":
                return [(gx, gy) for gx in (gxe[a], gx_mid) for gy in (gye[b], gy_mid)]
            # the post's patch coordinates (u, v) = (b, a): on sw-ne's diagonal when u = v, on
            # nw-se's when u != v; off it, the triangle holding the post (corner 2 a + b's side)
            on_diagonal = (a == b) == (self.surface == "sw-ne")
            tri = _TRIANGLE_CORNERS[self.surface]
            if on_diagonal:
                return [corner[c] for c in tri]
            below = b > a if self.surface == "sw-ne" else a + b == 0   # v < u, or u + v < 1
            return [corner[tri[0] if below else tri[1]]]

        full = aggregate([corner[c] for c in self._corners()])
        rows, cols = np.arange(ny)[:, None], np.arange(nx)[None, :]
        c_lo = np.full((ny, nx), np.inf)
        c_hi = np.full((ny, nx), -np.inf)
        o_lo = np.full((ny, nx), np.inf)
        o_hi = np.full((ny, nx), -np.inf)
        quarters = []               # each quarter's (m_lo, m_hi, offset lo, offset hi), a part
        for di in (0, 1):          # 0: the patch below the post (the post on its upper edge), 1: above
            for dj in (0, 1):      # 0: left of the post, 1: right
                part = aggregate(quarter(di, dj))
                window = (slice(di, di + ny), slice(dj, dj + nx))
                clamped = (rows == (0 if di == 0 else ny - 1)) | (cols == (0 if dj == 0 else nx - 1))
                m_lo, m_hi, p_lo, p_hi = (np.where(clamped, f[window], q[window]) for f, q in zip(full, part))
                np.minimum(c_lo, m_lo, out=c_lo)
                np.maximum(c_hi, m_hi, out=c_hi)
                lo = p_lo - ref                                  # the interval from the cell's reference
                lo += math.pi
                np.mod(lo, 2.0 * math.pi, out=lo)
                lo -= math.pi
                hi = lo + (p_hi - p_lo)
                np.fmin(o_lo, lo, out=o_lo)                      # fmin: a level patch has no direction
                np.fmax(o_hi, hi, out=o_hi)
                quarters.append((m_lo, m_hi, np.where(np.isnan(lo), np.inf, lo), np.where(np.isnan(hi), -np.inf, hi)))
        dead = ~np.isfinite(c_hi)
        union = polar_box(c_lo.ravel(), c_hi.ravel(), o_lo.ravel(), o_hi.ravel(), dead.ravel(),
                          ref.ravel()).reshape(ny, nx, 4)
        stats = [np.stack([q[k] for q in quarters], -1).reshape(-1) for k in range(4)]
        parts = polar_box(*stats, np.repeat(dead.ravel(), 4), np.repeat(ref.ravel(), 4)).reshape(ny, nx, 4, 4)
        return union, parts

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
        # the parts (class attribute): a cell meeting one patch splits it (its quarters' gradient
        # boxes, or a triangulation's two gradients), else one part per patch met (the last one
        # takes the rest: a part's box holds all it is given, so clipping is sound)
        alone = span_i * span_j == 1 and fold.parts >= 4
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
                    c, gxe, gye, P, Q = c[fin], gxe[fin], gye[fin], P[fin], Q[fin]
                # the part of the patch the (padded) cell covers, in its coordinates (u, v) in [0, 1]:
                # beyond the posts the ground is the nearest hull point's, so clamping is exact
                jc, ic = c % nx, c // nx
                u0 = np.clip(cx0 + jc * h / hd - Q, 0.0, 1.0)
                u1 = np.clip(cx0 + jc * h / hd + w - Q, 0.0, 1.0)
                v0 = np.clip(cy0 + ic * h / hd - P, 0.0, 1.0)
                v1 = np.clip(cy0 + ic * h / hd + w - P, 0.0, 1.0)
                if self.surface in TRIANGULATIONS:
                    # the triangles the cell meets (closed: one touching its edge counts): sw-ne's
                    # below its diagonal (v <= u) iff v0 <= u1, above iff v1 >= u0; nw-se's below
                    # (u + v <= 1) iff u0 + v0 <= 1, above iff u1 + v1 >= 1
                    meets = ((v0 <= u1, v1 >= u0) if self.surface == "sw-ne" else (u0 + v0 <= 1.0, u1 + v1 >= 1.0))
                    for n, (k, m) in enumerate(zip(self._corners(), meets)):
                        part = n if alone else di * span_j + dj   # alone: each triangle's gradient, one part
                        fold.add(c[m], gxe[m, k >> 1], gye[m, k & 1], unique=True, part=part)
                elif alone:
                    # four quarters of the gradients over the covered part: "any" the patch's box
                    # (its definition), "bilinear" exactly the sub-box of the covered part (gx is
                    # linear in v, gy in u), each quarter the box of its corner and the centre's
                    if self.surface == "any":
                        u0, u1, v0, v1 = 0.0, 1.0, 0.0, 1.0
                    vs = (v0, 0.5 * (v0 + v1), v1)
                    us = (u0, 0.5 * (u0 + u1), u1)
                    gx_at = [gxe[:, 0] * (1.0 - v) + gxe[:, 1] * v for v in vs]
                    gy_at = [gye[:, 0] * (1.0 - u) + gye[:, 1] * u for u in us]
                    for q in range(4):
                        a, b = 2 * (q >> 1), 2 * (q & 1)      # the quarter's corner: an end of each range
                        for gx in (gx_at[a], gx_at[1]):
                            for gy in (gy_at[b], gy_at[1]):
                                fold.add(c, gx, gy, unique=True, part=q)
                else:
                    for k in self._corners():   # the whole patch's points (any, bilinear: its box)
                        fold.add(c, gxe[:, k >> 1], gye[:, k & 1], unique=True, part=di * span_j + dj)

    def _footprint_narrowed(self, hull, origin, shape, h, radius, ref):
        """The footprint sets: the hull's boxes intersected with the fitted plane's value at
        sub-cell corners and its curvature (:func:`ompl_slip.ground.footprint.narrow_cell_sets`)."""
        from ompl_slip.ground.footprint import narrow_cell_sets

        return narrow_cell_sets(self, hull, origin, shape, h, radius, ref)

