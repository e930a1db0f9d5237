"""The outcome of a planning run: what ran, the path, and its independent verification.

Pure data and numpy: a :class:`PlanResult` holds no OMPL object, so it pickles, outlives the
planner, and can be written to JSON or CSV and read back by other tools.

File schemas
------------
JSON (``to_json``)::

    {"format": "ompl-slip-plan", "version": 1,
     "status": "Exact solution", "solved": true,
     "planner": "RRT", "planner_ran": "RRT", "implementation": "native",
     "solve_time_s": 0.41, "seed": 3, "duration_s": 286.0,
     "duration_lower_bound_s": 69.9, "duration_ratio": 1.08,    # duration / bound (null unsolved)
     "anytime": {"time_to_first_s": 0.2, "first_duration_s": 216.8, "improvements": 74,
                 "history": [[t_s, duration_s], ...], "final_ratio": 1.08,
                 "stop_reason": "budget used", ...},   # what the budget bought (AnytimeRecord)
     "terrain": {"source": "terrains/slope15.ply", "cell_size_m": 0.1, "bounds_m": [x0, y0, x1, y1], "sha256": "...",
                 "surface": null or "any" | "bilinear" | "sw-ne" | "nw-se",   # a DEM's declared surface
                 "crs": null or {"name": "EPSG:32633", "wkt": "...", ["map_crs": {"name", "wkt"}]}},
     "start": [x, y, yaw_rad], "goal": [x, y], "goal_tolerance_m": 0.5,
     "propagator": "ideal", "step_size_s": 0.25,
     "rover": {...}, "slip_model": {...}, "risk": {...}, "options": {...},
     "states": [[x, y, yaw], ...],            # n states (m, m, rad)
     "controls": [[omega_l, omega_r], ...],   # n - 1 controls (rad/s)
     "durations": [...],                      # n - 1 durations (s)
     "trajectory": {"dt_s": 0.05, "t": [...], "x": [...], ...},   # the columns of Trajectory
     "verification": {"passed": true, "max_rho_s": ..., ...}}

CSV (``to_csv``): one row per trajectory sample with the columns of
:class:`~ompl_slip.motion.trajectory.Trajectory`, preceded by ``# key: value`` comment lines holding
the scalar fields above (status, planner, seed, terrain source, parameters as JSON).
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import field, asdict, dataclass
from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.outputs import atomic_write
from ompl_slip.planning.problem import DEFAULT_DT, Problem
from ompl_slip.motion.trajectory import Trajectory, Verification

__all__ = ["DEFAULT_DT", "PLAN_FILE_FORMAT", "PLAN_FILE_VERSION", "PlanResult"]

PLAN_FILE_FORMAT = "ompl-slip-plan"
PLAN_FILE_VERSION = 1


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A planning run's outcome (see :func:`ompl_slip.plan`): the problem, what ran, the path.

    Attributes
    ----------
    problem : Problem
        What was solved: terrain, start, goal, goal tolerance, rover, models, options.
    status : str
        OMPL's status name ("Exact solution", "Approximate solution", "Timeout", ...), judged
        from the problem definition (some planners report EXACT_SOLUTION for approximate ones).
    solved : bool
        True only for an exact solution whose re-simulation passed :meth:`verify`.
    planner : str
        The name asked for.
    planner_ran : str
        The planner that actually ran (e.g. "RRT", or "pySST" where the wheel has no SST).
    implementation : {"native", "python", "custom"}
    solve_time : float, s
    states : (n, 3) array
        ``(x, y, yaw)`` of the path's states.
    controls : (n - 1, 2) array, rad/s
    durations : (n - 1,) array, s
    seed : int or None
    message : str
        Why the run is not solved, when it is not.
    lower_bound_s : float or None, s
        The lower bound on any safe path's duration for this problem
        (:func:`ompl_slip.safety.lower_bound.lower_bound`), when the caller computed it; None: computed
        on first use of :attr:`duration_lower_bound_s`.
    optimization : dict
        What ``plan(optimize=...)`` did (empty otherwise): ``duration_before_s``,
        ``duration_retimed_s``, ``duration_after_s`` [s], shortcut ``attempts`` and ``accepted``,
        ``time_s`` spent (:class:`ompl_slip.planning.optimize.OptimizeStats`).
    anytime : AnytimeRecord or None
        What the budget bought (:class:`ompl_slip.planning.anytime.AnytimeRecord`): the time to the first
        solution, the improvements, the final ratio to the bound and why the plan stopped.
    """

    problem: Problem
    status: str
    solved: bool
    planner: str
    planner_ran: str
    implementation: str
    solve_time: float
    states: np.ndarray
    controls: np.ndarray
    durations: np.ndarray
    seed: int | None = None
    message: str = ""
    lower_bound_s: float | None = None
    optimization: dict = field(default_factory=dict)
    anytime: Any = None

    @property
    def duration(self) -> float:
        """Total travel time of the path (s): the sum of the control durations."""
        return float(np.sum(self.durations))

    @property
    def duration_lower_bound_s(self) -> float:
        """No safe path from the start to the goal disc is faster than this (s; inf when none
        exists): :func:`ompl_slip.safety.lower_bound.lower_bound` for this problem, computed once."""
        if self.lower_bound_s is None:
            object.__setattr__(self, "lower_bound_s", self.problem.lower_bound().seconds)
        return float(self.lower_bound_s)

    @property
    def duration_ratio(self) -> float:
        """``duration / duration_lower_bound_s``: how far the path is from the fastest any safe
        path could be (>= 1); NaN without a solved path or when the bound is 0 or inf."""
        if not self.solved:
            return math.nan
        bound = self.duration_lower_bound_s
        return self.duration / bound if 0.0 < bound < math.inf else math.nan

    @property
    def goal_distance(self) -> float:
        """Distance (m) from the path's last state to the goal position (inf without a path)."""
        return self.problem.goal_distance(self.states)

    def _path(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if len(self.states) == 0:
            raise ParameterError("the plan has no path to re-simulate (status: " + self.status + ")")
        return self.states, self.controls, self.durations

    def trajectory(self, dt: float = DEFAULT_DT) -> Trajectory:
        """The path re-simulated from its controls, sampled at least every ``dt`` s
        (:meth:`Problem.trajectory`)."""
        return self.problem.trajectory(*self._path(), dt)

    def verify(self, dt: float = DEFAULT_DT) -> Verification:
        """Re-simulate the controls independently of the planner and check the whole path
        (:meth:`Problem.verify`).

        Parameters
        ----------
        dt : float, s
            Largest spacing between samples.
        """
        return self.problem.verify(*self._path(), dt)

    # ------------------------------------------------------------------ files
    def metadata(self) -> dict[str, Any]:
        """Everything but the arrays, as JSON-serialisable values."""
        return {
            "format": PLAN_FILE_FORMAT, "version": PLAN_FILE_VERSION,
            "status": self.status, "solved": self.solved, "message": self.message,
            "planner": self.planner, "planner_ran": self.planner_ran,
            "implementation": self.implementation, "solve_time_s": self.solve_time,
            "seed": self.seed, "duration_s": self.duration,
            "duration_lower_bound_s": self.duration_lower_bound_s, "duration_ratio": self.duration_ratio,
            "goal_distance_m": self.goal_distance,
            "optimization": dict(self.optimization),
            "anytime": self.anytime.as_dict() if self.anytime is not None else None,
            **self.problem.metadata(),
        }

    def to_json(self, path: str | os.PathLike[str], dt: float = DEFAULT_DT) -> None:
        """Write the result, its dense trajectory and its verification (module docstring)."""
        doc = self.metadata()
        doc["states"] = self.states.tolist()
        doc["controls"] = self.controls.tolist()
        doc["durations"] = self.durations.tolist()
        if len(self.states):
            traj = self.trajectory(dt)
            doc["trajectory"] = {"dt_s": dt, **{k: _json_list(v) for k, v in traj.as_dict().items()}}
            doc["verification"] = asdict(self.verify(dt))
        _write_text(path, json_text(doc, indent=1) + "\n")

    def to_csv(self, path: str | os.PathLike[str], dt: float = DEFAULT_DT) -> None:
        """Write the dense trajectory as CSV with the metadata as comment lines."""
        if len(self.states) == 0:
            raise ParameterError("the plan has no path to write as CSV (status: " + self.status + ")")
        traj = self.trajectory(dt)
        meta = self.metadata()
        with atomic_write(path, newline="", what="the plan") as fh:
            for key, value in meta.items():
                fh.write(f"# {key}: {json_text(value)}\n")
            w = csv.writer(fh)
            cols = Trajectory.columns()
            w.writerow(cols)
            data = traj.as_dict()
            for row in zip(*(data[c] for c in cols)):
                w.writerow([repr(float(v)) if c != "segment" else int(v) for c, v in zip(cols, row)])


def json_text(obj: Any, indent: int | None = None) -> str:
    """``obj`` as strict JSON (RFC 8259): the one encoder of the package's JSON (files, CLI).

    Non-finite floats (no path: an infinite goal distance; NaN statistics) become ``null``
    (JSON has no inf or NaN) and nothing else changes: strings are never rewritten (a path
    containing "NaN" stays itself). numpy scalars and arrays become numbers and lists, paths
    strings.
    """
    return json.dumps(_finite_or_null(obj), indent=indent, allow_nan=False, default=_json_default)


def _finite_or_null(obj: Any) -> Any:
    """``obj`` with every non-finite float (no path: inf goal distance) replaced by None."""
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    elif isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite_or_null(v) for v in obj]
    return obj


def _json_list(a: np.ndarray) -> list:
    """Array to a JSON list, with non-finite values as null (JSON has no inf/NaN)."""
    a = np.asarray(a)
    if a.dtype.kind in "iub":
        return a.tolist()
    return [float(v) if math.isfinite(v) else None for v in a.tolist()]


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _write_text(path: str | os.PathLike[str], text: str) -> None:
    with atomic_write(path, what="the plan") as fh:
        fh.write(text)
