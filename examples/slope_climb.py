"""The paper's Section 4.3 experiment, end to end: climbing the 15 deg ramp of ``slope15``.

Nishishita & Ishigami (2025) plan with a risk-constrained kinodynamic RRT from (10, 3), facing
up the slope (+y), to (10, 17) over a 15 deg ramp (here y = 6..14 m), and show two sweeps:

- **Fig. 11**: the risk level alpha in {0.5, 0.7, 0.9, 0.95} (both risks), mass 50 kg;
- **Fig. 12**: the total mass in {20, 40, 60, 80} kg, alpha = 0.7.

Every run is the paper's Algorithm 1 (RRT's first solution: ``run_sweep(..., first_solution=True)``;
the package's default spends the time limit improving the path, see ``--optimize``).
This script runs every case ``--runs`` times (seeds ``--seed`` + 0, 1, ...) on the campaign
engine (:mod:`ompl_slip.campaign.sweep` over :mod:`ompl_slip.campaign`: a Dask LocalCluster of two workers
when Dask is installed, ``--scheduler`` for an existing cluster, else two local threads; every run
plans in a fresh process, so the same seeds give the same paths), prints a table of medians over
the runs, and draws one figure per sweep laid out like the paper's: (a) the paths over the
height-shaded terrain with the ramp, start and goal, (b) linear velocity against time, (c)
rho(R_s) (solid) and rho(R_beta) (dashed) against time with the threshold 1. The path drawn for a
case is its **median-duration run** (one RRT run is noise). Figures go to ``--out`` as PNG
(``fig11_alpha.png``, ``fig12_mass.png``) with ``runs.csv``, the campaign table (one row per run:
parameters, status, times, path statistics, worker; ``runs.parquet`` too when pyarrow is
installed); they are shown on screen only when a display exists, the backend is interactive and
``--no-show`` is not given.

Run it from the repository root::

    python examples/slope_climb.py                 # 42-60 s on this 2-core machine (README)
    python examples/slope_climb.py --runs 5 --planner KPIECE1 --propagator slip --out out/kpiece
    python examples/slope_climb.py --optimize 5    # + the paper's RRT vs the optimised paths

Columns of the table (medians; path statistics over the solved runs):
solved (k/N exact solutions that passed re-simulation), solve time [s], path duration [s],
v_max and v_mean on the ramp (|slope| > 1 deg) [m/s], the ramp limit (the risk map's top safe
speed on the 15 deg ramp, a ceiling no safe path can exceed) [m/s], mean psi on the ramp (heading
from the fall line) [deg], max rho(R_s), max rho(R_beta) over the path, and rho(R_s) / rho(R_beta)
on level ground.

With ``--optimize S`` each Fig. 12 case's drawn path is also optimised for S seconds
(:func:`ompl_slip.ompl.planning.optimizing.optimize_result`: re-timed to the safe speed, shortcut with
steering, verified) and a second table gives, per case, the planner's and the optimised path's
durations, the lower bound on any safe path's duration (:mod:`ompl_slip.safety.lower_bound`), both
ratios to it and the mean psi on the ramp of each; ``fig13_optimized.png`` draws the planner's
paths (top) and the optimised ones (bottom).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

# Light imports only at module level: every worker process re-imports this file (spawn).

PROG = "slope_climb"
SCENARIO = "slope15"
ALPHAS = (0.5, 0.7, 0.9, 0.95)   # Fig. 11, at 50 kg
MASSES = (20.0, 40.0, 60.0, 80.0)  # Fig. 12, at alpha 0.7
FIG11_MASS = 50.0
FIG12_ALPHA = 0.7
#: Default runs per case: the whole script takes 42-60 s on this 2-core machine (README).
DEFAULT_RUNS = 3
DEFAULT_TIME = 30.0
DEFAULT_OUT = Path("out/slope_climb")
#: Matplotlib backends that cannot show a window.
_NON_INTERACTIVE = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}


def build_parser() -> argparse.ArgumentParser:
    """The example's options."""
    from ompl_slip import PLANNERS

    p = argparse.ArgumentParser(allow_abbrev=False, prog=PROG, description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--planner", default="RRT", choices=list(PLANNERS), metavar="NAME",
                   help=f"planner of the registry (default RRT, the paper's): {', '.join(PLANNERS)}")
    p.add_argument("--seed", type=int, default=0, metavar="N",
                   help="base seed: run k of every case uses seed N + k (default 0)")
    p.add_argument("--time", type=float, default=DEFAULT_TIME, metavar="S",
                   help=f"time limit of one run [s] (default {DEFAULT_TIME:g})")
    p.add_argument("--runs", type=int, default=DEFAULT_RUNS, metavar="N",
                   help=f"runs per case; the table shows medians (default {DEFAULT_RUNS})")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                   help=f"folder for the figures and runs.csv (default {DEFAULT_OUT})")
    p.add_argument("--propagator", default="ideal", choices=("ideal", "slip"),
                   help="motion model: ideal (Eq. 14, the paper's; default) or slip (slip-aware)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="runs at a time: Dask worker processes, or threads without Dask (default min(2, CPUs))")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://host:8786 (default: "
                        "DASK_SCHEDULER_ADDRESS, else an embedded LocalCluster)")
    p.add_argument("--no-show", action="store_true", help="never open a window (figures are saved)")
    p.add_argument("--optimize", type=float, default=None, metavar="S",
                   help="also optimise each Fig. 12 case's drawn path for S seconds (ompl_slip's path "
                        "optimiser) and draw the planner's and the optimised paths side by side "
                        "(fig13_optimized.png), with their durations and the lower bound in a table")
    return p


