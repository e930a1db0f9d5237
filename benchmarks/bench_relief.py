"""Paths near the optimum on real relief (issue 36, items 4-5): the default plan against an
independent verified feasible path.

Cases (50 kg, alpha 0.7, goal tolerance 0.5 m):

- ``dem-a``, ``dem-b``: a 40 m x 40 m DEM-like patch (:func:`ompl_slip.terrain.synthetic.dem_like_heights`,
  seed 2036, 0.5 m posts, steepest 18 deg: ``bench_ground``'s site) planned as the mesh of its
  sw-ne triangulation (``Terrain.from_mesh``, 0.1 m cells, what ``Terrain.load(site.ply)`` gives),
  (37, 3, 90 deg) -> (3, 37) and (3, 3, 0 deg) -> (37, 37);
- ``cross12``: a 30 m x 10 m corridor of cross_slope's plane (rising 12 deg in +x; a mesh of 0.5 m
  posts), (2, 5, 0 deg) -> (28, 5): up the fall line, where the fastest climb is diagonal and a
  path must zig-zag within the corridor's 10 m;
- ``contour12``: the same corridor rising 12 deg in +y: the same start and goal lie on a contour,
  where the slip angle binds;
- ``slope15``, ``crater``, ``rough``: the shipped scenarios.

For each case the reference (``--reference``; :mod:`lattice_reference`: a lattice of 1 m and 16
headings with its own safety check on the source's faces, Dijkstra, then re-simulated and
verified by ``Problem.verify``; 3-15 min per case on a loaded machine) is computed once and kept
in ``results/relief_reference_<case>.json``, which later runs read;
then ``ompl_slip.plan(problem, seed=s, time_limit=--budget)`` with every other default, seeds
``--seeds``, each in a fresh process. Printed per run: duration, ratio to the certified lower
bound and to the reference, the candidates that entered the improvement phase, the stop reason,
verification, and the time to quality (the best duration found by t s over the reference). The
budget is wall-clock: the load average is printed next to the numbers.

Usage: ``python benchmarks/bench_relief.py [--cases ...] [--seeds 1 2 3] [--budget 30] [--reference]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS_DIR, loadavg, machine, median, print_machine, table  # noqa: E402

CASES = ("dem-a", "dem-b", "cross12", "contour12", "slope15", "crater", "rough")
#: The DEM-like patch: size (m), post spacing (m), steepest slope (deg), seed (bench_ground's site).
PATCH = dict(size=40.0, post=0.5, max_slope_deg=18.0, seed=2036)
#: The corridor: length, width (m), cross slope (deg), post spacing (m).
CORRIDOR = dict(length=30.0, width=10.0, slope_deg=12.0, post=0.5)
#: Where a case's reference is kept (``{case}``: its name).
#: The curved meshes' grids of posts (spacing, offset; sw-ne triangles): the DEM patch's mesh
#: through the posts' cell centres, the shipped crater and rough (make_terrains.py: 0.2 m from 0).
MESH_GRIDS = {"dem-a": (PATCH["post"], 0.5 * PATCH["post"]), "dem-b": (PATCH["post"], 0.5 * PATCH["post"]),
              "crater": (0.2, 0.0), "rough": (0.2, 0.0)}
REFERENCE_FILE = str(RESULTS_DIR / "relief_reference_{case}.json")
CURVE = (2.0, 5.0, 10.0, 15.0, 20.0, 30.0)


def patch_terrain():
    from ompl_slip import Terrain
    from ompl_slip.exchange.mesh import heightmap_mesh
    from ompl_slip.terrain.synthetic import dem_like_heights

    n = int(round(PATCH["size"] / PATCH["post"])) + 1
    z = dem_like_heights(n, PATCH["post"], max_slope_deg=PATCH["max_slope_deg"], seed=PATCH["seed"])
    return Terrain.from_mesh(heightmap_mesh(z, PATCH["post"], (0.0, 0.0), diagonal="sw-ne"), 0.1)


def corridor_terrain(rise: str = "x"):
    from ompl_slip import Terrain
    from ompl_slip.exchange.mesh import heightmap_mesh

    h = CORRIDOR["post"]
    nx, ny = int(round(CORRIDOR["length"] / h)) + 1, int(round(CORRIDOR["width"] / h)) + 1
    x, y = np.meshgrid(np.arange(nx) * h, np.arange(ny) * h)
    z = (x if rise == "x" else y) * math.tan(math.radians(CORRIDOR["slope_deg"]))
    return Terrain.from_mesh(heightmap_mesh(z, h, (0.0, 0.0), diagonal="sw-ne"), 0.1)


def case_problem(name: str, cache: dict):
    """The case's Problem (terrains cached by name)."""
    from ompl_slip import Rover
    from ompl_slip.planning.problem import Problem
    from ompl_slip.terrain.scenarios import load_scenario

    rover = Rover(mass=50.0)
    if name in ("dem-a", "dem-b"):
        if "patch" not in cache:
            cache["patch"] = patch_terrain()
        terrain = cache["patch"]
        start, goal = ((37.0, 3.0, math.pi / 2), (3.0, 37.0)) if name == "dem-a" else ((3.0, 3.0, 0.0), (37.0, 37.0))
        return Problem(terrain, start, goal, 0.5, rover=rover)
    if name in ("cross12", "contour12"):
        return Problem(corridor_terrain("x" if name == "cross12" else "y"), (2.0, 5.0, 0.0), (28.0, 5.0), 0.5,
                       rover=rover)
    sc = load_scenario(name)
    return Problem(sc.terrain(), (sc.start[0], sc.start[1], math.radians(sc.start[2])), tuple(sc.goal),
                   sc.goal_tolerance, rover=rover)


