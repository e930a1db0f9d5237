"""Throughput of a fleet plan: the numbers to compare fleets by.

Pure arithmetic on a :class:`~ompl_slip.fleet.result.FleetPlan`:

- ``makespan_s``: when the last rover ends its last leg;
- ``delivered_kg``: the cargo every leg carries to its goal; ``kg_per_hour``: that over the makespan;
- per rover: ``finish_s``, ``waiting_s`` (finish minus its chain of legs alone: stands plus the
  grid's rounding), its chain alone and its chain of lower bounds;
- ``makespan_over_bound``: the makespan over the longest rover's chain of certified lower bounds
  (:func:`ompl_slip.safety.lower_bound.lower_bound` of each leg from where it starts): no fleet can finish
  faster than that chain, so this is how far the plan is from any possible plan (>= 1);
- ``makespan_over_alone``: the makespan over the longest rover's chain of its legs planned alone:
  what coordinating costs, the planner's own looseness set apart.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["ratio", "throughput"]


def ratio(a: float, b: float) -> float:
    """``a / b``, NaN when b is 0 or not finite."""
    return a / b if b > 0.0 and math.isfinite(b) else math.nan


def throughput(plan) -> dict[str, Any]:
    """The throughput summary of a :class:`~ompl_slip.fleet.result.FleetPlan` (module docstring)."""
    makespan = plan.makespan
    delivered = plan.spec.delivered_kg
    longest_bound = max(r.lower_bound_s for r in plan.rovers)
    longest_alone = max(r.alone_s for r in plan.rovers)
    return {
        "rovers_n": len(plan.rovers), "legs_n": sum(len(r.legs) for r in plan.rovers),
        "makespan_s": makespan, "delivered_kg": delivered,
        "kg_per_hour": ratio(delivered * 3600.0, makespan),
        "longest_chain_bound_s": longest_bound, "longest_chain_alone_s": longest_alone,
        "makespan_over_bound": ratio(makespan, longest_bound),
        "makespan_over_alone": ratio(makespan, longest_alone),
        "waiting_s": {r.name: r.waiting_s for r in plan.rovers},
        "total_waiting_s": sum(r.waiting_s for r in plan.rovers),
    }
