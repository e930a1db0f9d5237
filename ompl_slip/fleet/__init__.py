"""A fleet of cargo rovers on one site: every leg safe at its mass, the rovers never closer than
the separation (docs/fleet.md).

- :mod:`~ompl_slip.fleet.spec`: the fleet's task, validated (:func:`load_fleet_spec`);
- :mod:`~ompl_slip.fleet.reservations`: space-time reservations and the stop-and-go schedule of a path;
- :mod:`~ompl_slip.fleet.prioritized`: prioritised planning (:func:`plan_fleet`);
- :mod:`~ompl_slip.fleet.result`: the plan and its file (:class:`FleetPlan`);
- :mod:`~ompl_slip.fleet.verify`: :func:`verify_fleet`, independent of the planner;
- :mod:`~ompl_slip.fleet.summary`: throughput.
"""

from ompl_slip.fleet.prioritized import coordinate, plan_alone, plan_fleet
from ompl_slip.fleet.result import FleetLeg, FleetPlan, RoverPlan
from ompl_slip.fleet.spec import FleetSpec, LegSpec, RoverSpec, fleet_spec_from_dict, load_fleet_spec
from ompl_slip.fleet.summary import throughput
from ompl_slip.fleet.verify import FleetVerification, verify_fleet

__all__ = ["FleetLeg", "FleetPlan", "FleetSpec", "FleetVerification", "LegSpec", "RoverPlan", "RoverSpec",
           "coordinate", "fleet_spec_from_dict", "load_fleet_spec", "plan_alone", "plan_fleet", "throughput",
           "verify_fleet"]
