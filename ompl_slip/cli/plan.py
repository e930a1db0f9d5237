"""``ompl-slip plan``: plan a risk-constrained path for the rover over a terrain, the best found within --time.

Plan with a registry planner (default RRT, the paper's Algorithm 1) under the slip-risk constraints
rho(R_s) < 1 and rho(R_beta) < 1 from a start pose to a goal position, then spend the rest of the
time limit improving the path (anytime: a seed along the lower bound's route, the path optimiser),
stopping early within --bound-tolerance of the certified lower bound; --first-solution keeps RRT's
first path as it is. Print the status, the planner that ran, what the budget bought, path
duration, the path's max risks and its independent re-simulation; --output writes the plan as JSON
or CSV, --plot draws the path over the terrain with velocity and risks. Exit 0 when an exact,
verified solution was found, 1 when not (or when the goal is unreachable: said at once), 2 on bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ompl_slip.cli.common import (PROG, Command, add_model_args, add_output_args, add_planner_arg, add_terrain_args,
                                  add_uncertainty_args, check_outputs, figure_output, load_problem, print_json,
                                  print_written, save_figure)
from ompl_slip.formatting import coord, sigmas
from ompl_slip.formatting import risk as fmt_risk


#: Files ``plan --output`` writes, by extension.
PLAN_OUTPUTS = (".json", ".csv", ".geojson")


def configure(p: argparse.ArgumentParser) -> None:
    add_terrain_args(p, scenario=True)
    add_model_args(p, propagator=True)
    add_uncertainty_args(p)
    add_planner_arg(p)
    p.add_argument("--time", type=float, default=None, metavar="S",
                   help="budget of the plan [s] (default 10): the lower bound, a first solution, then "
                        "improvement until the budget is used or the path is within --bound-tolerance "
                        "of the bound")
    p.add_argument("--first-solution", action="store_true",
                   help="the paper's Algorithm 1: the planner's first solution as it is, no improvement")
    p.add_argument("--bound-tolerance", type=float, default=None, metavar="F",
                   help="stop improving once the path is at most (1 + F) x the certified lower bound "
                        "(default 0.05; 0: use the whole budget)")
    p.add_argument("--optimize", type=float, default=0.0, metavar="S",
                   help="the explicit split: the planner gets --time for its first solution, then S "
                        "more seconds of improvement (default 0: one budget, --time, split by the plan)")
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help="seed: the same seed and inputs give the same path")
    add_output_args(p, output=("PATH.json|.csv|.geojson",
                               "write the plan: JSON (states, controls, dense trajectory, verification), CSV (the "
                               "dense trajectory, metadata as # comment lines; both name the CRS of x, y) or "
                               "GeoJSON (the path as a LineString in the DEM's map CRS, for QGIS)"),
                    plot=("PATH.png", "write a figure: the path over the terrain, linear velocity and both risks "
                                      "against time"))


def _check_plan_args(args: argparse.Namespace) -> None:
    """Everything that can be checked before loading files and planning (names the option)."""
    from ompl_slip.errors import ParameterError, unknown_name
    from ompl_slip.ompl.checker.validity import PROPAGATORS
    from ompl_slip.ompl.planning.registry import PLANNERS
    from ompl_slip.validation import check_seed, check_time_limit

    if args.planner not in PLANNERS:
        raise unknown_name("planner", args.planner, tuple(PLANNERS))
    if args.propagator not in PROPAGATORS:
        raise unknown_name("propagator", args.propagator, PROPAGATORS)
    if args.time is not None:
        check_time_limit("--time", args.time)
    check_time_limit("--optimize", args.optimize, zero=True)
    if args.first_solution and args.optimize > 0.0:
        raise ParameterError("--first-solution keeps the planner's first path: give it or --optimize, not both")
    if args.bound_tolerance is not None:
        from ompl_slip.validation import check_nonnegative

        check_nonnegative("--bound-tolerance", args.bound_tolerance)
    if args.optimize > 0.0 and args.propagator != "ideal":
        raise ParameterError("--optimize needs --propagator ideal (a slip-aware path's arcs change with its speed)")
    if args.seed is not None:
        check_seed("--seed", args.seed)
    check_outputs(args, {"--output": (args.output, PLAN_OUTPUTS), "--plot": figure_output(args.plot)})


def run(args: argparse.Namespace) -> int:
    from ompl_slip.ompl.planning.solve import DEFAULT_TIME_LIMIT, plan

    _check_plan_args(args)
    time_limit = DEFAULT_TIME_LIMIT if args.time is None else args.time
    problem = load_problem(args)
    terrain, start, goal, rover, risk = problem.terrain, problem.start, problem.goal, problem.rover, problem.risk
    if args.output is not None and args.output.suffix.lower() == ".geojson" and terrain.georef is None:
        from ompl_slip.errors import ParameterError

        raise ParameterError(f"--output {args.output}: GeoJSON needs a georeferenced terrain (a DEM with a CRS); "
                             f"{terrain.source} has none: write .json or .csv")
    from ompl_slip.planning.anytime import UNREACHABLE, UNREACHABLE_MESSAGE, AnytimeOptions

    anytime = AnytimeOptions(first_solution=args.first_solution,
                             **({} if args.bound_tolerance is None else {"tolerance": args.bound_tolerance}))
    # plan() computes the bound first (the report needs it too): when no chain of traversable
    # cells reaches the goal it returns at once (status UNREACHABLE), spending no budget
    result = plan(problem, planner=args.planner, time_limit=time_limit, seed=args.seed, optimize=args.optimize,
                  anytime=anytime)
    if result.status == UNREACHABLE:
        if args.json:
            print_json({**result.metadata(), "n_states": 0, "verification": None, "output": None, "plot": None})
        errors = " under these input errors" if problem.uncertainty is not None else ""
        print(f"{PROG}: {UNREACHABLE_MESSAGE}{errors}: no safe path from the start to the goal exists (the "
              f"certified lower bound is infinite); nothing planned or written", file=sys.stderr)
        return 1
    has_path = len(result.controls) > 0 or (result.solved and len(result.states) > 0)
    ver = result.verify() if has_path else None
    warnings: list[str] = []
    if args.output is not None:
        if args.output.suffix.lower() == ".json":
            result.to_json(args.output)
        elif args.output.suffix.lower() == ".geojson" and has_path:
            from ompl_slip.exchange.geojson import write_path_geojson

            write_path_geojson(result, args.output)
        elif has_path:
            result.to_csv(args.output)
        else:
            warnings.append(f"no path to write to {args.output} (status: {result.status})")
    if args.plot is not None:
        if has_path:
            from ompl_slip.plotting import plot_sweep

            label = f"{result.planner_ran}, α = {risk.alpha:g}, m = {rover.mass:g} kg"
            fig, _ = plot_sweep(terrain, [result.trajectory()], [label], start=start, goal=goal,
                                title=f"{Path(terrain.source).name}: {result.status.lower()}")
            save_figure(fig, args.plot)
        else:
            warnings.append(f"no path to plot to {args.plot} (status: {result.status})")
    if args.json:
        from dataclasses import asdict

        doc = result.metadata()
        doc.update(n_states=len(result.states), verification=asdict(ver) if ver else None,
                   output=str(args.output) if args.output else None,
                   plot=str(args.plot) if args.plot and has_path else None)
        print_json(doc)
    else:
        seed = f", seed {args.seed}" if args.seed is not None else ""
        print(f"terrain {terrain.source}: {terrain.shape[0]} x {terrain.shape[1]} cells of {terrain.cell_size:g} m")
        if terrain.crs is not None:
            print(f"x, y in {terrain.crs}" + (f" (map coordinates: {terrain.georef.map_name})"
                                               if terrain.georef.reprojected else ""))
        print(f"start ({coord(start[0])}, {coord(start[1])}, {math.degrees(start[2]):g} deg), goal "
              f"({coord(goal[0])}, {coord(goal[1])}) within {problem.goal_tolerance:g} m; alpha {risk.alpha:g}, "
              f"mass {rover.mass:g} kg, {args.propagator} propagator, "
              f"{_budget_text(time_limit, args.optimize, anytime)}{seed}")
        if problem.uncertainty is not None:
            print(f"input errors      : {sigmas(problem.uncertainty)} (planned and verified under them)")
        print(f"status            : {result.status}" + (f" ({result.message})" if result.message else ""))
        print(f"planner ran       : {result.planner_ran} ({result.implementation})")
        print(f"solve time        : {result.solve_time:.3f} s")
        if result.anytime is not None and result.anytime.time_to_first_s is not None:
            print(f"budget bought     : {result.anytime.summary()}")
        if result.optimization and args.optimize > 0.0:
            o = result.optimization
            print(f"optimised         : {o['duration_before_s']:.1f} s planned -> {o['duration_retimed_s']:.1f} s "
                  f"re-timed -> {o['duration_after_s']:.1f} s ({o['accepted']} of {o['attempts']} shortcuts "
                  f"kept, {o['time_s']:.1f} s)")
        if has_path:
            print(f"path              : {len(result.states)} states, duration {result.duration:.1f} s, "
                  f"ends {result.goal_distance:.3f} m from the goal")
            print(f"duration / bound  : {result.duration_ratio:.2f} (no safe path is faster than "
                  f"{result.duration_lower_bound_s:.1f} s: ompl_slip.safety.lower_bound)")
            print(f"max risks         : rho(R_s) {fmt_risk(ver.max_rho_s)}, rho(R_beta) "
                  f"{fmt_risk(ver.max_rho_beta)} (safe below 1)")
            verdict = ("passed" if result.solved else "not a solution (the path does not reach the goal; its "
                       "samples are safe)") if ver.passed else "FAILED"
            print(f"verification      : {verdict} (re-simulated, {ver.samples} "
                  f"samples every {ver.dt:g} s or finer; {ver.off_domain_samples} off the model's domain; "
                  f"segment ends within {ver.max_state_error:.1e} m of the planner's states)")
            if ver.ground_breaks:
                print(f"ground            : {ver.reason}")
        else:
            print("path              : none")
        written = args.output is not None and not any(str(args.output) in w for w in warnings)
        print_written(("plan", args.output if written else None), ("plot", args.plot if has_path else None))
    for w in warnings:
        print(f"{PROG}: warning: {w}", file=sys.stderr)
    return 0 if result.solved else 1


def _budget_text(time_limit: float, optimize: float, anytime) -> str:
    """How the header names the budget."""
    if anytime.first_solution:
        return f"{time_limit:g} s limit, first solution (Algorithm 1)"
    if optimize > 0.0:
        return f"{time_limit:g} s limit + {optimize:g} s improvement"
    return f"{time_limit:g} s budget (anytime, stops within {anytime.tolerance:.0%} of the bound)"


COMMAND = Command.of(__doc__, configure, run)
