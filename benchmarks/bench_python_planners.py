"""This package's Python planners on slope15: success rate and median time over seeds, per mass.

pySST, pyPDST, pySyclopRRT and pySyclopEST (the ``ob.Planner`` subclasses the registry falls back
to because the ompl 2.0.1 wheel cannot build or guide the native classes), with native RRT for
reference, on the paper's Section 4.3 problem: ``terrains/slope15`` (15 deg ramp), start (10, 3)
facing +y, goal (10, 17) within 0.5 m, alpha = 0.7, at 50 kg (the paper's rover) and 80 kg.

Each run builds the problem exactly as :func:`ompl_slip.plan` does (``build_setup`` and the
registry's planner, goal bias from ``PlanningOptions``) and stops at the first exact solution or
the time limit (OMPL's exact-solution condition or'ed with the timer), so the optimising SST
reports its first solution time. The Python planners run in this process (their generators are
seeded per planner, so seed k gives the same run whatever ran before); native RRT runs in a fresh
spawned process per seed (OMPL's generator can be seeded once per process). Runs are interleaved
(for each seed, every planner), so a change of machine load hits every planner alike. Every exact
solution is re-simulated (``PlanResult.verify``).

Reported per planner and mass: solved/runs, median and max wall time of solve (unsolved runs count
as infinitely slow), median CPU time of the solving thread (steadier than wall time on a shared
machine), median iterations and path duration, and the 1-minute load average over the runs.

Usage::

    python benchmarks/bench_python_planners.py                       # 20 seeds, 50 and 80 kg, 10 s
    python benchmarks/bench_python_planners.py --planners pyPDST --masses 50 --seeds 5
    python benchmarks/bench_python_planners.py --published           # the papers' settings
    python benchmarks/bench_python_planners.py --set pySST.selection_radius=0.1 pySST.pruning_radius=0.05

``--published`` builds each Python planner with its ``PUBLISHED`` settings (the algorithm as
published: SST keeps only wholly valid motions, one random control per expansion, PDST selects
only through its priority queue), for before/after comparisons. ``--set NAME.param=value`` calls
the planner's ``set<Param>`` (``selection_radius`` -> ``setSelectionRadius``) after the registry
built it.
"""

from __future__ import annotations

import argparse
import ast
import gc
import math
import multiprocessing
import sys
import time

from _common import fmt, loadavg, machine, median, print_machine, table, write_json

#: benchmark name -> registry name
PLANNERS = {"pySST": "SST", "pyPDST": "PDST", "pySyclopRRT": "SyclopRRT", "pySyclopEST": "SyclopEST",
            "RRT": "RRT"}


def _setter(param: str) -> str:
    return "set" + "".join(w.capitalize() for w in param.split("_"))


def one_run(task: dict) -> dict:
    """One seeded run; returns plain numbers."""
    from ompl import base as ob
    from ompl import util as ou

    from ompl_slip import RiskModel, Rover, SlipModel
    from ompl_slip.ompl.planning import seeding
    from ompl_slip.ompl.planning.solve import build_setup, path_arrays
    from ompl_slip.ompl.planners.python_planner import PythonControlPlanner
    from ompl_slip.ompl.planning.registry import build_planner
    from ompl_slip.planning.problem import Problem

    ou.setLogLevel(ou.LOG_WARN)
    name, seed = task["name"], task["seed"]
    registry_name = PLANNERS[name]
    native = task["native"]
    if native:
        seeding.seed_ompl(seed)
        seeding.mark_used()
    problem = Problem(task["terrain"], task["start"], task["goal"], task["tolerance"], rover=Rover(mass=task["mass"]),
                      slip_model=SlipModel(), risk=RiskModel(alpha=task["alpha"]))
    options = problem.options
    setup = build_setup(problem, seed)
    ss, si = setup.ss, setup.si
    pl, impl = build_planner(registry_name, si, setup.context(seed))
    if hasattr(pl, "setGoalBias"):
        pl.setGoalBias(options.goal_bias)   # as plan() does
    settings = {}
    if isinstance(pl, PythonControlPlanner):
        if task["published"]:
            settings.update(getattr(type(pl), "PUBLISHED", {}))
        settings.update(task["set"].get(name, {}))
        for param, value in settings.items():
            getattr(pl, _setter(param))(value)
    ss.setPlanner(pl)
    ss.setup()
    pdef = ss.getProblemDefinition()
    ptc = ob.plannerOrTerminationCondition(ob.timedPlannerTerminationCondition(task["time_limit"]),
                                           ob.exactSolnPlannerTerminationCondition(pdef))
    t0, c0 = time.perf_counter(), time.thread_time()
    ss.solve(ptc)
    wall = time.perf_counter() - t0
    cpu = time.thread_time() - c0
    exact = bool(pdef.hasExactSolution())
    out = {"name": name, "ran": pl.getName(), "implementation": impl, "seed": seed, "mass": task["mass"],
           "exact": exact, "time": wall, "cpu": cpu, "settings": settings,
           "iterations": getattr(pl, "last_iterations", None), "duration": math.nan, "verified": None}
    if exact:
        states, controls, durations = path_arrays(ss.getSolutionPath())
        out.update(duration=float(durations.sum()),
                   verified=bool(problem.verify(states, controls, durations).passed))
    del ptc, pdef, pl, ss, si, setup
    gc.collect()
    return out


