"""Shared by the benchmark scripts: the machine and its load, medians, tables, JSON results.

The machine description is ``bench_terrain.machine()`` (uname, CPUs, CPU model, versions) plus
the load average, sampled before and after a measurement: these scripts run on shared machines,
and a number without the load it was measured under is hard to read.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Sequence

from bench_terrain import machine as _machine

RESULTS_DIR = Path(__file__).resolve().parent / "results"
TERRAINS_DIR = Path(__file__).resolve().parent.parent / "terrains"


def loadavg() -> tuple[float, float, float]:
    """1, 5 and 15 minute load averages (NaN where the OS has none)."""
    try:
        return os.getloadavg()
    except (AttributeError, OSError):
        return (math.nan, math.nan, math.nan)


def machine() -> dict[str, Any]:
    """What the numbers were measured on, and the load when the script started."""
    info: dict[str, Any] = dict(_machine())
    info["loadavg_start"] = " ".join(f"{v:.2f}" for v in loadavg())
    info["date"] = time.strftime("%Y-%m-%d %H:%M:%S %Z")
    return info


def print_machine(info: dict[str, Any], stream=None) -> None:
    stream = stream or sys.stdout
    for k, v in info.items():
        print(f"{k:>13}: {v}", file=stream)
    stream.flush()


def median(values: Sequence[float]) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return float(statistics.median(vals)) if vals else math.nan


def table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A fixed-width text table; numbers are expected pre-formatted as strings."""
    cells = [[str(c) for c in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(header)]
    out = ["  ".join(h.rjust(w) if i else h.ljust(w) for i, (h, w) in enumerate(zip(header, widths))),
           "  ".join("-" * w for w in widths)]
    for r in cells:
        out.append("  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths))))
    return "\n".join(out)


def fmt(v: float, spec: str = ".3g") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def write_json(name: str, path: "str | Path | None", doc: dict[str, Any]) -> Path:
    """Write ``doc`` to ``path`` (``""`` or None: benchmarks/results/<name>.json, git-ignored)."""
    target = Path(path) if path else RESULTS_DIR / f"{name}.json"
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(_clean(doc), indent=1, allow_nan=False, default=str) + "\n")
    return target


def _clean(obj: Any) -> Any:
    """NaN and inf to None (JSON has neither); numpy scalars to Python numbers."""
    if hasattr(obj, "item") and not isinstance(obj, (list, tuple, dict)):
        obj = obj.item()
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj
