"""``ompl-slip riskmap``: top safe speed, best heading and safe headings for every place on a terrain.

What an operator wants to see before planning: for every raster cell the largest speed at which
some heading keeps both risks below 1, the heading that achieves it, and the fraction of headings
safe at --speed. Prints a summary; --plot draws it over the terrain, --output writes the arrays.
"""

from __future__ import annotations

import argparse
import math

from ompl_slip.cli.common import (Command, add_model_args, add_output_args, add_terrain_args, add_uncertainty_args,
                                  check_outputs, figure_output, load_models, load_terrain, load_uncertainty,
                                  print_json, print_written, save_figure)


#: Default ``--speed`` as a fraction of the rover's top speed: the safe-heading panel then shows how
#: much of the circle is safe (slope15's ramp: 21 % of headings at 0.1 m/s; at 0.3 m/s every cell
#: is 0 or 1, the ramp's top safe speed being 0.171 m/s).
DEFAULT_SPEED_FRACTION = 1.0 / 3.0


def configure(p: argparse.ArgumentParser) -> None:
    add_terrain_args(p, scenario=False)
    add_model_args(p, propagator=False)
    add_uncertainty_args(p)
    p.add_argument("--speed", type=float, default=None, metavar="M/S",
                   help="speed of the safe-heading fraction [m/s], 0..0.3 (default 0.1, a third of the "
                        "top speed: at the top speed the fraction is only 0 or 1 on the shipped terrains)")
    add_output_args(p, output=("PATH.npz", "write the arrays (numpy .npz, see RiskMap.save; the name must end in "
                                           ".npz)"),
                    plot=("PNG", "write a figure: top safe speed and safe-heading fraction over the terrain, with "
                                 "best-heading arrows"))


def run(args: argparse.Namespace) -> int:
    from ompl_slip.errors import ParameterError
    from ompl_slip.safety.riskmap import risk_map
    from ompl_slip.validation import check_finite

    rover, model, risk = load_models(args)
    speed = (DEFAULT_SPEED_FRACTION * rover.max_speed if args.speed is None
             else check_finite("--speed", args.speed, "m/s"))
    if not 0.0 <= speed <= rover.max_speed:
        raise ParameterError(f"--speed must lie in [0, {rover.max_speed:g}] m/s (the rover's top "
                             f"speed), got {args.speed!r}")
    check_outputs(args, {"--output": (args.output, (".npz",)), "--plot": figure_output(args.plot)})
    terrain = load_terrain(args)
    rm = risk_map(terrain, rover, model, risk, speed=speed, uncertainty=load_uncertainty(args, terrain))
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
        save_figure(fig, args.plot)
    st = rm.summary()
    if args.json:
        print_json({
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
        })
        return 0
    ny, nx = terrain.shape
    print(f"terrain {args.terrain}: {ny} x {nx} cells of {terrain.cell_size:g} m, "
          f"{st['ground_cells']} with ground")
    print(f"alpha {rm.alpha:g}, mass {rm.mass:g} kg, max speed {rm.max_speed:g} m/s"
          + (f", slip model {args.slip_model}" if args.slip_model else ""))
    off = [f"{100 * st['steep']:.1f} % steeper than the model's {math.degrees(model.max_slope):g} deg domain"]
    if st["unbounded"] > 0.0:   # next to a hole the ground between posts is unknown: not a slope
        off.append(f"{100 * st['unbounded']:.1f} % beside nodata, where the ground is not known")
    print(f"traversable       : {100 * st['traversable']:.1f} % of the ground ({'; '.join(off)})")
    if st["traversable"] > 0.0:
        print(f"top safe speed    : median {st['top_speed_median']:.3f}, min "
              f"{st['top_speed_min']:.3f}, max {st['top_speed_max']:.3f} m/s (traversable cells)")
    else:
        print("top safe speed    : 0 everywhere (nothing is safe, not even standstill)")
    print(f"{f'safe at {rm.speed:g} m/s':<18}: {100 * st['safe_at_speed']:.1f} % of the ground at some "
          f"heading; {100 * st['mean_safe_heading_fraction']:.1f} % of headings on average")
    print_written(("arrays", args.output), ("plot", args.plot))
    return 0


COMMAND = Command.of(__doc__, configure, run)
