"""Uncertain inputs: the estimation errors of slope, heading, mass and wheel speed in the risk.

The paper (Section 5) names its next step: "model the estimation errors of the four input
parameters when calculated onboard and evaluate their impact on the robustness of the motion
planning approach". Its Eq. 13 takes the risk factor R as Gaussian around the model's value with
a fixed model error σ; the inputs themselves are exact. Here each input has a declared error
(:class:`InputUncertainty`), independent and Gaussian:

- the slope magnitude γ (deg; one value, or one per raster cell, e.g. from a DEM's vertical
  error and its post spacing, :meth:`InputUncertainty.from_dem_error`), along the fall line;
- the direction of travel relative to the uphill azimuth δ (deg: the heading estimate's error and
  the DEM's azimuth error together);
- the total mass m (kg: a load cell's or a manifest's error);
- the wheel angular speed ω (relative: a controller's tracking error, ω' = ω (1 + e));
- and, for a model that is itself uncertain (:mod:`ompl_slip.adaptation.online_estimator`), the slip
  amplitudes a1 and b1 (relative: a1' = a1 (1 + e), the soil's looseness).

The realised risk factor is R(γ', δ', ω', m') + ε, ε ~ N(0, σ²) the paper's model error, and the
constraint is its CVaR at level α below 1.

The risk under it: a moment bound of the CVaR
---------------------------------------------
(docs/uncertainty.md has the proof.) The factors of Eqs. 3-4 are independent functions of
independent inputs, so the mean and the variance of their product follow from each factor's:
rigorous sums over the standard normal for the slope (per cell, over its ground set) and the mass
(:func:`monotone_moments`, :func:`slope_moments`, :func:`mass_moments`), closed forms for the
heading and the wheel speed. From E h and Var h: bounds of E R and E R^2 (Jensen below, the sharp
two-moment bound of E(-h)^+ above; for the slip angle |beta| <= |B'| |sin delta'| tanh M' + |b5|),
then the least of three bounds of CVaR_alpha(R + sigma eps) given them (Cantelli on the sum,
Cantelli plus Eq. 13's term, Eq. 13's term plus the stop-loss curvature of the Gaussian model
error), each at its worst mean. The checker's value is the larger of that and the exact-input
risk: its safe set lies inside the exact one, so the exact-input risk map and speed caps are
relaxations (:func:`uncertain_inputs`); the lower bound's polygons also take the moment bound's
speed limits (:func:`moment_speed_limits`). The step check evaluates the same arithmetic
with ranges over a cell's ground set and a step's headings
(:func:`ompl_slip.safety.step_check.kernels.moment_risks`, the C kernel likewise) from six moment values
per cell (:data:`MOMENT_FIELDS`, :func:`moment_tables`); the verification evaluates it at each
sample on the source plane (:func:`point_bound` through :func:`ompl_slip.safety.riskmap.point_risks`).
A cell whose slopes widened by k(alpha) sigma_gamma (:func:`box_width`) leave the slip model's
domain is not traversable (the domain rule).

Two pieces of the k(alpha)-sigma box of earlier versions are kept as functions
(:func:`widened_sets`, :func:`amplitude_factors`, the latter an option of
:func:`~ompl_slip.safety.risk_table.build_risk_table`); no part of the package evaluates the box
any more.

With no error declared (``InputUncertainty()`` or None) nothing changes: every function here
returns its inputs, and every result is bit-identical to the exact-input package.

Pure numpy; nothing here imports OMPL.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.models.risk import RiskModel
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.validation import check_finite

__all__ = ["MAX_SIGMA", "VALIDATED", "InputUncertainty", "amplitude_factors", "as_uncertainty", "box_width",
           "table_inputs", "uncertain_inputs", "widened_sets"]

#: The sigmas the Monte-Carlo tests cover (docs/uncertainty.md): slope deg, heading deg, mass kg,
#: speed (relative), the risk levels and the least model error (Eq. 13's sigma). The moment bound
#: is proven for any; values beyond are logged (:meth:`InputUncertainty.outside_validated`).
VALIDATED = {"slope_deg": 3.0, "heading_deg": 5.0, "mass_kg": 20.0, "speed": 0.1, "alpha": (0.05, 0.95),
             "model_sigma": 0.05}

_N = NormalDist()


def amplitude_range(p0, p1, factors=(1.0, 1.0)):
    """(lo, hi) of p f over p between ``p0`` and ``p1`` (either order; arrays broadcast) and f in
    ``factors`` (lo, hi): a product over a box is extreme at its corners (factors 1: the ends)."""
    f0, f1 = factors
    corners = (p0 * f0, p0 * f1, p1 * f0, p1 * f1)
    return np.minimum.reduce(corners), np.maximum.reduce(corners)


def box_width(alpha: float) -> float:
    """k(α) = 2 φ(Φ⁻¹((1 + α) / 2)) / (1 - α): the box's half-width in standard deviations."""
    return 2.0 * _N.pdf(_N.inv_cdf(0.5 * (1.0 + alpha))) / (1.0 - alpha)


#: Largest sigma accepted for each input (a standard deviation beyond is not an error model but a
#: typo, and 1e308 overflows the arithmetic): a slope error of 90 deg spans every slope there is, a
#: heading error of 360 deg every direction, a mass error of 10^6 kg and relative errors of 10
#: (1000 %) are far beyond any rover. ``--slope-sigma 1e308`` is a one-line error naming the flag.
MAX_SIGMA = {"slope": 90.0, "heading": 360.0, "mass": 1e6, "speed": 10.0, "slip_scale": 10.0, "angle_scale": 10.0}


def _sigma(name: str, value: Any, limit: float = math.inf, unit: str = "") -> float:
    v = check_finite(name, value)
    if v < 0.0:
        raise ParameterError(f"{name} must be >= 0 (a standard deviation), got {v!r}")
    if v > limit:
        raise ParameterError(f"{name} must be at most {limit:g}{unit} (ompl_slip.safety.uncertainty.MAX_SIGMA), got {v:g}")
    return v


