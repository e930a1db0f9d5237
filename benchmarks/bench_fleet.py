"""A fleet of cargo rovers crossing a DEM-like site (issue 35): planning time, makespan, success.

The site: a 40 m x 40 m real-DEM-like mesh (:func:`ompl_slip.terrain.synthetic.dem_site`, 0.5 m posts,
randomly triangulated, steepest slope 18 deg, seed 7), planned at 0.1 m. ``n`` rovers (30 kg), half
crossing west -> east, half south -> north on evenly spaced rows and columns (every route crosses
every route of the other half), each shuttling 30 kg across and returning empty; separation 1.5 m,
goal tolerance 0.5 m, alpha 0.7. For each fleet size and seed: :func:`ompl_slip.fleet.plan_fleet`
(each leg alone with RRT + the optimiser, then the prioritised stop-and-go schedule), then
:func:`ompl_slip.fleet.verify_fleet` at 0.1 s. Reports the wall time of both stages, the
makespan over the longest rover's chain of legs alone and of lower bounds, waits, re-orderings,
and whether every leg passed re-simulation and the separation held.

Usage: ``python benchmarks/bench_fleet.py [--rovers 2 4 8 16] [--seeds 0 1] [--time 3]
[--optimize 5] [--workers 2] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import loadavg, machine, print_machine, table, write_json  # noqa: E402

SITE = dict(width=40.0, height=40.0, post=0.5, max_slope_deg=18.0, seed=7)


def crossing_spec(n: int) -> dict:
    """The fleet spec (without the terrain) of ``n`` crossing rovers: :func:`ompl_slip.fleet.campaign.crossing_fleet`."""
    from ompl_slip.fleet.campaign import crossing_fleet

    return {**crossing_fleet(n, size=40.0, margin=4.0), "separation": 1.5, "goal_tolerance": 0.5, "alpha": 0.7}


def run_one(terrain, n: int, seed: int, time_limit: float, optimize: float, workers: int) -> dict:
    from ompl_slip.errors import OmplSlipError
    from ompl_slip.fleet import fleet_spec_from_dict, plan_fleet, verify_fleet

    doc = {**crossing_spec(n), "seed": seed, "time_limit": time_limit, "optimize": optimize}
    spec = fleet_spec_from_dict(doc, terrain=terrain)
    load0 = loadavg()[0]
    w0 = time.perf_counter()
    try:
        fleet = plan_fleet(spec, workers=workers)
    except OmplSlipError as exc:
        return dict(rovers=n, seed=seed, solved=False, error=str(exc), wall_s=time.perf_counter() - w0,
                    load_before=load0, load_after=loadavg()[0])
    wall = time.perf_counter() - w0
    ver = verify_fleet(fleet)
    s = fleet.summary()
    return dict(rovers=n, seed=seed, solved=ver.passed, wall_s=wall, alone_s=fleet.stats["alone_s"],
                coordinate_s=fleet.stats["coordinate_s"], reorders=fleet.stats["reorders"],
                replans=fleet.stats["replans"], replan_s=fleet.stats["replan_s"],
                makespan_s=s["makespan_s"], longest_alone_s=s["longest_chain_alone_s"],
                longest_bound_s=s["longest_chain_bound_s"], over_alone=s["makespan_over_alone"],
                over_bound=s["makespan_over_bound"], kg_per_hour=s["kg_per_hour"],
                max_wait_s=max(s["waiting_s"].values()), total_wait_s=s["total_waiting_s"],
                legs_passed=ver.legs_passed, legs=ver.legs, min_sep_m=ver.min_separation_m,
                max_rho=max(ver.max_rho_s, ver.max_rho_beta),
                leg_alone_s=[leg.alone_s for r in fleet.rovers for leg in r.legs],
                load_before=load0, load_after=loadavg()[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rovers", type=int, nargs="+", default=[2, 4, 8])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--time", type=float, default=3.0, help="time limit of each leg's planner, s")
    ap.add_argument("--optimize", type=float, default=5.0, help="optimiser budget of each leg, s")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    from ompl_slip import Terrain
    from ompl_slip.terrain.synthetic import dem_site

    info = machine()
    print_machine(info)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "dem40.ply"
        dem_site(**SITE).export(path)
        terrain = Terrain.load(path)
    rows = []
    for n in args.rovers:
        for seed in args.seeds:
            r = run_one(terrain, n, seed, args.time, args.optimize, args.workers)
            rows.append(r)
            print({k: v for k, v in r.items() if k != "leg_alone_s"}, flush=True)
    print(table(["rovers", "seed", "solved", "wall s", "alone s", "sched s", "reorders", "makespan s",
                 "/ alone", "/ bound", "min sep m", "load"],
                [[r["rovers"], r["seed"], r["solved"], f"{r['wall_s']:.0f}", f"{r.get('alone_s', 0):.0f}",
                  f"{r.get('coordinate_s', 0):.1f}", r.get("reorders", "-"), f"{r.get('makespan_s', 0):.1f}",
                  f"{r.get('over_alone', 0):.3f}", f"{r.get('over_bound', 0):.3f}", f"{r.get('min_sep_m', 0):.3f}",
                  f"{r['load_before']:.1f}-{r['load_after']:.1f}"] for r in rows]))
    write_json("bench_fleet", args.json, {"machine": info, "site": SITE, "time_limit": args.time,
                                          "optimize": args.optimize, "workers": args.workers, "rows": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
