"""Fitting the slip model to data by least squares (Eqs. 9-10), with SciPy's SLSQP.

The slip-ratio parameters a1..a5 (Eq. 9) and the slip-angle parameters b1..b5 (Eq. 10) are fitted
separately, each by minimising the sum of squared residuals with ``scipy.optimize.minimize
(method="SLSQP")``, the paper's SQP, with the analytic gradient.

The problem is non-convex and has exact symmetries: p1·tan(p2·γ)·tanh(p3·ω) is unchanged when
any two of p1, p2, p3 change sign. The fit therefore runs from several deterministic starting
points (p2 of both signs and two magnitudes, two values each of p3 and p4; p1 and p5 of each start
by linear least squares), keeps the best, and reports the result in the canonical sign form
p1 >= 0, p3 >= 0 (the form of Table 2). |p2| is bounded so that tan(p2·γ) stays finite over both
the data's slopes and the model's domain ``max_slope``.

Large datasets: the starts are screened on an evenly spaced subsample of ``screen_rows`` rows
(default :data:`DEFAULT_SCREEN_ROWS`, 20,000), and only the best start's result is refined on
every row; below that size every start runs on every row, as before. A start costs about 70
evaluations of the objective, so 10^6 rows take two refinements instead of 34 full runs.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from operator import attrgetter
from typing import Any, Sequence

import numpy as np

from ompl_slip.models.dataset import (
    DEFAULT_WHEEL_RADIUS,
    SlipDataset,
    _as_dataset,
    read_dataset,
    synthetic_dataset,
    write_dataset,
)
from ompl_slip.errors import DatasetError, ParameterError
from ompl_slip.models.slip_model import (
    DEFAULT_MAX_SLOPE,
    DEFAULT_REFERENCE_MASS,
    SlipModel,
    _check_params,
)
from ompl_slip.tolerances import TOL
from ompl_slip.validation import check_int_at_least, check_positive

__all__ = [
    "DEFAULT_SCREEN_ROWS",
    "ComponentFit",
    "FitResult",
    "fit_slip_model",
    "read_dataset",
    "synthetic_dataset",
    "write_dataset",
]

logger = logging.getLogger(__name__)

# Starting points: fractions of the |p2| bound, p3·median(omega), and p4.
_START_P2_FRACTIONS = (0.25, 0.75, -0.25, -0.75)
_START_P3_SCALED = (0.5, 2.0)
_START_P4 = (0.0, 1.5)
# |p4| bound: keeps exp(-p4·k_m) finite for any k_m the data can hold (loose; Table 2 has ~1.5).
_P4_BOUND = 50.0
_MAX_ITER = 500
#: Rows above which the starts are screened on a subsample (module docstring).
DEFAULT_SCREEN_ROWS = 20_000


@dataclass(frozen=True)
class ComponentFit:
    """Fit of one output (slip ratio or slip angle).

    Attributes
    ----------
    quantity : str
        ``"slip_ratio"`` or ``"slip_angle"``.
    params : tuple of 5 floats
        Fitted p1..p5 in canonical sign form (p1 >= 0, p3 >= 0).
    rmse : float
        Root-mean-square residual, in the unit of the output (1 or rad).
    success : bool
        Whether SLSQP reported convergence for the best start.
    message : str
        SLSQP's message for the best start.
    n_starts : int
        Starting points tried.
    n_converged : int
        Starts whose SLSQP run reported convergence.
    """

    quantity: str
    params: tuple[float, ...]
    rmse: float
    success: bool
    message: str
    n_starts: int
    n_converged: int


@dataclass(frozen=True)
class FitResult:
    """Result of :func:`fit_slip_model`.

    Attributes
    ----------
    model : SlipModel
        The fitted model (a = slip-ratio fit, b = slip-angle fit).
    slip_ratio_fit, slip_angle_fit : ComponentFit
        Details of each fit.
    n_samples : int
        Cases fitted.
    source : str or None
        The dataset path, when the data came from a file.
    warnings : tuple of str
        Identifiability warnings about the data (also logged).
    """

    model: SlipModel
    slip_ratio_fit: ComponentFit
    slip_angle_fit: ComponentFit
    n_samples: int
    source: "str | None" = None
    warnings: tuple[str, ...] = ()

    rmse_slip_ratio = property(attrgetter("slip_ratio_fit.rmse"), doc="RMSE of the slip ratio [-].")
    rmse_slip_angle = property(attrgetter("slip_angle_fit.rmse"), doc="RMSE of the slip angle [rad].")

    @property
    def success(self) -> bool:
        """Both fits converged."""
        return self.slip_ratio_fit.success and self.slip_angle_fit.success

    @property
    def messages(self) -> tuple[str, str]:
        """SLSQP's messages (slip ratio, slip angle)."""
        return self.slip_ratio_fit.message, self.slip_angle_fit.message

    def metadata(self) -> dict[str, Any]:
        """Fit information stored in a model file's ``metadata`` (see :meth:`save`)."""
        return {
            "fit": {
                "dataset": self.source,
                "n_samples": self.n_samples,
                "rmse_slip_ratio": self.rmse_slip_ratio,
                "rmse_slip_angle_rad": self.rmse_slip_angle,
                "success": self.success,
                "messages": list(self.messages),
                "warnings": list(self.warnings),
            }
        }

    def save(self, path: "str | os.PathLike[str]") -> None:
        """Write the fitted model with the fit metadata (SlipModel's JSON schema)."""
        self.model.save(path, metadata=self.metadata())


