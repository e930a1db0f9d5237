"""The ``ompl-slip`` command line: a thin argparse layer over the library.

Subcommands are registered in :data:`COMMANDS` (name -> :class:`Command`), the single source
of the parser's choices; add one by adding an entry. Each ``run`` imports what it needs lazily,
so ``ompl-slip model`` never imports OMPL.

Exit codes: 0 success, 1 the work ran but did not succeed (e.g. a fit that did not converge),
2 bad input (a one-line ``ompl-slip: error: ...`` on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from ompl_slip.errors import OmplSlipError

__all__ = ["COMMANDS", "Command", "build_parser", "main"]

PROG = "ompl-slip"


@dataclass(frozen=True)
class Command:
    """One subcommand.

    Attributes
    ----------
    help : str
        One-line summary (shown by ``ompl-slip --help``).
    configure : callable
        Adds the subcommand's arguments to its parser.
    run : callable
        Takes the parsed namespace, prints results to stdout, returns the exit code.
        Raises OmplSlipError on bad input (main turns it into exit code 2).
    description : str
        Longer text for ``ompl-slip NAME --help``.
    """

    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    description: str = ""


# --------------------------------------------------------------------------------------------
# Arguments shared by several subcommands
# --------------------------------------------------------------------------------------------


def _add_terrain_args(p: argparse.ArgumentParser, *, scenario: bool) -> None:
    """--terrain (or --scenario), --resolution, --cell-size; with ``scenario`` the pose options too."""
    terrain_help = "terrain mesh (PLY, STL, OBJ, GLB...) or DEM (.npy, .tif)"
    if scenario:
        where = p.add_mutually_exclusive_group(required=True)
        where.add_argument("--terrain", type=Path, metavar="FILE", help=terrain_help + "; needs --start and --goal")
        where.add_argument("--scenario", metavar="NAME",
                           help="a shipped scenario of terrains/scenarios.json (slope15, cross_slope, crater, "
                                "rough): terrain, start, goal and goal tolerance")
        p.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "YAW_DEG"), default=None,
                       help="start pose [m m deg] (yaw counter-clockwise from +x; the rover starts standing "
                            "still); overrides the scenario's")
        p.add_argument("--goal", type=float, nargs=2, metavar=("X", "Y"), default=None,
                       help="goal position [m m] (any heading); overrides the scenario's")
        p.add_argument("--goal-tolerance", type=float, default=None, metavar="M",
                       help="goal radius [m] (default: the scenario's, else 0.5)")
    else:
        p.add_argument("--terrain", type=Path, required=True, metavar="FILE", help=terrain_help)
    p.add_argument("--resolution", type=float, default=None, metavar="M",
                   help="raster cell size [m] (default: the scenario's, 0.1 for a mesh, the DEM's own)")
    p.add_argument("--cell-size", type=float, default=None, metavar="M",
                   help="cell size [m] of a .npy DEM, which does not carry one")


def _add_model_args(p: argparse.ArgumentParser, *, propagator: bool) -> None:
    """--alpha, --mass, --slip-model (and --propagator)."""
    p.add_argument("--alpha", type=float, default=None, metavar="A",
                   help="CVaR risk level in (0, 1) for both risks (default 0.7, Table 3 / Fig. 12)")
    p.add_argument("--mass", type=float, default=None, metavar="KG",
                   help="total mass [kg] (default 50, the paper's Section 4.3)")
    p.add_argument("--slip-model", type=Path, default=None, metavar="FILE",
                   help="model file from `ompl-slip fit` (default: Table 2, m0 = 60 kg)")
    if propagator:
        p.add_argument("--propagator", default="ideal", metavar="ideal|slip",
                       help="motion model: ideal (Eq. 14, the paper's; default) or slip (slip-aware)")


def _models(args: argparse.Namespace):
    """(rover, slip model, risk model) from --mass, --slip-model and --alpha (names the option)."""
    from ompl_slip.errors import ParameterError
    from ompl_slip.risk import DEFAULT_ALPHA, RiskModel
    from ompl_slip.rover import Rover
    from ompl_slip.slip_model import SlipModel
    from ompl_slip.validation import check_finite, check_positive

    alpha = DEFAULT_ALPHA if args.alpha is None else check_finite("--alpha", args.alpha)
    if not 0.0 < alpha < 1.0:
        raise ParameterError(f"--alpha must lie in the open interval (0, 1), got {args.alpha!r}")
    rover = Rover() if args.mass is None else Rover(mass=check_positive("--mass", args.mass, "kg"))
    model = SlipModel.load(args.slip_model) if args.slip_model else SlipModel()
    return rover, model, RiskModel(alpha=alpha)


def _check_parent_dirs(args: argparse.Namespace, flags: Sequence[str]) -> None:
    """Each output option's directory exists (one line naming the option)."""
    from ompl_slip.errors import ParameterError

    for flag in flags:
        path = getattr(args, flag.lstrip("-").replace("-", "_"))
        if path is not None and not path.parent.is_dir():
            raise ParameterError(f"{flag} {path}: no such directory {path.parent}")


