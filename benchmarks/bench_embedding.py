"""OMPL's demo box on the paper's rover (issue 18): does the wrapped setup solve, and is it safe?

``examples/embed_in_ompl.py``'s unicycle case: OMPL's ``RigidBodyPlanningWithControls``
structure (unicycle controls v in [0, 0.3] m/s, omega in [-0.5, 0.5] rad/s, unchanged; an
explicit Euler ``propagate``; step 0.1 s) on ``slope15`` with the paper's rover (wheels 0 ..
1.786 rad/s, so the box's corners are out of its reach and ``checker.wrap`` drops them), for
each planner, mass and seed in a fresh process (OMPL's generator seeds once per process). Each
exact path is re-simulated in this process at the controls' real speeds on the mesh's faces
(:func:`ompl_slip.motion.path_verification.verify_path`); ``dropped`` is the share of wrapped steps the
rover could not make.

Target (issue 18): RRT solves slope15 within 30 s for seeds 1-10, every path safe.
The checks-per-second target (wrapped within 1.5x of the package's own setup) is
``bench_checks.py``'s ``wrapped`` arm.

Usage: ``python benchmarks/bench_embedding.py [--planners RRT KPIECE1 SST] [--masses 50 80]
[--seeds 10] [--time 30] [--json [PATH]]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from _common import fmt, loadavg, machine, median, print_machine, table, write_json

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "embed_in_ompl.py"
CHILD = r"""
import importlib.util, json, sys, time
from ompl import util as ou
from ompl_slip import Terrain
from ompl_slip.ompl.planning import seeding
path, seed, planner, limit, mass = sys.argv[1], int(sys.argv[2]), sys.argv[3], float(sys.argv[4]), float(sys.argv[5])
assert seeding.seed_ompl(seed)
seeding.mark_used()
ou.setLogLevel(ou.LOG_ERROR)
spec = importlib.util.spec_from_file_location("embed_in_ompl", path)
ex = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ex)
c0 = time.process_time()
out = ex.unicycle_setup(Terrain.load(ex.TERRAIN), planner, limit, rover=ex.UNICYCLE_ROVER.with_mass(mass), seed=seed)
out["cpu"] = time.process_time() - c0
print("RESULT " + json.dumps(out))
"""


def run(planner: str, seed: int, limit: float, mass: float) -> dict:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CHILD, str(EXAMPLE), str(seed), planner, str(limit), str(mass)],
                          capture_output=True, text=True, timeout=20 * limit + 120, check=False)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        return {"exact": False, "error": proc.stderr[-500:], "wall": time.perf_counter() - t0}
    out = json.loads(lines[-1][len("RESULT "):])
    out["wall"] = time.perf_counter() - t0
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--planners", nargs="+", default=["RRT", "KPIECE1"])
    parser.add_argument("--masses", nargs="+", type=float, default=[50.0, 80.0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--time", type=float, default=30.0)
    parser.add_argument("--json", nargs="?", const="", default=None, metavar="PATH")
    args = parser.parse_args(argv)

    import importlib.util

    from ompl_slip import Terrain
    from ompl_slip.motion.path_verification import verify_path

    spec = importlib.util.spec_from_file_location("embed_in_ompl", EXAMPLE)
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    terrain = Terrain.load(ex.TERRAIN)
    info = machine()
    print_machine(info)
    rows, doc = [], {"machine": info, "runs": []}
    for planner in args.planners:
        for mass in args.masses:
            load0 = loadavg()[0]
            runs = []
            for seed in range(1, args.seeds + 1):
                out = run(planner, seed, args.time, mass)
                safe = False
                if out.get("exact"):
                    ver = verify_path(terrain, out["states"], out["controls"], out["durations"], control="unicycle",
                                      rover=ex.UNICYCLE_ROVER.with_mass(mass), goal=ex.GOAL)
                    safe = bool(ver.passed)
                    out["reverified"] = safe
                    out["max_rho"] = max(ver.max_rho_s, ver.max_rho_beta)
                dropped, steps = (int(v) for v in out.get("dropped", "0/0").split("/"))
                out["dropped_share"] = dropped / steps if steps else float("nan")
                runs.append(out)
                print(f"  {planner:<8} {mass:g} kg seed {seed:>2}: exact {out.get('exact')!s:<5} safe {safe!s:<5} "
                      f"duration {fmt(out.get('duration', float('nan')), '.1f'):>6} s "
                      f"({fmt(out.get('duration_over_bound', float('nan')), '.2f')}x)  dropped "
                      f"{100 * out['dropped_share']:.1f} %  cpu {fmt(out.get('cpu', float('nan')), '.1f')} s", flush=True)
                for key in ("states", "controls", "durations"):
                    out.pop(key, None)
                doc["runs"].append(dict(out, planner=planner, mass=mass, seed=seed))
            load1 = loadavg()[0]
            ok = [r for r in runs if r.get("exact") and r.get("reverified")]
            rows.append([planner, f"{mass:g}", f"{len(ok)}/{len(runs)}",
                         fmt(median([r["duration"] for r in ok]), ".1f"),
                         fmt(median([r["duration_over_bound"] for r in ok]), ".2f"),
                         fmt(max((r["max_rho"] for r in ok), default=float("nan")), ".4f"),
                         f"{100 * median([r['dropped_share'] for r in runs]):.1f} %",
                         fmt(median([r.get("cpu", float("nan")) for r in runs]), ".1f"),
                         f"{load0:.1f}-{load1:.1f}"])
    print()
    print(table(["planner", "kg", "exact+safe", "median s", "ratio", "max rho", "dropped", "cpu s", "load"], rows))
    if args.json is not None:
        print("wrote", write_json("bench_embedding", args.json, doc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