@dataclass(frozen=True, eq=False)
class InputUncertainty:
    """Declared standard deviations of the slip model's four inputs (module docstring).

    Parameters
    ----------
    slope : float or (ny, nx) array, deg
        Of the slope magnitude along the fall line; an array is one value per raster cell (the
        terrain's :attr:`~ompl_slip.Terrain.shape`; NaN only where the terrain has no ground).
    heading : float, deg
        Of the direction of travel relative to the uphill azimuth.
    mass : float, kg
        Of the rover's total mass.
    speed : float, 1
        Of the wheel angular speed, relative to the commanded one (0.05 = 5 %).
    slip_scale, angle_scale : float, 1
        Of the slip model's amplitudes a1 and b1, relative (0.3 = 30 %): a model whose soil is not
        known exactly (an online estimate's standard errors).
    """

    slope: Any = 0.0
    heading: float = 0.0
    mass: float = 0.0
    speed: float = 0.0
    slip_scale: float = 0.0
    angle_scale: float = 0.0

    def __post_init__(self) -> None:
        put = object.__setattr__
        try:
            raw = self.slope if isinstance(self.slope, np.ndarray) else np.asarray(self.slope)
        except (TypeError, ValueError):         # ragged nested lists
            raise ParameterError("slope sigma must be a number or a 2-d array of real numbers (deg), got a ragged "
                                 "sequence (rows of different lengths)") from None
        if raw.ndim == 0:
            put(self, "slope", _sigma("slope sigma (deg)", self.slope, MAX_SIGMA["slope"], " deg"))
        else:
            if raw.dtype.kind not in "iuf":     # booleans are not sigmas; complex would lose its imaginary part
                raise ParameterError(f"slope sigma raster must hold real numbers (deg), got dtype {raw.dtype}")
            arr = np.array(raw, dtype=float)
            if arr.ndim != 2:
                raise ParameterError(f"slope sigma raster must be 2-d (one value per cell), got shape {arr.shape}")
            finite = np.isfinite(arr)
            if (arr[finite] < 0.0).any() or np.isinf(arr).any():
                raise ParameterError("slope sigma raster must hold finite values >= 0 (deg) (NaN only off the ground)")
            if (arr[finite] > MAX_SIGMA["slope"]).any():
                raise ParameterError(f"slope sigma raster must hold values <= {MAX_SIGMA['slope']:g} deg "
                                     f"(ompl_slip.safety.uncertainty.MAX_SIGMA), got {float(arr[finite].max()):g}")
            arr.flags.writeable = False
            put(self, "slope", arr)
        put(self, "heading", _sigma("heading sigma (deg)", self.heading, MAX_SIGMA["heading"], " deg"))
        put(self, "mass", _sigma("mass sigma (kg)", self.mass, MAX_SIGMA["mass"], " kg"))
        put(self, "speed", _sigma("speed sigma (relative)", self.speed, MAX_SIGMA["speed"]))
        put(self, "slip_scale", _sigma("slip_scale (relative sigma of a1)", self.slip_scale, MAX_SIGMA["slip_scale"]))
        put(self, "angle_scale", _sigma("angle_scale (relative sigma of b1)", self.angle_scale, MAX_SIGMA["angle_scale"]))

    @classmethod
    def from_dem_error(cls, vertical_error: float, post_spacing: float, **others: float) -> "InputUncertainty":
        """The slope error of a DEM whose heights have a vertical standard deviation (m) at a post
        spacing (m): a gradient from central differences has σ_z / (√2 h) per axis, so the slope
        along the fall line σ_γ ≈ atan(σ_z / (√2 h)) (deg). Other sigmas by keyword."""
        sz = _sigma("DEM vertical error (m)", vertical_error)
        h = check_finite("DEM post spacing (m)", post_spacing)
        if h <= 0.0:
            raise ParameterError(f"DEM post spacing must be > 0 m, got {h!r}")
        return cls(slope=math.degrees(math.atan(sz / (math.sqrt(2.0) * h))), **others)

    @property
    def declared(self) -> bool:
        """Any error declared (a zero raster counts as none)."""
        slope = np.nanmax(self.slope, initial=0.0) if np.ndim(self.slope) else self.slope
        return bool(slope > 0.0 or self.heading > 0.0 or self.mass > 0.0 or self.speed > 0.0
                    or self.slip_scale > 0.0 or self.angle_scale > 0.0)

    def key(self) -> tuple:
        """A hashable identity (the raster by its SHA-256)."""
        if np.ndim(self.slope):
            slope = ("raster", self.slope.shape, hashlib.sha256(np.ascontiguousarray(self.slope).tobytes()).hexdigest())
        else:
            slope = self.slope
        return (slope, self.heading, self.mass, self.speed, self.slip_scale, self.angle_scale)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, InputUncertainty) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())

    def check_raster(self, shape: tuple[int, int], ground: np.ndarray | None = None) -> None:
        """Refuse a slope-sigma raster of another shape than ``shape``, and with ``ground`` (the
        terrain's mask) one that is NaN where there is ground; nothing to check for a scalar."""
        if np.ndim(self.slope) == 0:
            return
        if self.slope.shape != tuple(shape):
            raise ParameterError(f"slope sigma raster has shape {self.slope.shape}, the terrain's raster is "
                                 f"{tuple(shape)} (rows, columns)")
        if ground is not None:
            missing = np.isnan(self.slope) & np.asarray(ground, dtype=bool)
            if missing.any():
                i, j = (int(v[0]) for v in np.nonzero(missing))
                raise ParameterError(f"slope sigma raster is NaN at {int(missing.sum())} cells with ground "
                                     f"(first: row {i}, column {j}): give every cell with ground a sigma")

    def slope_raster(self, shape: tuple[int, int], ground: np.ndarray | None = None) -> np.ndarray:
        """Slope sigma per cell (rad) for a raster of ``shape`` (:meth:`check_raster` first)."""
        self.check_raster(shape, ground)
        if np.ndim(self.slope) == 0:
            return np.full(shape, math.radians(self.slope))
        return np.radians(np.nan_to_num(self.slope, nan=0.0))

    def slope_at(self, i, j) -> np.ndarray:
        """Slope sigma (rad) at raster cells (i, j) (arrays), without building the whole raster."""
        if np.ndim(self.slope) == 0:
            return np.full(np.shape(i), math.radians(self.slope))
        return np.radians(np.nan_to_num(self.slope[i, j], nan=0.0))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: a raster is summarised (its shape and largest value)."""
        slope: Any = self.slope
        if np.ndim(slope):
            slope = {"raster_shape": list(slope.shape), "max_deg": float(np.nanmax(slope, initial=0.0))}
        doc = {"slope_deg": slope, "heading_deg": self.heading, "mass_kg": self.mass, "speed_relative": self.speed}
        if self.slip_scale or self.angle_scale:
            doc.update(slip_scale=self.slip_scale, angle_scale=self.angle_scale)
        return doc

    def outside_validated(self, alpha: float, model_sigma: float | None = None) -> list[str]:
        """What lies beyond the range the Monte-Carlo agreement was measured on (:data:`VALIDATED`);
        ``model_sigma``: the smaller of the risk model's sigma_s, sigma_beta."""
        slope = float(np.nanmax(self.slope, initial=0.0)) if np.ndim(self.slope) else self.slope
        out = [f"{name} sigma {v:g} > {VALIDATED[key]:g}" for name, key, v in (
            ("slope", "slope_deg", slope), ("heading", "heading_deg", self.heading),
            ("mass", "mass_kg", self.mass), ("speed", "speed", self.speed)) if v > VALIDATED[key]]
        lo, hi = VALIDATED["alpha"]
        if self.declared and not lo <= alpha <= hi:
            out.append(f"alpha {alpha:g} outside [{lo:g}, {hi:g}]")
        if self.declared and model_sigma is not None and model_sigma < VALIDATED["model_sigma"]:
            out.append(f"model error sigma {model_sigma:g} < {VALIDATED['model_sigma']:g}")
        return out