def _save_figure(fig, path: Path) -> None:
    try:
        fig.savefig(path, dpi=110)
    except (OSError, ValueError) as exc:
        raise OmplSlipError(f"{path}: cannot write plot: {exc}") from None


# --------------------------------------------------------------------------------------------
# ompl-slip model
# --------------------------------------------------------------------------------------------


def _configure_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("--slope", type=float, required=True, metavar="DEG",
                   help="signed slope [deg], positive when the direction of travel climbs")
    p.add_argument("--heading", type=float, required=True, metavar="DEG",
                   help="heading relative to the fall line [deg], 0..90")
    speed = p.add_mutually_exclusive_group(required=True)
    speed.add_argument("--speed", type=float, metavar="M/S",
                       help="linear velocity command [m/s] (omega = speed / wheel radius)")
    speed.add_argument("--omega", type=float, metavar="RAD/S", help="wheel angular speed [rad/s]")
    p.add_argument("--mass", type=float, required=True, metavar="KG", help="total mass [kg]")
    p.add_argument("--alpha", type=float, default=None, metavar="A",
                   help="CVaR risk level in (0, 1) (default 0.7)")
    p.add_argument("--slip-model", type=Path, default=None, metavar="FILE",
                   help="model file from `ompl-slip fit` (default: Table 2, m0 = 60 kg)")
    p.add_argument("--wheel-radius", type=float, default=None, metavar="M",
                   help="wheel radius [m] for --speed (default 0.168)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _run_model(args: argparse.Namespace) -> int:
    from ompl_slip.dataset import DEFAULT_WHEEL_RADIUS
    from ompl_slip.risk import DEFAULT_ALPHA, RiskModel
    from ompl_slip.slip_model import SlipModel
    from ompl_slip.validation import check_positive

    model = SlipModel.load(args.slip_model) if args.slip_model else SlipModel()
    risk = RiskModel(alpha=DEFAULT_ALPHA if args.alpha is None else args.alpha)
    radius = check_positive("--wheel-radius", DEFAULT_WHEEL_RADIUS if args.wheel_radius is None
                            else args.wheel_radius, "m")
    omega = args.omega if args.omega is not None else args.speed / radius
    s, beta = model.slip(math.radians(args.slope), math.radians(args.heading), omega, args.mass)
    rho_s, rho_b = risk.risks(s, beta)
    traversable = risk.traversable(s, beta)
    if args.json:
        print(json.dumps({
            "slope_deg": args.slope, "heading_deg": args.heading, "omega_radps": omega,
            "mass_kg": args.mass, "alpha": risk.alpha, "slip_ratio": s, "slip_angle_rad": beta,
            "rho_slip_ratio": rho_s, "rho_slip_angle": rho_b, "traversable": traversable,
            "slip_model": str(args.slip_model) if args.slip_model else None,
        }))
        return 0
    speed = f" ({args.speed:g} m/s)" if args.speed is not None else ""
    print(f"slope {args.slope:g} deg, heading {args.heading:g} deg, omega {omega:.4g} rad/s{speed}, "
          f"mass {args.mass:g} kg")
    print(f"slip ratio s      = {s:.6g}")
    print(f"slip angle beta   = {beta:.6g} rad ({math.degrees(beta):.4g} deg)")
    print(f"rho(R_s)          = {rho_s:.6g}   (CVaR, alpha = {risk.alpha:g})")
    print(f"rho(R_beta)       = {rho_b:.6g}")
    print(f"traversable       = {'yes' if traversable else 'no'}")
    return 0


# --------------------------------------------------------------------------------------------
# ompl-slip fit
# --------------------------------------------------------------------------------------------


def _configure_fit(p: argparse.ArgumentParser) -> None:
    p.add_argument("data", type=Path, metavar="DATA.csv",
                   help="slip dataset (columns slope_deg, heading_deg, speed_mps or omega_radps, "
                        "mass_kg, slip_ratio, slip_angle_rad)")
    p.add_argument("--output", "-o", type=Path, default=None, metavar="MODEL.json",
                   help="model file to write (default: DATA.model.json beside the data)")
    p.add_argument("--plot", type=Path, default=None, metavar="FIT.png",
                   help="also write a plot of model vs data (slip vs slope per heading)")
    p.add_argument("--reference-mass", type=float, default=None, metavar="KG",
                   help="reference mass m0 of k_m = m / m0 [kg] (default 60)")
    p.add_argument("--max-slope", type=float, default=None, metavar="DEG",
                   help="domain |slope| <= this of the fitted model [deg] (default 20)")
    p.add_argument("--wheel-radius", type=float, default=None, metavar="M",
                   help="wheel radius [m] for a speed_mps column (default 0.168)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _run_fit(args: argparse.Namespace) -> int:
    from ompl_slip.dataset import DEFAULT_WHEEL_RADIUS, read_dataset
    from ompl_slip.fitting import fit_slip_model
    from ompl_slip.slip_model import DEFAULT_MAX_SLOPE, DEFAULT_REFERENCE_MASS

    data = read_dataset(args.data, wheel_radius=(DEFAULT_WHEEL_RADIUS if args.wheel_radius is None
                                                 else args.wheel_radius))
    max_slope = DEFAULT_MAX_SLOPE if args.max_slope is None else math.radians(args.max_slope)
    result = fit_slip_model(
        data, reference_mass=DEFAULT_REFERENCE_MASS if args.reference_mass is None
        else args.reference_mass, max_slope=max_slope)
    output = args.output if args.output is not None else args.data.with_suffix(".model.json")
    result.save(output)
    if args.plot is not None:
        from ompl_slip.plotting import plot_fit

        fig = plot_fit(result.model, data)["figure"]
        try:
            fig.savefig(args.plot, dpi=120)
        except (OSError, ValueError) as exc:
            raise OmplSlipError(f"{args.plot}: cannot write plot: {exc}") from None
    m = result.model
    if args.json:
        print(json.dumps({
            "dataset": str(args.data), "n_samples": result.n_samples, "a": list(m.a),
            "b": list(m.b), "reference_mass_kg": m.reference_mass,
            "max_slope_deg": math.degrees(m.max_slope), "rmse_slip_ratio": result.rmse_slip_ratio,
            "rmse_slip_angle_rad": result.rmse_slip_angle, "success": result.success,
            "messages": list(result.messages), "warnings": list(result.warnings),
            "output": str(output), "plot": str(args.plot) if args.plot else None,
        }))
    else:
        print(f"fitted {result.n_samples} cases from {args.data} "
              f"(m0 = {m.reference_mass:g} kg, max slope {math.degrees(m.max_slope):g} deg)")
        print("a = " + "  ".join(f"{v:.6g}" for v in m.a))
        print("b = " + "  ".join(f"{v:.6g}" for v in m.b))
        print(f"RMSE slip ratio = {result.rmse_slip_ratio:.6g}, "
              f"RMSE slip angle = {result.rmse_slip_angle:.6g} rad")
        print(f"wrote model to {output}")
        if args.plot is not None:
            print(f"wrote plot to {args.plot}")
    if not result.success:
        print(f"{PROG}: warning: the fit did not converge: {'; '.join(result.messages)}",
              file=sys.stderr)
        return 1
    return 0


# --------------------------------------------------------------------------------------------
# ompl-slip riskmap
# --------------------------------------------------------------------------------------------


def _configure_riskmap(p: argparse.ArgumentParser) -> None:
    _add_terrain_args(p, scenario=False)
    _add_model_args(p, propagator=False)
    p.add_argument("--speed", type=float, default=None, metavar="M/S",
                   help="speed of the safe-heading fraction [m/s], 0..0.3 (default 0.3, the top "
                        "speed)")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG",
                   help="write a figure: top safe speed and safe-heading fraction over the "
                        "terrain, with best-heading arrows")
    p.add_argument("--output", "-o", type=Path, default=None, metavar="NPZ",
                   help="write the arrays (numpy .npz, see RiskMap.save)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _run_riskmap(args: argparse.Namespace) -> int:
    from ompl_slip.errors import ParameterError
    from ompl_slip.riskmap import risk_map
    from ompl_slip.terrain import Terrain
    from ompl_slip.validation import check_finite, check_positive

    rover, model, risk = _models(args)
    speed = rover.max_speed if args.speed is None else check_finite("--speed", args.speed, "m/s")
    if not 0.0 <= speed <= rover.max_speed:
        raise ParameterError(f"--speed must lie in [0, {rover.max_speed:g}] m/s (the rover's top "
                             f"speed), got {args.speed!r}")
    for flag, value in (("--resolution", args.resolution), ("--cell-size", args.cell_size)):
        if value is not None:
            check_positive(flag, value, "m")
    _check_parent_dirs(args, ("--plot", "--output"))
    terrain = Terrain.load(args.terrain, resolution=args.resolution, cell_size=args.cell_size)
    rm = risk_map(terrain, rover, model, risk, speed=speed)
    if args.output is not None:
        rm.save(args.output)
    if args.plot is not None:
        from matplotlib.figure import Figure

        from ompl_slip.plotting import plot_risk_map

        fig = Figure(figsize=(13, 5.2), layout="constrained")
        ax_top, ax_frac = fig.subplots(1, 2)
        plot_risk_map(rm, terrain, "top_safe_speed", ax=ax_top)
        plot_risk_map(rm, terrain, "safe_heading_fraction", ax=ax_frac)
        fig.suptitle(f"{args.terrain.name}: risk map")
        _save_figure(fig, args.plot)
    st = rm.summary()
    if args.json:
        print(json.dumps({
            "terrain": str(args.terrain), "shape": list(terrain.shape),
            "cell_size_m": terrain.cell_size, "alpha": rm.alpha, "mass_kg": rm.mass,
            "max_speed_mps": rm.max_speed, "speed_mps": rm.speed,
            "ground_cells": st["ground_cells"], "traversable_fraction": st["traversable"],
            "off_domain_fraction": st["off_domain"],
            "top_safe_speed_mps": {"median": st["top_speed_median"], "min": st["top_speed_min"],
                                   "max": st["top_speed_max"]},
            "safe_at_speed_fraction": st["safe_at_speed"],
            "mean_safe_heading_fraction": st["mean_safe_heading_fraction"],
            "slip_model": str(args.slip_model) if args.slip_model else None,
            "output": str(args.output) if args.output else None,
            "plot": str(args.plot) if args.plot else None,
        }))
        return 0
    ny, nx = terrain.shape
    print(f"terrain {args.terrain}: {ny} x {nx} cells of {terrain.cell_size:g} m, "
          f"{st['ground_cells']} with ground")
    print(f"alpha {rm.alpha:g}, mass {rm.mass:g} kg, max speed {rm.max_speed:g} m/s"
          + (f", slip model {args.slip_model}" if args.slip_model else ""))
    print(f"traversable       : {100 * st['traversable']:.1f} % of the ground "
          f"({100 * st['off_domain']:.1f} % steeper than the model's "
          f"{math.degrees(model.max_slope):g} deg domain)")
    if st["traversable"] > 0.0:
        print(f"top safe speed    : median {st['top_speed_median']:.3f}, min "
              f"{st['top_speed_min']:.3f}, max {st['top_speed_max']:.3f} m/s (traversable cells)")
    else:
        print("top safe speed    : 0 everywhere (nothing is safe, not even standstill)")
    print(f"{f'safe at {rm.speed:g} m/s':<18}: {100 * st['safe_at_speed']:.1f} % of the ground at some "
          f"heading; {100 * st['mean_safe_heading_fraction']:.1f} % of headings on average")
    if args.output is not None:
        print(f"wrote arrays to {args.output}")
    if args.plot is not None:
        print(f"wrote plot to {args.plot}")
    return 0


# --------------------------------------------------------------------------------------------
# ompl-slip benchmark
# --------------------------------------------------------------------------------------------


def _configure_benchmark(p: argparse.ArgumentParser) -> None:
    _add_terrain_args(p, scenario=True)
    _add_model_args(p, propagator=True)
    p.add_argument("--planners", default="RRT", metavar="A,B,...",
                   help="comma-separated planner names of the registry (default RRT; an unknown name "
                        "lists the valid ones)")
    p.add_argument("--runs", type=int, default=10, metavar="N", help="runs per planner (default 10)")
    p.add_argument("--time", type=float, default=10.0, metavar="S",
                   help="time limit of one run [s] (default 10)")
    p.add_argument("--memory", type=float, default=4096.0, metavar="MB",
                   help="memory limit of one run [MB] (default 4096, OMPL's)")
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help="seed OMPL's generator and this package's planners: the benchmark repeats "
                        "(except runs that stop at the time limit, and optimising planners)")
    p.add_argument("--output", "-o", type=Path, default=None, metavar="LOG",
                   help="OMPL benchmark log to write (default benchmark-<terrain>.log)")
    p.add_argument("--db", type=Path, default=None, metavar="SQLITE",
                   help="also convert the log with OMPL's reader into Planner Arena's SQLite database "
                        "(replaced if it exists, unless --append)")
    p.add_argument("--append", action="store_true", help="add to an existing --db instead of replacing it")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG",
                   help="write a figure: time to solution, success rate and path duration per planner")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")


