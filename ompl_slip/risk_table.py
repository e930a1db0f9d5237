"""Precomputed per-cell slip-risk tables: O(1) risk checks that hold over a whole motion step.

The OMPL validity checker runs hundreds of thousands of times per plan, so everything that
depends only on the terrain, the slip model and the rover's mass is computed here once, with
numpy, and stored per raster cell. A check costs one list lookup and a few dozen float
operations, independent of the mesh size. Nothing here imports OMPL.

The model, per cell
-------------------
With ``delta`` the travel heading minus the cell's uphill azimuth, Table 1's convention
(gamma = +gamma_m and psi = |delta| when |delta| <= pi/2, else gamma = -gamma_m and
psi = pi - |delta|) and the odd symmetry of tan turn Eqs. 3-4 into

    s    = A cos(delta) tanh(a3 omega) + a5,        A = a1 tan(a2 gamma_m) exp(-a4 k_m)
    beta = B w(delta)   tanh(b3 omega) + b5,        B = b1 tan(b2 gamma_m) exp(-b4 k_m)

with ``w(delta) = sign(cos delta) |sin delta|``. The kernels of :func:`scalar_kernels` evaluate
Eqs. 3-4 and 11-13 exactly from ``(A, B)`` and the heading.

Between two checked states
--------------------------
Algorithm 1 of the paper checks the new state only. Between two checked states the rover
keeps moving: it crosses raster cells, its heading sweeps through the turn, and at the first
instant of a new control it still stands at the old pose with the new speed. The glue therefore
bounds the risk over the whole step (``Kernels.bound``) from

- the exact risk at the step's end and at its start, both with the step's control;
- ``dev_s``, ``dev_b``: how far any cell within ``radius`` cells (the farthest one step can
  reach) can differ from the end cell at the same heading. The s-term is ``P . u`` with
  ``P = A (cos az, sin az)`` and ``u`` the unit heading, so it differs by at most
  ``|P' - P|``; likewise ``|B| |sin delta| = |Q x u|`` differs by at most ``|Q' - Q|``, plus
  ``2 |b5|`` where two cells put the same heading on opposite sides of the cross-slope
  direction (w changes sign there);
- the curvature of the heading sweep: between its ends the heading factor can exceed both
  ends by at most ``1 - cos(h)`` of the term, h half the swept angle;
- the one kink maximum of |beta|: straight up or down the slope beta = b5 exactly, which
  exceeds the neighbouring values when b5 and the slip term have opposite signs (descending
  with Table 2), so rho(R_beta) is never bounded below ``|b5| / beta_th`` + its CVaR term.

On a uniform slope the deviations are zero and a straight step is checked exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from ompl_slip.tolerances import TOL

# Entry of one cell: (A, B, cos_az, sin_az, dev_p, dev_q, sin_spread, flat_b)
#   A, B        : the cell's own slip-term amplitudes (module docstring)
#   az          : the cell's uphill azimuth (0 where flat)
#   dev_p       : max |P' - P| over the neighbourhood, P = A (cos az, sin az)
#   dev_q       : max |Q' - Q| over the neighbourhood, Q = |B| (cos az, sin az)
#   sin_spread  : sin of the largest azimuth difference between sloped neighbours and this cell
#                 (1 if this cell is flat and a neighbour is not); 0 on a uniform slope.
#                 Near-flat cells (slope <= TOL.flat_slope) are left out: their azimuth is noise
#   flat_b      : max |B| over the near-flat cells of the neighbourhood (their |beta| <=
#                 |b5| + flat_b tanh(b3 omega) whatever the heading)
# A cell whose neighbourhood leaves the terrain or the model's domain has entry None.
Entry = tuple[float, float, float, float, float, float, float, float]


@dataclass(frozen=True, eq=False)
class RiskTable:
    """Per-cell risk data for one terrain, slip model, rover mass and risk model.

    Build with :func:`build_risk_table`. ``entries`` is a flat Python list (row-major, row =
    y index) so that a lookup costs one list index; identical entries share one tuple.

    Attributes
    ----------
    x0, y0 : float, m
        Lower-left corner of cell (0, 0).
    inv_cell : float, 1/m
        Inverse cell size.
    nx, ny : int
        Raster shape (columns along x, rows along y).
    entries : list of Entry or None
    radius : int
        Neighbourhood radius in cells the deviations cover.
    a3, a5, b3, b5 : float
        Speed sensitivities and offsets of Eqs. 3-4.
    inv_s_up, inv_s_low, inv_beta : float
        Inverses of the thresholds of Eqs. 11-12.
    inv_s_max : float
        The larger of ``inv_s_up`` and ``inv_s_low``.
    bias_s, bias_beta : float
        CVaR terms ``sigma * phi(Phi^-1(alpha)) / (1 - alpha)`` of Eq. 13.
    """

    x0: float
    y0: float
    inv_cell: float
    nx: int
    ny: int
    entries: list
    radius: int
    a3: float
    a5: float
    b3: float
    b5: float
    inv_s_up: float
    inv_s_low: float
    inv_beta: float
    bias_s: float
    bias_beta: float
    inv_s_max: float

    def index(self, x: float, y: float) -> int:
        """Flat index of the cell containing (x, y), or -1 off the raster."""
        j = math.floor((x - self.x0) * self.inv_cell)
        i = math.floor((y - self.y0) * self.inv_cell)
        if 0 <= i < self.ny and 0 <= j < self.nx:
            return i * self.nx + j
        return -1

    def entry(self, x: float, y: float):
        """The entry of the cell containing (x, y); None off the raster or off-domain."""
        k = self.index(x, y)
        return None if k < 0 else self.entries[k]

    def speed_factors(self, omega: float) -> tuple[float, float]:
        """``(tanh(a3 omega), tanh(b3 omega))`` for a wheel angular speed omega (rad/s)."""
        return math.tanh(self.a3 * omega), math.tanh(self.b3 * omega)

    def point_risk(self, x: float, y: float, yaw: float, omega: float) -> tuple[float, float]:
        """Exact (rho(R_s), rho(R_beta)) at one pose; ``(inf, inf)`` where not traversable.

        Parameters
        ----------
        x, y : float, m
        yaw : float, rad
            Direction of travel.
        omega : float, rad/s
            Wheel angular speed.
        """
        e = self.entry(x, y)
        if e is None:
            return math.inf, math.inf
        ts, tb = self.speed_factors(omega)
        return self.kernels.risk(e, math.cos(yaw), math.sin(yaw), ts, tb)[:2]

    @property
    def kernels(self) -> "Kernels":
        """The scalar kernels (:func:`scalar_kernels`) bound to this table, built once."""
        k = self.__dict__.get("_kernels")
        if k is None:
            k = scalar_kernels(self)
            object.__setattr__(self, "_kernels", k)
        return k


class Kernels(NamedTuple):
    """Scalar kernels bound to one table's constants (see :func:`scalar_kernels`)."""

    slip: Callable[..., tuple[float, float, float]]
    risk: Callable[..., tuple[float, float, float]]
    bound: Callable[..., tuple[float, float]]


