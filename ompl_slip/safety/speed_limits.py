"""Speed limits: what the slip and risk models allow on a plane, as pure array math.

The computations behind the risk map (:mod:`ompl_slip.safety.riskmap`), the steering's speed cap
and the lower bound, for the slip model (Eqs. 3-4) and the CVaR risk model (Eqs. 11-13) of
Nishishita & Ishigami (2025), on arrays of slopes at once:

- the top safe speed: the largest forward speed in [0, max_speed] at which some direction of
  travel keeps ρ(R_s) < 1 and ρ(R_β) < 1 (:func:`top_safe_omega`);
- a direction of travel achieving it (:func:`minimax_heading`);
- at one chosen speed, the directions of travel that are safe (:func:`safe_psi_intervals`),
  and the risks of a heading on a set of ground planes (:func:`set_risks`, :func:`point_risks`).

Pure numpy; nothing here imports OMPL or matplotlib.

The ground of a cell
--------------------
A cell stands for a set of ground planes (:attr:`Terrain.slope_sets`, :mod:`ompl_slip.ground`):
slopes in [γ_lo, γ_hi], uphill azimuths within hw of the centre of [az_lo, az_hi]. The map
reports what is safe for *all* of them, as the planner's checker requires: the speed limits below
are non-increasing in |A| and |B|, so the slope range's worst case is γ_hi (the map is computed
at γ_hi); for the azimuth, a heading δ from the centre is safe when every δ' within hw of it is.
Where hw > 0 the top safe speed is the worst case over the window of width 2 hw around the
one-plane best heading δ* (by the monotonicity of ω_s and ω_β below, the window's slowest speed
is min(ω_s, ω_β) at its ψ-ends on each branch it touches): a value never above the exact
worst-case top speed, which is the largest such window value over all δ; the safe bands shrink by
hw at each end that is not a mirror (ψ = 0) or a join of the two branches (ψ = π/2 on both).
On cells that hold one plane (hw = 0, γ_lo = γ_hi) all of this is the exact one-plane map.

The model, per cell
-------------------
With δ the direction of travel minus the cell's uphill azimuth, Table 1's convention (climbing
when |δ| <= π/2: γ = +γ_m, ψ = |δ|; descending otherwise: γ = -γ_m, ψ = π - |δ|) gives, on the
climbing (σ = +1) and descending (σ = -1) branch, ψ in [0, π/2]::

    s = σ A cos(ψ) tanh(a3 ω) + a5,      A = a1 tan(a2 γ_m) exp(-a4 k_m)
    β = σ B sin(ψ) tanh(b3 ω) + b5,      B = b1 tan(b2 γ_m) exp(-b4 k_m)

(:func:`ompl_slip.safety.risk_table.slip_amplitudes`). A cell enters only through γ_m, so the work is
done once per distinct slope value. The risks are safe when s lies in (-L, U) and |β| < Bt, with
U = s_th,up (1 - bias_s), L = s_th,low (1 - bias_s), Bt = β_th (1 - bias_β), the biases being
Eq. 13's σ φ(Φ⁻¹(α)) / (1 - α).

At standstill (ω = 0) every slip term vanishes: s = a5 and β = b5 on every cell and at every
heading. With the Table 2 and 3 values standstill is safe for any α below 1 - 4e-11
(ρ(R_s) = 0.335 + 0.1 φ(Φ⁻¹(α)) / (1 - α)). When it is safe, the safe speeds at one heading form an
interval [0, ω_lim(ψ)) (s and β are affine in tanh(a3 ω), tanh(b3 ω), monotone in ω), with

- ω_s(ψ), the limit from the slip ratio, non-decreasing in ψ (|cos ψ| falls), and
- ω_β(ψ), the limit from the slip angle, non-increasing in ψ,

both in closed form (an arctanh). The top safe speed of a branch is max_ψ min(ω_s, ω_β, ω_max),
found by bisection on ψ for the crossing ω_s = ω_β: the bracket [lo, hi] certifies the answer
lies in [max(ω_s(lo), ω_β(hi)), min(ω_s(hi), ω_β(lo))], and the bisection stops when that is
narrower than ``TOL.risk_map_speed`` (as a speed). The reported value is the lower end: never
above the exact supremum, at most the tolerance below it. When standstill is unsafe (terrain
independent) nothing is safe anywhere and the map is 0 on every cell with ground.

The best heading is the direction of travel that minimises max(ρ(R_s), ρ(R_β)) at the top safe
speed, found exactly among a finite set of candidates (both ends of each branch, the zeros of s
and β, and every crossing ρ(R_s) = ρ(R_β), solved in closed form as u cos ψ + w sin ψ = r).
Where the top speed is risk-limited this is the only heading at which that speed is reachable
(both risks equal 1 there: the "balanced angle" of the paper's Section 4.3); where the rover is
safe at max_speed it is the heading with the most margin at that speed. Headings mirrored about
the fall line (uphill ± δ) have the same risk: the counter-clockwise one, uphill + δ with δ in
[0, π], is reported, and among exact ties (within ``TOL.zero`` of risk) the one closest to uphill.

Safe bands at a speed are exact too: at fixed ω the slip-ratio condition is an interval of cos ψ
and the slip-angle condition an interval of sin ψ, so each branch's safe set is one interval of ψ,
[ψ_lo, ψ_hi] (``safe_psi``), and its mirror image. ``safe_heading_fraction`` is their total measure
over 2π; ``safe_headings`` evaluates the models on a grid of headings instead, as the planner's
checker judges a pose (:func:`set_risks`: Eqs. 3-4, 11-13 at the worst of the cell's ground set).
"""