class _ProgressBar:
    """A one-line text bar on stderr (redrawn in place on a terminal; a line per planner otherwise)."""

    def __init__(self, stream=None, width: int = 30) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.shown = False

    def __call__(self, p) -> None:
        if not self.tty and not (p.finished and p.run + 1 == p.runs_per_planner):
            return
        frac = p.done / p.total if p.total else 1.0
        fill = round(self.width * frac)
        eta = p.elapsed / p.done * (p.total - p.done) if p.done else math.nan
        what = f"{p.planner} run {p.run + 1}/{p.runs_per_planner}" + (" done" if p.finished else "")
        text = (f"[{'#' * fill}{'-' * (self.width - fill)}] {p.done}/{p.total} {what}, {p.elapsed:.0f} s"
                + (f", ~{eta:.0f} s left" if math.isfinite(eta) and p.done < p.total else ""))
        if self.tty:
            self.stream.write("\r" + text.ljust(79))
            self.shown = True
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


def _run_benchmark(args: argparse.Namespace) -> int:
    from ompl_slip.errors import ParameterError
    from ompl_slip.ompl.benchmark import run_benchmark
    from ompl_slip.plotting import plot_benchmark
    from ompl_slip.validation import check_int_at_least, check_positive

    check_int_at_least("--runs", args.runs, 1)
    check_positive("--time", args.time, "s")
    check_positive("--memory", args.memory, "MB")
    if args.append and args.db is None:
        raise ParameterError("--append needs --db")
    _check_parent_dirs(args, ("--output", "--db", "--plot"))
    rover, model, risk = _models(args)
    terrain, start, goal, tolerance = _problem(args)
    label = args.scenario or args.terrain.stem
    output = args.output if args.output is not None else Path(f"benchmark-{label}.log")
    bar = None if args.no_progress else _ProgressBar()
    try:
        result = run_benchmark(
            terrain, start, goal, args.planners,
            runs=args.runs, time_limit=args.time, memory_limit=args.memory, rover=rover,
            slip_model=model, risk=risk, goal_tolerance=tolerance, propagator=args.propagator,
            seed=args.seed, name=f"ompl-slip_{label}", log_path=output, db_path=args.db,
            append_db=args.append, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    if args.plot is not None:
        _save_figure(plot_benchmark(result)["figure"], args.plot)
    bad = [r for r in result.records if r.solved and r.verify_passed is False]
    if args.json:
        doc = result.as_dict()
        doc.update(terrain=str(terrain.source), plot=str(args.plot) if args.plot else None)
        print(json.dumps(doc, default=str, allow_nan=True).replace("NaN", "null"))
    else:
        print(f"{result.name}: {len(result.planners)} planners x {result.run_count} runs, "
              f"{result.time_limit:g} s each, on {terrain.source} "
              f"(start {start[0]:g} {start[1]:g} {math.degrees(start[2]):g} deg, goal {goal[0]:g} {goal[1]:g}), "
              f"{result.total_time:.1f} s")
        print(result.summary_table())
        print(f"wrote OMPL's benchmark log to {result.log_path}")
        if result.db_path is not None:
            print(f"wrote Planner Arena database to {result.db_path}")
        if args.plot is not None:
            print(f"wrote plot to {args.plot}")
        if args.seed is not None and not result.seeded:
            print(f"{PROG}: warning: OMPL's generator could not be seeded in this process", file=sys.stderr)
    if bad:
        print(f"{PROG}: warning: {len(bad)} exact solution(s) failed the independent re-simulation "
              f"(max rho >= 1 somewhere on the path)", file=sys.stderr)
        return 1
    return 0


# --------------------------------------------------------------------------------------------
# ompl-slip plan
# --------------------------------------------------------------------------------------------

#: Files ``plan --output`` writes, by extension.
PLAN_OUTPUTS = (".json", ".csv")


def _configure_plan(p: argparse.ArgumentParser) -> None:
    _add_terrain_args(p, scenario=True)
    _add_model_args(p, propagator=True)
    p.add_argument("--planner", default="RRT", metavar="NAME",
                   help="planner name of the registry (default RRT, the paper's Algorithm 1; an unknown "
                        "name lists the valid ones)")
    p.add_argument("--time", type=float, default=None, metavar="S",
                   help="time limit of the solve [s] (default 10)")
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help="seed: the same seed and inputs give the same path")
    p.add_argument("--output", "-o", type=Path, default=None, metavar="PATH.json|.csv",
                   help="write the plan: JSON (states, controls, dense trajectory, verification) or "
                        "CSV (the dense trajectory, metadata as # comment lines)")
    p.add_argument("--plot", type=Path, default=None, metavar="PATH.png",
                   help="write a figure: the path over the terrain, linear velocity and both risks "
                        "against time")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _problem(args: argparse.Namespace):
    """Terrain, start (x, y, yaw rad), goal and goal tolerance from --terrain/--scenario."""
    from ompl_slip.errors import ParameterError
    from ompl_slip.ompl.planning import DEFAULT_GOAL_TOLERANCE
    from ompl_slip.terrain import Terrain
    from ompl_slip.terrain_io import load_scenario
    from ompl_slip.validation import check_finite, check_positive

    scenario = load_scenario(args.scenario) if args.scenario else None
    if scenario is None and (args.start is None or args.goal is None):
        raise ParameterError("--terrain needs --start X Y YAW_DEG and --goal X Y")
    start = tuple(args.start) if args.start is not None else scenario.start
    goal = tuple(args.goal) if args.goal is not None else scenario.goal
    for flag, values, names in (("--start", start, ("X", "Y", "YAW_DEG")), ("--goal", goal, ("X", "Y"))):
        for name, v in zip(names, values):
            check_finite(f"{flag} {name}", v, "deg" if name == "YAW_DEG" else "m")
    tolerance = (check_positive("--goal-tolerance", args.goal_tolerance, "m") if args.goal_tolerance is not None
                 else scenario.goal_tolerance if scenario is not None else DEFAULT_GOAL_TOLERANCE)
    for flag, value in (("--resolution", args.resolution), ("--cell-size", args.cell_size)):
        if value is not None:
            check_positive(flag, value, "m")
    if scenario is not None:
        terrain = scenario.terrain(**({} if args.resolution is None else {"resolution": args.resolution}))
    else:
        terrain = Terrain.load(args.terrain, resolution=args.resolution, cell_size=args.cell_size)
    return terrain, (start[0], start[1], math.radians(start[2])), goal, tolerance