def as_uncertainty(value: Any) -> InputUncertainty | None:
    """None when nothing is declared (the exact-input path), else the InputUncertainty."""
    if value is None:
        return None
    if not isinstance(value, InputUncertainty):
        raise ParameterError(f"uncertainty must be an ompl_slip.InputUncertainty or None, got {type(value).__name__}")
    return value if value.declared else None


# --------------------------------------------------------------------------------------------
# The box, as the checker, the risk map and the lower bound read it
# --------------------------------------------------------------------------------------------


def amplitude_factors(unc: InputUncertainty, k: float, slip_model: SlipModel) -> tuple[tuple[float, float], tuple[float, float]]:
    """((lo, hi) for A, (lo, hi) for B): the range of A'/A and B'/B over the mass and speed box.

    A' = A exp(-a4 e_k) with e_k in ±k σ_m / m0, times the speed factor in [1 - k σ_ω, 1 + k σ_ω]
    (floored at 0): tanh(a ω (1 + e)) / tanh(a ω) lies in [1 + e, 1] for e < 0 and [1, 1 + e] for
    e > 0 (tanh concave through 0); and the amplitude's own factor 1 ± k σ (``slip_scale``,
    ``angle_scale``; floored at 0)."""
    ek = k * unc.mass / slip_model.reference_mass
    sp = k * unc.speed
    out = []
    for p4, scale in ((slip_model.a[3], unc.slip_scale), (slip_model.b[3], unc.angle_scale)):
        m_lo, m_hi = sorted((math.exp(-p4 * ek), math.exp(p4 * ek)))
        f = k * scale
        out.append((m_lo * max(0.0, 1.0 - sp) * max(0.0, 1.0 - f), m_hi * (1.0 + sp) * (1.0 + f)))
    return out[0], out[1]


def widened_sets(slope_sets: np.ndarray, unc: InputUncertainty, k: float) -> np.ndarray:
    """A terrain's (ny, nx, 4) slope sets (or (ny, nx, P, 4) ground sets, each part alike)
    widened by the box: slopes by k σ_γ (a cell whose lower end falls below level takes every
    azimuth: its planes tilt any way), azimuths by k σ_δ."""
    sets = np.array(slope_sets, dtype=float)
    dg = k * unc.slope_raster(sets.shape[:2])
    dg = np.reshape(dg, np.shape(dg) + (1,) * (sets.ndim - 3)) if np.ndim(dg) else dg
    da = k * math.radians(unc.heading)
    lo = sets[..., 0] - dg
    flip = lo < 0.0
    sets[..., 0] = np.maximum(lo, 0.0)
    sets[..., 1] = sets[..., 1] + dg
    mid = 0.5 * (sets[..., 2] + sets[..., 3])
    half = np.minimum(0.5 * (sets[..., 3] - sets[..., 2]) + da, math.pi)
    half = np.where(flip, math.pi, half)
    sets[..., 2] = mid - half
    sets[..., 3] = mid + half
    sets.flags.writeable = False
    return sets


def table_inputs(terrain, slip_model: SlipModel, risk: RiskModel, mass: float, uncertainty: Any):
    """(ground sets, moment_model) of :func:`ompl_slip.safety.risk_table.terrain_risk_table` for the step
    check: the terrain's own sets (:attr:`~ompl_slip.Terrain.ground_sets`, each part) and None
    without declared errors, :func:`moment_tables` with."""
    unc = as_uncertainty(uncertainty)
    if unc is None:
        return terrain.ground_sets, None
    unc.check_raster(terrain.shape, terrain.mask)
    return moment_tables(terrain, slip_model, risk, mass, unc)


