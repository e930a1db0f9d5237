"""What a campaign is: sites (a terrain with a start and a goal) x masses x risk levels x
planners x propagators, each case run once per seed.

:class:`Campaign` holds the sites (:class:`Site`) and either the grid (``masses`` x ``alphas`` x
``planners`` x ``propagators``) or the cases listed one by one (:class:`Case`). Every field but the
sites has a default, and each is checked when the object is made, in one line naming it. A
sweep (:func:`ompl_slip.campaign.sweep.run_sweep`) is such a campaign on one site. Declared input
errors (:mod:`ompl_slip.safety.uncertainty`) are scalar sigmas, for every case or a listed case's
own; the runs plan and verify under them, and the table records them (``slope_sigma_deg`` ...
``speed_sigma``).

A campaign written in a JSON or YAML file, read with messages that name the file and the entry:
:mod:`ompl_slip.campaign.spec_file` (:func:`~ompl_slip.campaign.spec_file.load_campaign`).

No OMPL here: :meth:`Campaign.runs` expands the cases into :class:`RunSpec` s, each built from
its case's :class:`~ompl_slip.planning.problem.Problem` and carrying everything a run needs except the
terrain.
"""

from __future__ import annotations

import itertools
import os
import warnings
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ompl_slip._compat import module_getattr
from ompl_slip.errors import OmplSlipError, ParameterError, unknown_name
from ompl_slip.pose import Pose
from ompl_slip.models.risk import RiskModel
from ompl_slip.motion.rover import Rover
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.validation import (MAX_CAMPAIGN_RUNS, MAX_CAMPAIGN_SEEDS, check_finite, check_int_at_least,
                                 check_positive, check_seed, check_time_limit)

__all__ = ["Campaign", "Case", "RunSpec", "Site", "check_cases"]

#: Default time limit of one run (s): RRT solves slope15 in ~0.1-3 s.
DEFAULT_TIME_LIMIT = 10.0
#: A run still going this long after its time limit is killed and recorded as failed (s): the
#: setup (risk table, ~1-3 s on slope15) and re-simulation come on top of the solve.
DEFAULT_TIMEOUT_MARGIN = 60.0
#: Sampling step of the re-simulated trajectories (s), as PlanResult's default.
DEFAULT_DT = 0.05
#: The grid's defaults (:class:`Campaign`): the paper's rover (50 kg), Table 3's level, its RRT.
GRID_DEFAULTS = {"masses": (50.0,), "alphas": (0.7,), "planners": ("RRT",), "propagators": ("ideal",)}
GRID_FIELDS = {"masses": "mass", "alphas": "alpha", "planners": "planner", "propagators": "propagator"}
SITE_KEYS = ("name", "scenario", "file", "start", "goal", "goal_tolerance", "resolution", "cell_size", "surface")


