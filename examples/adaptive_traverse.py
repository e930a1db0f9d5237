"""Learning the soil while driving: the adaptive loop against the fixed-model baseline.

On ``slope15`` (the paper's 15 deg ramp) and on a 40 m real-DEM-like site, the rover plans with
Table 2 and drives through a truth world whose soil is looser (1.4 x the slip amplitudes a1, b1,
40 % more slip at the same inputs; :mod:`ompl_slip.adaptation.truth_world`). With adaptation
(:mod:`ompl_slip.adaptation.drive`) it estimates a1, a5, b1, b5 from the measured slip after every step,
re-checks the rest of its plan and re-plans when it is no longer safe; without, it keeps Table 2.
Every plan is anytime within its budget (``--time`` for the first, before the rover moves; RRT's
first solutions with ``--first-solution``). For each terrain one figure (``adaptive_<terrain>.png``
in ``--out``): the driven paths with the re-plan moments, true vs estimated parameters over time,
the true risk along each path, arrival times; and a line per drive on stdout, with the arrival
against the true-soil bound (the certified lower bound computed with the true soil).

Run it from the repository root::

    python examples/adaptive_traverse.py                 # both terrains, seed 1
    python examples/adaptive_traverse.py --terrain slope15 --looser 1.3 --seed 4
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def _terrain(name):
    from ompl_slip import Terrain
    from ompl_slip.terrain.scenarios import load_scenario
    from ompl_slip.terrain.synthetic import dem_site

    if name == "slope15":
        return load_scenario("slope15").terrain(), (10.0, 3.0, math.pi / 2), (10.0, 17.0), 1.0
    t = Terrain.from_mesh(dem_site(40.0, 40.0, post=0.5, max_slope_deg=15.0, seed=7), 0.25)
    return t, (5.0, 5.0, math.radians(45.0)), (35.0, 35.0), 5.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", choices=("slope15", "dem40", "both"), default="both")
    ap.add_argument("--looser", type=float, default=1.4, help="true slip amplitudes / the planner's (default 1.4)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--time", type=float, default=30.0, help="budget of the first plan [s] (default 30)")
    ap.add_argument("--first-solution", action="store_true", help="every plan RRT's first solution (the paper's)")
    ap.add_argument("--out", type=Path, default=Path("out/adaptive"))
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    from ompl_slip import SlipModel
    from ompl_slip.adaptation.drive import AnytimeSettings, drive
    from ompl_slip.outputs import atomic_path
    from ompl_slip.plotting import plot_drive
    from ompl_slip.adaptation.truth_world import TruthWorld, looser

    args.out.mkdir(parents=True, exist_ok=True)
    truth = looser(SlipModel(), args.looser)
    for name in (("slope15", "dem40") if args.terrain == "both" else (args.terrain,)):
        terrain, start, goal, budget = _terrain(name)
        runs = []
        for adapt in (True, False):
            world = TruthWorld(terrain, truth, seed=args.seed)
            d = drive(terrain, start, goal, world, adapt=adapt, seed=args.seed, replan_budget=budget, plan_time=args.time,
                      anytime=AnytimeSettings(first_solution=args.first_solution))
            runs.append(d)
            mode = "adaptive" if adapt else "fixed model"
            print(f"{name} {mode:11s}: {'arrived' if d.arrived else 'stopped: ' + d.stopped} after {d.time_s:.1f} s "
                  f"(first plan {d.first_plan_duration_s:.1f} s), largest true risk {d.max_true_rho:.3f} "
                  f"({'safe' if d.safe else 'UNSAFE'}), {len(d.replans)} re-plans; true-soil bound "
                  f"{d.true_bound_s:.1f} s, arrival / bound {d.bound_ratio:.2f}", flush=True)
        fig = plot_drive(runs, ["adaptive", "fixed model"], truth, terrain)["figure"]
        fig.suptitle(f"{name}: a soil {100 * (args.looser - 1):.0f} % looser than the planner's model")
        path = args.out / f"adaptive_{name}.png"
        with atomic_path(path, what="figure") as tmp:
            fig.savefig(tmp, dpi=100, format="png")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