def domain_terrain(terrain, unc: InputUncertainty, alpha: float, max_slope: float):
    """``terrain``, or a view of it (kept on the terrain, two at most) whose cells under the domain
    rule (slopes widened by k(alpha) sigma_gamma beyond ``max_slope``, rad) have that widened
    steepest slope in their ground set: outside the slip model's domain for the risk map and the
    lower bound, as the checker treats them; every other cell's set is the terrain's own."""
    sets = terrain.slope_sets
    widened = sets[..., 1] + box_width(alpha) * unc.slope_raster(sets.shape[:2])
    beyond = np.isfinite(sets[..., 1]) & (widened > max_slope)
    if not beyond.any():
        return terrain
    views = terrain.cache("uncertain_views")
    key = ("domain", unc.key()[0], float(alpha), float(max_slope))
    if key not in views:
        out = np.array(sets, dtype=float)
        out[beyond, 1] = widened[beyond]
        view = terrain.with_sets(slope_sets=out)
        while len(views) >= 2:
            views.pop(next(iter(views)))
        views[key] = view
    return views[key]


def uncertain_inputs(terrain, rover, slip_model: SlipModel, risk: RiskModel, uncertainty: Any):
    """(terrain, slip_model, risk) as the risk map and the lower bound evaluate them under declared
    errors: the exact inputs, with the domain rule's cells out of the domain (:func:`domain_terrain`).
    The checker's risk under errors is the larger of the exact-input risk and the moment bound, so
    the exact-input safe set contains the checker's and its speed limits bound the checker's from
    above: a relaxation, as the lower bound and the optimiser's speed cap need."""
    unc = as_uncertainty(uncertainty)
    if unc is None:
        return terrain, slip_model, risk
    unc.check_raster(terrain.shape, terrain.mask)
    return domain_terrain(terrain, unc, risk.alpha, slip_model.max_slope), slip_model, risk


# --------------------------------------------------------------------------------------------
# The moment bound (docs/uncertainty.md, "The risk under the errors")
# --------------------------------------------------------------------------------------------

#: Columns of the moment data per cell (the ``moments`` of the step check's Model), over the
#: cell's ground set: the range of E[A' M_a'] (signed) and an upper bound of Var(A' M_a'); the range
#: of E|B' M_b'| and an upper bound of Var|B' M_b'| (A', B' the amplitudes' slope factors
#: p1 tan(p2 g') at the drawn slope, M' the mass factors exp(-p4 m' / m0) at the drawn mass, times
#: the soil factor's).
MOMENT_FIELDS = ("EA_lo", "EA_hi", "VA_hi", "EB_lo", "EB_hi", "VB_hi")
#: Standard-normal intervals of the rigorous sums (:func:`monotone_moments`): edges on [-Z_EDGE, Z_EDGE].
Z_EDGE = 8.5
Z_INTERVALS = 1700
#: Slopes are rounded outwards to this grid (rad) before the sums: fewer distinct values, a
#: larger set (still a bound).
SLOPE_GRID = math.radians(0.01)
_PHI0 = 1.0 / math.sqrt(2.0 * math.pi)


def _edges() -> tuple[np.ndarray, np.ndarray, float]:
    z = np.linspace(-Z_EDGE, Z_EDGE, Z_INTERVALS + 1)
    cdf = np.array([_N.cdf(v) for v in z])
    return z, np.diff(cdf), float(_N.cdf(-Z_EDGE))


_Z, _P, _TAIL = _edges()


def monotone_moments(f_lo, f_hi, lo_value: float, hi_value: float):
    """Rigorous bounds of the moments of f(x, Z) over x in a set, Z standard normal, for f monotone in
    z and in x (``f_lo(z)``, ``f_hi(z)``: f at the set's two ends, broadcast over a leading axis of
    points; ``lo_value``, ``hi_value``: f's bounds). [-Z_EDGE, Z_EDGE] is cut into Z_INTERVALS
    intervals; on each a monotone f takes its extremes at the ends, and (f - c)^2 and |f|
    (quasi-convex: monotone on both sides of a level) take their largest at an end, over the
    interval and over the set; |f| its least at an end or 0 where f changes sign; the tails carry
    their probability at f's bounds. Returns (mean_lo, mean_hi, abs_lo, abs_hi, var_hi, absvar_hi):
    E f and E|f| over the set within [mean_lo, mean_hi] and [abs_lo, abs_hi], Var f and Var |f| at
    most var_hi and absvar_hi at every x of the set (E (f - c)^2 >= Var f for any c)."""
    v0, v1 = f_lo(_Z), f_hi(_Z)                       # (..., n + 1)
    lo_e, hi_e = np.minimum(v0, v1), np.maximum(v0, v1)
    a_lo = np.minimum(lo_e[..., :-1], lo_e[..., 1:])
    a_hi = np.maximum(hi_e[..., :-1], hi_e[..., 1:])
    lo_v, hi_v = min(lo_value, hi_value), max(lo_value, hi_value)
    big = max(abs(lo_v), abs(hi_v))
    t = _TAIL
    mean_lo = a_lo @ _P + 2.0 * t * lo_v
    mean_hi = a_hi @ _P + 2.0 * t * hi_v
    cross = (a_lo < 0.0) & (a_hi > 0.0)
    abs_hi_i = np.maximum(np.abs(a_lo), np.abs(a_hi))
    abs_lo_i = np.where(cross, 0.0, np.minimum(np.abs(a_lo), np.abs(a_hi)))
    abs_lo = abs_lo_i @ _P
    abs_hi = abs_hi_i @ _P + 2.0 * t * big
    out = []
    for lo_i, hi_i, m_lo, m_hi, top in ((a_lo, a_hi, mean_lo, mean_hi, big), (abs_lo_i, abs_hi_i, abs_lo, abs_hi, big)):
        c = 0.5 * (m_lo + m_hi)[..., None]
        dev = np.maximum(np.abs(lo_i - c), np.abs(hi_i - c))
        out.append((dev * dev) @ _P + 2.0 * t * (top + np.abs(c[..., 0])) ** 2)
    return mean_lo, mean_hi, abs_lo, abs_hi, out[0], out[1]