@dataclass(frozen=True)
class Site:
    """A terrain with a start and a goal: a shipped scenario, a terrain file, or a
    :class:`~ompl_slip.planning.problem.Problem` built in Python.

    Attributes
    ----------
    name : str
        The site's name in the table.
    scenario : str or None
        A scenario of ``terrains/scenarios.json``; its terrain, start, goal, goal tolerance and
        resolution are the defaults of the fields below.
    file : str or None
        A terrain file for :meth:`Terrain.load` (absolute, or relative to the working folder).
    problem : Problem or None
        A problem already made (its terrain, start, goal and goal tolerance; its rover, models
        and options are the bases of :meth:`Campaign.runs`); no other field but the name may be
        given with it.
    start : Pose or (x, y, yaw) : (m, m, deg), optional
        A :class:`~ompl_slip.pose.Pose` carries its unit (a campaign file's start is read as
        ``Pose.degrees``); a plain tuple is read in degrees, deprecated (a ``DeprecationWarning``:
        everywhere else in the Python API a plain yaw is radians).
    goal : (x, y) : (m, m), optional
    goal_tolerance : float, m, optional
        Default: the scenario's, else :data:`ompl_slip.planning.problem.DEFAULT_GOAL_TOLERANCE`.
    resolution : float, m, optional
        Raster cell size; default the scenario's, else :meth:`Terrain.load`'s.
    cell_size : float, m, optional
        Cell size of a ``.npy`` DEM file (which does not record it).
    surface : {"any", "bilinear", "sw-ne", "nw-se"}, optional
        What a DEM file's posts stand for between them (:meth:`Terrain.load`; default "any").
    """

    name: str
    scenario: str | None = None
    file: str | None = None
    start: tuple[float, float, float] | None = None
    goal: tuple[float, float] | None = None
    goal_tolerance: float | None = None
    resolution: float | None = None
    cell_size: float | None = None
    surface: str | None = None
    problem: Any = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.problem is not None:
            from ompl_slip.planning.problem import Problem

            if not isinstance(self.problem, Problem):
                raise ParameterError(f"site {self.name!r}: problem must be an ompl_slip.Problem, got "
                                     f"{type(self.problem).__name__}")
            given = [k for k in SITE_KEYS[1:] if getattr(self, k) is not None]
            if given:
                raise ParameterError(f"site {self.name!r}: a problem site takes no {given[0]!r} (the "
                                     "problem holds its terrain, start and goal)")
            return
        if (self.scenario is None) == (self.file is None):
            raise ParameterError(f"site {self.name!r}: give exactly one of 'scenario' and 'file'")
        if self.file is not None and (self.start is None or self.goal is None):
            raise ParameterError(f"site {self.name!r}: a terrain file needs a 'start' [x, y, yaw_deg] "
                                 "and a 'goal' [x, y]")
        if self.start is not None and not isinstance(self.start, Pose):
            warnings.warn(f"site {self.name!r}: a start given as a plain tuple is read in degrees, unlike "
                          "the rest of the Python API (radians); pass Pose.degrees(x, y, yaw_deg) or "
                          "Pose(x, y, yaw_rad) (ompl_slip.pose)", DeprecationWarning, stacklevel=3)
            try:
                object.__setattr__(self, "start", Pose.degrees(*self.start))
            except (TypeError, ValueError):
                raise ParameterError(f"site {self.name!r} start: expected 3 finite numbers [x m, y m, yaw deg], "
                                     f"got {self.start!r}") from None
        if self.goal_tolerance is not None:
            check_positive(f"site {self.name!r} goal_tolerance", self.goal_tolerance, "m")
        for key in ("resolution", "cell_size"):
            if getattr(self, key) is not None:
                check_positive(f"site {self.name!r} {key}", getattr(self, key), "m")
        if self.surface is not None:
            from ompl_slip.ground.dem import SURFACES

            if self.surface not in SURFACES:
                raise ParameterError(f"site {self.name!r} surface: expected one of {', '.join(SURFACES)}, "
                                     f"got {self.surface!r}")

    def terrain_key(self) -> tuple:
        """What the site's terrain is made of: the file's content (SHA-256) and the raster's
        settings (a problem site: its terrain object). Sites with the same key share one
        terrain, whatever their names."""
        from ompl_slip.terrain.scenarios import load_scenario

        if self.problem is not None:
            return ("terrain", id(self.problem.terrain))
        path = load_scenario(self.scenario).terrain_file if self.scenario is not None else self.file
        return (_content_hash(path), self.resolution, self.cell_size, self.surface)

    def terrain_file(self) -> str | None:
        """The file the site's terrain is read from (a problem site: its terrain's source, when
        that is a file), for keeping outputs off it; None for a terrain made in memory."""
        if self.file is not None:
            return self.file
        if self.problem is not None:
            source = str(self.problem.terrain.source)
            return source if os.path.isfile(source) else None
        return None

    def load(self, terrains: dict | None = None):
        """The site's :class:`~ompl_slip.planning.problem.Problem` (the paper's rover and models);
        ``terrains``: ``{terrain_key: Terrain}`` of the terrains already built (updated)."""
        from ompl_slip.planning.problem import DEFAULT_GOAL_TOLERANCE, Problem
        from ompl_slip.terrain.scenarios import load_scenario

        if self.problem is not None:
            return self.problem
        sc = load_scenario(self.scenario) if self.scenario is not None else None
        kw = {k: getattr(self, k) for k in ("resolution", "cell_size", "surface") if getattr(self, k) is not None}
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
        else:
            tol = sc.goal_tolerance if sc is not None else DEFAULT_GOAL_TOLERANCE
        try:
            return Problem(terrain, start, (float(goal[0]), float(goal[1])), float(tol))
        except OmplSlipError as exc:
            raise type(exc)(f"site {self.name!r}: {exc}") from None


