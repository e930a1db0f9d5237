"""A fleet's task, validated once: the site, the rovers, their legs and the coordination settings.

A fleet spec (a JSON or YAML file, or the same object in Python) names a terrain and lists rovers;
each rover starts standing at its pose and drives its legs in order, weighing ``mass + cargo`` on a
leg::

    {"terrain": "site.tif", "alpha": 0.7, "separation": 1.5, "goal_tolerance": 0.5,
     "rovers": [{"name": "r1", "start": [4, 8, 0], "mass": 30,
                 "legs": [{"goal": [36, 8], "cargo": 30}, {"goal": [4, 8], "cargo": 0}]}]}

``start`` is ``[x m, y m, yaw deg]`` (counter-clockwise from +x, as ``ompl-slip plan --start``),
``goal`` is ``[x m, y m]``. Every key but ``terrain`` and ``rovers`` (and a rover's ``name``,
``start``, ``legs``, a leg's ``goal``) has the default of :data:`DEFAULTS`. A bad spec is one
line naming the rover and the leg (:class:`~ompl_slip.errors.ParameterError`,
:class:`~ompl_slip.errors.PlanningError`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ompl_slip.errors import OmplSlipError, ParameterError, PlanningError
from ompl_slip.inputs import read_spec_file
from ompl_slip.planning.problem import DEFAULT_GOAL_TOLERANCE, Problem
from ompl_slip.models.risk import RiskModel
from ompl_slip.motion.rover import Rover
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.validation import check_finite, check_nonnegative, check_positive, check_seed, check_time_limit

__all__ = ["DEFAULTS", "FleetSpec", "LEG_KEYS", "LegSpec", "ROVER_KEYS", "RoverSpec", "SPEC_KEYS",
           "fleet_spec_from_dict", "load_fleet_spec"]

#: The documented defaults of a fleet spec's optional keys (the paper states none of them).
DEFAULTS: dict[str, Any] = {
    "alpha": 0.7,             # CVaR level of both risks (Table 3 / Fig. 12)
    "separation": 1.5,        # m, least distance between two rovers' centres at every instant
    "goal_tolerance": DEFAULT_GOAL_TOLERANCE,   # m, radius of every leg's goal disc
    "resolution": None,       # m, raster cell of a mesh terrain (None: Terrain.load's default, 0.1)
    "planner": "RRT",         # each leg alone: the paper's Algorithm 1 ...
    "time_limit": 3.0,        # s, ... with this budget ...
    "optimize": 5.0,          # s, ... then this much of the path optimiser (0: the budget is anytime, docs/planning.md)
    "first_solution": False,  # True: each leg keeps RRT's first path (Algorithm 1, no improvement)
    "seed": 0,                # base seed; leg k of rover i is planned with seed + 1000 i + k
    "grid_dt": 0.1,           # s, the coordination's time grid (waits are multiples of it)
    "mass": 50.0,             # kg, a rover's own mass (the paper's rover)
    "cargo": 0.0,             # kg, a leg's payload
}

#: Keys of a fleet spec, of one rover, of one leg.
SPEC_KEYS = ("terrain", "resolution", "alpha", "separation", "goal_tolerance", "planner", "time_limit",
             "optimize", "first_solution", "seed", "grid_dt", "rovers")
ROVER_KEYS = ("name", "start", "mass", "legs")
LEG_KEYS = ("goal", "cargo")


@dataclass(frozen=True)
class LegSpec:
    """One leg: drive to ``goal`` (x, y, m) carrying ``cargo`` (kg)."""

    goal: tuple[float, float]
    cargo: float = 0.0


@dataclass(frozen=True)
class RoverSpec:
    """One rover: its name, start pose ``(x m, y m, yaw rad)``, own mass (kg) and legs in order."""

    name: str
    start: tuple[float, float, float]
    mass: float
    legs: tuple[LegSpec, ...]

    def leg_mass(self, k: int) -> float:
        """Mass on leg ``k`` (kg): the rover's own plus the leg's cargo."""
        return self.mass + self.legs[k].cargo


@dataclass(frozen=True, eq=False)
class FleetSpec:
    """A validated fleet task (module docstring).

    Attributes
    ----------
    terrain : Terrain
        The site (given as a Terrain or a path for :meth:`Terrain.load`).
    rovers : tuple of RoverSpec
    alpha : float
        CVaR level of the risk model (both risks).
    separation : float, m
        Least distance between any two rovers' centres at every instant.
    goal_tolerance : float, m
    planner : str
        Registry name of the planner of each leg alone (:data:`ompl_slip.PLANNERS`).
    time_limit, optimize : float, s
        Budget of each leg's planner and of the path optimiser after it (``plan(optimize=)``);
        ``optimize=0``: the leg's planning is anytime within ``time_limit`` (``plan()``'s default).
    first_solution : bool
        Each leg keeps its planner's first path (the paper's Algorithm 1; needs ``optimize=0``).
    seed : int
        Base seed: leg ``k`` of rover ``i`` (0-based) is planned with ``seed + 1000 i + k``.
    grid_dt : float, s
        Time grid of the coordination: every wait and every leg's ``t0`` is a multiple of it.
    slip_model : SlipModel
    """

    terrain: Terrain
    rovers: tuple[RoverSpec, ...]
    alpha: float = DEFAULTS["alpha"]
    separation: float = DEFAULTS["separation"]
    goal_tolerance: float = DEFAULTS["goal_tolerance"]
    planner: str = DEFAULTS["planner"]
    time_limit: float = DEFAULTS["time_limit"]
    optimize: float = DEFAULTS["optimize"]
    first_solution: bool = DEFAULTS["first_solution"]
    seed: int = DEFAULTS["seed"]
    grid_dt: float = DEFAULTS["grid_dt"]
    slip_model: SlipModel = field(default_factory=SlipModel)

    def __post_init__(self) -> None:
        from ompl_slip.ompl.planning.registry import PLANNERS
        from ompl_slip.errors import unknown_name

        put = object.__setattr__
        if not isinstance(self.terrain, Terrain):
            if not isinstance(self.terrain, str | os.PathLike):
                raise ParameterError(f"terrain must be an ompl_slip.Terrain or a path, got {type(self.terrain).__name__}")
            put(self, "terrain", Terrain.load(self.terrain))
        put(self, "alpha", RiskModel(alpha=self.alpha).alpha)   # validates
        put(self, "separation", check_positive("separation", self.separation, "m"))
        put(self, "goal_tolerance", check_positive("goal_tolerance", self.goal_tolerance, "m"))
        if self.planner not in PLANNERS:
            raise unknown_name("planner", self.planner, tuple(PLANNERS))
        put(self, "time_limit", check_time_limit("time_limit", self.time_limit))
        put(self, "optimize", check_time_limit("optimize", self.optimize, zero=True))
        if not isinstance(self.first_solution, bool):
            raise ParameterError(f"first_solution must be true or false, got {self.first_solution!r}")
        if self.first_solution and self.optimize > 0.0:
            raise ParameterError("first_solution keeps each leg's first path: set optimize to 0")
        put(self, "seed", check_seed("seed", self.seed))
        put(self, "grid_dt", check_positive("grid_dt", self.grid_dt, "s"))
        rovers = tuple(self.rovers)
        if not rovers:
            raise ParameterError("rovers: a fleet needs at least one rover")
        names = [r.name for r in rovers]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise ParameterError(f"rover {name!r}: the name is used twice (rovers {names.index(name) + 1} "
                                     f"and {i + 1})")
        put(self, "rovers", rovers)
        for r in rovers:                # every leg a valid problem at its mass
            if not r.legs:
                raise ParameterError(f"rover {r.name!r}: legs: a rover needs at least one leg")
            start = r.start
            for k in range(len(r.legs)):
                try:
                    self.problem(r, k, start)
                except OmplSlipError as exc:
                    raise type(exc)(f"rover {r.name!r} leg {k + 1}: {exc}") from None
                start = (*r.legs[k].goal, 0.0)
        xy = np.array([r.start[:2] for r in rovers])
        for i in range(len(rovers)):
            d = np.hypot(*(xy[:i] - xy[i]).T)
            if d.size and d.min() < self.separation:
                j = int(np.argmin(d))
                raise PlanningError(f"rover {rovers[i].name!r} start ({xy[i, 0]:g}, {xy[i, 1]:g}) is {d[j]:.3g} m "
                                    f"from rover {rovers[j].name!r}'s start, within the separation "
                                    f"{self.separation:g} m")

    @property
    def risk_model(self) -> RiskModel:
        """The fleet's :class:`RiskModel` (Table 3 at :attr:`alpha`)."""
        return RiskModel(alpha=self.alpha)

    def problem(self, rover: RoverSpec, k: int, start: Sequence[float]) -> Problem:
        """The single-rover :class:`Problem` of ``rover``'s leg ``k`` from ``start`` (x, y, yaw rad), at
        the leg's mass."""
        return Problem(self.terrain, tuple(start), rover.legs[k].goal, self.goal_tolerance,
                       rover=Rover().with_mass(rover.leg_mass(k)), slip_model=self.slip_model,
                       risk=self.risk_model)

    def leg_seed(self, i: int, k: int) -> int:
        """Seed of leg ``k`` of rover ``i`` (both 0-based)."""
        return self.seed + 1000 * i + k

    @property
    def delivered_kg(self) -> float:
        """Cargo the legs carry to their goals (kg), all rovers."""
        return float(sum(leg.cargo for r in self.rovers for leg in r.legs))

    def as_dict(self) -> dict[str, Any]:
        """The spec as JSON values (the terrain by its source; yaw in degrees as in a spec file)."""
        return {"terrain": self.terrain.source, "alpha": self.alpha, "separation": self.separation,
                "goal_tolerance": self.goal_tolerance, "planner": self.planner, "time_limit": self.time_limit,
                "optimize": self.optimize, "first_solution": self.first_solution, "seed": self.seed, "grid_dt": self.grid_dt,
                "rovers": [{"name": r.name, "start": [r.start[0], r.start[1], math.degrees(r.start[2])],
                            "mass": r.mass, "legs": [{"goal": list(leg.goal), "cargo": leg.cargo} for leg in r.legs]}
                           for r in self.rovers]}