def scalar_kernels(t: RiskTable) -> Kernels:
    """The per-state math, as closures over the table's constants (no attribute lookups).

    ``slip(e, c, s, ts, tb) -> (s, beta, cos_delta)``
        Exact slip ratio and slip angle (Eqs. 3-4) in the cell of entry ``e`` for the travel
        heading with cosine/sine ``(c, s)``; ``ts, tb = tanh(a3 omega), tanh(b3 omega)``.
    ``risk(e, c, s, ts, tb) -> (rho_s, rho_beta, cos_delta)``
        Exact CVaR risks (Eqs. 11-13) for the same inputs.
    ``bound(e, cd, rs_end, rb_end, rs_start, rb_start, ts, tb, curv, half_sweep) -> (bs, bb)``
        Upper bounds of both risks over every point of one step (module docstring), from the
        end cell's entry ``e``, ``cd = cos(delta)`` at the end, the exact risks at the step's
        end and start poses with the step's control, ``curv = 1 - cos(half_sweep)`` and half
        the heading swept (a heading within the step lies within ``2 * half_sweep`` of the end
        heading).
    """
    a5, b5 = t.a5, t.b5
    inv_up, inv_low, inv_b, inv_s = t.inv_s_up, t.inv_s_low, t.inv_beta, t.inv_s_max
    bias_s, bias_b = t.bias_s, t.bias_beta
    sign_jump = 2.0 * abs(b5) * inv_b
    beta_floor = abs(b5) * inv_b + bias_b

    def slip(e, c, s, ts, tb):
        ca = e[2]
        sa = e[3]
        cd = c * ca + s * sa
        sd = s * ca - c * sa
        if sd < 0.0:
            sd = -sd
        return e[0] * cd * ts + a5, (e[1] * sd if cd >= 0.0 else -e[1] * sd) * tb + b5, cd

    def risk(e, c, s, ts, tb):
        sv, bv, cd = slip(e, c, s, ts, tb)
        rs = sv * inv_up if sv >= 0.0 else -sv * inv_low
        rb = bv * inv_b if bv >= 0.0 else -bv * inv_b
        return rs + bias_s, rb + bias_b, cd

    def bound(e, cd, rs_end, rb_end, rs_start, rb_start, ts, tb, curv, half_sweep):
        ds = ts * e[4] * inv_s
        db = tb * e[5] * inv_b
        if (cd if cd >= 0.0 else -cd) <= e[6] + 2.0 * half_sweep:
            db += sign_jump
        A = e[0]
        B = e[1]
        rs_start += ds
        rb_start += db
        bs = (rs_end if rs_end > rs_start else rs_start) + ds + ts * (A if A >= 0.0 else -A) * curv * inv_s
        bb = (rb_end if rb_end > rb_start else rb_start) + db + tb * (B if B >= 0.0 else -B) * curv * inv_b
        # where the heading passes straight up or down the slope, beta = b5 exactly: with b5 and
        # the slip term of opposite signs that is a kink maximum of |beta| between the ends;
        # near-flat neighbours reach |b5| + flat_b tanh(b3 omega) at any heading
        floor = beta_floor + tb * e[7] * inv_b
        return bs, (bb if bb > floor else floor)

    return Kernels(slip, risk, bound)


