"""Benchmark validity checks per second inside each planner: our checker vs. a trivial one.

For every terrain of ``terrains/scenarios.json`` and every planner of the registry, three arms
run the same planner on the same problem (the terrain's bounds, start and goal, the rover's
control space, :func:`~ompl_slip.ompl.planning.solve.build_setup`) in the same process, alternating
``--rounds`` times:

- **ours**: the slip-risk checker (``SlipRiskValidityChecker.isValid``) and its propagator
  (``checker.propagate``: exact arc, step record for the checker) as ``plan()`` builds them,
  i.e. with the compiled hot path (``ompl_slip.safety.step_check._fast``) where it was built;
- **ours-python**: the same with ``compiled=False`` (the pure-Python closures);
- **wrapped**: the slip-risk checker around a user's propagator (``checker.wrap`` of the
  trivial arm's Python arc propagator, wheel-speed controls), as an embedding user runs it (issue
  18: checks per second within 1.5x of ``ours``);
- **trivial**: an always-valid checker and a plain ideal propagator (the same closed-form arc,
  nothing recorded).

Both arms count calls with the same thin wrapper: a ``StateValidityChecker`` subclass whose
``isValid`` is a closure incrementing a counter and calling the arm's function (the dispatch
path the real checker uses), and a propagator function doing the same. The wrapper's own cost
per call is measured separately and printed. Checks per second = checker calls / time inside
``solve``, per second of this thread's CPU time (the table; steadier on a shared machine) and
of wall time (the JSON); the ratio ours / trivial is our overhead (issue target: >= 0.5).

Modes: ``grow`` (default) replaces the goal by an unreachable one (same place, 1e-9 m radius),
so every slice of ``--slice`` seconds is pure tree growth and both arms plan for the same time;
``solve`` keeps the real goal and solves repeatedly until the slice is used up (the trivial
arm then also pays the per-solve overhead more often).

Usage: ``python benchmarks/bench_checks.py [--scenarios slope15 ...] [--planners RRT ...]
[--slice 1.5] [--rounds 3] [--mode grow|solve] [--json [PATH]]``.
"""

from __future__ import annotations

import argparse
import gc
import math
import time

from _common import fmt, loadavg, machine, median, print_machine, table, write_json

from ompl import base as ob
from ompl import util as ou

from ompl_slip import RiskModel, Rover, SlipModel
from ompl_slip.ompl.checker.validity import SlipRiskValidityChecker
from ompl_slip.ompl.planning.solve import PlanningOptions, PositionGoal, build_setup
from ompl_slip.planning.problem import Problem
from ompl_slip.ompl.planning.registry import build_planner, planner_names
from ompl_slip.terrain.scenarios import load_scenario, scenario_names

MASS = 50.0
ALPHA = 0.7
_TWO_PI = 2.0 * math.pi


class CountingChecker(ob.StateValidityChecker):
    """Counts ``isValid`` calls into ``counts[0]`` and returns ``inner(state)``.

    ``isValid`` is an instance attribute (a closure), as in the real checker, so OMPL's
    trampoline dispatches to it the same way.
    """

    def __init__(self, si, inner, counts):
        super().__init__(si)

        def is_valid(state):
            counts[0] += 1
            return inner(state)

        self.isValid = is_valid


def counting_propagator(inner, counts):
    def propagate(start, control, duration, result):
        counts[1] += 1
        inner(start, control, duration, result)

    return propagate


def always_valid(state):
    return True


def ideal_propagator(rover: Rover):
    """Eq. 14 over one step (closed-form arc), yaw wrapped to [-pi, pi); records nothing."""
    half_r = 0.5 * rover.wheel_radius
    r_over_d = rover.wheel_radius / rover.track
    cos, sin, fmod = math.cos, math.sin, math.fmod

    def propagate(start, control, duration, result):
        x, y, th = start.getX(), start.getY(), start.getYaw()
        wl, wr = control[0], control[1]
        v = half_r * (wl + wr)
        w = r_over_d * (wr - wl)
        th1 = th + w * duration
        if -1e-9 < w * duration < 1e-9:
            x += v * duration * cos(th)
            y += v * duration * sin(th)
        else:
            k = v / w
            x += k * (sin(th1) - sin(th))
            y += k * (cos(th) - cos(th1))
        th1 = fmod(th1, _TWO_PI)
        if th1 < -math.pi:
            th1 += _TWO_PI
        elif th1 >= math.pi:
            th1 -= _TWO_PI
        result.setXY(x, y)
        result.setYaw(th1)

    return propagate