def _check_keys(entry: Any, where: str, keys: Sequence[str], what: str) -> None:
    if not isinstance(entry, Mapping):
        raise ParameterError(f"{where}: expected an object of {what}, got {type(entry).__name__}")
    extra = [k for k in entry if k not in keys]
    if extra:
        raise ParameterError(f"{where}: unknown key {extra[0]!r}; valid: {', '.join(keys)}")


def _numbers(where: str, value: Any, n: int, names: Sequence[str]) -> tuple[float, ...]:
    if isinstance(value, str | bytes | Mapping) or not isinstance(value, Sequence) or len(value) != n:
        raise ParameterError(f"{where}: expected [{', '.join(names)}], got {value!r}")
    return tuple(check_finite(f"{where} {name}", v) for name, v in zip(names, value))


def _rover(entry: Any, i: int) -> RoverSpec:
    where = f"rover {i + 1}"
    name = entry.get("name", f"r{i + 1}") if isinstance(entry, Mapping) else None
    if isinstance(entry, Mapping) and not (isinstance(name, str) and name):
        raise ParameterError(f"{where} name: expected a non-empty string, got {name!r}")
    if name is not None:
        where = f"rover {name!r}"
    _check_keys(entry, where, ROVER_KEYS, "rover keys")
    for key in ("start", "legs"):
        if key not in entry:
            raise ParameterError(f"{where}: missing key {key!r}")
    x, y, yaw = _numbers(f"{where} start", entry["start"], 3, ("x m", "y m", "yaw deg"))
    mass = check_positive(f"{where} mass", entry.get("mass", DEFAULTS["mass"]), "kg")
    legs_in = entry["legs"]
    if not isinstance(legs_in, list):
        raise ParameterError(f"{where} legs: expected a list of legs, got {type(legs_in).__name__}")
    legs = []
    for k, leg in enumerate(legs_in):
        lw = f"{where} leg {k + 1}"
        _check_keys(leg, lw, LEG_KEYS, "leg keys")
        if "goal" not in leg:
            raise ParameterError(f"{lw}: missing key 'goal'")
        goal = _numbers(f"{lw} goal", leg["goal"], 2, ("x m", "y m"))
        cargo = check_nonnegative(f"{lw} cargo", leg.get("cargo", DEFAULTS["cargo"]), "kg")
        legs.append(LegSpec(goal=goal, cargo=cargo))
    return RoverSpec(name=name, start=(x, y, math.radians(yaw)), mass=mass, legs=tuple(legs))


