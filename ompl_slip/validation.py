"""Checks at the boundary: each names the argument, what was expected and what came.

Used by the frozen parameter dataclasses and the public functions (python-control's
``_ssmatrix`` style). Every failure is a :class:`~ompl_slip.errors.ParameterError`.
"""

from __future__ import annotations

import math
from typing import Any

from ompl_slip.errors import ParameterError


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def _in(unit: str) -> str:
    return f" (in {unit})" if unit else ""


def check_finite(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number (bools are not)."""
    if isinstance(value, bool):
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
    if isinstance(value, bool) or not isinstance(value, int | float) or int(value) != value:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)