from __future__ import annotations

import logging
import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ompl_slip.models.risk import RiskModel, slip_angle_risk_factor, slip_ratio_risk_factor
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.safety.risk_table import slip_amplitudes
from ompl_slip.safety.uncertainty import InputUncertainty, box_width, point_bound
from ompl_slip.terrain.raster import HALF_PI as _HALF_PI, TWO_PI as _TWO_PI
from ompl_slip.tolerances import TOL

__all__ = [
    "RiskLimits",
    "heading_omega_limits",
    "minimax_heading",
    "point_risks",
    "risk_limits",
    "safe_psi_intervals",
    "set_risks",
    "top_safe_omega",
]

log = logging.getLogger(__name__)

#: Branch signs: climbing (σ = +1, index 0) and descending (σ = -1, index 1).
_SIGMA = np.array([1.0, -1.0])
# Safety stop of the bisection (float64 halves [0, pi/2] to adjacent floats in ~55 steps).
_MAX_BISECTIONS = 200


# --------------------------------------------------------------------------------------------
# Parameters of the pure functions
# --------------------------------------------------------------------------------------------


class RiskLimits(NamedTuple):
    """The constants of the slip and risk models that the risk-map functions need.

    Build with :func:`risk_limits`.

    Attributes
    ----------
    a3, a5, b3, b5 : float
        Speed sensitivities (rad/s)⁻¹ and offsets of Eqs. 3-4 (b5 in rad).
    s_up, s_low : float, 1
        Safe slip ratios are -s_low < s < s_up: s_th,up (1 - bias_s) and s_th,low (1 - bias_s).
    beta_lim : float, rad
        Safe slip angles are |β| < beta_lim = β_th (1 - bias_β).
    s_th_up, s_th_low, beta_th : float
        Thresholds of Eqs. 11-12 (magnitudes; beta_th in rad).
    bias_s, bias_beta : float, 1
        CVaR terms of Eq. 13.
    """

    a3: float
    a5: float
    b3: float
    b5: float
    s_up: float
    s_low: float
    beta_lim: float
    s_th_up: float
    s_th_low: float
    beta_th: float
    bias_s: float
    bias_beta: float

    @property
    def standstill_safe(self) -> bool:
        """Whether ω = 0 (s = a5, β = b5 everywhere) is safe: -s_low < a5 < s_up and
        |b5| < beta_lim."""
        return bool(-self.s_low < self.a5 < self.s_up and abs(self.b5) < self.beta_lim)


