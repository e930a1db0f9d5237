"""The loop a rover runs: plan, drive a step, measure, update the model, re-check, re-plan.

:func:`drive` plans with the current model (:func:`ompl_slip.plan`, slip-aware propagation, so
the plan predicts where the rover really goes), then drives the plan's wheel speeds one
propagation step at a time through a :class:`~ompl_slip.adaptation.truth_world.TruthWorld`. After each step
the telemetry updates an :class:`~ompl_slip.adaptation.online_estimator.OnlineSlipEstimator` (``adapt``); the
rest of the plan is re-checked under the updated model with the step check (O(1) per step: the
same risk table and kernel as the planner's, :mod:`ompl_slip.safety.step_check`), the amplitudes at
the estimator's confidence sequence's bounds (true at every step at once with probability 1 -
delta; ``confidence``) and the offsets' standard errors in Eq. 13's sigma.

Every plan is **anytime within its budget** (:func:`plan_anytime`): a first solution (RRT), then
the path optimiser (:mod:`ompl_slip.planning.optimize`, re-timing at the largest safe speed and shortcuts,
with legs re-aimed for the slip) for the rest of the budget, verified like any plan. The
optimiser's work is counted in shortcut attempts (:class:`AnytimeSettings`), not in wall-clock
seconds, so a seeded drive repeats exactly. While the rover drives, the rest of the plan is
**improved** every ``improve_every`` steps: re-checked under the current model from where the
rover is, optimised from where it will be ``improve_every`` steps ahead (it drives them
meanwhile, so the budget is their time) and kept when at least ``min_gain`` seconds faster. A
re-plan starts when

- a remaining step is no longer safe under the updated model ("unsafe ahead"): the safe prefix is
  driven while the planner works (up to ``replan_budget`` s of it), and the new plan starts where
  the current model predicts the prefix ends; when that step is more than ``improve_every`` steps
  plus the re-plan's lead ahead, the rover does not wait: the new plan is made from where it will
  be ``improve_every`` steps ahead, with their time as its budget, while it drives them;
- the rover is farther than ``deviation`` from where the plan predicted ("off the plan"): if the
  rest of the plan, re-checked from where the rover is, is still safe and still ends in the goal
  disc, it is kept (predicted anew from there) and improved at once; otherwise a new plan;
- the plan ended outside the goal ("plan ended").

A re-plan that finds no safe path within its budget is retried from standstill (standing still is
safe: the paper's a5, b5 risks) with doubled budgets, ``replan_attempts`` times; then the rover
stops and the result says so. Without ``adapt`` the model stays the prior (the fixed-model
baseline): the same loop, re-checks, re-plans and improvements, under the prior; no learning.
``AnytimeSettings(first_solution=True)`` is the drive before anytime planning: every plan is RRT's
first solution, no improvement while driving, and a re-plan from scratch when the model has become
much more certain than the plan assumed (the new plan kept only if at least 5 % faster).

The result records what was executed (states, wheel-speed controls in rad/s and durations, as a
plan's JSON does), the true risk of every executed step (the true soil's Eq. 13 at the step's
start: what the planner would have computed had it known the soil), the estimates over time,
every re-plan and improvement with its latency, and the true-soil bound: the certified lower
bound (:mod:`ompl_slip.safety.lower_bound`) computed with the truth world's soil, which no safe drive in
that soil can beat. Nothing here imports OMPL at module level (the planner is called through
:func:`ompl_slip.plan` and the optimiser through its OMPL glue, imported when a plan is made).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError, PlanningError
from ompl_slip.adaptation.online_estimator import ConfidenceSequence, OnlineSlipEstimator, Prior
from ompl_slip.pose import as_radians
from ompl_slip.models.risk import RiskModel
from ompl_slip.safety.risk_table import terrain_risk_table
from ompl_slip.motion.rover import Rover
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.safety.step_check import kernels
from ompl_slip.tolerances import TOL
from ompl_slip.motion.trajectory import simulate
from ompl_slip.adaptation.truth_world import TruthWorld
from ompl_slip.safety.uncertainty import InputUncertainty, box_width
from ompl_slip.validation import (check_int_at_least, check_nonnegative, check_positive, check_seed,
                                  check_time_limit)

__all__ = ["DRIVE_FILE_FORMAT", "AnytimeSettings", "DriveResult", "drive", "plan_anytime"]

log = logging.getLogger(__name__)

#: ``format`` of a drive file.
DRIVE_FILE_FORMAT = "ompl-slip-drive"


@dataclass(frozen=True)
class AnytimeSettings:
    """How the drive spends its planning budgets (numbers the paper leaves open; measured defaults).

    Attributes
    ----------
    attempts_per_second : float, 1/s
        Shortcut attempts of the path optimiser per second of a plan's budget (50: measured 40-130
        per second on slope15 on 2 cores shared by eight processes). Counting attempts instead of
        seconds makes a seeded drive repeat exactly on any machine.
    wall_factor : float
        The optimiser stops anyway after this many times the budget of wall-clock time (a machine
        slower than the count assumes); such a plan is marked ``capped`` and is not reproducible.
    aims : int
        Steering attempts per shortcut leg (:class:`ompl_slip.planning.optimize.OptimizeSettings`: the
        slip-aware legs end short of their target and are re-aimed).
    improve_every : int
        Steps between improvements of the rest of the plan while driving (16: 4 s at 0.25 s
        steps); an improvement's budget is the time of those steps, which the rover drives
        meanwhile. An improvement is skipped when the (rounded) model has not moved since the
        last one and that one gained nothing.
    min_gain : float, s
        An improved plan is kept only when at least this much faster (0.5 s).
    plan_margin : float, 1
        The adaptive drive plans with Table 3's thresholds (s_th, beta_th) times 1 - this
        (0.02: the slip a plan allows is 2 % below the limit); the re-check judges with the
        thresholds themselves. An optimised plan is fast right up to the risk limit of the model
        it was made with: without a margin, each small move of the estimate makes the step ahead
        unsafe, and the rover stands for a re-plan. The confidence sequence's amplitude bound
        never widens, so the margin covers only the offsets' moves and the rover's few
        centimetres off the plan (0.05 under the posterior's box, whose amplitudes move both
        ways, was the default before issue 29.3; measured in benchmarks/RESULTS.md).
    goal_margin : float, m
        Plans aim at the goal disc shrunk by this much (at most half its radius; 0.25 m of the
        default 0.5 m); arrival is judged on the whole disc. An optimised path ends where it
        first enters its disc: aimed deeper, a rover that drifts off the plan by up to this much
        still ends in the goal, and the rest of its plan can be kept.
    narrowed : float, 1
        An improvement starts at once, ``narrow_lead`` steps ahead, when the worst-case soil the
        checker judges by (:func:`worst_soil`: a1 and b1 at 1 + k sigma) has become this much
        milder since the current plan or the last improvement was made (0.03: 3 % in a1 or b1;
        0: never): the estimate narrows within seconds of the first telemetry on a slope, and a
        plan made under the prior's box is then re-timed for it at once, not up to
        ``improve_every`` steps later. Under the confidence sequence the amplitudes' bound never
        widens, so a plan so re-timed stays safe as far as they go (docs/adaptation.md, "The
        safety promise").
    narrow_lead : int
        Steps ahead such an improvement is made from (4: 1 s at 0.25 s steps, its budget).
    anticipate : float
        Share of the adaptive drive's first plan's budget (its optimiser's attempts; the planner may
        take the whole budget for its first solution) spent planning for the soil the
        estimate will most likely show, its mean without the box (0.5; 0: off); the rest of the budget
        makes that path safe under the prior's box (its unsafe steps slowed to the largest safe
        speed, then the optimiser; :func:`plan_anytime` ``repair``). The first plan so has the
        shape of a path for the likely soil (on a climb: the zig-zag that also shows the rover
        its slip angle, which a climb along the fall line never does) at the speed the box
        allows, and is re-timed as the box narrows. 0: the first plan is made under the box;
        a path that cannot be made safe falls back to that too.
    first_solution : bool
        Every plan is RRT's first solution (the paper's Algorithm 1) and nothing is improved
        while driving: the drive as it was before anytime planning (module docstring).
    """

    attempts_per_second: float = 50.0
    wall_factor: float = 4.0
    aims: int = 3
    improve_every: int = 16
    min_gain: float = 0.5
    plan_margin: float = 0.02
    goal_margin: float = 0.25
    narrowed: float = 0.03
    narrow_lead: int = 4
    anticipate: float = 0.5
    first_solution: bool = False

    def __post_init__(self) -> None:
        check_positive("attempts_per_second", self.attempts_per_second, "1/s")
        check_positive("wall_factor", self.wall_factor)
        check_int_at_least("aims", self.aims, 1)
        check_int_at_least("improve_every", self.improve_every, 1)
        check_nonnegative("min_gain", self.min_gain, "s")
        if not 0.0 <= check_nonnegative("plan_margin", self.plan_margin) < 1.0:
            raise ParameterError(f"plan_margin must be in [0, 1), got {self.plan_margin!r}")
        check_nonnegative("goal_margin", self.goal_margin, "m")
        check_nonnegative("narrowed", self.narrowed)
        check_int_at_least("narrow_lead", self.narrow_lead, 1)
        if not 0.0 <= check_nonnegative("anticipate", self.anticipate) < 1.0:
            raise ParameterError(f"anticipate must be in [0, 1), got {self.anticipate!r}")
        if not isinstance(self.first_solution, bool):
            raise ParameterError(f"first_solution must be True or False, got {self.first_solution!r}")


@dataclass
class DriveResult:
    """What a :func:`drive` executed (module docstring)."""

    adapt: bool
    states: np.ndarray                 #: (n + 1, 3) executed poses at the step boundaries
    controls: np.ndarray               #: (n, 2) wheel speeds, rad/s ((0, 0): standing while re-planning)
    durations: np.ndarray              #: (n,) s: the propagation step, or the time stood
    true_rho_s: np.ndarray             #: (n,) the true soil's rho(R_s) at each step's start
    true_rho_beta: np.ndarray
    arrived: bool
    time_s: float                      #: driving time plus standing while re-planning
    stopped: str = ""                  #: why the rover stopped short ("" when it arrived)
    estimates: list = field(default_factory=list)   #: (t, parameters) after each accepted update
    replans: list = field(default_factory=list)     #: dicts: t, reason, latency_s, solved, duration_s, prefix_steps
    rejected: dict = field(default_factory=dict)    #: telemetry rejections by reason
    first_plan_duration_s: float = math.nan
    truth: dict = field(default_factory=dict)
    telemetry: list = field(default_factory=list)   #: the Telemetry of every executed step
    improvements: list = field(default_factory=list)   #: dicts: t, step, before_s, after_s, kept, attempts
    true_bound_s: float = math.nan     #: the certified lower bound in the true soil (module docstring)
    first_plan: list = field(default_factory=list)     #: dicts: the first plan's parts (for, budget_s, attempts, capped, ...)

    @property
    def max_true_rho(self) -> float:
        """Largest true risk of an executed moving step (inf where it left the true domain)."""
        moving = np.abs(self.controls).sum(axis=1) > 0.0 if self.controls.size else np.zeros(0, bool)
        vals = np.maximum(self.true_rho_s, self.true_rho_beta)[moving]
        return float(vals.max(initial=0.0))

    @property
    def safe(self) -> bool:
        """Every executed step's true risk below 1."""
        return self.max_true_rho < 1.0

    @property
    def bound_ratio(self) -> float:
        """Arrival time over the true-soil bound (NaN when the rover did not arrive; >= 1 for a
        safe drive)."""
        if not self.arrived or not (self.true_bound_s > 0.0 and math.isfinite(self.true_bound_s)):
            return math.nan
        return self.time_s / self.true_bound_s

    def as_dict(self) -> dict[str, Any]:
        return {"format": DRIVE_FILE_FORMAT, "version": 1, "adapt": self.adapt, "arrived": self.arrived,
                "stopped": self.stopped or None, "time_s": self.time_s, "safe": self.safe,
                "max_true_rho": self.max_true_rho, "first_plan_duration_s": self.first_plan_duration_s,
                "true_bound_s": self.true_bound_s, "time_over_true_bound": self.bound_ratio,
                "n_replans": len(self.replans), "n_improvements": sum(1 for x in self.improvements if x["kept"]),
                "rejected_telemetry": dict(self.rejected), "truth": self.truth,
                "states": self.states.tolist(), "controls": self.controls.tolist(),
                "durations": self.durations.tolist(), "true_rho_s": self.true_rho_s.tolist(),
                "true_rho_beta": self.true_rho_beta.tolist(),
                "estimates": [{"t": t, **p} for t, p in self.estimates], "replans": list(self.replans),
                "improvements": list(self.improvements), "first_plan": list(self.first_plan),
                "telemetry": {name: [getattr(tel, name) for tel in self.telemetry]
                              for name in ("t", "slope", "heading", "omega", "mass", "slip_ratio", "slip_angle", "fault")}}

    def to_json(self, path: "str | os.PathLike[str]") -> None:
        """Write :meth:`as_dict` (atomically)."""
        from ompl_slip.outputs import atomic_write
        from ompl_slip.planning.plan_result import json_text

        with atomic_write(path, what="the drive") as fh:
            fh.write(json_text(self.as_dict(), indent=1) + "\n")


