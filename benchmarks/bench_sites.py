"""Big sites, many plans (issue 23): what the user waits for beyond the planner on a real site.

The site is a generated real-DEM-like mesh (:func:`ompl_slip.terrain.synthetic.dem_site`: 0.5 m posts,
randomly triangulated, steepest slope 18 deg) of ``--size`` metres, planned at 0.1 m: the default
201 m x 171.5 m is 276k faces and 3.4 M cells, the size of the site the issue measured. Start
(10, 10, 45 deg), goal (190, 160) within 0.5 m (scaled with --size), 50 kg, alpha 0.7.

Arms (each in a fresh process, one after the other):

- ``bound``: :func:`ompl_slip.safety.lower_bound.lower_bound` on the site, cold and again (the cache),
  CPU and wall seconds, microseconds per cell, the certificate that won, the search's block; and
  on every shipped scenario the bound with the default search against a search cell by cell
  (the "fine" bound), which must agree within 2 %;
- ``cli``: ``ompl-slip plan --terrain site.ply ... --time 10 --output plan.json`` as a user
  runs it, total wall time against the terrain's load time plus the planning budget;
- ``campaign``: ``ompl-slip campaign`` of ``--runs`` seeds on the site with ``--time 5
  --optimize 10`` on Dask's 2 workers; its overhead is the wall time minus the runs' budgets
  (time limit + optimisation) divided by the workers, over that, and the rows' median
  ``duration / bound``;
- ``twice``: ``plan(..., optimize=5, seed=1)`` twice in one process: the second runs in a fresh
  worker (OMPL's generator is seeded once per process) and must give the same planner's path
  (the optimiser's own result depends on how much it gets done in its budget); its wall time
  over the first's.

Usage: ``python benchmarks/bench_sites.py [--size W H] [--arms bound cli twice campaign]
[--runs N] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import loadavg, machine, print_machine, table, write_json  # noqa: E402

CHILD_BOUND = r"""
import json, math, sys, time
from ompl_slip import Terrain, Rover, RiskModel
from ompl_slip.safety.lower_bound import lower_bound
from ompl_slip.terrain.scenarios import load_scenario, scenario_names
t0 = time.perf_counter(); terrain = Terrain.from_mesh(sys.argv[1]); load = time.perf_counter() - t0
start, goal = json.loads(sys.argv[2]), json.loads(sys.argv[3])
kw = dict(rover=Rover(mass=50.0), risk=RiskModel(alpha=0.7))
c0, w0 = time.process_time(), time.perf_counter()
b = lower_bound(terrain, start, goal, 0.5, **kw)
cpu, wall = time.process_time() - c0, time.perf_counter() - w0
w1 = time.perf_counter(); again = lower_bound(terrain, start, goal, 0.5, **kw); cached = time.perf_counter() - w1
shipped = {}
for name in scenario_names():
    sc = load_scenario(name); t = sc.terrain()
    for mass in (50.0, 80.0):
        d = lower_bound(t, sc.start, sc.goal, sc.goal_tolerance, rover=Rover(mass=mass)).seconds
        f = lower_bound(t, sc.start, sc.goal, sc.goal_tolerance, rover=Rover(mass=mass),
                        search_cells=10**9).seconds
        shipped[f"{name} {mass:g} kg"] = (d, f)
print(json.dumps(dict(cells=terrain.shape[0] * terrain.shape[1], load_s=load, cpu_s=cpu, wall_s=wall,
                      seconds=b.seconds, method=b.method, block=b.search_block, cached_s=cached,
                      same=again is b, shipped=shipped)))
"""

CHILD_TWICE = r"""
import json, sys, time
import numpy as np
from ompl_slip import plan, Problem, Terrain, Rover, RiskModel
t0 = time.perf_counter(); terrain = Terrain.from_mesh(sys.argv[1]); load = time.perf_counter() - t0
start, goal = json.loads(sys.argv[2]), json.loads(sys.argv[3])
p = Problem(terrain=terrain, start=start, goal=goal, rover=Rover(mass=50.0), risk=RiskModel(alpha=0.7))
out = []
for k in range(2):
    w = time.perf_counter(); r = plan(p, time_limit=10, optimize=5, seed=1); w = time.perf_counter() - w
    out.append(dict(wall_s=w, solved=r.solved, duration=r.duration, ratio=r.duration_ratio,
                    planned=r.optimization.get("duration_before_s")))
print(json.dumps(dict(load_s=load, first_s=out[0]["wall_s"], second_s=out[1]["wall_s"],
                      same_path=out[0]["planned"] == out[1]["planned"], solved=[o["solved"] for o in out],
                      ratio=out[1]["ratio"])))