def neighbourhood_radius(step_length: float, cell_size: float) -> int:
    """Cells a step of ``step_length`` metres can reach from its end cell (Chebyshev)."""
    return max(0, math.ceil(step_length / cell_size - TOL.terrain_grid_snap))


def _windows(a: np.ndarray, radius: int, fill) -> np.ndarray:
    """(ny, nx, k) array of each cell's neighbourhood values, ``fill`` beyond the raster."""
    if radius == 0:
        return a[..., None]
    padded = np.pad(a, radius, mode="constant", constant_values=fill)
    k = 2 * radius + 1
    win = np.lib.stride_tricks.sliding_window_view(padded, (k, k))
    return win.reshape(a.shape[0], a.shape[1], k * k)


def slip_amplitudes(slope_magnitude, a, b, k_m: float):
    """Amplitudes ``A``, ``B`` of the module docstring for slope magnitudes (rad)."""
    g = np.asarray(slope_magnitude, dtype=float)
    A = a[0] * np.tan(a[1] * g) * math.exp(-a[3] * k_m)
    B = b[0] * np.tan(b[1] * g) * math.exp(-b[3] * k_m)
    return A, B


def build_risk_table(slope_magnitude: np.ndarray, uphill_azimuth: np.ndarray, ground: np.ndarray,
                     origin: tuple[float, float], cell_size: float, *, a, b, k_m: float,
                     max_slope: float, s_th_up: float, s_th_low: float, beta_th: float,
                     bias_s: float, bias_beta: float, radius: int) -> RiskTable:
    """Build the per-cell risk table (pure numpy; see the module docstring).

    Parameters
    ----------
    slope_magnitude : (ny, nx) array, rad
        gamma_m per cell (NaN where there is no ground).
    uphill_azimuth : (ny, nx) array, rad
    ground : (ny, nx) bool array
        Cells with ground under them.
    origin : (float, float), m
        Lower-left corner of cell (0, 0).
    cell_size : float, m
    a, b : sequence of 5 floats
        Hyperparameters of Eqs. 3-4.
    k_m : float
        Mass ratio m / m0.
    max_slope : float, rad
        The slip model's domain; steeper cells are not traversable.
    s_th_up, s_th_low, beta_th : float
        Thresholds of Eqs. 11-12 (magnitudes).
    bias_s, bias_beta : float
        CVaR terms of Eq. 13.
    radius : int
        Neighbourhood radius in cells (:func:`neighbourhood_radius`).

    Returns
    -------
    RiskTable
    """
    gm = np.asarray(slope_magnitude, dtype=float)
    ok = np.asarray(ground, dtype=bool) & np.isfinite(gm) & (gm <= max_slope)
    g = np.where(ok, gm, 0.0)
    A, B = slip_amplitudes(g, a, b, k_m)
    # every cell keeps its true azimuth, so the exact risks match the model everywhere
    az = np.where(ok & (g > 0.0), np.asarray(uphill_azimuth, dtype=float), 0.0)
    cz, sz = np.cos(az), np.sin(az)
    P = np.stack([A * cz, A * sz], axis=-1)
    Q = np.stack([np.abs(B) * cz, np.abs(B) * sz], axis=-1)

    ok_w = _windows(ok, radius, False).all(axis=2)

    def max_dev(V):
        wx = _windows(V[..., 0], radius, 0.0)
        wy = _windows(V[..., 1], radius, 0.0)
        return np.hypot(wx - V[..., 0:1], wy - V[..., 1:2]).max(axis=2)

    dev_p, dev_q = max_dev(P), max_dev(Q)
    # azimuth spread between this cell and its sloped neighbours; near-flat cells (whose
    # azimuth is noise) are left out and bounded through flat_b instead
    sloped = ok & (g > TOL.flat_slope)
    sl_w = _windows(sloped, radius, False)
    cz_w, sz_w = _windows(cz, radius, 1.0), _windows(sz, radius, 0.0)
    cos_diff = cz_w * cz[..., None] + sz_w * sz[..., None]
    worst_cos = np.where(sl_w, cos_diff, 1.0).min(axis=2)
    spread = np.arccos(np.clip(worst_cos, -1.0, 1.0))
    spread = np.where(sloped | ~sl_w.any(axis=2), spread, 0.5 * math.pi)
    sin_spread = np.where(spread >= 0.5 * math.pi, 1.0, np.sin(spread))
    flat_b = np.where(_windows(ok & ~sloped, radius, False), np.abs(_windows(B, radius, 0.0)), 0.0).max(axis=2)

    ny, nx = gm.shape
    cols = np.stack([A, B, cz, sz, dev_p, dev_q, sin_spread, flat_b], axis=-1).reshape(ny * nx, 8)
    shared: dict[tuple, tuple] = {}
    entries: list = [None] * (ny * nx)
    for k in np.flatnonzero(ok_w.reshape(-1)):
        row = tuple(float(v) for v in cols[k])
        entries[k] = shared.setdefault(row, row)
    return RiskTable(
        x0=float(origin[0]), y0=float(origin[1]), inv_cell=1.0 / cell_size, nx=int(nx), ny=int(ny),
        entries=entries, radius=int(radius), a3=float(a[2]), a5=float(a[4]), b3=float(b[2]),
        b5=float(b[4]), inv_s_up=1.0 / s_th_up, inv_s_low=1.0 / s_th_low, inv_beta=1.0 / beta_th,
        bias_s=float(bias_s), bias_beta=float(bias_beta), inv_s_max=1.0 / min(s_th_up, s_th_low),
    )