def worst_soil(model: SlipModel, risk: RiskModel, unc):
    """(model, input errors) the checker judges the estimate by: the soil is one fixed unknown, so
    the estimate's relative standard errors of a1, b1 (``unc.slip_scale``, ``angle_scale``) are a
    worst case, the amplitudes at 1 + k(alpha) sigma (:func:`~ompl_slip.safety.uncertainty.box_width`),
    not a draw per instant that a CVaR would average over; the declared input errors stay errors.

    A larger amplitude is the worse one wherever a risk can reach 1: |s| = |A x + a5| grows with
    |A| once |A x| > |a5|, and below that the risk is at most 2 |a5| / threshold (0.06 for Table 2)."""
    if unc is None or (unc.slip_scale == 0.0 and unc.angle_scale == 0.0):
        return model, unc
    k = box_width(risk.alpha)
    cautious = replace(model, a=(model.a[0] * (1.0 + k * unc.slip_scale),) + tuple(model.a[1:]),
                       b=(model.b[0] * (1.0 + k * unc.angle_scale),) + tuple(model.b[1:]))
    return cautious, replace(unc, slip_scale=0.0, angle_scale=0.0)


class _Recheck:
    """The step check of the rest of a plan under one model (the planner's table and kernel)."""

    def __init__(self, terrain, rover: Rover, model: SlipModel, risk: RiskModel, unc, step: float) -> None:
        model, unc = worst_soil(model, risk, unc)
        t = terrain_risk_table(terrain, rover, model, risk, unc)
        length = rover.max_speed * step * (1.0 + risk.s_th_low) / math.cos(min(risk.beta_th, 1.5))
        self.m = kernels.model_for(t, bounds=terrain.bounds, wheel_radius=rover.wheel_radius, track=rover.track,
                                   step_size=step, max_length=length, slip_mode=True,
                                   nominal_speed=rover.max_speed, both=False, straight=TOL.straight_arc,
                                   zero=TOL.zero)
        self.cells = memoryview(t.cells).cast("B").cast("d")

    def first_unsafe(self, pose, controls: np.ndarray, durations: np.ndarray, start: int,
                     stop: int) -> tuple[int | None, list]:
        """Drive ``controls[start:stop]`` (for ``durations[start:stop]``, s) from the rover's actual
        ``pose`` with the checker's own slip-aware propagation under this model: (index of the
        first step whose bound is not below 1 or None, the predicted poses at the start of each
        checked step and after the last)."""
        x, y, yaw = (float(v) for v in pose)
        poses = [(x, y, yaw)]
        for j in range(start, stop):
            x, y, yaw, rec = kernels.step(self.m, self.cells, x, y, yaw, float(controls[j, 0]),
                                          float(controls[j, 1]), float(durations[j]))
            if not (rec.bound_s < 1.0 and rec.bound_beta < 1.0):
                return j, poses
            poses.append((x, y, yaw))
        return None, poses


