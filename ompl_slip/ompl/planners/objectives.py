"""Costs for optimising planners: travel time, or time plus integrated slip risk."""

from __future__ import annotations

from typing import Any, Callable


def risk_weighted_cost(checker: Any, weight: float) -> Callable[[Any, Any, float, Any], float]:
    """Motion cost ``duration * (1 + weight * mean of max(rho_s, rho_beta))`` for SST.

    That is travel time plus ``weight`` times the time integral of the larger risk, the
    integral taken by the trapezoid rule over the motion's two ends; each end's risks are
    evaluated exactly at its pose with the motion's control.

    Parameters
    ----------
    checker : SlipRiskValidityChecker
    weight : float
        Seconds of travel that one unit of risk held for one second is worth.
    """
    pose_risks = checker.pose_risks

    def cost(state_from: Any, control: Any, duration: float, state_to: Any) -> float:
        wl, wr = control[0], control[1]
        total = 0.0
        for s in (state_from, state_to):
            rs, rb = pose_risks(s.getX(), s.getY(), s.getYaw(), wl, wr)
            total += max(rs, rb)
        return float(duration) * (1.0 + weight * 0.5 * total)

    return cost
