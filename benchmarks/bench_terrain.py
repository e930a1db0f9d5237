"""Benchmark Terrain: build time and per-query cost against mesh face count (1k .. 1M faces).

Every mesh is a seeded rough surface over the same 20 m x 20 m, written to a binary PLY and built
with ``Terrain.from_mesh(path, resolution)`` (load + checks + ray casting + tables). Queries are
timed on random points: the scalar path (Python floats, one call per point, as OMPL's callbacks
make them) and the vectorised path (one call on arrays). Since queries touch only the raster,
their cost should not depend on the face count.

Usage: ``python benchmarks/bench_terrain.py [--faces 1000 10000 100000 1000000] [--resolution 0.1]``.
Prints the machine and a table; ``--json PATH`` also writes the numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from ompl_slip import Terrain
from ompl_slip.exchange.mesh import grid_mesh, write_ply

EXTENT = 20.0


def machine() -> dict[str, str]:
    """uname, CPU count and model: what the numbers were measured on."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    try:
        uname = subprocess.run(["uname", "-a"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        uname = " ".join(platform.uname())
    return {
        "uname": uname,
        "nproc": str(affinity),
        "cpu": cpu,
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def rough_mesh(faces: int, seed: int = 0):
    """Grid mesh of about ``faces`` faces over [0, EXTENT]^2: smooth waves plus seeded noise."""
    n = max(2, round(math.sqrt(faces / 2.0))) + 1  # vertices per side: 2 (n-1)^2 faces
    xs = np.linspace(0.0, EXTENT, n)
    gx, gy = np.meshgrid(xs, xs)
    rng = np.random.default_rng(seed)
    z = 0.4 * np.sin(0.7 * gx) * np.cos(0.5 * gy) + 0.02 * rng.standard_normal(gx.shape)
    return grid_mesh(xs, xs, z)


def time_build(path: Path, resolution: float, repeat: int) -> tuple[float, Terrain]:
    best = math.inf
    terrain = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        terrain = Terrain.from_mesh(path, resolution)
        best = min(best, time.perf_counter() - t0)
    return best, terrain


def time_scalar(terrain: Terrain, n: int, seed: int = 1) -> dict[str, float]:
    """ns per scalar call of height, slope_and_heading, contains (best of 5 passes)."""
    rng = np.random.default_rng(seed)
    pts = [(float(x), float(y), float(a)) for x, y, a in zip(rng.uniform(0, EXTENT, n), rng.uniform(0, EXTENT, n), rng.uniform(-math.pi, math.pi, n))]
    out = {}
    for name in ("height", "slope_and_heading", "contains"):
        best = math.inf
        for _ in range(5):
            if name == "height":
                f = terrain.height
                t0 = time.perf_counter()
                for x, y, _a in pts:
                    f(x, y)
            elif name == "contains":
                f = terrain.contains
                t0 = time.perf_counter()
                for x, y, _a in pts:
                    f(x, y)
            else:
                f = terrain.slope_and_heading
                t0 = time.perf_counter()
                for x, y, a in pts:
                    f(x, y, a)
            best = min(best, time.perf_counter() - t0)
        out[name] = best / n * 1e9
    return out


def time_vector(terrain: Terrain, n: int, seed: int = 2) -> dict[str, float]:
    """ns per point of vectorised height and slope_and_heading on n points (best of 3)."""
    rng = np.random.default_rng(seed)
    x, y, a = rng.uniform(0, EXTENT, n), rng.uniform(0, EXTENT, n), rng.uniform(-math.pi, math.pi, n)
    out = {}
    for name, call in (("height", lambda: terrain.height(x, y)), ("slope_and_heading", lambda: terrain.slope_and_heading(x, y, a))):
        best = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            call()
            best = min(best, time.perf_counter() - t0)
        out[name] = best / n * 1e9
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--faces", type=int, nargs="+", default=[1_000, 10_000, 100_000, 1_000_000])
    parser.add_argument("--resolution", type=float, default=0.1, help="raster cell size, m (default 0.1)")
    parser.add_argument("--scalar-points", type=int, default=100_000)
    parser.add_argument("--vector-points", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=1, help="builds per mesh (best is kept)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args(argv)

    info = machine()
    for k, v in info.items():
        print(f"{k:>7}: {v}")
    cells = round(EXTENT / args.resolution) ** 2
    print(f"terrain: {EXTENT:g} m x {EXTENT:g} m at {args.resolution:g} m = {cells:,} cells (rays)\n")
    header = f"{'faces':>9} {'file MB':>8} {'build s':>8} {'height ns':>10} {'s&h ns':>8} {'contains ns':>12} {'vec height ns/pt':>17} {'vec s&h ns/pt':>14}"
    print(header)
    print("-" * len(header))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for faces in args.faces:
            mesh = rough_mesh(faces)
            path = Path(tmp) / f"rough_{faces}.ply"
            write_ply(mesh, path)
            build, terrain = time_build(path, args.resolution, args.repeat)
            sc = time_scalar(terrain, args.scalar_points)
            vec = time_vector(terrain, args.vector_points)
            row = {
                "faces": len(mesh.faces),
                "file_mb": path.stat().st_size / 1e6,
                "build_s": build,
                "scalar_ns": sc,
                "vector_ns_per_point": vec,
            }
            rows.append(row)
            print(
                f"{row['faces']:>9,} {row['file_mb']:>8.1f} {build:>8.2f} {sc['height']:>10.0f} "
                f"{sc['slope_and_heading']:>8.0f} {sc['contains']:>12.0f} {vec['height']:>17.1f} "
                f"{vec['slope_and_heading']:>14.1f}",
                flush=True,
            )
            del terrain, mesh
    if len(rows) > 1:
        a, b = rows[0], rows[-1]
        ratio = b["scalar_ns"]["slope_and_heading"] / a["scalar_ns"]["slope_and_heading"]
        print(f"\nscalar slope_and_heading, {b['faces']:,} vs {a['faces']:,} faces: {ratio:.2f}x")
    if args.json:
        args.json.write_text(json.dumps({"machine": info, "resolution": args.resolution, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