def grid_breaks(h: float, offset: float):
    """``breaks`` for :func:`lattice_reference.lattice_tables` on the mesh of a grid of posts
    ``offset + k h`` split along sw-ne: a straight move's crossings of the lines x = offset + k h,
    y = offset + k h and x - y = k h (the faces' edges), and the midpoints between consecutive
    crossings (each inside one face)."""
    def breaks(x, y, dx, dy):
        cuts = [0.0, 1.0]
        for (nx_, ny_), c0 in (((1.0, 0.0), offset), ((0.0, 1.0), offset), ((1.0, -1.0), 0.0)):
            nd = nx_ * dx + ny_ * dy
            if abs(nd) < 1e-12:
                continue
            p0 = nx_ * x + ny_ * y
            lo, hi = sorted(((p0 - c0) / h, (p0 + nd - c0) / h))
            k = np.arange(math.floor(lo), math.ceil(hi) + 1)
            sk = (c0 + k * h - p0) / nd
            cuts.extend(sk[(sk > 0.0) & (sk < 1.0)].tolist())
        c = np.unique(cuts)
        return np.concatenate([c, 0.5 * (c[1:] + c[:-1])])
    return breaks


def reference(name: str, problem, spacing: float, tables: dict, arc_sample: float = 0.01,
              limit: float = 1.0) -> dict:
    """The lattice reference on the case's source faces, verified. On the curved meshes
    (:data:`MESH_GRIDS`) every face a straight move crosses is sampled once inside and at its
    edges (:func:`grid_breaks`; a straight move's risk is constant on a face) and the turns every
    ``arc_sample`` m (``--arc-sample``, 1 cm); the speed tables are shared by the patch's cases (same lattice)."""
    from lattice_reference import lattice_tables, search_lattice

    ground = problem.terrain.ground
    c0 = time.perf_counter()
    grid = MESH_GRIDS.get(name)
    key = (id(problem.terrain), problem.start[0] % spacing, problem.start[1] % spacing)
    if key not in tables:
        # a straight move's risk is constant on each face: its crossings and one point inside each
        # face are exact (sample=10 m: no uniform samples besides the ends); turns every 1 cm
        extra = dict(breaks=grid_breaks(*grid), sample=10.0, arc_sample=arc_sample) if grid else {}
        tables[key] = lattice_tables(problem, [ground.gradient_at], spacing=spacing, limit=limit, **extra)
    out = search_lattice(problem, tables[key])
    search = time.perf_counter() - c0
    if out is None:
        return {"case": name, "duration_s": None, "verified": False, "search_s": search}
    states, controls, durations = out
    ver = problem.verify(states, controls, durations, dt=0.01)
    return {"case": name, "duration_s": float(np.sum(durations)), "verified": bool(ver.passed),
            "max_rho": float(max(ver.max_rho_s, ver.max_rho_beta)), "goal_distance": float(ver.goal_distance),
            "search_s": search, "spacing": spacing, "load": loadavg()[0],
            "states": np.asarray(states).tolist()}