def _check_plan_args(args: argparse.Namespace) -> None:
    """Everything that can be checked before loading files and planning (names the option)."""
    from ompl_slip.errors import ParameterError, unknown_name
    from ompl_slip.ompl.glue import PROPAGATORS
    from ompl_slip.ompl.registry import PLANNERS
    from ompl_slip.validation import check_positive

    if args.planner not in PLANNERS:
        raise unknown_name("planner", args.planner, tuple(PLANNERS))
    if args.propagator not in PROPAGATORS:
        raise unknown_name("propagator", args.propagator, PROPAGATORS)
    if args.time is not None:
        check_positive("--time", args.time, "s")
    if args.seed is not None and args.seed < 0:
        raise ParameterError(f"--seed must be a non-negative integer, got {args.seed}")
    if args.output is not None and args.output.suffix.lower() not in PLAN_OUTPUTS:
        raise ParameterError(f"--output {args.output}: unknown extension {args.output.suffix or '(none)'!r}; "
                             f"valid: {', '.join(PLAN_OUTPUTS)}")
    if args.plot is not None:
        from matplotlib.figure import Figure

        kinds = Figure().canvas.get_supported_filetypes()
        if args.plot.suffix.lower().lstrip(".") not in kinds:
            raise ParameterError(f"--plot {args.plot}: unknown image extension {args.plot.suffix or '(none)'!r}; "
                                 f"valid: {', '.join('.' + k for k in sorted(kinds))}")
    _check_parent_dirs(args, ("--output", "--plot"))