def risk_limits(slip_model: SlipModel, risk: RiskModel) -> RiskLimits:
    """The :class:`RiskLimits` of a slip model and a risk model."""
    a, b = slip_model.a, slip_model.b
    ks = 1.0 - risk.slip_ratio_bias
    return RiskLimits(
        a3=a[2], a5=a[4], b3=b[2], b5=b[4],
        s_up=risk.s_th_up * ks, s_low=risk.s_th_low * ks,
        beta_lim=risk.beta_th * (1.0 - risk.slip_angle_bias),
        s_th_up=risk.s_th_up, s_th_low=risk.s_th_low, beta_th=risk.beta_th,
        bias_s=risk.slip_ratio_bias, bias_beta=risk.slip_angle_bias,
    )


# --------------------------------------------------------------------------------------------
# Pure functions on arrays of amplitudes (A, B)
# --------------------------------------------------------------------------------------------


def _omega_limit(x: NDArray[np.float64], offset: float, lo: float, hi: float, rate: float,
                 omega_max: float) -> NDArray[np.float64]:
    """Largest ω in [0, omega_max] below which lo < offset + x tanh(rate ω) < hi, for rate >= 0
    and lo < offset < hi (standstill safe). omega_max where the condition never fails."""
    if rate == 0.0:
        return np.full(np.shape(x), omega_max)
    t_cap = math.tanh(rate * omega_max)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):      # x of 1e-310: t = inf
        t = np.where(x > 0.0, (hi - offset) / x, np.where(x < 0.0, (lo - offset) / x, np.inf))
        return np.where(t >= t_cap, omega_max, np.arctanh(np.minimum(t, t_cap)) / rate)


def _branch_amplitudes(A, B, limits: RiskLimits):
    """(n, 2) signed amplitudes per branch (climbing, descending), with the signs of a3 and b3
    folded in: tanh(a3 ω) = sign(a3) tanh(|a3| ω)."""
    P = (A[:, None] * _SIGMA) * math.copysign(1.0, limits.a3)
    Q = (B[:, None] * _SIGMA) * math.copysign(1.0, limits.b3)
    return P, Q


def _omega_s(psi, p, omega_max: float, limits: RiskLimits):
    """ω_s(ψ): the slip ratio's speed limit (non-decreasing in ψ on [0, π/2])."""
    return _omega_limit(p * np.cos(psi), limits.a5, -limits.s_low, limits.s_up, abs(limits.a3),
                        omega_max)


def _omega_beta(psi, q, omega_max: float, limits: RiskLimits):
    """ω_β(ψ): the slip angle's speed limit (non-increasing in ψ on [0, π/2])."""
    return _omega_limit(q * np.sin(psi), limits.b5, -limits.beta_lim, limits.beta_lim,
                        abs(limits.b3), omega_max)