def mass_moments(unc: InputUncertainty, slip_model: SlipModel, mass: float) -> tuple[tuple[float, float, float], ...]:
    """((lo, hi) of E M', upper bound of Var M') for the slip ratio's and the slip angle's mass
    factors M' = exp(-p4 m' / m0) at the drawn mass m' = m + sigma_m Z (clipped to [1e-9 m0,
    max_mass_ratio m0] as the Monte Carlo does), times the soil factor S = 1 + sigma Z (mean 1,
    variance sigma^2; E|S| in [1, sqrt(1 + sigma^2)], Var |S| <= sigma^2): a product of
    independents, Var(M S) = (E M^2)(E S^2) - (E M)^2 (E S)^2."""
    m0 = slip_model.reference_mass
    lo_m, hi_m = 1e-9 * m0, slip_model.max_mass_ratio * m0
    out = []
    for p4, scale, signed in ((slip_model.a[3], unc.slip_scale, True), (slip_model.b[3], unc.angle_scale, False)):
        def f(z, p4=p4):
            return np.exp(-p4 * np.clip(mass + unc.mass * z, lo_m, hi_m) / m0)
        ends = (math.exp(-p4 * lo_m / m0), math.exp(-p4 * hi_m / m0))
        mean_lo, mean_hi, _, _, var_hi, _ = monotone_moments(f, f, min(ends), max(ends))
        mean_lo, mean_hi, var_hi = float(mean_lo), float(mean_hi), float(var_hi)
        s_hi = 1.0 if signed else math.sqrt(1.0 + scale * scale)
        out.append((mean_lo, mean_hi * s_hi, (mean_hi ** 2 + var_hi) * (1.0 + scale * scale) - mean_lo ** 2))
    return tuple(out)


