"""Precomputed per-cell slip-risk tables: what the step check reads about the terrain.

The OMPL validity checker runs hundreds of thousands of times per plan, so everything that
depends only on the terrain, the slip model and the rover's mass is computed here once, with
numpy, and stored per raster cell in one float64 array (row-major, row = y index) of
:data:`STRIDE` values (:data:`CELL_FIELDS`):

- the nominal plane's amplitudes ``A``, ``B`` and uphill azimuth ``cos``, ``sin`` (what the
  slip-aware propagation drives with);
- the cell's ground set (:attr:`ompl_slip.Terrain.ground_sets`, :mod:`ompl_slip.ground`), one
  row per *part* of it (:attr:`RiskTable.slots` rows per cell, row ``cell * slots + part``; the
  nominal fields repeated on each): the part's amplitudes' range ``A_lo..A_hi``, ``B_lo..B_hi``
  over its slopes, the ``cos``, ``sin`` of the centre of its azimuth interval and of its
  half-width hw (hw = 0 on a part that holds one plane). Every ground gradient of the cell lies
  in one part's box, so the largest risk over the parts bounds the cell.

``A`` is NaN where the cell is not traversable (no ground under the definition, or a slope of
its set steeper than the slip model's domain). The build is vectorised (no Python loop over
cells); the compiled check reads the array in place. Nothing here imports OMPL.

The model, per cell
-------------------
With ``delta`` the travel heading minus the cell's uphill azimuth, Table 1's convention
(gamma = +gamma_m and psi = |delta| when |delta| <= pi/2, else gamma = -gamma_m and
psi = pi - |delta|) and the odd symmetry of tan turn Eqs. 3-4 into

    s    = A cos(delta) tanh(a3 omega) + a5,        A = a1 tan(a2 gamma_m) exp(-a4 k_m)
    beta = B w(delta)   tanh(b3 omega) + b5,        B = b1 tan(b2 gamma_m) exp(-b4 k_m)

with ``w(delta) = sign(cos delta) |sin delta|``. :mod:`ompl_slip.safety.step_check` evaluates Eqs.
3-4 and 11-13 from these per-cell values, at the worst of the cell's ground set (the amplitudes'
ranges and the azimuth interval), and bounds them over a whole step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ompl_slip.safety.step_check.kernels import CELL_FIELDS, STRIDE    # the table's layout, read there
from ompl_slip.safety.uncertainty import amplitude_range, table_inputs

__all__ = ["CELL_FIELDS", "STRIDE", "RiskTable", "build_risk_table", "slip_amplitudes", "terrain_risk_table"]


@dataclass(frozen=True, eq=False)
class RiskTable:
    """Per-cell risk data for one terrain, slip model, rover mass and risk model.

    Build with :func:`build_risk_table`.

    Attributes
    ----------
    x0, y0 : float, m
        Lower-left corner of cell (0, 0).
    inv_cell : float, 1/m
        Inverse cell size.
    nx, ny : int
        Raster shape (columns along x, rows along y).
    cells : (ny * nx * slots, STRIDE) float64 array
        :data:`CELL_FIELDS` per cell and part (row ``cell * slots + part``, cells row-major);
        ``A`` NaN (on every row of the cell) where the cell is not traversable. Read-only.
    a3, a5, b3, b5 : float
        Speed sensitivities and offsets of Eqs. 3-4.
    inv_s_up, inv_s_low, inv_beta : float
        Inverses of the thresholds of Eqs. 11-12.
    bias_s, bias_beta : float
        CVaR terms ``sigma * phi(Phi^-1(alpha)) / (1 - alpha)`` of Eq. 13.
    slots : int
        Rows per cell: the parts of its ground set (1: one polar box per cell).
    """

    x0: float
    y0: float
    inv_cell: float
    nx: int
    ny: int
    cells: np.ndarray
    a3: float
    a5: float
    b3: float
    b5: float
    inv_s_up: float
    inv_s_low: float
    inv_beta: float
    bias_s: float
    bias_beta: float
    slots: int = 1
    #: Under declared input errors: the moment bound's fields of the step check's Model
    #: (:func:`ompl_slip.safety.uncertainty.moment_tables`, its per-cell ``moments`` included); None without.
    moment_model: dict | None = None

    def index(self, x: float, y: float) -> int:
        """Flat index of the cell containing (x, y), or -1 off the raster."""
        u = (x - self.x0) * self.inv_cell
        v = (y - self.y0) * self.inv_cell
        if 0.0 <= u < self.nx and 0.0 <= v < self.ny:
            return int(v) * self.nx + int(u)
        return -1

    def traversable(self, x: float, y: float) -> bool:
        """Is the cell under (x, y) on the raster, with ground, inside the slip model's domain?"""
        k = self.index(x, y)
        return k >= 0 and not math.isnan(self.cells[k * self.slots, 0])

    @property
    def traversable_mask(self) -> np.ndarray:
        """(ny, nx) bool array of the traversable cells."""
        return np.isfinite(self.cells[::self.slots, 0]).reshape(self.ny, self.nx)

    def speed_factors(self, omega: float) -> tuple[float, float]:
        """``(tanh(a3 omega), tanh(b3 omega))`` for a wheel angular speed omega (rad/s)."""
        return math.tanh(self.a3 * omega), math.tanh(self.b3 * omega)

    def point_risk(self, x: float, y: float, yaw: float, omega: float) -> tuple[float, float]:
        """Exact (rho(R_s), rho(R_beta)) on the cell's *nominal* plane at one pose; ``(inf, inf)``
        where not traversable. (The checker bounds the cell's whole ground set instead:
        :func:`ompl_slip.safety.step_check.kernels.pose_risks`.)

        Parameters
        ----------
        x, y : float, m
        yaw : float, rad
            Direction of travel.
        omega : float, rad/s
            Wheel angular speed (>= 0).
        """
        k = self.index(x, y)
        if k < 0 or math.isnan(self.cells[k * self.slots, 0]):
            return math.inf, math.inf
        A, B, ca, sa = (float(v) for v in self.cells[k * self.slots, :4])
        ts, tb = self.speed_factors(omega)
        c, s = math.cos(yaw), math.sin(yaw)
        cd = c * ca + s * sa
        sd = abs(s * ca - c * sa)
        sv = A * cd * ts + self.a5
        bv = (B * sd if cd >= 0.0 else -B * sd) * tb + self.b5
        rs = (sv * self.inv_s_up if sv >= 0.0 else -sv * self.inv_s_low) + self.bias_s
        return rs, abs(bv) * self.inv_beta + self.bias_beta