def heading_omega_limits(A: Any, B: Any, psi: Any, omega_max: float,
                         limits: RiskLimits) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The two speed limits at given headings, per branch (module docstring).

    Speeds [0, min(ω_s(ψ), ω_β(ψ))) are safe at heading ψ from the fall line (when standstill
    is safe); ω_s is non-decreasing and ω_β non-increasing in ψ on each branch, which is what
    lets a caller bound the safe speed over a whole interval of headings by its two ends.

    Parameters
    ----------
    A, B : (n,) array
        Slip amplitudes (module docstring).
    psi : (k,) array, rad
        Headings relative to the fall line, in [0, π/2].
    omega_max : float, rad/s
    limits : RiskLimits

    Returns
    -------
    omega_s, omega_beta : (n, 2, k) arrays, rad/s
        ``[:, 0]`` climbing (direction of travel uphill ± ψ), ``[:, 1]`` descending (downhill ± ψ);
        each in [0, omega_max] (omega_max where that risk never reaches 1).
    """
    A = np.asarray(A, dtype=float).reshape(-1)
    B = np.asarray(B, dtype=float).reshape(-1)
    psi = np.asarray(psi, dtype=float).reshape(-1)
    P, Q = _branch_amplitudes(A, B, limits)
    return (_omega_s(psi, P[..., None], omega_max, limits),
            _omega_beta(psi, Q[..., None], omega_max, limits))


def top_safe_omega(A: Any, B: Any, omega_max: float, limits: RiskLimits,
                   tol_omega: float) -> NDArray[np.float64]:
    """Top safe wheel speed over all headings, for slip amplitudes ``A``, ``B``.

    Parameters
    ----------
    A, B : (n,) array
        Slip-ratio and slip-angle amplitudes of the cells (module docstring; 1 and rad).
    omega_max : float, rad/s
        The rover's largest wheel speed.
    limits : RiskLimits
    tol_omega : float, rad/s
        The bisection stops when the certified bracket of every value is this narrow.

    Returns
    -------
    (n,) array, rad/s
        In [0, omega_max], at most ``tol_omega`` below the exact supremum and never above it;
        0 everywhere when standstill is unsafe.
    """
    A = np.asarray(A, dtype=float).reshape(-1)
    B = np.asarray(B, dtype=float).reshape(-1)
    if not limits.standstill_safe:
        return np.zeros(A.shape)
    P, Q = _branch_amplitudes(A, B, limits)

    def w_s(psi, p):
        return _omega_s(psi, p, omega_max, limits)

    def w_b(psi, q):
        return _omega_beta(psi, q, omega_max, limits)

    ws0, wb0 = w_s(0.0, P), w_b(0.0, Q)
    ws1, wb1 = w_s(_HALF_PI, P), w_b(_HALF_PI, Q)
    # ω_s - ω_β is non-decreasing in ψ: if it is >= 0 at ψ = 0 the slip angle limits everywhere
    # and the best is ω_β(0); if it is < 0 at π/2 the slip ratio does and the best is ω_s(π/2)
    out = np.where(ws0 >= wb0, wb0, ws1).ravel()
    idx = np.flatnonzero(((ws0 < wb0) & (ws1 >= wb1)).ravel())     # the limits cross inside
    p, q = P.ravel()[idx], Q.ravel()[idx]
    lo, hi = np.zeros(idx.size), np.full(idx.size, _HALF_PI)
    s_lo, s_hi = ws0.ravel()[idx], ws1.ravel()[idx]
    b_lo, b_hi = wb0.ravel()[idx], wb1.ravel()[idx]
    for _ in range(_MAX_BISECTIONS):
        # invariant: ω_s(lo) < ω_β(lo), ω_s(hi) >= ω_β(hi); the supremum of min(ω_s, ω_β) lies
        # in [max(ω_s(lo), ω_β(hi)), min(ω_s(hi), ω_β(lo))] (both limits are monotone)
        lower = np.maximum(s_lo, b_hi)
        done = np.minimum(s_hi, b_lo) - lower <= tol_omega
        out[idx[done]] = lower[done]
        keep = ~done
        if not keep.any():
            break
        idx, p, q, lo, hi = idx[keep], p[keep], q[keep], lo[keep], hi[keep]
        s_lo, s_hi, b_lo, b_hi = s_lo[keep], s_hi[keep], b_lo[keep], b_hi[keep]
        mid = 0.5 * (lo + hi)
        s_mid, b_mid = w_s(mid, p), w_b(mid, q)
        below = s_mid < b_mid
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        s_lo, s_hi = np.where(below, s_mid, s_lo), np.where(below, s_hi, s_mid)
        b_lo, b_hi = np.where(below, b_mid, b_lo), np.where(below, b_hi, b_mid)
    else:  # only if the tolerance is below float resolution: keep the certified lower end
        log.debug("risk map: %d bisections stopped at float resolution", idx.size)
        out[idx] = np.maximum(s_lo, b_hi)
    return out.reshape(P.shape).max(axis=1)


def _risk_max(P, Q, psi, limits: RiskLimits):
    """max(ρ(R_s), ρ(R_β)) with s = P cos ψ + a5, β = Q sin ψ + b5 (Eqs. 11-13); inf for NaN ψ."""
    s = P * np.cos(psi) + limits.a5
    beta = Q * np.sin(psi) + limits.b5
    rho_s = np.asarray(slip_ratio_risk_factor(s, limits.s_th_up, limits.s_th_low)) + limits.bias_s
    rho_b = np.asarray(slip_angle_risk_factor(beta, limits.beta_th)) + limits.bias_beta
    return np.where(np.isnan(psi), np.inf, np.maximum(rho_s, rho_b))


def minimax_heading(A: Any, B: Any, omega: Any,
                    limits: RiskLimits) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The heading minimising max(ρ(R_s), ρ(R_β)) at wheel speed ``omega``, exactly.

    Over both branches and ψ in [0, π/2], the minimum lies among: ψ = 0 and π/2, the zeros of s
    and of β, and the crossings ρ(R_s) = ρ(R_β) on each sign combination of s and β (between
    those points each risk is monotone in ψ). Each candidate is evaluated with Eqs. 11-13.

    Parameters
    ----------
    A, B : (n,) array
        Slip amplitudes (module docstring).
    omega : (n,) array or float, rad/s
    limits : RiskLimits

    Returns
    -------
    offset : (n,) array, rad
        δ in [0, π] counter-clockwise from uphill (0 = straight up, π = straight down); uphill - δ
        has the same risk. Among exact ties (``TOL.zero``) the smallest δ.
    risk : (n,) array, 1
        The minimal max(ρ(R_s), ρ(R_β)).
    """
    A = np.asarray(A, dtype=float).reshape(-1)
    B = np.asarray(B, dtype=float).reshape(-1)
    w = np.broadcast_to(np.asarray(omega, dtype=float), A.shape)
    P = (A * np.tanh(limits.a3 * w))[:, None] * _SIGMA             # (n, 2)
    Q = (B * np.tanh(limits.b3 * w))[:, None] * _SIGMA
    cands = [np.zeros(P.shape), np.full(P.shape, _HALF_PI)]
    with np.errstate(divide="ignore", invalid="ignore"):
        cands.append(np.arccos(-limits.a5 / P))                      # s = 0 (NaN if none)
        cands.append(np.arcsin(-limits.b5 / Q))                      # β = 0
        kb = 1.0 / limits.beta_th
        for es, ks in ((1.0, 1.0 / limits.s_th_up), (-1.0, 1.0 / limits.s_th_low)):
            for eb in (1.0, -1.0):
                # es ks (P c + a5) + bias_s = eb kb (Q s + b5) + bias_b  ->  u c + v s = r
                u = es * ks * P
                v = -eb * kb * Q
                r = eb * kb * limits.b5 + limits.bias_beta - es * ks * limits.a5 - limits.bias_s
                R = np.hypot(u, v)
                phase = np.arctan2(v, u)
                half = np.arccos(r / R)                              # NaN if |r| > R or R = 0
                for sign in (1.0, -1.0):
                    cands.append(np.mod(phase + sign * half, _TWO_PI))
    psi = np.stack(cands, axis=-1)                                   # (n, 2, k)
    psi = np.where((psi >= 0.0) & (psi <= _HALF_PI), psi, np.nan)    # headings of the branch only
    # ψ = π/2 descending is the contour heading, which Table 1's convention counts as climbing:
    # keep descending candidates a hair below it so that each is a heading of its own branch.
    psi[:, 1] = np.minimum(psi[:, 1], _HALF_PI - TOL.risk_map_heading)
    F = _risk_max(P[..., None], Q[..., None], psi, limits)
    delta = np.where(_SIGMA[:, None] > 0.0, psi, math.pi - psi)       # climbing: δ = ψ
    F = F.reshape(A.size, 2 * psi.shape[-1])
    delta = delta.reshape(A.size, 2 * psi.shape[-1])
    best = F.min(axis=1)
    pick = np.where(F <= best[:, None] + TOL.zero, delta, np.inf).argmin(axis=1)
    return delta[np.arange(A.size), pick], best


