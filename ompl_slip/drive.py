"""The loop a rover runs: drive, measure slip, update the model, re-check, re-plan.

:func:`drive` plans with the current model (:func:`ompl_slip.plan`, slip-aware propagation, so
the plan predicts where the rover really goes), then drives the plan's wheel speeds one
propagation step at a time through a :class:`~ompl_slip.truth_world.TruthWorld`. After each step
the telemetry updates an :class:`~ompl_slip.online_estimator.OnlineSlipEstimator` (``adapt``); the
rest of the plan is re-checked under the updated model with the step check (O(1) per step: the
same risk table and kernel as the planner's, :mod:`ompl_slip.step_check`), its amplitudes' and
offsets' standard errors in the box and in Eq. 13's sigma. A re-plan starts when

- a remaining step is no longer safe under the updated model ("unsafe ahead"): the safe prefix is
  driven while the planner works (up to ``replan_budget`` s of it), and the new plan starts where
  the current model predicts the prefix ends;
- the rover is farther than ``deviation`` from where the plan predicted ("off the plan");
- the plan ended outside the goal ("plan ended");
- the model has become much more certain than the plan assumed (the amplitudes' box less than half
  as wide): a faster path is likely; the new plan is kept only if it is at least 5 % faster.

A re-plan that finds no safe path within its budget is retried from standstill (standing still is
safe: the paper's a5, b5 risks) with doubled budgets, ``replan_attempts`` times; then the rover
stops and the result says so. Without ``adapt`` the model stays the prior (the fixed-model
baseline) and only the last two triggers apply.

The result records what was executed (states, wheel-speed controls in rad/s and durations, as a
plan's JSON does), the true risk of every executed step (the true soil's Eq. 13 at the step's
start: what the planner would have computed had it known the soil), the estimates over time and
every re-plan with its latency. Nothing here imports OMPL (the planner is called through
:func:`ompl_slip.plan`).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ompl_slip.errors import ParameterError, PlanningError
from ompl_slip.online_estimator import OnlineSlipEstimator, Prior
from ompl_slip.pose import as_radians
from ompl_slip.risk import RiskModel
from ompl_slip.risk_table import terrain_risk_table
from ompl_slip.rover import Rover
from ompl_slip.slip_model import SlipModel
from ompl_slip.step_check import kernels
from ompl_slip.tolerances import TOL
from ompl_slip.trajectory import simulate
from ompl_slip.truth_world import TruthWorld
from ompl_slip.uncertainty import InputUncertainty
from ompl_slip.validation import check_int_at_least, check_positive, check_seed, check_time_limit

__all__ = ["DRIVE_FILE_FORMAT", "DriveResult", "drive"]

#: ``format`` of a drive file.
DRIVE_FILE_FORMAT = "ompl-slip-drive"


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

    def as_dict(self) -> dict[str, Any]:
        return {"format": DRIVE_FILE_FORMAT, "version": 1, "adapt": self.adapt, "arrived": self.arrived,
                "stopped": self.stopped or None, "time_s": self.time_s, "safe": self.safe,
                "max_true_rho": self.max_true_rho, "first_plan_duration_s": self.first_plan_duration_s,
                "n_replans": len(self.replans), "rejected_telemetry": dict(self.rejected), "truth": self.truth,
                "states": self.states.tolist(), "controls": self.controls.tolist(),
                "durations": self.durations.tolist(), "true_rho_s": self.true_rho_s.tolist(),
                "true_rho_beta": self.true_rho_beta.tolist(),
                "estimates": [{"t": t, **p} for t, p in self.estimates], "replans": list(self.replans),
                "telemetry": {name: [getattr(tel, name) for tel in self.telemetry]
                              for name in ("t", "slope", "heading", "omega", "mass", "slip_ratio", "slip_angle", "fault")}}

    def to_json(self, path: "str | os.PathLike[str]") -> None:
        """Write :meth:`as_dict` (atomically)."""
        from ompl_slip.outputs import atomic_write
        from ompl_slip.plan_result import json_text

        with atomic_write(path, what="the drive") as fh:
            fh.write(json_text(self.as_dict(), indent=1) + "\n")


class _Recheck:
    """The step check of the rest of a plan under one model (the planner's table and kernel)."""

    def __init__(self, terrain, rover: Rover, model: SlipModel, risk: RiskModel, unc, step: float) -> None:
        t = terrain_risk_table(terrain, rover, model, risk, unc)
        length = rover.max_speed * step * (1.0 + risk.s_th_low) / math.cos(min(risk.beta_th, 1.5))
        self.m = kernels.model_for(t, bounds=terrain.bounds, wheel_radius=rover.wheel_radius, track=rover.track,
                                   step_size=step, max_length=length, slip_mode=True,
                                   nominal_speed=rover.max_speed, both=False, straight=TOL.straight_arc,
                                   zero=TOL.zero)
        self.cells = memoryview(t.cells).cast("B").cast("d")
        self.step = step

    def first_unsafe(self, pose, controls: np.ndarray, start: int, stop: int) -> tuple[int | None, list]:
        """Drive ``controls[start:stop]`` from the rover's actual ``pose`` with the checker's own
        slip-aware propagation under this model: (index of the first step whose bound is not below
        1 or None, the predicted poses at the start of each checked step and after the last)."""
        x, y, yaw = (float(v) for v in pose)
        poses = [(x, y, yaw)]
        for j in range(start, stop):
            x, y, yaw, rec = kernels.step(self.m, self.cells, x, y, yaw, float(controls[j, 0]),
                                          float(controls[j, 1]), self.step)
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


def _steps(result, step: float) -> tuple[np.ndarray, np.ndarray]:
    """A plan's controls split into propagation steps: (n, 2) wheel speeds and the (n + 1, 3)
    predicted poses (the plan's own slip-aware re-simulation)."""
    controls, durations = np.asarray(result.controls, float), np.asarray(result.durations, float)
    counts = np.maximum(1, np.rint(durations / step).astype(int))
    per_step = np.repeat(controls, counts, axis=0)
    p = result.problem
    _, ends = simulate(result.states[0], per_step, np.full(per_step.shape[0], step), p.rover, dt=step,
                       motion=p.propagator, terrain=p.terrain, slip_model=p.slip_model, step_size=step)
    return per_step, np.vstack([np.asarray(result.states[0], float)[None, :], ends])


def drive(terrain, start, goal, truth: TruthWorld, *, model: SlipModel | None = None, rover: Rover | None = None,
          risk: RiskModel | None = None, adapt: bool = True, prior: Prior | None = None, planner: str = "RRT",
          plan_time: float = 30.0, replan_budget: float = 1.0, replan_attempts: int = 3, seed: int = 0,
          goal_tolerance: float = 0.5, deviation: float = 0.3, max_time: float | None = None,
          uncertainty: InputUncertainty | None = None, step_size: float | None = None,
          recheck_every: int = 4, lookahead: int = 8, isolate: bool | str = "auto") -> DriveResult:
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
        A registry planner name.
    plan_time, replan_budget : float, s
        Time limits of the first plan and of each re-plan.
    replan_attempts : int
        Retries (doubling the budget, from standstill) before the rover stops.
    seed : int
        Seeds the first plan (and so OMPL's generator, from which every re-plan draws).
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
                  step_size=step_size, recheck_every=recheck_every, lookahead=lookahead)
    if isolate == "auto":
        isolate = not seeding.fresh()
    if isolate:
        from ompl_slip.ompl.planning.isolation import call_in_fresh_process

        return call_in_fresh_process("ompl_slip.drive", "_drive_here", terrain, start, goal, truth, **kwargs)
    return _drive_here(terrain, start, goal, truth, **kwargs)


def _drive_here(terrain, start, goal, truth: TruthWorld, *, model: SlipModel | None = None, rover: Rover | None = None,
          risk: RiskModel | None = None, adapt: bool = True, prior: Prior | None = None, planner: str = "RRT",
          plan_time: float = 30.0, replan_budget: float = 1.0, replan_attempts: int = 3, seed: int = 0,
          goal_tolerance: float = 0.5, deviation: float = 0.3, max_time: float | None = None,
          uncertainty: InputUncertainty | None = None, step_size: float | None = None,
          recheck_every: int = 4, lookahead: int = 8) -> DriveResult:
    """The drive in this process (:func:`drive`)."""
    from ompl_slip import Problem, plan
    from ompl_slip.problem import DEFAULT_STEP_SIZE, PlanningOptions

    model = model if model is not None else SlipModel()
    rover = rover if rover is not None else truth.rover
    risk = risk if risk is not None else RiskModel()
    plan_time = check_time_limit("plan_time", plan_time)
    replan_budget = check_time_limit("replan_budget", replan_budget)
    attempts = check_int_at_least("replan_attempts", replan_attempts, 1)
    every = check_int_at_least("recheck_every", recheck_every, 1)
    lookahead = check_int_at_least("lookahead", lookahead, 1)
    seed = check_seed("seed", seed)
    deviation = check_positive("deviation", deviation, "m")
    h = DEFAULT_STEP_SIZE if step_size is None else check_positive("step_size", step_size, "s")
    if truth.terrain is not terrain:
        raise ParameterError("truth: the truth world must drive on the terrain the rover plans on")
    est = OnlineSlipEstimator(model, risk, prior, measurement_noise=truth.measurement_noise) if adapt else None
    options = PlanningOptions(step_size=h)

    def current():
        if est is None:
            return model, risk, uncertainty
        box = est.uncertainty()
        if uncertainty is not None:
            u = uncertainty
            box = InputUncertainty(slope=u.slope, heading=u.heading, mass=u.mass, speed=u.speed,
                                   slip_scale=box.slip_scale, angle_scale=box.angle_scale)
        return est.model, est.risk(), box

    n_plans = [0]

    def make_plan(pose, limit):
        m, r, u = current()
        problem = Problem(terrain, tuple(pose), goal, goal_tolerance, rover=rover, slip_model=m, risk=r,
                          propagator="slip", options=options, uncertainty=u)
        wall = time.perf_counter()
        # the first plan seeds OMPL's generator; the re-plans draw from it in turn, here, and their
        # own seeds (seed + k) seed the package's generators (the goal samples): reproducible
        if n_plans[0] == 0:
            res = plan(problem, planner=planner, time_limit=limit, seed=seed)
        else:
            with _generator_already_seeded():
                res = plan(problem, planner=planner, time_limit=limit, isolate=False,
                           seed=(seed + n_plans[0]) % (2 ** 32 - 1))
        n_plans[0] += 1
        return res, time.perf_counter() - wall

    pose = np.array([float(v) for v in start])
    try:
        first, _ = make_plan(pose, plan_time)
    except PlanningError as exc:
        raise PlanningError(f"drive: no first plan: {exc}") from None
    if not first.solved:
        raise PlanningError(f"drive: no safe first plan within {plan_time:g} s ({first.status}: {first.message})")
    if max_time is None:
        max_time = 4.0 * first.duration + 300.0
    controls, predicted = _steps(first, h)
    executed = [pose.copy()]
    done_controls, done_durations, rho_s, rho_b = [], [], [], []
    stand_s, stand_b = truth.risk.risks(truth.model.a[4], truth.model.b[4])   # standing still: s = a5, beta = b5
    out = DriveResult(adapt=adapt, states=np.empty((0, 3)), controls=np.empty((0, 2)), durations=np.empty(0),
                      true_rho_s=np.empty(0), true_rho_beta=np.empty(0), arrived=False, time_s=0.0,
                      first_plan_duration_s=first.duration, truth=truth.as_dict())
    if est is not None:
        out.estimates.append((0.0, est.parameters))
    t, i = 0.0, 0
    gx, gy = goal

    def drive_one(control):
        nonlocal pose, t
        new, tel = truth.step(pose, control, h, t)
        out.telemetry.append(tel)
        done_controls.append([float(control[0]), float(control[1])])
        done_durations.append(h)
        rho_s.append(tel.true_rho_s)
        rho_b.append(tel.true_rho_beta)
        pose = np.array(new)
        executed.append(pose.copy())
        t += h
        if est is not None and est.update(tel)[0]:
            out.estimates.append((t, est.parameters))

    def replan(reason, prefix, faster=None):
        """Plan from where ``prefix`` more steps of the current plan end (driving them meanwhile);
        with ``faster`` (s, the rest of the current plan from there) keep the new plan only if it is
        at least 5 % faster."""
        nonlocal controls, predicted, i, t
        start_pose = ahead[prefix] if prefix else pose   # where the model says the prefix ends
        budget = replan_budget
        for attempt in range(attempts):
            try:
                res, latency = make_plan(start_pose, budget)
            except PlanningError as exc:         # e.g. the predicted start is off the ground
                res, latency = None, 0.0
                reason = f"{reason}; {exc}"
            record = {"t": t, "step": len(done_controls), "reason": reason, "latency_s": latency,
                      "budget_s": budget, "solve_time_s": float(res.solve_time) if res is not None else None,
                      "attempt": attempt + 1, "prefix_steps": prefix, "solved": bool(res is not None and res.solved),
                      "duration_s": float(res.duration) if res is not None and res.solved else None}
            out.replans.append(record)
            for _ in range(prefix):              # the prefix is driven while the planner works
                drive_one(controls[i])
                i += 1
            # standing still for the rest of the planner's budget (the budget, not the measured
            # latency: deterministic, and never less than the planner may take)
            wait = max(0.0, budget - prefix * h)
            if wait > 0.0:                         # recorded as a standstill control
                done_controls.append([0.0, 0.0])
                done_durations.append(wait)
                rho_s.append(float(stand_s))
                rho_b.append(float(stand_b))
                executed.append(pose.copy())
                t += wait
            prefix = 0
            if res is not None and res.solved and faster is not None and res.duration >= 0.95 * faster:
                record["kept"] = "the current plan (the new one is not faster)"
                return True
            if res is not None and res.solved:
                controls, predicted = _steps(res, h)
                plan_box[0] = current()[2]
                i = 0
                return True
            start_pose = pose                    # retry from standstill where the rover is
            budget *= 2.0
        return False

    checker_key = None
    checker = None
    plan_box = [current()[2]]                 # the box the current plan was made with
    while True:
        if math.hypot(pose[0] - gx, pose[1] - gy) <= goal_tolerance:
            out.arrived = True
            break
        if t >= max_time:
            out.stopped = f"time limit {max_time:g} s"
            break
        if i >= controls.shape[0]:
            if not replan("plan ended outside the goal", 0):
                out.stopped = "no safe path remained (re-plan failed)"
                break
            continue
        drive_one(controls[i])
        i += 1
        if math.hypot(pose[0] - predicted[i, 0], pose[1] - predicted[i, 1]) > deviation:
            if not replan("off the plan", 0):
                out.stopped = "no safe path remained (re-plan failed)"
                break
            continue
        if i < controls.shape[0]:
            # from where the rover really is: the next steps every step; all of the rest when the
            # model has moved (checked every `every` steps)
            m, r, u = current()
            key = _quantised(m, r, u) if (checker is None or i % every == 0) else checker_key
            full = key != checker_key
            if full:
                checker, checker_key = _Recheck(terrain, rover, m, r, u, h), key
            stop = controls.shape[0] if full else min(controls.shape[0], i + lookahead)
            j, ahead = checker.first_unsafe(pose, controls, i, stop)
            lead = max(0, math.ceil(replan_budget / h))
            if j is not None:
                if not replan(f"unsafe ahead (step +{j - i})", min(j - i, lead, len(ahead) - 1)):
                    out.stopped = "no safe path remained (re-plan failed)"
                    break
            elif full and _much_less_certain(plan_box[0], u) and controls.shape[0] - i > 2 * lead + 40:
                # the plan was made with a wider box than the model now needs: a faster path is likely
                if not replan("a faster path is likely (the model is more certain)", lead,
                              faster=(controls.shape[0] - i - lead) * h):
                    out.stopped = "no safe path remained (re-plan failed)"
                    break
                plan_box[0] = u
    out.states = np.array(executed)
    out.controls = np.array(done_controls).reshape(-1, 2)
    out.durations = np.array(done_durations, dtype=float)
    out.true_rho_s = np.array(rho_s)
    out.true_rho_beta = np.array(rho_b)
    out.time_s = t
    if est is not None:
        out.rejected = dict(est.rejected)
    return out