def slip_amplitudes(slope_magnitude, a, b, k_m: float):
    """Amplitudes ``A``, ``B`` of the module docstring for slope magnitudes (rad)."""
    g = np.asarray(slope_magnitude, dtype=float)
    A = a[0] * np.tan(a[1] * g) * math.exp(-a[3] * k_m)
    B = b[0] * np.tan(b[1] * g) * math.exp(-b[3] * k_m)
    return A, B


def terrain_risk_table(terrain, rover, slip_model, risk, uncertainty=None) -> RiskTable:
    """The :class:`RiskTable` of a terrain's raster and ground sets for a rover, slip model and
    risk model, under declared input errors (:func:`ompl_slip.safety.uncertainty.table_inputs`: the
    ground sets within the domain rule and the moment bound's data) when given: what the checker reads."""

    t, m, r = terrain, slip_model, risk
    sets, moments = table_inputs(t, m, r, rover.mass, uncertainty)
    table = build_risk_table(
        t.slope_magnitude, t.uphill_azimuth, t.mask, t.origin, t.cell_size,
        a=m.a, b=m.b, k_m=rover.mass / m.reference_mass, max_slope=m.max_slope,
        s_th_up=r.s_th_up, s_th_low=r.s_th_low, beta_th=r.beta_th,
        bias_s=r.slip_ratio_bias, bias_beta=r.slip_angle_bias, slope_sets=sets,
    )
    return table if moments is None else replace(table, moment_model=moments)


