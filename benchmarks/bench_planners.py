"""Benchmark the planners: success rate and time to the first exact solution over 20 seeds.

The issue-4 problem by default: ``terrains/slope15`` (15 deg ramp), start (10, 3) facing +y,
goal (10, 17) within 0.5 m, alpha = 0.7, 50 kg, the ideal propagator, a 10 s limit per run.

Each (planner, seed) runs in a fresh spawned process, because OMPL's generator can be seeded
only once per process (``ompl_slip.ompl.planning.seeding``): seed k gives the same run on any machine
for native and Python planners alike, except where the time limit cuts it. A run stops at the
first exact solution (OMPL's ``exactSolnPlannerTerminationCondition`` or'ed with the time
limit), so optimising planners (SST) report their *first* solution time too; the time is
measured around ``solve`` only (process start, imports and problem set-up are not counted).
Every exact solution is re-simulated (``PlanResult.verify``) and its duration reported, with
``duration / bound``: the duration over the lower bound on any safe path's duration
(:func:`ompl_slip.safety.lower_bound.lower_bound`). ``--control safe_speed`` runs the planners with the
speed-following control space (``PlanningOptions.control``); ``--cpu`` stops each run on its
thread's CPU time instead of wall time (fairer on a shared, loaded machine).

Targets (issue 4): RRT median time to the first exact solution < 1 s over 20 seeds, and all 20
solved within 10 s.

Usage: ``python benchmarks/bench_planners.py [--planners RRT SST ...] [--seeds 20]
[--time 10] [--cpu] [--scenario slope15] [--control wheels] [--jobs 1] [--json [PATH]]``. Keep ``--jobs 1`` for timing
on a shared machine (parallel runs compete for the cores).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import time

from _common import fmt, loadavg, machine, median, print_machine, table, write_json

TARGET_MEDIAN_S = 1.0


def one_run(task: dict) -> dict:
    """One seeded run in this (fresh) process; returns plain numbers."""
    t_start = time.perf_counter()
    from ompl import base as ob
    from ompl import util as ou

    from ompl_slip import RiskModel, Rover, SlipModel
    from ompl_slip.ompl.planning import seeding
    from ompl_slip.ompl.planning.solve import build_setup, solution_arrays
    from ompl_slip.ompl.planning.registry import build_planner
    from ompl_slip.planning.problem import PlanningOptions, Problem

    ou.setLogLevel(ou.LOG_WARN)
    seed, planner = task["seed"], task["planner"]
    seeded = seeding.seed_ompl(seed)
    seeding.mark_used()
    problem = Problem(task["terrain"], task["start"], task["goal"], task["tolerance"], rover=Rover(mass=task["mass"]),
                      slip_model=SlipModel(), risk=RiskModel(alpha=task["alpha"]),
                      options=PlanningOptions(control=task["control"]))
    options = problem.options
    try:
        setup = build_setup(problem, seed)
        ss, si = setup.ss, setup.si
        pl, impl = build_planner(planner, si, setup.context(seed))
    except Exception as exc:  # noqa: BLE001 - a planner that cannot be built is reported, not fatal
        return {"planner": planner, "seed": seed, "error": f"{type(exc).__name__}: {exc}"}
    if hasattr(pl, "setGoalBias"):
        pl.setGoalBias(options.goal_bias)
    ss.setPlanner(pl)
    ss.setup()
    pdef = ss.getProblemDefinition()
    u_start = time.thread_time()
    limit = task["time_limit"]
    clock = (ob.PlannerTerminationCondition(lambda: time.thread_time() - u_start > limit) if task["cpu"]
             else ob.timedPlannerTerminationCondition(limit))
    ptc = ob.plannerOrTerminationCondition(clock, ob.exactSolnPlannerTerminationCondition(pdef))
    overhead = time.perf_counter() - t_start
    t0, u0 = time.perf_counter(), time.thread_time()
    ss.solve(ptc)
    solve_time = time.perf_counter() - t0
    cpu_time = time.thread_time() - u0
    exact = bool(pdef.hasExactSolution())
    out = {"planner": planner, "ran": pl.getName(), "implementation": impl, "seed": seed,
           "seeded": seeded, "exact": exact, "time": solve_time, "cpu": cpu_time, "setup_s": overhead,
           "duration": math.nan, "verified": None, "max_rho_s": math.nan, "max_rho_beta": math.nan,
           "ratio": math.nan}
    if exact:
        states, controls, durations = solution_arrays(setup, ss.getSolutionPath())
        ver = problem.verify(states, controls, durations)
        out.update(duration=float(durations.sum()), verified=bool(ver.passed), max_rho_s=ver.max_rho_s,
                   max_rho_beta=ver.max_rho_beta, ratio=float(durations.sum()) / task["bound"])
    del ptc, clock, pdef, pl, ss, si, setup
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--planners", nargs="+", default=None, help="default: every registry planner")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--time", type=float, default=10.0, help="time limit per run, s (default 10)")
    parser.add_argument("--scenario", default="slope15")
    parser.add_argument("--alpha", type=float, default=0.7)
    parser.add_argument("--mass", type=float, default=50.0)
    parser.add_argument("--jobs", type=int, default=1, help="parallel worker processes (default 1)")
    parser.add_argument("--control", default="wheels", choices=("wheels", "safe_speed"),
                        help="control mode (PlanningOptions.control; default the paper's wheel speeds)")
    parser.add_argument("--cpu", action="store_true",
                        help="the time limit counts the run's thread CPU time, not wall time")
    parser.add_argument("--json", nargs="?", const="", default=None, metavar="PATH",
                        help="also write the results (default benchmarks/results/bench_planners.json)")
    args = parser.parse_args(argv)

    from ompl_slip.ompl.planning.registry import PLANNERS, planner_names
    from ompl_slip.terrain.scenarios import load_scenario

    info = machine()
    print_machine(info)
    sc = load_scenario(args.scenario)
    terrain = sc.terrain()
    start = (sc.start[0], sc.start[1], math.radians(sc.start[2]))
    planners = args.planners or list(planner_names())
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    print(f"scenario {sc.name}: start {sc.start[0]:g} {sc.start[1]:g} {sc.start[2]:g} deg, goal "
          f"{sc.goal[0]:g} {sc.goal[1]:g} (tolerance {sc.goal_tolerance:g} m), alpha {args.alpha:g}, "
          f"{args.mass:g} kg; seeds {seeds[0]}..{seeds[-1]}, {args.time:g} s limit, {args.jobs} job(s)\n",
          flush=True)
    from ompl_slip import RiskModel, Rover
    from ompl_slip.safety.lower_bound import lower_bound

    bound = lower_bound(terrain, start, sc.goal, sc.goal_tolerance, rover=Rover(mass=args.mass),
                        risk=RiskModel(alpha=args.alpha)).seconds
    print(f"lower bound on any safe path's duration: {bound:.1f} s (ompl_slip.safety.lower_bound); control "
          f"mode {args.control}; {'CPU' if args.cpu else 'wall'}-time limit\n", flush=True)
    base = {"terrain": terrain, "start": start, "goal": sc.goal, "tolerance": sc.goal_tolerance,
            "alpha": args.alpha, "mass": args.mass, "time_limit": args.time,
            "bound": bound, "control": args.control, "cpu": args.cpu}
    ctx = multiprocessing.get_context("spawn")
    results: dict[str, list[dict]] = {p: [] for p in planners}
    loads: dict[str, list[float]] = {}
    with ctx.Pool(args.jobs, maxtasksperchild=1) as pool:
        for planner in planners:
            loads[planner] = [loadavg()[0]]
            tasks = [dict(base, planner=planner, seed=s) for s in seeds]
            for r in pool.imap(one_run, tasks):
                results[planner].append(r)
                if "error" in r:
                    print(f"{planner:<10} seed {r['seed']:>3}: {r['error']}", flush=True)
                    break
                print(f"{planner:<10} seed {r['seed']:>3}: {'exact' if r['exact'] else 'none '} "
                      f"{r['time']:7.3f} s (CPU {r['cpu']:.3f} s)  duration {fmt(r['duration'], '.1f'):>6} s  "
                      f"verified {r['verified']}", flush=True)
            loads[planner].append(loadavg()[0])
    rows = []
    for planner in planners:
        rs = [r for r in results[planner] if "error" not in r]
        if not rs:
            rows.append({"planner": planner, "error": results[planner][0]["error"] if results[planner] else "no runs"})
            continue
        ok = [r for r in rs if r["exact"]]
        rows.append({
            "planner": planner, "ran": rs[0]["ran"], "implementation": rs[0]["implementation"],
            "optimizing": PLANNERS[planner].optimizing, "runs": len(rs), "solved": len(ok),
            "median_time": median([r["time"] for r in ok]) if len(ok) == len(rs) else
            median([r["time"] if r["exact"] else math.inf for r in rs]),
            "max_time": max(r["time"] for r in ok) if ok else math.nan,
            "median_cpu": median([r["cpu"] for r in ok]) if len(ok) == len(rs) else
            median([r["cpu"] if r["exact"] else math.inf for r in rs]),
            "median_duration": median([r["duration"] for r in ok]),
            "median_ratio": median([r["ratio"] for r in ok]),
            "verified": sum(1 for r in ok if r["verified"]), "all_seeded": all(r["seeded"] for r in rs),
            "load1": loads[planner], "runs_detail": rs})
    print()
    print(table(("planner", "ran", "solved", "t_first med [s]", "t_first max [s]", "CPU med [s]",
                 "duration med [s]", "duration / bound", "verified", "load"),
                [(r["planner"], f"{r['ran']} ({r['implementation']})", f"{r['solved']}/{r['runs']}",
                  fmt(r["median_time"], ".3f"), fmt(r["max_time"], ".3f"), fmt(r["median_cpu"], ".3f"),
                  fmt(r["median_duration"], ".1f"), fmt(r["median_ratio"], ".2f"),
                  f"{r['verified']}/{r['solved']}", f"{r['load1'][0]:.1f}-{r['load1'][1]:.1f}")
                 for r in rows if "error" not in r]))
    print("t_first: wall time of solve; CPU: this thread's CPU time (steadier on a shared machine); "
          "medians count unsolved runs as infinitely slow (inf)")
    for r in rows:
        if "error" in r:
            print(f"{r['planner']}: cannot run: {r['error']}")
    rrt = next((r for r in rows if r["planner"] == "RRT" and "error" not in r), None)
    if rrt is not None:
        print(f"\nissue 4 targets, RRT: median {rrt['median_time']:.3f} s (target < {TARGET_MEDIAN_S:g} s: "
              f"{'met' if rrt['median_time'] < TARGET_MEDIAN_S else 'MISSED'}); solved {rrt['solved']}/"
              f"{rrt['runs']} within {args.time:g} s (target all: "
              f"{'met' if rrt['solved'] == rrt['runs'] else 'MISSED'})")
    end = loadavg()
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in end)}")
    if args.json is not None:
        path = write_json("bench_planners", args.json, {
            "machine": info, "loadavg_end": end, "scenario": sc.name, "start": start, "goal": sc.goal,
            "alpha": args.alpha, "mass": args.mass, "time_limit": args.time, "seeds": seeds, "rows": rows,
            "control": args.control, "cpu_limit": args.cpu, "lower_bound_s": bound})
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
