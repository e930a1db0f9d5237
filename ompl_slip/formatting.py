"""How numbers read on the screen: coordinates in fixed point, risks that never round up to their
threshold. One place, for the library's errors and the command line's reports."""

from __future__ import annotations

import math

__all__ = ["coord", "risk"]


def coord(value: float, decimals: int = 3) -> str:
    """A coordinate (m) in fixed point, to ``decimals`` places with trailing zeros dropped:
    ``10.0 -> "10"``, ``4212345.6789 -> "4212345.679"`` (``:g`` printed UTM northings as
    ``4.21235e+06``)."""
    if not math.isfinite(value):
        return f"{value}"
    text = f"{value:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def risk(value: float, decimals: int = 4) -> str:
    """A risk rho (threshold 1) to ``decimals`` places, with more places where fewer would round
    a value below 1 up to 1 (``0.99996 -> "0.99996"``, not ``"1.0000"``), and ``"< 1"`` past 12
    places."""
    if not math.isfinite(value) or value >= 1.0:
        return f"{value:.{decimals}f}"
    for d in range(decimals, 13):
        text = f"{value:.{d}f}"
        if float(text) < 1.0:
            return text
    return "< 1"


def sigmas(uncertainty) -> str:
    """The declared input errors of an :class:`~ompl_slip.safety.uncertainty.InputUncertainty` in words,
    the non-zero ones only: ``"sigma slope 2 deg, mass 10 kg"`` (a slope raster by its largest
    value); ``"none"`` when none is declared."""
    import numpy as np

    slope = uncertainty.slope
    parts = []
    if np.ndim(slope):
        parts.append(f"slope raster {slope.shape[0]} x {slope.shape[1]} (up to "
                     f"{float(np.nanmax(slope, initial=0.0)):g} deg)")
    elif slope > 0.0:
        parts.append(f"slope {slope:g} deg")
    for name, value, unit in (("heading", uncertainty.heading, " deg"), ("mass", uncertainty.mass, " kg"),
                              ("speed", 100.0 * uncertainty.speed, " %"),
                              ("a1", 100.0 * uncertainty.slip_scale, " %"),
                              ("b1", 100.0 * uncertainty.angle_scale, " %")):
        if value > 0.0:
            parts.append(f"{name} {value:g}{unit}")
    return "sigma " + ", ".join(parts) if parts else "none"