@contextlib.contextmanager
def _generator_already_seeded():
    """Silence plan()'s warning that OMPL's generator cannot be seeded again: the drive seeded it
    with its first plan on purpose, and every re-plan draws from it in turn."""
    log = logging.getLogger("ompl_slip.ompl.planning.solve")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


def _quantised(model: SlipModel, risk: RiskModel, unc) -> tuple:
    """The estimate rounded to 0.5 % in the amplitudes, 1e-4 in the offsets and 5 % in the box
    and sigmas: a re-check is redone only when this changes."""
    def rel(v: float, step: float) -> int:
        return 0 if v == 0.0 else int(round(math.copysign(math.log(abs(v)) / math.log1p(step), v)))

    scales = (unc.slip_scale, unc.angle_scale) if unc is not None else (0.0, 0.0)
    return (rel(model.a[0], 0.005), rel(model.b[0], 0.005), round(model.a[4], 4), round(model.b[4], 4),
            rel(risk.sigma_s, 0.05), rel(risk.sigma_beta, 0.05), *(rel(v, 0.05) for v in scales),
            unc.key()[:4] if unc is not None else None)


def _much_less_certain(planned, now) -> bool:
    """The amplitudes' box the plan was made with is more than twice as wide as the current one."""
    if planned is None or now is None:
        return False
    return (planned.slip_scale > 2.0 * now.slip_scale + 1e-3) or (planned.angle_scale > 2.0 * now.angle_scale + 1e-3)