def _parse_set(items: list[str]) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for item in items:
        try:
            key, raw = item.split("=", 1)
            name, param = key.split(".", 1)
        except ValueError:
            raise SystemExit(f"--set: expected NAME.param=value, got {item!r}") from None
        if name not in PLANNERS or name == "RRT":
            raise SystemExit(f"--set: {name!r} is not one of {', '.join(p for p in PLANNERS if p != 'RRT')}")
        try:
            value = ast.literal_eval(raw)
        except (ValueError, SyntaxError):
            value = raw   # a bare string, e.g. propagation=whole
        out.setdefault(name, {})[param] = value
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--planners", nargs="+", default=list(PLANNERS), choices=list(PLANNERS))
    parser.add_argument("--masses", nargs="+", type=float, default=[50.0, 80.0], help="kg (default 50 80)")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--time", type=float, default=10.0, help="time limit per run, s (default 10)")
    parser.add_argument("--alpha", type=float, default=0.7)
    parser.add_argument("--published", action="store_true",
                        help="build the Python planners with their PUBLISHED settings (the papers' algorithms)")
    parser.add_argument("--set", nargs="+", default=[], metavar="NAME.param=value",
                        help="override a Python planner's parameter after the registry built it")
    parser.add_argument("--json", nargs="?", const="", default=None, metavar="PATH",
                        help="also write the results (default benchmarks/results/bench_python_planners.json)")
    args = parser.parse_args(argv)
    overrides = _parse_set(args.set)

    from ompl_slip.terrain.scenarios import load_scenario

    info = machine()
    print_machine(info)
    sc = load_scenario("slope15")
    terrain = sc.terrain()
    start = (sc.start[0], sc.start[1], math.radians(sc.start[2]))
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    print(f"slope15: start {sc.start[0]:g} {sc.start[1]:g} {sc.start[2]:g} deg, goal {sc.goal[0]:g} "
          f"{sc.goal[1]:g} (tolerance {sc.goal_tolerance:g} m), alpha {args.alpha:g}; seeds "
          f"{seeds[0]}..{seeds[-1]}, {args.time:g} s limit; settings: "
          f"{'published' if args.published else 'package defaults'}"
          f"{'; overrides ' + str(overrides) if overrides else ''}\n", flush=True)
    base = {"terrain": terrain, "start": start, "goal": sc.goal, "tolerance": sc.goal_tolerance,
            "alpha": args.alpha, "time_limit": args.time, "published": args.published, "set": overrides}
    ctx = multiprocessing.get_context("spawn")
    results: dict[tuple[str, float], list[dict]] = {}
    loads: dict[tuple[str, float], list[float]] = {}
    with ctx.Pool(1, maxtasksperchild=1) as pool:
        for mass in args.masses:
            for seed in seeds:
                for name in args.planners:
                    task = dict(base, name=name, seed=seed, mass=mass, native=PLANNERS[name] == "RRT")
                    load = loadavg()[0]
                    r = pool.apply(one_run, (task,)) if task["native"] else one_run(task)
                    results.setdefault((name, mass), []).append(r)
                    loads.setdefault((name, mass), []).append(load)
                    print(f"{mass:4g} kg {name:<12} seed {seed:>3}: {'exact' if r['exact'] else 'none '} "
                          f"{r['time']:7.3f} s (CPU {r['cpu']:6.3f} s) it {r['iterations'] or '-':>6}  "
                          f"duration {fmt(r['duration'], '.1f'):>6} s  verified {r['verified']}  "
                          f"load {load:.2f}", flush=True)
    rows = []
    for (name, mass), rs in results.items():
        ok = [r for r in rs if r["exact"]]
        rows.append({
            "planner": name, "ran": rs[0]["ran"], "implementation": rs[0]["implementation"], "mass": mass,
            "runs": len(rs), "solved": len(ok),
            "median_time": median([r["time"] if r["exact"] else math.inf for r in rs]),
            "max_time": max(r["time"] for r in ok) if ok else math.nan,
            "median_cpu": median([r["cpu"] if r["exact"] else math.inf for r in rs]),
            "median_iterations": median([r["iterations"] for r in ok if r["iterations"] is not None]),
            "median_duration": median([r["duration"] for r in ok]),
            "verified": sum(1 for r in ok if r["verified"]),
            "load1": (min(loads[(name, mass)]), max(loads[(name, mass)])),
            "settings": rs[0]["settings"], "runs_detail": rs})
    print()
    print(table(("planner", "kg", "solved", "t med [s]", "t max [s]", "CPU med [s]", "iterations med",
                 "duration med [s]", "verified", "load"),
                [(r["planner"], f"{r['mass']:g}", f"{r['solved']}/{r['runs']}", fmt(r["median_time"], ".2f"),
                  fmt(r["max_time"], ".2f"), fmt(r["median_cpu"], ".2f"), fmt(r["median_iterations"], ".0f"),
                  fmt(r["median_duration"], ".1f"), f"{r['verified']}/{r['solved']}",
                  f"{r['load1'][0]:.1f}-{r['load1'][1]:.1f}") for r in rows]))
    print("t: wall time of solve to the first exact solution; CPU: the solving thread's CPU time; "
          "medians count unsolved runs as inf; load: 1-minute load average before the runs "
          f"({info['nproc']} CPUs)")
    end = loadavg()
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in end)}")
    if args.json is not None:
        path = write_json("bench_python_planners", args.json, {
            "machine": info, "loadavg_end": end, "start": start, "goal": sc.goal, "alpha": args.alpha,
            "time_limit": args.time, "seeds": seeds, "published": args.published, "set": overrides,
            "rows": rows})
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
