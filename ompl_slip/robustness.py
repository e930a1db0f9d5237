"""What input errors do to a plan: a Monte-Carlo execution of a path in worlds drawn from them.

The evaluation the paper asks for (Section 5: "evaluate their impact on the robustness of the
motion planning approach"). A planned path (states, wheel-speed controls, durations) is
re-simulated (:meth:`Problem.trajectory`) and sampled every ``dt`` seconds; each run draws a
world from the declared errors (:class:`~ompl_slip.uncertainty.InputUncertainty`):

- a slope error field over the ground, Gaussian with the declared sigma (per cell for a raster)
  and a Gaussian correlation exp(-d² / (2 L²)) of length ``correlation_length`` L (default 1 m):
  white noise on a grid of spacing L / 4 over the path, smoothed by a Gaussian of L / √2 and
  rescaled to unit variance, read bilinearly at the samples;
- one mass for the run (and, with ``slip_scale``/``angle_scale``, one soil: a1, b1 scaled);
- a heading error and a relative wheel-speed error per propagation step (held over the step);
- the model error of Eq. 13 on each risk factor at each sample, N(0, σ²).

The rover follows the planned path (its tracking is not modelled): at each sample the true
slope is the source surface's (:meth:`Terrain.source_slope`) plus the field, clipped to the slip
model's domain (the share of clipped draws is reported), and the realised risk factors are Eqs.
3-4 and 11-12 at the true inputs plus the model error. Per sample, over the runs: the CVaR at
level α of each realised factor (the quantity the planner's constraint bounds) with its Monte-Carlo
standard error; per path: the share of (sample, run) pairs and of runs in which a realised factor
exceeds 1.

Pure numpy/scipy; nothing here imports OMPL or matplotlib.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from ompl_slip.errors import ParameterError
from ompl_slip.risk import slip_angle_risk_factor, slip_ratio_risk_factor
from ompl_slip.uncertainty import InputUncertainty, as_uncertainty
from ompl_slip.validation import check_int_at_least, check_positive, check_seed

__all__ = ["DEFAULT_CORRELATION_LENGTH", "DEFAULT_RUNS", "Robustness", "point_cvar", "realised_factors", "robustness"]

#: Correlation length of the slope error field (m): "correlated over about a metre".
DEFAULT_CORRELATION_LENGTH = 1.0
#: Monte-Carlo runs per path.
DEFAULT_RUNS = 2000
#: Runs drawn at once (memory: samples x this x a few floats).
_CHUNK = 250


@dataclass(frozen=True)
class Robustness:
    """A path's Monte-Carlo execution under declared input errors (module docstring).

    Attributes
    ----------
    t : (n,) array, s
        Sample times along the path.
    cvar_s, cvar_beta : (n,) arrays
        CVaR at level ``alpha`` over the runs of the realised R_s, R_β at each sample.
    se_s, se_beta : (n,) arrays
        Their Monte-Carlo standard errors (the tail's spread over the root of its count).
    exceed_samples : float
        Share of (sample, run) pairs in which a realised factor exceeds 1.
    exceed_runs : float
        Share of runs in which one does somewhere.
    clipped : float
        Share of slope draws beyond the slip model's domain (evaluated at its edge).
    """

    alpha: float
    runs: int
    seed: int
    correlation_length: float
    uncertainty: InputUncertainty
    t: np.ndarray
    cvar_s: np.ndarray
    cvar_beta: np.ndarray
    se_s: np.ndarray
    se_beta: np.ndarray
    exceed_samples: float
    exceed_runs: float
    clipped: float

    @property
    def max_cvar(self) -> float:
        """Largest CVaR of either factor over the samples."""
        return float(max(np.max(self.cvar_s, initial=0.0), np.max(self.cvar_beta, initial=0.0)))

    @property
    def unused_margin(self) -> float:
        """1 - :attr:`max_cvar`: how much of the allowed CVaR (1) the path leaves unused at its
        worst sample (negative: the CVaR exceeds 1 there). A tight aware plan sits near 0."""
        return 1.0 - self.max_cvar

    @property
    def worst_z(self) -> float:
        """max over samples and factors of (CVaR - 1) / standard error: above 2, the CVaR exceeds 1
        beyond Monte-Carlo error somewhere."""
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.concatenate([(self.cvar_s - 1.0) / self.se_s, (self.cvar_beta - 1.0) / self.se_beta])
        z = z[np.isfinite(z)]
        return float(z.max(initial=-math.inf))

    @property
    def cvar_below_one(self) -> bool:
        """The CVaR stays below 1 at every sample within Monte-Carlo error (z <= 2)."""
        return self.worst_z <= 2.0

    def as_dict(self, samples: bool = False) -> dict[str, Any]:
        """JSON-ready summary (and the per-sample arrays with ``samples``)."""
        doc = {"alpha": self.alpha, "runs": self.runs, "seed": self.seed,
               "correlation_length_m": self.correlation_length, "uncertainty": self.uncertainty.as_dict(),
               "max_cvar": self.max_cvar, "unused_margin": self.unused_margin, "worst_z": self.worst_z, "cvar_below_one": self.cvar_below_one,
               "exceed_samples": self.exceed_samples, "exceed_runs": self.exceed_runs,
               "clipped_slope_draws": self.clipped, "n_samples": int(self.t.size)}
        if samples:
            doc.update(t=self.t.tolist(), cvar_s=self.cvar_s.tolist(), cvar_beta=self.cvar_beta.tolist(),
                       se_s=self.se_s.tolist(), se_beta=self.se_beta.tolist())
        return doc


def realised_factors(model, risk, slope, delta, omega, mass, noise):
    """Realised (R_s, R_β): Eqs. 3-4 and 11-12 at true inputs (signed-magnitude ``slope`` along the
    uphill azimuth and travel ``delta`` from it, rad; wheel speed ``omega``, rad/s; ``mass``, kg;
    arrays broadcast) plus Eq. 13's model error, ``sigma * noise`` (standard normal draws)."""
    a, b = model.a, model.b
    c = np.cos(delta)
    w = np.where(c >= 0.0, np.abs(np.sin(delta)), -np.abs(np.sin(delta)))
    k_m = mass / model.reference_mass
    om = np.abs(omega)
    s = a[0] * np.tan(a[1] * slope) * c * np.tanh(a[2] * om) * np.exp(-a[3] * k_m) + a[4]
    beta = b[0] * np.tan(b[1] * slope) * w * np.tanh(b[2] * om) * np.exp(-b[3] * k_m) + b[4]
    return (slip_ratio_risk_factor(s, risk.s_th_up, risk.s_th_low) + risk.sigma_s * noise,
            slip_angle_risk_factor(beta, risk.beta_th) + risk.sigma_beta * noise)


def point_cvar(model, risk, uncertainty: InputUncertainty, slope: float, delta: float, omega: float, mass: float,
               draws: np.ndarray) -> tuple[float, float]:
    """Monte-Carlo CVaR at ``risk.alpha`` of the realised (R_s, R_β) at one point on a plane: the
    inputs drawn from the declared errors (``draws``: (5, n) standard normals for slope, heading,
    speed, mass and the model error; slopes clipped to the model's domain, masses to > 0). What the
    package's box (:func:`ompl_slip.riskmap.point_risks`) is checked against."""
    u = uncertainty
    g = np.clip(slope + math.radians(u.slope) * draws[0], -model.max_slope, model.max_slope)
    d = delta + math.radians(u.heading) * draws[1]
    om = omega * (1.0 + u.speed * draws[2])
    m = np.clip(mass + u.mass * draws[3], 1e-9, None)
    rs, rb = realised_factors(model, risk, g, d, om, m, draws[4])
    i = int(risk.alpha * draws.shape[1])
    return float(np.sort(rs)[i:].mean()), float(np.sort(rb)[i:].mean())


class _Scaled:
    """A slip model's parameters with a1, b1 scaled per run (arrays broadcast in realised_factors)."""

    def __init__(self, model, fa, fb):
        self.a = (model.a[0] * fa,) + tuple(model.a[1:])
        self.b = (model.b[0] * fb,) + tuple(model.b[1:])
        self.reference_mass = model.reference_mass


def _unit_field(rng: np.random.Generator, xy: np.ndarray, length: float, runs: int) -> np.ndarray:
    """(runs, n) draws of a unit-variance Gaussian field with correlation exp(-d²/(2 L²)) at points."""
    h = length / 4.0
    lo = xy.min(axis=0) - 3.0 * length
    shape = (np.ceil((xy.max(axis=0) + 3.0 * length - lo) / h).astype(int) + 2)[::-1]   # (rows=y, cols=x)
    s = length / math.sqrt(2.0) / h
    u = (xy[:, 0] - lo[0]) / h
    v = (xy[:, 1] - lo[1]) / h
    out = np.empty((runs, xy.shape[0]))
    for r in range(runs):
        grid = ndimage.gaussian_filter(rng.standard_normal(shape), s, mode="wrap")
        out[r] = ndimage.map_coordinates(grid, [v, u], order=1)
    # rescale to unit variance: the filter's gain (and bilinear smoothing), measured on the draws
    sd = out.std()
    return out / sd if sd > 0.0 else out


def _cvar(values: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Per column: the mean of the top (1 - alpha) of the rows, and its standard error."""
    n = values.shape[0]
    k = max(1, int(math.ceil((1.0 - alpha) * n)))
    tail = np.partition(values, n - k, axis=0)[n - k:]
    se = tail.std(axis=0, ddof=1) / math.sqrt(k) if k > 1 else np.full(values.shape[1], np.inf)
    return tail.mean(axis=0), se


def robustness(problem, states: Any, controls: Any, durations: Any, uncertainty: InputUncertainty | None = None, *,
               runs: int = DEFAULT_RUNS, seed: int = 0, correlation_length: float = DEFAULT_CORRELATION_LENGTH,
               dt: float | None = None) -> Robustness:
    """Monte-Carlo execution of a path under declared input errors (module docstring).

    Parameters
    ----------
    problem : Problem
        The terrain, rover, models and motion the path was planned for.
    states, controls, durations
        The path (as :meth:`Problem.verify` takes it; wheel speeds in rad/s).
    uncertainty : InputUncertainty, optional
        The errors of the world the path is driven in. Default: the problem's own.
    runs : int
        Monte-Carlo runs (>= 10).
    seed : int
        Seed of the draws: the same seed and inputs give the same result.
    correlation_length : float, m
        Of the slope error field.
    dt : float, s, optional
        Sampling step along the path (default: the problem's propagation step).
    """
    unc = as_uncertainty(problem.uncertainty if uncertainty is None else uncertainty)
    if unc is None:
        raise ParameterError("robustness needs declared input errors (uncertainty with a sigma > 0, or a "
                             "problem that has them)")
    runs = check_int_at_least("runs", runs, 10)
    seed = check_seed("seed", seed)
    length = check_positive("correlation_length", correlation_length, "m")
    dt = problem.step_size if dt is None else check_positive("dt", dt, "s")
    terrain, rover, model, risk = problem.terrain, problem.rover, problem.slip_model, problem.risk
    traj = problem.trajectory(np.asarray(states, dtype=float), np.asarray(controls, dtype=float),
                              np.asarray(durations, dtype=float), dt=dt)
    x, y = traj.x, traj.y
    n = x.size
    gm, az = terrain.source_slope(x, y)
    if not np.isfinite(gm).all():
        raise ParameterError("the path leaves the ground (a sample without a source surface): not a path of this terrain")
    travel = np.where(traj.v >= 0.0, traj.yaw, traj.yaw + math.pi)
    omega = np.abs(traj.omega)
    i, j = terrain.cell_index(x, y)
    unc.check_raster(terrain.shape, terrain.mask)     # a raster of another shape is refused
    sig_g = unc.slope_at(i, j)
    step = np.floor(traj.t / problem.step_size + 1e-9).astype(int)
    step = step - step.min()
    n_steps = int(step.max(initial=0)) + 1
    rng = np.random.default_rng(seed)
    m0, gmax = model.reference_mass, model.max_slope
    xy = np.stack([x, y], axis=1)
    cols_s, cols_b, counts = [], [], [0, 0, 0]
    for start in range(0, runs, _CHUNK):
        r = min(_CHUNK, runs - start)
        g = gm + sig_g * _unit_field(rng, xy, length, r)
        flip = g < 0.0                              # a negative magnitude: the opposite azimuth
        g = np.abs(g)
        counts[2] += int((g > gmax).sum())
        g = np.minimum(g, gmax)
        head = math.radians(unc.heading) * rng.standard_normal((r, n_steps))[:, step]
        delta = travel + head - np.where(flip, az + math.pi, az)
        speed = omega * (1.0 + unc.speed * rng.standard_normal((r, n_steps))[:, step])
        mass = np.clip(rover.mass + unc.mass * rng.standard_normal((r, 1)), 1e-9 * m0, model.max_mass_ratio * m0)
        world = model
        if unc.slip_scale or unc.angle_scale:     # one soil per run: the amplitudes scaled
            world = _Scaled(model, 1.0 + unc.slip_scale * rng.standard_normal((r, 1)),
                            1.0 + unc.angle_scale * rng.standard_normal((r, 1)))
        rs, rb = realised_factors(world, risk, g, delta, speed, mass, rng.standard_normal((r, n)))
        over = (rs > 1.0) | (rb > 1.0)
        counts[0] += int(over.sum())
        counts[1] += int(over.any(axis=1).sum())
        cols_s.append(rs)
        cols_b.append(rb)
    rs, rb = np.concatenate(cols_s), np.concatenate(cols_b)
    cs, ses = _cvar(rs, risk.alpha)
    cb, seb = _cvar(rb, risk.alpha)
    return Robustness(alpha=risk.alpha, runs=runs, seed=seed, correlation_length=length, uncertainty=unc,
                      t=traj.t, cvar_s=cs, cvar_beta=cb, se_s=ses, se_beta=seb,
                      exceed_samples=counts[0] / (runs * n), exceed_runs=counts[1] / runs,
                      clipped=counts[2] / (runs * n))
