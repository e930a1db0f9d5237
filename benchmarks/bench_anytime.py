"""Anytime planning by default (issue 29.1, 36.4): what ``ompl_slip.plan``'s default budget buys.

For each shipped scenario and seed: ``plan(problem, seed=s)`` with every default (10 s budget,
anytime: the bound, RRT's first solution, a seed along the bound's route, the optimiser, early
stop within 5 % of the bound), and the paper's Algorithm 1 (``first_solution=True``) from the
same record (its first path). Prints, per scenario, the ratio to the certified lower bound of
the first solution and of the default (median and worst), the time to the first solution, the
improvements, why the plans stopped and their wall time; then the time-to-quality curve of the
default on slope15 (median and worst ratio of the best path found by t seconds over the seeds).
``--cli`` also times ``ompl-slip plan --scenario slope15 --seed s`` end to end (the process,
terrain load, plan and verification) and ``--campaign`` runs ``ompl-slip campaign --scenarios
slope15 --seeds N`` with default flags and reads the rows' ratios.

Each plan runs seeded in a fresh process (reproducible RRT); the budget is wall-clock, so the
numbers depend on the machine's load, which is printed with them. Run from the repository root::

    python benchmarks/bench_anytime.py --seeds 20 --scenarios slope15
    python benchmarks/bench_anytime.py --seeds 5 --scenarios cross_slope crater rough --cli 0 --campaign 0
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import loadavg, machine, median, print_machine, table  # noqa: E402

CURVE_TIMES = (0.5, 1.0, 2.0, 3.0, 5.0, 7.5, 10.0)


def problem_of(name: str, terrains: dict):
    from ompl_slip.planning.problem import Problem
    from ompl_slip.terrain.scenarios import load_scenario

    sc = load_scenario(name)
    if name not in terrains:
        terrains[name] = sc.terrain()
    return Problem.of(terrains[name], (sc.start[0], sc.start[1], sc.start_yaw), sc.goal,
                      goal_tolerance=sc.goal_tolerance)


def best_at(history, t: float) -> float:
    """The best duration found by time t (inf before the first solution)."""
    best = math.inf
    for ti, d in history:
        if ti <= t:
            best = min(best, d)
    return best


def _seed_won(rec) -> bool:
    """Whether a seed (the bound's or the lattice's) was faster than the planner's re-timed path."""
    seeds = [d for c, d in rec.candidates if c.endswith(" seed")]
    return bool(seeds) and min(seeds) < rec.candidates[0][1]


def run_plans(names, seeds, budget):
    import ompl_slip

    terrains: dict = {}
    rows, curves = [], {}
    for name in names:
        problem = problem_of(name, terrains)
        bound = problem.lower_bound().seconds
        recs = []
        for s in seeds:
            t0 = time.perf_counter()
            r = ompl_slip.plan(problem, seed=s, time_limit=budget)
            wall = time.perf_counter() - t0
            rec = r.anytime
            ver = r.verify() if r.solved else None
            recs.append((r, rec, wall, ver))
            print(f"  {name} seed {s}: {r.status}, first {rec.first_duration_s:.1f} s -> {r.duration:.1f} s "
                  f"({r.duration_ratio:.3f}x), {rec.improvements} improvements, {rec.stop_reason}, "
                  f"candidates {[(c, round(d, 1)) for c, d in rec.candidates]}, wall {wall:.1f} s, "
                  f"verified {ver.passed if ver else None}, load {loadavg()[0]:.2f}", flush=True)
        solved = [x for x in recs if x[0].solved]
        first = [x[1].first_duration_s / bound for x in solved]
        final = [x[0].duration_ratio for x in solved]
        stops = {}
        for x in solved:
            stops[x[1].stop_reason] = stops.get(x[1].stop_reason, 0) + 1
        rows.append([name, f"{len(solved)}/{len(recs)}", f"{bound:.1f}", f"{median(first):.2f} / {max(first):.2f}",
                     f"{median(final):.3f} / {max(final):.3f}",
                     f"{median([x[1].time_to_first_s for x in solved]):.2f}",
                     f"{median([x[1].improvements for x in solved]):.0f}",
                     f"{sum(1 for x in solved if _seed_won(x[1]))}/{len(solved)}",
                     ", ".join(f"{k}: {v}" for k, v in stops.items()),
                     f"{median([x[2] for x in recs]):.1f} / {max(x[2] for x in recs):.1f}",
                     f"{sum(1 for x in solved if x[3].passed)}/{len(solved)}"])
        curves[name] = (bound, [x[1].history for x in solved])
    return rows, curves