# --------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------


def progress_printer(runs: int):
    """A sweep progress callback printing one line per finished run on stderr."""
    def show(p) -> None:
        r = p.run
        eta = p.elapsed / p.done * (p.total - p.done)
        left = f", ~{eta:.0f} s left" if p.done < p.total else ""
        dur = f", path {r.duration:.0f} s" if r.solved else ""
        print(f"[{p.done:{len(str(p.total))}d}/{p.total}] {r.case.label} run {r.run + 1}/{runs} "
              f"(seed {r.seed}): {r.status}, solve {r.solve_time:.2f} s{dur}; "
              f"{p.elapsed:.0f} s elapsed{left}", file=sys.stderr, flush=True)

    return show


def _fmt(value: float, spec: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


TABLE_COLUMNS = ("case", "planner", "solved", "solve [s]", "duration [s]", "v_max ramp",
                 "v_mean ramp", "ramp limit", "psi ramp [deg]", "max rho_s", "max rho_beta",
                 "flat rho_s/rho_beta")


def table_rows(summaries, limits) -> list[list[str]]:
    """The printed table's rows (strings), one per case (medians)."""
    rows = []
    for c, limit in zip(summaries, limits):
        rows.append([
            c.case.label, ", ".join(c.planners_ran), f"{c.n_solved}/{c.n_runs}",
            _fmt(c.solve_time, ".2f"), _fmt(c.duration, ".0f"), _fmt(c.ramp_top_speed, ".3f"),
            _fmt(c.ramp_mean_speed, ".3f"), _fmt(limit, ".3f"),
            _fmt(math.degrees(c.ramp_mean_psi) if math.isfinite(c.ramp_mean_psi) else math.nan, ".1f"),
            _fmt(c.max_rho_s, ".3f"), _fmt(c.max_rho_beta, ".3f"),
            f"{_fmt(c.flat_rho_s, '.3f')}/{_fmt(c.flat_rho_beta, '.3f')}",
        ])
    return rows


def format_table(rows: list[list[str]]) -> str:
    """Rows as a Markdown table (readable as text, pasteable into the docs)."""
    from ompl_slip.campaign.table import markdown_table

    return markdown_table(TABLE_COLUMNS, rows)


def paper_comparison(s11, s12, result) -> list[str]:
    """Lines setting the measured medians beside the paper's Section 4.3 statements ("-": no data)."""
    def rng(summaries) -> str:
        psi = [math.degrees(c.ramp_mean_psi) for c in summaries if math.isfinite(c.ramp_mean_psi)]
        return f"{min(psi):.1f}..{max(psi):.1f}" if psi else "-"

    def pair(a, b, name: str) -> str:
        return f"{_fmt(getattr(a, name), '.3f')} ({a.case.label}) -> {_fmt(getattr(b, name), '.3f')} ({b.case.label})"

    runs = result.all_runs()
    solved = [r for r in runs if r.solved]
    top_risk = max((max(r.metrics.max_rho_s, r.metrics.max_rho_beta) for r in solved), default=math.nan)
    a0, a1, m0, m1 = s11[0], s11[-1], s12[0], s12[-1]
    return [
        "Section 4.3, measured here (medians over runs) vs the paper:",
        f"  diagonal climbing: mean psi on the ramp {rng(s11)} deg at {FIG11_MASS:g} kg, {rng(s12)} deg over "
        f"the masses (paper: diagonal in all cases)",
        f"  ramp speed vs alpha: v_max {pair(a0, a1, 'ramp_top_speed')} m/s, v_mean "
        f"{_fmt(a0.ramp_mean_speed, '.3f')} -> {_fmt(a1.ramp_mean_speed, '.3f')} (paper: < 0.2 at 0.5, < 0.1 at 0.95)",
        f"  ramp speed vs mass: v_max {pair(m0, m1, 'ramp_top_speed')} m/s (paper: faster with more mass)",
        f"  flat-ground rho(R_s): {_fmt(a0.flat_rho_s, '.3f')} -> {_fmt(a1.flat_rho_s, '.3f')} from alpha "
        f"{a0.case.alpha:g} to {a1.case.alpha:g} (paper: > 0, grows with alpha)",
        f"  largest risk on any solved path: {_fmt(top_risk, '.4f')} (< 1); exact solutions: "
        f"{len(solved)}/{len(runs)}",
    ]


def ramp_limits(terrain, summaries, ramp_mask) -> list[float]:
    """The risk map's top safe speed on the ramp (the least over ramp cells) for each case."""
    import numpy as np

    from ompl_slip.safety.riskmap import risk_map

    out = []
    for c in summaries:
        rm = risk_map(terrain, c.case.rover(), risk=c.case.risk())
        out.append(float(np.nanmin(rm.top_safe_speed[ramp_mask])) if ramp_mask.any() else math.nan)
    return out


def can_show(no_show: bool) -> bool:
    """Whether to open windows: not asked not to, not under test, a display and no Agg backend."""
    if no_show or "PYTEST_CURRENT_TEST" in os.environ:
        return False
    backend = os.environ.get("MPLBACKEND", "").lower()
    if backend in _NON_INTERACTIVE or backend.startswith("module://matplotlib_inline"):
        return False
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    import matplotlib

    return matplotlib.get_backend().lower() not in _NON_INTERACTIVE


def draw(terrain, summaries, *, title: str, start, goal, ramp, show: bool):
    """One Figs. 11-12 style figure for a sweep from each case's median-duration run (None if no
    case was solved; unsolved cases are left out)."""
    from ompl_slip.plotting import plot_sweep

    cases = [c for c in summaries if c.representative is not None]
    if not cases:
        return None
    trajectories = [c.representative.trajectory for c in cases]
    labels = [f"{c.case.label} (seed {c.representative.seed})" for c in cases]
    if show:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(17, 5.2), layout="constrained")
    else:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(17, 5.2), layout="constrained")
    fig, axes = plot_sweep(terrain, trajectories, labels, title=title, start=start, goal=goal,
                           ramp=ramp, fig=fig)
    return fig


