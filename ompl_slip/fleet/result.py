"""A fleet's plan: every rover's legs in time, what they cost, and the fleet file (JSON).

Pure numpy, no OMPL. A :class:`FleetPlan` holds, per rover, its legs in order; a leg holds its
``t0`` (s, when the rover sets off on it), its mass, and its path as a plan's arrays (``states``
(x m, y m, yaw rad), ``controls`` (wheel speeds, rad/s), ``durations`` (s)). A stand inside a leg
is a zero-speed control; a stand between legs is the gap from one leg's end to the next leg's
``t0``; before its first leg a rover stands at its start, after its last at its last goal forever.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ompl_slip.fleet.spec import FleetSpec
from ompl_slip.planning.plan_result import json_text

__all__ = ["FLEET_FILE_FORMAT", "FLEET_FILE_VERSION", "FleetLeg", "FleetPlan", "RoverPlan"]

FLEET_FILE_FORMAT = "ompl-slip-fleet"
FLEET_FILE_VERSION = 1


@dataclass(frozen=True, eq=False)
class FleetLeg:
    """One leg of one rover, placed in time.

    Attributes
    ----------
    t0 : float, s
        When the rover sets off (it stands at the leg's first state until then).
    mass : float, kg
        The rover's own mass plus the leg's cargo: the mass it is planned and checked at.
    cargo : float, kg
    states, controls, durations : arrays
        The path as in a plan's JSON, stands inside the leg as zero wheel speeds.
    alone_s : float, s
        Duration of the leg planned alone (no stands).
    lower_bound_s : float, s
        No safe path of this leg alone is faster (:func:`ompl_slip.safety.lower_bound.lower_bound`).
    seed : int
        Seed of its single-rover plan.
    planner : str
        The planner that ran (and ``+opt`` when the optimiser ran after it).
    status : str
        Its single-rover plan's status (``"Exact solution"``: OMPL's EXACT_SOLUTION, verified).
    """

    t0: float
    mass: float
    cargo: float
    states: np.ndarray
    controls: np.ndarray
    durations: np.ndarray
    alone_s: float
    lower_bound_s: float
    seed: int
    planner: str = ""
    status: str = "Exact solution"

    @property
    def duration(self) -> float:
        """The leg's time from ``t0`` to its end, stands inside it included (s)."""
        return float(np.sum(self.durations))

    @property
    def end(self) -> float:
        """When the rover reaches the leg's end (s)."""
        return self.t0 + self.duration

    @property
    def stands_s(self) -> float:
        """Time standing inside the leg (s): its zero-speed controls."""
        still = np.all(self.controls == 0.0, axis=1) if len(self.controls) else np.zeros(0, bool)
        return float(np.sum(self.durations[still]))

    def as_dict(self) -> dict[str, Any]:
        return {"t0": self.t0, "mass": self.mass, "cargo": self.cargo, "duration_s": self.duration,
                "end_s": self.end, "alone_s": self.alone_s, "lower_bound_s": self.lower_bound_s,
                "stands_s": self.stands_s, "seed": self.seed, "planner": self.planner, "status": self.status,
                "states": self.states.tolist(), "controls": self.controls.tolist(),
                "durations": self.durations.tolist()}


@dataclass(frozen=True, eq=False)
class RoverPlan:
    """One rover's legs in time."""

    name: str
    legs: tuple[FleetLeg, ...]

    @property
    def finish(self) -> float:
        """When the rover ends its last leg (s)."""
        return self.legs[-1].end

    @property
    def alone_s(self) -> float:
        """Its chain of legs planned alone (s): what it would take with the site to itself."""
        return float(sum(leg.alone_s for leg in self.legs))

    @property
    def lower_bound_s(self) -> float:
        """Its chain of lower bounds (s): no rover could do these legs faster, alone or not."""
        return float(sum(leg.lower_bound_s for leg in self.legs))

    @property
    def waiting_s(self) -> float:
        """Time it stands before it is done (s): ``finish`` minus its chain alone."""
        return self.finish - self.alone_s

    def timeline(self) -> list[tuple[float, float, str, int]]:
        """``(t_start s, t_end s, kind, leg)`` from 0 to :attr:`finish`, ``kind`` "drive" or "stand"
        (zero wheel speeds inside a leg, or the gap before a leg), ``leg`` 0-based."""
        out: list[tuple[float, float, str, int]] = []
        t = 0.0
        for k, leg in enumerate(self.legs):
            if leg.t0 > t + 1e-9:
                out.append((t, leg.t0, "stand", k))
            t = leg.t0
            for c, d in zip(leg.controls, leg.durations):
                kind = "stand" if c[0] == 0.0 and c[1] == 0.0 else "drive"
                if out and out[-1][2] == kind and out[-1][3] == k and abs(out[-1][1] - t) < 1e-9:
                    out[-1] = (out[-1][0], t + d, kind, k)
                else:
                    out.append((t, t + d, kind, k))
                t += d
        return out