def build_risk_table(slope_magnitude: np.ndarray, uphill_azimuth: np.ndarray, ground: np.ndarray,
                     origin: tuple[float, float], cell_size: float, *, a, b, k_m: float,
                     max_slope: float, s_th_up: float, s_th_low: float, beta_th: float,
                     bias_s: float, bias_beta: float, slope_sets: np.ndarray | None = None,
                     amplitude_factors=None) -> RiskTable:
    """Build the per-cell risk table (vectorised numpy; see the module docstring).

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
    slope_sets : (ny, nx, 4) or (ny, nx, P, 4) array, rad, optional
        ``gamma_lo, gamma_hi, az_lo, az_hi`` per cell (:attr:`ompl_slip.Terrain.slope_sets`), or
        per part of each cell's set (:attr:`ompl_slip.Terrain.ground_sets`: P rows per cell in the
        table); a cell with a NaN row is not traversable. Default: each cell holds its nominal
        plane only.
    amplitude_factors : ((float, float), (float, float)), optional
        Ranges ``(lo, hi)`` of A'/A and B'/B that the ground set's amplitudes are widened by
        (declared mass and speed errors, :func:`ompl_slip.safety.uncertainty.amplitude_factors`); the
        nominal ``A``, ``B`` are not scaled.

    Returns
    -------
    RiskTable
    """
    gm = np.asarray(slope_magnitude, dtype=float)
    ny, nx = gm.shape
    ok = np.asarray(ground, dtype=bool) & np.isfinite(gm) & (gm <= max_slope)
    if slope_sets is None:
        sets = np.stack([gm, gm, uphill_azimuth, uphill_azimuth], -1)[:, :, None, :]
    else:
        sets = np.asarray(slope_sets, dtype=float)
        if sets.ndim == 3:
            sets = sets[:, :, None, :]
        ok &= (np.isfinite(sets[..., 1]) & (sets[..., 1] <= max_slope)).all(-1)
    slots = sets.shape[2]
    okp = np.broadcast_to(ok[:, :, None], sets.shape[:3])        # per part row
    lo, hi, az_lo, az_hi = sets[..., 0], sets[..., 1], sets[..., 2], sets[..., 3]
    cells = np.empty((ny * nx * slots, STRIDE))
    g = np.where(ok, gm, 0.0)
    A, B = slip_amplitudes(g, a, b, k_m)
    cells[:, 0] = np.repeat(np.where(ok, A, np.nan).reshape(-1), slots)
    cells[:, 1] = np.repeat(B.reshape(-1), slots)
    # the amplitudes are monotone in the slope (tan on the domain): the range is at the ends
    A0, B0 = slip_amplitudes(np.where(okp, lo, 0.0), a, b, k_m)
    A1, B1 = slip_amplitudes(np.where(okp, hi, 0.0), a, b, k_m)
    fa, fb = amplitude_factors if amplitude_factors is not None else ((1.0, 1.0), (1.0, 1.0))
    for col, ends, factors in ((4, (A0, A1), fa), (6, (B0, B1), fb)):
        lo_amp, hi_amp = amplitude_range(*ends, factors)
        cells[:, col] = lo_amp.reshape(-1)
        cells[:, col + 1] = hi_amp.reshape(-1)
    del A, B, g, A0, A1, B0, B1
    half = np.where(okp, 0.5 * (az_hi - az_lo), 0.0).reshape(-1)
    mid = np.where(okp, 0.5 * (az_lo + az_hi), 0.0).reshape(-1)
    np.cos(mid, out=cells[:, 8])
    np.sin(mid, out=cells[:, 9])
    np.cos(half, out=cells[:, 10])
    np.sin(half, out=cells[:, 11])
    cells[half == 0.0, 10] = 1.0       # exactly: a one-plane part takes the unwidened path
    del half, mid
    # every sloped cell keeps its true azimuth, so the exact risks match the model everywhere
    az = np.where(ok & (gm > 0.0), np.asarray(uphill_azimuth, dtype=float), 0.0).reshape(-1)
    cells[:, 2] = np.repeat(np.cos(az), slots)
    cells[:, 3] = np.repeat(np.sin(az), slots)
    del az
    cells.flags.writeable = False
    return RiskTable(
        x0=float(origin[0]), y0=float(origin[1]), inv_cell=1.0 / cell_size, nx=int(nx), ny=int(ny),
        cells=cells, a3=float(a[2]), a5=float(a[4]), b3=float(b[2]), b5=float(b[4]),
        inv_s_up=1.0 / s_th_up, inv_s_low=1.0 / s_th_low, inv_beta=1.0 / beta_th,
        bias_s=float(bias_s), bias_beta=float(bias_beta), slots=int(slots),
    )