def _range_max(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """max(values[lo:hi + 1]) per pair (lo <= hi), by a sparse table (O(1) per query)."""
    levels = [values]
    while (1 << len(levels)) <= values.size:
        prev, half = levels[-1], 1 << (len(levels) - 1)
        levels.append(np.maximum(prev[:-half], prev[half:]))
    span = hi - lo + 1
    k = np.floor(np.log2(span)).astype(int)
    out = np.empty(lo.shape)
    for level in np.unique(k):
        sel = k == level
        table = levels[level]
        out[sel] = np.maximum(table[lo[sel]], table[hi[sel] - (1 << level) + 1])
    return out


def _slope_function(p1: float, p2: float, max_slope: float, sigma):
    def at(g):
        return lambda z: p1 * np.tan(p2 * np.clip(g + sigma * z, -max_slope, max_slope))
    return at


# The grid sums of slope_moments for p1 = 1, per (p2, max_slope, sigma, intervals): an adaptive
# drive re-checks with a new p1 (the estimate of a1, b1) at every update, on the same grid.
_GRID_SUMS: dict = {}
_GRID_SUMS_SIZE = 8


def _grid_moments(p1: float, p2: float, max_slope: float, sigma: float, n: int):
    """The six :func:`monotone_moments` of p1 tan(p2 g') over each grid interval [j G, (j + 1) G],
    j < n: the sums for p1 = 1 (kept), scaled. f is linear in p1, and so is every step of the
    sums: the means scale by p1 (their ends swap for p1 < 0), |f|'s by |p1|, the variances by p1^2."""
    key = (float(p2), float(max_slope), float(sigma), int(n))
    unit = _GRID_SUMS.get(key)
    if unit is None:
        g = np.arange(n + 1, dtype=float)[:, None] * SLOPE_GRID
        at = _slope_function(1.0, p2, max_slope, sigma)
        ends = (math.tan(-p2 * max_slope), math.tan(p2 * max_slope))
        unit = [np.empty(n) for _ in range(6)]
        for start in range(0, n, 256):
            stop = min(n, start + 256)
            for k, r in enumerate(monotone_moments(at(g[start:stop]), at(g[start + 1:stop + 1]), min(ends), max(ends))):
                unit[k][start:stop] = np.ravel(r)
        while len(_GRID_SUMS) >= _GRID_SUMS_SIZE:
            _GRID_SUMS.pop(next(iter(_GRID_SUMS)))
        _GRID_SUMS[key] = unit
    m_lo, m_hi, a_lo, a_hi, v, av = unit
    c = abs(p1)
    m_lo, m_hi = (p1 * m_lo, p1 * m_hi) if p1 >= 0.0 else (p1 * m_hi, p1 * m_lo)
    return m_lo, m_hi, c * a_lo, c * a_hi, c * c * v, c * c * av


def slope_moments(gamma_lo: np.ndarray, gamma_hi: np.ndarray, sigma: np.ndarray, p1: float, p2: float,
                  max_slope: float):
    """:func:`monotone_moments` of p1 tan(p2 g') at the drawn signed slope g' = clip(gamma + sigma Z,
    -max_slope, max_slope) over gamma in [gamma_lo, gamma_hi] (rad; arrays of one shape), slopes
    rounded outwards to :data:`SLOPE_GRID`. With one sigma for all, the sums are done once per
    grid interval [j G, (j + 1) G] of [0, max_slope] (valid over it: f is monotone in gamma), and a
    set's values are the extremes over the intervals it covers (the means at its end intervals, the
    variances' largest by a sparse table); with a sigma per cell, once per distinct set and sigma."""
    shape = np.shape(gamma_lo)
    jlo = np.floor(np.ravel(gamma_lo) / SLOPE_GRID).astype(np.int64)
    jhi = np.maximum(np.ceil(np.ravel(gamma_hi) / SLOPE_GRID).astype(np.int64) - 1, jlo)
    s = np.broadcast_to(np.asarray(sigma, dtype=float), shape).ravel()
    ends = (p1 * math.tan(-p2 * max_slope), p1 * math.tan(p2 * max_slope))
    lo_v, hi_v = min(ends), max(ends)
    if s.size and np.all(s == s[0]):
        n = int(jhi.max(initial=0)) + 1
        m_lo, m_hi, a_lo, a_hi, v, av = _grid_moments(p1, p2, max_slope, float(s[0]), n)
        out = (np.minimum(m_lo[jlo], m_lo[jhi]), np.maximum(m_hi[jlo], m_hi[jhi]),
               np.minimum(a_lo[jlo], a_lo[jhi]), np.maximum(a_hi[jlo], a_hi[jhi]),
               _range_max(v, jlo, jhi), _range_max(av, jlo, jhi))
        return tuple(o.reshape(shape) for o in out)
    keys, inverse = np.unique(np.stack([jlo, jhi + 1, s], axis=1), axis=0, return_inverse=True)
    inverse = np.asarray(inverse).ravel()
    out = np.empty((6, keys.shape[0]))
    chunk = 512
    for start in range(0, keys.shape[0], chunk):
        g0, g1, sp = (keys[start:start + chunk, i:i + 1] for i in range(3))
        at = _slope_function(p1, p2, max_slope, sp)
        res = monotone_moments(at(g0 * SLOPE_GRID), at(g1 * SLOPE_GRID), lo_v, hi_v)
        for i, r in enumerate(res):
            out[i, start:start + chunk] = np.ravel(r)
    return tuple(o[inverse].reshape(shape) for o in out)


def moment_model(unc: InputUncertainty, slip_model: SlipModel, risk: RiskModel) -> dict[str, float]:
    """The scalar constants of the moment bound for :class:`ompl_slip.safety.step_check.kernels.Model`
    (``mo_*``): the heading error's cos moments, the wheel speed error's, the model errors and the
    risk level's coefficients (docs/uncertainty.md)."""
    sd = math.radians(unc.heading)
    sw = unc.speed
    alpha = risk.alpha
    ey = 0.0 if sw == 0.0 else 2.0 * sw * _N.pdf(1.0 / sw) - 2.0 * _N.cdf(-1.0 / sw)
    tau = min(0.5, 6.0 * sw)
    return {"mo_e1": math.exp(-0.5 * sd * sd), "mo_e2": math.exp(-2.0 * sd * sd), "mo_sey": max(ey, 0.0),
            "mo_slo": 1.0 - tau, "mo_sptail": 0.0 if sw == 0.0 else _N.cdf(-tau / sw),
            "mo_svar": sw * sw, "mo_sig_s": risk.sigma_s, "mo_sig_b": risk.sigma_beta,
            "mo_kappa": math.sqrt(alpha / (1.0 - alpha)), "mo_c": risk.cvar_coefficient,
            "mo_quad": _PHI0 / (2.0 * (1.0 - alpha))}


def cell_moments(gamma_lo: np.ndarray, gamma_hi: np.ndarray, slope_sigma: np.ndarray, unc: InputUncertainty,
                 slip_model: SlipModel, mass: float) -> np.ndarray:
    """(n, 6) :data:`MOMENT_FIELDS` of cells whose slope magnitudes span [gamma_lo, gamma_hi] (rad;
    NaN: not traversable, zeros) with a slope sigma (rad) each. The products of independents:
    E[XY] = E X E Y, Var(XY) = (E X^2)(E Y^2) - (E X)^2 (E Y)^2 <= (M_X + V_X)(M_Y + V_Y) - M_X M_Y with
    M the largest squared mean and V the largest variance (the expansion's terms are all positive)."""
    lo = np.ravel(gamma_lo)
    hi = np.ravel(gamma_hi)
    sg = np.broadcast_to(np.ravel(slope_sigma), lo.shape)
    ok = np.isfinite(lo) & np.isfinite(hi)
    lo, hi, sg = np.where(ok, lo, 0.0), np.where(ok, hi, 0.0), np.where(ok, sg, 0.0)
    (ma_lo, ma_hi, va), (mb_lo, mb_hi, vb) = mass_moments(unc, slip_model, mass)
    out = np.zeros((lo.size, 6))
    gmax = slip_model.max_slope
    a, b = slip_model.a, slip_model.b
    e_lo, e_hi, _, _, v_a, _ = slope_moments(lo, hi, sg, a[0], a[1], gmax)
    out[:, 0], out[:, 1] = amplitude_range(e_lo, e_hi, (ma_lo, ma_hi))
    m2 = np.maximum(e_lo * e_lo, e_hi * e_hi)
    out[:, 2] = (m2 + v_a) * (ma_hi ** 2 + va) - m2 * ma_hi ** 2
    _, _, b_lo, b_hi, _, v_b = slope_moments(lo, hi, sg, b[0], b[1], gmax)
    out[:, 3] = b_lo * mb_lo
    out[:, 4] = b_hi * mb_hi
    out[:, 5] = (b_hi * b_hi + v_b) * (mb_hi ** 2 + vb) - (b_hi * mb_hi) ** 2
    out[~ok] = 0.0
    return out


def moment_tables(terrain, slip_model: SlipModel, risk: RiskModel, mass: float, unc: InputUncertainty):
    """(slope_sets, moment_model) of :func:`ompl_slip.safety.risk_table.terrain_risk_table` under declared
    errors: the terrain's own ground sets, NaN where the slopes widened by k(alpha) sigma_gamma leave
    the slip model's domain (the domain rule), and the :class:`~ompl_slip.safety.step_check.kernels.Model`
    fields of the moment bound, its ``moments`` array included (flat, read-only).

    The ground sets keep their parts (:attr:`~ompl_slip.Terrain.ground_sets`); a cell's moments
    and its domain rule are taken over the union of its parts (:attr:`~ompl_slip.Terrain.slope_sets`),
    which holds every ground of the cell, so they hold for each part."""
    union = np.array(terrain.slope_sets, dtype=float)
    sig = unc.slope_raster(union.shape[:2])
    beyond = union[..., 1] + box_width(risk.alpha) * sig > slip_model.max_slope
    union[beyond] = np.nan
    mo = cell_moments(union[..., 0], union[..., 1], sig, unc, slip_model, mass).reshape(-1)
    mo.flags.writeable = False
    model = moment_model(unc, slip_model, risk)
    model["moments"] = memoryview(mo).cast("B").cast("d")
    sets = np.array(terrain.ground_sets, dtype=float)
    sets[beyond] = np.nan
    sets.flags.writeable = False
    return sets, model


def point_bound(slip_model: SlipModel, risk: RiskModel, unc: InputUncertainty, slope, delta, omega, mass: float,
                slope_sigma=None) -> tuple[np.ndarray, np.ndarray]:
    """The moment bound of (CVaR R_s, CVaR R_beta) under the errors at points (slope magnitude, rad;
    travel ``delta`` from the uphill azimuth, rad; wheel speed, rad/s; arrays broadcast), by the
    step check's own arithmetic (:func:`ompl_slip.safety.step_check.kernels.moment_risks`) on one plane
    and one heading. ``slope_sigma`` (rad) overrides the declared scalar slope sigma. Not the
    checker's value by itself: that is the larger of this and the exact-input risk
    (:func:`ompl_slip.safety.riskmap.point_risks`)."""
    from types import SimpleNamespace

    from ompl_slip.safety.step_check.kernels import moment_risks

    slope, delta, omega = np.broadcast_arrays(np.asarray(slope, dtype=float), np.asarray(delta, dtype=float),
                                              np.abs(np.asarray(omega, dtype=float)))
    sig = np.full(slope.shape, math.radians(unc.slope)) if slope_sigma is None else \
        np.broadcast_to(np.asarray(slope_sigma, dtype=float), slope.shape)
    mo = cell_moments(slope, slope, sig, unc, slip_model, mass).reshape(-1).tolist()
    a, b = slip_model.a, slip_model.b
    m = SimpleNamespace(a5=a[4], b5=b[4], inv_s_up=1.0 / risk.s_th_up, inv_s_low=1.0 / risk.s_th_low,
                        inv_beta=1.0 / risk.beta_th, **moment_model(unc, slip_model, risk))
    rs = np.empty(slope.size)
    rb = np.empty(slope.size)
    for k, (d, om) in enumerate(zip(delta.ravel().tolist(), omega.ravel().tolist())):
        c, s = math.cos(d), abs(math.sin(d))
        w = s if c >= 0.0 else -s
        rs[k], rb[k] = moment_risks(m, mo, k, c, c, w, w, math.tanh(a[2] * om), math.tanh(b[2] * om))
    return rs.reshape(slope.shape), rb.reshape(slope.shape)


# --------------------------------------------------------------------------------------------
# The moment bound's speed limits, for the lower bound (docs/lower_bound.md, "Under input errors")
# --------------------------------------------------------------------------------------------

#: Columns of :func:`speed_limit_inputs`: what the speed limits read of a cell's moments (the ends
#: of the range of E[A'M'S'] each as a range, the least of its square over that range, its
#: variance bound; the least of E|B'M'S'|'s lower end, of its upper end squared plus its variance
#: bound, the largest of its lower end squared, the least of its upper end and of its variance bound).
SPEED_FIELDS = ("EAlo_min", "EAlo_max", "EAhi_min", "EAhi_max", "EA2_min", "VA_min",
                "EBlo_min", "EBQ_min", "EBlo2_max", "EBhi_min", "VB_min")
#: How each of :data:`SPEED_FIELDS` combines over cells that share one speed polygon: the
#: direction in which the limits stay above each cell's (docs/lower_bound.md, "Under input errors").
SPEED_REDUCE = ("min", "max", "min", "max", "min", "min", "min", "min", "max", "min", "min")
_SPEED_BISECTIONS = 60


def speed_limit_inputs(moments: np.ndarray) -> np.ndarray:
    """(n, 11) :data:`SPEED_FIELDS` of cells' (n, 6) :data:`MOMENT_FIELDS` rows (one cell each:
    the ranges are points until :data:`SPEED_REDUCE` combines cells)."""
    mo = np.asarray(moments, dtype=float).reshape(-1, 6)
    ea_lo, ea_hi, va, eb_lo, eb_hi, vb = mo.T
    ea2 = np.where((ea_lo <= 0.0) & (ea_hi >= 0.0), 0.0, np.minimum(ea_lo * ea_lo, ea_hi * ea_hi))
    return np.stack([ea_lo, ea_lo, ea_hi, ea_hi, ea2, va, eb_lo, eb_hi * eb_hi + vb, eb_lo * eb_lo, eb_hi, vb],
                    axis=1)


def _least_cvars(x, d, k: float, c: float, quad: float, sig: float) -> list:
    """The bounds of :func:`~ompl_slip.safety.step_check.kernels.cvar_bound` at one mean x with
    E R^2 - x^2 = d: x + k sqrt(d + sig^2), x + k sqrt(d) + c sig and (sig > 0) x + c sig + quad d / sig."""
    out = [x + k * np.sqrt(d + sig * sig), x + k * np.sqrt(d) + c * sig]
    if sig > 0.0:
        out.append(x + c * sig + quad * d / sig)
    return out


def _least_crossing(terms, omega_max: float, shape) -> np.ndarray:
    """Upper bound of every omega in [0, omega_max] at which the least of ``terms`` (functions of
    omega, each convex in t = tanh(p3 omega)) is below 1: the largest over the terms of each one's
    crossing, bisected with f(lo) < 1 <= f(hi) (convex with f(0) < 1: f >= 1 beyond hi);
    omega_max for a term with f(0) >= 1 or f(omega_max) < 1 (no claim)."""
    best = np.zeros(shape)
    for f in terms:
        at0 = np.broadcast_to(f(np.zeros(shape)), shape)
        top = np.broadcast_to(f(np.full(shape, float(omega_max))), shape)
        lo, hi = np.zeros(shape), np.full(shape, float(omega_max))
        live = (at0 < 1.0) & (top >= 1.0)
        for _ in range(_SPEED_BISECTIONS):
            mid = 0.5 * (lo + hi)
            safe = f(mid) < 1.0
            lo = np.where(live & safe, mid, lo)
            hi = np.where(live & ~safe, mid, hi)
        best = np.maximum(best, np.where(live, hi, omega_max))
    return best


def moment_speed_limits(inputs: np.ndarray, c_lo, c_hi, s_lo, s_hi, omega_max: float, unc: InputUncertainty,
                        slip_model: SlipModel, risk: RiskModel) -> np.ndarray:
    """Upper bounds (rad/s) of every wheel speed at which the checker's moment bound can hold both
    factors below 1, on the cells of ``inputs`` (:func:`speed_limit_inputs`, (n, 11)) over a sector
    of headings with cos(delta) in [c_lo, c_hi] and |sin(delta)| in [s_lo, s_hi] ((k,) arrays): (n, k).

    The proof is in docs/lower_bound.md ("Under input errors"): minorants of the kernel's value
    (:func:`~ompl_slip.safety.step_check.kernels.moment_risks`) at every heading of the sector and
    every speed factor t = tanh(p3 omega), each the least of up to three terms convex in t; a term's
    sublevel set {< 1} is [0, t*) when it is below 1 at t = 0, so the least's is their union and
    each minorant's limit is the largest of the terms' crossings (:func:`_least_crossing`); the
    limit is the least over the minorants (slip ratio, slip angle at two choices of the mean)."""
    p = np.asarray(inputs, dtype=float).reshape(-1, 11)[:, :, None]
    ealo_lo, ealo_hi, eahi_lo, eahi_hi, ea2, va, eb_lo, ebq, eb2, eb_hi, vb = (p[:, i] for i in range(11))
    mm = moment_model(unc, slip_model, risk)
    e1, e2 = mm["mo_e1"], mm["mo_e2"]
    k, c, quad = mm["mo_kappa"], mm["mo_c"], mm["mo_quad"]
    a, b = slip_model.a, slip_model.b
    inv_up, inv_low, ib = 1.0 / risk.s_th_up, 1.0 / risk.s_th_low, 1.0 / risk.beta_th
    lip2 = max(inv_up, inv_low) ** 2
    c_lo, c_hi = np.asarray(c_lo, dtype=float)[None, :], np.asarray(c_hi, dtype=float)[None, :]
    s_lo, s_hi = np.asarray(s_lo, dtype=float)[None, :], np.asarray(s_hi, dtype=float)[None, :]
    # slip ratio: the mean's drift ea e1 cos(delta) over the sector for ea at either end of the
    # cell's range (each end's own range over the cells), V(c^2) the variance's part of order t^2
    # (affine in c^2: least at an end of the sector's c^2 range)
    drifts = []
    for lo_end, hi_end in ((ealo_lo, ealo_hi), (eahi_lo, eahi_hi)):
        corners = (lo_end * e1 * c_lo, lo_end * e1 * c_hi, hi_end * e1 * c_lo, hi_end * e1 * c_hi)
        drifts.append((np.minimum.reduce(corners), np.maximum.reduce(corners)))
    c2_lo = np.where((c_lo <= 0.0) & (c_hi >= 0.0), 0.0, np.minimum(c_lo * c_lo, c_hi * c_hi))
    c2_hi = np.maximum(c_lo * c_lo, c_hi * c_hi)

    def v_of(c2):
        vc = 0.5 * (1.0 - e2) + (e2 - e1 * e1) * c2
        return ea2 * vc + va * (e1 * e1 * c2 + vc)

    v_s = np.maximum(np.minimum(v_of(c2_lo), v_of(c2_hi)), 0.0)

    def x_s(t):
        return np.maximum.reduce([np.maximum(0.0, np.maximum((a[4] + p_lo * t) * inv_up, -(a[4] + p_hi * t) * inv_low))
                                  for p_lo, p_hi in drifts])

    # slip angle: the mean at E|B'M'S'|'s lower end (w - x^2 >= t^2 U_a / beta^2) or its upper end
    # (U_b), times e1 |sin|; U affine in s^2: least at an end of the sector's s^2 range
    def u_a(s2):
        return ebq * (0.5 * (1.0 - e2) + e2 * s2) - eb2 * e1 * e1 * s2

    def u_b(s2):
        return eb_hi * eb_hi * (0.5 * (1.0 - e2) + (e2 - e1 * e1) * s2) + vb * (0.5 * (1.0 - e2) + e2 * s2)

    off = abs(b[4]) * ib
    shape = np.broadcast_shapes(drifts[0][0].shape, (p.shape[0], s_lo.shape[1]))
    sig_s, sig_b = risk.sigma_s, risk.sigma_beta

    def ratio_term(j):
        def f(om):
            t = np.tanh(a[2] * om)
            return _least_cvars(x_s(t), lip2 * t * t * v_s, k, c, quad, sig_s)[j]
        return f

    out = _least_crossing([ratio_term(j) for j in range(3 if sig_s > 0.0 else 2)], omega_max, shape)
    for mean, u in ((eb_lo, u_a), (eb_hi, u_b)):
        x_b = mean * e1 * s_lo * ib
        u_min = np.maximum(np.minimum(u(s_lo * s_lo), u(s_hi * s_hi)), 0.0)

        def angle_term(j, x_b=x_b, u_min=u_min):
            def f(om):
                t = np.tanh(b[2] * om)
                return off + _least_cvars(x_b * t, t * t * ib * ib * u_min, k, c, quad, sig_b)[j]
            return f

        out = np.minimum(out, _least_crossing([angle_term(j) for j in range(3 if sig_b > 0.0 else 2)],
                                              omega_max, shape))
    return out
