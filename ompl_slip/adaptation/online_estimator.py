"""Online estimation of the slip model from telemetry: learn the soil while driving.

The paper leaves online adaptation as future work ("given the large parameter space, a
substantial challenge"). Eqs. 3-4 are affine in (a1, a5) and in (b1, b5) once a2-a4 and b2-b4 are
held (as :mod:`ompl_slip.models.fitting` uses for its start point)::

    s    = a1 phi_s + a5,    phi_s = tan(a2 gamma) cos(psi) tanh(a3 omega) exp(-a4 k_m)
    beta = b1 phi_b + b5,    phi_b = tan(b2 gamma) sin(psi) tanh(b3 omega) exp(-b4 k_m)

so each pair has a closed-form Bayesian (Gaussian) posterior: the prior is the current model with
a declared standard deviation per parameter (:class:`Prior`), each accepted observation a rank-one
update of a 2 x 2 covariance (recursive least squares; microseconds). The noise variance is the
model error of Eq. 13 (sigma x threshold) plus the measurement noise.

Its uncertainty feeds the risk (:meth:`OnlineSlipEstimator.uncertainty`, :meth:`risk`): the
amplitudes' relative standard errors become :class:`~ompl_slip.safety.uncertainty.InputUncertainty`'s
``slip_scale``/``angle_scale``; the drive judges them as a worst case (:func:`~ompl_slip.adaptation.drive.worst_soil`: A and B at 1 + k sigma, the soil being one fixed unknown; state dependent,
nothing on level ground, where phi = 0), the offsets' standard errors are added to Eq. 13's sigma
in quadrature. A model that has seen little data is so treated as less certain.

**A time-uniform bound on the amplitudes** (:class:`ConfidenceSequence`, the drive's default): the
posterior's box (1 + k sigma, a 94 % one-sided interval at each instant) is crossed now and then
by an estimate that moves with every observation. :meth:`OnlineSlipEstimator.amplitude_bounds` is
instead the prior-posterior-ratio confidence sequence of each pair: with a Gaussian mixture
N(m0, M^-1) over (p1, p5), the mixture's likelihood ratio against any fixed true (p1, p5) is a
nonnegative martingale with mean 1, so by Ville's inequality the set where it stays below 2/delta
holds the truth at *every* update at once with probability at least 1 - delta/2 (per pair; delta
for both). The set is the ellipsoid centred on the data's least-squares estimate (the prior's pull
left out), with G = sum h h^T / r the data's precision, P = M + G, mu = P^-1 (M m0 + g)::

    (theta - G^-1 g)^T G (theta - G^-1 g) <= 2 log(2/delta) + log(det P / det M) - mu^T P mu + m0^T M m0 + g^T G^-1 g

Its largest |p1| is a valid bound at every update, so the running minimum is too: the bound only
ever narrows. Before the data bound p1 (on level ground, or b1 along the fall line) it is the
prior's box, |p1| (1 + k(alpha) x the prior's sd): the assumption the first plan rests on, kept
while it is tighter than the sequence and dropped when the sequence's running smallest |p1|
exceeds it (the data refute it: a soil looser than the box).

Bad telemetry is rejected with a logged reason and never reaches the estimate: a non-finite value,
a slope outside the model's domain, a stuck or spinning wheel (|s| >= ``stuck_slip``, default 0.9:
outside the model's regime), a standstill (omega = 0 carries no information on a1, b1 and the
offsets are better left to the prior), and an innovation beyond ``gate`` predicted standard
deviations (an outlier).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.models.risk import RiskModel
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.safety.uncertainty import InputUncertainty, box_width
from ompl_slip.validation import check_nonnegative, check_positive

__all__ = ["ConfidenceSequence", "Prior", "OnlineSlipEstimator"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Prior:
    """Standard deviations of the prior on (a1, a5) and (b1, b5).

    Attributes
    ----------
    amplitude : float, 1
        Of a1 and b1, relative to their prior values (default 0.3: the soil may be 30 % looser
        or firmer than the pre-mission fit).
    offset_s : float, 1
        Of a5 (default 0.01).
    offset_beta : float, rad
        Of b5 (default 0.01).
    """

    amplitude: float = 0.3
    offset_s: float = 0.01
    offset_beta: float = 0.01

    def __post_init__(self) -> None:
        for name in ("amplitude", "offset_s", "offset_beta"):
            object.__setattr__(self, name, check_nonnegative(f"prior {name}", getattr(self, name)))


@dataclass(frozen=True)
class ConfidenceSequence:
    """The time-uniform bound on the amplitudes (module docstring).

    Attributes
    ----------
    delta : float, 1
        Probability that either true amplitude ever leaves its bound during the whole drive
        (0.05; split equally between (a1, a5) and (b1, b5)).
    amplitude : float, 1
        The mixture's standard deviation of a1 and b1, relative to the prior's values (0.1: the
        width the data reach within a minute on a slope; any width is valid, this one keeps the
        bound narrow).
    offset : float, 1 and rad
        The mixture's standard deviation of a5 and b5 (0.003).
    """

    delta: float = 0.05
    amplitude: float = 0.1
    offset: float = 0.003

    def __post_init__(self) -> None:
        if not 0.0 < check_positive("confidence delta", self.delta) < 1.0:
            raise ParameterError(f"confidence delta must be in (0, 1), got {self.delta!r}")
        check_positive("confidence amplitude", self.amplitude)
        check_positive("confidence offset", self.offset)


class _Pair:
    """Gaussian posterior of (p1, p5) in y = p1 phi + p5 + noise, and the confidence sequence's
    running bounds on |p1| (:attr:`bound`)."""

    def __init__(self, p1: float, p5: float, sd1: float, sd5: float, noise_var: float,
                 cap: float = math.inf, sequence: "ConfidenceSequence | None" = None) -> None:
        self.theta = np.array([p1, p5], dtype=float)
        self.cov = np.diag([max(sd1, 1e-12) ** 2, max(sd5, 1e-12) ** 2])
        self.noise = noise_var
        self.data = np.zeros((2, 2))        # G = sum h h^T / noise
        self.moment = np.zeros(2)           # g = sum h y / noise
        self.cap = cap                      # the prior's box: an assumption the data may refute
        self.upper, self.lower = math.inf, 0.0   # running min / max of the sets' largest / smallest |p1|
        self.sequence = sequence
        if sequence is not None:
            self.m0 = (float(p1), float(p5))            # the mixture N(m0, M^-1), M diagonal
            self.mix_diag = (1.0 / (sequence.amplitude * max(abs(p1), 1e-12)) ** 2, 1.0 / sequence.offset ** 2)
            self.log_alpha = 2.0 * math.log(2.0 / sequence.delta)

    @property
    def bound(self) -> float:
        """The bound on |p1|: the prior's box (``cap``) while the data leave it unbounded or
        looser, the sequence's running minimum where tighter; the sequence's alone once its
        running lower end exceeds the box (the data refute the box's assumption)."""
        return self.upper if self.lower > self.cap else min(self.cap, self.upper)

    def sequence_interval(self) -> tuple[float, float]:
        """The smallest and largest |p1| in the confidence sequence's set now ((0, inf) while
        the data leave p1 unbounded; NaNs when the set is empty: the data contradict the model)."""
        (g00, g01), (_, g11) = self.data.tolist()      # 2 x 2 in scalars: microseconds per update
        v0, v1 = self.moment.tolist()
        det = g00 * g11 - g01 * g01
        if not det > 1e-9 * max(g00 * g11, 1e-300):
            return 0.0, math.inf
        m1, m2 = self.mix_diag
        c0, c1 = self.m0
        p00, p11 = m1 + g00, m2 + g11
        det_p = p00 * p11 - g01 * g01
        r0, r1 = m1 * c0 + v0, m2 * c1 + v1                          # P mu = M m0 + g
        mu_p_mu = (r0 * (p11 * r0 - g01 * r1) + r1 * (p00 * r1 - g01 * r0)) / det_p
        ls0, ls1 = (g11 * v0 - g01 * v1) / det, (g00 * v1 - g01 * v0) / det   # G^-1 g
        r2 = (self.log_alpha + math.log(det_p / (m1 * m2)) - mu_p_mu + m1 * c0 * c0 + m2 * c1 * c1
              + ls0 * v0 + ls1 * v1)
        if r2 < 0.0:
            return math.nan, math.nan
        half = math.sqrt(r2 * g11 / det)                             # sqrt(r2 (G^-1)_11)
        return max(0.0, abs(ls0) - half), abs(ls0) + half

    def innovation(self, phi: float, y: float) -> tuple[float, float]:
        h = np.array([phi, 1.0])
        return y - float(h @ self.theta), math.sqrt(float(h @ self.cov @ h) + self.noise)

    def update(self, phi: float, y: float) -> None:
        h = np.array([phi, 1.0])
        ph = self.cov @ h
        gain = ph / (float(h @ ph) + self.noise)
        self.theta = self.theta + gain * (y - float(h @ self.theta))
        self.cov = self.cov - np.outer(gain, ph)
        self.cov = 0.5 * (self.cov + self.cov.T)
        if self.sequence is not None:
            self.data += np.outer(h, h) / self.noise
            self.moment += h * (y / self.noise)
            low, high = self.sequence_interval()
            if high != high:
                logger.warning("the confidence sequence's set is empty: the telemetry contradicts the model's form")
            else:
                self.upper, self.lower = min(self.upper, high), max(self.lower, low)

    @property
    def sd(self) -> tuple[float, float]:
        return float(math.sqrt(max(self.cov[0, 0], 0.0))), float(math.sqrt(max(self.cov[1, 1], 0.0)))


class OnlineSlipEstimator:
    """Bayesian online estimate of a1, a5, b1, b5 (module docstring).

    Parameters
    ----------
    model : SlipModel
        The prior mean (Table 2 or a fitted model); a2-a4, b2-b4 are held.
    risk : RiskModel
        Its sigmas and thresholds set the model-error part of the noise.
    prior : Prior, optional
    measurement_noise : (float, float)
        Standard deviations of the measured slip ratio and slip angle (rad).
    gate : float
        Innovations beyond this many predicted standard deviations are rejected.
    stuck_slip : float
        |s| at or above this is a stuck or spinning wheel, rejected.
    sequence : ConfidenceSequence, optional
        Keep the time-uniform bound on the amplitudes (:meth:`amplitude_bounds`); None: not kept.
    """

    def __init__(self, model: SlipModel, risk: RiskModel | None = None, prior: Prior | None = None, *,
                 measurement_noise: tuple[float, float] = (0.01, 0.01), gate: float = 6.0,
                 stuck_slip: float = 0.9, sequence: ConfidenceSequence | None = None) -> None:
        if not isinstance(model, SlipModel):
            raise ParameterError(f"model must be an ompl_slip.SlipModel, got {type(model).__name__}")
        self.prior_model = model
        self.base_risk = risk if risk is not None else RiskModel()
        self.prior = prior if prior is not None else Prior()
        self.gate = check_positive("gate", gate)
        self.stuck_slip = check_positive("stuck_slip", stuck_slip)
        ms, mb = (check_nonnegative("measurement_noise", v) for v in measurement_noise)
        r = self.base_risk
        noise_s = (r.sigma_s * min(r.s_th_up, r.s_th_low)) ** 2 + ms ** 2
        noise_b = (r.sigma_beta * r.beta_th) ** 2 + mb ** 2
        a, b = model.a, model.b
        p = self.prior
        if sequence is not None and not isinstance(sequence, ConfidenceSequence):
            raise ParameterError(f"sequence must be a ConfidenceSequence or None, got {type(sequence).__name__}")
        self.sequence = sequence
        widen = 1.0 + box_width(self.base_risk.alpha) * p.amplitude     # the prior's box: the cap
        self._s = _Pair(a[0], a[4], p.amplitude * abs(a[0]), p.offset_s, noise_s, widen * abs(a[0]), sequence)
        self._b = _Pair(b[0], b[4], p.amplitude * abs(b[0]), p.offset_beta, noise_b, widen * abs(b[0]), sequence)
        self.accepted = 0
        self.rejected: dict[str, int] = {}

    # ------------------------------------------------------------------ data
    def _reject(self, reason: str) -> tuple[bool, str]:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        logger.info("telemetry rejected: %s", reason)
        return False, reason

    def update(self, tel: Any) -> tuple[bool, str]:
        """Take one observation (a :class:`~ompl_slip.adaptation.truth_world.Telemetry` or anything with
        slope, heading, omega, mass, slip_ratio, slip_angle): (accepted, reason)."""
        vals = (tel.slope, tel.heading, tel.omega, tel.mass, tel.slip_ratio, tel.slip_angle)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            return self._reject("non-finite telemetry")
        m = self.prior_model
        if abs(tel.slope) > m.max_slope:
            return self._reject("slope outside the model's domain")
        if abs(tel.slip_ratio) >= self.stuck_slip:
            return self._reject(f"|slip ratio| >= {self.stuck_slip:g}: a stuck or spinning wheel")
        if tel.omega <= 0.0 or tel.mass <= 0.0:
            return self._reject("standstill (no information on the amplitudes)")
        k_m = tel.mass / m.reference_mass
        a, b = m.a, m.b
        phi_s = math.tan(a[1] * tel.slope) * math.cos(tel.heading) * math.tanh(a[2] * tel.omega) * math.exp(-a[3] * k_m)
        phi_b = math.tan(b[1] * tel.slope) * math.sin(tel.heading) * math.tanh(b[2] * tel.omega) * math.exp(-b[3] * k_m)
        for pair, phi, y, what in ((self._s, phi_s, tel.slip_ratio, "slip ratio"),
                                   (self._b, phi_b, tel.slip_angle, "slip angle")):
            nu, sd = pair.innovation(phi, y)
            if abs(nu) > self.gate * sd:
                return self._reject(f"{what} innovation {nu:+.3g} beyond {self.gate:g} predicted sd ({sd:.3g})")
        self._s.update(phi_s, tel.slip_ratio)
        self._b.update(phi_b, tel.slip_angle)
        self.accepted += 1
        return True, "accepted"

    # ------------------------------------------------------------------ the estimate
    @property
    def parameters(self) -> dict[str, float]:
        """Posterior means and standard deviations of a1, a5, b1, b5."""
        (a1, a5), (b1, b5) = self._s.theta, self._b.theta
        (sa1, sa5), (sb1, sb5) = self._s.sd, self._b.sd
        return {"a1": float(a1), "a5": float(a5), "b1": float(b1), "b5": float(b5),
                "sd_a1": sa1, "sd_a5": sa5, "sd_b1": sb1, "sd_b5": sb5}

    @property
    def model(self) -> SlipModel:
        """The posterior-mean model (a2-a4, b2-b4 of the prior)."""
        p = self.parameters
        m = self.prior_model
        return replace(m, a=(p["a1"],) + tuple(m.a[1:4]) + (p["a5"],), b=(p["b1"],) + tuple(m.b[1:4]) + (p["b5"],))

    def amplitude_bounds(self) -> tuple[float, float]:
        """|a1|, |b1| the confidence sequence bounds at every update at once (module docstring): the
        running minimum of its sets' largest amplitudes, at most the prior's box unless the data
        refute that. Without a ``sequence`` the prior's box."""
        return float(self._s.bound), float(self._b.bound)

    def sequence_intervals(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The smallest and largest |a1| and |b1| in the confidence sequence's sets at this update
        (before the running minimum and the prior's box; (0, inf) while the data leave one
        unbounded)."""
        if self.sequence is None:
            raise ParameterError("sequence_intervals: the estimator keeps no confidence sequence (sequence=None)")
        return self._s.sequence_interval(), self._b.sequence_interval()

    def bounded_model(self) -> SlipModel:
        """The posterior-mean model with a1, b1 at their :meth:`amplitude_bounds` (signs of the
        prior), never below the posterior means: the worst soil the bound allows wherever a risk
        can reach 1 (:func:`~ompl_slip.adaptation.drive.worst_soil`). The offsets are the
        posterior's, fitted together with its amplitudes; where the prior's box caps an amplitude
        below its posterior mean, the capped amplitude with those offsets would predict less slip
        than the data show (a drive with no plan margin reached a true risk of 1.004 so: RESULTS.md,
        issue 29.3), so the mean is kept there."""
        m, (ua, ub) = self.model, self.amplitude_bounds()
        ua, ub = max(ua, abs(m.a[0])), max(ub, abs(m.b[0]))
        return replace(m, a=(math.copysign(ua, m.a[0]),) + tuple(m.a[1:]), b=(math.copysign(ub, m.b[0]),) + tuple(m.b[1:]))

    def uncertainty(self) -> InputUncertainty:
        """The amplitudes' relative standard errors as the checker's box (module docstring)."""
        p = self.parameters
        return InputUncertainty(slip_scale=p["sd_a1"] / max(abs(p["a1"]), 1e-12),
                                angle_scale=p["sd_b1"] / max(abs(p["b1"]), 1e-12))

    def risk(self) -> RiskModel:
        """Eq. 13's sigmas with the offsets' standard errors added in quadrature (in risk-factor units)."""
        r, p = self.base_risk, self.parameters
        return replace(r, sigma_s=math.hypot(r.sigma_s, p["sd_a5"] / min(r.s_th_up, r.s_th_low)),
                       sigma_beta=math.hypot(r.sigma_beta, p["sd_b5"] / r.beta_th))
