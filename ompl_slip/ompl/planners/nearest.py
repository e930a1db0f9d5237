"""Nearest neighbours of the Python planners: :class:`SE2Index`, exact queries in OMPL's SE2 metric.

OMPL's SE2 distance is ``pos_weight * |p - q| + rot_weight * d_SO2(yaw_p, yaw_q)`` with
``d_SO2 = min(|a - b|, 2 pi - |a - b|)`` for yaws in [-pi, pi) (``SE2StateSpace::distance``;
weights 1.0 and 0.5 by default). With a heading weight of 0 (``ompl_slip.plan``'s default,
position-only nearest neighbours as in the paper's Algorithm 1) the scans skip the yaw terms and
compare squared position distances.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy.spatial import cKDTree

from ompl_slip.errors import ParameterError

__all__ = ["SE2Index"]

TWO_PI = 2.0 * math.pi


def yaw_gaps(t: np.ndarray, yaw: float) -> np.ndarray:
    """SO2 distances of yaws ``t`` to ``yaw`` (all in [-pi, pi)): ``min(|a - b|, 2 pi - |a - b|)``, rad."""
    dth = np.abs(t - yaw)
    np.minimum(dth, TWO_PI - dth, out=dth)
    return dth


def squared_gaps(x: np.ndarray, y: np.ndarray, qx: float, qy: float) -> np.ndarray:
    """Squared position distances of the points ``(x, y)`` to ``(qx, qy)`` (a new array), m^2."""
    dx = x - qx
    dy = y - qy
    dx *= dx
    dy *= dy
    dx += dy
    return dx


class SE2Index:
    """Growable set of SE2 points with exact nearest / radius queries in OMPL's SE2 metric.

    Points are appended (never moved); :meth:`compact` drops points. Queries are exact: a
    position-only prefilter (a ``scipy.spatial.cKDTree`` over (x, y), rebuilt as the set grows,
    plus a brute-force numpy scan of the points added since the last rebuild) returns every point
    whose *position* distance could give an SE2 distance within the bound (SE2 distance >=
    ``pos_weight`` * position distance); the SE2 distance is then computed on those candidates.
    Below ``brute_force_below`` points everything is a numpy scan.

    Parameters
    ----------
    pos_weight, rot_weight : float
        Weights of the position (m) and yaw (rad) parts, as in OMPL's SE2StateSpace (1.0, 0.5).
    extent : float, m
        Diagonal of the position bounds (upper bound of any position distance).
    """

    @classmethod
    def over(cls, space) -> "SE2Index":
        """An empty index with the weights and position extent of ``space`` (an
        :class:`~ompl_slip.ompl.planners.python_planner.SE2Access`)."""
        return cls(space.pos_weight, space.rot_weight,
                   extent=math.hypot(space.high[0] - space.low[0], space.high[1] - space.low[1]))

    def __init__(self, pos_weight: float = 1.0, rot_weight: float = 0.5, *, extent: float = math.inf,
                 cap: int = 1024, brute_force_below: int = 8192) -> None:
        if not pos_weight > 0.0:
            raise ParameterError(f"pos_weight: expected > 0, got {pos_weight!r}")
        self.wp = float(pos_weight)
        self.wr = float(rot_weight)
        self.extent = float(extent)
        self.x = np.empty(cap)
        self.y = np.empty(cap)
        self.t = np.empty(cap)
        self.n = 0
        self._kd: cKDTree | None = None
        self._built = 0
        self._brute_below = int(brute_force_below)
        self._bx = np.empty(cap)   # scratch of the position-only scans
        self._by = np.empty(cap)

    def __len__(self) -> int:
        return self.n

    def add(self, x: float, y: float, yaw: float) -> int:
        """Append a point; returns its index."""
        i = self.n
        if i == len(self.x):
            cap = 2 * i
            for name in ("x", "y", "t"):
                a = np.empty(cap)
                a[:i] = getattr(self, name)[:i]
                setattr(self, name, a)
        self.x[i] = x
        self.y[i] = y
        self.t[i] = yaw
        self.n = i + 1
        if self.n >= self._brute_below and self.n - self._built > 1024:
            self._rebuild()
        return i

    def _rebuild(self) -> None:
        n = self.n
        self._kd = cKDTree(np.column_stack([self.x[:n], self.y[:n]]))
        self._built = n

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the points ``keep`` (increasing indices), renumbered 0..len(keep)-1."""
        m = len(keep)
        for name in ("x", "y", "t"):
            a = getattr(self, name)
            a[:m] = a[keep]
        self.n = m
        self._kd = None
        self._built = 0
        if m >= self._brute_below:
            self._rebuild()

    def distances(self, idx: np.ndarray, q: Sequence[float]) -> np.ndarray:
        """Exact SE2 distances from points ``idx`` to ``q``."""
        d = self.wp * np.sqrt(squared_gaps(self.x[idx], self.y[idx], q[0], q[1]))
        if self.wr != 0.0:
            d += self.wr * yaw_gaps(self.t[idx], q[2])
        return d

    def _squared_positions(self, q: Sequence[float]) -> np.ndarray:
        """Squared position distances of all points to ``q``, in a scratch buffer (valid until the
        next call): the scan of a position-only metric, without temporaries or square roots."""
        n = self.n
        if len(self._bx) < n:
            self._bx = np.empty(len(self.x))
            self._by = np.empty(len(self.x))
        bx, by = self._bx[:n], self._by[:n]
        np.subtract(self.x[:n], q[0], out=bx)
        np.multiply(bx, bx, out=bx)
        np.subtract(self.y[:n], q[1], out=by)
        np.multiply(by, by, out=by)
        bx += by
        return bx

    def _all_distances(self, q: Sequence[float]) -> np.ndarray:
        n = self.n
        dx = squared_gaps(self.x[:n], self.y[:n], q[0], q[1])
        np.sqrt(dx, out=dx)
        if self.wp != 1.0:
            dx *= self.wp
        if self.wr != 0.0:   # a position-only metric (heading weight 0) skips the yaw terms
            dth = yaw_gaps(self.t[:n], q[2])
            dth *= self.wr
            dx += dth
        return dx

    def _within_position(self, q: Sequence[float], radius: float) -> np.ndarray:
        """Indices of every point with position distance <= ``radius`` (KD-tree part + tail scan)."""
        b = self._built
        n = self.n
        qx, qy = q[0], q[1]
        if self._kd is not None:
            head = np.asarray(self._kd.query_ball_point((qx, qy), radius), dtype=np.intp)
        else:
            head = np.empty(0, dtype=np.intp)
            b = 0
        if b < n:
            tail = np.flatnonzero(squared_gaps(self.x[b:n], self.y[b:n], qx, qy) <= radius * radius)
            if tail.size:
                tail += b
                return np.concatenate([head, tail]) if head.size else tail
        return head

    def within(self, q: Sequence[float], radius: float) -> tuple[np.ndarray, np.ndarray]:
        """(indices, distances) of every point with SE2 distance <= ``radius`` from ``q``."""
        if self._kd is None:   # one pass: position prefilter over all points, SE2 on the candidates
            n = self.n
            dx = squared_gaps(self.x[:n], self.y[:n], q[0], q[1])
            rp = radius / self.wp
            idx = np.flatnonzero(dx <= rp * rp)
            d = self.wp * np.sqrt(dx[idx]) + self.wr * yaw_gaps(self.t[idx], q[2])
        else:
            idx = self._within_position(q, radius / self.wp)
            d = self.distances(idx, q)
        ok = d <= radius
        return idx[ok], d[ok]

    def best_within_else_nearest(self, q: Sequence[float], radius: float, key: np.ndarray,
                                 mask: np.ndarray) -> int:
        """Index of the point of lowest ``key`` among ``mask`` within ``radius`` of ``q``; if there
        is none, of the nearest point among ``mask``; -1 when ``mask`` selects nothing.

        SST's best-first selection in one query: below the KD-tree size one numpy pass over the
        distances serves both the radius test and the nearest-point fallback.
        """
        n = self.n
        if n == 0:
            return -1
        if self._kd is not None:
            idx, _ = self.within(q, radius)
            if idx.size:
                idx = idx[mask[idx]]
                if idx.size:
                    return int(idx[np.argmin(key[idx])])
            return self.nearest(q, mask)[0]
        if self.wr == 0.0:   # position only: squared distances, and no radius scan when nothing is inside
            d = self._squared_positions(q)
            rp = radius / self.wp
            radius = rp * rp
        else:
            d = self._all_distances(q)
        d[~mask[:n]] = math.inf
        i = int(d.argmin())
        if d[i] > radius:
            return i if d[i] < math.inf else -1
        near = np.flatnonzero(d <= radius)
        if near.size == 1:
            return int(near[0])
        return int(near[key[near].argmin()])

    def nearest(self, q: Sequence[float], mask: np.ndarray | None = None) -> tuple[int, float]:
        """(index, distance) of the nearest point (among ``mask``, a bool array over the points);
        (-1, inf) when there is none."""
        n = self.n
        if n == 0:
            return -1, math.inf
        if n < self._brute_below or self._kd is None:
            if self.wr == 0.0:
                d = self._squared_positions(q)
                if mask is not None:
                    d[~mask[:n]] = math.inf
                i = int(d.argmin())
                return (i, self.wp * math.sqrt(d[i])) if d[i] < math.inf else (-1, math.inf)
            d = self._all_distances(q)
            if mask is not None:
                d[~mask[:n]] = math.inf
            i = int(d.argmin())
            return (i, float(d[i])) if d[i] < math.inf else (-1, math.inf)
        extent = self.extent if math.isfinite(self.extent) else 1e3
        radius = 4.0 * extent / math.sqrt(n)
        for _ in range(8):
            idx = self._within_position(q, radius)
            if mask is not None and idx.size:
                idx = idx[mask[idx]]
            if idx.size:
                d = self.distances(idx, q)
                k = int(np.argmin(d))
                best = float(d[k])
                bound = best / self.wp
                if bound <= radius:
                    return int(idx[k]), best
                # every point that could be closer lies within this position radius
                idx = self._within_position(q, bound)
                if mask is not None:
                    idx = idx[mask[idx]]
                d = self.distances(idx, q)
                k = int(np.argmin(d))
                return int(idx[k]), float(d[k])
            radius *= 4.0
        d = self._all_distances(q)
        if mask is not None:
            d[~mask[:n]] = math.inf
        i = int(np.argmin(d))
        return (i, float(d[i])) if d[i] < math.inf else (-1, math.inf)
