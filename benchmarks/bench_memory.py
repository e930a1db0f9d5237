"""Benchmark kilometre-scale terrains: build time and peak memory against the cell count.

For each cell count (default 0.25M, 1M, 4M, 16M) a fresh Python process builds, in order and
as a user would:

1. the terrain from a DEM file: a ``.npy`` of a smooth synthetic site at 0.5 m (``--source
   npy``, the default), a GeoTIFF of it through rasterio (``--source tif``) or a two-triangle
   mesh over the same square (``--source mesh``);
2. the planner's problem on it (``ompl_slip.ompl.planning.solve.build_setup``: SE2 space, checker with
   its per-cell risk table, propagator), as ``plan()`` builds it;
3. its risk map (``ompl_slip.safety.riskmap.risk_map``).

Each phase reports CPU time, wall time and the process's peak RSS (``VmHWM``) over the RSS after
the imports; the peak per cell is what :func:`ompl_slip.terrain.loading.memory_needed` is fitted to.
``--plan`` also runs ``ompl-slip plan`` across 500 m of the 4M-cell DEM (a child process; its peak
RSS from ``getrusage``).

Usage: ``python benchmarks/bench_memory.py [--cells 250000 1000000 4000000 16000000]
[--source npy|tif|mesh] [--plan] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import loadavg, machine, print_machine, table  # noqa: E402

CELL = 0.5  # m


def site_heights(n: int) -> np.ndarray:
    """(n, n) heights of a smooth synthetic site at 0.5 m: rolling hills up to ~6 deg."""
    x = (np.arange(n) + 0.5) * CELL
    return (4.0 * np.sin(x[None, :] / 70.0) * np.cos(x[:, None] / 90.0) + 0.002 * x[None, :]).astype(np.float32)


def _rss_kb(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    return -1


CHILD = r"""
import json, math, sys, time
from pathlib import Path
sys.path.insert(0, {bench!r})
from bench_memory import _rss_kb
import numpy as np
from ompl_slip import Terrain
from ompl_slip.ompl.planning.solve import build_setup
from ompl_slip.planning.problem import Problem
from ompl_slip.safety.riskmap import risk_map
base = _rss_kb("VmRSS")
out = {{"baseline_mb": base / 1024}}
def phase(name, fn):
    c, w = time.process_time(), time.perf_counter()
    value = fn()
    out[name] = {{"cpu_s": time.process_time() - c, "wall_s": time.perf_counter() - w,
                  "peak_over_baseline_mb": (_rss_kb("VmHWM") - base) / 1024}}
    return value
path, source = {path!r}, {source!r}
if source == "mesh":
    t = phase("terrain", lambda: Terrain.from_mesh(path, {cell}, max_cells=10**9))
else:
    t = phase("terrain", lambda: Terrain.load(path, cell_size={cell} if source == "npy" else None, max_cells=10**9))
out["cells"] = t.shape[0] * t.shape[1]
xmin, ymin, xmax, ymax = t.bounds
start = (xmin + 5.0, 0.5 * (ymin + ymax), 0.0)
goal = (xmax - 5.0, 0.5 * (ymin + ymax))
if "risk_table" in {phases!r}:
    phase("risk_table", lambda: build_setup(Problem(t, start, goal)))
if "risk_map" in {phases!r}:
    phase("risk_map", lambda: risk_map(t))
print(json.dumps(out))
"""


PHASES = ("risk_table", "risk_map")


def run_size(cells: int, source: str, folder: Path, phases=PHASES) -> dict:
    n = int(round(math.sqrt(cells)))
    z = site_heights(n)
    if source == "npy":
        path = folder / f"site_{n}.npy"
        np.save(path, z)
    elif source == "tif":
        import rasterio
        from rasterio.transform import from_origin

        path = folder / f"site_{n}.tif"
        with rasterio.open(path, "w", driver="GTiff", height=n, width=n, count=1, dtype="float32",
                           crs="EPSG:32633", transform=from_origin(500000.0, 4200000.0 + n * CELL, CELL, CELL),
                           tiled=True) as dst:
            dst.write(z[::-1], 1)
    else:
        import trimesh

        side = n * CELL
        path = folder / f"square_{n}.ply"
        trimesh.Trimesh(vertices=[[0, 0, 0], [side, 0, 0], [side, side, 1.0], [0, side, 1.0]],
                        faces=[[0, 1, 2], [0, 2, 3]], process=False).export(path)
    del z
    code = CHILD.format(bench=str(Path(__file__).resolve().parent), path=str(path), source=source, cell=CELL,
                        phases=tuple(phases))
    load = loadavg()[0]
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    path.unlink()
    if proc.returncode != 0:
        return {"cells": n * n, "error": proc.stderr.strip().splitlines()[-1] if proc.stderr else str(proc.returncode)}
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result["load_1min"] = load
    return result


def run_plan(folder: Path) -> dict:
    """``ompl-slip plan`` across 500 m of a 1 km x 1 km DEM at 0.5 m (4M cells)."""
    n = 2000
    path = folder / "site_plan.npy"
    np.save(path, site_heights(n))
    cmd = [sys.executable, "-m", "ompl_slip.cli", "plan", "--terrain", str(path), "--cell-size", str(CELL),
           "--start", "250", "500", "0", "--goal", "750", "500", "--time", "120", "--seed", "1", "--first-solution"]
    load = loadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - w
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    path.unlink()
    return {
        "command": " ".join(cmd[2:]), "returncode": proc.returncode, "wall_s": wall,
        "cpu_s": (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime),
        "peak_rss_mb": after.ru_maxrss / 1024, "load_1min": load, "stdout": proc.stdout.strip().splitlines(),
        "stderr": proc.stderr.strip().splitlines()[-3:],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[250_000, 1_000_000, 4_000_000, 16_000_000])
    parser.add_argument("--source", choices=["npy", "tif", "mesh"], default="npy")
    parser.add_argument("--phases", nargs="*", choices=PHASES, default=list(PHASES),
                        help="what to build after the terrain (default both; none: the terrain only)")
    parser.add_argument("--plan", action="store_true", help="also plan across 500 m of the 4M-cell DEM")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args(argv)
    info = machine()
    print_machine(info)
    rows, results = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for cells in args.cells:
            r = run_size(cells, args.source, Path(tmp), args.phases)
            results.append(r)
            if "error" in r:
                rows.append([f"{r['cells']:,}", "error: " + r["error"][:60], "", "", "", "", ""])
            else:
                peak = max(r[p]["peak_over_baseline_mb"] for p in ("terrain", *PHASES) if p in r)
                rows.append([
                    f"{r['cells']:,}",
                    *(f"{r[p]['cpu_s']:.2f} / {r[p]['wall_s']:.2f}" if p in r else "-"
                      for p in ("terrain", "risk_table", "risk_map")),
                    *(f"{r[p]['peak_over_baseline_mb']:.0f}" if p in r else "-" for p in ("terrain", "risk_table")),
                    f"{peak:.0f} ({peak * 2**20 / r['cells']:.0f} B/cell)",
                    f"{r['load_1min']:.1f}",
                ])
            print(rows[-1], flush=True)
        plan = run_plan(Path(tmp)) if args.plan else None
    print()
    print(table(["cells", "terrain cpu/wall s", "setup+table cpu/wall s", "risk map cpu/wall s",
                 "peak MB after terrain", "after table", "peak MB (per cell)", "load"], rows))
    if plan:
        print()
        print(f"plan: rc {plan['returncode']}, wall {plan['wall_s']:.1f} s, cpu {plan['cpu_s']:.1f} s, "
              f"peak RSS {plan['peak_rss_mb']:.0f} MB, load {plan['load_1min']:.1f}")
        for line in plan["stdout"]:
            print("  " + line)
    info["loadavg_end"] = " ".join(f"{v:.2f}" for v in loadavg())
    print(f"\nloadavg_end: {info['loadavg_end']}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"machine": info, "source": args.source, "results": results, "plan": plan},
                                        indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