"""


def _child(code: str, *args: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(proc.stderr[-3000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=float, nargs=2, default=(201.0, 171.5), metavar=("W", "H"))
    ap.add_argument("--arms", nargs="+", default=["bound", "cli", "twice"],
                    choices=["bound", "cli", "twice", "campaign"])
    ap.add_argument("--runs", type=int, default=20, help="seeds of the campaign arm (default 20)")
    ap.add_argument("--json", nargs="?", const="", default=None, metavar="PATH")
    args = ap.parse_args()
    info = machine()
    print_machine(info)
    from ompl_slip.terrain.synthetic import dem_site

    w, h = args.size
    start = [10.0, 10.0, 0.785398]
    goal = [w - 11.0, h - 11.5]
    doc: dict = {"machine": info, "size_m": [w, h]}
    with tempfile.TemporaryDirectory() as tmp:
        site = Path(tmp) / "site.ply"
        mesh = dem_site(w, h)
        mesh.export(site)
        print(f"site {w:g} m x {h:g} m: {len(mesh.faces)} faces; start {start[:2]}, goal {goal}", flush=True)
        sg = (json.dumps(start), json.dumps(goal))
        if "bound" in args.arms:
            b = _child(CHILD_BOUND, str(site), *sg)
            doc["bound"] = b
            print(f"\nlower bound on {b['cells'] / 1e6:.2f} M cells (load {b['load_s']:.1f} s): "
                  f"{b['cpu_s']:.2f} s CPU, {b['wall_s']:.2f} s wall = {1e6 * b['cpu_s'] / b['cells']:.2f} us/cell; "
                  f"{b['seconds']:.1f} s ({b['method']}), search over {b['block']} x {b['block']} blocks; "
                  f"again: {b['cached_s'] * 1e3:.2f} ms (cached: {b['same']})")
            rows = [[k, f"{d:.3f}", f"{f:.3f}", f"{d / f:.5f}"] for k, (d, f) in b["shipped"].items()]
            print(table(["shipped scenario", "bound s", "fine bound s", "ratio"], rows))
        if "cli" in args.arms:
            out = Path(tmp) / "plan.json"
            t0 = time.perf_counter()
            proc = subprocess.run(["ompl-slip", "plan", "--terrain", str(site), "--start", str(start[0]),
                                   str(start[1]), "45", "--goal", *map(str, goal), "--time", "10",
                                   "--output", str(out)], capture_output=True, text=True)
            total = time.perf_counter() - t0
            doc["cli"] = dict(total_s=total, rc=proc.returncode, stdout=proc.stdout)
            print(f"\nompl-slip plan (--time 10): {total:.1f} s in all, exit {proc.returncode}")
            print("".join(f"  {line}\n" for line in proc.stdout.splitlines() if "time" in line or "bound" in line))
        if "twice" in args.arms:
            t = _child(CHILD_TWICE, str(site), *sg)
            doc["twice"] = t
            print(f"\nplan(optimize=5, seed=1) twice in one process: first {t['first_s']:.2f} s, second "
                  f"(fresh worker) {t['second_s']:.2f} s = {t['second_s'] / t['first_s']:.2f}x; same planner's path: "
                  f"{t['same_path']}; solved {t['solved']}; duration / bound {t['ratio']:.3f}")
        if "campaign" in args.arms:
            spec = Path(tmp) / "campaign.json"
            spec.write_text(json.dumps({"terrains": [{"name": "site", "file": str(site), "start": [start[0], start[1], 45],
                                                       "goal": goal}], "seeds": args.runs,
                                        "time_limit": 5, "optimize": 10}))
            table_csv = Path(tmp) / "runs.csv"
            t0 = time.perf_counter()
            proc = subprocess.run(["ompl-slip", "campaign", str(spec), "-o", str(table_csv), "--workers", "2",
                                   "--no-progress"], capture_output=True, text=True)
            wall = time.perf_counter() - t0
            import csv

            rows = list(csv.DictReader(open(table_csv))) if table_csv.exists() else []
            budget = args.runs * (5 + 10) / 2
            ratios = sorted(float(r["duration_ratio"]) for r in rows if r.get("duration_ratio"))
            doc["campaign"] = dict(wall_s=wall, rc=proc.returncode, budget_s=budget, rows=len(rows),
                                   median_ratio=ratios[len(ratios) // 2] if ratios else None,
                                   traceback="Traceback" in proc.stderr, run_time_s=[float(r["run_time_s"]) for r in rows])
            print(f"\ncampaign of {args.runs} runs (--time 5 --optimize 10, 2 workers): {wall:.0f} s, "
                  f"budgets / workers {budget:.0f} s: overhead {100 * (wall - budget) / budget:.0f} %; "
                  f"{len(rows)} rows, median duration / bound {doc['campaign']['median_ratio']}; exit "
                  f"{proc.returncode}; traceback on stderr: {doc['campaign']['traceback']}")
    doc["load_end"] = loadavg()
    print(f"\nload average at the end: {doc['load_end']}")
    if args.json is not None:
        print("wrote", write_json("bench_sites", args.json or None, doc))


if __name__ == "__main__":
    main()