def _run_plan(args: argparse.Namespace) -> int:
    from ompl_slip.ompl.planning import DEFAULT_TIME_LIMIT, plan

    _check_plan_args(args)
    rover, model, risk = _models(args)
    time_limit = DEFAULT_TIME_LIMIT if args.time is None else args.time
    terrain, start, goal, tolerance = _problem(args)
    result = plan(terrain, start, goal, args.planner, rover=rover, slip_model=model, risk=risk,
                  time_limit=time_limit, goal_tolerance=tolerance, seed=args.seed,
                  propagator=args.propagator)
    has_path = len(result.controls) > 0 or (result.solved and len(result.states) > 0)
    ver = result.verify() if has_path else None
    warnings: list[str] = []
    if args.output is not None:
        if args.output.suffix.lower() == ".json":
            result.to_json(args.output)
        elif has_path:
            result.to_csv(args.output)
        else:
            warnings.append(f"no path to write to {args.output} (status: {result.status})")
    if args.plot is not None:
        if has_path:
            from ompl_slip.plotting import plot_sweep

            label = f"{result.planner_ran}, α = {risk.alpha:g}, m = {rover.mass:g} kg"
            fig, _ = plot_sweep(terrain, [result.trajectory()], [label], start=start, goal=goal,
                                title=f"{Path(terrain.source).name}: {result.status.lower()}")
            _save_figure(fig, args.plot)
        else:
            warnings.append(f"no path to plot to {args.plot} (status: {result.status})")
    if args.json:
        from dataclasses import asdict

        doc = result.metadata()
        doc.update(n_states=len(result.states), verification=asdict(ver) if ver else None,
                   output=str(args.output) if args.output else None,
                   plot=str(args.plot) if args.plot and has_path else None)
        print(json.dumps(doc, default=str, allow_nan=True).replace("NaN", "null").replace("Infinity", "null"))
    else:
        seed = f", seed {args.seed}" if args.seed is not None else ""
        print(f"terrain {terrain.source}: {terrain.shape[0]} x {terrain.shape[1]} cells of {terrain.cell_size:g} m")
        print(f"start ({start[0]:g}, {start[1]:g}, {math.degrees(start[2]):g} deg), goal ({goal[0]:g}, "
              f"{goal[1]:g}) within {tolerance:g} m; alpha {risk.alpha:g}, mass {rover.mass:g} kg, "
              f"{args.propagator} propagator, {time_limit:g} s limit{seed}")
        print(f"status            : {result.status}" + (f" ({result.message})" if result.message else ""))
        print(f"planner ran       : {result.planner_ran} ({result.implementation})")
        print(f"solve time        : {result.solve_time:.3f} s")
        if has_path:
            print(f"path              : {len(result.states)} states, duration {result.duration:.1f} s, "
                  f"ends {result.goal_distance:.3f} m from the goal")
            print(f"max risks         : rho(R_s) {ver.max_rho_s:.4f}, rho(R_beta) {ver.max_rho_beta:.4f} "
                  f"(threshold 1)")
            print(f"verification      : {'passed' if ver.passed else 'FAILED'} (re-simulated, {ver.samples} "
                  f"samples every {ver.dt:g} s or finer; {ver.off_domain_samples} off the model's domain; "
                  f"segment ends within {ver.max_state_error:.1e} m of the planner's states)")
        else:
            print("path              : none")
        if args.output is not None and not any(str(args.output) in w for w in warnings):
            print(f"wrote plan to {args.output}")
        if args.plot is not None and has_path:
            print(f"wrote plot to {args.plot}")
    for w in warnings:
        print(f"{PROG}: warning: {w}", file=sys.stderr)
    return 0 if result.solved else 1