# --------------------------------------------------------------------------------------------
# --optimize: the planner's path and the optimised one
# --------------------------------------------------------------------------------------------

OPT_COLUMNS = ("case", "planner [s]", "optimised [s]", "lower bound [s]", "planner / bound",
               "optimised / bound", "psi ramp planner [deg]", "psi ramp optimised [deg]")


def optimize_cases(terrain, summaries, start, goal, tolerance: float, budget: float, propagator: str):
    """For each case's drawn (median-duration) run: the planner's PlanResult, the optimised one
    (:func:`ompl_slip.ompl.planning.optimizing.optimize_result`, ``budget`` s) and the lower bound on any
    safe path's duration; None for unsolved cases."""
    from ompl_slip.ompl.planning.optimizing import optimize_result
    from ompl_slip.planning.plan_result import PlanResult
    from ompl_slip.planning.problem import Problem

    out = []
    for c in summaries:
        rep = c.representative
        if rep is None:
            out.append(None)
            continue
        problem = Problem(terrain, start, goal, tolerance, rover=c.case.rover(), risk=c.case.risk(),
                          propagator=propagator)
        planned = PlanResult(problem=problem, status=rep.status, solved=rep.solved, planner=rep.case.planner,
                             planner_ran=rep.planner_ran, implementation=rep.implementation,
                             solve_time=rep.solve_time, states=rep.states, controls=rep.controls,
                             durations=rep.durations, seed=rep.seed)
        optimised, _ = optimize_result(planned, budget, seed=rep.seed)
        out.append((planned, optimised))
    return out


