"""The planning problem: the ground, where the rover starts and must go, the rover, its models.

One :class:`Problem` (terrain, start, goal, goal tolerance, rover, slip model, risk model,
motion model, planner options), validated once when it is made. Pure numpy, no OMPL:
:func:`ompl_slip.plan` and the benchmark solve it, :class:`~ompl_slip.planning.plan_result.PlanResult`
holds it, and :meth:`Problem.verify` re-simulates any path (states, controls, durations) against
it independently of the planner that made the path.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import asdict, dataclass, field
from typing import Any, Sequence

import numpy as np

from ompl_slip.errors import ParameterError, PlanningError, unknown_name
from ompl_slip.formatting import coord
from ompl_slip.pose import as_radians
from ompl_slip.models.risk import RiskModel
from ompl_slip.motion.rover import Rover, wrap_angle
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.motion.trajectory import MOTION_MODELS, Trajectory, Verification, evaluate, judge, simulate
from ompl_slip.safety.uncertainty import InputUncertainty, as_uncertainty
from ompl_slip.validation import (
    MAX_TIME_LIMIT,
    check_finite,
    check_int_at_least,
    check_nonnegative,
    check_positive,
    check_probability,
)

__all__ = ["DEFAULT_DT", "DEFAULT_GOAL_TOLERANCE", "DEFAULT_STEP_SIZE", "OBJECTIVES", "PlanningOptions",
           "Problem"]

logger = logging.getLogger(__name__)

#: Default goal tolerance (m): the paper does not state one; half a rover length.
DEFAULT_GOAL_TOLERANCE = 0.5
#: Default propagation step (s): 0.25 s moves the rover at most 7.5 cm at 0.3 m/s, less than
#: one 0.1 m terrain cell, so each step's risk bound looks one cell around its end.
DEFAULT_STEP_SIZE = 0.25
#: Default sampling step of the re-simulation (:meth:`Problem.trajectory`, :meth:`Problem.verify`), s.
DEFAULT_DT = 0.05
#: What optimising planners may minimise (:attr:`PlanningOptions.objective`).
OBJECTIVES = ("time", "risk")


#: What the planner's two control coordinates mean (``PlanningOptions.control``): wheel speeds
#: (the paper's Algorithm 1) or a fraction of the safe speed and of the yaw rate left
#: (:mod:`ompl_slip.ompl.planners.speed_control`).
CONTROL_MODES = ("wheels", "safe_speed")


@dataclass(frozen=True)
class PlanningOptions:
    """Planner settings the paper leaves unstated, with our documented defaults.

    Attributes
    ----------
    step_size : float, s
        Propagation step (:data:`DEFAULT_STEP_SIZE`).
    min_control_steps, max_control_steps : int
        Range of a control's duration in steps (default 4..40: 1 s to 10 s).
    heading_weight : float
        Weight of the heading in OMPL's SE2 distance. 0 (default) measures nearest neighbours
        by position only, as the paper's Algorithm 1 does ("relative attitude is not
        considered"); OMPL's own default is 0.5.
    goal_bias : float
        Probability that RRT-like planners steer toward the goal (OMPL's default 0.05).
    objective : {"time", "risk"}
        What optimising planners (SST) minimise: travel time (sum of control durations), or
        time + ``risk_weight`` x the integral of max(rho_s, rho_beta) over time.
    risk_weight : float, s per (unit risk x s)
    syclop_grid : int
        Cells per side of Syclop's grid decomposition of the terrain.
    nominal_speed : float or None, m/s
        Speed at which states without a recorded control are checked (None: top speed).
    control : {"wheels", "safe_speed"}
        What the planner's two control coordinates mean. ``"wheels"`` (default): the wheel
        speeds (rad/s), sampled uniformly, as in the paper's Algorithm 1. ``"safe_speed"``: a
        fraction of the top safe speed at the current heading and of the yaw rate left
        (:mod:`ompl_slip.ompl.planners.speed_control`); outputs hold wheel speeds either way.
    speed_fraction_low : float
        Smallest speed fraction of the ``"safe_speed"`` mode, in [0, 1).
    """

    step_size: float = DEFAULT_STEP_SIZE
    min_control_steps: int = 4
    max_control_steps: int = 40
    heading_weight: float = 0.0
    goal_bias: float = 0.05
    objective: str = "time"
    risk_weight: float = 1.0
    syclop_grid: int = 20
    nominal_speed: float | None = None
    control: str = "wheels"
    speed_fraction_low: float = 0.0

    def __post_init__(self) -> None:
        check_positive("step_size", self.step_size, "s")
        lo = check_int_at_least("min_control_steps", self.min_control_steps, 1)
        hi = check_int_at_least("max_control_steps", self.max_control_steps, 1)
        if hi < lo:
            raise ParameterError(f"max_control_steps ({hi}) must be >= min_control_steps ({lo})")
        check_nonnegative("heading_weight", self.heading_weight)
        check_probability("goal_bias", self.goal_bias)
        if self.objective not in OBJECTIVES:
            raise unknown_name("objective", self.objective, OBJECTIVES)
        check_nonnegative("risk_weight", self.risk_weight)
        check_int_at_least("syclop_grid", self.syclop_grid, 2)
        if self.nominal_speed is not None:
            check_positive("nominal_speed", self.nominal_speed, "m/s")
        if self.control not in CONTROL_MODES:
            raise unknown_name("control", self.control, CONTROL_MODES)
        low = check_probability("speed_fraction_low", self.speed_fraction_low)
        if low >= 1.0:
            raise ParameterError(f"speed_fraction_low must lie in [0, 1), got {low!r}")


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated planning problem.

    Made once, checked once: ``Problem(terrain, start, goal, ...)`` loads a terrain given as a
    path, fills in the defaults for the models and options given as None, and raises a
    one-line error naming the argument for anything invalid. The start's safety and the
    goal's traversability need the risk table and are checked when the OMPL problem is built
    (:func:`ompl_slip.ompl.planning.solve.build_setup`).

    Attributes
    ----------
    terrain : Terrain
        Given as a Terrain, or a mesh/DEM path for :meth:`Terrain.load`.
    start : (x, y, yaw) : (m, m, rad), or Pose
        The rover starts standing still. Inside the terrain's bounds, on ground. The yaw may be
        any finite angle; it is kept wrapped to [-pi, pi) (OMPL's SO2 bounds). A
        :class:`~ompl_slip.pose.Pose` carries its unit (a scenario's start, ``Pose.degrees``) and
        is converted; the attribute is always the plain tuple in radians.
    goal : (x, y) : m
        Goal position, two values (a yaw is refused: the goal heading is free, as in the
        paper). Inside the bounds, on ground.
    goal_tolerance : float, m
        Radius of the goal disc (> 0; :data:`DEFAULT_GOAL_TOLERANCE`).
    rover : Rover
        Default: the paper's rover (r = 0.168 m, d = 0.5 m, 50 kg, 0.3 m/s top speed).
    slip_model : SlipModel
        Default: Table 2, m0 = 60 kg, 20 deg domain.
    risk : RiskModel
        Default: Table 3, alpha = 0.7.
    propagator : {"ideal", "slip"}
        Motion model: ``"ideal"`` is Eq. 14 (the paper's); ``"slip"`` reduces the forward speed
        by 1 - s and drifts downhill by beta.
    options : PlanningOptions
        The settings the paper leaves unstated.
    uncertainty : InputUncertainty, optional
        Declared errors of the slope, heading, mass and wheel speed (:mod:`ompl_slip.safety.uncertainty`):
        the planner's check, the verification, the risk map and the lower bound take the CVaR over
        them. Default None: exact inputs, the paper's problem (an InputUncertainty with every sigma
        0 is the same).
    """

    terrain: Terrain
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_tolerance: float = DEFAULT_GOAL_TOLERANCE
    rover: Rover = field(default_factory=Rover)
    slip_model: SlipModel = field(default_factory=SlipModel)
    risk: RiskModel = field(default_factory=RiskModel)
    propagator: str = "ideal"
    options: PlanningOptions = field(default_factory=PlanningOptions)
    uncertainty: InputUncertainty | None = None

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "terrain", _load_terrain(self.terrain))
        x, y, yaw = _pose("start", as_radians(self.start), 3)   # a Pose in degrees (a scenario's) converted
        put(self, "start", (x, y, float(wrap_angle(yaw))))   # a heading is an angle: any value, kept in [-pi, pi)
        put(self, "goal", _pose("goal", self.goal, 2))
        for name, cls in (("rover", Rover), ("slip_model", SlipModel), ("risk", RiskModel),
                          ("options", PlanningOptions)):
            obj = getattr(self, name)
            if obj is None:
                put(self, name, cls())
            elif not isinstance(obj, cls):
                raise ParameterError(f"{name} must be an ompl_slip.{cls.__name__}, got {type(obj).__name__}")
        self.slip_model.check_mass(self.rover.mass, "rover mass")
        put(self, "goal_tolerance", check_positive("goal_tolerance", self.goal_tolerance, "m"))
        if self.propagator not in MOTION_MODELS:
            raise unknown_name("propagator", self.propagator, MOTION_MODELS)
        _on_ground(self.terrain, "start", self.start[0], self.start[1])
        _on_ground(self.terrain, "goal", self.goal[0], self.goal[1])
        unc = as_uncertainty(self.uncertainty)
        put(self, "uncertainty", unc)
        if unc is not None:
            unc.check_raster(self.terrain.shape, self.terrain.mask)   # a raster of another shape, or NaN on ground: refused
            beyond = unc.outside_validated(self.risk.alpha, min(self.risk.sigma_s, self.risk.sigma_beta))
            if beyond:
                logger.info("declared input errors beyond the range the Monte-Carlo test of the risk bound "
                            "covers (%s; docs/uncertainty.md): the bound is proven for any sigmas, its "
                            "tightness there is not measured", "; ".join(beyond))

    @classmethod
    def of(cls, terrain: "Problem | Terrain | str | os.PathLike", start: Sequence[float] | None = None,
           goal: Sequence[float] | None = None, **parts: Any) -> "Problem":
        """``terrain`` itself when it is a Problem (then no other part may be given), else a
        Problem of the parts; a part given as None takes its default.

        For functions that take either a whole problem or its parts (:func:`ompl_slip.plan`,
        :func:`~ompl_slip.ompl.benchmark.run.run_benchmark`).
        """
        given = {k: v for k, v in parts.items() if v is not None}
        if isinstance(terrain, Problem):
            extra = [k for k, v in (("start", start), ("goal", goal), *given.items()) if v is not None]
            if extra:
                raise ParameterError(f"give either a Problem or its parts, not both (got a Problem and "
                                     f"{', '.join(extra)})")
            return terrain
        if start is None or goal is None:
            raise ParameterError("start and goal are needed with a terrain (or pass a Problem)")
        return cls(terrain, start, goal, **given)

    @property
    def step_size(self) -> float:
        """Propagation step (s) of the planner and of the re-simulation."""
        return self.options.step_size

    def goal_distance(self, states: np.ndarray) -> float:
        """Distance (m) from the last of ``states`` to the goal position; inf without states."""
        if len(states) == 0:
            return math.inf
        return float(math.hypot(states[-1][0] - self.goal[0], states[-1][1] - self.goal[1]))

    # ------------------------------------------------------------------ re-simulation
    def _simulate(self, states, controls, durations, dt: float):
        if len(states) == 0:
            raise ParameterError("there is no path to re-simulate")
        if len(controls) == 0:  # the start is in the goal region: the rover stands still
            controls, durations = np.zeros((1, 2)), np.zeros(1)
        for name, value, limit, unit in (("controls", controls, MAX_WHEEL_SPEED, "rad/s"),
                                         ("durations", durations, MAX_TIME_LIMIT, "s")):
            try:
                finite = bool((np.abs(np.asarray(value, dtype=float)) <= limit).all())
            except (TypeError, ValueError):
                finite = False
            if not finite:          # an inf wheel speed would reach numpy as inf * 0 = NaN, with a warning
                raise ParameterError(f"{name} must be finite real numbers of magnitude at most {limit:g} {unit}")
        return simulate(states[0], controls, durations, self.rover, dt=dt, motion=self.propagator,
                        terrain=self.terrain, slip_model=self.slip_model, step_size=self.step_size)

    def trajectory(self, states: np.ndarray, controls: np.ndarray, durations: np.ndarray,
                   dt: float = DEFAULT_DT) -> Trajectory:
        """A path re-simulated from its controls and sampled at least every ``dt`` seconds.

        Integrates the controls from ``states[0]`` with this problem's motion model (exact
        arcs; slip-aware with the slip held per propagation step when ``propagator="slip"``)
        and evaluates slope (on the terrain's source surface), heading, slip and both risks with
        the terrain's and models' own vectorised functions.

        Parameters
        ----------
        states : (n, 3) array
            ``(x, y, yaw)`` of the path's states (only the first is used here).
        controls : (n - 1, 2) array, rad/s
        durations : (n - 1,) array, s
        dt : float, s
        """
        samples, _ = self._simulate(states, controls, durations, dt)
        return evaluate(self.terrain, self.rover, self.slip_model, self.risk, samples,
                        controls if len(controls) else np.zeros((1, 2)), self.uncertainty)

    def verify(self, states: np.ndarray, controls: np.ndarray, durations: np.ndarray,
               dt: float = DEFAULT_DT) -> Verification:
        """Re-simulate a path's controls independently of the planner and check all of it.

        Passes when every sample, including the first instant of each control at the pose
        where it starts, is on the terrain's source surface (the mesh's faces, the DEM between
        its posts: :meth:`Terrain.source_slope`, not the raster), inside the slip model's
        domain, and has rho(R_s) < 1 and rho(R_beta) < 1 there. Also reports how far the re-simulated segment ends
        are from ``states[1:]`` and from the goal.
        """
        samples, ends = self._simulate(states, controls, durations, dt)
        traj = evaluate(self.terrain, self.rover, self.slip_model, self.risk, samples,
                        controls if len(controls) else np.zeros((1, 2)), self.uncertainty)
        return judge(traj, ends, states, self.goal, dt, self.terrain.ground.describe())

    def lower_bound(self, **settings: Any):
        """:func:`ompl_slip.safety.lower_bound.lower_bound` of this problem (its terrain, start, goal,
        rover, models, motion and input errors); ``settings`` are that function's keywords
        (``cached_only``, ``search_cells``...). Computed once per terrain and arguments."""
        from ompl_slip.safety.lower_bound import lower_bound

        return lower_bound(self.terrain, self.start, self.goal, self.goal_tolerance, rover=self.rover,
                           slip_model=self.slip_model, risk=self.risk, motion=self.propagator,
                           uncertainty=self.uncertainty, **settings)

    # ------------------------------------------------------------------ files
    def metadata(self) -> dict[str, Any]:
        """The problem as JSON-serialisable values (the terrain by its source, cell size, bounds)."""
        t = self.terrain
        return {
            "terrain": {"source": t.source, "cell_size_m": t.cell_size, "bounds_m": list(t.bounds),
                        "sha256": t.content_hash,       # what `ompl-slip robustness` checks its terrain by
                        # the declared surface between a DEM's posts (null: a mesh), for re-verification
                        "surface": t.surface,
                        # the CRS of every x, y in a plan file (states, start, goal, trajectory)
                        "crs": None if t.georef is None else t.georef.as_dict()},
            "start": list(self.start), "goal": list(self.goal),
            "goal_tolerance_m": self.goal_tolerance, "propagator": self.propagator,
            "step_size_s": self.step_size, "rover": asdict(self.rover),
            "slip_model": self.slip_model.to_dict(), "risk": asdict(self.risk),
            "options": asdict(self.options),
            **({} if self.uncertainty is None else {"uncertainty": self.uncertainty.as_dict()}),
        }


