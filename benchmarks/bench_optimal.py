"""Fast and safe (issue 9): planned path duration against the lower bound, per planner arm.

Arms (``--arms``):

- ``RRT+opt``: the paper's RRT to its first exact solution, then the path optimiser
  (:mod:`ompl_slip.planning.optimize`: re-timing, then seeded shortcuts) for the rest of the budget;
- ``RRTstar``: the registry's asymptotically optimal planner (OMPL's geometric RRT* with
  steered motions driven through the checker, :mod:`ompl_slip.ompl.planners.optimal`) for the budget;
- ``RRT``: the paper's RRT alone (the duration a user got before);
- ``SST``, ``KPIECE1``: those registry planners alone (SST optimises for the whole budget).

Cases (``--cases``): ``slope15`` at 50 kg (10 s budget), ``slope15@M`` at mass M kg (the Fig. 12a
claim: mean heading from the fall line on the ramp), ``rough``, ``crater``, ``cross_slope``
(30 s) and ``dem`` (30 s): a DEM-like 40 m x 40 m heightmap generated here (seeded spectral
noise, 1/f^2.2, 0.2 m cells, scaled to a steepest cell of 18 deg; corner to corner), standing in
for a real DEM patch (none ships with the package). Creases inside cells (issue 17,
:mod:`ompl_slip.terrain.synthetic`): ``rot30`` (slope15 rotated 30 deg, 10 s), ``offset`` (slope15's
creases 0.05 m off the cell edges, 10 s), ``demmesh`` (a 40 m DEM-like field as a mesh of 0.4 m
faces split along random diagonals, rasterised at 0.1 m, 30 s) and ``geotiff`` (the same kind of
field as a 0.5 m GeoTIFF, its posts' surface between them, 30 s).

Safety is judged on the source (``PlanResult.verify`` reads the mesh's faces or the DEM's
surface between posts); ``src>1`` counts the verification samples above 1 there, and for the
GeoTIFF also on both triangulations of its posts.

Each (arm, case, seed) runs in a fresh spawned process (OMPL's generator is seeded once per
process). The budget counts **CPU seconds** of that process (the machine is shared, its wall time
depends on the others' load): RRT's solve, then the optimiser with ``clock="cpu"`` for what is
left. RRTstar's limit is wall-clock (OMPL's termination condition), so its CPU share is reported.
Every path is re-simulated (``PlanResult.verify``); ``ratio`` is duration / the lower bound of
:func:`ompl_slip.safety.lower_bound.lower_bound` (one per case).

Targets (issue 9): slope15, 50 kg: median ratio <= 1.3 (<= 92 s) within 10 s, 20/20 solved and
verified; rough, crater, cross_slope, DEM: median ratio <= 1.5 within 30 s; mean psi on the ramp
< 15 deg at 60 and 80 kg, about 27-34 deg at 20-50 kg.

Usage::

    python benchmarks/bench_optimal.py                               # slope15, 20 seeds, RRT+opt
    python benchmarks/bench_optimal.py --cases rough crater cross_slope dem --seeds 5
    python benchmarks/bench_optimal.py --cases slope15@20 slope15@40 slope15@60 slope15@80 --seeds 5
    python benchmarks/bench_optimal.py --arms RRT+opt RRTstar RRT --seeds 5
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import time

import numpy as np

from _common import fmt, loadavg, machine, median, print_machine, table, write_json

BUDGET = {"slope15": 10.0, "rough": 30.0, "crater": 30.0, "cross_slope": 30.0, "dem": 30.0,
          "rot30": 10.0, "offset": 10.0, "demmesh": 30.0, "geotiff": 30.0}
TARGET = {"slope15": 1.3, "rough": 1.5, "crater": 1.5, "cross_slope": 1.5, "dem": 1.5,
          "rot30": 1.15, "offset": 1.15, "demmesh": 1.5, "geotiff": 1.5}
#: The DEM-like terrain: size (m), cell (m), spectral exponent, steepest cell (deg), seed.
DEM = dict(size=40.0, cell=0.2, beta=2.2, max_slope_deg=18.0, seed=2026)
#: The DEM-like mesh (``demmesh``, 0.4 m faces) and GeoTIFF (``geotiff``, 0.5 m posts).
DEM_MESH = dict(size=40.0, cell=0.4, seed=2026, diagonals=3)
GEOTIFF = dict(size=40.0, cell=0.5, seed=2027)


def dem_like_terrain():
    """The seeded DEM-like heightmap of the module docstring, as a Terrain."""
    from ompl_slip import Terrain
    from ompl_slip.terrain.synthetic import dem_like_heights

    n = round(DEM["size"] / DEM["cell"])
    z = dem_like_heights(n, DEM["cell"], beta=DEM["beta"], max_slope_deg=DEM["max_slope_deg"], seed=DEM["seed"])
    return Terrain.from_heightmap(z, DEM["cell"])


def crease_terrain(name: str):
    """The crease-crossing terrains of the module docstring: (terrain, start, goal)."""
    import tempfile

    from ompl_slip import Terrain
    from ompl_slip.terrain.synthetic import (dem_like_heights, offset_ramp, rotated_ramp, rotated_ramp_scenario,
                                     triangulated_mesh)

    if name == "rot30":
        start, goal = rotated_ramp_scenario(30.0)
        return Terrain.from_mesh(rotated_ramp(30.0), 0.1), start, goal
    if name == "offset":
        return Terrain.from_mesh(offset_ramp(0.05), 0.1), (10.0, 3.0, math.pi / 2), (10.0, 17.0)
    if name == "demmesh":
        n = round(DEM_MESH["size"] / DEM_MESH["cell"]) + 1
        z = dem_like_heights(n, DEM_MESH["cell"], max_slope_deg=DEM["max_slope_deg"], seed=DEM_MESH["seed"])
        mesh = triangulated_mesh(z, DEM_MESH["cell"], seed=DEM_MESH["diagonals"])
        s = DEM_MESH["size"]
        return Terrain.from_mesh(mesh, 0.1), (2.0, 2.0, math.pi / 4), (s - 2.0, s - 2.0)
    import rasterio
    from rasterio.transform import from_origin

    n = round(GEOTIFF["size"] / GEOTIFF["cell"])
    z = dem_like_heights(n, GEOTIFF["cell"], max_slope_deg=DEM["max_slope_deg"], seed=GEOTIFF["seed"])
    path = f"{tempfile.mkdtemp()}/site.tif"
    with rasterio.open(path, "w", driver="GTiff", width=n, height=n, count=1, dtype="float64",
                       transform=from_origin(0.0, GEOTIFF["size"], GEOTIFF["cell"], GEOTIFF["cell"])) as f:
        f.write(z[::-1], 1)
    s = GEOTIFF["size"]
    return Terrain.load(path), (2.0, 2.0, math.pi / 4), (s - 2.0, s - 2.0)


def source_exceedances(result) -> int:
    """Samples of the verification whose risk is >= 1 on the source, and for a DEM on either
    triangulation of its posts too."""
    from ompl_slip.terrain import raster
    from ompl_slip.ground import DemGround

    ver = result.verify()
    bad = round(ver.unsafe_fraction * ver.samples)
    terrain, p = result.problem.terrain, result.problem
    if not isinstance(terrain.ground, DemGround):
        return bad
    traj = result.trajectory()
    travel = np.where(traj.v >= 0.0, traj.yaw, traj.yaw + math.pi)
    for surface in ("lower", "upper"):
        gx, gy = terrain.ground.gradient_at(traj.x, traj.y, surface)
        n = raster.normals_from_gradient(np.stack([gx, gy], -1))
        gamma, psi = raster.slope_and_heading(raster.slope_from_normals(n), raster.azimuth_from_normals(n), travel)
        ok = np.isfinite(gamma) & np.asarray(p.slip_model.in_domain(np.nan_to_num(gamma)))
        rs, rb = p.risk.risks(*p.slip_model.slip(np.where(ok, gamma, 0.0), psi, traj.omega, p.rover.mass))
        bad = max(bad, int((~ok | (np.asarray(rs) >= 1.0) | (np.asarray(rb) >= 1.0)).sum()))
    return bad


def case_problem(case: str):
    """(name, terrain, start (x, y, yaw rad), goal, tolerance, mass) of a case."""
    from ompl_slip.terrain.scenarios import load_scenario

    name, _, mass = case.partition("@")
    mass = float(mass) if mass else 50.0
    if name in ("rot30", "offset", "demmesh", "geotiff"):
        terrain, start, goal = crease_terrain(name)
        return name, terrain, start, goal, 0.5, mass
    if name == "dem":
        s = DEM["size"]
        return name, dem_like_terrain(), (2.0, 2.0, math.pi / 4), (s - 2.0, s - 2.0), 0.5, mass
    sc = load_scenario(name)
    return name, sc.terrain(), (sc.start[0], sc.start[1], math.radians(sc.start[2])), tuple(sc.goal), \
        sc.goal_tolerance, mass


def one_run(task: dict) -> dict:
    """One seeded run in this (fresh) process; plain numbers back."""
    from ompl import util as ou

    from ompl_slip import Rover, plan
    from ompl_slip.ompl.planning import seeding
    from ompl_slip.ompl.planning.optimizing import optimize_result
    from ompl_slip.planning.optimize import OptimizeSettings
    try:
        from ompl_slip.motion.trajectory import RAMP_SLOPE
    except ImportError:  # before the one 1-degree ramp threshold lands
        RAMP_SLOPE = math.radians(1.0)

    ou.setLogLevel(ou.LOG_WARN)
    seeding.seed_ompl(task["seed"])
    arm, budget = task["arm"], task["budget"]
    c0, w0 = time.process_time(), time.perf_counter()
    planner = "RRT" if arm == "RRT+opt" else arm
    result = plan(task["terrain"], task["start"], task["goal"], planner, rover=Rover(mass=task["mass"]),
                  goal_tolerance=task["tolerance"], time_limit=budget, seed=task["seed"], isolate=False,
                  first_solution=True)   # the arms split the budget themselves
    out = {"arm": arm, "seed": task["seed"], "solved": bool(result.solved), "planned": result.duration,
           "solve_cpu": time.process_time() - c0, "retimed": math.nan, "attempts": 0}
    if result.solved and arm == "RRT+opt":
        left = max(0.0, budget - (time.process_time() - c0))
        result, stats = optimize_result(result, left, seed=task["seed"], settings=OptimizeSettings(clock="cpu"))
        out.update(retimed=stats.duration_retimed, attempts=stats.attempts)
    out.update(cpu=time.process_time() - c0, wall=time.perf_counter() - w0)
    if result.solved:
        ver = result.verify()
        traj = result.trajectory()
        ramp = np.abs(traj.gamma) > RAMP_SLOPE
        out.update(duration=result.duration, verified=bool(ver.passed), src_over=source_exceedances(result),
                   psi_ramp_deg=float(np.degrees(np.mean(traj.psi[ramp]))) if ramp.any() else math.nan)
    else:
        out.update(duration=math.nan, verified=False, psi_ramp_deg=math.nan, src_over=0)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--arms", nargs="+", default=["RRT+opt"], choices=["RRT+opt", "RRTstar", "RRT", "SST", "KPIECE1"])
    parser.add_argument("--cases", nargs="+", default=["slope15"])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--budget", type=float, default=None, help="override the per-case budget, s")
    parser.add_argument("--jobs", type=int, default=1, help="parallel worker processes (default 1)")
    parser.add_argument("--json", nargs="?", const="", default=None, metavar="PATH")
    args = parser.parse_args(argv)

    from ompl_slip import Rover
    from ompl_slip.safety.lower_bound import lower_bound

    info = machine()
    print_machine(info)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    ctx = multiprocessing.get_context("spawn")
    rows, doc = [], {"machine": info, "cases": {}}
    with ctx.Pool(args.jobs, maxtasksperchild=1) as pool:
        for case in args.cases:
            name, terrain, start, goal, tol, mass = case_problem(case)
            bound = lower_bound(terrain, start[:2], goal, tol, rover=Rover(mass=mass)).seconds
            budget = args.budget if args.budget is not None else BUDGET[name]
            print(f"\n{case}: {mass:g} kg, budget {budget:g} s CPU, lower bound {bound:.1f} s", flush=True)
            for arm in args.arms:
                base = dict(terrain=terrain, start=start, goal=goal, tolerance=tol, mass=mass, arm=arm, budget=budget)
                load0 = loadavg()[0]
                runs = []
                for r in pool.imap(one_run, [dict(base, seed=s) for s in seeds]):
                    runs.append(r)
                    print(f"  {arm:<8} seed {r['seed']:>3}: solved {r['solved']!s:<5} planned {fmt(r['planned'], '.1f'):>7} s "
                          f"-> {fmt(r['duration'], '.1f'):>6} s ({fmt(r['duration'] / bound, '.2f')}x)  psi {fmt(r['psi_ramp_deg'], '.1f')} "
                          f"deg  cpu {r['cpu']:.1f} s wall {r['wall']:.1f} s  verified {r['verified']}  src>1 {r['src_over']}", flush=True)
                load1 = loadavg()[0]
                ok = [r for r in runs if r["solved"] and r["verified"]]
                durs = [r["duration"] for r in ok]
                med = median(durs) if len(ok) == len(runs) else (median(durs + [math.inf] * (len(runs) - len(ok))))
                rows.append([case, arm, f"{len(ok)}/{len(runs)}", fmt(bound, ".1f"), fmt(median([r["planned"] for r in runs]), ".1f"),
                             fmt(med, ".1f"), fmt(med / bound, ".2f"), str(TARGET.get(name, "-")),
                             fmt(median([r["psi_ramp_deg"] for r in ok]), ".1f"), fmt(median([r["cpu"] for r in runs]), ".1f"),
                             fmt(median([r["wall"] for r in runs]), ".1f"), str(sum(r["src_over"] for r in runs)),
                             f"{load0:.1f}-{load1:.1f}"])
                doc["cases"].setdefault(case, {"bound_s": bound, "budget_s": budget, "mass": mass})[arm] = runs
    print()
    print(table(["case", "arm", "solved", "bound s", "planned s", "median s", "ratio", "target", "psi deg",
                 "cpu s", "wall s", "src>1", "load"], rows))
    if args.json is not None:
        print("wrote", write_json("bench_optimal", args.json, doc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
