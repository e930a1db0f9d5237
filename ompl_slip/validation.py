"""Checks at the boundary: each names the argument, what was expected and what came.

Used by the frozen parameter dataclasses and the public functions (python-control's
``_ssmatrix`` style). Every failure is a :class:`~ompl_slip.errors.ParameterError`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def _in(unit: str) -> str:
    return f" (in {unit})" if unit else ""


def _not_a_number(value: Any) -> bool:
    """Booleans (numpy's too) and text convert to float but are not numbers here."""
    return isinstance(value, bool | np.bool_ | str | bytes)


def check_finite(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number.

    Booleans (``True`` and ``numpy.bool_``) and strings (``"5"``) are refused although
    ``float()`` takes them: they are mistakes, not numbers.
    """
    if _not_a_number(value):
        raise ParameterError(f"{name} must be a finite real number{_in(unit)}, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a finite real number{_in(unit)}, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be a finite real number{_in(unit)}, got {value!r}")
    return v


def check_positive(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not finite and > 0."""
    v = check_finite(name, value, unit)
    if not v > 0.0:
        raise ParameterError(f"{name} must be > 0{_unit(unit)}, got {value!r}")
    return v


def check_nonnegative(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not finite and >= 0."""
    v = check_finite(name, value, unit)
    if not v >= 0.0:
        raise ParameterError(f"{name} must be >= 0{_unit(unit)}, got {value!r}")
    return v


def check_probability(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise if it is not a probability in [0, 1]."""
    v = check_finite(name, value)
    if not 0.0 <= v <= 1.0:
        raise ParameterError(f"{name} must be a probability in [0, 1], got {value!r}")
    return v


def check_int_at_least(name: str, value: Any, minimum: int) -> int:
    """Return ``value`` as an int, or raise if it is not an integer >= ``minimum``."""
    if _not_a_number(value) or not isinstance(value, int | float | np.integer | np.floating) \
            or not math.isfinite(value) or int(value) != value:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


#: Largest seed accepted anywhere (``seed``, ``--seed``): OMPL is handed ``seed + 1`` (it refuses
#: 0) as a ``std::uint_fast32_t``, which is 32 bits wide on some platforms, so seeds stay below
#: 2**32 - 1 and a seed means the same run on every platform.
MAX_SEED = 2**32 - 2


def check_seed(name: str, value: Any) -> int:
    """Return ``value`` as an int, or raise if it is not an integer seed in [0, MAX_SEED].

    Booleans and floats are refused (``seed=1.0`` is almost always a mistake); numpy integers
    are accepted.
    """
    if _not_a_number(value) or not hasattr(value, "__index__"):
        raise ParameterError(f"{name} must be an integer in [0, {MAX_SEED}], got {value!r}")
    v = value.__index__()
    if not 0 <= v <= MAX_SEED:
        raise ParameterError(f"{name} must be an integer in [0, {MAX_SEED}], got {v}")
    return v
