"""Parametric slip model of Nishishita & Ishigami (2025), Eqs. 3 and 4.

Slip ratio (Eq. 3) and slip angle (Eq. 4) of a wheeled rover on loose soil::

    s(γ, ψ, ω, k_m)    = a1·tan(a2·γ)·cos(ψ)·tanh(a3·ω)·exp(-a4·k_m) + a5
    β(γ, ψ, ω, k_m)    = b1·tan(b2·γ)·sin(ψ)·tanh(b3·ω)·exp(-b4·k_m) + b5

with γ the signed slope (rad, positive when the direction of travel climbs), ψ the heading
relative to the fall line (rad, 0 = straight up or down the slope, π/2 = across it), ω the wheel
angular speed (rad/s) and k_m = m / m0 the total mass over a reference mass.

The math lives in the pure functions :func:`slip_ratio` and :func:`slip_angle` (plain floats
take a :mod:`math` path, arrays broadcast through numpy; neither validates). :class:`SlipModel`
holds the hyperparameters, validates its inputs and delegates.

Assumptions (the paper does not state them):

- m0 = 60 kg, the mass the paper holds fixed in its Fig. 3. Configurable as ``reference_mass``.
- The model has a domain |γ| <= ``max_slope`` (default 20°; the paper's data reach 15°), chosen
  so that tan(a2·γ) and tan(b2·γ) stay finite (with Table 2, tan(3.6476·γ) diverges at 24.7°).
- The model's domain in mass is 0 < m <= ``max_mass_ratio`` · m0 (default 10, 600 kg with
  m0 = 60 kg; the paper's rover carries 40-80 kg). A model whose terms overflow anywhere in the
  domain (``exp(-a4·k_m)`` with a4 = -1000 overflows from k_m = 0.71) is refused when it is
  made or read from a file, naming the coefficient; a mass beyond the domain is a
  :class:`~ompl_slip.errors.ModelDomainError`, as a slope beyond ``max_slope`` is.
"""

from __future__ import annotations

import json
import logging
import math
import os
from dataclasses import dataclass, field
from typing import Any, Sequence, Union

import numpy as np

from ompl_slip.errors import ModelDomainError, ModelFileError, ParameterError
from ompl_slip.inputs import check_input_file
from ompl_slip.outputs import atomic_write
from ompl_slip.tolerances import TOL
from ompl_slip.validation import check_finite, check_positive

__all__ = [
    "TABLE2_A",
    "TABLE2_B",
    "DEFAULT_REFERENCE_MASS",
    "DEFAULT_MAX_SLOPE",
    "DEFAULT_MAX_MASS_RATIO",
    "MODEL_FILE_FORMAT",
    "MODEL_FILE_VERSION",
    "SlipModel",
    "slip_ratio",
    "slip_angle",
    "read_model_file",
    "model_from_dict",
    "MODEL_FILE_KEYS",
]

logger = logging.getLogger(__name__)

ArrayLike = Union[float, np.ndarray]

#: Table 2 hyperparameters a1..a5 of the slip-ratio model (Eq. 3).
TABLE2_A: tuple[float, ...] = (0.3988, 3.6476, 1.4396, 1.5659, -0.0335)
#: Table 2 hyperparameters b1..b5 of the slip-angle model (Eq. 4).
TABLE2_B: tuple[float, ...] = (0.4255, -3.3654, 1.3634, 1.1243, -0.0065)
#: Reference mass m0 [kg]. OUR assumption: the paper never states m0; 60 kg is the mass it
#: holds fixed in Fig. 3.
DEFAULT_REFERENCE_MASS: float = 60.0
#: Default model domain |slope| <= 20° [rad]; the paper's data reach 15°.
DEFAULT_MAX_SLOPE: float = math.radians(20.0)
#: Default model domain in mass: m / m0 <= 10 (600 kg with m0 = 60 kg). OUR assumption: the
#: paper's rover carries 40-80 kg; the bound makes "no term overflows in the domain" checkable.
DEFAULT_MAX_MASS_RATIO: float = 10.0
#: Largest model file read (bytes): a model file is a few hundred bytes.
MAX_MODEL_FILE_BYTES = 1 << 20

