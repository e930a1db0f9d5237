"""What input errors do to a plan: a Monte-Carlo execution of a path in worlds drawn from them.

The evaluation the paper asks for (Section 5: "evaluate their impact on the robustness of the
motion planning approach"). A planned path (states, wheel-speed controls, durations) is
re-simulated (:meth:`Problem.trajectory`) and sampled every ``dt`` seconds; each run draws a
world from the declared errors (:class:`~ompl_slip.safety.uncertainty.InputUncertainty`):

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
from ompl_slip.models.risk import slip_angle_risk_factor, slip_ratio_risk_factor
from ompl_slip.safety.uncertainty import InputUncertainty, as_uncertainty
from ompl_slip.validation import check_int_at_least, check_positive, check_seed

__all__ = ["DEFAULT_CORRELATION_LENGTH", "DEFAULT_RUNS", "DEFAULT_CAPS", "Robustness", "RobustnessCaps", "check_path",
           "point_cvar", "realised_factors", "robustness"]

#: Correlation length of the slope error field (m): "correlated over about a metre".
DEFAULT_CORRELATION_LENGTH = 1.0
#: Monte-Carlo runs per path.
DEFAULT_RUNS = 2000
#: Runs drawn at once (memory: samples x this x a few floats).
_CHUNK = 250
#: Float arrays of (chunk, samples) alive at once while a chunk of runs is drawn (slope, its flip,
#: heading, travel, speed, mass, the factors and their temporaries in realised_factors).
_CHUNK_ARRAYS = 16


@dataclass(frozen=True)
class RobustnessCaps:
    """Limits on the work :func:`robustness` takes on, checked before any draw (docs/errors.md).

    An evaluation beyond one is refused at once with a one-line error that gives the estimate and
    the limit, instead of running for hours or ending in a MemoryError. With the defaults, the
    default 2000 runs fit in memory for a path of up to ~22,000 samples (90 minutes of driving
    sampled every 0.25 s), 8 bytes x (4 x 2000 + 16 x 250) per sample.

    Attributes
    ----------
    max_controls : int
        Controls of the path (a planner's path has tens to hundreds).
    max_samples : int
        Samples along the path (duration / dt summed over the controls, plus one per control).
    max_runs : int
        Monte-Carlo runs.
    max_bytes : int, bytes
        Memory the evaluation needs: runs x samples x 2 factors kept (and joined), a chunk of runs being drawn
        and the slope error field's grid (default 2 GiB).
    max_field_cells : int
        Cells of the slope error field's grid over the path (one grid per run: spacing L / 4 over
        the path's box plus 3 L on each side; a tiny correlation length asks for a huge grid).
    max_field_work : int
        Grid cells drawn and filtered over all runs (runs x cells is the time of the field: about
        3 x 10^7 cells per second per core, so the default is about a minute).
    """

    max_controls: int = 50_000
    max_samples: int = 2_000_000
    max_runs: int = 1_000_000
    max_bytes: int = 2 << 30
    max_field_cells: int = 16_000_000
    max_field_work: int = 2_000_000_000


#: The caps :func:`robustness` uses unless given others.
DEFAULT_CAPS = RobustnessCaps()


def check_path(states: Any, controls: Any, durations: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The path as float arrays (n, 3), (n - 1, 2), (n - 1,), or a one-line ParameterError naming
    the argument: not numbers (text, booleans, None, ragged rows), not finite, the wrong shape,
    ``len(states) != len(controls) + 1`` or a negative duration."""
    out = []
    for name, value, width in (("states", states, 3), ("controls", controls, 2), ("durations", durations, 0)):
        if value is None or isinstance(value, str | bytes):
            raise ParameterError(f"{name} must be an array of numbers, got {value!r}")
        try:
            a = np.asarray(value)
        except ValueError:
            raise ParameterError(f"{name} must be a rectangular array of numbers (ragged rows)") from None
        if a.dtype.kind not in "iuf" or a.dtype == object:
            raise ParameterError(f"{name} must hold real numbers (not text, booleans or None), got dtype {a.dtype}")
        a = a.astype(float)
        want = (a.ndim == 2 and a.shape[1] == width) if width else a.ndim == 1
        if not want:
            raise ParameterError((f"{name} must have shape (n, {width})" if width else f"{name} must be 1-d")
                                 + f", got shape {a.shape}")
        finite = np.isfinite(a).all(axis=-1) if width else np.isfinite(a)
        if not finite.all():
            raise ParameterError(f"{name} must be finite, got a NaN or inf at index {int(np.argmin(finite))}")
        out.append(a)
    s, c, d = out
    if len(s) != len(c) + 1 or len(c) != len(d):
        raise ParameterError(f"a path has one state more than controls and as many durations as controls, got "
                             f"{len(s)} states, {len(c)} controls, {len(d)} durations")
    if (d < 0.0).any():
        raise ParameterError(f"durations must be >= 0 s, got {float(d.min()):g} at index {int(np.argmin(d))}")
    return s, c, d


def _refuse(what: str, estimate: float, limit: float, unit: str = "", hint: str = "") -> None:
    raise ParameterError(f"robustness: {what} {estimate:.4g}{unit} exceeds the limit {limit:.4g}{unit} "
                         f"(ompl_slip.safety.robustness.RobustnessCaps){hint}")


def _field_shape(xy_lo: np.ndarray, xy_hi: np.ndarray, length: float) -> tuple[int, int]:
    """(rows, cols) of the slope error field's grid over a box (as :func:`_unit_field` builds it)."""
    h = length / 4.0
    with np.errstate(over="ignore", invalid="ignore"):
        n = np.ceil((xy_hi - xy_lo + 6.0 * length) / h) + 2
    n = np.where(np.isfinite(n), n, np.inf)
    return float(n[1]), float(n[0])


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
    package's box (:func:`ompl_slip.safety.riskmap.point_risks`) is checked against."""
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
               dt: float | None = None, caps: RobustnessCaps = DEFAULT_CAPS) -> Robustness:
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
    caps : RobustnessCaps
        Limits on the work and memory, checked before any draw (default :data:`DEFAULT_CAPS`).

    Raises
    ------
    ParameterError
        A malformed path (:func:`check_path`), a bad argument, or work beyond ``caps`` (the
        message gives the estimate and the limit).
    """
    unc = as_uncertainty(problem.uncertainty if uncertainty is None else uncertainty)
    if unc is None:
        raise ParameterError("robustness needs declared input errors (uncertainty with a sigma > 0, or a "
                             "problem that has them)")
    runs = check_int_at_least("runs", runs, 10)
    seed = check_seed("seed", seed)
    length = check_positive("correlation_length", correlation_length, "m")
    dt = problem.step_size if dt is None else check_positive("dt", dt, "s")
    if not isinstance(caps, RobustnessCaps):
        raise ParameterError(f"caps must be a RobustnessCaps, got {type(caps).__name__}")
    states, controls, durations = check_path(states, controls, durations)
    # the work and memory asked for, estimated before any of it is done
    if len(controls) > caps.max_controls:
        _refuse("the path's controls", len(controls), caps.max_controls)
    with np.errstate(over="ignore"):
        n_est = float(np.sum(np.ceil(durations / dt))) + len(controls) + 1
    if n_est > caps.max_samples:
        _refuse("samples along the path", n_est, caps.max_samples,
                hint=f" (duration {float(durations.sum()):.4g} s sampled every {dt:g} s)")
    if runs > caps.max_runs:
        _refuse("runs", runs, caps.max_runs)
    rows, cols = _field_shape(states[:, :2].min(axis=0) - 1.0, states[:, :2].max(axis=0) + 1.0, length)
    cells = rows * cols
    if cells > caps.max_field_cells:
        _refuse("cells of the slope error field's grid", cells, caps.max_field_cells,
                hint=f" (correlation length {length:g} m: a grid of spacing {length / 4:g} m over the path)")
    if runs * cells > caps.max_field_work:
        _refuse("runs x cells of the slope error field", runs * cells, caps.max_field_work)
    need = 8.0 * (4.0 * runs * n_est + _CHUNK_ARRAYS * min(runs, _CHUNK) * n_est + 2.0 * cells)
    if need > caps.max_bytes:
        _refuse("memory needed", need / 2**20, caps.max_bytes / 2**20, " MiB",
                f" ({runs} runs x {n_est:.0f} samples; fewer --runs or a coarser dt)")
    terrain, rover, model, risk = problem.terrain, problem.rover, problem.slip_model, problem.risk
    traj = problem.trajectory(states, controls, durations, dt=dt)
    x, y = traj.x, traj.y
    n = x.size
    gm, az = terrain.source_slope(x, y)
    if not np.isfinite(gm).all():
        raise ParameterError("the path leaves the ground (a sample without a source surface): not a path of this terrain")
    if traj.broken is not None and traj.broken.any():     # a wall or a step crossed: no world drives it
        k = int(np.argmax(traj.broken))
        raise ParameterError(f"the path crosses a wall or a step (the ground is not continuous) at x, y = "
                             f"{x[k]:.3f}, {y[k]:.3f} m, t = {traj.t[k]:.3f} s: not a path a rover can drive")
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