@dataclass(frozen=True)
class Case:
    """One case: the rover's mass, the risk level, the planner, its time limit, the motion model.

    A campaign's cases are its grid (:class:`Campaign`) or a list of these; a sweep
    (:func:`ompl_slip.campaign.sweep.run_sweep`) is a list of these on one site.

    Attributes
    ----------
    label : str
        Name in tables and legends (e.g. "α = 0.7").
    alpha : float, 1
        CVaR risk level of both risks, in (0, 1).
    mass : float, kg
        Total mass of the rover.
    planner : str
        A name from :data:`ompl_slip.PLANNERS`.
    time_limit : float or None, s
        Budget of one solve; None (default): the campaign's ``time_limit``.
    propagator : {"ideal", "slip"}
    uncertainty : InputUncertainty, optional
        The case's declared input errors (scalar sigmas; a per-cell slope raster is not shipped
        with every run: plan it with :func:`ompl_slip.plan`). None: the campaign's, else the
        site problem's, else exact inputs.
    """

    label: str
    alpha: float = 0.7
    mass: float = 50.0
    planner: str = "RRT"
    time_limit: float | None = None
    propagator: str = "ideal"
    uncertainty: Any = None

    def __post_init__(self) -> None:
        if not isinstance(self.label, str) or not self.label:
            raise ParameterError(f"a case's label must be a non-empty string, got {_short(self.label)}")
        put = partial(object.__setattr__, self)
        put("alpha", RiskModel(alpha=_number("alpha", self.alpha)).alpha)     # in (0, 1)
        put("mass", Rover(mass=_number("mass", self.mass)).mass)               # > 0
        if self.time_limit is not None:
            put("time_limit", check_time_limit("time_limit", _number("time_limit", self.time_limit)))
        if not isinstance(self.planner, str):
            raise ParameterError(f"planner must be a registry name (str), got {self.planner!r}")
        if not isinstance(self.propagator, str):
            raise ParameterError(f"propagator must be 'ideal' or 'slip' (str), got {self.propagator!r}")
        put("uncertainty", scalar_uncertainty(f"case {self.label!r}", self.uncertainty))

    def check_names(self) -> "Case":
        """This case, once its planner and propagator are known names (OMPL's registry)."""
        _check_names(self.planner, self.propagator)
        return self

    def rover(self, base: Rover | None = None) -> Rover:
        """The rover of this case: ``base`` (default: the paper's) carrying :attr:`mass`."""
        return (base if base is not None else Rover()).with_mass(self.mass)

    def risk(self, base: RiskModel | None = None) -> RiskModel:
        """The risk model of this case: ``base`` (default: Table 3) at level :attr:`alpha`."""
        return replace(base if base is not None else RiskModel(), alpha=self.alpha)

    def problem(self, site_problem, *, rover: Rover | None = None, risk: RiskModel | None = None,
                slip_model: SlipModel | None = None, options: Any = None, uncertainty: Any = None):
        """The case's :class:`~ompl_slip.planning.problem.Problem` on a site's problem: its mass, level,
        motion model and input errors on the given bases (default: the site problem's own)."""
        site = site_problem
        errors = next((u for u in (self.uncertainty, uncertainty, site.uncertainty) if u is not None), None)
        return replace(site, rover=self.rover(rover if rover is not None else site.rover),
                       risk=self.risk(risk if risk is not None else site.risk),
                       slip_model=slip_model if slip_model is not None else site.slip_model,
                       options=options if options is not None else site.options, propagator=self.propagator,
                       uncertainty=errors)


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
        one budget ``time_limit``, spent by the anytime phases).
    first_solution : bool
        The paper's Algorithm 1: the planner's first solution as it is (``plan(first_solution=True)``).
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
    uncertainty: Any = None
    first_solution: bool = False

    @classmethod
    def from_problem(cls, problem, *, case: str, case_index: int, run: int, site: str, planner: str,
                     time_limit: float, seed: int, dt: float = DEFAULT_DT,
                     timeout: float | None = None, optimize: float = 0.0,
                     first_solution: bool = False) -> "RunSpec":
        """The run of ``problem`` (a :class:`~ompl_slip.planning.problem.Problem`): its start, goal, goal
        tolerance, rover, models, motion model, options and input errors (scalar sigmas), without
        its terrain (shipped apart)."""
        return cls(case=case, case_index=case_index, run=run, site=site,
                   terrain_source=str(problem.terrain.source), start=problem.start, goal=problem.goal,
                   goal_tolerance=problem.goal_tolerance, planner=planner, propagator=problem.propagator,
                   time_limit=time_limit, seed=seed, rover=problem.rover, risk=problem.risk,
                   slip_model=problem.slip_model, options=problem.options, dt=dt,
                   timeout=time_limit + optimize + DEFAULT_TIMEOUT_MARGIN if timeout is None else timeout,
                   optimize=optimize, uncertainty=scalar_uncertainty(f"site {site!r}", problem.uncertainty),
                   first_solution=first_solution)

    def problem(self, terrain: Terrain):
        """The :class:`~ompl_slip.planning.problem.Problem` of this run on its site's ``terrain`` (the
        engine ships the terrain apart; everything else of the problem is here)."""
        from ompl_slip.planning.problem import Problem

        return Problem(terrain, self.start, self.goal, self.goal_tolerance, rover=self.rover,
                       slip_model=self.slip_model, risk=self.risk, propagator=self.propagator,
                       options=self.options, uncertainty=self.uncertainty)

    @property
    def run_id(self) -> str:
        """The run's identity in an output table (resuming skips the ids already there)."""
        opt = f"/o{self.optimize:g}" if self.optimize > 0.0 else ("/first" if self.first_solution else "")
        u = self.uncertainty
        errors = "" if u is None else "/u" + ",".join(f"{v:g}" for v in u.key())
        return (f"{self.site}/m{self.rover.mass:g}/a{self.risk.alpha:g}/{self.planner}/"
                f"{self.propagator}/t{self.time_limit:g}{opt}{errors}/s{self.seed}")

    def parameters(self) -> dict[str, Any]:
        """The run's parameter columns of the output table."""
        return {"run_id": self.run_id, "case": self.case, "site": self.site,
                "terrain": self.terrain_source, "start_x_m": self.start[0], "start_y_m": self.start[1],
                "start_yaw_rad": self.start[2], "goal_x_m": self.goal[0], "goal_y_m": self.goal[1],
                "goal_tolerance_m": self.goal_tolerance, "mass_kg": self.rover.mass,
                "alpha": self.risk.alpha, "planner": self.planner, "propagator": self.propagator,
                "time_limit_s": self.time_limit, "optimize_s": self.optimize,
                "first_solution": self.first_solution, "seed": self.seed,
                "run": self.run, **sigma_columns(self.uncertainty)}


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
    """A campaign: every site x case, once per seed. The cases are the grid mass x alpha x
    planner x propagator, or the list ``cases``.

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
    cases : tuple of Case
        The cases one by one, instead of the grid (then the four fields above are left at their
        defaults and become the distinct values the cases use). Their labels are the table's
        ``case`` column (prefixed by the site's name when there are several sites); a case
        without a time limit takes ``time_limit``.
    seeds : tuple of int
        Run k of every case uses ``seeds[k]`` (default 0, 1, 2).
    time_limit : float, s
        Budget of one solve (default :data:`DEFAULT_TIME_LIMIT`); a listed case may give its own.
    optimize : float, s
        The former explicit split: the planner's ``time_limit``, then this many seconds of
        improvement (default 0: the one budget ``time_limit``, spent by the anytime phases of
        :func:`ompl_slip.plan`); needs the ideal propagator, as ``plan(optimize=...)`` does.
    first_solution : bool
        The paper's Algorithm 1 in every run: the planner's first solution as it is (default
        False: the budget buys the best path found within it).
    timeout_margin : float, s
        A run whose process is still going ``time_limit + optimize + timeout_margin`` after it
        started is killed and recorded as failed (default :data:`DEFAULT_TIMEOUT_MARGIN`).
    dt : float, s
        Sampling step of the re-simulated paths (default :data:`DEFAULT_DT`).
    name : str
    uncertainty : InputUncertainty, optional
        Declared input errors of every case that gives none (scalar sigmas; default: the site
        problem's, else exact inputs).
    """

    sites: tuple[Site, ...]
    masses: tuple[float, ...] = GRID_DEFAULTS["masses"]
    alphas: tuple[float, ...] = GRID_DEFAULTS["alphas"]
    planners: tuple[str, ...] = GRID_DEFAULTS["planners"]
    propagators: tuple[str, ...] = GRID_DEFAULTS["propagators"]
    seeds: tuple[int, ...] = (0, 1, 2)
    time_limit: float = DEFAULT_TIME_LIMIT
    timeout_margin: float = DEFAULT_TIMEOUT_MARGIN
    dt: float = DEFAULT_DT
    name: str = "campaign"
    optimize: float = 0.0
    cases: tuple[Case, ...] = ()
    first_solution: bool = False
    uncertainty: Any = None

    def __post_init__(self) -> None:
        put = partial(object.__setattr__, self)
        put("uncertainty", scalar_uncertainty("campaign", self.uncertainty))
        sites = tuple(self.sites)
        if not sites:
            raise ParameterError("a campaign needs at least one site (scenarios or terrains)")
        names = [s.name for s in sites]
        for n in names:
            if names.count(n) > 1:
                raise ParameterError(f"two sites are named {n!r}; give them distinct 'name's")
        put("sites", sites)
        if self.cases:
            put("cases", check_cases(self.cases, self.time_limit))
            for key, default in GRID_DEFAULTS.items():
                used = tuple(dict.fromkeys(getattr(c, GRID_FIELDS[key]) for c in self.cases))
                if tuple(getattr(self, key)) not in (default, used):    # (used: a replace() of one)
                    raise ParameterError(f"give the cases or the grid ({', '.join(GRID_DEFAULTS)}), not "
                                         f"both (got cases and {key})")
                put(key, used)
        else:
            put("cases", ())
            self._check_grid()
        put("seeds", _seeds(self.seeds))
        if self.n_cases * len(self.seeds) > MAX_CAMPAIGN_RUNS:
            raise ParameterError(f"{self.n_cases} cases x {len(self.seeds)} seeds = {self.n_cases * len(self.seeds)} "
                                 f"runs, more than a campaign holds ({MAX_CAMPAIGN_RUNS}); split the study")
        check_time_limit("time_limit", _number("time_limit", self.time_limit))
        check_time_limit("timeout_margin", _number("timeout_margin", self.timeout_margin), zero=True)
        check_time_limit("optimize", _number("optimize", self.optimize), zero=True)
        if not isinstance(self.first_solution, bool):
            raise ParameterError(f"first_solution must be true or false, got {_short(self.first_solution)}")
        if self.first_solution and self.optimize > 0.0:
            raise ParameterError("first_solution keeps the planner's first path: give it or optimize, not both")
        if self.optimize > 0.0 and self.propagators != ("ideal",):
            raise ParameterError(f"optimize needs propagators ['ideal'] (a slip-aware path's arcs change "
                                 f"with its speed), got {list(self.propagators)}")
        check_positive("dt", _number("dt", self.dt), "s")

    def _check_grid(self) -> None:
        put = partial(object.__setattr__, self)
        put("masses", _tuple("masses", self.masses, float))
        for m in self.masses:
            check_positive("masses", m, "kg")
        put("alphas", _tuple("alphas", self.alphas, float))
        for a in self.alphas:
            RiskModel(alpha=a)                      # alpha in (0, 1)
        put("planners", _tuple("planners", self.planners, str))
        put("propagators", _tuple("propagators", self.propagators, str))
        for planner in self.planners:
            _check_names(planner=planner)
        for prop in self.propagators:
            _check_names(propagator=prop)

    @property
    def n_cases(self) -> int:
        per_site = len(self.cases) or len(self.masses) * len(self.alphas) * len(self.planners) * len(self.propagators)
        return len(self.sites) * per_site

    def site_cases(self) -> list[tuple[Site, Case]]:
        """Every (site, case), in case order: per site, the listed cases or the grid (mass,
        then alpha, planner, propagator)."""
        if self.cases:
            prefix = len(self.sites) > 1
            return [(s, replace(c, label=f"{s.name} {c.label}" if prefix else c.label,
                                time_limit=self.time_limit if c.time_limit is None else c.time_limit))
                    for s in self.sites for c in self.cases]
        out = []
        for site, mass, alpha, planner, prop in itertools.product(self.sites, self.masses, self.alphas,
                                                                  self.planners, self.propagators):
            label = f"{site.name} m={mass:g} a={alpha:g} {planner}" + (f" {prop}" if len(self.propagators) > 1 else "")
            out.append((site, Case(label, alpha=alpha, mass=mass, planner=planner, time_limit=self.time_limit,
                                   propagator=prop)))
        return out

    def runs(self, problems: Mapping[str, Any], *, rover: Rover | None = None,
             risk: RiskModel | None = None, slip_model: SlipModel | None = None,
             options: Any = None) -> list[RunSpec]:
        """Every run, seed by seed (the first seed of every case first, so a partial campaign
        covers all cases).

        Parameters
        ----------
        problems : mapping
            ``{site name: Problem}``, as :meth:`load_sites` gives.
        rover, risk, slip_model : optional
            Bases (default: the site problem's); each case sets the mass and alpha.
        options : PlanningOptions, optional
            Default: the site problem's.

        Raises
        ------
        ParameterError, PlanningError
            A case that makes no valid problem on its site (a mass outside the slip model's
            domain), naming the case.
        """
        pairs = self.site_cases()
        made = []
        for site, case in pairs:
            try:
                made.append(case.problem(problems[site.name], rover=rover, risk=risk, slip_model=slip_model,
                                         options=options, uncertainty=self.uncertainty))
            except OmplSlipError as exc:
                raise type(exc)(f"case {case.label!r}: {exc}") from None
        return [RunSpec.from_problem(problem, case=case.label, case_index=i, run=k, site=site.name,
                                     planner=case.planner, time_limit=case.time_limit, seed=seed, dt=self.dt,
                                     timeout=case.time_limit + self.optimize + self.timeout_margin,
                                     optimize=self.optimize, first_solution=self.first_solution)
                for k, seed in enumerate(self.seeds) for i, ((site, case), problem) in enumerate(zip(pairs, made))]

    def load_sites(self) -> dict[str, Any]:
        """``{site name: Problem}``; each terrain built once, and sites on the same file content
        at the same settings share it (:meth:`Site.terrain_key`), so that it is shipped to the
        workers once."""
        terrains: dict = {}
        return {s.name: s.load(terrains) for s in self.sites}