def best_at(history, t: float) -> float:
    return min([d for ti, d in history if ti <= t], default=math.inf)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--seeds", type=int, nargs="*", default=[1, 2, 3])
    ap.add_argument("--budget", type=float, default=30.0, help="plan()'s time_limit [s] (15 s + 15 s: 30)")
    ap.add_argument("--reference", action="store_true",
                    help="(re)compute the lattice references (else read them: results/relief_reference_<case>.json)")
    ap.add_argument("--before", action="store_true",
                    help="the default before the lattice seeds (AnytimeOptions(lattice_routes=0): main 66fddee's)")
    ap.add_argument("--spacing", type=float, default=1.0, help="the reference lattice's spacing [m]")
    ap.add_argument("--arc-sample", type=float, default=0.01, help="the reference's turn samples on curved meshes [m]")
    ap.add_argument("--ref-limit", type=float, default=1.0, help="the risk the reference's samples stay below")
    args = ap.parse_args(argv)
    import ompl_slip
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    print_machine(machine())
    from ompl_slip.planning.anytime import AnytimeOptions

    anytime = AnytimeOptions(lattice_routes=0) if args.before else None
    cache: dict = {}
    tables: dict = {}
    rows, curves = [], {}
    for name in args.cases:
        problem = case_problem(name, cache)
        path = Path(REFERENCE_FILE.format(case=name))
        if args.reference:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(reference(name, problem, args.spacing, tables, args.arc_sample,
                                                             args.ref_limit), indent=1))
        ref = (json.loads(path.read_text()) if path.exists()
               else {"duration_s": math.nan, "verified": False, "search_s": math.nan})
        print(f"{name}: reference {ref['duration_s']} s, verified {ref['verified']}, max rho {ref.get('max_rho')}, "
              f"search {ref['search_s']:.0f} s", flush=True)
        ref_s = ref["duration_s"] if ref["verified"] else math.nan
        bound = problem.lower_bound().seconds
        runs = []
        for s in args.seeds:
            t0 = time.perf_counter()
            r = ompl_slip.plan(problem, seed=s, time_limit=args.budget, anytime=anytime)
            wall = time.perf_counter() - t0
            rec = r.anytime
            ver = r.verify() if r.solved else None
            runs.append((r, wall, ver))
            print(f"  {name} seed {s}: {r.status}, first {rec.first_duration_s} -> {r.duration:.1f} s "
                  f"({r.duration / bound:.3f}x bound, {r.duration / ref_s:.3f}x reference), "
                  f"{rec.improvements} improvements, {rec.stop_reason}, candidates "
                  f"{[(c, round(d, 1)) for c, d in rec.candidates]}, wall {wall:.1f} s, verified "
                  f"{ver.passed if ver else None}, load {loadavg()[0]:.2f}", flush=True)
        solved = [x for x in runs if x[0].solved]
        durs = [x[0].duration for x in solved]
        rows.append([name, f"{bound:.1f}", f"{ref_s:.1f}", f"{len(solved)}/{len(runs)}",
                     " / ".join(f"{d:.1f}" for d in durs), f"{median(durs) / ref_s:.3f} / {max(durs) / ref_s:.3f}"
                     if durs else "-", f"{sum(1 for x in solved if x[2].passed)}/{len(solved)}",
                     f"{median([x[1] for x in runs]):.1f}", f"{loadavg()[0]:.1f}"])
        curves[name] = (ref_s, bound, [x[0].anytime.history for x in solved])
    print()
    print(table(["case", "bound s", "reference s", "solved", "durations s", "/ reference med / max", "verified",
                 "wall s", "load"], rows))
    for name, (ref_s, bound, hists) in curves.items():
        for what, by in (("reference", ref_s), ("bound", bound)):
            line = ", ".join(f"{t:g} s: {median([best_at(h, t) / by for h in hists]):.3f}" for t in CURVE)
            print(f"time to quality {name} (median best / {what}): {line}")
    print(f"load at the end: {' '.join(f'{v:.2f}' for v in loadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