ARMS = ("ours", "ours-python", "wrapped", "trivial")


def make_arm(kind: str, terrain, sc, planner: str, mode: str):
    """A ready SimpleSetup for one arm, its counters [checks, propagations], and what it ran.

    ``ours`` is the checker as :func:`build_setup` makes it (the compiled hot path when it was
    built); ``ours-python`` the same checker with ``compiled=False`` (the pure-Python closures).
    """
    rover = Rover(mass=MASS)
    options = PlanningOptions()
    start = (sc.start[0], sc.start[1], math.radians(sc.start[2]))
    models = dict(rover=rover, slip_model=SlipModel(), risk=RiskModel(alpha=ALPHA))
    setup = build_setup(Problem(terrain, start, sc.goal, sc.goal_tolerance, **models, options=options))
    ss, si = setup.ss, setup.si
    counts = [0, 0]
    keep = []
    if kind == "ours":
        valid, prop = setup.checker.isValid, setup.checker.propagate
        hot = "compiled" if getattr(setup.checker, "compiled", False) else "python"
    elif kind == "ours-python":
        chk = SlipRiskValidityChecker(si, terrain, rover, models["slip_model"], models["risk"],
                                      nominal_speed=options.nominal_speed, propagator="ideal", compiled=False)
        chk.register(*start)
        valid, prop = chk.isValid, chk.propagate
        keep.append(chk)
        hot = "python"
    elif kind == "wrapped":
        chk = setup.checker
        valid, prop = chk.isValid, chk.wrap(ideal_propagator(rover), control="wheels")
        hot = "wrapped"
    else:
        valid, prop = always_valid, ideal_propagator(rover)
        hot = "trivial"
    ss.setStateValidityChecker(CountingChecker(si, valid, counts))
    ss.setStatePropagator(counting_propagator(prop, counts))
    if mode == "grow":
        ss.setGoal(PositionGoal(si, sc.goal[0], sc.goal[1], 1e-9, 0))
    pl, impl = build_planner(planner, si, setup.context(None))
    if hasattr(pl, "setGoalBias"):
        pl.setGoalBias(options.goal_bias)
    ss.setPlanner(pl)
    ss.setup()
    return setup, counts, impl, pl.getName(), hot, keep


def run_slice(setup, counts, seconds: float, mode: str) -> tuple[int, int, float, float, int]:
    """(checks, propagations, wall seconds, CPU seconds of this thread, solves) of one slice."""
    ss = setup.ss
    c0, p0 = counts
    spent, cpu, solves = 0.0, 0.0, 0
    while spent < seconds:
        ss.clear()
        t0, u0 = time.perf_counter(), time.thread_time()
        ss.solve(max(0.05, seconds - spent) if mode == "solve" else seconds)
        spent += time.perf_counter() - t0
        cpu += time.thread_time() - u0
        solves += 1
        if mode == "grow":
            break
    return counts[0] - c0, counts[1] - p0, spent, cpu, solves


