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
        about the fall line is as good). NaN where there is no ground, where untraversable, and
        on flat cells (slope <= ``TOL.flat_slope``), where every heading is the same.
    best_heading_from_uphill : (ny, nx) array, rad
        The same as δ in [0, π] counter-clockwise from the uphill direction (0 = straight up,
        π/2 = along the contour, π = straight down). NaN like ``best_heading``.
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
        as the checker judges a pose: Eqs. 3-4, 11-13 at the worst of the cell's ground set
        (:func:`set_risks`)."""
        t = self.terrain
        sets = np.where(self.in_domain[..., None], t.slope_sets, 0.0).reshape(-1, 4)
        ok = self.in_domain.reshape(-1)
        omega = self.speed / self.rover.wheel_radius
        k_m = self.rover.mass / self.slip_model.reference_mass
        limits = risk_limits(self.slip_model, self.risk)
        A0, B0 = slip_amplitudes(sets[:, 0], self.slip_model.a, self.slip_model.b, k_m)
        A1, B1 = slip_amplitudes(sets[:, 1], self.slip_model.a, self.slip_model.b, k_m)
        mid, half = 0.5 * (sets[:, 2] + sets[:, 3]), 0.5 * (sets[:, 3] - sets[:, 2])
        out = np.zeros((ok.size, self.headings.size), dtype=bool)
        step = max(1, _GRID_BLOCK // max(1, self.headings.size))
        for i in range(0, ok.size, step):
            sl = slice(i, i + step)
            rs, rb = set_risks(A0[sl, None], A1[sl, None], B0[sl, None], B1[sl, None],
                               self.headings[None, :] - mid[sl, None], half[sl, None], omega, limits)
            out[sl] = (rs < 1.0) & (rb < 1.0) & ok[sl, None]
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
    uphill = np.where(ground, np.nan_to_num(0.5 * (sets[..., 2] + sets[..., 3])), 0.0)
    heading = np.where(np.isnan(from_uphill), nan, raster.wrap_angle(uphill + from_uphill))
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
