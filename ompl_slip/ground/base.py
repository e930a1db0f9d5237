"""The ground's base class, the polar box of a set of gradients, and the raster's own planes
(:mod:`ompl_slip.ground` has the definition and the proofs)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_slip.tolerances import TOL

__all__ = ["Ground", "RasterGround", "polar_box"]

#: (pair) work items handled at once when enumerating faces or patches against cells.
_CHUNK = 1 << 20
#: Quadrature of the footprint's weighted mean gradient: rings x spokes of a polar rule (12 x 32:
#: within 0.0024 of the exact value on a DEM-like field, below the narrowed sets' widening; 6 x 16
#: was 0.006: docs/ground.md, "Footprints that smooth").
_FOOT_RINGS = 12
_FOOT_SPOKES = 32


class _Fold:
    """Running polar-box statistics per cell and part: min/max |g| and min/max angle from a
    reference (the cell's), in ``parts`` columns (a gradient goes into the part it is added to)."""

    def __init__(self, n: int, ref: NDArray[np.float64], parts: int = 1) -> None:
        self.ref_c, self.ref_s = np.cos(ref), np.sin(ref)
        self.parts = int(parts)
        self.m_lo = np.full((n, self.parts), np.inf)
        self.m_hi = np.full((n, self.parts), -np.inf)
        self.o_lo = np.full((n, self.parts), np.inf)
        self.o_hi = np.full((n, self.parts), -np.inf)
        self.dead = np.zeros(n, dtype=bool)

    def add(self, cell: NDArray[np.int64], gx: NDArray[np.float64], gy: NDArray[np.float64],
            unique: bool = False, part: Any = 0) -> None:
        """Fold gradients ``(gx, gy)`` into the cells ``cell``, in ``part`` (an int or an array
        like ``cell``, clipped to the last part; ``unique``: no (cell, part) twice in this call, a
        faster path); NaN kills a cell."""
        part = np.minimum(np.asarray(part, dtype=np.int64), self.parts - 1)
        bad = ~(np.isfinite(gx) & np.isfinite(gy))
        if bad.any():
            self.dead[cell[bad]] = True
            cell, gx, gy = cell[~bad], gx[~bad], gy[~bad]
            if part.ndim:
                part = part[~bad]
        m = np.hypot(gx, gy)
        tilted = m > TOL.zero
        c, s = self.ref_c[cell], self.ref_s[cell]
        # uphill azimuth of g is angle(g); its offset from the reference, in (-pi, pi]; level: none
        off = np.arctan2(c * gy - s * gx, c * gx + s * gy)
        off_lo = np.where(tilted, off, np.inf)
        off_hi = np.where(tilted, off, -np.inf)
        at = (cell, part)
        if unique:
            self.m_lo[at] = np.minimum(self.m_lo[at], m)
            self.m_hi[at] = np.maximum(self.m_hi[at], m)
            self.o_lo[at] = np.minimum(self.o_lo[at], off_lo)
            self.o_hi[at] = np.maximum(self.o_hi[at], off_hi)
        else:
            np.minimum.at(self.m_lo, at, m)
            np.maximum.at(self.m_hi, at, m)
            np.minimum.at(self.o_lo, at, off_lo)
            np.maximum.at(self.o_hi, at, off_hi)

    def finish(self, ref: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """((n, 4) the union's polar box, (n, parts, 4) each part's): gamma_lo, gamma_hi, az_lo,
        az_hi (rad); NaN rows where no ground. A part that received nothing repeats the cell's
        first part that did (a triangulation's cell may meet only its second triangle); the parts past
        the last one any cell uses are left out (a cell of one face each: one part, no memory)."""
        used = np.flatnonzero(np.isfinite(self.m_hi).any(0))
        keep = int(used[-1]) + 1 if used.size else 1       # parts no cell uses are dropped (memory)
        stats = [a[:, :keep] for a in (self.m_lo, self.m_hi, self.o_lo, self.o_hi)]
        union = polar_box(self.m_lo.min(1), self.m_hi.max(1), self.o_lo.min(1), self.o_hi.max(1), self.dead, ref)
        empty = ~np.isfinite(stats[1])
        first = np.argmax(~empty, axis=1)[:, None]            # the cell's first part that has ground
        stats = [np.where(empty, np.take_along_axis(a, first, axis=1), a) for a in stats]
        n, k = stats[0].shape
        parts = polar_box(*(a.reshape(-1) for a in stats), np.repeat(self.dead, k), np.repeat(ref, k))
        return union, parts.reshape(n, k, 4)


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
        """One line naming the surface, for :class:`~ompl_slip.motion.trajectory.Verification`."""
        return self.kind

    def gradient_at(self, x: Any, y: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(dz/dx, dz/dy) of the ground under points (arrays), NaN where there is none."""
        raise NotImplementedError

    def continuous(self, x0: Any, y0: Any, x1: Any, y1: Any, pad: float = 0.0, length: Any = None,
                   max_grade: float | None = None) -> NDArray[np.bool_]:
        """Whether the ground is continuous along x-y segments (the module docstring's
        "Continuity"): no wall or step within ``pad`` of the segment from ``(x0, y0)`` to
        ``(x1, y1)`` (arrays, m), and with ``max_grade`` (dz per m of ``length``, m; default:
        the segment's length) no change of height a slope up to ``atan(max_grade)`` cannot
        make. This is what verification asks between consecutive samples.

        Here (a DEM's surface, the raster's planes): True everywhere; a surface through posts
        is continuous by definition. :class:`~ompl_slip.ground.MeshGround` answers from its
        faces."""
        return np.ones(np.broadcast(np.asarray(x0), np.asarray(y0), np.asarray(x1), np.asarray(y1)).size, dtype=bool)

    def lower_gradients_at(self, x: Any, y: Any) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
        """(k, dz/dx, dz/dy): the gradients of the ground *under* the top one at points ``k``
        of ``x, y`` (an overhang's floor: the rover may be on it). Here none: one surface."""
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0)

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

    #: Parts a cell's set is split into (:meth:`cell_parts`): each part's polar box is checked on
    #: its own, so a cell holding two faces is bounded by the two faces, not by one box joining
    #: the steeper slope with the other's azimuth.
    parts: int = 1

    def cell_sets(self, origin: tuple[float, float], shape: tuple[int, int], cell_size: float,
                  reference: NDArray[np.float64], radius: float = 0.0) -> NDArray[np.float64]:
        """The polar box of each cell's whole set: (ny, nx, 4) (:meth:`cell_parts`' first value)."""
        return self.cell_parts(origin, shape, cell_size, reference, radius)[0]

    def cell_parts(self, origin: tuple[float, float], shape: tuple[int, int], cell_size: float,
                   reference: NDArray[np.float64], radius: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Polar boxes of the raster's cells: the union's, (ny, nx, 4) gamma_lo, gamma_hi, az_lo,
        az_hi (rad), and its parts', (ny, nx, P, 4): every ground gradient of the cell lies in
        (the hull of the gradients of) one part, so a bound over each part's box bounds the cell.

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
        (ny, nx, 4) and (ny, nx, P, 4) arrays; NaN rows where the definition gives no ground (not
        traversable). With ``radius`` > 0 one part (the footprint's set is a hull: module docstring).
        """
        ny, nx = shape
        ref = np.nan_to_num(np.asarray(reference, dtype=float), nan=0.0).reshape(-1)
        fold = _Fold(ny * nx, ref, self.parts if radius == 0.0 else 1)
        self._fold_cells(fold, origin, shape, float(cell_size), 0.0, own=True)
        if radius > 0.0:
            own_dead = fold.dead | ~np.isfinite(fold.m_hi[:, 0])
            fold = _Fold(ny * nx, ref, 1)
            self._fold_cells(fold, origin, shape, float(cell_size), float(radius), own=False)
            fold.dead |= own_dead
        union, parts = fold.finish(ref)
        if radius > 0.0:      # the footprint's set: narrowed where its fitted plane is bounded
            union, parts = self._footprint_narrowed(union, origin, shape, float(cell_size), float(radius), ref)
        return union.reshape(ny, nx, 4), parts.reshape(ny, nx, -1, 4)

    def _footprint_narrowed(self, hull, origin, shape, h: float, radius: float, ref):
        """The footprint sets of the cells, (n, 4) and their parts (n, P, 4), from ``hull``, the
        polar boxes of the hull of the gradients within R of each: here the hull itself, one part.
        :class:`~ompl_slip.ground.DemGround` narrows them (:mod:`ompl_slip.ground.footprint`)."""
        return hull, hull[:, None, :].copy()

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
        i, j = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
        for di in range(-r, r + 1):
            for dj in range(-r, r + 1):
                si, sj = i + di, j + dj
                ok = (si >= 0) & (si < ny) & (sj >= 0) & (sj < nx)
                cell = (i * nx + j)[ok]
                gg = g[si[ok], sj[ok]]
                if not own:  # footprint: cells without ground are left out of the mean
                    fin = np.isfinite(gg).all(axis=-1)
                    cell, gg = cell[fin], gg[fin]
                fold.add(cell, gg[:, 0], gg[:, 1], unique=True)
