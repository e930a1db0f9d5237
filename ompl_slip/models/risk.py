"""Traversability risk of Nishishita & Ishigami (2025), Eqs. 11-13.

Risk factors (Eqs. 11-12)::

    R_s = |s / s_th,up|   if s >= 0
          |s / s_th,low|  if s <  0
    R_β = |β / β_th|

Each is taken as a Gaussian N(R, σ²) and turned into a risk metric by its CVaR at level α,
in closed form (Eq. 13)::

    ρ(R) = R + σ·φ(Φ⁻¹(α)) / (1 - α)

A state is traversable when ρ(R_s) < 1 and ρ(R_β) < 1.

The pure functions take floats or arrays; :class:`RiskModel` holds the Table 3 parameters,
precomputes the CVaR bias σ·φ(Φ⁻¹(α))/(1 - α) once, at construction, and so costs a compare, a
multiply and an add per call.

Readings of Table 3 that this module makes (documented in the README):

- Table 3 prints s_th,low = -0.1, while Eq. 11 divides by it inside |...| and the text requires
  s_th,low > 0: we take the magnitude, ``s_th_low=0.1``. A negative value is an error.
- Table 3 labels σ_s = σ_β = 0.1 a "variance": we use 0.1 as the standard deviation σ in Eq. 13.
  The other reading (variance 0.1, σ = sqrt(0.1) ≈ 0.316) is ``RiskModel(sigma_s=0.316,
  sigma_beta=0.316)``.
- α lies in the open interval (0, 1). The paper prints (0, 1], but at α = 1 the CVaR of a Gaussian
  is its supremum, +∞ (φ(Φ⁻¹(1)) / 0): nothing would ever be traversable.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import attrgetter
from statistics import NormalDist
from typing import Any, Union

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.models.slip_model import _SCALAR_TYPES, _as_float_array, _unwrap
from ompl_slip.validation import check_finite

__all__ = [
    "DEFAULT_ALPHA",
    "RiskModel",
    "cvar_coefficient",
    "cvar_gaussian",
    "slip_angle_risk_factor",
    "slip_ratio_risk_factor",
]

ArrayLike = Union[float, np.ndarray]

#: Default risk level α: the value of the paper's Fig. 12.
DEFAULT_ALPHA: float = 0.7

_STD_NORMAL = NormalDist()


def _check_alpha(alpha: Any, name: str = "alpha") -> np.ndarray:
    arr = np.asarray(alpha, dtype=float)
    bad = ~((arr > 0.0) & (arr < 1.0))
    if bad.any():
        got = float(np.atleast_1d(arr)[np.atleast_1d(bad)][0])
        raise ParameterError(
            f"{name} must lie in the open interval (0, 1) (alpha = 1 makes the Gaussian CVaR "
            f"infinite), got {got!r}")
    return arr


def cvar_coefficient(alpha: ArrayLike) -> ArrayLike:
    """φ(Φ⁻¹(α)) / (1 - α): the CVaR of a standard normal at level α (Eq. 13 with μ=0, σ=1).

    Φ⁻¹ is the standard library's :class:`statistics.NormalDist` (Wichura's AS 241, ~1e-16
    relative), not ``scipy.stats.norm``: same values, without the seconds scipy.stats takes to
    import in a command-line run. Still a few microseconds per value: compute it once and keep it,
    as RiskModel does.

    Parameters
    ----------
    alpha : float or array, 1
        Risk level in the open interval (0, 1).

    Returns
    -------
    float or array, 1
        Positive for every α in (0, 1), and increasing in α.
    """
    arr = _check_alpha(alpha)
    out = np.array([_STD_NORMAL.pdf(_STD_NORMAL.inv_cdf(a)) / (1.0 - a) for a in arr.flat])
    return _unwrap(out.reshape(arr.shape))


def cvar_gaussian(mean: ArrayLike, sigma: ArrayLike, alpha: ArrayLike) -> ArrayLike:
    """CVaR at level α of a Gaussian N(mean, sigma²), Eq. 13: mean + sigma·φ(Φ⁻¹(α))/(1 - α).

    Parameters
    ----------
    mean : float or array
        μ of the Gaussian (a risk factor R).
    sigma : float or array
        Standard deviation σ >= 0.
    alpha : float or array, 1
        Risk level in (0, 1).

    Returns
    -------
    float or array
        Broadcast over the inputs. Not for per-query use (Φ⁻¹ per call): use RiskModel.
    """
    sig = _as_float_array("sigma", sigma)
    if (sig < 0.0).any() or not np.isfinite(sig).all():
        raise ParameterError(f"sigma must be finite and >= 0, got {sigma!r}")
    mu = _as_float_array("mean", mean)
    return _unwrap(np.asarray(mu + sig * np.asarray(cvar_coefficient(alpha))))


def slip_ratio_risk_factor(s: ArrayLike, s_th_up: float, s_th_low: float) -> ArrayLike:
    """Risk factor R_s of Eq. 11: |s / s_th_up| for s >= 0, |s / s_th_low| for s < 0.

    Parameters
    ----------
    s : float or array, 1
        Slip ratio.
    s_th_up, s_th_low : float, 1
        Upper and lower thresholds, both > 0 (s_th_low is the magnitude). Not validated here.

    Returns
    -------
    float or array, 1
    """
    if type(s) in _SCALAR_TYPES:
        return s / s_th_up if s >= 0.0 else -s / s_th_low
    arr = np.asarray(s, dtype=float)
    return _unwrap(np.where(arr >= 0.0, arr / s_th_up, -arr / s_th_low))


def slip_angle_risk_factor(beta: ArrayLike, beta_th: float) -> ArrayLike:
    """Risk factor R_β of Eq. 12: |β / β_th|.

    Parameters
    ----------
    beta : float or array, rad
        Slip angle.
    beta_th : float, rad
        Threshold > 0. Not validated here.

    Returns
    -------
    float or array, 1
    """
    if type(beta) in _SCALAR_TYPES:
        return abs(beta) / beta_th
    return _unwrap(np.abs(np.asarray(beta, dtype=float)) / beta_th)


@dataclass(frozen=True)
class RiskModel:
    """Traversability assessment of Eqs. 11-13 with the Table 3 defaults.

    Parameters
    ----------
    alpha : float, 1
        CVaR risk level in the open interval (0, 1); larger is more conservative. Default 0.7
        (the paper's Fig. 12). α = 1 is excluded: the Gaussian CVaR is infinite there.
    s_th_up : float, 1
        Upper slip-ratio threshold s_th,up > 0 (Table 3: 0.1).
    s_th_low : float, 1
        MAGNITUDE of the lower slip-ratio threshold, > 0. Table 3 prints -0.1; Eq. 11 needs the
        magnitude, so the default is 0.1 and a negative value is an error.
    sigma_s : float, 1
        Standard deviation σ_s >= 0 of the slip-ratio risk factor. Table 3 calls 0.1 a
        "variance"; we read it as the standard deviation (the other reading is σ ≈ 0.316).
    beta_th : float, rad
        Slip-angle threshold β_th > 0 (Table 3: 0.1).
    sigma_beta : float, 1
        Standard deviation σ_β >= 0 of the slip-angle risk factor (same reading as sigma_s).

    Notes
    -----
    ρ(R_s) = R_s + :attr:`slip_ratio_bias` and ρ(R_β) = R_β + :attr:`slip_angle_bias`, the biases
    being σ·φ(Φ⁻¹(α))/(1 - α), computed once here. Scalar inputs cost a compare, a multiply and an
    add; arrays broadcast.
    """

    alpha: float = DEFAULT_ALPHA
    s_th_up: float = 0.1
    s_th_low: float = 0.1
    sigma_s: float = 0.1
    beta_th: float = 0.1
    sigma_beta: float = 0.1
    _coef: float = field(init=False, repr=False, compare=False)
    _inv_up: float = field(init=False, repr=False, compare=False)
    _inv_low: float = field(init=False, repr=False, compare=False)
    _inv_beta: float = field(init=False, repr=False, compare=False)
    _bias_s: float = field(init=False, repr=False, compare=False)
    _bias_beta: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        alpha = check_finite("alpha", self.alpha)
        _check_alpha(alpha)
        values = {"alpha": alpha}
        for name in ("s_th_up", "s_th_low", "beta_th"):
            v = check_finite(name, getattr(self, name))
            if v <= 0.0:
                hint = ""
                if name == "s_th_low" and v < 0.0:
                    hint = (f"; pass the magnitude of the lower threshold (Table 3's s_th,low = "
                            f"-0.1 is s_th_low=0.1), e.g. s_th_low={-v!r}")
                raise ParameterError(f"{name} must be > 0, got {v!r}{hint}")
            values[name] = v
        for name in ("sigma_s", "sigma_beta"):
            v = check_finite(name, getattr(self, name))
            if v < 0.0:
                raise ParameterError(f"{name} must be >= 0 (a standard deviation), got {v!r}")
            values[name] = v
        for name, v in values.items():
            object.__setattr__(self, name, v)
        coef = float(cvar_coefficient(alpha))
        object.__setattr__(self, "_coef", coef)
        object.__setattr__(self, "_inv_up", 1.0 / values["s_th_up"])
        object.__setattr__(self, "_inv_low", 1.0 / values["s_th_low"])
        object.__setattr__(self, "_inv_beta", 1.0 / values["beta_th"])
        object.__setattr__(self, "_bias_s", values["sigma_s"] * coef)
        object.__setattr__(self, "_bias_beta", values["sigma_beta"] * coef)

    # ---- precomputed terms (the OMPL glue precomputes with these) -----------------------

    cvar_coefficient = property(attrgetter("_coef"), doc="φ(Φ⁻¹(α)) / (1 - α) at this model's α.")
    slip_ratio_bias = property(attrgetter("_bias_s"),
                               doc="σ_s·φ(Φ⁻¹(α))/(1 - α): ρ(R_s) - R_s, the same for every state.")
    slip_angle_bias = property(attrgetter("_bias_beta"),
                               doc="σ_β·φ(Φ⁻¹(α))/(1 - α): ρ(R_β) - R_β, the same for every state.")

    # ---- evaluation ---------------------------------------------------------------------

    def slip_ratio_risk(self, s: ArrayLike) -> ArrayLike:
        """ρ(R_s), the CVaR of the slip-ratio risk factor (Eqs. 11, 13).

        Parameters
        ----------
        s : float or array, 1
            Slip ratio. NaN raises ParameterError; ±inf gives +inf (not traversable).

        Returns
        -------
        float or array, 1
        """
        if type(s) in _SCALAR_TYPES:
            if s >= 0.0:
                return s * self._inv_up + self._bias_s
            if s < 0.0:
                return -s * self._inv_low + self._bias_s
            raise ParameterError("s (slip ratio) is NaN; expected a real number")
        arr = _as_float_array("s (slip ratio)", s)
        return _unwrap(np.where(arr >= 0.0, arr * self._inv_up, -arr * self._inv_low) + self._bias_s)

    def slip_angle_risk(self, beta: ArrayLike) -> ArrayLike:
        """ρ(R_β), the CVaR of the slip-angle risk factor (Eqs. 12, 13).

        Parameters
        ----------
        beta : float or array, rad
            Slip angle. NaN raises ParameterError.

        Returns
        -------
        float or array, 1
        """
        if type(beta) in _SCALAR_TYPES:
            if beta == beta:
                return abs(beta) * self._inv_beta + self._bias_beta
            raise ParameterError("beta (slip angle) is NaN; expected a real number")
        arr = _as_float_array("beta (slip angle)", beta)
        return _unwrap(np.abs(arr) * self._inv_beta + self._bias_beta)

    def risks(self, s: ArrayLike, beta: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
        """(ρ(R_s), ρ(R_β)) for slip ratio ``s`` and slip angle ``beta`` [rad]."""
        return self.slip_ratio_risk(s), self.slip_angle_risk(beta)

    def traversable(self, s: ArrayLike, beta: ArrayLike) -> Union[bool, np.ndarray]:
        """ρ(R_s) < 1 and ρ(R_β) < 1 (Algorithm 1, line 9).

        Parameters
        ----------
        s : float or array, 1
            Slip ratio.
        beta : float or array, rad
            Slip angle.

        Returns
        -------
        bool or bool array
            A Python bool when both inputs are scalars.
        """
        if type(s) in _SCALAR_TYPES and type(beta) in _SCALAR_TYPES and beta == beta:
            # Same arithmetic as slip_ratio_risk / slip_angle_risk, inlined for the OMPL callback.
            if s >= 0.0:
                rho_s = s * self._inv_up + self._bias_s
            elif s < 0.0:
                rho_s = -s * self._inv_low + self._bias_s
            else:
                raise ParameterError("s (slip ratio) is NaN; expected a real number")
            # (numpy scalars compare to numpy bools: the conditional returns Python's)
            ok = rho_s < 1.0 and abs(beta) * self._inv_beta + self._bias_beta < 1.0
            return True if ok else False
        rho_s = self.slip_ratio_risk(s)
        rho_b = self.slip_angle_risk(beta)
        out = (np.asarray(rho_s) < 1.0) & (np.asarray(rho_b) < 1.0)
        return bool(out) if out.ndim == 0 else out
