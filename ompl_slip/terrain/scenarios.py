"""The shipped scenarios: terrains with the start, goal and goal tolerance that go with them.

The terrains and ``scenarios.json`` are package data (``ompl_slip/data/terrains/``, read through
:mod:`importlib.resources`), so :func:`load_scenario` works from an installed wheel as well as from
a checkout; the repository's ``terrains/`` folder holds the generator (``make_terrains.py``) and
links to these files.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from ompl_slip.errors import TerrainError, unknown_name
from ompl_slip.pose import Pose
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.terrain.loading import one_line

__all__ = ["DEFAULT_GOAL_TOLERANCE", "SCENARIOS_DIR", "Scenario", "load_scenario", "scenario_names"]

#: The folder of the shipped terrains and ``scenarios.json`` (package data).
SCENARIOS_DIR = Path(str(resources.files("ompl_slip") / "data" / "terrains"))

#: Goal tolerance used when a scenario gives none, m (the planning default, one number).
from ompl_slip.planning.problem import DEFAULT_GOAL_TOLERANCE  # noqa: E402


@dataclass(frozen=True)
class Scenario:
    """A shipped terrain with the start and goal that go with it (``scenarios.json``).

    Attributes
    ----------
    name : str
    terrain_file : pathlib.Path
        Mesh file, absolute.
    start : Pose, (x, y, yaw_deg) : (m, m, deg)
        Yaw is the direction of travel, counter-clockwise from +x, in degrees as in the file; the
        :class:`~ompl_slip.pose.Pose` carries that unit, so ``plan(sc.terrain(), sc.start, sc.goal)``
        (and every entry point that takes a pose) reads it right; ``sc.start[2]`` is degrees.
    goal : (x, y) : (m, m)
    goal_tolerance : float, m
        Radius around the goal within which a path counts as arriving.
    resolution : float, m
        Raster cell size to build the terrain at.
    description : str
        What the scenario tests.
    """

    name: str
    terrain_file: Path
    start: Pose
    goal: tuple[float, float]
    goal_tolerance: float
    resolution: float
    description: str

    @property
    def start_yaw(self) -> float:
        """Start yaw, rad."""
        return math.radians(self.start[2])

    def terrain(self, **kwargs: Any) -> "Terrain":
        """Build the scenario's terrain (``Terrain.load(terrain_file, resolution=..., **kwargs)``)."""
        kwargs.setdefault("resolution", self.resolution)
        return Terrain.load(self.terrain_file, **kwargs)


def _read_scenarios(directory: str | os.PathLike[str] | None) -> tuple[Path, dict[str, dict[str, Any]]]:
    folder = SCENARIOS_DIR if directory is None else Path(directory)
    path = folder / "scenarios.json"
    if not path.exists():
        raise TerrainError(f"{path}: no such file (a folder of scenarios holds a scenarios.json)")
    try:
        doc = json.loads(path.read_text())
        entries = {e["name"]: e for e in doc["scenarios"]}
    except Exception as exc:
        raise TerrainError(f"{path}: malformed scenarios file ({one_line(exc)})") from None
    return path, entries


def scenario_names(directory: str | os.PathLike[str] | None = None) -> tuple[str, ...]:
    """Names of the scenarios in ``scenarios.json``, in file order."""
    return tuple(_read_scenarios(directory)[1])


def load_scenario(name: str, directory: str | os.PathLike[str] | None = None) -> Scenario:
    """Read one scenario from ``scenarios.json`` in ``directory`` (default: the shipped ones, :data:`SCENARIOS_DIR`).

    ``name`` is matched exactly, else ignoring case (``"Slope15"`` is slope15).

    Raises
    ------
    UnknownNameError
        ``name`` is not in the file (the message lists the valid names).
    TerrainError
        The file is missing or malformed, or the scenario's terrain file is missing.
    """
    path, entries = _read_scenarios(directory)
    if name not in entries:   # names are matched ignoring case when that leaves one ("Slope15")
        folded = [n for n in entries if isinstance(name, str) and n.lower() == name.lower()]
        if len(folded) != 1:
            raise unknown_name("scenario", name, tuple(entries))
        name = folded[0]
    e = entries[name]
    try:
        sx, sy, syaw = (float(v) for v in e["start"])
        gx, gy = (float(v) for v in e["goal"])
        scenario = Scenario(
            name=name,
            terrain_file=(path.parent / e["file"]).resolve(),
            start=Pose.degrees(sx, sy, syaw),
            goal=(gx, gy),
            goal_tolerance=float(e.get("goal_tolerance_m", DEFAULT_GOAL_TOLERANCE)),
            resolution=float(e.get("resolution_m", 0.1)),
            description=str(e.get("description", "")),
        )
    except Exception as exc:
        raise TerrainError(f"{path}: malformed scenario {name!r} ({one_line(exc)})") from None
    if not scenario.terrain_file.exists():
        raise TerrainError(f"{scenario.terrain_file}: no such file (terrain of scenario {name!r})")
    return scenario
