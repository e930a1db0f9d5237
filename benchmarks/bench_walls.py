"""Walls and steps (issue 33): plans round a box and a thin wall, the cost of finding the breaks,
and a fingerprint of the shipped terrains to compare checkouts.

Three parts (``--parts``):

- **scenes**: RRT (Algorithm 1) on a 20 m level ground with a 2 x 2 x 1 m box on [9, 11]^2
  (start (2, 10, 0), goal (18, 10)) and with a zero-thickness wall 1 m high at x = 10.05 from the
  mesh's edge y = 0 to y = 14 (start (5, 5, 0), goal (15, 5)), ``--seeds`` seeds each: exact
  solutions, verified, and checked here apart from the package: no chord of the re-simulated
  path (every 0.05 s) meets the box's footprint or crosses the wall below its end.
- **cost**: CPU time of ``MeshGround.breaks`` (welding, free edges, step edges) on a welded grid
  mesh of ``--faces`` faces with no break, next to ``Terrain.from_mesh`` of it.
- **fingerprint**: hashes of the slope sets of every shipped terrain (and of one with a footprint)
  and of a DEM, and of seeded RRT paths on each scenario (RRT stops at its first solution: the
  same inputs give the same path whatever the load). Run it on two checkouts
  (``PYTHONPATH=/path/to/other``) and compare the lines: identical lines, identical planning.

Usage: ``python benchmarks/bench_walls.py [--parts scenes cost fingerprint] [--seeds 5]
[--optimize S] [--faces 1000000] [--json [PATH]]``.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import time

import numpy as np
from _common import loadavg, machine, print_machine, table, write_json


def _digest(a) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]


def _scene(name: str):
    import trimesh

    from ompl_slip.exchange.mesh import grid_mesh

    xs = np.linspace(0.0, 20.0, 11)
    level = grid_mesh(xs, xs, np.zeros((11, 11)))
    if name == "box":
        box = trimesh.creation.box(extents=(2.0, 2.0, 1.0))
        box.apply_translation((10.0, 10.0, 0.5))
        return trimesh.util.concatenate([level, box])
    v = np.array([[10.05, 0.0, 0.0], [10.05, 14.0, 0.0], [10.05, 14.0, 1.0], [10.05, 0.0, 1.0]])
    wall = trimesh.Trimesh(vertices=v, faces=[[0, 1, 2], [0, 2, 3]], process=False)
    return trimesh.util.concatenate([level, wall])


def _through_box(x, y) -> bool:
    """Liang-Barsky: does a chord between consecutive samples meet [9, 11]^2?"""
    for x0, y0, x1, y1 in zip(x[:-1], y[:-1], x[1:], y[1:]):
        t0, t1, hit = 0.0, 1.0, True
        for p, q in ((x0 - x1, x0 - 9.0), (x1 - x0, 11.0 - x0), (y0 - y1, y0 - 9.0), (y1 - y0, 11.0 - y0)):
            if p == 0.0:
                hit &= q >= 0.0
            elif p < 0.0:
                t0 = max(t0, q / p)
            else:
                t1 = min(t1, q / p)
        if hit and t0 <= t1:
            return True
    return False


def _through_wall(x, y) -> bool:
    side = np.sign(x - 10.05)
    k = np.flatnonzero(side[1:] != side[:-1])
    w = (10.05 - x[k]) / (x[k + 1] - x[k])
    return bool(np.any(y[k] + w * (y[k + 1] - y[k]) <= 14.0))


def scenes(seeds: int, optimize: float = 0.0) -> list[dict]:
    import ompl_slip
    from ompl_slip import Terrain

    rows = []
    for name, start, goal, crosses in (("box", (2.0, 10.0, 0.0), (18.0, 10.0), _through_box),
                                       ("wall", (5.0, 5.0, 0.0), (15.0, 5.0), _through_wall)):
        terrain = Terrain.from_mesh(_scene(name), resolution=0.1)
        for seed in range(1, seeds + 1):
            w0 = time.perf_counter()
            res = ompl_slip.plan(terrain, start, goal, "RRT", seed=seed, time_limit=30.0, optimize=optimize)
            exact = res.status == "Exact solution"
            row = {"scene": name, "seed": seed, "exact": exact, "wall_s": time.perf_counter() - w0}
            if exact:
                traj = res.trajectory(dt=0.05)
                ver = res.verify()
                row.update(verified=ver.passed, breaks=getattr(ver, "ground_breaks", None), through=crosses(traj.x, traj.y),
                           duration_s=res.duration, ratio=res.duration_ratio)
            rows.append(row)
    return rows


def cost(faces: int) -> dict:
    from ompl_slip import Terrain
    from ompl_slip.exchange.mesh import grid_mesh
    from ompl_slip.ground import MeshGround

    n = int(round(math.sqrt(faces / 2.0))) + 1
    xs = np.linspace(0.0, 0.2 * (n - 1), n)
    gx, gy = np.meshgrid(xs, xs)
    mesh = grid_mesh(xs, xs, 0.5 * np.sin(gx / 7.0) * np.cos(gy / 9.0))
    ground = MeshGround(mesh.triangles, mesh.face_normals)
    c0 = time.process_time()
    found = len(ground.breaks)
    c1 = time.process_time()
    Terrain.from_mesh(mesh, resolution=0.2)
    c2 = time.process_time()
    return {"faces": len(mesh.faces), "breaks": found, "breaks_cpu_s": c1 - c0, "from_mesh_cpu_s": c2 - c1}


def fingerprint() -> list[tuple[str, str]]:
    import ompl_slip
    from ompl_slip import Terrain
    from ompl_slip.terrain.scenarios import load_scenario, scenario_names

    out = []
    yy, xx = np.mgrid[0:60, 0:60] * 0.25
    dem = Terrain.from_heightmap(0.3 * np.sin(xx / 3.0) * np.cos(yy / 4.0), cell_size=0.25)
    out.append(("dem sets", _digest(dem.slope_sets)))
    res = ompl_slip.plan(dem, (2.0, 2.0, 0.5), (12.0, 12.0), "RRT", seed=1, time_limit=10.0,
                         first_solution=True)
    out.append(("dem RRT seed 1", f"{res.status}, {_digest(np.asarray(res.states))}, {res.duration:.2f} s"))
    for name in scenario_names():
        sc = load_scenario(name)
        terrain = sc.terrain()
        out.append((f"{name} sets", _digest(terrain.slope_sets)))
        out.append((f"{name} sets, footprint 0.6 x 0.5", _digest(sc.terrain(footprint=(0.6, 0.5)).slope_sets)))
        for seed in (1, 2, 3):
            res = ompl_slip.plan(terrain, (sc.start[0], sc.start[1], sc.start_yaw), sc.goal, "RRT", seed=seed,
                                 time_limit=10.0, goal_tolerance=sc.goal_tolerance, first_solution=True)
            out.append((f"{name} RRT seed {seed}",
                        f"{res.status}, {_digest(np.asarray(res.states))}, {res.duration:.2f} s, "
                        f"verified {res.verify().passed}"))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--parts", nargs="+", default=["scenes", "cost", "fingerprint"],
                    choices=["scenes", "cost", "fingerprint"])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--faces", type=int, default=1_000_000)
    ap.add_argument("--optimize", type=float, default=0.0, help="seconds of the path optimiser after RRT (scenes)")
    ap.add_argument("--json", nargs="?", const="", default=None)
    args = ap.parse_args(argv)
    info = machine()
    print_machine(info)
    result: dict = {"machine": info}
    if "scenes" in args.parts:
        rows = scenes(args.seeds, args.optimize)
        result["scenes"] = rows
        print(table(["scene", "seed", "exact", "verified", "through", "duration s", "/ bound", "wall s"],
                    [[r["scene"], r["seed"], r["exact"], r.get("verified", "-"), r.get("through", "-"),
                      f"{r.get('duration_s', math.nan):.1f}", f"{r.get('ratio', math.nan):.2f}", f"{r['wall_s']:.2f}"]
                     for r in rows]))
    if "cost" in args.parts:
        c = cost(args.faces)
        result["cost"] = c
        print(f"{c['faces']} faces: breaks {c['breaks']} in {c['breaks_cpu_s']:.2f} s CPU; "
              f"Terrain.from_mesh at 0.2 m {c['from_mesh_cpu_s']:.2f} s CPU (breaks included)")
    if "fingerprint" in args.parts:
        fp = fingerprint()
        result["fingerprint"] = dict(fp)
        for k, v in fp:
            print(f"{k:>34}: {v}")
    info["loadavg_end"] = " ".join(f"{v:.2f}" for v in loadavg())
    print(f"  loadavg_end: {info['loadavg_end']}")
    if args.json is not None:
        write_json("bench_walls", args.json, result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
