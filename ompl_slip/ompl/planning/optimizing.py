"""``plan(..., optimize=SECONDS)``: the path optimiser wired to the planning problem's checker.

:func:`optimize_result` takes a solved :class:`~ompl_slip.PlanResult`, runs
:func:`ompl_slip.planning.optimize.optimize_path` with the checker's step check
(:func:`ompl_slip.ompl.checker.stepper.step_check`) and the risk model's safe speed per cell and heading
(:func:`ompl_slip.planning.steering.heading_speed_cap`) as the first guess of each step's speed, the
problem's lower bound's cost-to-go to aim the shortcuts, and re-checks the outcome independently
with :meth:`PlanResult.verify`:
the optimised result is returned only if it passes and ends in the goal disc; otherwise the
result it was given comes back unchanged (never an unsafe path).
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import Any

from ompl_slip.errors import ParameterError
from ompl_slip.planning.optimize import OptimizeSettings, OptimizeStats, optimize_path
from ompl_slip.ompl.checker.stepper import step_check
from ompl_slip.planning.plan_result import PlanResult
from ompl_slip.planning.steering import heading_speed_cap
from ompl_slip.validation import check_nonnegative

log = logging.getLogger(__name__)


def optimize_result(result: PlanResult, budget: float, *, seed: int | None = None,
                    settings: OptimizeSettings | None = None, setup: Any = None,
                    repair: bool = False) -> tuple[PlanResult, OptimizeStats | None]:
    """Make a solved plan faster within ``budget`` seconds, keeping it safe (module docstring).

    Parameters
    ----------
    result : PlanResult
        A solved result (``result.solved``) with the ideal propagator.
    budget : float, s
        Wall-clock budget of the shortcuts after re-timing (>= 0).
    seed : int, optional
        Seed of the optimiser's random choices (default: the result's seed).
    settings : OptimizeSettings, optional
    setup : planning.Setup, optional
        The OMPL problem the result was planned on (its checker is reused); default: built anew
        from the result's problem.
    repair : bool
        The result's path need not be safe under its problem (e.g. planned under a milder
        model): re-timing slows its unsafe steps to the largest safe speed, and the outcome is
        returned whenever it passes :meth:`PlanResult.verify`, slower or not; ``result`` itself
        comes back when it could not be made safe.

    Returns
    -------
    result : PlanResult
        The optimised result, or ``result`` itself when optimisation did not yield a faster path
        that passes :meth:`PlanResult.verify`.
    stats : OptimizeStats or None
        None when nothing ran (unsolved input).

    Raises
    ------
    ParameterError
        ``budget`` negative or not finite, or a slip-aware result (``propagator="slip"``: its
        arcs change with speed, so re-timing does not keep them) with ``settings.aims`` < 2
        (legs that are not re-aimed, :class:`~ompl_slip.planning.optimize.OptimizeSettings`).
    """
    budget = check_nonnegative("budget", budget, "s")
    problem = result.problem
    settings = settings if settings is not None else OptimizeSettings()
    if problem.propagator != "ideal" and settings.aims < 2:
        raise ParameterError("optimize needs propagator='ideal' (a slip-aware path's arcs change with its "
                             f"speed), got propagator={problem.propagator!r}; or settings with aims >= 2 "
                             "(re-aimed legs, as the drive uses)")
    if not result.solved or len(result.controls) == 0:
        return result, None
    if setup is None:
        from ompl_slip.ompl.planning.setup import build_setup

        setup = build_setup(problem, result.seed)
    cap = heading_speed_cap(problem.terrain, problem.rover, problem.slip_model, problem.risk)
    step = step_check(setup.si, setup.checker)
    guide = _cost_to_go(problem, budget) if settings.guide > 0.0 else None
    path, stats = optimize_path(result.states, result.controls, result.durations, rover=problem.rover,
                                step_size=problem.step_size, step=step, cap=cap, goal=problem.goal,
                                goal_tolerance=problem.goal_tolerance, budget=budget,
                                seed=result.seed if seed is None else seed, settings=settings,
                                cost_to_go=guide)
    del step, setup
    if path is None or not (repair or stats.duration_after < stats.duration_before):
        return result, stats
    candidate = replace(result, states=path.states, controls=path.controls, durations=path.durations)
    goal_distance = candidate.goal_distance
    ver = candidate.verify()
    if not ver.passed or goal_distance > problem.goal_tolerance * (1.0 + 1e-9):
        log.error("optimize: the optimised path failed re-simulation (max rho_s %.4f, max rho_beta %.4f, "
                  "goal distance %.3f m); returning the planned path", ver.max_rho_s, ver.max_rho_beta, goal_distance)
        return result, replace(stats, duration_after=stats.duration_before)
    return candidate, stats


#: What a lower bound costs per cell (s; 1.3-1.5 us measured on 3.4-16 M cells, with margin).
BOUND_SECONDS_PER_CELL = 2e-6


def _cost_to_go(problem, budget: float):
    """The problem's lower bound's cost-to-go (:mod:`ompl_slip.safety.lower_bound`), to aim the
    shortcuts: when it is computed already (cached with the terrain, where the result's
    ``duration / bound`` finds it) or costs at most a quarter of the budget
    (:data:`BOUND_SECONDS_PER_CELL`); None otherwise (uniform shortcuts), and when no safe
    path exists."""
    ny, nx = problem.terrain.shape
    bound = problem.lower_bound(cached_only=True)
    if bound is None and ny * nx * BOUND_SECONDS_PER_CELL <= 0.25 * budget:
        bound = problem.lower_bound()
    return bound.cost_to_go if bound is not None and bound.seconds < float("inf") else None
