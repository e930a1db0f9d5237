"""``ompl-slip drive``: drive through a truth world: learn the soil, re-check, re-plan.

Plan with the current slip model, drive the wheel speeds through a simulated world with a true soil
the planner does not know, update the model from the measured slip after each step, re-check the
rest of the plan and re-plan when it is no longer safe (docs/adaptation.md). Every plan is anytime
within its budget; the output ends with the true-soil bound and the arrival's ratio to it.
Exit 1 when the rover stopped short of the goal (safely), 3 when the driven path exceeded risk 1
in the true soil (arrived or not).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ompl_slip.cli.common import (Command, add_model_args, add_output_args, add_planner_arg, add_terrain_args,
                                  check_outputs, load_problem, print_json, print_written)

#: Exit status of a drive that exceeded risk 1 in the true soil (0, 1, 2, 130, 141 are taken: docs/errors.md).
EXIT_UNSAFE = 3


#: Shortest time budget of a plan or re-plan in a drive (s): building the OMPL problem and the
#: planner's first samples take milliseconds, so a budget below this buys no search at all and
#: would end in "no safe path remained" although no path was looked for. ``--replan-budget 1e-9``
#: and ``--time 1e-9`` are one-line errors.
MIN_DRIVE_BUDGET = 0.05
#: Largest relative prior standard deviation of the slip amplitudes (--prior-sd): 10 = 1000 %;
#: beyond, the prior carries no information and its square overflows (1e300).
MAX_PRIOR_SD = 10.0
#: Largest --truth-looser factor: a true soil with 100 x the planner's slip amplitudes.
MAX_TRUTH_LOOSER = 100.0


def configure(p: argparse.ArgumentParser) -> None:
    add_terrain_args(p, scenario=True)
    add_model_args(p, propagator=False)
    truth = p.add_mutually_exclusive_group(required=True)
    truth.add_argument("--truth-model", type=Path, metavar="FILE",
                       help="the true soil: a model file (the format `ompl-slip fit` writes)")
    truth.add_argument("--truth-looser", type=float, metavar="FACTOR",
                       help="the true soil is the planner's model with FACTOR x its slip amplitudes a1, b1 "
                            "(1.4: 40 %% more slip at the same inputs)")
    p.add_argument("--no-adapt", action="store_true",
                   help="the fixed-model baseline: no learning; the same loop, re-checks, re-plans and "
                        "improvements, under the planner's model")
    p.add_argument("--prior-sd", type=float, default=None, metavar="FRACTION",
                   help="prior standard deviation of the slip amplitudes a1, b1, relative (default 0.3)")
    p.add_argument("--confidence", choices=("sequence", "posterior"), default="sequence",
                   help="how the adaptive drive bounds the slip amplitudes: a confidence sequence, true at every "
                        "step of the drive at once with probability 0.95 (default), or the posterior's box at "
                        "each instant (the drive before; docs/adaptation.md)")
    add_planner_arg(p)
    p.add_argument("--time", type=float, default=None, metavar="S",
                   help="budget of the first plan [s], before the rover moves (default 30): a first solution, then "
                        "the path optimiser")
    p.add_argument("--replan-budget", type=float, default=None, metavar="S",
                   help="budget of each re-plan [s] (default 1; doubled on each retry)")
    p.add_argument("--first-solution", action="store_true",
                   help="every plan is RRT's first solution (the paper's Algorithm 1), nothing improved while driving")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the truth world's noise and the plans")
    add_output_args(p, output=("DRIVE.json", "write what was executed: states, wheel-speed controls (rad/s), "
                                             "durations, the true risk per step, the estimates and every re-plan"),
                    json="print one JSON object (the summary)")


def run(args: argparse.Namespace) -> int:
    from ompl_slip.adaptation.drive import AnytimeSettings, drive
    from ompl_slip.adaptation.online_estimator import ConfidenceSequence, Prior
    from ompl_slip.models.slip_model import SlipModel
    from ompl_slip.adaptation.truth_world import TruthWorld
    from ompl_slip.validation import check_nonnegative, check_positive, check_seed

    seed = check_seed("--seed", args.seed)
    plan_time = 30.0 if args.time is None else _budget("--time", args.time)
    budget = 1.0 if args.replan_budget is None else _budget("--replan-budget", args.replan_budget)
    prior = Prior() if args.prior_sd is None else Prior(amplitude=_at_most("--prior-sd", check_nonnegative(
        "--prior-sd", args.prior_sd), MAX_PRIOR_SD))
    if args.truth_looser is not None:
        _at_most("--truth-looser", check_positive("--truth-looser", args.truth_looser), MAX_TRUTH_LOOSER)
    check_outputs(args, {"--output": (args.output, (".json",))}, inputs={"--truth-model": args.truth_model})
    args.propagator = "slip"
    problem = load_problem(args)
    if args.truth_model is not None:
        truth_model = SlipModel.load(args.truth_model)
    else:
        from ompl_slip.adaptation.truth_world import looser

        truth_model = looser(problem.slip_model, check_positive("--truth-looser", args.truth_looser))
    truth = TruthWorld(problem.terrain, truth_model, rover=problem.rover, risk=problem.risk, seed=seed)
    result = drive(problem.terrain, problem.start, problem.goal, truth, model=problem.slip_model,
                   rover=problem.rover, risk=problem.risk, adapt=not args.no_adapt, prior=prior,
                   planner=args.planner, plan_time=plan_time, replan_budget=budget, seed=seed,
                   goal_tolerance=problem.goal_tolerance, anytime=AnytimeSettings(first_solution=args.first_solution),
                   confidence=ConfidenceSequence() if args.confidence == "sequence" else None)
    if args.output is not None:
        result.to_json(args.output)
    doc = result.as_dict()
    summary = {k: doc[k] for k in ("adapt", "arrived", "stopped", "time_s", "safe", "max_true_rho",
                                   "first_plan_duration_s", "true_bound_s", "time_over_true_bound", "n_replans",
                                   "n_improvements", "rejected_telemetry")}
    if result.estimates:
        summary["final_estimate"] = result.estimates[-1][1]
    if args.json:
        print_json(summary)
    else:
        mode = "adaptive" if result.adapt else "fixed model"
        where = f"arrived after {result.time_s:.1f} s" if result.arrived else f"stopped after {result.time_s:.1f} s: {result.stopped}"
        print(f"{mode}: {where} (first plan {result.first_plan_duration_s:.1f} s), {len(result.replans)} re-plans, "
              f"{doc['n_improvements']} improvements while driving")
        print(f"largest true risk along the driven path: {result.max_true_rho:.3f} "
              f"({'safe' if result.safe else 'UNSAFE'}: threshold 1)")
        ratio = f"{result.bound_ratio:.2f}" if result.arrived else "- (not arrived)"
        print(f"true-soil bound: {result.true_bound_s:.1f} s (no drive safe in the true soil is faster); "
              f"arrival / bound: {ratio}")
        if result.estimates:
            p = result.estimates[-1][1]
            print(f"estimate: a1 = {p['a1']:.4g} +- {p['sd_a1']:.2g}, b1 = {p['b1']:.4g} +- {p['sd_b1']:.2g} "
                  f"(truth a1 = {truth_model.a[0]:.4g}, b1 = {truth_model.b[0]:.4g})")
            if "bound_a1" in p:
                print(f"the checker's bound: |a1| <= {p['bound_a1']:.4g}, |b1| <= {p['bound_b1']:.4g} "
                      "(confidence sequence: at every step at once, 95 %)")
        print_written(("the drive", args.output))
    if not result.safe:
        return EXIT_UNSAFE
    return 0 if result.arrived else 1


def _budget(flag: str, value: float) -> float:
    from ompl_slip.errors import ParameterError
    from ompl_slip.validation import check_time_limit

    v = check_time_limit(flag, value)
    if v < MIN_DRIVE_BUDGET:
        raise ParameterError(f"{flag} must be at least {MIN_DRIVE_BUDGET:g} s (the planner needs that to search "
                             f"at all: ompl_slip.cli.drive.MIN_DRIVE_BUDGET), got {v:g}")
    return v


def _at_most(flag: str, value: float, limit: float) -> float:
    from ompl_slip.errors import ParameterError

    if value > limit:
        raise ParameterError(f"{flag} must be at most {limit:g}, got {value:g}")
    return value


COMMAND = Command.of(__doc__, configure, run)