def run_cli(seeds) -> list[list[str]]:
    out = []
    for s in seeds:
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "ompl_slip.cli", "plan", "--scenario", "slope15", "--seed", str(s)],
                           capture_output=True, text=True)
        wall = time.perf_counter() - t0
        ratio = next((line.split(":")[1].split()[0] for line in p.stdout.splitlines()
                      if line.startswith("duration / bound")), "-")
        out.append([str(s), str(p.returncode), ratio, f"{wall:.1f}", f"{loadavg()[0]:.2f}"])
        print(f"  cli seed {s}: exit {p.returncode}, ratio {ratio}, wall {wall:.1f} s", flush=True)
    return out


def run_campaign(n: int) -> list[str]:
    import csv

    with tempfile.TemporaryDirectory() as d:
        csv_path = os.path.join(d, "rows.csv")
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "ompl_slip.cli", "campaign", "--scenarios", "slope15",
                            "--seeds", str(n), "--output", csv_path, "--dashboard", "none"],
                           capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            print(p.stdout, p.stderr)
        with open(csv_path) as fh:
            rows = list(csv.DictReader(fh))
    ratios = [float(r["duration_ratio"]) for r in rows if r["duration_ratio"]]
    print(f"  campaign: {len(rows)} rows, ratios {[round(x, 3) for x in ratios]}, wall {wall:.1f} s", flush=True)
    return [str(len(rows)), f"{median(ratios):.3f}", f"{max(ratios):.3f}", f"{wall:.1f}"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["slope15"])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--budget", type=float, default=10.0)
    ap.add_argument("--cli", type=int, default=3, help="seeds of the end-to-end CLI timing (0: none)")
    ap.add_argument("--campaign", type=int, default=2, help="seeds of the default campaign (0: none)")
    args = ap.parse_args(argv)
    print_machine(machine())
    seeds = list(range(1, args.seeds + 1))
    rows, curves = run_plans(args.scenarios, seeds, args.budget)
    print()
    print(table(["scenario", "solved", "bound s", "first/bound med/max", "default/bound med/max",
                 "t first s", "improv.", "a seed won", "stopped", "wall s med/max", "verified"], rows))
    for name, (bound, hists) in curves.items():
        print(f"\ntime to quality on {name} ({len(hists)} seeds): ratio of the best path found by t")
        crow = []
        for t in CURVE_TIMES:
            r = [best_at(h, t) / bound for h in hists]
            fin = [v for v in r if math.isfinite(v)]
            crow.append([f"{t:g}", f"{len(fin)}/{len(r)}", f"{median(fin):.3f}" if fin else "-",
                         f"{max(r):.3f}" if fin else "-"])
        print(table(["t s", "have a path", "median", "worst"], crow))
    if args.cli:
        print("\nompl-slip plan --scenario slope15 --seed s (end to end)")
        print(table(["seed", "exit", "ratio", "wall s", "load"], run_cli(list(range(1, args.cli + 1)))))
    if args.campaign:
        print("\nompl-slip campaign --scenarios slope15 (default flags)")
        print(table(["rows", "median ratio", "worst ratio", "wall s"], [run_campaign(args.campaign)]))
    print(f"\nload at the end: {' '.join(f'{v:.2f}' for v in loadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