def optimized_rows(summaries, pairs) -> list[list[str]]:
    """The --optimize table's rows, one per case."""
    from ompl_slip.campaign.sweep import RAMP_SLOPE

    def psi(result) -> float:
        tr = result.trajectory()
        on = np.abs(np.nan_to_num(tr.gamma)) > RAMP_SLOPE
        return math.degrees(float(np.mean(tr.psi[on]))) if on.any() else math.nan

    import numpy as np

    rows = []
    for c, pair in zip(summaries, pairs):
        if pair is None:
            rows.append([c.case.label] + ["-"] * (len(OPT_COLUMNS) - 1))
            continue
        planned, optimised = pair
        bound = planned.duration_lower_bound_s
        rows.append([c.case.label, _fmt(planned.duration, ".0f"), _fmt(optimised.duration, ".0f"),
                     _fmt(bound, ".0f"), _fmt(planned.duration / bound, ".2f"),
                     _fmt(optimised.duration / bound, ".2f"), _fmt(psi(planned), ".1f"),
                     _fmt(psi(optimised), ".1f")])
    return rows


def draw_optimized(terrain, summaries, pairs, *, title: str, start, goal, ramp, show: bool):
    """Two rows of Figs. 11-12 style panels: the planner's paths (top) and the optimised ones
    (bottom) for the same cases (None if no case was solved)."""
    from ompl_slip.plotting import plot_sweep

    keep = [(c, p) for c, p in zip(summaries, pairs) if p is not None]
    if not keep:
        return None
    if show:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(17, 10.4), layout="constrained")
    else:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(17, 10.4), layout="constrained")
    top, bottom = fig.subfigures(2, 1)
    for sub, k, what in ((top, 0, "planner"), (bottom, 1, "optimised")):
        plot_sweep(terrain, [p[k].trajectory() for _, p in keep],
                   [f"{c.case.label}: {p[k].duration:.0f} s" for c, p in keep],
                   title=f"{title}: {what}", start=start, goal=goal, ramp=ramp, fig=sub)
    return fig


# --------------------------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------------------------


