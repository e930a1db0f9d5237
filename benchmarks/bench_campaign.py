"""Runs per minute of a campaign: the local executor (today's sweep: threads, each waiting on a
fresh process per run) against an embedded Dask LocalCluster, at 1 and 2 workers.

The campaign: slope15 (start (10, 3) facing +y, goal (10, 17)), RRT, alpha 0.7, 50 kg, seeds
0..N-1 (default 8), 10 s time limit; every run plans in a fresh process (the seeding guarantee)
in every arm, so the arms differ only in how runs are dispatched. Reported per arm: wall time of
the runs (the cluster is started first and timed apart), runs per minute, the median per-run
wall time in its worker (fresh process + plan + re-simulation) and inside the fresh process
(plan + re-simulation: ``wall_time_s``, and its CPU time ``cpu_time_s``), and the load average.
Every arm must give the same paths (checked: identical path durations per seed).

    python benchmarks/bench_campaign.py                 # 8 seeds, arms local-1 local-2 dask-1 dask-2
    python benchmarks/bench_campaign.py --seeds 16 --json
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import loadavg, machine, median, print_machine, table, write_json  # noqa: E402

ARMS = ("local-1", "local-2", "dask-1", "dask-2")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=8, help="runs per arm (default 8)")
    p.add_argument("--time", type=float, default=10.0, help="time limit of one run [s]")
    p.add_argument("--arms", default=",".join(ARMS), help=f"comma-separated arms of {', '.join(ARMS)}")
    p.add_argument("--json", nargs="?", const="", default=None, metavar="PATH")
    args = p.parse_args(argv)
    logging.getLogger("distributed").setLevel(logging.WARNING)

    from ompl_slip.campaign import Campaign, Site, run_campaign
    from ompl_slip.campaign.engine import open_executor

    info = machine()
    print_machine(info)
    campaign = Campaign(sites=(Site("slope15", scenario="slope15"),), seeds=tuple(range(args.seeds)),
                        time_limit=args.time)
    rows, results, durations = [], {}, {}
    for arm in args.arms.split(","):
        kind, n = arm.split("-")
        load0 = loadavg()[0]
        t0 = time.perf_counter()
        ex = open_executor("dask" if kind == "dask" else "local", workers=int(n))
        startup = time.perf_counter() - t0
        try:
            res = run_campaign(campaign, executor=ex)
        finally:
            ex.close()
        load1 = loadavg()[0]
        runs = res.wall_time
        durations[arm] = [r["duration_s"] for r in res.rows]
        results[arm] = {"runs": len(res.rows), "startup_s": startup, "runs_wall_s": runs,
                        "runs_per_min": 60.0 * len(res.rows) / runs,
                        "runs_per_min_with_startup": 60.0 * len(res.rows) / (runs + startup),
                        "median_run_time_s": median([r["run_time_s"] for r in res.rows]),
                        "median_wall_in_process_s": median([r["wall_time_s"] for r in res.rows]),
                        "median_cpu_in_process_s": median([r["cpu_time_s"] for r in res.rows]),
                        "solved": sum(bool(r["solved"]) for r in res.rows), "load_start": load0,
                        "load_end": load1}
        x = results[arm]
        rows.append([arm, f"{x['startup_s']:.1f}", f"{x['runs_wall_s']:.1f}", f"{x['runs_per_min']:.1f}",
                     f"{x['runs_per_min_with_startup']:.1f}", f"{x['median_run_time_s']:.2f}",
                     f"{x['median_wall_in_process_s']:.2f}", f"{x['median_cpu_in_process_s']:.2f}",
                     f"{x['solved']}/{x['runs']}", f"{load0:.1f}-{load1:.1f}"])
        print(f"{arm}: {x['runs_per_min']:.1f} runs/min", file=sys.stderr, flush=True)
    same = len({tuple(d) for d in durations.values()}) == 1
    print()
    print(table(["arm", "startup [s]", "runs [s]", "runs/min", "runs/min incl. startup",
                 "run (worker) [s]", "plan (process) [s]", "CPU (process) [s]", "solved", "load 1m"], rows))
    print(f"\nsame path durations per seed in every arm: {same}")
    info["loadavg_end"] = " ".join(f"{v:.2f}" for v in loadavg())
    if args.json is not None:
        write_json("bench_campaign", args.json or None, {"machine": info, "seeds": args.seeds,
                                                         "time_limit": args.time, "arms": results,
                                                         "same_paths": same})
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
