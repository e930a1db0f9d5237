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
- and, for a model that is itself uncertain (:mod:`ompl_slip.online_estimator`), the slip
  amplitudes a1 and b1 (relative: a1' = a1 (1 + e), the soil's looseness).

The realised risk factor is R(γ', δ', ω', m') + ε, ε ~ N(0, σ²) the paper's model error, and the
constraint is its CVaR at level α below 1.

The risk under it: a box with a fold allowance
----------------------------------------------
With ``k = k(α) = 2 φ(Φ⁻¹((1 + α) / 2)) / (1 - α)`` (the CVaR at level α of |Z|, Z standard
normal: 1.554 at α = 0.7), the package's risk is

    ρ_u = max R over the box  γ ± k σ_γ,  δ ± k σ_δ,  ω (1 ± k σ_ω),  m ± k σ_m
          + σ φ(Φ⁻¹(α)) / (1 - α)                      (Eq. 13's model term, unchanged)
          + Δ_β on the slip angle only (below).

Why this bounds the CVaR: CVaR is subadditive, so CVaR(R(θ') + ε) <= CVaR(R(θ')) + CVaR(ε), the
second term being Eq. 13's. For the first: where R is affine in the errors, R = R0 + Σ g_i e_i,
CVaR_α = R0 + c(α) ||g σ||₂ <= R0 + c(α) Σ |g_i| σ_i, the box at c(α) = φ(Φ⁻¹(α)) / (1 - α);
where R folds (|.| of an affine function: the risk factors' own |s|, |β|, or β's heading factor
|sin δ| on the fall line), the CVaR of |g e| is k(α) |g| σ, the box at k(α) >= c(α). Curvature
(tan(a2 γ), exp(-a4 k_m), tanh) is covered by the slack of the first line (an L1 box for an L2
spread, plus σ added to the inputs' spread rather than in quadrature), measured, not proven: the
table in docs/uncertainty.md compares ρ_u with a Monte-Carlo CVaR of 10⁵ draws over the model's
domain and the validated sigmas (:data:`VALIDATED`), and ``tests/test_uncertainty.py`` repeats a
grid of it.

The one place a box misses is a fold with an offset: on the fall line β = b5 + G |sin e| with G
and b5 of opposite signs, |β| dips to 0 and rises again (a W in e), and its CVaR exceeds the box
by up to 0.123 |G| σ_δ (all α; a 1-d scan in docs) and never by more than 2 |b5|. ``Δ_β =
min(2 |b5|, FOLD |G|max σ_δ) / β_th`` with |G|max the largest |B| tanh(b3 ω) in the domain is
added to the slip angle's bias when a heading error is declared.

What the box is, for the checker: the cell's ground set (:attr:`~ompl_slip.Terrain.slope_sets`)
widened by k σ_γ in slope (a cell within k σ_γ of level takes every azimuth: a negative slope is
the opposite azimuth's positive one) and by k σ_δ in azimuth, and the amplitudes A, B scaled by
the mass and speed factors' range (:func:`amplitude_factors`; a cell whose widened slopes leave
the slip model's domain is not traversable, as one beyond it is without errors; tanh is concave through 0, so
tanh(a ω (1 + e)) lies within (1 ± |e|) tanh(a ω)). The step check's proof then holds verbatim on
the widened sets (:mod:`ompl_slip.step_check`); the risk map and the lower bound read the same
widened sets (:func:`widened_terrain`) with the amplitudes at their largest (:func:`effective_models`); the verification evaluates the
box at each sample on the source plane (:func:`ompl_slip.riskmap.point_risks`).

With no error declared (``InputUncertainty()`` or None) nothing changes: every function here
returns its inputs, and every result is bit-identical to the exact-input package.

Pure numpy; nothing here imports OMPL.
"""

from __future__ import annotations

import copy
import hashlib
import math
from dataclasses import dataclass, replace
from statistics import NormalDist
from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.risk import RiskModel
from ompl_slip.slip_model import SlipModel
from ompl_slip.validation import check_finite

__all__ = ["FOLD", "MAX_SIGMA", "VALIDATED", "InputUncertainty", "amplitude_factors", "as_uncertainty", "box_width",
           "effective_models", "fold_bias", "table_inputs", "uncertain_inputs", "widened_sets", "widened_terrain"]

#: Largest CVaR excess of |b + g |Z|| over its box, in units of |g| σ (a 1-d scan over b / g and
#: α in docs/uncertainty.md gave 0.1231), rounded up.
FOLD = 0.125
#: The sigmas the Monte-Carlo agreement was measured over (docs/uncertainty.md): slope deg,
#: heading deg, mass kg, speed (relative), the risk levels and the least model error (Eq. 13's
#: sigma). Values beyond are accepted with a logged warning (:meth:`InputUncertainty.outside_validated`).
VALIDATED = {"slope_deg": 3.0, "heading_deg": 5.0, "mass_kg": 20.0, "speed": 0.1, "alpha": (0.05, 0.95),
             "model_sigma": 0.05}

_N = NormalDist()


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
        raise ParameterError(f"{name} must be at most {limit:g}{unit} (ompl_slip.uncertainty.MAX_SIGMA), got {v:g}")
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
                                     f"(ompl_slip.uncertainty.MAX_SIGMA), got {float(arr[finite].max()):g}")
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


def fold_bias(unc: InputUncertainty, k: float, slip_model: SlipModel, mass: float, beta_th: float) -> float:
    """Δ_β of the module docstring (0 without a heading error)."""
    if unc.heading <= 0.0:
        return 0.0
    b = slip_model.b
    k_lo = max(mass - k * unc.mass, 0.0) / slip_model.reference_mass
    k_hi = (mass + k * unc.mass) / slip_model.reference_mass
    g_max = abs(b[0] * math.tan(b[1] * slip_model.max_slope)) * max(math.exp(-b[3] * k_lo), math.exp(-b[3] * k_hi))
    g_max *= (1.0 + k * unc.speed) * (1.0 + k * unc.angle_scale)   # tanh(b3 ω) <= 1; the speed and b1 boxes
    return min(2.0 * abs(b[4]), FOLD * g_max * math.radians(unc.heading)) / beta_th


def effective_models(unc: InputUncertainty, slip_model: SlipModel, risk: RiskModel, mass: float) -> tuple[SlipModel, RiskModel]:
    """The slip model with its amplitudes at the box's largest (a1, b1 scaled) and the risk model
    with Δ_β in its slip-angle bias (σ_β raised by Δ_β / c(α)): what the risk map and the lower
    bound evaluate on :func:`widened_terrain`. The step check uses the whole amplitude range."""
    k = box_width(risk.alpha)
    (_, fa), (_, fb) = amplitude_factors(unc, k, slip_model)
    a = (slip_model.a[0] * fa,) + tuple(slip_model.a[1:])
    b = (slip_model.b[0] * fb,) + tuple(slip_model.b[1:])
    model = replace(slip_model, a=a, b=b)
    extra = fold_bias(unc, k, slip_model, mass, risk.beta_th)
    out = risk if extra == 0.0 else replace(risk, sigma_beta=risk.sigma_beta + extra / risk.cvar_coefficient)
    return model, out


def widened_terrain(terrain, unc: InputUncertainty, alpha: float):
    """A view of ``terrain`` whose :attr:`~ompl_slip.Terrain.slope_sets` are widened by the box at
    level ``alpha`` (everything else shared, read-only); kept on the terrain, two views at most.
    ``terrain`` itself when neither a slope nor a heading error is declared."""
    if not (unc.heading > 0.0 or (np.nanmax(unc.slope, initial=0.0) if np.ndim(unc.slope) else unc.slope) > 0.0):
        return terrain                     # only the amplitudes are uncertain: the sets stay
    views = terrain.__dict__.setdefault("_uncertain_views", {})
    key = (unc.key()[:2], float(alpha))
    if key not in views:
        view = copy.copy(terrain)
        view.__dict__.pop("_lower_bounds", None)
        view.__dict__.pop("_uncertain_views", None)
        view._slope_sets = widened_sets(terrain.slope_sets, unc, box_width(alpha))
        view._ground_sets = widened_sets(terrain.ground_sets, unc, box_width(alpha))
        while len(views) >= 2:
            views.pop(next(iter(views)))
        views[key] = view
    return views[key]


def table_inputs(terrain, slip_model: SlipModel, risk: RiskModel, mass: float, uncertainty: Any):
    """(slope_sets, amplitude_factors, bias_beta) of :func:`ompl_slip.risk_table.build_risk_table` for the
    step check: the widened ground sets (:attr:`~ompl_slip.Terrain.ground_sets`, each part), the amplitudes' whole range and Δ_β in the bias (the terrain's own
    sets, None and Eq. 13's bias without declared errors)."""
    unc = as_uncertainty(uncertainty)
    if unc is None:
        return terrain.ground_sets, None, risk.slip_angle_bias
    return (widened_terrain(terrain, unc, risk.alpha).ground_sets, amplitude_factors(unc, box_width(risk.alpha), slip_model),
            effective_models(unc, slip_model, risk, mass)[1].slip_angle_bias)


def uncertain_inputs(terrain, rover, slip_model: SlipModel, risk: RiskModel, uncertainty: Any):
    """(terrain, slip_model, risk) as the risk map and the lower bound evaluate them: the widened
    view and the effective models under declared errors, the inputs themselves without."""
    unc = as_uncertainty(uncertainty)
    if unc is None:
        return terrain, slip_model, risk
    unc.check_raster(terrain.shape, terrain.mask)
    model, eff = effective_models(unc, slip_model, risk, rover.mass)
    return widened_terrain(terrain, unc, risk.alpha), model, eff