@dataclass(frozen=True, eq=False)
class FleetPlan:
    """The coordinated plan of a fleet (module docstring).

    Attributes
    ----------
    spec : FleetSpec
    rovers : tuple of RoverPlan
        In the spec's order.
    order : tuple of str
        The priority order the coordination ended with (first: planned first).
    stats : dict
        What the coordination did and cost: ``alone_s`` (wall s planning the legs alone),
        ``coordinate_s`` (wall s of the scheduling), ``reorders``, ``replans``, ``clearance_m``.
    """

    spec: FleetSpec
    rovers: tuple[RoverPlan, ...]
    order: tuple[str, ...]
    stats: dict = field(default_factory=dict)

    @property
    def makespan(self) -> float:
        """When the last rover ends its last leg (s)."""
        return max(r.finish for r in self.rovers)

    def positions(self, times: Any, dt: float = 0.025) -> np.ndarray:
        """Every rover's centre at ``times`` (s): (rovers, len(times), 2) m, from a re-simulation of
        each leg's controls sampled every ``dt`` s (standing before each leg and after the last)."""
        from ompl_slip.motion.rover import Rover
        from ompl_slip.motion.trajectory import simulate

        times = np.asarray(times, dtype=float).reshape(-1)
        out = np.empty((len(self.rovers), len(times), 2))
        for r, rp in enumerate(self.rovers):
            tt, xx, yy = [], [], []
            for leg in rp.legs:
                if len(leg.controls):
                    samples, _ = simulate(leg.states[0], leg.controls, leg.durations,
                                          Rover().with_mass(leg.mass), dt=dt)
                    tt.append(leg.t0 + samples["t"]); xx.append(samples["x"]); yy.append(samples["y"])
                else:
                    tt.append([leg.t0]); xx.append([leg.states[0][0]]); yy.append([leg.states[0][1]])
            t = np.concatenate(tt)
            order = np.argsort(t, kind="stable")      # between legs np.interp holds the ends: standing
            out[r, :, 0] = np.interp(times, t[order], np.concatenate(xx)[order])
            out[r, :, 1] = np.interp(times, t[order], np.concatenate(yy)[order])
        return out

    def summary(self) -> dict[str, Any]:
        """:func:`ompl_slip.fleet.summary.throughput` of this plan."""
        from ompl_slip.fleet.summary import throughput

        return throughput(self)

    def as_dict(self) -> dict[str, Any]:
        """The fleet file's content (JSON values)."""
        return {"format": FLEET_FILE_FORMAT, "version": FLEET_FILE_VERSION, **self.summary(),
                "order": list(self.order), "stats": dict(self.stats), "spec": self.spec.as_dict(),
                "rovers": [{"name": r.name, "finish_s": r.finish, "waiting_s": r.waiting_s,
                            "legs": [leg.as_dict() for leg in r.legs]} for r in self.rovers]}

    def to_json(self, path: str | os.PathLike[str], verification: dict | None = None) -> None:
        """Write the fleet file atomically (with a :func:`verify_fleet` report when given)."""
        from ompl_slip.outputs import atomic_write

        doc = self.as_dict()
        if verification is not None:
            doc["verification"] = verification
        with atomic_write(path, what="the fleet plan") as fh:
            fh.write(json_text(doc, indent=1) + "\n")

