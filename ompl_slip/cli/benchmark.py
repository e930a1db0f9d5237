"""``ompl-slip benchmark``: benchmark planners with OMPL's Benchmark: log, Planner Arena database, summary, plot.

Run ompl.tools.Benchmark over registry planners on a terrain, start and goal; write OMPL's
benchmark log (with max rho_s, max rho_beta, path duration, top speed on slopes and the re-
simulation verdict as run properties), optionally convert it with OMPL's reader into Planner
Arena's SQLite database, print a summary per planner and plot it.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ompl_slip.cli.common import (PROG, Command, add_model_args, add_output_args, add_terrain_args, add_uncertainty_args,
                                  check_outputs, figure_output, load_problem, print_json, print_written, save_figure)
from ompl_slip.formatting import coord

#: Extensions of --output (OMPL's log) and --db (SQLite).
LOG_EXTENSIONS = (".log",)
DB_EXTENSIONS = (".db", ".sqlite", ".sqlite3")


# ompl-slip benchmark
# --------------------------------------------------------------------------------------------


def configure(p: argparse.ArgumentParser) -> None:
    add_terrain_args(p, scenario=True)
    add_model_args(p, propagator=True)
    add_uncertainty_args(p)
    p.add_argument("--planners", default="RRT", metavar="A,B,...",
                   help="comma-separated planner names of the registry (default RRT; an unknown name "
                        "lists the valid ones)")
    p.add_argument("--runs", type=int, default=10, metavar="N", help="runs per planner (default 10)")
    p.add_argument("--time", type=float, default=10.0, metavar="S",
                   help="time limit of one run [s] (default 10)")
    p.add_argument("--memory", type=float, default=4096.0, metavar="MB",
                   help="memory limit of one run [MB] (default 4096, OMPL's)")
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help="seed OMPL's generator and this package's planners: the benchmark repeats "
                        "(except runs that stop at the time limit, and optimising planners)")
    add_output_args(p, output=("LOG", "OMPL benchmark log to write (default benchmark-<terrain>.log)"),
                    plot=("PNG", "write a figure: time to solution, success rate and path duration per planner"),
                    json="print one JSON object instead of the table", progress=True)
    p.add_argument("--db", type=Path, default=None, metavar="SQLITE",
                   help="also convert the log with OMPL's reader into Planner Arena's SQLite database "
                        "(replaced if it exists, unless --append)")
    p.add_argument("--append", action="store_true", help="add to an existing --db instead of replacing it")


class _ProgressBar:
    """A one-line text bar on stderr (redrawn in place on a terminal; a line per planner otherwise)."""

    def __init__(self, stream=None, width: int = 30, time_limit: float = math.nan) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.shown = False
        self.time_limit = time_limit
        self.runs: dict[str, list[float]] = {}   # planner -> durations of its finished runs, s
        self._run_started = 0.0

    def eta(self, p) -> float:
        """Seconds left: each planner's remaining runs at its mean so far, and a planner that has
        not run yet at the time limit per run (a fast planner first says nothing of SST's runs,
        which take the whole limit: the mean over all runs said "~1 s left" before 50 s more)."""
        planners = round(p.total / p.runs_per_planner) if p.runs_per_planner else 0
        left = (planners - len(self.runs)) * p.runs_per_planner * self.time_limit
        for times in self.runs.values():
            per_run = sum(times) / len(times) if times else self.time_limit
            left += (p.runs_per_planner - len(times)) * per_run
        return left

    def __call__(self, p) -> None:
        times = self.runs.setdefault(p.planner, [])
        if p.finished:
            times.append(max(p.elapsed - self._run_started, 0.0))
        else:
            self._run_started = p.elapsed
        if not self.tty and not (p.finished and p.run + 1 == p.runs_per_planner):
            return
        frac = p.done / p.total if p.total else 1.0
        fill = round(self.width * frac)
        eta = self.eta(p)
        what = f"{p.planner} run {p.run + 1}/{p.runs_per_planner}" + (" done" if p.finished else "")
        text = (f"[{'#' * fill}{'-' * (self.width - fill)}] {p.done}/{p.total} {what}, {p.elapsed:.0f} s"
                + (f", ~{eta:.0f} s left" if math.isfinite(eta) and p.done < p.total else ""))
        if self.tty:
            self.stream.write("\r" + text.ljust(79))
            self.shown = True
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


def run(args: argparse.Namespace) -> int:
    from ompl_slip.errors import ParameterError
    from ompl_slip.ompl.benchmark.run import run_benchmark
    from ompl_slip.plotting import plot_benchmark
    from ompl_slip.validation import check_int_at_least, check_positive, check_seed, check_time_limit

    check_int_at_least("--runs", args.runs, 1)
    check_time_limit("--time", args.time)
    check_positive("--memory", args.memory, "MB")
    if args.append and args.db is None:
        raise ParameterError("--append needs --db")
    if args.seed is not None:
        check_seed("--seed", args.seed)
    label = args.scenario or args.terrain.stem
    output = args.output if args.output is not None else Path(f"benchmark-{label}.log")
    check_outputs(args, {"--output": (output, LOG_EXTENSIONS), "--db": (args.db, DB_EXTENSIONS),
                         "--plot": figure_output(args.plot)})
    problem = load_problem(args)
    terrain, start, goal = problem.terrain, problem.start, problem.goal
    bar = None if args.no_progress else _ProgressBar(time_limit=args.time)
    try:
        result = run_benchmark(
            problem, planners=args.planners, runs=args.runs, time_limit=args.time,
            memory_limit=args.memory, seed=args.seed, name=f"ompl-slip_{label}", log_path=output, db_path=args.db,
            append_db=args.append, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    if args.plot is not None:
        save_figure(plot_benchmark(result)["figure"], args.plot)
    bad = [r for r in result.records if r.solved and r.verify_passed is False]
    if args.json:
        doc = result.as_dict()
        doc.update(terrain=str(terrain.source), plot=str(args.plot) if args.plot else None)
        print_json(doc)
    else:
        print(f"{result.name}: {len(result.planners)} planners x {result.run_count} runs, "
              f"{result.time_limit:g} s each, on {terrain.source} "
              f"(start {coord(start[0])} {coord(start[1])} {math.degrees(start[2]):g} deg, goal {coord(goal[0])} "
              f"{coord(goal[1])}), "
              f"{result.total_time:.1f} s")
        print(result.summary_table())
        print_written(("OMPL's benchmark log", result.log_path), ("Planner Arena database", result.db_path),
                      ("plot", args.plot))
        if args.seed is not None and not result.seeded:
            print(f"{PROG}: warning: OMPL's generator could not be seeded in this process", file=sys.stderr)
    if bad:
        print(f"{PROG}: warning: {len(bad)} exact solution(s) failed the independent re-simulation "
              f"(max rho >= 1 somewhere on the path)", file=sys.stderr)
        return 1
    return 0


COMMAND = Command.of(__doc__, configure, run)