def _check_names(planner: str | None = None, propagator: str | None = None) -> None:
    """A planner and a propagator known to OMPL's registry (else one line listing the valid ones)."""
    from ompl_slip.ompl.checker.validity import PROPAGATORS
    from ompl_slip.ompl.planning.registry import PLANNERS

    if planner is not None and planner not in PLANNERS:
        raise unknown_name("planner", planner, tuple(PLANNERS))
    if propagator is not None and propagator not in PROPAGATORS:
        raise unknown_name("propagator", propagator, tuple(PROPAGATORS))


def check_cases(cases: Any, time_limit: float = DEFAULT_TIME_LIMIT) -> tuple[Case, ...]:
    """A campaign's listed cases, checked: Case objects with known names, distinct labels and
    distinct parameters (two cases with the same parameters, a case without a time limit taking
    ``time_limit``, would be the same runs)."""
    out = tuple(cases)
    if not out:
        raise ParameterError("cases must not be empty")
    seen: dict = {}
    for c in out:
        if not isinstance(c, Case):
            raise ParameterError(f"cases must be ompl_slip.campaign.Case objects, got {type(c).__name__}")
        c.check_names()
        key = (c.mass, c.alpha, c.planner, c.propagator, time_limit if c.time_limit is None else c.time_limit,
               c.uncertainty)
        if key in seen:
            raise ParameterError(f"cases {seen[key]!r} and {c.label!r} have the same parameters (they "
                                 "would be the same runs)")
        seen[key] = c.label
    labels = [c.label for c in out]
    for label in labels:
        if labels.count(label) > 1:
            raise ParameterError(f"two cases are labelled {label!r}; give them distinct labels")
    return out