# --------------------------------------------------------------------------------------------
# Registry and entry point
# --------------------------------------------------------------------------------------------

#: name -> Command: the subcommands and the parser's choices. Add an entry to add one.
COMMANDS: dict[str, Command] = {
    "model": Command(
        help="evaluate slip ratio, slip angle and both risks for one state",
        configure=_configure_model, run=_run_model,
        description="Evaluate the slip model (Eqs. 3-4) and the CVaR risk model (Eqs. 11-13) "
                    "for one slope, heading, speed and mass, and say whether it is traversable."),
    "fit": Command(
        help="fit the slip model to a dataset CSV and write a model file",
        configure=_configure_fit, run=_run_fit,
        description="Fit a1..a5 and b1..b5 (Eqs. 9-10) by least squares with SLSQP; print them "
                    "and the RMSEs, write the model file, optionally plot model vs data."),
    "riskmap": Command(
        help="top safe speed, best heading and safe headings for every place on a terrain",
        configure=_configure_riskmap, run=_run_riskmap,
        description="What an operator wants to see before planning: for every raster cell the "
                    "largest speed at which some heading keeps both risks below 1, the heading "
                    "that achieves it, and the fraction of headings safe at --speed. Prints a "
                    "summary; --plot draws it over the terrain, --output writes the arrays."),
    "plan": Command(
        help="plan a risk-constrained path for the rover over a terrain (the paper's Algorithm 1 by default)",
        configure=_configure_plan, run=_run_plan,
        description="Plan with a registry planner (default RRT) under the slip-risk constraints "
                    "rho(R_s) < 1 and rho(R_beta) < 1 from a start pose to a goal position; print "
                    "the status, the planner that ran, solve time, path duration, the path's max "
                    "risks and its independent re-simulation; --output writes the plan as JSON or "
                    "CSV, --plot draws the path over the terrain with velocity and risks. Exit 0 "
                    "when an exact, verified solution was found, 1 when not, 2 on bad input."),
    "benchmark": Command(
        help="benchmark planners with OMPL's Benchmark: log, Planner Arena database, summary, plot",
        configure=_configure_benchmark, run=_run_benchmark,
        description="Run ompl.tools.Benchmark over registry planners on a terrain, start and goal; "
                    "write OMPL's benchmark log (with max rho_s, max rho_beta, path duration, top "
                    "speed on slopes and the re-simulation verdict as run properties), optionally "
                    "convert it with OMPL's reader into Planner Arena's SQLite database, print a "
                    "summary per planner and plot it."),
}


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser with one subparser per entry of :data:`COMMANDS`."""
    parser = argparse.ArgumentParser(
        prog=PROG, description="Slip-aware, risk-constrained motion planning for wheeled rovers "
                               "(Nishishita & Ishigami 2025) on OMPL.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, cmd in COMMANDS.items():
        p = sub.add_parser(name, help=cmd.help, description=cmd.description or cmd.help)
        cmd.configure(p)
    return parser


def main(argv: "Sequence[str] | None" = None) -> int:
    """Run ``ompl-slip`` with ``argv`` (default: sys.argv[1:]); return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:          # --help (0) or a usage error (2): return, don't exit
        return exc.code if isinstance(exc.code, int) else 2
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format=f"{PROG}: %(levelname)s: %(message)s")
    try:
        return COMMANDS[args.command].run(args)
    except OmplSlipError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":          # pragma: no cover
    sys.exit(main())