#: ``format`` field of a model file.
MODEL_FILE_FORMAT = "ompl-slip-model"
#: ``version`` field of a model file this code writes and reads.
MODEL_FILE_VERSION = 1

# Types that take the math (non-numpy) path. np.float64 subclasses float but type() differs.
_SCALAR_TYPES = frozenset({float, int, np.float64, np.float32, np.int64, np.int32})
_HALF_PI = 0.5 * math.pi
_INF = math.inf
# Module-level aliases: one global lookup instead of a global plus an attribute per call.
_tan, _cos, _sin, _tanh, _exp = math.tan, math.cos, math.sin, math.tanh, math.exp


# --------------------------------------------------------------------------------------------
# Array helpers (shared with risk.py, dataset.py and fitting.py)
# --------------------------------------------------------------------------------------------


def _check_params(name: str, values: Any) -> tuple[float, ...]:
    """Return 5 hyperparameters as a tuple of finite floats or raise ParameterError."""
    try:
        items = list(values)
    except TypeError:
        raise ParameterError(f"{name} must be a sequence of 5 real numbers, got {values!r}") from None
    if len(items) != 5:
        raise ParameterError(f"{name} must have 5 values ({name}1..{name}5), got {len(items)}")
    return tuple(check_finite(f"{name}{i + 1}", v) for i, v in enumerate(items))


def _as_float_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array; NaN or a non-numeric value raises ParameterError naming it."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number or array, got {value!r}") from None
    nan = np.isnan(arr)
    if nan.any():
        if arr.ndim == 0:
            raise ParameterError(f"{name} is NaN; expected a real number")
        raise ParameterError(f"{name} contains NaN ({int(nan.sum())} of {arr.size} values)")
    return arr


def _first(values: np.ndarray, bad: np.ndarray) -> float:
    """The first of ``values`` where ``bad`` (both broadcast to at least 1-d), for messages."""
    return float(np.broadcast_to(values, bad.shape)[bad].flat[0]) if bad.ndim else float(values)


def _unwrap(arr: np.ndarray) -> ArrayLike:
    """A 0-d result back to a Python float; arrays unchanged."""
    return float(arr) if arr.ndim == 0 else arr


# --------------------------------------------------------------------------------------------
# Pure functions (Eqs. 3 and 4)
# --------------------------------------------------------------------------------------------


def _slip_term(slope, direction, omega, k_m, p, xp):
    """p1·tan(p2·γ)·direction·tanh(p3·ω)·exp(-p4·k_m) + p5 with module ``xp`` (math or numpy)."""
    p1, p2, p3, p4, p5 = p
    return p1 * xp.tan(p2 * slope) * direction * xp.tanh(p3 * omega) * xp.exp(-p4 * k_m) + p5


def slip_ratio(slope: ArrayLike, heading: ArrayLike, omega: ArrayLike, k_m: ArrayLike,
               a: Sequence[float] = TABLE2_A) -> ArrayLike:
    """Slip ratio s of Eq. 3 (no validation; see :meth:`SlipModel.slip_ratio`).

    ``s = a1·tan(a2·γ)·cos(ψ)·tanh(a3·ω)·exp(-a4·k_m) + a5``

    Parameters
    ----------
    slope : float or array, rad
        Signed slope γ, positive when the direction of travel climbs.
    heading : float or array, rad
        Heading ψ relative to the fall line, in [0, π/2].
    omega : float or array, rad/s
        Wheel angular speed ω (>= 0).
    k_m : float or array, 1
        Mass ratio m / m0.
    a : sequence of 5 floats
        Hyperparameters a1..a5 (default: Table 2).

    Returns
    -------
    float or array, 1
        Slip ratio; a float when every input is a scalar, else the broadcast array.
        Outside |a2·γ| < π/2 the value is meaningless (tan wraps around); this function does
        not check it.
    """
    S = _SCALAR_TYPES
    if type(slope) in S and type(heading) in S and type(omega) in S and type(k_m) in S:
        return _slip_term(slope, _cos(heading), omega, k_m, a, math)
    return _slip_term(np.asarray(slope, dtype=float), np.cos(heading), omega, k_m, a, np)


