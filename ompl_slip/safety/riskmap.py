"""Risk maps: what the slip and risk models allow at every place on a terrain, before planning.

For each raster cell, with the slip model (Eqs. 3-4) and the CVaR risk model (Eqs. 11-13) of
Nishishita & Ishigami (2025) evaluated over the whole raster at once:

- ``top_safe_speed``: the largest forward speed in [0, max_speed] at which some direction of
  travel keeps ρ(R_s) < 1 and ρ(R_β) < 1;
- ``best_heading``: a direction of travel achieving it;
- at one chosen speed, the directions of travel that are safe: their fraction of [0, 2π) and the
  bands themselves.

Pure numpy; nothing here imports OMPL or matplotlib.

The map is made of the speed limits of :mod:`ompl_slip.safety.speed_limits` (how a cell's set
of ground planes is judged, the bisection and its tolerance, the exact best heading and bands: its
docstring). This module is the :class:`RiskMap` type (its arrays, bands at a point, summary and
file) and :func:`risk_map`, which evaluates the limits over a terrain's raster.

The parts of a cell's set
-------------------------
A cell's set given in parts (:attr:`Terrain.ground_sets`: every ground gradient of the cell in
one part's polar box) is judged part by part, as the checker judges it: a heading is safe when it
is safe on every part. ``safe_headings`` is exact over the parts. The top safe speed is the best,
over a few candidate headings (the union box's one-plane best heading and its mirror, each part's
own and its mirror), of the slowest part's window value there (:func:`_parts_top`): safe on every
ground of the cell, so never above the exact worst case, and never below the union box's value
(each part's box lies in the union's, whose heading is a candidate). ``best_heading`` is that
candidate (``best_heading_from_uphill``: its signed angle from the union's centre azimuth) and
``best_heading_risk`` the largest of the parts' worst-case risks there. The safe bands
(``safe_psi``, ``safe_heading_fraction``, :meth:`RiskMap.bands_at`) are the union box's: a subset
of the parts' safe headings, since bands about one fall line cannot hold the intersection of
parts that point apart.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from functools import cached_property
from operator import attrgetter
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_slip.terrain import raster
from ompl_slip.errors import ParameterError
from ompl_slip.outputs import atomic_write
from ompl_slip.models.risk import RiskModel
from ompl_slip.safety.risk_table import slip_amplitudes
from ompl_slip.safety.speed_limits import (
    RiskLimits, _erode_bands, _window_top, heading_omega_limits, minimax_heading, point_risks,
    risk_limits, safe_psi_intervals, set_risks, top_safe_omega)
from ompl_slip.motion.rover import Rover
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.tolerances import TOL
from ompl_slip.safety.uncertainty import uncertain_inputs
from ompl_slip.validation import check_finite, check_int_at_least

__all__ = [
    "RiskLimits",
    "RiskMap",
    "minimax_heading",
    "point_risks",
    "risk_limits",
    "risk_map",
    "heading_omega_limits",
    "safe_psi_intervals",
    "set_risks",
    "top_safe_omega",
]

log = logging.getLogger(__name__)

_TWO_PI = raster.TWO_PI
# Cells per block when evaluating the heading grid, to bound the temporaries' memory.
_GRID_BLOCK = 1 << 21

# The risk map
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RiskMap:
    """Safe speeds and headings per raster cell (see the module docstring). Build with
    :func:`risk_map`. Arrays are (ny, nx) like the terrain's rasters (row i goes with y).

    Attributes
    ----------
    terrain : Terrain
    rover : Rover
        Its ``mass`` and ``max_speed`` were used.
    slip_model : SlipModel
    risk : RiskModel
        Its ``alpha`` was used.
    speed : float, m/s
        The speed of ``safe_heading_fraction``, ``safe_psi`` and ``safe_headings``.
    headings : (n_headings,) array, rad
        Absolute yaws (direction of travel, counter-clockwise from +x) 2πk/n of ``safe_headings``.
    top_safe_speed : (ny, nx) array, m/s
        Largest forward speed in [0, max_speed] at which some heading is safe (ρ(R_s) < 1 and
        ρ(R_β) < 1), as a supremum: every lower speed is safe at that heading too. At most
        ``TOL.risk_map_speed`` below the exact value, never above. 0 where the slope is outside the
        model's domain (untraversable) or standstill is unsafe; NaN where there is no ground.
    best_heading : (ny, nx) array, rad
        Direction of travel (absolute yaw in [-π, π)) achieving the top safe speed: the one
        minimising max(ρ(R_s), ρ(R_β)) there, counter-clockwise of uphill (its mirror image
        about the fall line is as good; on a set in parts the candidate that won, module
        docstring). NaN where there is no ground, where untraversable, and
        on flat cells (slope <= ``TOL.flat_slope``), where every heading is the same.
    best_heading_from_uphill : (ny, nx) array, rad
        The same as δ in [0, π] counter-clockwise from the uphill direction (0 = straight up,
        π/2 = along the contour, π = straight down); on a set in parts the signed angle in
        [-π, π) from its union's centre azimuth. NaN like ``best_heading``.
    best_heading_risk : (ny, nx) array, 1
        max(ρ(R_s), ρ(R_β)) at the best heading and the top safe speed: below 1 where the rover is
        safe at max_speed, (just below) 1 where the top speed is limited by risk. NaN like
        ``best_heading`` (but defined on flat cells).
    safe_heading_fraction : (ny, nx) array, 1
        Fraction of the directions of travel in [0, 2π) that are safe at ``speed`` (exact, from
        ``safe_psi``). 0 where untraversable, NaN where there is no ground.
    safe_psi : (ny, nx, 2, 2) array, rad
        Safe headings relative to the fall line at ``speed`` (:func:`safe_psi_intervals`):
        ``[..., 0, :]`` climbing (uphill ± ψ), ``[..., 1, :]`` descending (downhill ± ψ), each
        (lo, hi) or NaN where none. Use :meth:`bands_at` for absolute yaws at one point.
    traversable : (ny, nx) bool array
        Ground, slope inside the model's domain and a safe state exists (top_safe_speed > 0).
    in_domain : (ny, nx) bool array
        Ground with a slope inside the slip model's domain.
    """

    terrain: Terrain
    rover: Rover
    slip_model: SlipModel
    risk: RiskModel
    speed: float
    headings: NDArray[np.float64]
    top_safe_speed: NDArray[np.float64]
    best_heading: NDArray[np.float64]
    best_heading_from_uphill: NDArray[np.float64]
    best_heading_risk: NDArray[np.float64]
    safe_heading_fraction: NDArray[np.float64]
    safe_psi: NDArray[np.float64]
    traversable: NDArray[np.bool_]
    in_domain: NDArray[np.bool_]

    alpha = property(attrgetter("risk.alpha"), doc="CVaR risk level α used.")
    mass = property(attrgetter("rover.mass"), doc="Total mass used, kg.")
    max_speed = property(attrgetter("rover.max_speed"),
                         doc="The rover's top speed, m/s: the upper end of ``top_safe_speed``.")

    @property
    def n_headings(self) -> int:
        """Number of headings of ``safe_headings``."""
        return int(self.headings.size)

    @cached_property
    def safe_headings(self) -> NDArray[np.bool_]:
        """(ny, nx, n_headings) bool: is travel at ``headings[k]`` and ``speed`` safe? False where
        there is no ground or the slope is outside the model's domain. Computed on first access
        as the checker judges a pose: Eqs. 3-4, 11-13 at the worst of each part of the cell's
        ground set (:attr:`Terrain.ground_sets`, :func:`set_risks`): safe on every part."""
        t = self.terrain
        ok = self.in_domain.reshape(-1)
        omega = self.speed / self.rover.wheel_radius
        k_m = self.rover.mass / self.slip_model.reference_mass
        limits = risk_limits(self.slip_model, self.risk)
        out = ok[:, None] & np.ones((1, self.headings.size), dtype=bool)
        step = max(1, _GRID_BLOCK // max(1, self.headings.size))
        for part in _distinct_parts(t):
            sets = np.where(self.in_domain[..., None], part, 0.0).reshape(-1, 4)
            A0, B0 = slip_amplitudes(sets[:, 0], self.slip_model.a, self.slip_model.b, k_m)
            A1, B1 = slip_amplitudes(sets[:, 1], self.slip_model.a, self.slip_model.b, k_m)
            mid, half = 0.5 * (sets[:, 2] + sets[:, 3]), 0.5 * (sets[:, 3] - sets[:, 2])
            for i in range(0, ok.size, step):
                sl = slice(i, i + step)
                rs, rb = set_risks(A0[sl, None], A1[sl, None], B0[sl, None], B1[sl, None],
                                   self.headings[None, :] - mid[sl, None], half[sl, None], omega, limits)
                out[sl] &= (rs < 1.0) & (rb < 1.0)
        return out.reshape(self.terrain.shape + (self.headings.size,))

    def bands_at(self, x: float, y: float) -> list[tuple[float, float]]:
        """The safe bands of direction of travel at ``speed`` in the cell under (x, y).

        Parameters
        ----------
        x, y : float, m

        Returns
        -------
        list of (start, end), rad
            Each band runs counter-clockwise from ``start`` to ``end`` (both absolute yaws wrapped
            to [-π, π), so ``end < start`` for a band across ±π); adjacent bands are merged.
            ``[(-π, π)]`` when every heading is safe; ``[]`` when none is.

        Raises
        ------
        ParameterError
            (x, y) has no ground under it.
        """
        xf, yf = check_finite("x", x, "m"), check_finite("y", y, "m")
        i, j = self.terrain.cell_index(xf, yf)
        if i < 0 or not self.terrain.mask[i, j]:
            raise ParameterError(f"x, y: no ground at ({xf:g}, {yf:g}) on {self.terrain.source}")
        (c_lo, c_hi), (d_lo, d_hi) = self.safe_psi[i, j]
        pieces: list[tuple[float, float]] = []                      # δ from uphill, in [-π, π]
        if c_lo == c_lo:
            pieces += [(c_lo, c_hi), (-c_hi, -c_lo)]
        if d_lo == d_lo:
            pieces += [(math.pi - d_hi, math.pi - d_lo), (d_lo - math.pi, d_hi - math.pi)]
        return _merge_bands(pieces, float(self.terrain.uphill_azimuth[i, j]))

    def summary(self) -> dict[str, float]:
        """Statistics over the cells with ground, for reports.

        Returns
        -------
        dict
            ``ground_cells``; fractions of the ground ``traversable``, ``off_domain`` (of
            which ``unbounded``: cells beside nodata or an edge of the ground, whose slope set
            the ground does not bound, and ``steep``: the rest, steeper than the slip model's
            domain) and ``safe_at_speed`` (some heading safe at ``speed``); ``top_speed_median``, ``_min`` and
            ``_max`` [m/s] over the traversable cells (NaN if none); ``mean_safe_heading_fraction``;
            ``alpha``, ``mass`` [kg], ``speed`` and ``max_speed`` [m/s].
        """
        ground = self.terrain.mask
        n = int(ground.sum())
        top = self.top_safe_speed[self.traversable]
        frac = self.safe_heading_fraction[ground]
        unbounded = ~np.isfinite(self.terrain.slope_sets[..., 1])

        def stat(fn):
            return float(fn(top)) if top.size else math.nan

        return {
            "ground_cells": n,
            "traversable": float(self.traversable.sum() / n),
            "off_domain": float((ground & ~self.in_domain).sum() / n),
            "unbounded": float((ground & ~self.in_domain & unbounded).sum() / n),
            "steep": float((ground & ~self.in_domain & ~unbounded).sum() / n),
            "top_speed_median": stat(np.median),
            "top_speed_min": stat(np.min),
            "top_speed_max": stat(np.max),
            "safe_at_speed": float((frac > 0.0).sum() / n),
            "mean_safe_heading_fraction": float(frac.mean()),
            "alpha": self.alpha,
            "mass": self.mass,
            "speed": self.speed,
            "max_speed": self.max_speed,
        }

    def save(self, path: "str | os.PathLike[str]") -> None:
        """Write the arrays and parameters to a compressed ``.npz`` file.

        Keys: ``top_safe_speed``, ``best_heading``, ``best_heading_from_uphill``,
        ``best_heading_risk``, ``safe_heading_fraction``, ``safe_psi``, ``traversable``,
        ``in_domain``, ``mask``, ``headings``, ``safe_headings`` (see the attributes), and the
        scalars ``alpha``, ``mass`` [kg], ``speed``, ``max_speed`` [m/s], ``origin`` [m],
        ``cell_size`` [m].

        Raises
        ------
        OmplSlipError
            The file cannot be written (names it).
        """
        arrays = {name: getattr(self, name) for name in (
            "top_safe_speed", "best_heading", "best_heading_from_uphill", "best_heading_risk",
            "safe_heading_fraction", "safe_psi", "traversable", "in_domain", "headings",
            "safe_headings")}
        arrays.update(mask=self.terrain.mask, alpha=self.alpha, mass=self.mass, speed=self.speed,
                      max_speed=self.max_speed, origin=np.array(self.terrain.origin),
                      cell_size=self.terrain.cell_size)
        with atomic_write(path, "wb", what="the risk map") as fh:
            np.savez_compressed(fh, **arrays)


def _merge_bands(pieces: list[tuple[float, float]], azimuth: float) -> list[tuple[float, float]]:
    """Merge intervals of δ in [-π, π] (touching ones too) and turn them into absolute yaws."""
    pieces = sorted((lo, hi) for lo, hi in pieces if hi > lo)
    merged: list[list[float]] = []
    for lo, hi in pieces:
        if merged and lo <= merged[-1][1] + TOL.zero:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    if not merged:
        return []
    if merged[0][0] <= -math.pi + TOL.zero and merged[-1][1] >= math.pi - TOL.zero:
        if len(merged) == 1:
            return [(-math.pi, math.pi)]
        first = merged.pop(0)                           # joins the last band across ±π
        merged[-1][1] = first[1] + _TWO_PI
    wrap = raster.wrap_angle
    return [(float(wrap(lo + azimuth)), float(wrap(hi + azimuth))) for lo, hi in merged]


#: Distinct slopes a risk map evaluates at once (bounds its temporaries: ~1 kB per slope).
_BLOCK = 1 << 16


def _distinct_parts(terrain: Terrain):
    """The (ny, nx, 4) boxes of the parts of the terrain's ground sets (:attr:`Terrain.ground_sets`),
    the part columns that repeat an earlier one left out (NaN where there is no ground)."""
    parts = terrain.ground_sets
    kept: list[NDArray[np.float64]] = []
    for k in range(parts.shape[2]):
        p = parts[:, :, k, :]
        if not any(np.array_equal(p, q, equal_nan=True) for q in kept):
            kept.append(p)
    return kept


#: Slope grid (rad) of the parts' own best headings: candidates only (each is judged exactly), so
#: they are computed once per grid value.
_CANDIDATE_GRID = math.radians(0.05)


def _one_plane_best(slope, omega_max: float, limits, slip_model, k_m: float, tol: float):
    """Per plane of slope magnitude ``slope`` (rad) rounded to :data:`_CANDIDATE_GRID`: the
    one-plane top safe wheel speed (rad/s) and its best heading δ from uphill (rad, in [0, π]),
    computed once per grid value, in blocks."""
    slopes, inverse = np.unique(np.round(np.asarray(slope) / _CANDIDATE_GRID), return_inverse=True)
    a, b = slip_amplitudes(slopes * _CANDIDATE_GRID, slip_model.a, slip_model.b, k_m)
    top, offset = np.empty(slopes.size), np.empty(slopes.size)
    for k in range(0, slopes.size, _BLOCK):
        sl = slice(k, k + _BLOCK)
        top[sl] = top_safe_omega(a[sl], b[sl], omega_max, limits, tol)
        offset[sl] = minimax_heading(a[sl], b[sl], top[sl], limits)[0]
    return top[inverse], offset[inverse]


def _parts_top(parts, centre, offset, search, omega_max: float, limits, slip_model, k_m: float, tol: float):
    """The top safe wheel speed of cells over the parts of their ground sets, the heading and
    the risk there (module docstring, "The parts of a cell's set"): every part's polar box is judged
    on its own (:func:`_window_top`) at each of a few candidate headings (absolute yaws): the
    union box's best heading ``centre`` ± ``offset`` and each part's own (its centre ± its
    one-plane best δ), and the candidate whose slowest part is fastest wins.

    Parameters
    ----------
    parts : (n, P, 4) array, rad
        The cells' parts (gamma_lo, gamma_hi, az_lo, az_hi), all with ground.
    centre, offset : (n,) arrays, rad
        The union box's centre azimuth and its one-plane best heading δ from it.
    search : (n,) bool array
        Cells judged at every candidate; the others at the union's heading only (a cell at full
        speed there: its speed and heading stay, its risk is the parts').

    Returns
    -------
    omega : (n,) array, rad/s
        Safe on every part at ``heading`` (so on every ground of the cell): never above the
        exact top speed of the cell's ground, and at least the union box's window value (each
        part's box lies in the union's, and the union's heading is a candidate); ``omega_max``
        where not ``search`` (there the union's window is at full speed, so every part's is).
    heading, risk : (n,) arrays
        The candidate's absolute yaw (rad) and the largest of the parts' worst-case risks there.
    """
    n, P, _ = parts.shape
    lo, hi = parts[..., 0].reshape(-1), parts[..., 1].reshape(-1)
    A, B = slip_amplitudes(hi, slip_model.a, slip_model.b, k_m)
    A_lo, B_lo = slip_amplitudes(lo, slip_model.a, slip_model.b, k_m)
    mid = (0.5 * (parts[..., 2] + parts[..., 3]))
    half = (0.5 * (parts[..., 3] - parts[..., 2])).reshape(-1)
    own = np.zeros((n, P))                         # each part's one-plane best δ (searched cells only)
    if search.any():
        own[search] = _one_plane_best(hi.reshape(n, P)[search].reshape(-1), omega_max, limits, slip_model, k_m,
                                      tol)[1].reshape(-1, P)
    cands = np.concatenate([(centre + offset)[:, None], (centre - offset)[:, None], mid + own, mid - own], axis=1)

    def per_part(rows, heading, top, with_risk):
        """(len(rows), P) worst-case speeds (and risks) of the parts of cells ``rows`` at absolute
        ``heading`` (one per row)."""
        m = len(rows)
        flat = (rows[:, None] * P + np.arange(P)).reshape(-1)
        d = np.abs(raster.wrap_angle(heading[:, None] - mid[rows])).reshape(-1)
        w, r = _window_top(A[flat], B[flat], A_lo[flat], B_lo[flat], d, half[flat], top, omega_max, limits,
                           with_risk)
        return w.reshape(m, P), (r.reshape(m, P) if with_risk else None)

    every, some = np.arange(n), np.flatnonzero(search)
    speeds = np.full(cands.shape, -np.inf)
    speeds[:, 0] = omega_max
    for k in range(cands.shape[1]):
        speeds[some, k] = per_part(some, cands[some, k], np.full(some.size * P, omega_max), False)[0].min(axis=1)
    pick = speeds.argmax(axis=1)                   # ties: the first, the union's own heading
    omega, heading = speeds[every, pick], cands[every, pick]
    _, risk = per_part(every, heading, np.repeat(omega, P), True)
    return omega, raster.wrap_angle(heading), risk.max(axis=1)


def checked_models(terrain, rover, slip_model, risk) -> tuple[Rover, SlipModel, RiskModel]:
    """The rover and models a risk computation uses (the paper's defaults for None), type-checked.

    Raises
    ------
    ParameterError
        An argument of the wrong type, named.
    """
    rover = Rover() if rover is None else rover
    slip_model = SlipModel() if slip_model is None else slip_model
    risk = RiskModel() if risk is None else risk
    for name, value, cls in (("terrain", terrain, Terrain), ("rover", rover, Rover),
                             ("slip_model", slip_model, SlipModel), ("risk", risk, RiskModel)):
        if not isinstance(value, cls):
            raise ParameterError(f"{name} must be a {cls.__name__}, got {type(value).__name__}")
    return rover, slip_model, risk


def risk_map(terrain: Terrain, rover: "Rover | None" = None, slip_model: "SlipModel | None" = None,
             risk: "RiskModel | None" = None, *, speed: "float | None" = None,
             n_headings: int = 72, uncertainty: Any = None) -> RiskMap:
    """Top safe speed, best heading and safe headings at ``speed`` for every cell of a terrain.

    Parameters
    ----------
    terrain : Terrain
    rover : Rover, optional
        Mass and top speed (default ``Rover()``: 50 kg, 0.3 m/s, the paper's Section 4.3).
    slip_model : SlipModel, optional
        Default: Table 2, m0 = 60 kg, domain 20°.
    risk : RiskModel, optional
        α and thresholds (default: Table 3, α = 0.7).
    speed : float, m/s, optional
        Speed of the safe-heading fraction and bands, in [0, rover.max_speed]. Default: max_speed.
    n_headings : int
        Size of the heading grid of ``safe_headings`` (>= 1).
    uncertainty : InputUncertainty, optional
        Declared input errors: the map is what is safe for every input in their box
        (:mod:`ompl_slip.safety.uncertainty`: the widened ground sets, the amplitudes at their largest).

    Returns
    -------
    RiskMap

    Raises
    ------
    ParameterError
        An argument of the wrong type, ``speed`` outside [0, max_speed], ``n_headings`` < 1.
    """
    rover, slip_model, risk = checked_models(terrain, rover, slip_model, risk)
    terrain, slip_model, risk = uncertain_inputs(terrain, rover, slip_model, risk, uncertainty)
    v_max = rover.max_speed
    if speed is None:
        speed = v_max
    speed = check_finite("speed", speed, "m/s")
    if not 0.0 <= speed <= v_max:
        raise ParameterError(f"speed must lie in [0, {v_max:g}] m/s (the rover's max_speed), "
                             f"got {speed!r}")
    n_headings = check_int_at_least("n_headings", n_headings, 1)
    slip_model.check_mass(rover.mass, "rover mass")

    r = rover.wheel_radius
    omega_max = v_max / r
    limits = risk_limits(slip_model, risk)
    if not limits.standstill_safe:
        log.warning("standstill is unsafe with these models (rho at s = a5, beta = b5 >= 1): "
                    "nothing is traversable")
    ground = terrain.mask
    sets = terrain.slope_sets
    gm = np.where(np.isfinite(sets[..., 1]), sets[..., 1], np.inf)   # the set's steepest slope
    in_domain = ground & (np.where(ground, gm, np.inf) <= slip_model.max_slope)
    slopes, inverse = np.unique(gm[in_domain], return_inverse=True)
    k_m = rover.mass / slip_model.reference_mass
    A, B = slip_amplitudes(slopes, slip_model.a, slip_model.b, k_m)

    # Per distinct slope, in blocks so that the bisections' temporaries stay bounded on
    # kilometre-scale terrains (where nearly every cell has its own slope).
    omega_top, offset, best_risk, psi = (np.empty(len(slopes)), np.empty(len(slopes)),
                                         np.empty(len(slopes)), np.empty((len(slopes), 2, 2)))
    for k in range(0, len(slopes), _BLOCK):
        sl = slice(k, k + _BLOCK)
        omega_top[sl] = top_safe_omega(A[sl], B[sl], omega_max, limits, TOL.risk_map_speed / r)
        offset[sl], best_risk[sl] = minimax_heading(A[sl], B[sl], omega_top[sl], limits)
        psi[sl] = safe_psi_intervals(A[sl], B[sl], speed / r, limits)
    flat = slopes <= TOL.flat_slope
    # per cell; then the cells whose azimuth is known only within hw > 0 (module docstring)
    omega_top, offset, best_risk, psi = (v[inverse] for v in (omega_top, offset, best_risk, psi))
    flat = flat[inverse]
    half = (0.5 * (sets[..., 3] - sets[..., 2]))[in_domain]
    wide = (half > 0.0) | (sets[..., 0][in_domain] < gm[in_domain])
    if wide.any():
        Aw, Bw = slip_amplitudes(gm[in_domain][wide], slip_model.a, slip_model.b, k_m)
        Al, Bl = slip_amplitudes(sets[..., 0][in_domain][wide], slip_model.a, slip_model.b, k_m)
        omega_top[wide], best_risk[wide] = _window_top(Aw, Bw, Al, Bl, offset[wide], half[wide],
                                                       omega_top[wide], omega_max, limits)
        psi[wide] = _erode_bands(psi[wide], half[wide])
    # cells whose set has parts other than the whole: judged part by part (module docstring)
    centre = (0.5 * (sets[..., 2] + sets[..., 3]))[in_domain]
    heading_abs = centre + offset
    parts = terrain.ground_sets[in_domain]                       # (n, P, 4)
    # (a cell at full speed on its union box is at full speed on its parts: judged at its heading)
    split = np.any(parts != sets[in_domain][:, None, :], axis=(1, 2))
    if split.any():
        w, hd, rk = _parts_top(parts[split], centre[split], offset[split], omega_top[split] < omega_max,
                               omega_max, limits, slip_model, k_m, TOL.risk_map_speed / r)
        faster = w >= omega_top[split]
        idx = np.flatnonzero(split)[faster]
        omega_top[idx], heading_abs[idx], best_risk[idx] = w[faster], hd[faster], rk[faster]
        offset[idx] = raster.wrap_angle(hd[faster] - centre[idx])
    fraction = np.nansum(psi[..., 1] - psi[..., 0], axis=1) / math.pi
    moving = omega_top > 0.0

    def scatter(values, fill, off_domain):
        out = np.full(terrain.shape + np.shape(values)[1:], fill, dtype=float)
        out[ground] = off_domain
        out[in_domain] = values
        return out

    nan = math.nan
    offset = np.where(moving & ~flat, offset, nan)
    top = scatter(omega_top * r, nan, 0.0)
    from_uphill = scatter(offset, nan, nan)
    heading = scatter(np.where(np.isnan(offset), nan, raster.wrap_angle(heading_abs)), nan, nan)
    result = RiskMap(
        terrain=terrain, rover=rover, slip_model=slip_model, risk=risk, speed=speed,
        headings=_TWO_PI * np.arange(n_headings) / n_headings,
        top_safe_speed=top,
        best_heading=heading,
        best_heading_from_uphill=from_uphill,
        best_heading_risk=scatter(np.where(moving, best_risk, nan), nan, nan),
        safe_heading_fraction=scatter(fraction, nan, 0.0),
        safe_psi=scatter(psi, nan, nan),
        traversable=in_domain & (top > 0.0),
        in_domain=in_domain,
    )
    for name in ("top_safe_speed", "best_heading", "best_heading_from_uphill", "best_heading_risk",
                 "safe_heading_fraction", "safe_psi", "traversable", "in_domain", "headings"):
        getattr(result, name).flags.writeable = False
    return result
