"""Named numerical tolerances, shared by the code and the tests (like trimesh's ToleranceMesh).

Add a field here rather than writing a bare number in code or tests; say what it bounds.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Tolerances used across ompl_slip.

    Attributes
    ----------
    zero : float
        Absolute tolerance for values that are zero up to floating-point rounding.
    """

    zero: float = 1e-12


TOL = Tolerances()