def fleet_spec_from_dict(doc: Any, base: str | os.PathLike | None = None, *,
                         terrain: Terrain | None = None) -> FleetSpec:
    """The :class:`FleetSpec` of a spec object (module docstring).

    Parameters
    ----------
    doc : mapping
        The spec as parsed from JSON or YAML.
    base : path, optional
        Folder that a relative ``terrain`` path is relative to (the spec file's).
    terrain : Terrain, optional
        Use this terrain instead of loading ``doc["terrain"]`` (which may then be absent).
    """
    _check_keys(doc, "fleet spec", SPEC_KEYS, "fleet keys")
    if terrain is None:
        if "terrain" not in doc:
            raise ParameterError("fleet spec: missing key 'terrain'")
        path = doc["terrain"]
        if not (isinstance(path, str) and path):
            raise ParameterError(f"fleet spec terrain: expected a file path, got {path!r}")
        p = Path(path)
        if not p.is_absolute() and base is not None:
            p = Path(base) / p
        resolution = doc.get("resolution")
        if resolution is not None:
            resolution = check_positive("fleet spec resolution", resolution, "m")
        terrain = Terrain.load(p, resolution=resolution)
    rovers = doc.get("rovers")
    if not isinstance(rovers, list) or not rovers:
        raise ParameterError("fleet spec rovers: expected a non-empty list of rovers")
    kw = {}
    for key in ("alpha", "separation", "goal_tolerance", "time_limit", "optimize", "grid_dt"):
        if key in doc:
            kw[key] = check_finite(f"fleet spec {key}", doc[key])
    if "planner" in doc:
        kw["planner"] = doc["planner"]
    if "first_solution" in doc:
        kw["first_solution"] = doc["first_solution"]
    if "seed" in doc:
        kw["seed"] = doc["seed"]
    return FleetSpec(terrain=terrain, rovers=tuple(_rover(r, i) for i, r in enumerate(rovers)), **kw)


def load_fleet_spec(path: str | os.PathLike) -> FleetSpec:
    """Read a fleet spec: ``.json``, or ``.yaml`` / ``.yml`` (needs PyYAML, in the ``campaign`` extra).

    Raises
    ------
    ParameterError
        Naming the file: missing, unreadable, malformed; or naming the rover and leg of a bad value.
    """
    p = Path(os.fspath(path))
    doc = read_spec_file(p, "fleet spec")
    try:
        return fleet_spec_from_dict(doc, p.parent)
    except OmplSlipError as exc:
        raise type(exc)(f"{p}: {exc}") from None