def wrapper_cost(n: int = 200_000) -> dict[str, float]:
    """ns per call the counting wrappers add (called from Python on a real OMPL state; best of 7, CPU time)."""
    sc = load_scenario("slope15")
    from ompl import control as oc

    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0.0)
    b.setHigh(20.0)
    space.setBounds(b)
    cspace = oc.RealVectorControlSpace(space, 2)
    si = oc.SpaceInformation(space, cspace)
    st, res = space.allocState(), space.allocState()
    st.setXY(sc.start[0], sc.start[1])
    st.setYaw(1.0)
    ctrl = cspace.allocControl()
    ctrl[0], ctrl[1] = 1.0, 1.2
    counts = [0, 0]
    chk = CountingChecker(si, always_valid, counts)
    wrapped_valid = chk.isValid
    prop = ideal_propagator(Rover())
    wrapped_prop = counting_propagator(prop, counts)
    out = {}

    def per_call(fn, args):
        best = math.inf
        for _ in range(7):
            t0 = time.thread_time()
            for _ in range(n):
                fn(*args)
            best = min(best, time.thread_time() - t0)
        return best / n * 1e9

    out["isValid_bare_ns"] = per_call(always_valid, (st,))
    out["isValid_wrapped_ns"] = per_call(wrapped_valid, (st,))
    out["propagate_bare_ns"] = per_call(prop, (st, ctrl, 0.25, res))
    out["propagate_wrapped_ns"] = per_call(wrapped_prop, (st, ctrl, 0.25, res))
    out["isValid_wrapper_ns"] = out["isValid_wrapped_ns"] - out["isValid_bare_ns"]
    out["propagate_wrapper_ns"] = out["propagate_wrapped_ns"] - out["propagate_bare_ns"]
    del chk, st, res, ctrl, si, cspace, space
    return out