def main(argv: "list[str] | None" = None) -> int:
    """Run both sweeps, print the table, save (and maybe show) the figures; return 0, 1 or 2.

    Exit status 0 when every run of every case found an exact solution, 1 otherwise, 2 on bad
    options (one line ``slope_climb: error: ...`` on stderr).
    """
    t_start = time.perf_counter()
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 2

    import numpy as np

    from ompl_slip.errors import OmplSlipError
    from ompl_slip.campaign.sweep import alpha_cases, mass_cases, ramp_band, run_sweep
    from ompl_slip.terrain.scenarios import load_scenario
    from ompl_slip.validation import check_seed

    try:
        if args.runs < 1:
            raise OmplSlipError(f"--runs must be an integer >= 1, got {args.runs}")
        if not (math.isfinite(args.time) and args.time > 0.0):
            raise OmplSlipError(f"--time must be > 0 s, got {args.time!r}")
        check_seed("--seed", args.seed)                          # the runs use seeds N .. N + runs - 1
        check_seed("--seed + --runs - 1", args.seed + args.runs - 1)
        if args.optimize is not None:
            if not (math.isfinite(args.optimize) and args.optimize >= 0.0):
                raise OmplSlipError(f"--optimize must be >= 0 s, got {args.optimize!r}")
            if args.propagator != "ideal":
                raise OmplSlipError("--optimize needs --propagator ideal (re-timing a slip-aware path "
                                    "changes its arcs)")
        try:
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OmplSlipError(f"--out {args.out}: cannot create folder: {exc.strerror or exc}") from None
        scenario = load_scenario(SCENARIO)
        terrain = scenario.terrain()
        start = (scenario.start[0], scenario.start[1], scenario.start_yaw)
        common = dict(planner=args.planner, time_limit=args.time, propagator=args.propagator)
        fig11 = alpha_cases(ALPHAS, mass=FIG11_MASS, **common)
        fig12 = mass_cases(MASSES, alpha=FIG12_ALPHA, **common)
        print(f"{SCENARIO}: start ({start[0]:g}, {start[1]:g}) facing +y, goal "
              f"({scenario.goal[0]:g}, {scenario.goal[1]:g}), {args.planner}, {args.runs} run(s) per "
              f"case (seeds {args.seed}..{args.seed + args.runs - 1}), {args.time:g} s limit, "
              f"{args.propagator} propagator", flush=True)
        result = run_sweep(fig11 + fig12, SCENARIO, runs=args.runs, base_seed=args.seed, first_solution=True,
                           terrain=terrain, workers=args.workers, scheduler=args.scheduler,
                           progress=progress_printer(args.runs), output=args.out / "runs.csv")
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except OmplSlipError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2

    s11, s12 = result.cases[:len(fig11)], result.cases[len(fig11):]
    ramp = ramp_band(terrain)
    from ompl_slip.campaign.sweep import RAMP_SLOPE

    ramp_mask = np.nan_to_num(terrain.slope_magnitude, nan=0.0) > RAMP_SLOPE
    limits = ramp_limits(terrain, result.cases, ramp_mask)
    print()
    print(f"Medians over {args.runs} run(s) per case; path statistics over the solved runs; "
          f"'ramp' = |slope| > {math.degrees(RAMP_SLOPE):g} deg; speeds in m/s; ramp limit = the "
          f"risk map's top safe speed on the ramp")
    print(format_table(table_rows(result.cases, limits)))

    print()
    print("\n".join(paper_comparison(s11, s12, result)))

    pairs = None
    if args.optimize is not None:
        print()
        print(f"--optimize {args.optimize:g} s: each Fig. 12 case's drawn path, optimised (re-timed to the "
              f"safe speed, shortcut with steering; verified), against the lower bound on any safe "
              f"path's duration (ompl_slip.safety.lower_bound)")
        pairs = optimize_cases(terrain, s12, start, scenario.goal, scenario.goal_tolerance, args.optimize,
                               args.propagator)
        from ompl_slip.campaign.table import markdown_table

        print(markdown_table(OPT_COLUMNS, optimized_rows(s12, pairs)))

    show = can_show(args.no_show)
    n = f"median-duration run of {args.runs}"
    figs = {
        "fig11_alpha.png": draw(terrain, s11, start=start, goal=scenario.goal, ramp=ramp,
                                show=show, title=f"Fig. 11: risk level α, m = {FIG11_MASS:g} kg "
                                                 f"({args.planner}, {n})"),
        "fig12_mass.png": draw(terrain, s12, start=start, goal=scenario.goal, ramp=ramp,
                               show=show, title=f"Fig. 12: total mass, α = {FIG12_ALPHA:g} "
                                                f"({args.planner}, {n})"),
    }
    if pairs is not None:
        figs["fig13_optimized.png"] = draw_optimized(
            terrain, s12, pairs, start=start, goal=scenario.goal, ramp=ramp, show=show,
            title=f"Fig. 12 cases, α = {FIG12_ALPHA:g}, {args.planner} vs optimised ({args.optimize:g} s)")
    for name, fig in list(figs.items()):
        if fig is None:
            del figs[name]
            print(f"{PROG}: warning: no case of {name} was solved: no figure", file=sys.stderr)
            continue
        fig.savefig(args.out / name, dpi=100)
    print()
    print(f"wrote {', '.join(str(args.out / k) for k in [*figs, 'runs.csv'])}")
    print(f"sweep {result.wall_time:.0f} s, {result.workers} at a time ({result.executor}); total "
          f"{time.perf_counter() - t_start:.0f} s")
    unsolved = [r for r in result.all_runs() if not r.solved]
    if unsolved:
        print(f"{PROG}: warning: {len(unsolved)} run(s) without an exact solution: "
              + "; ".join(f"{r.case.label} seed {r.seed}: {r.status}" for r in unsolved),
              file=sys.stderr)
    if show:
        import matplotlib.pyplot as plt

        plt.show()
    return 1 if unsolved else 0


if __name__ == "__main__":
    sys.exit(main())