def slip_angle(slope: ArrayLike, heading: ArrayLike, omega: ArrayLike, k_m: ArrayLike,
               b: Sequence[float] = TABLE2_B) -> ArrayLike:
    """Slip angle β of Eq. 4 (no validation; see :meth:`SlipModel.slip_angle`).

    ``β = b1·tan(b2·γ)·sin(ψ)·tanh(b3·ω)·exp(-b4·k_m) + b5``

    Parameters as in :func:`slip_ratio`, with ``b`` (b1..b5, default: Table 2) for ``a``.

    Returns
    -------
    float or array, rad
        Slip angle; a float when every input is a scalar, else the broadcast array.
        Outside |b2·γ| < π/2 the value is meaningless; this function does not check it.
    """
    S = _SCALAR_TYPES
    if type(slope) in S and type(heading) in S and type(omega) in S and type(k_m) in S:
        return _slip_term(slope, _sin(heading), omega, k_m, b, math)
    return _slip_term(np.asarray(slope, dtype=float), np.sin(heading), omega, k_m, b, np)


def _check_no_overflow(name: str, p: tuple[float, ...], max_slope: float, k_max: float) -> None:
    """Raise unless p1·tan(p2·γ)·(cos|sin)ψ·tanh(p3·ω)·exp(-p4·k_m) + p5 is finite on the domain.

    The largest magnitude over |γ| <= max_slope, any ψ and ω, 0 < k_m <= k_max is
    |p1|·tan(|p2|·max_slope)·exp(max(0, -p4·k_max)) + |p5| (tanh, cos and sin are at most 1).
    """
    p1, p2, _, p4, p5 = p
    exponent = max(0.0, -p4 * k_max)
    try:
        growth = math.exp(exponent)
    except OverflowError:
        raise ParameterError(
            f"{name}4 = {p4!r} makes exp(-{name}4 * m/m0) overflow inside the model's mass domain "
            f"(m/m0 up to max_mass_ratio = {k_max:g}; it overflows from m/m0 = {709.78 / -p4:.3g})") from None
    term = abs(p1) * math.tan(abs(p2) * max_slope) * growth
    if not math.isfinite(term):
        raise ParameterError(f"{name}1 = {p1!r} makes the {name}-term overflow inside the model's domain "
                             f"(|{name}1| * tan(|{name}2| * max_slope) * exp({exponent:.4g}) is not finite)")
    if not math.isfinite(term + abs(p5)):
        raise ParameterError(f"{name}5 = {p5!r} makes the {name}-model overflow inside its domain "
                             f"(|{name}5| + the largest term {term:.3g} is not finite)")


