"""What a campaign is: sites (a terrain with a start and a goal) x masses x risk levels x
planners x propagators, each case run once per seed.

A campaign is described once, in a small JSON (or YAML) file or by the CLI's flags::

    {"scenarios": ["slope15", {"scenario": "crater", "goal": [12, 9]}],
     "terrains": [{"name": "site-a", "file": "dem.tif", "resolution": 0.2,
                   "start": [3, 4, 90], "goal": [40, 22], "goal_tolerance": 0.5}],
     "masses": [20, 50, 80], "alphas": [0.7, 0.9], "planners": ["RRT", "KPIECE1"],
     "propagators": ["ideal"], "seeds": 10, "time_limit": 10}

``scenarios`` are names of ``terrains/scenarios.json`` (optionally with their start, goal, goal
tolerance or resolution overridden); ``terrains`` are files for :meth:`Terrain.load`, relative to
the spec file, with a start ``[x m, y m, yaw deg]`` and a goal ``[x m, y m]`` (yaw in degrees, as in
``scenarios.json``). ``seeds`` is a count ``N`` (seeds 0..N-1), a list, or
``{"start": S, "count": N}``. Every key but one of ``scenarios``/``terrains`` has a default
(:class:`Campaign`). Unknown keys are refused, naming the valid ones.

No OMPL here: :meth:`Campaign.runs` expands the grid into :class:`RunSpec` s, each carrying
everything a run needs except the terrain.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

from ompl_slip.errors import OmplSlipError, ParameterError, unknown_name
from ompl_slip.risk import RiskModel
from ompl_slip.rover import Rover
from ompl_slip.slip_model import SlipModel
from ompl_slip.terrain import Terrain
from ompl_slip.validation import (MAX_CAMPAIGN_RUNS, MAX_CAMPAIGN_SEEDS, check_finite, check_int_at_least,
                                 check_positive, check_seed, check_time_limit)

__all__ = ["Campaign", "RunSpec", "Site", "load_campaign", "campaign_from_dict"]

#: Default time limit of one run (s): RRT solves slope15 in ~0.1-3 s.
DEFAULT_TIME_LIMIT = 10.0
#: A run still going this long after its time limit is killed and recorded as failed (s): the
#: setup (risk table, ~1-3 s on slope15) and re-simulation come on top of the solve.
DEFAULT_TIMEOUT_MARGIN = 60.0
#: Sampling step of the re-simulated trajectories (s), as PlanResult's default.
DEFAULT_DT = 0.05
CAMPAIGN_KEYS = ("name", "scenarios", "terrains", "masses", "alphas", "planners", "propagators",
                 "seeds", "time_limit", "optimize", "timeout_margin", "dt")
SITE_KEYS = ("name", "scenario", "file", "start", "goal", "goal_tolerance", "resolution", "cell_size")


@dataclass(frozen=True)
class Site:
    """A terrain with a start and a goal: a shipped scenario, or a terrain file.

    Attributes
    ----------
    name : str
        The site's name in the table.
    scenario : str or None
        A scenario of ``terrains/scenarios.json``; its terrain, start, goal, goal tolerance and
        resolution are the defaults of the fields below.
    file : str or None
        A terrain file for :meth:`Terrain.load` (absolute, or relative to the working folder).
    start : (x, y, yaw) : (m, m, deg), optional
    goal : (x, y) : (m, m), optional
    goal_tolerance : float, m, optional
        Default: the scenario's, else :data:`ompl_slip.problem.DEFAULT_GOAL_TOLERANCE`.
    resolution : float, m, optional
        Raster cell size; default the scenario's, else :meth:`Terrain.load`'s.
    cell_size : float, m, optional
        Cell size of a ``.npy`` DEM file (which does not record it).
    """

    name: str
    scenario: str | None = None
    file: str | None = None
    start: tuple[float, float, float] | None = None
    goal: tuple[float, float] | None = None
    goal_tolerance: float | None = None
    resolution: float | None = None
    cell_size: float | None = None

    def __post_init__(self) -> None:
        if (self.scenario is None) == (self.file is None):
            raise ParameterError(f"site {self.name!r}: give exactly one of 'scenario' and 'file'")
        if self.file is not None and (self.start is None or self.goal is None):
            raise ParameterError(f"site {self.name!r}: a terrain file needs a 'start' [x, y, yaw_deg] "
                                 "and a 'goal' [x, y]")
        if self.goal_tolerance is not None:
            check_positive(f"site {self.name!r} goal_tolerance", self.goal_tolerance, "m")
        for key in ("resolution", "cell_size"):
            if getattr(self, key) is not None:
                check_positive(f"site {self.name!r} {key}", getattr(self, key), "m")

    def terrain_key(self) -> tuple:
        """What the site's terrain is made of: the file's content (SHA-256) and the raster's
        settings. Sites with the same key share one terrain, whatever their names."""
        from ompl_slip.terrain_io import load_scenario

        path = load_scenario(self.scenario).terrain_file if self.scenario is not None else self.file
        return (_content_hash(path), self.resolution, self.cell_size)

    def load(self, terrains: dict | None = None) -> tuple[Terrain, tuple[float, float, float],
                                                          tuple[float, float], float]:
        """``(terrain, start (x m, y m, yaw rad), goal (x m, y m), goal tolerance m)``;
        ``terrains``: ``{terrain_key: Terrain}`` of the terrains already built (updated)."""
        from ompl_slip.terrain_io import load_scenario

        sc = load_scenario(self.scenario) if self.scenario is not None else None
        kw = {k: getattr(self, k) for k in ("resolution", "cell_size") if getattr(self, k) is not None}
        key = self.terrain_key() if terrains is not None else None
        terrain = terrains.get(key) if terrains is not None else None
        if terrain is None:
            terrain = sc.terrain(**kw) if sc is not None else Terrain.load(self.file, **kw)
            if terrains is not None:
                terrains[key] = terrain
        start = self.start if self.start is not None else sc.start
        goal = self.goal if self.goal is not None else sc.goal
        if self.goal_tolerance is not None:
            tol = self.goal_tolerance
        elif sc is not None:
            tol = sc.goal_tolerance
        else:
            from ompl_slip.problem import DEFAULT_GOAL_TOLERANCE

            tol = DEFAULT_GOAL_TOLERANCE
        return (terrain, (float(start[0]), float(start[1]), math.radians(float(start[2]))),
                (float(goal[0]), float(goal[1])), float(tol))


@dataclass(frozen=True, eq=False)
class RunSpec:
    """One run: everything but the terrain (which the engine ships once per site).

    Attributes
    ----------
    case : str
        The case's label (tables, legends).
    case_index : int
        Position of the case in the campaign.
    run : int
        Position of the seed among the case's seeds (0-based).
    site : str
        Name of the site (the key of its terrain).
    terrain_source : str
    start : (x, y, yaw) : (m, m, rad)
    goal : (x, y) : (m, m)
    goal_tolerance : float, m
    planner : str
    propagator : str
    time_limit : float, s
    seed : int
    rover : Rover
        With the case's mass.
    risk : RiskModel
        At the case's risk level.
    slip_model : SlipModel
    options : PlanningOptions or None
    dt : float, s
        Sampling step of the re-simulation.
    timeout : float, s
        Wall-clock limit of the whole run in its process (time limit + optimisation + margin).
    optimize : float, s
        Seconds of path optimisation after a verified solution (``plan(optimize=...)``; 0: the
        planner's path).
    """

    case: str
    case_index: int
    run: int
    site: str
    terrain_source: str
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_tolerance: float
    planner: str
    propagator: str
    time_limit: float
    seed: int
    rover: Rover
    risk: RiskModel
    slip_model: SlipModel = field(default_factory=SlipModel)
    options: Any = None
    dt: float = DEFAULT_DT
    timeout: float = DEFAULT_TIME_LIMIT + DEFAULT_TIMEOUT_MARGIN
    optimize: float = 0.0

    def problem(self, terrain: Terrain):
        """The :class:`~ompl_slip.problem.Problem` of this run on its site's ``terrain`` (the
        engine ships the terrain apart; everything else of the problem is here)."""
        from ompl_slip.problem import Problem

        return Problem(terrain, self.start, self.goal, self.goal_tolerance, rover=self.rover,
                       slip_model=self.slip_model, risk=self.risk, propagator=self.propagator,
                       options=self.options)

    @property
    def run_id(self) -> str:
        """The run's identity in an output table (resuming skips the ids already there)."""
        opt = f"/o{self.optimize:g}" if self.optimize > 0.0 else ""
        return (f"{self.site}/m{self.rover.mass:g}/a{self.risk.alpha:g}/{self.planner}/"
                f"{self.propagator}/t{self.time_limit:g}{opt}/s{self.seed}")

    def parameters(self) -> dict[str, Any]:
        """The run's parameter columns of the output table."""
        return {"run_id": self.run_id, "case": self.case, "site": self.site,
                "terrain": self.terrain_source, "start_x_m": self.start[0], "start_y_m": self.start[1],
                "start_yaw_rad": self.start[2], "goal_x_m": self.goal[0], "goal_y_m": self.goal[1],
                "goal_tolerance_m": self.goal_tolerance, "mass_kg": self.rover.mass,
                "alpha": self.risk.alpha, "planner": self.planner, "propagator": self.propagator,
                "time_limit_s": self.time_limit, "optimize_s": self.optimize, "seed": self.seed,
                "run": self.run}