def scalar_uncertainty(where: str, value: Any):
    """``value`` as a campaign carries input errors: None when nothing is declared, else an
    InputUncertainty of scalar sigmas (a slope raster is refused, naming ``where``)."""
    from ompl_slip.safety.uncertainty import as_uncertainty

    unc = as_uncertainty(value)
    if unc is not None and np.ndim(unc.slope):
        raise ParameterError(f"{where}: a campaign's input errors are scalar sigmas (a per-cell slope raster "
                             "is not shipped with every run; plan such a problem with ompl_slip.plan)")
    return unc


def sigma_columns(unc: Any) -> dict[str, float | None]:
    """The table's columns of a run's declared input errors (None: exact inputs)."""
    names = ("slope_sigma_deg", "heading_sigma_deg", "mass_sigma_kg", "speed_sigma")
    if unc is None:
        return dict.fromkeys(names)
    return dict(zip(names, (float(unc.slope), unc.heading, unc.mass, unc.speed)))


def _content_hash(path: Any) -> str:
    """SHA-256 of a file's bytes (a folder, e.g. an ESRI grid, or an unreadable path: its
    resolved name, so that loading it reports the real error)."""
    import hashlib

    from ompl_slip.inputs import special_kind

    p = Path(os.fspath(path))
    if special_kind(p) is not None:     # a FIFO would block here: the terrain loader refuses it
        return f"path:{p.resolve()}"
    try:
        h = hashlib.sha256()
        with open(p, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        return h.hexdigest()
    except OSError:
        return f"path:{p.resolve()}"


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


def seeds_text(seeds: Sequence[int]) -> str:
    """``0..9`` for a contiguous range, else the list."""
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}..{s[-1]}"
    return ", ".join(map(str, s))


# load_campaign, campaign_from_dict and the file's keys moved to spec_file (_compat.MOVED_NAMES)
__getattr__, __dir__ = module_getattr(__name__)