# --------------------------------------------------------------------------------------------
# SlipModel
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SlipModel:
    """The slip model of Eqs. 3-4 with its hyperparameters and its domain.

    Parameters
    ----------
    a : sequence of 5 floats
        Slip-ratio hyperparameters a1..a5 (default: Table 2).
    b : sequence of 5 floats
        Slip-angle hyperparameters b1..b5 (default: Table 2).
    reference_mass : float, kg
        m0 in k_m = m / m0. Default 60 kg: OUR assumption, the paper does not state m0
        (60 kg is the mass it holds fixed in Fig. 3).
    max_slope : float, rad
        Domain |slope| <= max_slope (default 20°). Must satisfy |a2|·max_slope < π/2 and
        |b2|·max_slope < π/2 so that tan stays finite inside the domain.
    max_mass_ratio : float, 1
        Domain 0 < mass <= max_mass_ratio · reference_mass (default 10). No term of Eqs. 3-4
        may overflow anywhere in the domain (checked here, naming the coefficient).

    Notes
    -----
    Inputs of :meth:`slip_ratio`, :meth:`slip_angle` and :meth:`slip`:

    - ``slope`` γ [rad], signed, positive when the direction of travel climbs; |γ| <= max_slope.
    - ``heading`` ψ [rad] relative to the fall line, in [0, π/2] (0 = along the fall line).
    - ``omega`` ω [rad/s] wheel angular speed, >= 0 (for a reversing rover pass |ω| and sign
      the slope by the actual direction of travel).
    - ``mass`` m [kg] total mass, in (0, max_mass_ratio · reference_mass].

    Scalars in give floats out through :mod:`math` (no numpy overhead, for OMPL callbacks);
    arrays broadcast. Inputs outside the domain raise :class:`~ompl_slip.errors.ModelDomainError`
    (use :meth:`in_domain` to mask grids first); NaN raises
    :class:`~ompl_slip.errors.ParameterError` naming the argument.
    """

    a: tuple[float, ...] = TABLE2_A
    b: tuple[float, ...] = TABLE2_B
    reference_mass: float = DEFAULT_REFERENCE_MASS
    max_slope: float = DEFAULT_MAX_SLOPE
    max_mass_ratio: float = DEFAULT_MAX_MASS_RATIO
    _max_mass: float = field(init=False, repr=False, compare=False)
    _inv_m0: float = field(init=False, repr=False, compare=False)
    _heading_max: float = field(init=False, repr=False, compare=False)
    _heading_slack: float = field(init=False, repr=False, compare=False)
    _mass_rate_a: float = field(init=False, repr=False, compare=False)
    _mass_rate_b: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        a = _check_params("a", self.a)
        b = _check_params("b", self.b)
        m0 = check_positive("reference_mass", self.reference_mass, "kg")
        max_slope = check_positive("max_slope", self.max_slope, "rad")
        if max_slope >= _HALF_PI:
            raise ParameterError(f"max_slope must be < pi/2 rad (90 deg), got {max_slope!r} rad")
        for name, p in (("a", a), ("b", b)):
            if abs(p[1]) * max_slope >= _HALF_PI:
                limit = math.degrees(_HALF_PI / abs(p[1]))
                raise ParameterError(
                    f"|{name}2| * max_slope must be < pi/2 so that tan({name}2*slope) stays finite "
                    f"inside the domain; got |{name}2| = {abs(p[1])!r} and max_slope = "
                    f"{math.degrees(max_slope):.4g} deg, reduce max_slope below {limit:.4g} deg")
        k_max = check_positive("max_mass_ratio", self.max_mass_ratio)
        for name, p in (("a", a), ("b", b)):
            _check_no_overflow(name, p, max_slope, k_max)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "reference_mass", m0)
        object.__setattr__(self, "max_slope", max_slope)
        object.__setattr__(self, "max_mass_ratio", k_max)
        object.__setattr__(self, "_max_mass", k_max * m0)
        object.__setattr__(self, "_inv_m0", 1.0 / m0)
        object.__setattr__(self, "_heading_max", _HALF_PI + TOL.heading_slack)
        object.__setattr__(self, "_heading_slack", TOL.heading_slack)
        # exp(-a4 * m / m0) = exp(_mass_rate_a * m): one multiply per call instead of three.
        object.__setattr__(self, "_mass_rate_a", -a[3] / m0)
        object.__setattr__(self, "_mass_rate_b", -b[3] / m0)

    # ---- domain -------------------------------------------------------------------------

    def in_domain(self, slope: ArrayLike) -> Union[bool, np.ndarray]:
        """Whether |slope| <= max_slope (NaN is outside).

        Parameters
        ----------
        slope : float or array, rad

        Returns
        -------
        bool or bool array
        """
        if type(slope) in _SCALAR_TYPES:
            return bool(-self.max_slope <= slope <= self.max_slope)
        out = np.abs(np.asarray(slope, dtype=float)) <= self.max_slope
        return bool(out) if out.ndim == 0 else out

    def _check_inputs(self, slope: Any, heading: Any, omega: Any, mass: Any) -> tuple:
        """Validate (scalars or arrays) and return float arrays; raise a named error."""
        arrs = tuple(_as_float_array(n, v) for n, v in
                     (("slope", slope), ("heading", heading), ("omega", omega), ("mass", mass)))
        g, psi, w, m = arrs
        bad = np.abs(g) > self.max_slope
        if bad.any():
            vals = np.atleast_1d(g)[np.atleast_1d(bad)]
            worst = float(vals[np.argmax(np.abs(vals))])
            what = (f"slope {worst:.6g} rad ({math.degrees(worst):.4g} deg) is" if g.ndim == 0 else
                    f"slope: {vals.size} of {g.size} values are")
            largest = "" if g.ndim == 0 else f" (largest {math.degrees(worst):.4g} deg)"
            raise ModelDomainError(
                f"{what} outside the model domain |slope| <= {self.max_slope:.6g} rad "
                f"({math.degrees(self.max_slope):.4g} deg){largest}; mask with SlipModel.in_domain()")
        bad = (psi < -TOL.heading_slack) | (psi > self._heading_max)
        if bad.any():
            worst = _first(psi, bad)
            raise ModelDomainError(
                f"heading must lie in [0, pi/2] rad (relative to the fall line), got {worst:.6g} "
                f"rad ({math.degrees(worst):.4g} deg)")
        bad = ~((w >= 0.0) & np.isfinite(w))
        if bad.any():
            raise ModelDomainError(
                f"omega must be a finite wheel angular speed >= 0 rad/s, got {_first(w, bad)!r} "
                "(for reversing, pass |omega| and sign the slope by the direction of travel)")
        bad = ~((m > 0.0) & np.isfinite(m))
        if bad.any():
            raise ParameterError(f"mass must be finite and > 0 kg, got {_first(m, bad)!r}")
        self.check_mass(np.max(m))
        return arrs

    def check_mass(self, mass: Any, name: str = "mass") -> float:
        """Return ``mass`` [kg] as a float, or raise unless it lies in the model's mass domain.

        Raises
        ------
        ParameterError
            Not a finite number > 0.
        ModelDomainError
            Above ``max_mass_ratio`` · ``reference_mass``.
        """
        m = check_positive(name, mass, "kg")
        if m > self._max_mass:
            raise ModelDomainError(
                f"{name} {m:g} kg is outside the slip model's domain: at most max_mass_ratio x "
                f"reference_mass = {self.max_mass_ratio:g} x {self.reference_mass:g} = "
                f"{self._max_mass:g} kg")
        return m

    # ---- evaluation ---------------------------------------------------------------------
    # The scalar branches inline Eqs. 3-4 (the same arithmetic as slip_ratio / slip_angle, with
    # exp(-a4·m/m0) folded to exp(_mass_rate_a·m)) and validate with chained comparisons, which
    # are also False for NaN, so that one state costs ~1.5 us instead of numpy's ~10 us (single
    # states: `ompl-slip model`, user code; benchmarks/bench_model.py's scalar target). The
    # planner's checker does not call them: it reads the precomputed risk table. Anything else
    # (arrays, a failed check) goes through _check_inputs and the pure functions.

    def slip_ratio(self, slope: ArrayLike, heading: ArrayLike, omega: ArrayLike,
                   mass: ArrayLike) -> ArrayLike:
        """Slip ratio s of Eq. 3.

        Parameters
        ----------
        slope : float or array, rad
            Signed slope, positive when the direction of travel climbs; |slope| <= max_slope.
        heading : float or array, rad
            Heading relative to the fall line, in [0, π/2].
        omega : float or array, rad/s
            Wheel angular speed, >= 0.
        mass : float or array, kg
            Total mass, > 0.

        Returns
        -------
        float or array, 1
        """
        return self._term(self.a, self._mass_rate_a, _cos, slip_ratio, slope, heading, omega, mass)

    def slip_angle(self, slope: ArrayLike, heading: ArrayLike, omega: ArrayLike,
                   mass: ArrayLike) -> ArrayLike:
        """Slip angle β of Eq. 4. Parameters and errors as in :meth:`slip_ratio`.

        Returns
        -------
        float or array, rad
        """
        return self._term(self.b, self._mass_rate_b, _sin, slip_angle, slope, heading, omega, mass)

    def _term(self, p, mass_rate, trig, pure, slope, heading, omega, mass):
        """One of Eqs. 3-4 (coefficients ``p``, ``trig`` of the heading): inline for valid
        scalars, else validated and through the pure function ``pure``."""
        S = _SCALAR_TYPES
        if type(slope) in S and type(heading) in S and type(omega) in S and type(mass) in S:
            ms = self.max_slope
            if (-ms <= slope <= ms and -self._heading_slack <= heading <= self._heading_max
                    and 0.0 <= omega < _INF and 0.0 < mass <= self._max_mass):
                p1, p2, p3, _, p5 = p
                return (p1 * _tan(p2 * slope) * trig(heading) * _tanh(p3 * omega)
                        * _exp(mass_rate * mass) + p5)
        g, psi, w, m = self._check_inputs(slope, heading, omega, mass)
        return _unwrap(np.asarray(pure(g, psi, w, m * self._inv_m0, p)))

    def slip(self, slope: ArrayLike, heading: ArrayLike, omega: ArrayLike,
             mass: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
        """Both slip ratio s (Eq. 3) and slip angle β (Eq. 4), validating the inputs once.

        Parameters and errors as in :meth:`slip_ratio`.

        Returns
        -------
        s : float or array, 1
        beta : float or array, rad
        """
        S = _SCALAR_TYPES
        if type(slope) in S and type(heading) in S and type(omega) in S and type(mass) in S:
            ms = self.max_slope
            if (-ms <= slope <= ms and -self._heading_slack <= heading <= self._heading_max
                    and 0.0 <= omega < _INF and 0.0 < mass <= self._max_mass):
                a1, a2, a3, _, a5 = self.a
                b1, b2, b3, _, b5 = self.b
                return ((a1 * _tan(a2 * slope) * _cos(heading) * _tanh(a3 * omega)
                         * _exp(self._mass_rate_a * mass) + a5),
                        (b1 * _tan(b2 * slope) * _sin(heading) * _tanh(b3 * omega)
                         * _exp(self._mass_rate_b * mass) + b5))
        g, psi, w, m = self._check_inputs(slope, heading, omega, mass)
        k_m = m * self._inv_m0
        return (_unwrap(np.asarray(slip_ratio(g, psi, w, k_m, self.a))),
                _unwrap(np.asarray(slip_angle(g, psi, w, k_m, self.b))))

    # ---- files --------------------------------------------------------------------------

    def to_dict(self, metadata: "dict[str, Any] | None" = None) -> dict[str, Any]:
        """The model-file content (see :meth:`save`) as a dict."""
        out: dict[str, Any] = {
            "format": MODEL_FILE_FORMAT,
            "version": MODEL_FILE_VERSION,
            "a": list(self.a),
            "b": list(self.b),
            "reference_mass_kg": self.reference_mass,
            "max_slope_deg": math.degrees(self.max_slope),
            "max_mass_ratio": self.max_mass_ratio,
        }
        if metadata:
            out["metadata"] = dict(metadata)
        return out

    def save(self, path: "str | os.PathLike[str]", metadata: "dict[str, Any] | None" = None) -> None:
        """Write the model to a small JSON file.

        Schema (version 1)::

            {"format": "ompl-slip-model", "version": 1,
             "a": [a1, a2, a3, a4, a5], "b": [b1, b2, b3, b4, b5],
             "reference_mass_kg": 60.0, "max_slope_deg": 20.0,
             "max_mass_ratio": 10.0,     # optional (default 10)
             "metadata": {...}}            # optional, e.g. fit RMSEs and the dataset path

        Parameters
        ----------
        path : str or path-like
        metadata : dict, optional
            JSON-serialisable extra information (ignored by :meth:`load`).
        """
        text = json.dumps(self.to_dict(metadata), indent=2) + "\n"
        with atomic_write(path, what="model file") as fh:
            fh.write(text)
        logger.info("wrote slip model to %s", os.fspath(path))

    @classmethod
    def load(cls, path: "str | os.PathLike[str]") -> "SlipModel":
        """Read a model file written by :meth:`save`; a bad file raises ModelFileError naming it."""
        return read_model_file(path)[0]


def read_model_file(path: "str | os.PathLike[str]") -> tuple[SlipModel, dict[str, Any]]:
    """Read a model file (see :meth:`SlipModel.save`).

    Returns
    -------
    model : SlipModel
    metadata : dict
        The file's ``metadata`` object, empty when absent.

    Raises
    ------
    ModelFileError
        One line naming the file: missing, not JSON, wrong format/version, missing or bad field.
    """
    name = os.fspath(path)
    check_input_file(path, "model file", ModelFileError)
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_MODEL_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ModelFileError(f"{name}: no such model file") from None
    except OSError as exc:
        raise ModelFileError(f"{name}: cannot read model file: {exc.strerror or exc}") from None
    if len(data) > MAX_MODEL_FILE_BYTES:
        raise ModelFileError(f"{name}: not a model file (larger than {MAX_MODEL_FILE_BYTES} bytes; "
                             "a model file is a few hundred)")
    try:
        doc = json.loads(data.decode("utf-8-sig"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{name}: not a JSON model file ({str(exc).splitlines()[0]})") from None
    except RecursionError:
        raise ModelFileError(f"{name}: not a model file (JSON nested too deeply)") from None
    except ValueError as exc:           # an integer of more than 4300 digits
        raise ModelFileError(f"{name}: not a model file ({str(exc).splitlines()[0]})") from None
    return model_from_dict(doc, name)


#: The keys of a model file (:meth:`SlipModel.save`); any other is refused, naming the valid ones
#: (a misspelt ``"refrence_mass_kg"`` would otherwise leave the default in place silently).
MODEL_FILE_KEYS = ("format", "version", "a", "b", "reference_mass_kg", "max_slope_deg", "max_mass_ratio", "metadata")


def model_from_dict(doc: Any, name: str = "model") -> tuple[SlipModel, dict[str, Any]]:
    """The model and metadata of a model file's content (:meth:`SlipModel.to_dict`), or a one-line
    ModelFileError prefixed with ``name`` (the file, or ``PLAN.json: slip_model``)."""
    if not isinstance(doc, dict) or doc.get("format") != MODEL_FILE_FORMAT:
        raise ModelFileError(f"{name}: not an ompl-slip model file (expected \"format\": "
                             f"\"{MODEL_FILE_FORMAT}\")")
    if doc.get("version") != MODEL_FILE_VERSION:
        raise ModelFileError(f"{name}: unsupported model file version {doc.get('version')!r} "
                             f"(this code reads version {MODEL_FILE_VERSION})")
    unknown = [k for k in doc if k not in MODEL_FILE_KEYS]
    if unknown:
        raise ModelFileError(f"{name}: unknown key(s) {', '.join(repr(k)[:60] for k in unknown[:5])}; "
                             f"valid: {', '.join(MODEL_FILE_KEYS)}")
    missing = [k for k in ("a", "b", "reference_mass_kg", "max_slope_deg") if k not in doc]
    if missing:
        raise ModelFileError(f"{name}: model file lacks field(s) {', '.join(missing)}")
    metadata = doc.get("metadata", {})
    if not isinstance(metadata, dict):
        raise ModelFileError(f"{name}: \"metadata\" must be a JSON object")
    try:
        max_slope = math.radians(check_finite("max_slope_deg", doc["max_slope_deg"]))
        model = SlipModel(a=doc["a"], b=doc["b"], reference_mass=doc["reference_mass_kg"],
                          max_slope=max_slope,
                          max_mass_ratio=doc.get("max_mass_ratio", DEFAULT_MAX_MASS_RATIO))
    except ParameterError as exc:
        raise ModelFileError(f"{name}: {exc}") from None
    return model, metadata
