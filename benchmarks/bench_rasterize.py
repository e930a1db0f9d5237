"""Benchmark mesh rasterisation: the numpy rasteriser against trimesh's ray casting backends.

The issue-11 cases: a 100 m x 100 m rough grid mesh at 0.1 m (1M cells) with 80,000 faces and
with 1,000,000 faces. For each, CPU and wall time of

- ``Terrain.from_mesh`` as users call it (read from a binary PLY, checks, rasterisation, tables);
- ``ompl_slip.terrain.rasterize.rasterize_triangles`` alone (the numpy rasteriser);
- trimesh's embree backend (``trimesh.ray.ray_pyembree``, needs ``embreex``; first hit of one
  downward ray per cell centre, float32 inside embree), where installed;
- trimesh's rtree backend with every hit (``ray_triangle_id``, the package's old path), with
  ``--rtree`` (tens of seconds).

Agreement is reported as the share of cells where each backend picked the same face as the numpy
rasteriser (ties on shared edges pick either face; float32 moves a few more).

Usage: ``python benchmarks/bench_rasterize.py [--faces 80000 1000000] [--rtree] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import loadavg, machine, print_machine, table  # noqa: E402

from ompl_slip import Terrain  # noqa: E402
from ompl_slip.exchange.mesh import grid_mesh, write_ply  # noqa: E402
from ompl_slip.terrain.rasterize import rasterize_triangles  # noqa: E402

EXTENT, RES = 100.0, 0.1


def mesh_of(faces: int):
    n = max(2, round(math.sqrt(faces / 2.0))) + 1
    xs = np.linspace(0.0, EXTENT, n)
    gx, gy = np.meshgrid(xs, xs)
    z = 2.0 * np.sin(gx / 7.0) * np.cos(gy / 5.0) + 0.05 * np.random.default_rng(0).standard_normal(gx.shape)
    return grid_mesh(xs, xs, z)


def timed(fn):
    c, w = time.process_time(), time.perf_counter()
    value = fn()
    return value, time.process_time() - c, time.perf_counter() - w


def centres(shape):
    xc = (np.arange(shape[1]) + 0.5) * RES
    yc = (np.arange(shape[0]) + 0.5) * RES
    gx, gy = np.meshgrid(xc, yc)
    return np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, 100.0)])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--faces", type=int, nargs="+", default=[80_000, 1_000_000])
    parser.add_argument("--rtree", action="store_true", help="also time the rtree ray cast (slow)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    info = machine()
    print_machine(info)
    shape = (round(EXTENT / RES),) * 2
    rows, results = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for faces in args.faces:
            mesh = mesh_of(faces)
            path = Path(tmp) / "m.ply"
            write_ply(mesh, path)
            load = loadavg()[0]
            _, c_t, w_t = timed(lambda: Terrain.from_mesh(path, RES))
            (_, face), c_np, w_np = timed(lambda: rasterize_triangles(mesh.triangles, mesh.face_normals, (0.0, 0.0),
                                                                      shape, RES))
            r = {"faces": len(mesh.faces), "cells": shape[0] * shape[1], "load_1min": load,
                 "terrain_from_mesh": [c_t, w_t], "numpy": [c_np, w_np]}
            try:
                from trimesh.ray.ray_pyembree import RayMeshIntersector

                o = centres(shape)
                d = np.tile([0.0, 0.0, -1.0], (len(o), 1))
                tri, c_e, w_e = timed(lambda: RayMeshIntersector(mesh).intersects_first(o, d))
                r["embree"] = [c_e, w_e, float(np.mean(tri == face.ravel()))]
            except ImportError:
                r["embree"] = None
            if args.rtree:
                from trimesh.ray.ray_triangle import ray_triangle_id

                o = centres(shape)
                d = np.tile([0.0, 0.0, -1.0], (len(o), 1))
                (_, _, _), c_r, w_r = timed(lambda: ray_triangle_id(mesh.triangles, o, d, multiple_hits=True))
                r["rtree"] = [c_r, w_r]
            results.append(r)
            rows.append([f"{r['faces']:,}", f"{r['cells']:,}", f"{c_t:.2f} / {w_t:.2f}", f"{c_np:.2f} / {w_np:.2f}",
                         "-" if r["embree"] is None else f"{r['embree'][0]:.2f} / {r['embree'][1]:.2f} "
                                                        f"({100 * r['embree'][2]:.1f} % same face)",
                         f"{r['rtree'][0]:.1f} / {r['rtree'][1]:.1f}" if "rtree" in r else "-", f"{load:.1f}"])
            print(rows[-1], flush=True)
    print()
    print(table(["faces", "cells", "Terrain.from_mesh cpu/wall s", "numpy rasteriser", "embree first hit",
                 "rtree all hits", "load"], rows))
    info["loadavg_end"] = " ".join(f"{v:.2f}" for v in loadavg())
    print(f"\nloadavg_end: {info['loadavg_end']}")
    if args.json:
        args.json.write_text(json.dumps({"machine": info, "results": results}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