def _number(name: str, value: Any) -> float:
    """A finite real number (not a string that looks like one, not a bool)."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise ParameterError(f"{name} must be a finite real number, got {_short(value)}")
    return check_finite(name, value)


def _tuple(name: str, value: Any, kind: type) -> tuple:
    """``value`` (one item or a list) as a tuple of distinct ``kind`` items."""
    items = list(value) if isinstance(value, list | tuple) else [value]
    if not items:
        raise ParameterError(f"{name} must not be empty")
    out: list = []
    for v in items:
        if kind is float:
            v = _number(name, v)
        elif isinstance(v, bool) or not isinstance(v, kind):
            raise ParameterError(f"{name} must be {kind.__name__} values, got {_short(v)}")
        if v in out:
            raise ParameterError(f"{name} has {_short(v)} twice")
        out.append(v)
    return tuple(out)


def _seed_count(name: str, n: Any) -> int:
    n = check_int_at_least(name, n, 1)
    if n > MAX_CAMPAIGN_SEEDS:
        raise ParameterError(f"{name}: {n} seeds is more than a campaign runs per case ({MAX_CAMPAIGN_SEEDS}); "
                             f"split the study")
    return n


def _seeds(value: Any) -> tuple[int, ...]:
    if isinstance(value, Mapping):
        extra = set(value) - {"start", "count"}
        if extra:
            raise ParameterError(f"seeds: unknown key {sorted(extra)[0]!r}; valid: start, count")
        start = check_seed("seeds start", value.get("start", 0))
        n = _seed_count("seeds count", value.get("count", 1))
        check_seed("seeds start + count - 1", start + n - 1)
        return tuple(range(start, start + n))
    if isinstance(value, int) and not isinstance(value, bool):
        return tuple(range(_seed_count("seeds", value)))
    if isinstance(value, list | tuple) and len(value) > MAX_CAMPAIGN_SEEDS:
        _seed_count("seeds", len(value))
    seeds = _tuple("seeds", value, int)
    for s in seeds:
        check_seed("seeds", s)
    return seeds


@dataclass(frozen=True)
class Campaign:
    """A campaign: every site x mass x alpha x planner x propagator, once per seed.

    Attributes
    ----------
    sites : tuple of Site
    masses : tuple of float, kg
        Total masses of the rover (default: the paper's 50 kg).
    alphas : tuple of float
        CVaR risk levels of both risks, in (0, 1) (default 0.7, Table 3).
    planners : tuple of str
        Names from :data:`ompl_slip.PLANNERS` (default the paper's RRT).
    propagators : tuple of str
        ``"ideal"`` (Eq. 14) and/or ``"slip"``.
    seeds : tuple of int
        Run k of every case uses ``seeds[k]`` (default 0, 1, 2).
    time_limit : float, s
        Budget of one solve (default :data:`DEFAULT_TIME_LIMIT`).
    optimize : float, s
        Seconds of path optimisation after each verified solution (default 0: the planner's
        path); needs the ideal propagator, as ``plan(optimize=...)`` does.
    timeout_margin : float, s
        A run whose process is still going ``time_limit + timeout_margin`` after it started is
        killed and recorded as failed (default :data:`DEFAULT_TIMEOUT_MARGIN`).
    dt : float, s
        Sampling step of the re-simulated paths (default :data:`DEFAULT_DT`).
    name : str
    """

    sites: tuple[Site, ...]
    masses: tuple[float, ...] = (50.0,)
    alphas: tuple[float, ...] = (0.7,)
    planners: tuple[str, ...] = ("RRT",)
    propagators: tuple[str, ...] = ("ideal",)
    seeds: tuple[int, ...] = (0, 1, 2)
    time_limit: float = DEFAULT_TIME_LIMIT
    timeout_margin: float = DEFAULT_TIMEOUT_MARGIN
    dt: float = DEFAULT_DT
    name: str = "campaign"
    optimize: float = 0.0

    def __post_init__(self) -> None:
        from ompl_slip.ompl.checker.validity import PROPAGATORS
        from ompl_slip.ompl.planning.registry import PLANNERS

        sites = tuple(self.sites)
        if not sites:
            raise ParameterError("a campaign needs at least one site (scenarios or terrains)")
        names = [s.name for s in sites]
        for n in names:
            if names.count(n) > 1:
                raise ParameterError(f"two sites are named {n!r}; give them distinct 'name's")
        object.__setattr__(self, "sites", sites)
        object.__setattr__(self, "masses", _tuple("masses", self.masses, float))
        for m in self.masses:
            check_positive("masses", m, "kg")
        object.__setattr__(self, "alphas", _tuple("alphas", self.alphas, float))
        for a in self.alphas:
            RiskModel(alpha=a)                      # alpha in (0, 1)
        object.__setattr__(self, "planners", _tuple("planners", self.planners, str))
        for p in self.planners:
            if p not in PLANNERS:
                raise unknown_name("planner", p, tuple(PLANNERS))
        object.__setattr__(self, "propagators", _tuple("propagators", self.propagators, str))
        for p in self.propagators:
            if p not in PROPAGATORS:
                raise unknown_name("propagator", p, tuple(PROPAGATORS))
        object.__setattr__(self, "seeds", _seeds(self.seeds))
        if self.n_cases * len(self.seeds) > MAX_CAMPAIGN_RUNS:
            raise ParameterError(f"{self.n_cases} cases x {len(self.seeds)} seeds = {self.n_cases * len(self.seeds)} "
                                 f"runs, more than a campaign holds ({MAX_CAMPAIGN_RUNS}); split the study")
        check_time_limit("time_limit", _number("time_limit", self.time_limit))
        check_time_limit("timeout_margin", _number("timeout_margin", self.timeout_margin), zero=True)
        check_time_limit("optimize", _number("optimize", self.optimize), zero=True)
        if self.optimize > 0.0 and self.propagators != ("ideal",):
            raise ParameterError(f"optimize needs propagators ['ideal'] (a slip-aware path's arcs change "
                                 f"with its speed), got {list(self.propagators)}")
        check_positive("dt", _number("dt", self.dt), "s")

    @property
    def n_cases(self) -> int:
        return len(self.sites) * len(self.masses) * len(self.alphas) * len(self.planners) * len(self.propagators)

    def runs(self, problems: Mapping[str, tuple], *, rover: Rover | None = None,
             risk: RiskModel | None = None, slip_model: SlipModel | None = None,
             options: Any = None) -> list[RunSpec]:
        """Every run, seed by seed (the first seed of every case first, so a partial campaign
        covers all cases).

        Parameters
        ----------
        problems : mapping
            ``{site name: (terrain, start, goal, goal_tolerance)}``, as :meth:`Site.load` gives.
        rover, risk, slip_model : optional
            Bases (default: the paper's); each case sets the mass and alpha.
        options : PlanningOptions, optional
        """
        base_rover = rover if rover is not None else Rover()
        base_risk = risk if risk is not None else RiskModel()
        model = slip_model if slip_model is not None else SlipModel()
        grid = list(itertools.product(self.sites, self.masses, self.alphas, self.planners, self.propagators))
        out = []
        for k, seed in enumerate(self.seeds):
            for i, (site, mass, alpha, planner, prop) in enumerate(grid):
                terrain, start, goal, tol = problems[site.name]
                label = f"{site.name} m={mass:g} a={alpha:g} {planner}" + (f" {prop}" if len(self.propagators) > 1 else "")
                out.append(RunSpec(case=label, case_index=i, run=k, site=site.name,
                                   terrain_source=str(terrain.source), start=start, goal=goal,
                                   goal_tolerance=tol, planner=planner, propagator=prop,
                                   time_limit=self.time_limit, seed=seed,
                                   rover=base_rover.with_mass(mass), risk=replace(base_risk, alpha=alpha),
                                   slip_model=model, options=options, dt=self.dt,
                                   timeout=self.time_limit + self.optimize + self.timeout_margin,
                                   optimize=self.optimize))
        return out

    def load_sites(self) -> dict[str, tuple]:
        """``{site name: (terrain, start, goal, goal_tolerance)}``; each terrain built once,
        and sites on the same file content at the same settings share it
        (:meth:`Site.terrain_key`), so that it is shipped to the workers once."""
        terrains: dict = {}
        return {s.name: s.load(terrains) for s in self.sites}


def _content_hash(path: Any) -> str:
    """SHA-256 of a file's bytes (a folder, e.g. an ESRI grid, or an unreadable path: its
    resolved name, so that loading it reports the real error)."""
    import hashlib

    p = Path(os.fspath(path))
    try:
        h = hashlib.sha256()
        with open(p, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        return h.hexdigest()
    except OSError:
        return f"path:{p.resolve()}"


def _site(entry: Any, where: str, folder: Path | None, kind: str) -> Site:
    if isinstance(entry, str) and kind == "scenario":
        return Site(name=entry, scenario=entry)
    if not isinstance(entry, Mapping):
        raise ParameterError(f"{where}: expected {'a scenario name or ' if kind == 'scenario' else ''}"
                             f"an object, got {_short(entry)}")
    extra = [k for k in entry if k not in SITE_KEYS]
    if extra:
        raise ParameterError(f"{where}: unknown key {_short(extra[0])}; valid: {', '.join(SITE_KEYS)}")
    d = dict(entry)
    if kind == "scenario" and "scenario" not in d:
        raise ParameterError(f"{where}: a scenario entry needs 'scenario' (a name)")
    for key in ("name", "scenario", "file"):
        if key in d and not (isinstance(d[key], str) and d[key]):
            raise ParameterError(f"{where} {key}: expected a non-empty string, got {_short(d[key])}")
    if kind == "terrain":
        if "file" not in d:
            raise ParameterError(f"{where}: a terrain entry needs 'file'")
        f = Path(d["file"])
        d["file"] = str(f if f.is_absolute() or folder is None else folder / f)
    for key, n in (("start", 3), ("goal", 2)):
        if key in d:
            v = d[key]
            if not (isinstance(v, list | tuple) and len(v) == n and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
                raise ParameterError(f"{where} {key}: expected {n} finite numbers"
                                     f"{' [x m, y m, yaw deg]' if n == 3 else ' [x m, y m]'}, got {_short(v)}")
            d[key] = tuple(float(x) for x in v)
    if "start" in d:   # a heading is an angle: any value, kept in [-180, 180) deg
        x, y, yaw = d["start"]
        d["start"] = (x, y, (yaw + 180.0) % 360.0 - 180.0)
    d.setdefault("name", d.get("scenario") or Path(d["file"]).stem)
    return Site(**d)


def _short(value: Any, limit: int = 60) -> str:
    """A value for a message, at most ``limit`` characters: a message never holds a whole
    structure (a YAML alias bomb expands to gigabytes), so a container is named by its type and
    size, and anything else is ``repr`` cut short."""
    containers = (list, dict, tuple, set)
    if isinstance(value, containers):
        items = value.values() if isinstance(value, dict) else value
        if len(value) > 10 or any(isinstance(v, containers) for v in items):   # never expand a nest
            return f"a {type(value).__name__} of {len(value)} items"
    text = repr(value) if not isinstance(value, str) or len(value) <= limit else repr(value[:limit])
    return text if len(text) <= limit else text[:limit - 3] + "..."


def campaign_from_dict(doc: Mapping[str, Any], folder: str | os.PathLike[str] | None = None,
                       where: str = "campaign") -> Campaign:
    """A :class:`Campaign` from a parsed spec (module docstring); ``folder`` anchors relative
    terrain files; ``where`` names the source in error messages."""
    if not isinstance(doc, Mapping):
        raise ParameterError(f"{where}: expected an object of campaign keys, got {type(doc).__name__}")
    extra = [k for k in doc if k not in CAMPAIGN_KEYS]
    if extra:
        raise ParameterError(f"{where}: unknown key {_short(extra[0])}; valid: {', '.join(CAMPAIGN_KEYS)}")
    base = Path(folder) if folder is not None else None
    sites = []
    for key, kind in (("scenarios", "scenario"), ("terrains", "terrain")):
        entries = doc.get(key, [])
        if isinstance(entries, str | Mapping):
            entries = [entries]
        if not isinstance(entries, list):
            raise ParameterError(f"{where} {key}: expected a list, got {_short(entries)}")
        sites += [_site(e, f"{where} {key}[{i}]", base, kind) for i, e in enumerate(entries)]
    kw = {k: doc[k] for k in ("masses", "alphas", "planners", "propagators", "seeds", "time_limit",
                               "optimize", "timeout_margin", "dt", "name") if k in doc}
    try:
        return Campaign(sites=tuple(sites), **kw)
    except OmplSlipError as exc:
        raise type(exc)(f"{where}: {exc}") from None


def load_campaign(path: str | os.PathLike[str]) -> Campaign:
    """Read a campaign spec: ``.json``, or ``.yaml`` / ``.yml`` (needs PyYAML, in the ``campaign`` extra).

    Raises
    ------
    ParameterError
        Naming the file: missing, unreadable, malformed, or a bad key or value.
    """
    p = Path(os.fspath(path))
    suffix = p.suffix.lower()
    if suffix not in (".json", ".yaml", ".yml"):
        raise ParameterError(f"{p}: unknown campaign file type {p.suffix or '(none)'!r}; expected .json, .yaml or .yml")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ParameterError(f"{p}: not a text file") from None
    if suffix == ".json":
        try:
            doc = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise ParameterError(f"{p}: malformed JSON ({str(exc).splitlines()[0] if str(exc) else 'too deep'})") from None
    else:
        try:
            import yaml
        except ImportError:
            raise ParameterError(f"{p}: reading YAML needs PyYAML (pip install 'ompl-slip[campaign]'), "
                                 "or write the campaign as JSON") from None
        try:
            doc = yaml.safe_load(text)
        except (yaml.YAMLError, RecursionError) as exc:
            raise ParameterError(f"{p}: malformed YAML ({str(exc).splitlines()[0]})") from None
    return campaign_from_dict(doc, p.parent, where=str(p))


def seeds_text(seeds: Sequence[int]) -> str:
    """``0..9`` for a contiguous range, else the list."""
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}..{s[-1]}"
    return ", ".join(map(str, s))