def _design(params: np.ndarray, slope: np.ndarray, direction: np.ndarray, omega: np.ndarray,
            k_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Model values p1·g + p5 and the Jacobian (n, 5) with respect to p1..p5."""
    p1, p2, p3, p4, p5 = params
    t = np.tan(p2 * slope)
    h = np.tanh(p3 * omega)
    e = np.exp(-p4 * k_m)
    core = t * direction * h * e              # g: the product without p1
    jac = np.empty((slope.size, 5))
    jac[:, 0] = core
    jac[:, 1] = p1 * slope * (1.0 + t * t) * direction * h * e
    jac[:, 2] = p1 * t * direction * omega * (1.0 - h * h) * e
    jac[:, 3] = -k_m * p1 * core
    jac[:, 4] = 1.0
    return p1 * core + p5, jac


def _linear_start(p2: float, p3: float, p4: float, slope: np.ndarray, direction: np.ndarray,
                  omega: np.ndarray, k_m: np.ndarray, y: np.ndarray) -> np.ndarray:
    """p1, p5 by linear least squares for fixed p2, p3, p4 (a start close to the valley floor)."""
    g = np.tan(p2 * slope) * direction * np.tanh(p3 * omega) * np.exp(-p4 * k_m)
    A = np.column_stack([g, np.ones_like(g)])
    (p1, p5), *_ = np.linalg.lstsq(A, y, rcond=None)
    return np.array([p1, p2, p3, p4, p5])


def _canonical(params: np.ndarray) -> np.ndarray:
    """The equivalent parameters with p1 >= 0 and p3 >= 0 (sign symmetries of p1·tan·tanh)."""
    p = np.array(params, dtype=float)
    if p[2] < 0.0:            # tanh is odd: (p1, p3) -> (-p1, -p3)
        p[0], p[2] = -p[0], -p[2]
    if p[0] < 0.0:            # tan is odd: (p1, p2) -> (-p1, -p2)
        p[0], p[1] = -p[0], -p[1]
    return p


def _fit_component(quantity: str, slope: np.ndarray, direction: np.ndarray, omega: np.ndarray,
                   k_m: np.ndarray, y: np.ndarray, p2_bound: float,
                   initial: "Sequence[float] | None", screen_rows: int = DEFAULT_SCREEN_ROWS,
                   progress: "Any" = None) -> ComponentFit:
    """Least-squares fit of y = p1·tan(p2·γ)·direction·tanh(p3·ω)·exp(-p4·k_m) + p5 by SLSQP.

    ``direction`` is cos(ψ) for the slip ratio, sin(ψ) for the slip angle. Runs from ``initial``
    (if any) and the built-in starts, keeps the lowest objective and returns it in canonical form.
    """
    from scipy.optimize import minimize

    n_all = slope.size
    full = (slope, direction, omega, k_m, y)
    if n_all > screen_rows:             # screen the starts on an evenly spaced subsample
        pick = np.linspace(0, n_all - 1, screen_rows).round().astype(np.intp)
        slope, direction, omega, k_m, y = (a[pick] for a in full)

    def make_objective(slope, direction, omega, k_m, y):
        # Scale the objective to O(1) so SLSQP's absolute ftol acts as a relative one.
        scale = max(float(np.sum((y - y.mean()) ** 2)), TOL.zero)

        def objective(p: np.ndarray) -> tuple[float, np.ndarray]:
            f, jac = _design(p, slope, direction, omega, k_m)
            r = f - y
            return float(r @ r) / scale, (2.0 / scale) * (jac.T @ r)

        return objective

    objective = make_objective(slope, direction, omega, k_m, y)

    omega_med = float(np.median(omega[omega > 0.0])) if (omega > 0.0).any() else 1.0
    starts = []
    if initial is not None:
        p0 = np.array(initial, dtype=float)
        p0[1] = float(np.clip(p0[1], -p2_bound, p2_bound))
        starts.append(p0)
    for f2 in _START_P2_FRACTIONS:
        for p3s in _START_P3_SCALED:
            for p4 in _START_P4:
                starts.append(_linear_start(f2 * p2_bound, p3s / omega_med, p4, slope, direction,
                                            omega, k_m, y))
    bounds = [(None, None), (-p2_bound, p2_bound), (None, None), (-_P4_BOUND, _P4_BOUND),
              (None, None)]
    best = None
    n_converged = 0
    for k, p0 in enumerate(starts):
        if progress is not None:
            progress(f"{quantity}: start {k + 1} of {len(starts)}"
                     + (f" (on {slope.size} of {n_all} rows)" if slope.size < n_all else ""))
        res = minimize(objective, p0, jac=True, method="SLSQP", bounds=bounds,
                       options={"ftol": TOL.fit_ftol, "maxiter": _MAX_ITER})
        if not np.all(np.isfinite(res.x)) or not np.isfinite(res.fun):
            continue
        n_converged += bool(res.success)
        if best is None or res.fun < best.fun:
            best = res
    if best is None:
        return ComponentFit(quantity, tuple([math.nan] * 5), math.nan, False,
                            "no starting point gave a finite fit", len(starts), 0)
    slope, direction, omega, k_m, y = full
    if n_all > screen_rows:             # refine the best start's result on every row
        if progress is not None:
            progress(f"{quantity}: refining the best start on all {n_all} rows")
        res = minimize(make_objective(*full), best.x, jac=True, method="SLSQP", bounds=bounds,
                       options={"ftol": TOL.fit_ftol, "maxiter": _MAX_ITER})
        if np.all(np.isfinite(res.x)) and np.isfinite(res.fun):
            best = res
    params = _canonical(best.x)
    f, _ = _design(params, slope, direction, omega, k_m)
    rmse = float(np.sqrt(np.mean((f - y) ** 2)))
    logger.info("%s fit: params %s, RMSE %.4g, %s (%d of %d starts converged)", quantity,
                np.array2string(params, precision=5), rmse, best.message, n_converged, len(starts))
    return ComponentFit(quantity, tuple(float(v) for v in params), rmse, bool(best.success),
                        str(best.message), len(starts), n_converged)


def _identifiability_warnings(data: SlipDataset) -> list[str]:
    """What the data cannot determine (each is logged and kept in FitResult.warnings)."""
    out = []
    if np.all(data.slope == 0.0):
        out.append("every slope is 0: only a5 and b5 are determined (tan(p2*0) = 0)")
    else:
        if np.all(np.cos(data.heading) < TOL.heading_slack):
            out.append("every heading is 90 deg: a1..a4 are not determined (cos(heading) = 0)")
        if np.all(np.sin(data.heading) < TOL.heading_slack):
            out.append("every heading is 0 deg: b1..b4 are not determined (sin(heading) = 0)")
        if np.unique(data.mass).size < 2:
            out.append("a single mass: p1 and p4 are not separately determined (only p1*exp(-p4*k_m))")
        if np.unique(data.omega).size < 2:
            out.append("a single speed: p1 and p3 are not separately determined")
    return out


def fit_slip_model(data: "SlipDataset | str | os.PathLike[str]",
                   reference_mass: float = DEFAULT_REFERENCE_MASS,
                   max_slope: float = DEFAULT_MAX_SLOPE,
                   initial: "SlipModel | tuple[Sequence[float], Sequence[float]] | None" = None, *,
                   wheel_radius: float = DEFAULT_WHEEL_RADIUS, screen_rows: int = DEFAULT_SCREEN_ROWS,
                   progress: "Any" = None) -> FitResult:
    """Fit a1..a5 (Eq. 9) and b1..b5 (Eq. 10) by least squares with SLSQP.

    Parameters
    ----------
    data : SlipDataset or str or path-like
        A dataset, or a CSV path (schema: :mod:`ompl_slip.models.dataset`, the README).
    reference_mass : float, kg
        m0 of k_m = m / m0 in the fitted model (default 60 kg, our assumption).
    max_slope : float, rad
        Domain of the fitted model. |a2| and |b2| are bounded by
        (π/2)(1 - margin) / max(max_slope, max |data slope|) so that tan stays finite on both.
    initial : SlipModel or (a, b), optional
        An extra starting point, tried before the built-in ones.
    wheel_radius : float, m
        For a CSV with a speed_mps column: omega = v / wheel_radius (default 0.168 m).
    screen_rows : int
        Above this many rows the starts are screened on an evenly spaced subsample of this size
        and the best refined on all rows (module docstring; default 20,000, >= 100).
    progress : callable, optional
        Called with a one-line description of each stage (``"slip_ratio: start 3 of 17"``).

    Returns
    -------
    FitResult
        ``.model``, ``.rmse_slip_ratio``, ``.rmse_slip_angle``, ``.n_samples``, ``.success``.

    Raises
    ------
    DatasetError
        A malformed dataset file.
    ParameterError
        A bad reference_mass, max_slope, wheel_radius or initial.
    """
    m0 = check_positive("reference_mass", reference_mass, "kg")
    screen_rows = check_int_at_least("screen_rows", screen_rows, 100)
    max_slope = check_positive("max_slope", max_slope, "rad")
    if max_slope >= 0.5 * math.pi:
        raise ParameterError(f"max_slope must be < pi/2 rad (90 deg), got {max_slope!r} rad")
    ds = _as_dataset(data, wheel_radius)
    init_a = init_b = None
    if isinstance(initial, SlipModel):
        init_a, init_b = initial.a, initial.b
    elif initial is not None:
        try:
            init_a, init_b = initial
        except (TypeError, ValueError):
            raise ParameterError("initial must be a SlipModel or an (a, b) pair of 5 values each, "
                                 f"got {initial!r}") from None
        init_a, init_b = _check_params("a", init_a), _check_params("b", init_b)

    warnings = _identifiability_warnings(ds)
    span = max(max_slope, float(np.max(np.abs(ds.slope))))
    if span > max_slope:
        warnings.append(f"dataset slopes reach {math.degrees(span):.4g} deg, beyond the fitted "
                        f"model's domain max_slope = {math.degrees(max_slope):.4g} deg")
    for w in warnings:
        logger.warning("%s: %s", ds.source or "dataset", w)
    p2_bound = 0.5 * math.pi * (1.0 - TOL.fit_tan_margin) / span
    k_m = ds.mass / m0
    fit_a = _fit_component("slip_ratio", ds.slope, np.cos(ds.heading), ds.omega, k_m,
                           ds.slip_ratio, p2_bound, init_a, screen_rows, progress)
    fit_b = _fit_component("slip_angle", ds.slope, np.sin(ds.heading), ds.omega, k_m,
                           ds.slip_angle, p2_bound, init_b, screen_rows, progress)
    for fit in (fit_a, fit_b):
        if not all(math.isfinite(v) for v in fit.params):
            raise DatasetError(f"{ds.source or 'dataset'}: the {fit.quantity} fit found no finite "
                               f"parameters ({fit.message})")
    model = SlipModel(a=fit_a.params, b=fit_b.params, reference_mass=m0, max_slope=max_slope)
    return FitResult(model=model, slip_ratio_fit=fit_a, slip_angle_fit=fit_b, n_samples=len(ds),
                     source=ds.source, warnings=tuple(warnings))
