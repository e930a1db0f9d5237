"""Online adaptation (#22): drive, learn the soil, re-check, re-plan, against the fixed-model baseline.

For slope15 and a 40 m real-DEM-like site (0.5 m posts; ``--terrains``), two truth worlds (a
looser soil with 1.4 x the slip amplitudes, and the planner's own model) and ``--seeds`` seeds
(default 20), each drive is run with adaptation and without (the fixed-model baseline: the same
loop and re-checks, no learning). Per (terrain, world, mode): runs whose true risk stayed below 1
at every executed step, arrivals, which runs stopped and why, median arrival time against the lower
bound computed with the true model, re-plans and their worst latency; the estimator's update time;
the parameter error against driven time; and a windowed SLSQP re-fit of all ten parameters on the
same telemetry (the last 200 accepted observations) for comparison.

Prints one JSON line per terrain. Run: ``python benchmarks/bench_adaptation.py [--seeds 20]``.

``--near-optimum`` (issue 29): the drive's arrival on slope15 with anytime plans (the default) in
soils 1.45 x, 1.4 x and 1.0 x the model's slip amplitudes, against the reference (a plan optimised
*with* the true soil, slip-aware, before any drive: ``plan_anytime`` with the true model and no
box, the best of two seeds; and, for the issue's numbers, the ideal-motion plan optimised with the
true soil) and the true-soil bound (the certified bound with the true soil and the slip-aware
motion, the slip the true model's own within 4.5 sd of the world's noise, as ``drive`` reports it;
beside it the same without noise, the bound for any safe slip, and the ideal-motion bound). Each
drive's worst true risk, re-plans, improvements and wall time; ``--modes`` adds the drive before
anytime planning (``first``), the fixed-model baseline (``fixed``) and the adaptive drive before issue
29.3 (``posterior``: the posterior's box at each instant instead of the confidence sequence, the
thresholds 5 % tighter in plans, ``narrowed`` and ``anticipate`` off); ``--modes ""`` computes only
the references, ``--reference-time 0`` skips them (to run seeds in parallel processes). One JSON
line per drive and a summary per (soil, mode). Run:
``python benchmarks/bench_adaptation.py --near-optimum --soils 1.45 --seeds 1-5``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from ompl_slip import SlipModel, Terrain
from ompl_slip.models.dataset import SlipDataset
from ompl_slip.adaptation.drive import drive
from ompl_slip.models.fitting import fit_slip_model
from ompl_slip.safety.lower_bound import lower_bound
from ompl_slip.adaptation.online_estimator import ConfidenceSequence, OnlineSlipEstimator
from ompl_slip.terrain.scenarios import load_scenario
from ompl_slip.terrain.synthetic import dem_site
from ompl_slip.adaptation.truth_world import TruthWorld, looser

CHECKPOINTS = (10.0, 30.0, 60.0, 120.0, 240.0)


def _terrains(names):
    out = {}
    if "slope15" in names:
        out["slope15"] = (load_scenario("slope15").terrain(), (10.0, 3.0, math.pi / 2), (10.0, 17.0))
    if "dem40" in names:
        t = Terrain.from_mesh(dem_site(40.0, 40.0, post=0.5, max_slope_deg=15.0, seed=7), 0.25)
        out["dem40"] = (t, (5.0, 5.0, math.radians(45.0)), (35.0, 35.0))
    return out


def _errors(result, truth):
    """Relative error of a1 and b1 at the checkpoints of driven time."""
    rows = {}
    for c in CHECKPOINTS:
        before = [p for t, p in result.estimates if t <= c]
        if before:
            p = before[-1]
            rows[f"{c:g}s"] = (abs(p["a1"] / truth.a[0] - 1.0), abs(p["b1"] / truth.b[0] - 1.0))
    return rows


def _window_fit(result, model, n=200):
    """SLSQP re-fit of all ten on the last n accepted-looking observations (finite, |s| < 0.9, moving)."""
    tel = [x for x in result.telemetry if all(math.isfinite(v) for v in (x.slip_ratio, x.slip_angle))
           and abs(x.slip_ratio) < 0.9 and x.omega > 0.0][-n:]
    if len(tel) < 20:
        return None
    data = SlipDataset(slope=np.array([x.slope for x in tel]), heading=np.array([x.heading for x in tel]),
                       omega=np.array([x.omega for x in tel]), mass=np.array([x.mass for x in tel]),
                       slip_ratio=np.array([x.slip_ratio for x in tel]), slip_angle=np.array([x.slip_angle for x in tel]))
    w = time.perf_counter()
    fit = fit_slip_model(data, initial=model)
    return time.perf_counter() - w, fit


def _update_time(result, model):
    est = OnlineSlipEstimator(model)
    tel = result.telemetry
    w = time.perf_counter()
    for x in tel:
        est.update(x)
    return (time.perf_counter() - w) / max(1, len(tel))


def _seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = (int(v) for v in text.split("-"))
        return list(range(a, b + 1))
    return [int(v) for v in text.split(",")]


def near_optimum(args) -> None:
    """The drive's arrival against the optimised true-soil plan and the true-soil bound (module docstring)."""
    from ompl_slip import Problem, plan
    from ompl_slip.adaptation.drive import TRUE_BOUND_NOISE_SD, AnytimeSettings, plan_anytime, true_bound

    terrain, start, goal = _terrains(["slope15"])["slope15"]
    prior = SlipModel()
    for factor in (float(v) for v in args.soils.split(",")):
        truth_model = looser(prior, factor)
        bound = true_bound(terrain, start, goal, 0.5, TruthWorld(terrain, truth_model))
        bounds = {"true_s": bound, "noise_sd": TRUE_BOUND_NOISE_SD,
                  "noise_free_s": lower_bound(terrain, start, goal, 0.5, slip_model=truth_model, motion="slip",
                                              slip_margin=(0.0, 0.0)).seconds,
                  "any_safe_slip_s": lower_bound(terrain, start, goal, 0.5, slip_model=truth_model,
                                                 motion="slip").seconds,
                  "ideal_s": lower_bound(terrain, start, goal, 0.5, slip_model=truth_model, motion="ideal").seconds}
        print(json.dumps({"soil": factor, "bounds": bounds}), flush=True)
        problem = Problem(terrain, start, goal, 0.5, slip_model=truth_model, propagator="slip")
        refs, ref, ideal = [], None, None
        for k, seed in enumerate((101, 102) if args.reference_time > 0 else ()):
            w = time.perf_counter()
            res, rec = plan_anytime(problem, args.reference_time, seed=seed, seeds_ompl=k == 0)
            refs.append({"seed": seed, "solved": res.solved, "duration_s": res.duration if res.solved else None,
                         "verified": bool(res.solved and res.verify().passed), "capped": rec["capped"],
                         "wall_s": time.perf_counter() - w})
            print(json.dumps({"soil": factor, "reference": refs[-1]}), flush=True)
        if refs:
            ideal = plan(terrain, start, goal, slip_model=truth_model, seed=101, time_limit=10.0,
                         optimize=args.reference_time, isolate=True)
            ref = min(r["duration_s"] for r in refs if r["solved"])
        sequence = ConfidenceSequence()
        known = {"anytime": ("anytime", True, AnytimeSettings(), sequence),
                 "posterior": ("anytime, posterior box", True,
                               AnytimeSettings(plan_margin=0.05, narrowed=0.0, anticipate=0.0), None),
                 "fixed": ("anytime fixed model", False, AnytimeSettings(), sequence),
                 "first": ("first solution", True, AnytimeSettings(first_solution=True), sequence)}
        modes = [known[m] for m in args.modes.split(",") if m]
        for label, adapt, settings, confidence in modes:
            rows = []
            for seed in _seeds(args.seeds):
                w = time.perf_counter()
                r = drive(terrain, start, goal, TruthWorld(terrain, truth_model, seed=seed), adapt=adapt, seed=seed,
                          plan_time=args.plan_time, replan_budget=1.0, anytime=settings, confidence=confidence)
                rows.append({"seed": seed, "arrived": r.arrived, "stopped": r.stopped, "time_s": r.time_s,
                             "over_reference": r.time_s / ref if r.arrived and ref else None,
                             "over_bound": r.bound_ratio, "max_true_rho": r.max_true_rho, "safe": r.safe,
                             "first_plan_s": r.first_plan_duration_s, "replans": len(r.replans),
                             "stood_s": float(r.durations[np.abs(r.controls).sum(axis=1) == 0].sum()),
                             "improvements_kept": sum(1 for x in r.improvements if x["kept"]),
                             "improvements": len(r.improvements),
                             "capped": sum(1 for x in r.replans + r.improvements + r.first_plan if x.get("capped")),
                             "failed_replans": sum(1 for x in r.replans if not x["solved"]),
                             "repaired_replans": sum(1 for x in r.replans if x.get("from") == "the current plan, made safe"),
                             "true_bound_s": r.true_bound_s, "wall_s": time.perf_counter() - w,
                             "load": open("/proc/loadavg").read().split()[:3],
                             "final_bounds": ({k: r.estimates[-1][1][k] / v for k, v in
                                               (("bound_a1", truth_model.a[0]), ("bound_b1", truth_model.b[0]))
                                               if k in r.estimates[-1][1]} if r.estimates else None)})
                print(json.dumps({"soil": factor, "mode": label, **rows[-1]}), flush=True)
            arrived = [x for x in rows if x["arrived"]]
            print(json.dumps({
                "soil": factor, "mode": label, "summary": True, "plan_time_s": args.plan_time,
                "bounds": bounds, "reference_s": ref, "references": refs,
                "ideal_optimised_plan_s": ideal.duration if ideal is not None and ideal.solved else None,
                "runs": len(rows), "arrived": len(arrived), "safe": sum(x["safe"] for x in rows),
                "within_1.3_reference": sum(1 for x in arrived if x["time_s"] <= 1.3 * ref) if ref else None,
                "time_s": [round(x["time_s"], 1) for x in rows],
                "time_median_s": float(np.median([x["time_s"] for x in arrived])) if arrived else None,
                "over_reference_median": float(np.median([x["over_reference"] for x in arrived])) if arrived and ref else None,
                "over_bound_median": float(np.median([x["over_bound"] for x in arrived])) if arrived else None,
                "max_true_rho": [round(x["max_true_rho"], 3) for x in rows]}), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="20", help="a count (the adaptation table), or for --near-optimum "
                                                   "a list or range of seeds (1-5)")
    ap.add_argument("--terrains", default="slope15,dem40")
    ap.add_argument("--near-optimum", action="store_true", help="the issue-29 table (module docstring)")
    ap.add_argument("--soils", default="1.45,1.4,1.0", help="--near-optimum: true amplitude factors")
    ap.add_argument("--plan-time", type=float, default=10.0, help="--near-optimum: first plan's budget [s]")
    ap.add_argument("--reference-time", type=float, default=30.0, help="--near-optimum: reference plan's budget [s]")
    ap.add_argument("--modes", default="anytime", help="--near-optimum: anytime (the default drive), fixed (its "
                                                        "fixed-model baseline), first (the drive before anytime)")
    args = ap.parse_args()
    if args.near_optimum:
        near_optimum(args)
        return
    args.seeds = int(args.seeds)
    prior = SlipModel()
    for name, (terrain, start, goal) in _terrains(args.terrains.split(",")).items():
        out = {"terrain": name, "seeds": args.seeds, "worlds": {}}
        for world, factor in (("looser_1.4", 1.4), ("equal", 1.0)):
            truth_model = looser(prior, factor)
            bound = lower_bound(terrain, start, goal, 0.5, slip_model=truth_model, motion="slip").seconds
            modes = {}
            for adapt in (True, False):
                rows, errs, fits, updates = [], [], [], []
                for seed in range(args.seeds):
                    tw = TruthWorld(terrain, truth_model, seed=seed)
                    w = time.perf_counter()
                    try:
                        r = drive(terrain, start, goal, tw, adapt=adapt, seed=seed, plan_time=60.0,
                                  replan_budget=1.0 if name == "slope15" else 5.0)
                    except Exception as exc:          # noqa: BLE001 - a benchmark records what failed
                        rows.append({"seed": seed, "error": str(exc)})
                        continue
                    rows.append({"seed": seed, "safe": r.safe, "arrived": r.arrived, "stopped": r.stopped,
                                 "time_s": r.time_s, "first_plan_s": r.first_plan_duration_s,
                                 "max_true_rho": r.max_true_rho, "replans": len(r.replans),
                                 "max_latency_s": max((x["latency_s"] for x in r.replans), default=0.0),
                                 "wall_s": time.perf_counter() - w})
                    if adapt:
                        errs.append(_errors(r, truth_model))
                        updates.append(_update_time(r, prior))
                        if seed < 5:
                            wf = _window_fit(r, prior)
                            if wf is not None:
                                fits.append({"seconds": wf[0], "a1_error": abs(wf[1].model.a[0] / truth_model.a[0] - 1),
                                             "b1_error": abs(wf[1].model.b[0] / truth_model.b[0] - 1),
                                             "online_a1_error": abs(r.estimates[-1][1]["a1"] / truth_model.a[0] - 1),
                                             "online_b1_error": abs(r.estimates[-1][1]["b1"] / truth_model.b[0] - 1)})
                ok = [x for x in rows if "error" not in x]
                arrived = [x for x in ok if x["arrived"]]
                modes["adaptive" if adapt else "fixed"] = {
                    "runs": len(rows), "errors": [x for x in rows if "error" in x],
                    "safe": sum(x["safe"] for x in ok), "arrived": len(arrived),
                    "stopped": [(x["seed"], x["stopped"]) for x in ok if not x["arrived"]],
                    "time_median_s": float(np.median([x["time_s"] for x in arrived])) if arrived else None,
                    "time_over_true_bound_median": float(np.median([x["time_s"] / bound for x in arrived])) if arrived else None,
                    "time_over_first_plan_median": float(np.median([x["time_s"] / x["first_plan_s"] for x in arrived])) if arrived else None,
                    "max_true_rho_median": float(np.median([x["max_true_rho"] for x in ok])) if ok else None,
                    "replans_median": float(np.median([x["replans"] for x in ok])) if ok else None,
                    "max_latency_s": max((x["max_latency_s"] for x in ok), default=0.0),
                    "wall_median_s": float(np.median([x["wall_s"] for x in ok])) if ok else None,
                    **({"update_us_median": 1e6 * float(np.median(updates)),
                        "param_error_median": {c: [float(np.median([e[c][k] for e in errs if c in e])) for k in (0, 1)]
                                               for c in (f"{c:g}s" for c in CHECKPOINTS) if any(c in e for e in errs)},
                        "window_refit": fits} if adapt else {}),
                }
            out["worlds"][world] = {"true_bound_s": bound, **modes}
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
