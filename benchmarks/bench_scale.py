"""Scale of issue 34 (class 9): `fit` on 10^6 rows, and the first run of a campaign of 1,000 listed cases.

fit: a synthetic dataset of N rows (default 10^6; Table 2's model at uniformly drawn slopes,
headings, speeds and masses, plus N(0, 0.02) noise on both slips, seed 0) written as CSV, then
read (`read_dataset`) and fitted (`fit_slip_model`: the starts screened on 20,000 evenly spaced
rows, the best refined on all), wall and CPU time of each, and the fitted parameters against a
fit on a 200,000-row slice without screening when ``--compare`` is given.

campaign: 1,000 listed cases on slope15 (masses 20 + 0.06 i kg, so 1,000 distinct lower
bounds), one seed, a 1 s budget, the local executor with 2 workers: the time from
`run_campaign` to the first run handed to a worker, and to its first finished row (the run's
fresh process, its 1 s plan and the case's bound), after which the campaign is stopped.

    python benchmarks/bench_scale.py                   # both, 10^6 rows
    python benchmarks/bench_scale.py --rows 100000 --only fit
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import loadavg, machine, print_machine, write_json  # noqa: E402


class _FirstRow(Exception):
    """Raised by the progress callback at the first row: the measurement is done."""


def bench_fit(rows: int, folder: Path, compare: bool) -> dict:
    import numpy as np

    from ompl_slip.models.dataset import read_dataset
    from ompl_slip.models.fitting import fit_slip_model
    from ompl_slip.models.slip_model import SlipModel

    rng = np.random.default_rng(0)
    slope, heading = rng.uniform(-20, 20, rows), rng.uniform(0, 90, rows)
    omega, mass = rng.uniform(0.1, 1.0, rows), rng.uniform(20, 100, rows)
    s, b = SlipModel().slip(np.radians(slope), np.radians(heading), omega, mass)
    s, b = s + rng.normal(0, 0.02, rows), b + rng.normal(0, 0.02, rows)
    path = folder / "data.csv"
    with open(path, "w") as fh:
        fh.write("slope_deg,heading_deg,omega_radps,mass_kg,slip_ratio,slip_angle_rad\n")
        np.savetxt(fh, np.column_stack([slope, heading, omega, mass, s, b]), delimiter=",", fmt="%.10g")
    out = {"rows": rows, "load_before": loadavg()[0]}
    c0, w0 = time.process_time(), time.perf_counter()
    data = read_dataset(path)
    c1, w1 = time.process_time(), time.perf_counter()
    stages = []
    result = fit_slip_model(data, progress=lambda what: stages.append((time.perf_counter() - w1, what)))
    c2, w2 = time.process_time(), time.perf_counter()
    out.update(read_wall_s=w1 - w0, read_cpu_s=c1 - c0, fit_wall_s=w2 - w1, fit_cpu_s=c2 - c1,
               a=list(result.model.a), b=list(result.model.b), success=result.success,
               progress_lines=len(stages), longest_silence_s=max(
                   np.diff([0.0] + [t for t, _ in stages] + [w2 - w1])), load_after=loadavg()[0])
    if compare:
        part = min(rows, 200_000)
        ref = fit_slip_model(type(data)(*(getattr(data, f)[:part] for f in
                                          ("slope", "heading", "omega", "mass", "slip_ratio", "slip_angle"))),
                             screen_rows=part)
        out["reference_a"], out["reference_b"] = list(ref.model.a), list(ref.model.b)
    return out


def bench_campaign(cases: int) -> dict:
    from ompl_slip.campaign import Campaign, Case, Site, run_campaign
    from ompl_slip.campaign.engine import LocalExecutor

    class Timed(LocalExecutor):
        """The local executor, noting when the first run (not a bound) is handed to a worker."""

        def submit(self, task, run, terrain, keep_path, attempt):
            if task.__name__ != "case_bound" and "submitted" not in first:
                first["submitted"] = time.perf_counter() - t0
            return super().submit(task, run, terrain, keep_path, attempt)

    campaign = Campaign(sites=(Site("slope15", scenario="slope15"),), seeds=(0,), time_limit=1.0,
                        cases=tuple(Case(f"c{i}", mass=20.0 + 0.06 * i) for i in range(cases)))
    first = {}
    t0 = time.perf_counter()

    def progress(p):
        first["t"] = time.perf_counter() - t0
        first["status"] = p.row["status"]
        raise _FirstRow

    load0 = loadavg()[0]
    try:
        with Timed(2) as ex:
            run_campaign(campaign, executor=ex, progress=progress, parquet=False)
    except _FirstRow:
        pass
    return {"cases": cases, "first_submitted_s": first.get("submitted"), "first_row_s": first.get("t"),
            "first_status": first.get("status"),
            "stopped_after_s": time.perf_counter() - t0, "load_before": load0, "load_after": loadavg()[0]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rows", type=int, default=1_000_000)
    p.add_argument("--cases", type=int, default=1000)
    p.add_argument("--only", choices=("fit", "campaign"), default=None)
    p.add_argument("--compare", action="store_true", help="also fit 200,000 rows without screening")
    p.add_argument("--json", nargs="?", const="", default=None, metavar="PATH")
    args = p.parse_args(argv)
    info = machine()
    print_machine(info)
    doc = {"machine": info}
    if args.only in (None, "campaign"):
        doc["campaign"] = c = bench_campaign(args.cases)
        print(f"campaign of {c['cases']} listed cases: first run submitted after {c['first_submitted_s']:.2f} s, "
              f"first row after {c['first_row_s']:.1f} s "
              f"({c['first_status']}), stopped after {c['stopped_after_s']:.1f} s; load {c['load_before']:.1f} -> "
              f"{c['load_after']:.1f}", flush=True)
    if args.only in (None, "fit"):
        with tempfile.TemporaryDirectory() as folder:
            doc["fit"] = f = bench_fit(args.rows, Path(folder), args.compare)
        print(f"fit of {f['rows']} rows: read {f['read_wall_s']:.1f} s wall ({f['read_cpu_s']:.1f} s CPU), fit "
              f"{f['fit_wall_s']:.1f} s wall ({f['fit_cpu_s']:.1f} s CPU), {f['progress_lines']} progress lines, "
              f"longest silence {f['longest_silence_s']:.1f} s; load {f['load_before']:.1f} -> {f['load_after']:.1f}")
        print("  a = " + " ".join(f"{v:.5g}" for v in f["a"]) + "; b = " + " ".join(f"{v:.5g}" for v in f["b"]))
        if "reference_a" in f:
            print("  reference (200,000 rows, all starts on all rows): a = "
                  + " ".join(f"{v:.5g}" for v in f["reference_a"]) + "; b = "
                  + " ".join(f"{v:.5g}" for v in f["reference_b"]))
    if args.json is not None:
        write_json("scale", args.json or None, doc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
