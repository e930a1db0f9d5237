"""Risk-table build time and memory from 0.25M to 16M cells (issue 11.3, the checker's part).

Each size runs in a fresh Python process: synthetic slope and azimuth rasters (a smooth random
surface's slopes, 5 % holes, 2 % cells steeper than the model's domain) are made first, then
:func:`ompl_slip.safety.risk_table.build_risk_table` is timed (CPU and wall). Peak RSS is read from
``getrusage`` before and after the build: ``table peak`` is what the build added to the
process's peak (its temporaries and the (n, 4) float64 result, 32 bytes per cell).

Usage: ``python benchmarks/bench_risk_table.py [--sides 500 1000 2000 4000] [--json [PATH]]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from _common import loadavg, machine, print_machine, table, write_json

CHILD = r"""
import json, math, resource, sys, time
import numpy as np
from ompl_slip import RiskModel, SlipModel
from ompl_slip.safety.risk_table import build_risk_table

side = int(sys.argv[1])
rng = np.random.default_rng(side)
slope = np.abs(rng.normal(0.0, 0.12, (side, side)))
slope[rng.random((side, side)) < 0.02] = 0.6          # steeper than the domain
azimuth = rng.uniform(-math.pi, math.pi, (side, side))
ground = rng.random((side, side)) >= 0.05
slope[~ground] = np.nan
model, risk = SlipModel(), RiskModel(alpha=0.7)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0, c0 = time.perf_counter(), time.process_time()
t = build_risk_table(slope, azimuth, ground, (0.0, 0.0), 0.1, a=model.a, b=model.b, k_m=50.0 / 60.0,
                     max_slope=model.max_slope, s_th_up=risk.s_th_up, s_th_low=risk.s_th_low,
                     beta_th=risk.beta_th, bias_s=risk.slip_ratio_bias, bias_beta=risk.slip_angle_bias)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"cells": side * side, "wall_s": wall, "cpu_s": cpu, "rss_before_mb": before / 1024,
                  "rss_peak_mb": after / 1024, "table_mb": t.cells.nbytes / 2**20,
                  "traversable": float(np.isfinite(t.cells[:, 0]).mean())}))
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="+", default=[500, 1000, 2000, 4000])
    parser.add_argument("--json", nargs="?", const="", default=None, metavar="PATH")
    args = parser.parse_args(argv)
    info = machine()
    print_machine(info)
    rows = []
    for side in args.sides:
        out = subprocess.run([sys.executable, "-c", CHILD, str(side)], capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        row["load1"] = loadavg()[0]
        rows.append(row)
        print(f"{side} x {side}: {row['cpu_s']:.2f} s CPU", flush=True)
    print(table(("cells", "build CPU s", "build wall s", "RSS before build MB", "peak RSS MB", "table peak MB",
                 "table array MB", "load"),
                [(f"{r['cells'] / 1e6:g}M", f"{r['cpu_s']:.2f}", f"{r['wall_s']:.2f}", f"{r['rss_before_mb']:.0f}",
                  f"{r['rss_peak_mb']:.0f}", f"{r['rss_peak_mb'] - r['rss_before_mb']:.0f}", f"{r['table_mb']:.0f}",
                  f"{r['load1']:.1f}") for r in rows]))
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in loadavg())}")
    if args.json is not None:
        print(f"wrote {write_json('bench_risk_table', args.json, {'machine': info, 'rows': rows})}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