def _unit_interval(x, offset: float, lo: float, hi: float):
    """Set of u in [0, 1] with lo < offset + x u < hi, as (u_lo, u_hi) clipped to [0, 1]
    (empty when u_lo >= u_hi)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (lo - offset) / x
        b = (hi - offset) / x
    inside = lo < offset < hi
    u_lo = np.where(x > 0.0, a, np.where(x < 0.0, b, -np.inf if inside else np.inf))
    u_hi = np.where(x > 0.0, b, np.where(x < 0.0, a, np.inf if inside else -np.inf))
    return np.clip(u_lo, 0.0, 1.0), np.clip(u_hi, 0.0, 1.0)


def safe_psi_intervals(A: Any, B: Any, omega: float, limits: RiskLimits) -> NDArray[np.float64]:
    """Safe headings relative to the fall line at wheel speed ``omega``, per branch, exactly.

    Parameters
    ----------
    A, B : (n,) array
        Slip amplitudes (module docstring).
    omega : float, rad/s
    limits : RiskLimits

    Returns
    -------
    (n, 2, 2) array, rad
        ``[:, branch, (lo, hi)]``, branch 0 climbing (direction of travel uphill + ψ or uphill - ψ),
        1 descending (downhill ± ψ): ψ in (lo, hi) is safe. NaN where no heading of the branch is
        (an empty or single-point set).
    """
    A = np.asarray(A, dtype=float).reshape(-1)
    B = np.asarray(B, dtype=float).reshape(-1)
    P = (A * math.tanh(limits.a3 * omega))[:, None] * _SIGMA
    Q = (B * math.tanh(limits.b3 * omega))[:, None] * _SIGMA
    c_lo, c_hi = _unit_interval(P, limits.a5, -limits.s_low, limits.s_up)        # cos ψ
    n_lo, n_hi = _unit_interval(Q, limits.b5, -limits.beta_lim, limits.beta_lim)  # sin ψ
    lo = np.maximum(np.arccos(c_hi), np.arcsin(n_lo))
    hi = np.minimum(np.arccos(c_lo), np.arcsin(n_hi))
    empty = (c_lo >= c_hi) | (n_lo >= n_hi) | (lo >= hi)
    return np.where(empty[..., None], np.nan, np.stack([lo, hi], axis=-1))


def set_risks(A0, A1, B0, B1, delta, half, omega, limits: RiskLimits):
    """Largest (ρ(R_s), ρ(R_β)) over a ground set at one direction of travel (arrays, broadcast):
    amplitudes between (A0, A1) and (B0, B1) (either order), travel ``delta`` (rad) from the
    centre azimuth known within ``half`` (rad). The vectorised twin of the checker's pose check
    (:func:`ompl_slip.safety.step_check.kernels.arc_risks` with one heading): exact over the polar box."""
    delta = np.asarray(delta, dtype=float)
    half = np.asarray(half, dtype=float)
    lo, hi = delta - half, delta + half
    clo = np.minimum(np.cos(lo), np.cos(hi))
    chi = np.maximum(np.cos(lo), np.cos(hi))

    def w(a):
        return np.where(np.cos(a) >= 0.0, np.abs(np.sin(a)), -np.abs(np.sin(a)))

    wlo, whi = np.minimum(w(lo), w(hi)), np.maximum(w(lo), w(hi))

    def contains(angle):   # does [lo, hi] contain angle + 2 k pi?
        return np.ceil((lo - angle) / _TWO_PI) * _TWO_PI + angle <= hi

    at0, atpi = contains(0.0), contains(math.pi)
    chi = np.where(at0, 1.0, chi)
    clo = np.where(atpi, -1.0, clo)
    wlo = np.where(at0 | atpi, np.minimum(wlo, 0.0), wlo)
    whi = np.where(at0 | atpi, np.maximum(whi, 0.0), whi)
    jump = contains(_HALF_PI) | contains(-_HALF_PI)
    wlo = np.where(jump, -1.0, wlo)
    whi = np.where(jump, 1.0, whi)
    full = half >= _HALF_PI
    clo, wlo = np.where(full, -1.0, clo), np.where(full, -1.0, wlo)
    chi, whi = np.where(full, 1.0, chi), np.where(full, 1.0, whi)
    ts, tb = np.tanh(limits.a3 * np.asarray(omega, dtype=float)), np.tanh(limits.b3 * np.asarray(omega, dtype=float))
    rs = rb = -np.inf
    for a in (A0, A1):
        for c in (clo, chi):
            s = np.asarray(a) * c * ts + limits.a5
            rs = np.maximum(rs, np.asarray(slip_ratio_risk_factor(s, limits.s_th_up, limits.s_th_low)) + limits.bias_s)
    for b in (B0, B1):
        for c in (wlo, whi):
            beta = np.asarray(b) * c * tb + limits.b5
            rb = np.maximum(rb, np.asarray(slip_angle_risk_factor(beta, limits.beta_th)) + limits.bias_beta)
    return rs, rb


def point_risks(slip_model: SlipModel, risk: RiskModel, unc: InputUncertainty | None, slope, delta, omega,
                mass: float, slope_sigma=None):
    """(ρ_u(R_s), ρ_u(R_β)) at points on planes of slope magnitude ``slope`` (rad), travelling
    ``delta`` (rad) from the uphill azimuth at wheel speed ``omega`` (rad/s), arrays broadcast;
    ``slope_sigma`` (rad) overrides the declared scalar slope sigma (a raster's value per point).

    With ``unc`` None it is Eqs. 3-4 and 11-13 at the point. Under declared errors it is the
    checker's value on one plane: the larger of that and the moment bound of the CVaR under the
    errors (:func:`ompl_slip.safety.uncertainty.point_bound`, docs/uncertainty.md); inf where the slope
    widened by k(α) σ_γ leaves the slip model's domain (as the checker's cell is then not
    traversable)."""
    slope = np.asarray(slope, dtype=float)
    delta = np.asarray(delta, dtype=float)
    omega = np.abs(np.asarray(omega, dtype=float))
    k_m = mass / slip_model.reference_mass
    A, B = slip_amplitudes(slope, slip_model.a, slip_model.b, k_m)
    rs, rb = set_risks(A, A, B, B, delta, np.zeros_like(delta), omega, risk_limits(slip_model, risk))
    if unc is None:
        return rs, rb
    us, ub = point_bound(slip_model, risk, unc, slope, delta, omega, mass, slope_sigma)
    sg = box_width(risk.alpha) * (math.radians(unc.slope) if slope_sigma is None else np.asarray(slope_sigma, dtype=float))
    beyond = slope + sg > slip_model.max_slope     # the domain rule: not traversable
    return np.where(beyond, np.inf, np.maximum(rs, us)), np.where(beyond, np.inf, np.maximum(rb, ub))


def _window_psi(lo: NDArray[np.float64], hi: NDArray[np.float64]):
    """ψ-ranges per branch of the headings δ in [lo, hi] (from uphill; -π/2 <= lo <= hi <= 3π/2):
    (n, 2, 2) ``[branch, (p, q)]``, NaN where the window misses the branch."""
    out = np.full(lo.shape + (2, 2), np.nan)
    for branch, (b_lo, b_hi, axis) in enumerate(((-_HALF_PI, _HALF_PI, 0.0), (_HALF_PI, 1.5 * math.pi, math.pi))):
        a = np.maximum(lo, b_lo) - axis
        b = np.minimum(hi, b_hi) - axis
        touch = a <= b
        across = (a <= 0.0) & (b >= 0.0)
        p = np.where(across, 0.0, np.minimum(np.abs(a), np.abs(b)))
        q = np.maximum(np.abs(a), np.abs(b))
        out[touch, branch, 0] = np.minimum(p, _HALF_PI)[touch]
        out[touch, branch, 1] = np.minimum(q, _HALF_PI)[touch]
    return out


def _window_top(A, B, A_lo, B_lo, offset, half, omega_top, omega_max: float, limits: RiskLimits,
                with_risk: bool = True):
    """Worst-case wheel speed over headings within ``half`` of ``offset`` (δ from the centre
    azimuth; NaN offset: any heading) for the steepest plane's amplitudes ``A``, ``B`` (the
    safety conditions are monotone in them), and the worst-case max risk there, over both ends of
    the amplitudes' range (``A_lo``, ``B_lo``: the risk's value is convex, not monotone, in them;
    None with ``with_risk`` False)."""
    d = np.where(np.isfinite(offset), offset, 0.0)
    whole = (half >= _HALF_PI) | ~np.isfinite(offset)
    lo = np.where(whole, -_HALF_PI, d - half)
    hi = np.where(whole, 1.5 * math.pi, d + half)
    rng = _window_psi(lo, hi)                                         # (n, 2, 2)
    P, Q = _branch_amplitudes(A, B, limits)
    p = np.nan_to_num(rng[..., 0])
    q = np.nan_to_num(rng[..., 1])
    w = np.minimum(_omega_s(p, P, omega_max, limits), _omega_beta(q, Q, omega_max, limits))
    w = np.where(np.isnan(rng[..., 0]), np.inf, w).min(axis=1)
    w = np.minimum(np.where(np.isfinite(w), w, omega_max), omega_top)
    if not limits.standstill_safe:
        w = np.zeros_like(w)
    if not with_risk:
        return w, None
    # the risk there: the worst over the window's branch ends (risk is convex in cos, sin) and
    # the amplitudes' ends (s and beta are affine in each, with the other fixed)
    risk = -np.inf
    for a in (A, A_lo):
        for b in (B, B_lo):
            Pw = (a * np.tanh(limits.a3 * w))[:, None] * _SIGMA
            Qw = (b * np.tanh(limits.b3 * w))[:, None] * _SIGMA
            risk = np.maximum(risk, np.maximum(_risk_max(Pw, Qw, p, limits), _risk_max(Pw, Qw, q, limits)))
    risk = np.where(np.isnan(rng[..., 0]), -np.inf, risk).max(axis=1)
    return w, risk


def _erode_bands(psi: NDArray[np.float64], half: NDArray[np.float64]) -> NDArray[np.float64]:
    """Safe ψ-bands (n, 2, 2) shrunk by ``half`` (n,) at each end that is a real edge (not the
    mirror at ψ = 0, not a join of both branches at ψ = π/2); NaN where nothing is left."""
    out = psi.copy()
    join = (psi[:, 0, 1] >= _HALF_PI - TOL.risk_map_heading) & (psi[:, 1, 1] >= _HALF_PI - TOL.risk_map_heading)
    for b in range(2):
        lo, hi = psi[:, b, 0], psi[:, b, 1]
        new_lo = np.where(lo > 0.0, lo + half, lo)
        new_hi = np.where(join, hi, hi - half)
        gone = ~(new_lo < new_hi)
        out[:, b, 0] = np.where(gone, np.nan, new_lo)
        out[:, b, 1] = np.where(gone, np.nan, new_hi)
    whole = half >= _HALF_PI
    out[whole] = np.nan
    return out


# --------------------------------------------------------------------------------------------
