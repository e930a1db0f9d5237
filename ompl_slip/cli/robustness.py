"""``ompl-slip robustness``: drive a plan in Monte-Carlo worlds drawn from declared input errors.

Re-simulate a plan file's path and evaluate its realised risk factors over runs whose slope (a
correlated error field), mass, heading and wheel speed are drawn from the declared errors, plus the
model error of Eq. 13: the CVaR at level alpha per sample and the share of samples and runs
exceeding 1 (docs/uncertainty.md).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from ompl_slip.cli.common import (Command, add_model_args, add_output_args, add_terrain_args, add_uncertainty_args,
                                  check_outputs, load_problem, load_uncertainty, print_json, print_written)

#: Largest plan file read (bytes).
MAX_PLAN_BYTES = 256 << 20


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("plan", type=Path, metavar="PLAN.json", help="a plan file of `ompl-slip plan --output`")
    add_terrain_args(p, scenario=True)
    add_model_args(p, propagator=True)
    add_uncertainty_args(p)
    p.add_argument("--runs", type=int, default=None, metavar="N", help="Monte-Carlo runs (default 2000)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the draws (default 0)")
    p.add_argument("--correlation-length", type=float, default=None, metavar="M",
                   help="correlation length of the slope error field [m] (default 1)")
    add_output_args(p, output=("R.json", "write the result with the per-sample CVaR along the path"))


def _read_plan(path: Path) -> dict:
    from ompl_slip.errors import ParameterError

    try:
        if path.stat().st_size > MAX_PLAN_BYTES:
            raise ParameterError(f"{path}: larger than {MAX_PLAN_BYTES >> 20} MiB: not a plan file")
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ParameterError(f"{path}: not a readable plan file ({type(exc).__name__}: {exc})".splitlines()[0]) from None
    if not isinstance(doc, dict) or doc.get("format") != "ompl-slip-plan":
        raise ParameterError(f"{path}: not a plan file of `ompl-slip plan --output` (format ompl-slip-plan)")
    for key in ("states", "controls", "durations", "start", "goal"):
        if not isinstance(doc.get(key), list):
            raise ParameterError(f"{path}: the plan has no {key!r} list")
    if len(doc["states"]) < 2 or not doc["controls"]:
        raise ParameterError(f"{path}: the plan holds no path (status: {doc.get('status')!r})")
    return doc


def run(args: argparse.Namespace) -> int:
    from ompl_slip.errors import ParameterError
    from ompl_slip.robustness import DEFAULT_CORRELATION_LENGTH, DEFAULT_RUNS, robustness

    check_outputs(args, {"--output": (args.output, (".json",))}, inputs={"PLAN.json": args.plan})
    doc = _read_plan(args.plan)
    if args.start is None:      # the plan's own problem unless the options say otherwise
        x, y, yaw = (doc["start"] + [0.0, 0.0, 0.0])[:3]
        args.start = [x, y, math.degrees(yaw)]
    if args.goal is None:
        args.goal = doc["goal"][:2]
    if args.goal_tolerance is None:
        args.goal_tolerance = doc.get("goal_tolerance_m")
    if args.alpha is None:
        args.alpha = (doc.get("risk") or {}).get("alpha")
    if args.mass is None:
        args.mass = (doc.get("rover") or {}).get("mass")
    if args.propagator == "ideal" and doc.get("propagator") == "slip":
        args.propagator = "slip"
    problem = load_problem(args)
    unc = load_uncertainty(args, problem.terrain)
    if unc is None:
        raise ParameterError("declare the world's input errors: --slope-sigma/--dem-error/--slope-sigma-raster, "
                             "--heading-sigma, --mass-sigma or --speed-sigma")
    try:
        result = robustness(problem, doc["states"], doc["controls"], doc["durations"], unc,
                            runs=DEFAULT_RUNS if args.runs is None else args.runs, seed=args.seed,
                            correlation_length=(DEFAULT_CORRELATION_LENGTH if args.correlation_length is None
                                                else args.correlation_length))
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{args.plan}: the path's states, controls or durations are malformed ({exc})") from None
    summary = {"plan": str(args.plan), "duration_s": float(sum(doc["durations"])),
               "planned_uncertainty": doc.get("uncertainty"), **result.as_dict()}
    if args.output is not None:
        from ompl_slip.outputs import atomic_write
        from ompl_slip.plan_result import json_text

        with atomic_write(args.output, what="the robustness result") as fh:
            fh.write(json_text({**summary, **result.as_dict(samples=True)}, indent=1) + "\n")
    if args.json:
        print_json(summary)
    else:
        print(f"{args.plan}: {result.runs} runs, alpha {result.alpha:g}: largest CVaR of a realised risk factor "
              f"{result.max_cvar:.3f} ({'below 1' if result.cvar_below_one else 'ABOVE 1'} within Monte-Carlo "
              f"error, z = {result.worst_z:.1f}; unused margin 1 - {result.max_cvar:.3f} = {result.unused_margin:.3f}"
              f"); exceeds 1 in {100 * result.exceed_samples:.2f} % of samples and "
              f"{100 * result.exceed_runs:.1f} % of runs")
        print_written(("the result", args.output))
    return 0


COMMAND = Command.of(__doc__, configure, run)