#: Largest wheel speed a path to re-simulate may hold (rad/s): a million radians a second is beyond
#: any wheel, and 1e308 overflows the kinematics (inf * 0 = NaN, with numpy's warning).
MAX_WHEEL_SPEED = 1e6


def _load_terrain(terrain: Any) -> Terrain:
    if isinstance(terrain, Terrain):
        return terrain
    if isinstance(terrain, str | os.PathLike):
        return Terrain.load(terrain)
    raise ParameterError(f"terrain must be an ompl_slip.Terrain or a path, got {type(terrain).__name__}")


def _pose(name: str, value: Any, n: int) -> tuple[float, ...]:
    """``n`` finite coordinates (x, y[, yaw]); booleans and strings are not coordinates."""
    if isinstance(value, str | bytes):
        raise ParameterError(f"{name} must be a sequence of {n} numbers, got {value!r}")
    try:
        items = list(value)
    except TypeError:
        raise ParameterError(f"{name} must be a sequence of {n} numbers, got {value!r}") from None
    if len(items) != n:
        what = "x, y (the goal is a position: any heading)" if n == 2 else "x, y, yaw"
        raise ParameterError(f"{name} must have {n} values ({what}), got {len(items)}")
    return tuple(check_finite(f"{name} {label}", v) for label, v in zip(("x", "y", "yaw"), items))


def _on_ground(terrain: Terrain, name: str, x: float, y: float) -> None:
    xmin, ymin, xmax, ymax = terrain.bounds
    if not (xmin <= x < xmax and ymin <= y < ymax):
        raise PlanningError(f"{name} ({coord(x)}, {coord(y)}) is outside the terrain's bounds "
                            f"x in [{coord(xmin)}, {coord(xmax)}), y in [{coord(ymin)}, {coord(ymax)})")
    if not terrain.contains(x, y):
        raise PlanningError(f"{name} ({coord(x)}, {coord(y)}) has no ground under it (a hole in {terrain.source})")
