"""``ompl-slip fit``: fit the slip model to a dataset CSV and write a model file.

Fit a1..a5 and b1..b5 (Eqs. 9-10) by least squares with SLSQP; print them and the RMSEs, write the
model file, optionally plot model vs data.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ompl_slip.cli.common import (PROG, Command, add_output_args, add_wheel_radius_arg, check_outputs, figure_output,
                                  print_json, print_written, save_figure)


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("data", type=Path, metavar="DATA.csv",
                   help="slip dataset (columns slope_deg, heading_deg, speed_mps or omega_radps, "
                        "mass_kg, slip_ratio, slip_angle_rad)")
    p.add_argument("--reference-mass", type=float, default=None, metavar="KG",
                   help="reference mass m0 of k_m = m / m0 [kg] (default 60)")
    p.add_argument("--max-slope", type=float, default=None, metavar="DEG",
                   help="domain |slope| <= this of the fitted model [deg] (default 20)")
    add_wheel_radius_arg(p, "for a speed_mps column")
    add_output_args(p, output=("MODEL.json", "model file to write (default: DATA.model.json beside the data)"),
                    plot=("FIT.png", "also write a plot of model vs data (slip vs slope per heading)"),
                    progress=True)


def run(args: argparse.Namespace) -> int:
    from ompl_slip.models.dataset import DEFAULT_WHEEL_RADIUS, read_dataset
    from ompl_slip.models.fitting import DEFAULT_SCREEN_ROWS, fit_slip_model
    from ompl_slip.models.slip_model import DEFAULT_MAX_SLOPE, DEFAULT_REFERENCE_MASS

    output = args.output if args.output is not None else args.data.with_suffix(".model.json")
    check_outputs(args, {"--output": (output, (".json",)), "--plot": figure_output(args.plot)},
                  inputs={"DATA.csv": args.data})
    try:
        size = args.data.stat().st_size
    except OSError:
        size = 0                        # read_dataset says what is wrong with the file
    if size > 8 << 20 and not args.no_progress:
        print(f"{PROG}: fit {args.data}: reading {size / 2**20:.0f} MiB", file=sys.stderr, flush=True)
    data = read_dataset(args.data, wheel_radius=(DEFAULT_WHEEL_RADIUS if args.wheel_radius is None
                                                 else args.wheel_radius))
    max_slope = DEFAULT_MAX_SLOPE if args.max_slope is None else math.radians(args.max_slope)
    long_fit = len(data) > DEFAULT_SCREEN_ROWS and not args.no_progress     # a long fit says where it is

    def progress(stage: str) -> None:
        print(f"{PROG}: fit {args.data}: {stage}", file=sys.stderr, flush=True)

    if long_fit:
        progress(f"{len(data)} rows read; fitting")
    result = fit_slip_model(
        data, reference_mass=DEFAULT_REFERENCE_MASS if args.reference_mass is None
        else args.reference_mass, max_slope=max_slope, progress=progress if long_fit else None)
    if result.success:                  # a fit that did not converge never replaces a model file
        result.save(output)
    if args.plot is not None:
        from ompl_slip.plotting import plot_fit

        save_figure(plot_fit(result.model, data)["figure"], args.plot, dpi=120)
    m = result.model
    if args.json:
        print_json({
            "dataset": str(args.data), "n_samples": result.n_samples, "a": list(m.a),
            "b": list(m.b), "reference_mass_kg": m.reference_mass,
            "max_slope_deg": math.degrees(m.max_slope), "rmse_slip_ratio": result.rmse_slip_ratio,
            "rmse_slip_angle_rad": result.rmse_slip_angle, "success": result.success,
            "messages": list(result.messages), "warnings": list(result.warnings),
            "output": str(output) if result.success else None,
            "plot": str(args.plot) if args.plot else None,
        })
    else:
        print(f"fitted {result.n_samples} cases from {args.data} "
              f"(m0 = {m.reference_mass:g} kg, max slope {math.degrees(m.max_slope):g} deg)")
        print("a = " + "  ".join(f"{v:.6g}" for v in m.a))
        print("b = " + "  ".join(f"{v:.6g}" for v in m.b))
        print(f"RMSE slip ratio = {result.rmse_slip_ratio:.6g}, "
              f"RMSE slip angle = {result.rmse_slip_angle:.6g} rad")
        print_written(("model", output if result.success else None), ("plot", args.plot))
    if not result.success:
        print(f"{PROG}: warning: the fit did not converge ({'; '.join(result.messages)}); "
              f"{output} was not written", file=sys.stderr)
        return 1
    return 0


COMMAND = Command.of(__doc__, configure, run)
