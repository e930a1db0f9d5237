"""Benchmark the slip and risk models: scalar and batch evaluations per second.

One *evaluation* is slip ratio s and slip angle beta (Eqs. 3-4) and both CVaR risks rho(R_s),
rho(R_beta) (Eqs. 11-13) for one state (slope, heading, wheel speed, mass), the unit of the
issue's targets (scalar under 2 us; batch >= 10 million per second).

Measured paths:

- ``SlipModel.slip`` + ``RiskModel.risks`` on Python floats (the classes' scalar ``math`` path)
  and on numpy arrays of 1k .. 1M states (the vectorised path of the risk maps and plots);
- the step check's Python kernels (:mod:`ompl_slip.safety.step_check.kernels`: ``slip``, ``pose_risks``,
  ``step``), the reference of what OMPL's callbacks run per step, plus ``table.point_risk`` and
  ``checker.step_risks`` (cell lookup included), on the slope15 terrain's sloped cells.

Every timing is the median of ``--repeat`` passes over the same inputs, in this thread's CPU time
(min in brackets; the wall-clock median beside it); the scalar ones include the Python ``for``
loop, whose own cost per item is printed too.

Usage: ``python benchmarks/bench_model.py [--scalar 100000] [--batch 1000 100000 1000000]
[--repeat 7] [--json [PATH]]``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from _common import fmt, loadavg, machine, median, print_machine, table, write_json

from ompl_slip import RiskModel, Rover, SlipModel, slip_angle, slip_ratio

MASS = 50.0
MAX_SLOPE = math.radians(15.0)


def states(n: int, seed: int = 0):
    """n random states in the model's domain: slope, heading, omega arrays and the mass."""
    rng = np.random.default_rng(seed)
    rover = Rover(mass=MASS)
    g = rng.uniform(-MAX_SLOPE, MAX_SLOPE, n)
    p = rng.uniform(0.0, 0.5 * math.pi, n)
    w = rng.uniform(0.0, rover.omega_max, n)
    return g, p, w


def timed(fn, repeat: int) -> tuple[float, float, float]:
    """(median CPU, min CPU, median wall) time of ``fn()`` over ``repeat`` passes, s.

    CPU time is this thread's (``time.thread_time``): on a shared machine, time spent
    descheduled does not count, so it is steadier than wall time.
    """
    cpu, wall = [], []
    for _ in range(repeat):
        t0, u0 = time.perf_counter(), time.thread_time()
        fn()
        cpu.append(time.thread_time() - u0)
        wall.append(time.perf_counter() - t0)
    return median(cpu), min(cpu), median(wall)


def scalar_rows(n: int, repeat: int) -> list[dict]:
    model, risk = SlipModel(), RiskModel()
    g, p, w = states(n)
    pts = list(zip(g.tolist(), p.tolist(), w.tolist()))
    sb = [model.slip(a, b, c, MASS) for a, b, c in pts]
    slip, risks = model.slip, risk.risks
    k_m = MASS / model.reference_mass
    A, B = model.a, model.b

    def loop():
        for a, b, c in pts:
            pass

    def f_slip():
        for a, b, c in pts:
            slip(a, b, c, MASS)

    def f_risks():
        for s, b in sb:
            risks(s, b)

    def f_both():
        for a, b, c in pts:
            s, be = slip(a, b, c, MASS)
            risks(s, be)

    def f_pure():
        for a, b, c in pts:
            slip_ratio(a, b, c, k_m, A)
            slip_angle(a, b, c, k_m, B)

    rows = []
    for name, fn in (("for-loop alone", loop), ("SlipModel.slip (s, beta)", f_slip),
                     ("RiskModel.risks (both rho)", f_risks),
                     ("slip + risks (s, beta, both rho)", f_both),
                     ("slip_ratio + slip_angle (pure functions)", f_pure)):
        med, best, wall = timed(fn, repeat)
        rows.append({"path": name, "n": n, "ns_per_eval": med / n * 1e9, "ns_per_eval_min": best / n * 1e9,
                     "ns_per_eval_wall": wall / n * 1e9})
    return rows


