"""Uncertain inputs (#21): the box's risk against Monte Carlo, and nominal vs aware plans driven in
worlds drawn from the declared errors.

Arms (all by default; ``--arm NAME`` for one):

- ``agreement``: the package's risk (:func:`ompl_slip.safety.riskmap.point_risks`) against a Monte-Carlo
  CVaR of 10^5 draws on a grid over the model's domain (slopes 0-17 deg, 9 headings, 3 wheel
  speeds, 40 and 80 kg), the validated sigmas and alpha in {0.1, 0.5, 0.7, 0.9, 0.95}, model error
  sigma 0 and 0.1: worst excess (absolute; relative where the CVaR >= 0.5) and median slack.
  ``--quick`` uses a coarser grid.
- ``plans``: slope15 and a 40 m real-DEM-like site (0.5 m posts), slope sigma 2 deg and mass sigma
  10 kg, ``--seeds`` seeds (default 20): per plan the realised CVaR (2000 runs), exceedance shares,
  duration and duration / bound, nominal vs aware; and planning time.
- ``sweep``: slope15, alpha in {0.5, 0.7, 0.9} x slope sigma in {1, 2} deg (mass sigma 10 kg),
  5 seeds: duration against exceedance for nominal and aware plans, drawn to ``--figure``.
- ``domain`` (issue 30): the moment bound (the checker's point value) over a Monte-Carlo CVaR of
  20 000 draws (with 3 of its standard errors) on a grid over the model's domain (slopes 0-17 deg,
  9 headings, 3 speeds, 40 and 80 kg), six sets of sigmas, alpha in {0.3, 0.7, 0.9}, model error
  0.1 and 0.05: the worst excess, the median, 90th percentile and largest ratio bound / MC.
- ``margin`` (issue 30): slope15, cross12 (the cross_slope scenario) and dem40 under slope 2 deg,
  heading 3 deg, mass 10 kg, wheel speed 5 % (alpha 0.7, 50 kg), ``--seeds`` seeds, RRT
  ``--rrt`` s + optimise ``--opt`` s: the aware plan's duration, realised CVaR and lower-bound
  ratio against the nominal plan slowed uniformly (wheel speeds x f, durations / f) until its
  realised CVaR is 0.95, and (slope15) the straight climb at the MC-safe ramp speed.

Prints one JSON line per arm. Run: ``python benchmarks/bench_uncertainty.py [--arm plans]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from ompl_slip import Problem, RiskModel, SlipModel, Terrain, plan
from ompl_slip.safety.riskmap import point_risks
from ompl_slip.safety.robustness import point_cvar, robustness
from ompl_slip.terrain.scenarios import load_scenario
from ompl_slip.terrain.synthetic import dem_site
from ompl_slip.safety.uncertainty import VALIDATED, InputUncertainty

MODEL = SlipModel()
ERRORS = InputUncertainty(slope=2.0, mass=10.0)


def arm_agreement(quick: bool) -> dict:
    z = np.random.default_rng(3).standard_normal((5, 100_000))
    v = VALIDATED
    sigmas = [InputUncertainty(slope=v["slope_deg"]), InputUncertainty(heading=v["heading_deg"]),
              InputUncertainty(mass=v["mass_kg"]), InputUncertainty(speed=v["speed"]),
              InputUncertainty(v["slope_deg"], v["heading_deg"], v["mass_kg"], v["speed"]),
              InputUncertainty(1.0, 2.0, 5.0, 0.02)]
    slopes = (0, 5, 15) if quick else (0, 2, 5, 10, 15, 17)
    headings = np.linspace(0, math.pi, 5 if quick else 9)
    worst, rel, slack, cases = [-math.inf, -math.inf], [-math.inf, -math.inf], [], 0
    t0 = time.perf_counter()
    for alpha in (0.1, 0.5, 0.7, 0.9, 0.95):
        for sig in (0.0, 0.1):
            risk = RiskModel(alpha=alpha, sigma_s=sig, sigma_beta=sig)
            for unc in sigmas:
                for gdeg in slopes:
                    for d in headings:
                        for om in (0.3, 1.0, 2.0):
                            for m in (40.0, 80.0):
                                g = math.radians(gdeg)
                                ps, pb = (float(x) for x in point_risks(MODEL, risk, unc, g, d, om, m))
                                if not math.isfinite(ps):
                                    continue
                                cases += 1
                                for j, (mc, pv) in enumerate(zip(point_cvar(MODEL, risk, unc, g, d, om, m, z), (ps, pb))):
                                    worst[j] = max(worst[j], mc - pv)
                                    slack.append(pv - mc)
                                    if mc >= 0.5:
                                        rel[j] = max(rel[j], (mc - pv) / pv)
    return {"arm": "agreement", "cases": cases, "draws": z.shape[1],
            "worst_excess_s": worst[0], "worst_excess_beta": worst[1],
            "worst_relative_excess_s_where_cvar_ge_0.5": rel[0], "worst_relative_excess_beta_where_cvar_ge_0.5": rel[1],
            "median_slack": float(np.median(slack)), "p90_slack": float(np.percentile(slack, 90)),
            "seconds": time.perf_counter() - t0}


def _site() -> tuple[Terrain, tuple, tuple]:
    terrain = Terrain.from_mesh(dem_site(40.0, 40.0, post=0.5, max_slope_deg=15.0, seed=7), 0.25)
    return terrain, (5.0, 5.0, math.radians(45.0)), (35.0, 35.0)


def _one(problem_nominal, problem_aware, seed, runs, time_limit):
    row = {}
    for name, prob in (("nominal", problem_nominal), ("aware", problem_aware)):
        t0 = time.perf_counter()
        r = plan(prob, planner="RRT", time_limit=time_limit, seed=seed, first_solution=True)
        wall = time.perf_counter() - t0
        if not r.solved:
            row[name] = {"solved": False, "plan_s": wall}
            continue
        mc = robustness(problem_aware, r.states, r.controls, r.durations, runs=runs, seed=seed)
        row[name] = {"solved": True, "plan_s": wall, "duration_s": r.duration, "bound_s": r.duration_lower_bound_s,
                     "ratio": r.duration / r.duration_lower_bound_s, "max_cvar": mc.max_cvar,
                     "cvar_below_one": mc.cvar_below_one, "exceed_samples": mc.exceed_samples,
                     "exceed_runs": mc.exceed_runs}
    return row


def _summary(rows, name):
    ok = [r[name] for r in rows if r[name]["solved"]]
    med = lambda key: float(np.median([o[key] for o in ok])) if ok else None  # noqa: E731
    return {"solved": len(ok), "of": len(rows), "cvar_below_one": sum(o["cvar_below_one"] for o in ok),
            "max_cvar_median": med("max_cvar"), "max_cvar_max": max((o["max_cvar"] for o in ok), default=None),
            "exceed_samples_median": med("exceed_samples"), "exceed_runs_median": med("exceed_runs"),
            "duration_median_s": med("duration_s"), "ratio_median": med("ratio"), "plan_s_median": med("plan_s")}


def arm_plans(seeds: int, runs: int) -> dict:
    out = {"arm": "plans", "errors": ERRORS.as_dict(), "runs": runs, "terrains": {}}
    sc = load_scenario("slope15")
    site = _site()
    for name, (terrain, start, goal), limit in (("slope15", (sc.terrain(), (10.0, 3.0, math.pi / 2), (10.0, 17.0)), 30.0),
                                                ("dem40", site, 60.0)):
        nominal = Problem(terrain, start, goal)
        aware = Problem(terrain, start, goal, uncertainty=ERRORS)
        rows = [_one(nominal, aware, seed, runs, limit) for seed in range(seeds)]
        out["terrains"][name] = {"nominal": _summary(rows, "nominal"), "aware": _summary(rows, "aware"),
                                 "bound_nominal_s": nominal.lower_bound().seconds,
                                 "bound_aware_s": aware.lower_bound().seconds}
    return out


def arm_sweep(seeds: int, runs: int, figure: str | None) -> dict:
    sc = load_scenario("slope15")
    terrain = sc.terrain()
    start, goal = (10.0, 3.0, math.pi / 2), (10.0, 17.0)
    points = []
    for alpha in (0.5, 0.7, 0.9):
        for slope in (1.0, 2.0):
            unc = InputUncertainty(slope=slope, mass=10.0)
            risk = RiskModel(alpha=alpha)
            nominal = Problem(terrain, start, goal, risk=risk)
            aware = Problem(terrain, start, goal, risk=risk, uncertainty=unc)
            rows = [_one(nominal, aware, seed, runs, 30.0) for seed in range(seeds)]
            for kind in ("nominal", "aware"):
                s = _summary(rows, kind)
                points.append({"alpha": alpha, "slope_sigma": slope, "kind": kind, **s})
    if figure:
        from matplotlib.figure import Figure

        from ompl_slip.plotting import plot_robustness_tradeoff

        fig = Figure(figsize=(6.4, 4.4), layout="constrained")
        plot_robustness_tradeoff(points, ax=fig.subplots())
        fig.savefig(figure, dpi=110)
    return {"arm": "sweep", "points": points, "figure": figure}


def arm_domain() -> dict:
    from ompl_slip.safety.robustness import realised_factors

    z = np.random.default_rng(3).standard_normal((5, 20_000))
    g, d, om, ms = (a.ravel() for a in np.meshgrid(np.radians([0, 2, 5, 10, 15, 17]), np.linspace(0, math.pi, 9),
                                                   [0.3, 1.0, 2.0], [40.0, 80.0], indexing="ij"))
    sigmas = [InputUncertainty(2.0, 3.0, 10.0, 0.05), InputUncertainty(3.0, 5.0, 20.0, 0.1),
              InputUncertainty(1.0, 2.0, 5.0, 0.02), InputUncertainty(slope=3.0), InputUncertainty(mass=20.0),
              InputUncertainty(heading=5.0)]
    ratios, worst, t0 = [], -math.inf, time.perf_counter()
    n = z.shape[1]
    for alpha in (0.3, 0.7, 0.9):
        k = int(math.ceil((1.0 - alpha) * n))
        for sig in (0.1, 0.05):
            risk = RiskModel(alpha=alpha, sigma_s=sig, sigma_beta=sig)
            for u in sigmas:
                for mass in (40.0, 80.0):
                    sel = ms == mass
                    ps, pb = point_risks(MODEL, risk, u, g[sel], d[sel], om[sel], mass)
                    ok = np.isfinite(ps)
                    G = np.clip(g[sel][ok][:, None] + math.radians(u.slope) * z[0], -MODEL.max_slope, MODEL.max_slope)
                    D = d[sel][ok][:, None] + math.radians(u.heading) * z[1]
                    O = om[sel][ok][:, None] * (1.0 + u.speed * z[2])
                    M = np.clip(mass + u.mass * z[3], 1e-9, None)[None, :]
                    for bound, r in zip((ps[ok], pb[ok]), realised_factors(MODEL, risk, G, D, O, M, z[4][None, :])):
                        tail = np.partition(r, n - k, axis=1)[:, n - k:]
                        mc, se = tail.mean(axis=1), tail.std(axis=1, ddof=1) / math.sqrt(k)
                        worst = max(worst, float(np.max(mc - 3.0 * se - bound)))
                        ratios.append(bound / mc)
    r = np.concatenate(ratios)
    return {"arm": "domain", "cases": int(r.size), "draws": n, "worst_excess_over_3se": worst,
            "ratio_median": float(np.median(r)), "ratio_p90": float(np.quantile(r, 0.9)), "ratio_max": float(r.max()),
            "ratio_min": float(r.min()), "seconds": time.perf_counter() - t0}


MARGIN_ERRORS = InputUncertainty(slope=2.0, heading=3.0, mass=10.0, speed=0.05)


def _realised(problem, states, controls, durations, runs, seed=1):
    return robustness(problem, states, controls, durations, runs=runs, seed=seed).max_cvar


def _slowed(problem, r, runs, target=0.95):
    """The largest uniform factor f (wheel speeds x f, durations / f) whose realised CVaR <= target
    (bisection, 7 steps, common random numbers): (duration / f, f, its realised CVaR)."""
    states, c, d = r.states, np.asarray(r.controls), np.asarray(r.durations)
    lo, hi, best = 0.0, 1.0, None
    if _realised(problem, states, c, d, runs) <= target:
        return float(d.sum()), 1.0, _realised(problem, states, c, d, runs)
    for _ in range(7):
        f = 0.5 * (lo + hi)
        v = _realised(problem, states, c * f, d / f, runs)
        if v <= target:
            lo, best = f, v
        else:
            hi = f
    return float(d.sum() / lo) if lo > 0 else math.inf, lo, best


def _straight_climb(problem, runs, target=0.95):
    """slope15 straight up x = 10: the flats at the rover's top speed, the ramp (y 5.9 to 14.1) at the
    largest constant speed whose realised CVaR <= target (bisection): (duration, ramp speed, CVaR)."""
    rover = problem.rover
    r, top = rover.wheel_radius, rover.omega_max
    y0, y1 = problem.start[1], problem.goal[1] - 0.5 * problem.goal_tolerance

    def path(om):
        legs = [(y0, 5.9, top), (5.9, 14.1, om), (14.1, y1, top)]
        states = [[10.0, y0, math.pi / 2]] + [[10.0, b, math.pi / 2] for _, b, _ in legs]
        return (np.array(states), np.array([[w, w] for *_, w in legs]),
                np.array([(b - a) / (w * r) for a, b, w in legs]))

    lo, hi, best = 0.0, top, None
    for _ in range(9):
        om = 0.5 * (lo + hi)
        v = _realised(problem, *path(om), runs)
        if v <= target:
            lo, best = om, v
        else:
            hi = om
    return float(path(lo)[2].sum()), lo * r, best


def arm_margin(seeds: int, runs: int, rrt: float, opt: float, only=None, first_seed: int = 0) -> dict:
    import os

    sc, cross = load_scenario("slope15"), load_scenario("cross_slope")
    cases = (("slope15", sc.terrain(), (10.0, 3.0, math.pi / 2), (10.0, 17.0), rrt),
             ("cross12", cross.terrain(), (10.0, 2.0, math.pi / 2), (10.0, 18.0), rrt),
             ("dem40", *_site(), 3.0 * rrt))
    out = {"arm": "margin", "errors": MARGIN_ERRORS.as_dict(), "runs": runs, "rrt_s": rrt, "optimize_s": opt,
           "load_average": os.getloadavg(), "cases": {}}
    for name, terrain, start, goal, limit in cases:
        if only and name not in only:
            continue
        nominal = Problem(terrain, start, goal)
        aware = Problem(terrain, start, goal, uncertainty=MARGIN_ERRORS)
        rows = []
        for seed in range(first_seed, first_seed + seeds):
            row = {"seed": seed}
            ra = plan(aware, planner="RRT", time_limit=limit, seed=seed, optimize=opt)
            if ra.solved:
                row.update(aware_s=ra.duration, aware_cvar=_realised(aware, ra.states, ra.controls, ra.durations, runs),
                           aware_bound_ratio=ra.duration / ra.duration_lower_bound_s)
            rn = plan(nominal, planner="RRT", time_limit=limit, seed=seed, optimize=opt)
            if rn.solved:
                row["nominal_s"] = rn.duration
                row["nominal_cvar"] = _realised(aware, rn.states, rn.controls, rn.durations, runs)
                row["slowed_s"], row["slowed_factor"], row["slowed_cvar"] = _slowed(aware, rn, runs)
            print(json.dumps({name: row}), flush=True)
            rows.append(row)
        entry = {"rows": rows, "lower_bound_s": aware.lower_bound().seconds}
        if name == "slope15":
            entry["straight_s"], entry["straight_ramp_speed_mps"], entry["straight_cvar"] = _straight_climb(aware, runs)
        out["cases"][name] = entry
    out["load_average_end"] = os.getloadavg()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    ap.add_argument("--arm", choices=("agreement", "plans", "sweep", "domain", "margin"), default=None)
    ap.add_argument("--rrt", type=float, default=10.0, help="margin arm: RRT time limit (s; dem40 3x)")
    ap.add_argument("--opt", type=float, default=10.0, help="margin arm: optimisation budget (s)")
    ap.add_argument("--cases", nargs="*", default=None, help="margin arm: slope15 cross12 dem40 (default all)")
    ap.add_argument("--first-seed", type=int, default=0, help="margin arm: the first seed")
    ap.add_argument("--quick", action="store_true", help="coarser agreement grid")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--runs", type=int, default=2000)
    ap.add_argument("--figure", default="docs/figures/robustness_tradeoff.png")
    args = ap.parse_args()
    arms = [args.arm] if args.arm else ["agreement", "plans", "sweep"]
    for arm in arms:
        if arm == "agreement":
            res = arm_agreement(args.quick)
        elif arm == "plans":
            res = arm_plans(args.seeds, args.runs)
        elif arm == "domain":
            res = arm_domain()
        elif arm == "margin":
            res = arm_margin(args.seeds, args.runs, args.rrt, args.opt, args.cases, args.first_seed)
        else:
            res = arm_sweep(min(args.seeds, 5), min(args.runs, 1000), args.figure)
        print(json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