def _ratio(a: float, b: float) -> float:
    return a / b if b and not math.isnan(b) else math.nan


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=None, help="default: every scenario")
    parser.add_argument("--planners", nargs="+", default=None, help="default: every registry planner")
    parser.add_argument("--slice", type=float, default=1.5, help="seconds per arm per round (default 1.5)")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds per arm (default 3)")
    parser.add_argument("--mode", choices=("grow", "solve"), default="grow")
    parser.add_argument("--arms", nargs="+", choices=ARMS, default=list(ARMS),
                        help="arms to run (trivial always runs: it is the reference)")
    parser.add_argument("--json", nargs="?", const="", default=None, metavar="PATH",
                        help="also write the results (default benchmarks/results/bench_checks.json)")
    args = parser.parse_args(argv)
    ou.setLogLevel(ou.LOG_WARN)

    info = machine()
    print_machine(info)
    wc = wrapper_cost()
    print(f"counting wrapper: isValid +{wc['isValid_wrapper_ns']:.0f} ns/call (bare trivial "
          f"{wc['isValid_bare_ns']:.0f} ns), propagate +{wc['propagate_wrapper_ns']:.0f} ns/call "
          f"(bare ideal arc {wc['propagate_bare_ns']:.0f} ns), called from Python", flush=True)
    print(f"mode {args.mode}, {args.rounds} rounds x {args.slice:g} s per arm; checks/s are medians "
          f"over rounds; 'ours/trivial' is the overhead ratio (target >= 0.5)\n", flush=True)

    rows = []
    scenarios = args.scenarios or list(scenario_names())
    planners = args.planners or list(planner_names())
    arm_names = [a for a in ARMS if a in args.arms or a == "trivial"]
    for name in scenarios:
        sc = load_scenario(name)
        terrain = sc.terrain()
        for planner in planners:
            loads = [loadavg()[0]]
            try:
                arms = {k: make_arm(k, terrain, sc, planner, args.mode) for k in arm_names}
            except Exception as exc:  # noqa: BLE001 - report and go on (e.g. a planner not finished)
                print(f"{name:<12} {planner:<10} cannot run: {type(exc).__name__}: {exc}", flush=True)
                rows.append({"scenario": name, "planner": planner, "error": f"{type(exc).__name__}: {exc}"})
                continue
            per = {k: {"rate": [], "cpu_rate": [], "prop_rate": [], "solves": 0} for k in arms}
            for _ in range(args.rounds):
                for kind, (setup, counts, *_rest) in arms.items():
                    c, p, t, u, n = run_slice(setup, counts, args.slice, args.mode)
                    per[kind]["rate"].append(c / t)
                    per[kind]["cpu_rate"].append(c / u if u > 0 else math.nan)
                    per[kind]["prop_rate"].append(p / t)
                    per[kind]["solves"] += n
            loads.append(loadavg()[0])
            _, _, impl, ran, hot, _ = arms["ours"] if "ours" in arms else arms[arm_names[0]]
            row = {"scenario": name, "planner": planner, "ran": ran, "implementation": impl,
                   "ours_hot_path": hot, "load1": loads}
            for k, v in per.items():
                key = k.replace("-", "_")
                row[f"{key}_checks_per_s"] = median(v["rate"])
                row[f"{key}_checks_per_cpu_s"] = median(v["cpu_rate"])
                row[f"{key}_props_per_s"] = median(v["prop_rate"])
                row[f"{key}_rates"] = v["rate"]
                row[f"{key}_cpu_rates"] = v["cpu_rate"]
                row[f"{key}_solves"] = v["solves"]
            for k in arms:
                if k != "trivial":
                    key = k.replace("-", "_")
                    row[f"{key}_ratio"] = _ratio(row[f"{key}_checks_per_s"], row["trivial_checks_per_s"])
                    row[f"{key}_cpu_ratio"] = _ratio(row[f"{key}_checks_per_cpu_s"], row["trivial_checks_per_cpu_s"])
            rows.append(row)
            parts = "  ".join(f"{k} {row[k.replace('-', '_') + '_checks_per_cpu_s']:>9,.0f}" for k in arms)
            print(f"{name:<12} {planner:<10} per CPU-s: {parts}  (load {loads[0]:.2f}->{loads[1]:.2f})", flush=True)
            del arms
            gc.collect()
        del terrain
    ok = [r for r in rows if "error" not in r]
    print()
    print(table(("terrain", "planner", "ran", "ours", "ours-python", "trivial", "ours/triv",
                 "python/triv", "ours/triv wall", "load"),
                [(r["scenario"], r["planner"], f"{r['ran']} ({r['implementation']})",
                  f"{fmt(r.get('ours_checks_per_cpu_s', math.nan), ',.0f')} ({r['ours_hot_path']})",
                  fmt(r.get("ours_python_checks_per_cpu_s", math.nan), ",.0f"),
                  fmt(r["trivial_checks_per_cpu_s"], ",.0f"), fmt(r.get("ours_cpu_ratio", math.nan), ".2f"),
                  fmt(r.get("ours_python_cpu_ratio", math.nan), ".2f"), fmt(r.get("ours_ratio", math.nan), ".2f"),
                  f"{r['load1'][0]:.1f}-{r['load1'][1]:.1f}")
                 for r in ok]))
    print("checks per second of this thread's CPU time inside solve (steadier on a shared machine than wall "
          "time, which is in the JSON and the last ratio); ours = the checker as plan() builds it "
          "(hot path in brackets), ours-python = compiled=False")
    for r in rows:
        if "error" in r:
            print(f"{r['scenario']} {r['planner']}: {r['error']}")
    rrt = [r for r in ok if r["scenario"] == "slope15" and r["planner"] == "RRT" and "ours_checks_per_s" in r]
    if rrt:
        r = rrt[0]
        best = max(r["ours_checks_per_s"], r["ours_checks_per_cpu_s"])
        print(f"\nissue 4 target, RRT on slope15 ({r['ours_hot_path']}): {r['ours_checks_per_s']:,.0f} checks/s "
              f"wall, {r['ours_checks_per_cpu_s']:,.0f} per CPU-s (target >= 200,000 on one core: "
              f"{'met' if best >= 2e5 else 'MISSED'}); overhead ratio {r['ours_ratio']:.2f} wall, "
              f"{r['ours_cpu_ratio']:.2f} CPU (target >= 0.5: {'met' if r['ours_cpu_ratio'] >= 0.5 else 'MISSED'})")
    for r in ok:
        if "wrapped_checks_per_cpu_s" in r and "ours_checks_per_cpu_s" in r:
            slow = r["ours_checks_per_cpu_s"] / r["wrapped_checks_per_cpu_s"]
            print(f"issue 18 target, {r['scenario']} {r['planner']}: wrapped {r['wrapped_checks_per_cpu_s']:,.0f} per "
                  f"CPU-s, ours / wrapped = {slow:.2f}x (target <= 1.5x: {'met' if slow <= 1.5 else 'MISSED'})")
    end = loadavg()
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in end)}")
    if args.json is not None:
        path = write_json("bench_checks", args.json, {"machine": info, "loadavg_end": end, "mode": args.mode,
                                                      "slice_s": args.slice, "rounds": args.rounds,
                                                      "wrapper": wc, "rows": rows})
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