def _steps(result, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A plan's controls split into propagation steps: (n, 2) wheel speeds, their (n,) durations
    (s, at most ``step``: a planner's whole steps, an optimised path's shorter last ones) and the
    (n + 1, 3) predicted poses (the plan's own slip-aware re-simulation)."""
    controls, durations = np.asarray(result.controls, float), np.asarray(result.durations, float)
    counts = np.maximum(1, np.ceil(durations / step - 1e-9).astype(int))
    per_step = np.repeat(controls, counts, axis=0)
    per_duration = np.repeat(durations / counts, counts)
    p = result.problem
    _, ends = simulate(result.states[0], per_step, per_duration, p.rover, dt=step, motion=p.propagator,
                       terrain=p.terrain, slip_model=p.slip_model, step_size=step)
    return per_step, per_duration, np.vstack([np.asarray(result.states[0], float)[None, :], ends])


def plan_anytime(problem, budget: float, *, planner: str = "RRT", seed: int = 0,
                 settings: AnytimeSettings = AnytimeSettings(), incumbent=None,
                 seeds_ompl: bool = False, repair: bool = False) -> tuple[Any, dict[str, Any]]:
    """One plan of the drive, anytime within ``budget`` seconds (module docstring).

    From ``incumbent`` (a solved :class:`~ompl_slip.PlanResult` of this problem: the rest of the
    current plan, re-checked safe) or, without one, from ``planner``'s first solution; then the
    path optimiser for ``round(attempts_per_second x budget)`` shortcut attempts (at most
    ``wall_factor x budget`` wall-clock seconds), its outcome verified on the source
    (:func:`ompl_slip.ompl.planning.optimizing.optimize_result`: an optimised path that fails
    is never returned). The one place the drive plans: point it at another anytime planner and
    every plan and re-plan follows.

    Parameters
    ----------
    problem : Problem
        With ``propagator="slip"`` (the drive's).
    budget : float, s
        The plan's time: the planner's limit and the optimiser's count.
    planner : str
    seed : int
        Seeds this plan's goal samples and the optimiser's choices.
    settings : AnytimeSettings
    incumbent : PlanResult, optional
    seeds_ompl : bool
        This plan seeds OMPL's generator (the drive's first); the others draw from it in turn.
    repair : bool
        The incumbent was planned under a milder model and need not be safe under ``problem``:
        its unsafe steps are slowed to the largest safe speed (``optimize_result(repair=True)``);
        ``solved`` is False when that fails.

    Returns
    -------
    result : PlanResult
        ``solved`` False when the planner found no exact verified path within the budget.
    record : dict
        ``from`` ("planner" or "incumbent"), ``first_duration_s`` (the first solution's, or the
        incumbent's), ``attempts``, ``accepted``, ``capped`` (the wall-clock cap ended it).
    """
    from ompl_slip import plan

    from ompl_slip.planning.anytime import AnytimeOptions
    from ompl_slip.planning.optimize import OptimizeSettings

    record: dict[str, Any] = {"from": "planner" if incumbent is None else "incumbent", "first_duration_s": None,
                              "attempts": 0, "accepted": 0, "capped": False}
    n = max(1, int(round(settings.attempts_per_second * budget)))
    if incumbent is None:
        # plan()'s own improvement of a slip-aware path (lattice seeds, then shortcuts) at the
        # drive's count of attempts: counted in work, as the optimiser below
        options = AnytimeOptions(first_solution=settings.first_solution,
                                 optimizer=OptimizeSettings(iterations=n, aims=settings.aims))
        if seeds_ompl:
            res = plan(problem, planner=planner, time_limit=budget, seed=seed, anytime=options)
        else:
            with _generator_already_seeded():
                res = plan(problem, planner=planner, time_limit=budget, isolate=False, seed=seed, anytime=options)
        if not res.solved:
            return res, record
    else:
        res = incumbent
    record["first_duration_s"] = float(res.duration)
    if settings.first_solution:
        return res, record
    from ompl_slip.ompl.planning.optimizing import optimize_result

    out, stats = optimize_result(res, settings.wall_factor * budget, seed=seed,
                                 settings=OptimizeSettings(iterations=n, aims=settings.aims), repair=repair)
    if repair and out is res:
        out = replace(res, solved=False, status="Approximate solution",
                      message="the path planned under the milder model could not be made safe")
    if stats is not None:
        record.update(attempts=stats.attempts, accepted=stats.accepted,
                      capped=bool(stats.attempts < n and stats.time_s >= settings.wall_factor * budget))
    return out, record


@dataclass
class _State:
    """What the loop's steps share: where the rover is, the plan it follows, what it executed."""

    pose: np.ndarray                  #: (3,) the rover's actual pose
    controls: np.ndarray              #: (n, 2) the current plan's steps, rad/s
    durations: np.ndarray             #: (n,) s
    predicted: np.ndarray             #: (n + 1, 3) where the plan says the rover is at each step
    plan_box: Any                     #: the box the current plan was made with
    out: DriveResult
    t: float = 0.0                    #: s since the start (driving and standing)
    i: int = 0                        #: the next step of the plan
    n_plans: int = 0
    checker: _Recheck | None = None   #: the re-check under the model of ``checker_key``
    checker_key: tuple | None = None
    improved_at: int = 0              #: steps driven when the plan was last improved (or made)
    improve_key: tuple | None = None  #: the model then
    improve_gained: bool = True       #: the last improvement made the plan faster
    pending: tuple | None = None      #: an improved plan to follow from step ``pending[0]`` on
    planned_ahead_at: int = -(2 ** 62)   #: steps driven when a plan was last made ahead
    made_worst: tuple = ()            #: the worst-case (a1, b1) the current plan or the last improvement was made under
    executed: list = field(default_factory=list)
    done_controls: list = field(default_factory=list)
    done_durations: list = field(default_factory=list)
    rho_s: list = field(default_factory=list)
    rho_b: list = field(default_factory=list)

    def follow(self, controls: np.ndarray, durations: np.ndarray, predicted: np.ndarray, box) -> None:
        """Follow a new plan from its first step."""
        self.controls, self.durations, self.predicted, self.plan_box = controls, durations, predicted, box
        self.i = 0
        self.pending = None


class _Drive:
    """One drive (:func:`drive`): its settings, and the loop's steps over a shared :class:`_State`."""

    def __init__(self, terrain, start, goal, truth: TruthWorld, *, model, rover, risk, adapt, prior, planner,
                 plan_time, replan_budget, replan_attempts, seed, goal_tolerance, deviation, max_time,
                 uncertainty, step_size, recheck_every, lookahead, anytime, confidence=None) -> None:
        from ompl_slip.planning.problem import DEFAULT_STEP_SIZE, PlanningOptions

        self.terrain, self.goal, self.truth = terrain, goal, truth
        self.model = model if model is not None else SlipModel()
        self.rover = rover if rover is not None else truth.rover
        self.risk = risk if risk is not None else RiskModel()
        self.planner, self.uncertainty = planner, uncertainty
        self.goal_tolerance = check_positive("goal_tolerance", goal_tolerance, "m")
        self.plan_time = check_time_limit("plan_time", plan_time)
        self.replan_budget = check_time_limit("replan_budget", replan_budget)
        self.attempts = check_int_at_least("replan_attempts", replan_attempts, 1)
        self.every = check_int_at_least("recheck_every", recheck_every, 1)
        self.lookahead = check_int_at_least("lookahead", lookahead, 1)
        self.seed = check_seed("seed", seed)
        self.deviation = check_positive("deviation", deviation, "m")
        self.h = DEFAULT_STEP_SIZE if step_size is None else check_positive("step_size", step_size, "s")
        if not isinstance(anytime, AnytimeSettings):
            raise ParameterError(f"anytime must be an AnytimeSettings, got {type(anytime).__name__}")
        self.anytime = anytime
        self.max_time = max_time
        if truth.terrain is not terrain:
            raise ParameterError("truth: the truth world must drive on the terrain the rover plans on")
        if confidence is not None and not isinstance(confidence, ConfidenceSequence):
            raise ParameterError(f"confidence must be a ConfidenceSequence or None, got {type(confidence).__name__}")
        self.est = (OnlineSlipEstimator(self.model, self.risk, prior, measurement_noise=truth.measurement_noise,
                                        sequence=confidence) if adapt else None)
        self.options = PlanningOptions(step_size=self.h)
        self.stand_risks = truth.risk.risks(truth.model.a[4], truth.model.b[4])   # standing still: s = a5, beta = b5
        self.start = np.array([float(v) for v in start])
        self.lead = max(0, math.ceil(self.replan_budget / self.h))   # steps driven while a re-plan runs
        margin = 0.0 if anytime.first_solution else min(anytime.goal_margin, 0.5 * goal_tolerance)
        self.plan_tolerance = goal_tolerance - margin                  # the disc plans aim at
        self.s: _State | None = None
        self.seeded = False
        self.first_records: list = []

    # ------------------------------------------------------------------ the model
    def estimate(self) -> dict[str, float]:
        """The estimate as recorded: means, standard deviations, and with the confidence
        sequence its bounds on |a1|, |b1| (``bound_a1``, ``bound_b1``)."""
        p = self.est.parameters
        if self.est.sequence is not None:
            p["bound_a1"], p["bound_b1"] = self.est.amplitude_bounds()
        return p

    def current(self, planning: bool = False, likely: bool = False):
        """The model, risk and box to re-check with now (``planning``: to plan with, the
        thresholds ``plan_margin`` tighter; ``likely``: the estimate's mean, its amplitudes'
        uncertainty left out). With the confidence sequence the model's a1, b1 are its bounds
        and the box holds only the declared input errors; else the posterior's box."""
        if self.est is None:
            return self.model, self.risk, self.uncertainty
        model, box = self.est.model, self.est.uncertainty()
        if likely or self.est.sequence is not None:     # no posterior box (the declared one's scales stay)
            d = self.uncertainty
            box = InputUncertainty(slip_scale=d.slip_scale if d is not None else 0.0,
                                   angle_scale=d.angle_scale if d is not None else 0.0)
            if not likely:
                model = self.est.bounded_model()
        if self.uncertainty is not None:
            u = self.uncertainty
            box = InputUncertainty(slope=u.slope, heading=u.heading, mass=u.mass, speed=u.speed,
                                   slip_scale=box.slip_scale, angle_scale=box.angle_scale)
        risk = self.est.risk()
        margin = self.anytime.plan_margin if planning and not self.anytime.first_solution else 0.0
        if margin > 0.0:
            f = 1.0 - margin
            risk = replace(risk, s_th_up=risk.s_th_up * f, s_th_low=risk.s_th_low * f, beta_th=risk.beta_th * f)
        return model, risk, box

    def problem(self, pose, likely: bool = False):
        """The planning problem from ``pose`` under the worst-case soil of the estimate
        (``likely``: its mean, the amplitudes' uncertainty left out; declared input errors stay)."""
        from ompl_slip import Problem

        m, r, u = self.current(planning=True, likely=likely)
        m, u = worst_soil(m, r, u)
        return Problem(self.terrain, tuple(float(v) for v in pose), self.goal, self.plan_tolerance, rover=self.rover,
                       slip_model=m, risk=r, propagator="slip", options=self.options, uncertainty=u)

    # ------------------------------------------------------------------ step: plan
    def plan(self, pose, budget: float, incumbent=None, problem=None, repair: bool = False, settings=None):
        """A plan from ``pose`` (or the ``incumbent``, already a PlanResult from there) within
        ``budget`` s: (result, record with the wall-clock latency). ``problem``: instead of the
        current one from ``pose``; ``repair``: :func:`plan_anytime`'s; ``settings``: instead of
        the drive's."""
        n = self.s.n_plans if self.s is not None else 0
        wall = time.perf_counter()
        if problem is None:
            problem = incumbent.problem if incumbent is not None else self.problem(pose)
        seeds, self.seeded = not self.seeded, True      # the drive's first plan seeds OMPL's generator
        res, record = plan_anytime(problem, budget, planner=self.planner, seed=(self.seed + n) % (2 ** 32 - 1),
                                   settings=settings or self.anytime, incumbent=incumbent, seeds_ompl=seeds,
                                   repair=repair)
        if self.s is not None:
            self.s.n_plans += 1
            self.s.made_worst = self.worst()
        record["latency_s"] = time.perf_counter() - wall
        return res, record

    def likely_first_plan(self):
        """The adaptive first plan for the likely soil, made safe under the box
        (:class:`AnytimeSettings` ``anticipate``); None when either part fails."""
        from ompl_slip.planning.plan_result import PlanResult

        a = self.anytime
        share = a.anticipate
        # the planner's first solution may take the whole budget (RRT returns at its first, in
        # 0.05-0.5 s on slope15, and a loaded machine must not make the drive fail for want of
        # it); the optimiser's share is counted in attempts, its wall-clock cap as for the share
        counted = replace(a, attempts_per_second=a.attempts_per_second * share, wall_factor=a.wall_factor * share)
        likely, info = self.plan(self.start, self.plan_time, problem=self.problem(self.start, likely=True),
                                 settings=counted)
        self.first_records.append(dict(info, budget_s=share * self.plan_time, solved=likely.solved,
                                       duration_s=likely.duration if likely.solved else None, **{"for": "the likely soil"}))
        if not likely.solved:
            return None
        problem = self.problem(self.start)
        incumbent = PlanResult(problem=problem, status="Exact solution", solved=True, planner=self.planner,
                               planner_ran="the plan for the likely soil", implementation="python", solve_time=0.0,
                               states=likely.states, controls=likely.controls, durations=likely.durations,
                               seed=self.seed)
        safe, info = self.plan(self.start, (1.0 - share) * self.plan_time, incumbent=incumbent, repair=True)
        self.first_records.append(dict(info, budget_s=(1.0 - share) * self.plan_time, solved=safe.solved,
                                       duration_s=safe.duration if safe.solved else None,
                                       **{"for": "the box, from the likely soil's path"}))
        return safe if safe.solved else None

    def first_plan(self, first=None) -> None:
        """The plan before the rover moves (``first``: one made already); the drive's state
        starts from it."""
        a = self.anytime
        try:
            if first is None and self.est is not None and a.anticipate > 0.0 and not a.first_solution:
                first = self.likely_first_plan()
            if first is None:
                first, info = self.plan(self.start, self.plan_time)
                self.first_records.append(dict(info, budget_s=self.plan_time, solved=first.solved,
                                               duration_s=first.duration if first.solved else None, **{"for": "the box"}))
        except PlanningError as exc:
            raise PlanningError(f"drive: no first plan: {exc}") from None
        if not first.solved:
            raise PlanningError(f"drive: no safe first plan within {self.plan_time:g} s "
                                f"({first.status}: {first.message})")
        if self.max_time is None:
            self.max_time = 4.0 * first.duration + 300.0
        controls, durations, predicted = _steps(first, self.h)
        out = DriveResult(adapt=self.est is not None, states=np.empty((0, 3)), controls=np.empty((0, 2)),
                          durations=np.empty(0), true_rho_s=np.empty(0), true_rho_beta=np.empty(0), arrived=False,
                          time_s=0.0, first_plan_duration_s=first.duration, truth=self.truth.as_dict(),
                          first_plan=self.first_records)
        self.s = _State(pose=self.start.copy(), controls=controls, durations=durations, predicted=predicted,
                        plan_box=self.current()[2], out=out, n_plans=1, executed=[self.start.copy()],
                        improve_key=self.key(), made_worst=self.worst())
        if self.est is not None:
            out.estimates.append((0.0, self.estimate()))

    # ------------------------------------------------------------------ steps: drive, measure, update
    def drive_step(self) -> None:
        """Drive the plan's next step through the truth world, measure, update the estimate."""
        s = self.s
        control, duration = s.controls[s.i], float(s.durations[s.i])
        s.i += 1
        new, tel = self.truth.step(s.pose, control, duration, s.t)
        self.measure(tel, control, duration, new)
        self.update(tel)

    def measure(self, tel, control, duration: float, new) -> None:
        """Record the step: its telemetry, control, true risk, and the pose it reached."""
        s = self.s
        s.out.telemetry.append(tel)
        s.done_controls.append([float(control[0]), float(control[1])])
        s.done_durations.append(duration)
        s.rho_s.append(tel.true_rho_s)
        s.rho_b.append(tel.true_rho_beta)
        s.pose = np.array(new)
        s.executed.append(s.pose.copy())
        s.t += duration

    def update(self, tel) -> None:
        """The estimator takes the step's telemetry (adapt); accepted estimates are recorded."""
        if self.est is not None and self.est.update(tel)[0]:
            self.s.out.estimates.append((self.s.t, self.estimate()))

    def stand(self, seconds: float) -> None:
        """Stand still (a (0, 0) control) while a planner works."""
        s = self.s
        if seconds > 0.0:
            s.done_controls.append([0.0, 0.0])
            s.done_durations.append(seconds)
            s.rho_s.append(float(self.stand_risks[0]))
            s.rho_b.append(float(self.stand_risks[1]))
            s.executed.append(s.pose.copy())
            s.t += seconds

    # ------------------------------------------------------------------ step: re-check
    def key(self) -> tuple:
        return _quantised(*self.current())

    def worst(self) -> tuple[float, float]:
        """The worst-case a1, b1 plans are made under now (:func:`worst_soil`)."""
        m, r, u = self.current(planning=True)
        m = worst_soil(m, r, u)[0]
        return float(m.a[0]), float(m.b[0])

    def recheck(self) -> tuple[int | None, list, bool]:
        """From where the rover is: the next ``lookahead`` steps every step, all of the rest when
        the (rounded) model has moved (looked at every ``recheck_every`` steps). (first unsafe
        step or None, the predicted poses, whether all of the rest was checked)."""
        s = self.s
        m, r, u = self.current()
        key = _quantised(m, r, u) if (s.checker is None or s.i % self.every == 0) else s.checker_key
        full = key != s.checker_key
        if full:
            s.checker, s.checker_key = _Recheck(self.terrain, self.rover, m, r, u, self.h), key
        n = s.controls.shape[0]
        stop = n if full else min(n, s.i + self.lookahead)
        j, ahead = s.checker.first_unsafe(s.pose, s.controls, s.durations, s.i, stop)
        return j, ahead, full

    def rest_from_here(self):
        """The rest of the plan re-checked from the rover's pose under the current model: its
        predicted poses when every step is safe and it ends in the goal disc, else None."""
        s = self.s
        m, r, u = self.current()
        key = _quantised(m, r, u)
        if key != s.checker_key:
            s.checker, s.checker_key = _Recheck(self.terrain, self.rover, m, r, u, self.h), key
        j, poses = s.checker.first_unsafe(s.pose, s.controls, s.durations, s.i, s.controls.shape[0])
        end = poses[-1]
        misses = math.hypot(end[0] - self.goal[0], end[1] - self.goal[1]) > self.goal_tolerance * (1.0 - 1e-9)
        if j is not None or misses:
            return None
        return np.array(poses)

    # ------------------------------------------------------------------ step: re-plan
    def replan(self, reason: str, prefix: int, faster: float | None = None, ahead=None) -> bool:
        """Plan from where ``prefix`` more steps of the current plan end (driving them meanwhile;
        ``ahead``: the re-check's predicted poses); with ``faster`` (s, the rest of the current
        plan from there) keep the new plan only if it is at least 5 % faster. When the planner
        finds no path, the rest of the current plan made safe from there (its unsafe steps slowed,
        :func:`plan_anytime` ``repair``, with the same budget again) is the new plan. False: no
        safe path after ``replan_attempts`` tries."""
        s = self.s
        start_pose = ahead[prefix] if prefix else s.pose   # where the model says the prefix ends
        budget = self.replan_budget
        for attempt in range(self.attempts):
            source, used = "planner", budget
            try:
                res, info = self.plan(start_pose, budget)
                if not res.solved and not self.anytime.first_solution and s.i + prefix < s.controls.shape[0]:
                    repaired, more = self.plan(start_pose, budget, incumbent=self.rest_result(start_pose, s.i + prefix),
                                               repair=True)
                    used = 2.0 * budget
                    if repaired.solved:
                        res, info = repaired, dict(more, latency_s=info["latency_s"] + more["latency_s"])
                        source = "the current plan, made safe"
            except PlanningError as exc:         # e.g. the predicted start is off the ground
                res, info = None, {"latency_s": 0.0}
                reason = f"{reason}; {exc}"
            record = {"t": s.t, "step": len(s.done_controls), "reason": reason, "latency_s": info["latency_s"],
                      "budget_s": used, "solve_time_s": float(res.solve_time) if res is not None else None,
                      "attempt": attempt + 1, "prefix_steps": prefix, "solved": bool(res is not None and res.solved),
                      "duration_s": float(res.duration) if res is not None and res.solved else None,
                      "first_duration_s": info.get("first_duration_s"), "capped": info.get("capped", False),
                      "from": source}
            s.out.replans.append(record)
            driven = 0.0
            for _ in range(prefix):              # the prefix is driven while the planner works
                driven += float(s.durations[s.i])
                self.drive_step()
            # standing still for the rest of the planner's budget (the budget, not the measured
            # latency: deterministic, and never less than the planner may take)
            self.stand(max(0.0, used - driven))
            prefix = 0
            if res is not None and res.solved and faster is not None and res.duration >= 0.95 * faster:
                record["kept"] = "the current plan (the new one is not faster)"
                return True
            if res is not None and res.solved:
                s.follow(*_steps(res, self.h), self.current()[2])
                s.improved_at, s.improve_key, s.improve_gained = len(s.done_controls), self.key(), True
                return True
            start_pose = s.pose                  # retry from standstill where the rover is
            budget *= 2.0
        return False

    def rest_result(self, pose, k: int):
        """The current plan from its step ``k`` on, from ``pose``, as a solved PlanResult of the
        current problem from there (an incumbent for :func:`plan_anytime`)."""
        from ompl_slip.planning.plan_result import PlanResult

        s = self.s
        return PlanResult(problem=self.problem(pose), status="Exact solution", solved=True, planner=self.planner,
                          planner_ran="the drive's current plan", implementation="python", solve_time=0.0,
                          states=np.vstack([np.asarray(pose, float)[None, :], s.predicted[k + 1:]]),
                          controls=s.controls[k:], durations=s.durations[k:],
                          seed=(self.seed + s.n_plans) % (2 ** 32 - 1))

    # ------------------------------------------------------------------ step: improve while driving
    def improve(self, poses=None, reason: str = "improve while driving", lead: int | None = None) -> None:
        """Optimise the rest of the plan from where the rover will be ``lead`` steps ahead
        (default ``improve_every``), with their time as the budget (it drives them meanwhile,
        re-checked as usual); when at least ``min_gain`` faster, the result is followed from there
        (:meth:`switch`) unless a re-plan comes first. ``poses``: the rest re-checked from the
        rover's pose (else done here)."""
        s, a = self.s, self.anytime
        s.improved_at, s.improve_key, s.made_worst = len(s.done_controls), self.key(), self.worst()
        if poses is None:
            poses = self.rest_from_here()
        n_rest = s.controls.shape[0] - s.i
        lead = min(a.improve_every if lead is None else lead, max(0, n_rest - 2))
        if poses is None or n_rest - lead < 2:
            s.improve_gained = False
            return
        k = s.i + lead
        budget = float(s.durations[s.i:k].sum()) if lead else self.h * a.improve_every
        before = float(s.durations[k:].sum())
        record = {"t": s.t, "step": len(s.done_controls), "reason": reason, "lead_steps": lead, "budget_s": budget,
                  "before_s": before, "after_s": before, "kept": False}
        try:
            from ompl_slip.planning.plan_result import PlanResult

            problem = self.problem(poses[lead])
            incumbent = PlanResult(problem=problem, status="Exact solution", solved=True, planner=self.planner,
                                   planner_ran="the drive's current plan", implementation="python", solve_time=0.0,
                                   states=poses[lead:], controls=s.controls[k:], durations=s.durations[k:],
                                   seed=(self.seed + s.n_plans) % (2 ** 32 - 1))
            res, info = self.plan(poses[lead], budget, incumbent=incumbent)
        except PlanningError as exc:                 # the pose ahead is not a valid start: keep the plan
            record["error"] = str(exc)
            res, info = None, {"latency_s": 0.0}
        record.update(latency_s=info["latency_s"], attempts=info.get("attempts", 0), capped=info.get("capped", False))
        gained = res is not None and res.solved and res.duration <= before - a.min_gain
        s.out.improvements.append(record)
        s.improve_gained = bool(gained)
        if gained:                                   # followed from step k on, if nothing intervenes
            record["after_s"] = float(res.duration)
            s.pending = (k, *_steps(res, self.h), self.current(planning=True)[2], record)

    def plan_ahead(self, reason: str, ahead) -> None:
        """A new plan from where the rover will be ``improve_every`` steps ahead (``ahead``: the
        re-check's predicted poses), with their time as the budget, followed from there
        (:meth:`switch`) unless something intervenes; the rover drives on meanwhile, its steps
        re-checked as usual. Half the budget makes the rest of the current plan safe from there
        (its unsafe steps slowed, then the optimiser: :func:`plan_anytime` ``repair``), half plans
        from scratch; the faster is kept (``from``). A step far ahead is mostly unsafe because the
        rest of the plan, predicted from a pose a few centimetres off, meets a slope's edge
        elsewhere: the optimised plan's shape is kept rather than replaced by a fresh 4 s plan.
        Recorded with the re-plans (``ahead_steps``)."""
        s = self.s
        lead = self.anytime.improve_every
        s.planned_ahead_at = len(s.done_controls)
        k = s.i + lead
        budget = float(s.durations[s.i:k].sum())
        parts = []
        for repair in (True, False):
            try:
                incumbent = self.rest_result(ahead[lead], k) if repair else None
                res, info = self.plan(ahead[lead], 0.5 * budget, incumbent=incumbent, repair=repair)
            except PlanningError as exc:         # e.g. the predicted start is off the ground
                res, info = None, {"latency_s": 0.0}
                reason = f"{reason}; {exc}"
            parts.append((res, info, "the current plan, made safe" if repair else "planner"))
        solved = [p for p in parts if p[0] is not None and p[0].solved]
        res, info, source = min(solved, key=lambda p: p[0].duration) if solved else parts[-1]
        info = dict(info, latency_s=sum(p[1]["latency_s"] for p in parts))
        record = {"t": s.t, "step": len(s.done_controls), "reason": reason, "latency_s": info["latency_s"],
                  "budget_s": budget, "solve_time_s": float(res.solve_time) if res is not None else None,
                  "attempt": 1, "prefix_steps": 0, "ahead_steps": lead, "solved": bool(res is not None and res.solved),
                  "duration_s": float(res.duration) if res is not None and res.solved else None,
                  "first_duration_s": info.get("first_duration_s"), "capped": info.get("capped", False), "kept": False,
                  "from": source}
        s.out.replans.append(record)
        if res is not None and res.solved:
            s.pending = (k, *_steps(res, self.h), self.current(planning=True)[2], record)

    def switch(self) -> None:
        """Follow the improved plan once the rover has driven the steps it was made ahead of
        (the steps were re-checked and driven as usual meanwhile)."""
        s = self.s
        k, controls, durations, predicted, box, record = s.pending
        record["kept"] = True
        s.follow(controls, durations, predicted, box)

    def narrowed(self) -> bool:
        """The worst-case soil is at least ``narrowed`` milder (in a1 or b1) than the current
        plan or the last improvement was made under: improve at once (:class:`AnytimeSettings`)."""
        s, a = self.s, self.anytime
        if a.first_solution or a.narrowed <= 0.0 or self.est is None or s.pending is not None or not s.made_worst:
            return False
        return any(abs(then) >= (1.0 + a.narrowed) * abs(now) for then, now in zip(s.made_worst, self.worst()))

    def much_milder(self) -> bool:
        """The worst-case a1 or b1 the current plan was made under exceeded the estimate's mean by
        more than twice what the worst case does now (the confidence sequence's counterpart of
        :func:`_much_less_certain`)."""
        s = self.s
        if not s.made_worst:
            return False
        m = self.current(likely=True)[0]
        k = box_width(self.risk.alpha)
        return any(abs(then) - abs(mean) > 2.0 * (abs(now) - abs(mean)) + k * 1e-3 * abs(mean)
                   for then, now, mean in zip(s.made_worst, self.worst(), (m.a[0], m.b[0])))

    def should_improve(self) -> bool:
        s, a = self.s, self.anytime
        if a.first_solution or s.pending is not None or len(s.done_controls) - s.improved_at < a.improve_every:
            return False
        return s.improve_gained or self.key() != s.improve_key

    # ------------------------------------------------------------------ the loop
    def run(self) -> DriveResult:
        """Plan, then :meth:`step` until the rover arrives or stops."""
        self.first_plan()
        while self.step():
            pass
        return self.result()

    def step(self) -> bool:
        """One turn of the loop: drive a step (measure, update), then re-check and re-plan or
        improve as needed. False when the drive is over (arrived, or stopped: ``out.stopped``)."""
        s = self.s
        if math.hypot(s.pose[0] - self.goal[0], s.pose[1] - self.goal[1]) <= self.goal_tolerance:
            s.out.arrived = True
            return False
        if s.t >= self.max_time:
            s.out.stopped = f"time limit {self.max_time:g} s"
            return False
        if s.i >= s.controls.shape[0]:
            return self.replan("plan ended outside the goal", 0) or self.stop()
        self.drive_step()
        if s.pending is not None and s.i == s.pending[0]:
            self.switch()
        if math.hypot(s.pose[0] - s.predicted[s.i, 0], s.pose[1] - s.predicted[s.i, 1]) > self.deviation:
            return self.off_the_plan()
        if s.i >= s.controls.shape[0]:
            return True
        j, ahead, full = self.recheck()
        if j is not None and not self.anytime.first_solution and j - s.i > self.anytime.improve_every + self.lead:
            if s.pending is None and len(s.done_controls) - s.planned_ahead_at >= self.anytime.improve_every:
                # far ahead: re-plan from further on, driving meanwhile
                self.plan_ahead(f"unsafe ahead (step +{j - s.i}): re-planned from {self.anytime.improve_every} "
                                "steps ahead while driving", ahead)
            return True
        if j is not None:
            return self.replan(f"unsafe ahead (step +{j - s.i})", min(j - s.i, self.lead, len(ahead) - 1),
                               ahead=ahead) or self.stop()
        if self.anytime.first_solution:
            u = self.current()[2]
            sequence = self.est is not None and self.est.sequence is not None
            if full and (self.much_milder() if sequence else _much_less_certain(s.plan_box, u)) \
                    and s.controls.shape[0] - s.i > 2 * self.lead + 40:
                # the plan was made with a wider box than the model now needs: a faster path is likely
                if not self.replan("a faster path is likely (the model is more certain)", self.lead,
                                   faster=float(s.durations[s.i + self.lead:].sum()), ahead=ahead):
                    return self.stop()
                s.plan_box = u
        elif self.narrowed():
            self.improve(reason="the estimate narrowed", lead=self.anytime.narrow_lead)
        elif self.should_improve():
            self.improve()
        return True

    def off_the_plan(self) -> bool:
        """The rover is farther than ``deviation`` from the plan's prediction: keep the rest of
        the plan if it is still safe from here and still ends in the goal (predicted anew, and
        improved at once), else re-plan."""
        s = self.s
        poses = self.rest_from_here() if not self.anytime.first_solution else None
        if poses is None:
            return self.replan("off the plan", 0) or self.stop()
        s.predicted = np.vstack([np.full((s.i, 3), np.nan), poses])
        s.pending = None
        self.improve(poses, reason="off the plan; the rest is safe from here")
        return True

    def stop(self) -> bool:
        self.s.out.stopped = "no safe path remained (re-plan failed)"
        return False

    def result(self) -> DriveResult:
        s, out = self.s, self.s.out
        out.states = np.array(s.executed)
        out.controls = np.array(s.done_controls).reshape(-1, 2)
        out.durations = np.array(s.done_durations, dtype=float)
        out.true_rho_s = np.array(s.rho_s)
        out.true_rho_beta = np.array(s.rho_b)
        out.time_s = s.t
        if self.est is not None:
            out.rejected = dict(self.est.rejected)
        out.true_bound_s = true_bound(self.terrain, self.start, self.goal, self.goal_tolerance, self.truth, self.h)
        return out


#: Standard deviations of the truth world's slip noise the true-soil bound allows (:func:`true_bound`):
#: the slip angle's at every step (a drive of N steps has one beyond them with probability at most
#: N x 3.4e-6, one-sided normal tail at 4.5: 0.34 % for 1000 steps, 250 s at 0.25 s steps), the
#: slip ratio's summed over the drive (beyond them with probability at most exp(-4.5^2 / 2) = 4.0e-5).
TRUE_BOUND_NOISE_SD = 4.5
#: Heading sectors per quarter turn of the true-soil bound's polygons (0.23 deg each: 0.1 s of CPU on
#: slope15, 1.3 % tighter than the lower bound's default 96 there).
TRUE_BOUND_SECTORS = 384


def true_bound(terrain, start, goal, goal_tolerance: float, truth: TruthWorld, step: float | None = None) -> float:
    """The certified lower bound on any drive's duration that is safe in ``truth``'s soil, s
    (:func:`ompl_slip.safety.lower_bound.lower_bound` with the true model, its risk and the slip-aware
    motion the truth world drives with, its slip the true model's own: the slip angle within
    :data:`TRUE_BOUND_NOISE_SD` standard deviations of the world's model error at every step, the
    slip ratio's noise summed over the drive's steps of at most ``step`` s (default the planner's
    step, 0.25 s; :func:`ompl_slip.safety.lower_bound.slip_noise_allowance`); docs/lower_bound.md, "The slip the
    model gives"; exact inputs: the truth knows its ground). inf when no safe path exists; NaN when
    it cannot be computed (logged)."""
    from ompl_slip.errors import OmplSlipError
    from ompl_slip.safety.lower_bound import lower_bound, slip_noise_allowance
    from ompl_slip.planning.problem import DEFAULT_STEP_SIZE
    from ompl_slip.safety.speed_limits import risk_limits

    step = DEFAULT_STEP_SIZE if step is None else check_positive("step", step, "s")
    sd_s, sd_beta = truth.model_error
    try:
        seconds = float(lower_bound(terrain, tuple(start), tuple(goal), goal_tolerance, rover=truth.rover,
                                    slip_model=truth.model, risk=truth.risk, motion="slip",
                                    slip_margin=(0.0, TRUE_BOUND_NOISE_SD * sd_beta),
                                    sectors_per_quarter=TRUE_BOUND_SECTORS).seconds)
    except OmplSlipError as exc:
        log.warning("drive: no true-soil bound: %s", exc)
        return math.nan
    s_up = risk_limits(truth.model, truth.risk).s_up
    return max(0.0, seconds - slip_noise_allowance(seconds, step, sd_s, s_up, TRUE_BOUND_NOISE_SD))


def drive(terrain, start, goal, truth: TruthWorld, *, model: SlipModel | None = None, rover: Rover | None = None,
          risk: RiskModel | None = None, adapt: bool = True, prior: Prior | None = None, planner: str = "RRT",
          plan_time: float = 30.0, replan_budget: float = 1.0, replan_attempts: int = 3, seed: int = 0,
          goal_tolerance: float = 0.5, deviation: float = 0.3, max_time: float | None = None,
          uncertainty: InputUncertainty | None = None, step_size: float | None = None,
          recheck_every: int = 4, lookahead: int = 8, anytime: AnytimeSettings | None = None,
          confidence: ConfidenceSequence | None = ConfidenceSequence(), isolate: bool | str = "auto") -> DriveResult:
    """Drive from ``start`` to the goal disc through ``truth`` (module docstring).

    Parameters
    ----------
    terrain : Terrain
        The map the rover plans on (the truth world's terrain).
    start : (x, y, yaw) : (m, m, rad), or Pose
        A :class:`~ompl_slip.pose.Pose` (a scenario's start) carries its unit.
    goal : (x, y) : (m, m)
    truth : TruthWorld
    model : SlipModel, optional
        The planner's model before the drive (default Table 2): the estimator's prior mean.
    rover, risk : optional
        Defaults: the paper's rover, Table 3.
    adapt : bool
        Learn the soil and re-check under it (False: the fixed-model baseline).
    prior : Prior, optional
        The estimator's prior standard deviations.
    planner : str
        A registry planner name (the first solution of each plan from scratch).
    plan_time, replan_budget : float, s
        Budgets of the first plan (before the rover moves: not part of the drive's time) and of
        each re-plan; each plan is anytime within its budget (:func:`plan_anytime`).
    replan_attempts : int
        Retries (doubling the budget, from standstill) before the rover stops.
    seed : int
        Seeds the first plan (and so OMPL's generator, from which every re-plan draws) and,
        with an offset per plan, the goal samples and the optimiser's choices.
    goal_tolerance, deviation : float, m
    max_time : float, s, optional
        Give up after this much (default: 4 x the first plan's duration + 300 s).
    uncertainty : InputUncertainty, optional
        Declared input errors planned with (added to the estimator's box).
    step_size : float, s, optional
        Propagation step (default: ``PlanningOptions``'s).
    recheck_every : int
        How often (steps) the model is compared with the one the rest of the plan was last
        re-checked under (rounded, :func:`_quantised`); when it moved, all of the rest is re-checked
        (default 4: once a second at 0.25 s steps).
    lookahead : int
        Steps re-checked after every step from the rover's actual pose (default 8: 2 s).
    anytime : AnytimeSettings, optional
        How the plans spend their budgets and how often the plan is improved while driving.
    confidence : ConfidenceSequence or None
        The adaptive drive judges the amplitudes by this time-uniform bound (default; true at
        every step of the drive at once with probability 1 - delta); None: by the posterior's
        box, 1 + k(alpha) sigma at each instant (the drive before issue 29.3).
    isolate : bool or "auto"
        Run the whole drive in a fresh process. The first plan seeds OMPL's generator with
        ``seed`` and every re-plan draws from it in turn, in this process (no process start per
        re-plan), so the drive is reproducible only in a process whose generator is still fresh:
        "auto" isolates when it is not.
    """
    from ompl_slip.ompl.planning import seeding

    if isolate not in (True, False, "auto"):
        raise ParameterError(f"isolate must be True, False or 'auto', got {isolate!r}")
    start = as_radians(start)
    kwargs = dict(model=model, rover=rover, risk=risk, adapt=adapt, prior=prior, planner=planner,
                  plan_time=plan_time, replan_budget=replan_budget, replan_attempts=replan_attempts, seed=seed,
                  goal_tolerance=goal_tolerance, deviation=deviation, max_time=max_time, uncertainty=uncertainty,
                  step_size=step_size, recheck_every=recheck_every, lookahead=lookahead,
                  anytime=anytime if anytime is not None else AnytimeSettings(), confidence=confidence)
    if isolate == "auto":
        isolate = not seeding.fresh()
    if isolate:
        from ompl_slip.ompl.planning.isolation import call_in_fresh_process

        return call_in_fresh_process("ompl_slip.adaptation.drive", "_drive_here", terrain, start, goal, truth, **kwargs)
    return _drive_here(terrain, start, goal, truth, **kwargs)


def _drive_here(terrain, start, goal, truth: TruthWorld, **kwargs: Any) -> DriveResult:
    """The drive in this process (:func:`drive`, whose keywords these are)."""
    return _Drive(terrain, start, goal, truth, **kwargs).run()
