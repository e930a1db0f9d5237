"""``verify_fleet``: a fleet plan re-checked independently of the planner that made it.

Shares nothing with the coordination but the spec: every leg is re-simulated from its controls
on the terrain's source surface at the leg's mass (:meth:`ompl_slip.planning.problem.Problem.verify`, the
single-rover verification: every sample's risk below 1, the segment ends where the states say,
the end within the goal tolerance); the legs must chain (each starts where the previous one
ended, not before it ended; the first at the rover's start); standing is checked where the rover
stands before each leg and at its last goal (its risk at zero speed); and every pair of rovers' centres is measured at
every instant of a fine time grid (default every 0.1 s, from 0 to the makespan, standing rovers
included), the positions from :func:`ompl_slip.motion.trajectory.simulate`'s dense re-simulation
(:meth:`FleetPlan.positions`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ompl_slip.fleet.result import FleetPlan
from ompl_slip.motion.trajectory import simulate

__all__ = ["DEFAULT_CHECK_DT", "FleetVerification", "verify_fleet"]

#: Time grid of the separation check (s).
DEFAULT_CHECK_DT = 0.1
#: Largest distance (m) between a leg's first state and where the previous leg ended (or the start).
CHAIN_TOLERANCE = 1e-6


@dataclass(frozen=True)
class FleetVerification:
    """Outcome of :func:`verify_fleet`.

    Attributes
    ----------
    passed : bool
        Every leg passed, the legs chain, the stands are safe and the separation holds.
    legs_passed : int
        Legs whose re-simulation passed (of ``legs``).
    legs : int
    max_rho_s, max_rho_beta : float
        Largest risks over every leg's re-simulation and every stand.
    min_separation_m : float
        Least distance between two rovers' centres on the check grid (inf for one rover).
    closest : tuple
        ``(t s, rover a, rover b)`` where it occurs.
    separation_m : float
        The spec's separation.
    dt : float, s
        The check grid.
    problems : tuple of str
        One line per failure, naming the rover and leg.
    """

    passed: bool
    legs_passed: int
    legs: int
    max_rho_s: float
    max_rho_beta: float
    min_separation_m: float
    closest: tuple
    separation_m: float
    dt: float
    problems: tuple[str, ...] = field(default_factory=tuple)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["closest"] = list(self.closest)
        d["problems"] = list(self.problems)
        return d


def verify_fleet(plan: FleetPlan, dt: float = DEFAULT_CHECK_DT) -> FleetVerification:
    """Re-check a fleet plan independently of its planner (module docstring).

    Parameters
    ----------
    plan : FleetPlan
    dt : float, s
        Grid of the separation check (> 0; default :data:`DEFAULT_CHECK_DT`).
    """
    from ompl_slip.fleet.prioritized import standing_risk
    from ompl_slip.validation import check_positive

    dt = check_positive("dt", dt, "s")
    spec = plan.spec
    problems: list[str] = []
    passed_legs = n_legs = 0
    max_s = max_b = 0.0
    for i, rp in enumerate(plan.rovers):
        rover = spec.rovers[i]
        prev_end, prev_t = np.asarray(rover.start, dtype=float), 0.0
        for k, leg in enumerate(rp.legs):
            n_legs += 1
            where = f"rover {rp.name!r} leg {k + 1}"
            if abs(leg.mass - rover.leg_mass(k)) > 1e-9:
                problems.append(f"{where}: mass {leg.mass:g} kg, the spec says {rover.leg_mass(k):g} kg")
            gap = math.hypot(leg.states[0][0] - prev_end[0], leg.states[0][1] - prev_end[1])
            if gap > CHAIN_TOLERANCE:
                problems.append(f"{where}: starts {gap:.3g} m from where the rover stood")
            if leg.t0 < prev_t - 1e-9:
                problems.append(f"{where}: sets off at {leg.t0:.2f} s, before the previous leg ended ({prev_t:.2f} s)")
            problem = spec.problem(rover, k, tuple(leg.states[0]))
            rs, rb = standing_risk(problem, leg.states[:1])      # standing where it waits to set off
            max_s, max_b = max(max_s, float(rs[0])), max(max_b, float(rb[0]))
            if not (rs[0] < 1.0 and rb[0] < 1.0):
                problems.append(f"{where}: standing at its first state has risk >= 1")
            if len(leg.controls) == 0:
                passed_legs += problem.goal_distance(leg.states) <= spec.goal_tolerance * (1 + 1e-9)
                prev_end, prev_t = leg.states[-1], leg.t0
                continue
            ver = problem.verify(leg.states, leg.controls, leg.durations)
            max_s, max_b = max(max_s, ver.max_rho_s), max(max_b, ver.max_rho_beta)
            ok = ver.passed and ver.goal_distance <= spec.goal_tolerance * (1 + 1e-9) and ver.max_state_error < 1e-6
            passed_legs += ok
            if not ok:
                problems.append(f"{where}: re-simulation failed (max rho_s {ver.max_rho_s:.4f}, max rho_beta "
                                f"{ver.max_rho_beta:.4f}, goal distance {ver.goal_distance:.3f} m, state error "
                                f"{ver.max_state_error:.2g} m)")
            samples, ends = simulate(leg.states[0], leg.controls, leg.durations, problem.rover, dt=1e9)
            prev_end, prev_t = ends[-1], leg.end
        rs, rb = standing_risk(problem, np.asarray(prev_end)[None, :3])     # standing at the last goal for good
        max_s, max_b = max(max_s, float(rs[0])), max(max_b, float(rb[0]))
        if not (rs[0] < 1.0 and rb[0] < 1.0):
            problems.append(f"rover {rp.name!r}: standing at its last goal has risk >= 1")
    makespan = plan.makespan
    times = np.arange(0.0, makespan + dt, dt)
    pos = plan.positions(times, dt / 4.0)
    best, closest = math.inf, (math.nan, "", "")
    for a in range(len(plan.rovers)):
        for b in range(a + 1, len(plan.rovers)):
            d = np.hypot(*(pos[a] - pos[b]).T)
            j = int(np.argmin(d))
            if d[j] < best:
                best, closest = float(d[j]), (float(times[j]), plan.rovers[a].name, plan.rovers[b].name)
    if best < spec.separation:
        problems.append(f"rovers {closest[1]!r} and {closest[2]!r} are {best:.3f} m apart at t = {closest[0]:.1f} s, "
                        f"within the separation {spec.separation:g} m")
    return FleetVerification(passed=not problems, legs_passed=int(passed_legs), legs=n_legs, max_rho_s=max_s,
                             max_rho_beta=max_b, min_separation_m=best, closest=closest,
                             separation_m=spec.separation, dt=dt, problems=tuple(problems))
