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


#: Longest time budget accepted anywhere (``time_limit``, ``--time``, a campaign's
#: ``timeout_margin``), s: 30 days. OMPL turns a budget into a deadline on a clock of
#: nanoseconds since its epoch, which overflows for budgets from about 7.4e9 s (it then reports a
#: timeout at once); a cap well below that keeps every budget honest, and a month is longer than
#: any plan a mission desk waits for.
MAX_TIME_LIMIT = 30 * 86400.0


def check_time_limit(name: str, value: Any, *, zero: bool = False) -> float:
    """Return ``value`` as a time budget in s, in (0, MAX_TIME_LIMIT] (``zero``: [0, ...])."""
    v = check_nonnegative(name, value, "s") if zero else check_positive(name, value, "s")
    if v > MAX_TIME_LIMIT:
        raise ParameterError(f"{name} must be at most {MAX_TIME_LIMIT:g} s (30 days), got {v:g}")
    return v


#: Most seeds one campaign case runs, and most runs one campaign holds (``seeds``, ``--seeds``):
#: checked before any run is listed, so that a mistyped count is a one-line error, not minutes of
#: work and gigabytes of memory before the first run (a campaign of a million runs at 10 s each
#: is four months of one core).
MAX_CAMPAIGN_SEEDS = 100_000
MAX_CAMPAIGN_RUNS = 1_000_000