def kernel_rows(n: int, repeat: int) -> list[dict]:
    """The checker's table kernels on slope15's sloped cells (OMPL imported here only)."""
    from ompl_slip.ompl.planning.solve import build_setup
    from ompl_slip.planning.problem import Problem
    from ompl_slip.terrain.scenarios import load_scenario

    sc = load_scenario("slope15")
    terrain = sc.terrain()
    rover = Rover(mass=MASS)
    setup = build_setup(Problem(terrain, (sc.start[0], sc.start[1], math.radians(sc.start[2])), sc.goal,
                                sc.goal_tolerance, rover=rover, slip_model=SlipModel(), risk=RiskModel(alpha=0.7)))
    checker = setup.checker
    t = checker.table
    from ompl_slip.safety.step_check import kernels as k

    m, cells = checker.model, memoryview(t.cells).cast("B").cast("d")
    rng = np.random.default_rng(3)
    # sloped, traversable cells: the ramp 6 <= y <= 14
    xs = rng.uniform(1.0, 19.0, 4 * n)
    ys = rng.uniform(6.5, 13.5, 4 * n)
    yaws = rng.uniform(-math.pi, math.pi, 4 * n)
    wls = rng.uniform(0.0, rover.omega_max, 4 * n)
    wrs = rng.uniform(0.0, rover.omega_max, 4 * n)
    pts = []
    for x, y, yaw, wl, wr in zip(xs.tolist(), ys.tolist(), yaws.tolist(), wls.tolist(), wrs.tolist()):
        if t.traversable(x, y):
            ts, tb = k.speed_factors(m, wl, wr)
            pts.append((t.index(x, y), math.cos(yaw), math.sin(yaw), ts, tb, x, y, yaw, wl, wr))
        if len(pts) == n:
            break
    n = len(pts)
    point_risk, step_risks = t.point_risk, checker.step_risks

    def loop():
        for c_, c, s, ts, tb, x, y, yaw, wl, wr in pts:
            pass

    def f_slip():
        for c_, c, s, ts, tb, x, y, yaw, wl, wr in pts:
            k.slip(m, cells, c_, c, s, ts, tb)

    def f_risk():
        for c_, c, s, ts, tb, x, y, yaw, wl, wr in pts:
            k.pose_risks(m, cells, x, y, c, s, ts, tb)

    def f_bound():
        for c_, c, s, ts, tb, x, y, yaw, wl, wr in pts:
            k.step(m, cells, x, y, yaw, wl, wr, 0.25)

    def f_point():
        for c_, c, s, ts, tb, x, y, yaw, wl, wr in pts:
            point_risk(x, y, yaw, 0.5 * (wl + wr))

    def f_step():
        for c_, c, s, ts, tb, x, y, yaw, wl, wr in pts:
            step_risks(x, y, yaw)

    rows = []
    for name, fn in (("for-loop alone", loop), ("kernels.slip (s, beta)", f_slip),
                     ("kernels.pose_risks (lookup + s, beta, both rho)", f_risk),
                     ("kernels.step (arc + risk bound over the step, Python)", f_bound),
                     ("table.point_risk (lookup + tanh + cos/sin + risk)", f_point),
                     ("checker.step_risks (lookup + risk, nominal speed)", f_step)):
        med, best, wall = timed(fn, repeat)
        rows.append({"path": name, "n": n, "ns_per_eval": med / n * 1e9, "ns_per_eval_min": best / n * 1e9,
                     "ns_per_eval_wall": wall / n * 1e9})
    del setup, checker
    return rows


def batch_rows(sizes: list[int], repeat: int) -> list[dict]:
    model, risk = SlipModel(), RiskModel()
    rows = []
    for n in sizes:
        g, p, w = states(n, seed=n)
        m = np.full(n, MASS)
        s, b = model.slip(g, p, w, m)
        for name, fn in (("SlipModel.slip", lambda: model.slip(g, p, w, m)),
                         ("RiskModel.risks", lambda: risk.risks(s, b)),
                         ("slip + risks", lambda: risk.risks(*model.slip(g, p, w, m)))):
            med, best, wall = timed(fn, repeat)
            rows.append({"path": name, "n": n, "evals_per_s": n / med, "evals_per_s_best": n / best,
                         "evals_per_s_wall": n / wall})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--scalar", type=int, default=100_000, help="states per scalar pass")
    parser.add_argument("--batch", type=int, nargs="+", default=[1_000, 100_000, 1_000_000])
    parser.add_argument("--repeat", type=int, default=7, help="passes per timing (median)")
    parser.add_argument("--no-kernels", action="store_true", help="skip the checker kernels (no OMPL)")
    parser.add_argument("--json", nargs="?", const="", default=None, metavar="PATH",
                        help="also write the results (default benchmarks/results/bench_model.json)")
    args = parser.parse_args(argv)

    info = machine()
    print_machine(info)
    scalar = scalar_rows(args.scalar, args.repeat)
    kernels = [] if args.no_kernels else kernel_rows(args.scalar, args.repeat)
    batch = batch_rows(args.batch, args.repeat)
    load_end = loadavg()

    def scalar_table(rows):
        return table(("path", "n", "ns/eval CPU [min]", "evals/s", "ns/eval wall"),
                     [(r["path"], r["n"], f"{r['ns_per_eval']:.0f} [{r['ns_per_eval_min']:.0f}]",
                       fmt(1e9 / r["ns_per_eval"], ",.0f"), f"{r['ns_per_eval_wall']:.0f}") for r in rows])

    print("\nScalar, SlipModel / RiskModel (Python floats, one call per state)")
    print(scalar_table(scalar))
    if kernels:
        print("\nScalar, the checker's table kernels on slope15's ramp (what OMPL's callbacks run)")
        print(scalar_table(kernels))
    print("\nBatch (numpy arrays, one call per array)")
    print(table(("path", "n", "evals/s CPU", "best evals/s", "ns/eval", "evals/s wall"),
                [(r["path"], f"{r['n']:,}", f"{r['evals_per_s']:,.0f}", f"{r['evals_per_s_best']:,.0f}",
                  f"{1e9 / r['evals_per_s']:.1f}", f"{r['evals_per_s_wall']:,.0f}") for r in batch]))
    both = next(r for r in scalar if r["path"].startswith("slip + risks"))
    big = max((r for r in batch if r["path"] == "slip + risks"), key=lambda r: r["n"])
    print(f"\ntargets: scalar slip + risks {both['ns_per_eval'] / 1e3:.2f} us (target < 2 us: "
          f"{'met' if both['ns_per_eval'] < 2000 else 'MISSED'}); batch {big['evals_per_s'] / 1e6:.1f} M/s "
          f"at n = {big['n']:,} (target >= 10 M/s: {'met' if big['evals_per_s'] >= 1e7 else 'MISSED'})")
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in load_end)}")
    if args.json is not None:
        path = write_json("bench_model", args.json, {"machine": info, "loadavg_end": load_end,
                                                     "scalar": scalar, "kernels": kernels, "batch": batch})
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
