"""``ompl-slip fleet``: plan a fleet of cargo rovers on one site, every leg safe at its mass, never closer than the separation.

Reads a fleet spec (JSON or YAML: the terrain, the rovers, their legs and cargo; docs/fleet.md),
plans every leg alone (exact, verified at its mass), schedules the rovers in priority order around
each other's space-time reservations, re-checks the whole plan independently (every leg
re-simulated on the source, the separation on a fine time grid) and writes the fleet file. Exit 0
when the plan passed the check, 1 when no plan was found or it failed the check, 2 for a bad spec.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ompl_slip.cli.common import (Command, add_output_args, check_outputs, figure_output, print_json,
                                  print_written, save_figure)


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", type=Path, metavar="SPEC", help="fleet spec (.json, .yaml or .yml)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="legs planned at once, each in its own process (default: the cores, at most 2)")
    p.add_argument("--check-dt", type=float, default=None, metavar="S",
                   help="time grid of the independent separation check [s] (default 0.1)")
    p.add_argument("--animation", type=Path, default=None, metavar="FILE.gif",
                   help="write an animation of the fleet (.gif; .mp4 needs ffmpeg)")
    add_output_args(p, output=("FLEET.json", "write the fleet plan (every rover's legs in time) and its check"),
                    plot=("FIG.png", "write the paths coloured by rover and the timeline of legs and waits"))


def run(args: argparse.Namespace) -> int:
    import sys

    from ompl_slip.fleet import load_fleet_spec, plan_fleet, verify_fleet
    from ompl_slip.fleet.prioritized import DEFAULT_WORKERS, LegNotSolved, Unschedulable
    from ompl_slip.fleet.verify import DEFAULT_CHECK_DT
    from ompl_slip.validation import check_int_at_least, check_positive

    check_outputs(args, {"--output": (args.output, (".json",)), "--plot": figure_output(args.plot),
                         "--animation": (args.animation, (".gif", ".mp4"))}, inputs={"SPEC": args.spec})
    workers = DEFAULT_WORKERS if args.workers is None else check_int_at_least("--workers", args.workers, 1)
    check_dt = DEFAULT_CHECK_DT if args.check_dt is None else check_positive("--check-dt", args.check_dt, "s")
    spec = load_fleet_spec(args.spec)
    try:
        fleet = plan_fleet(spec, workers=workers)
    except (LegNotSolved, Unschedulable) as exc:       # the work ran and found no plan: exit 1
        print(f"ompl-slip: no fleet plan: {exc}", file=sys.stderr)
        return 1
    ver = verify_fleet(fleet, dt=check_dt)
    summary = fleet.summary()
    if args.output is not None:
        fleet.to_json(args.output, verification=ver.as_dict())
    if args.plot is not None:
        from matplotlib.figure import Figure

        from ompl_slip.plotting import plot_fleet, plot_fleet_timeline

        fig = Figure(figsize=(13, 6), layout="constrained")
        ax_p, ax_t = fig.subplots(1, 2, width_ratios=(1, 1.3))
        plot_fleet(fleet, ax=ax_p)
        plot_fleet_timeline(fleet, ax=ax_t)
        save_figure(fig, args.plot)
    if args.animation is not None:
        from ompl_slip.outputs import atomic_path
        from ompl_slip.plotting import animate_fleet

        anim = animate_fleet(fleet)["animation"]
        with atomic_path(args.animation, what="animation") as tmp:
            anim.save(tmp, writer="pillow" if args.animation.suffix.lower() == ".gif" else "ffmpeg")
    if args.json:
        print_json({**summary, "verification": ver.as_dict(), "stats": fleet.stats})
    else:
        print(f"{summary['rovers_n']} rovers, {summary['legs_n']} legs: makespan {summary['makespan_s']:.1f} s "
              f"({summary['makespan_over_alone']:.3f}x the longest chain alone, {summary['makespan_over_bound']:.3f}x "
              f"its lower bounds), {summary['delivered_kg']:g} kg delivered, {summary['kg_per_hour']:.0f} kg/h; "
              f"planned in {fleet.stats['alone_s']:.1f} s alone + {fleet.stats['coordinate_s']:.1f} s in time "
              f"({fleet.stats['reorders']} re-orderings, {fleet.stats['replans']} re-plannings around reserved places)")
        for r in fleet.rovers:
            print(f"  {r.name}: finishes at {r.finish:.1f} s, waits {r.waiting_s:.1f} s")
        state = "passed" if ver.passed else "FAILED"
        print(f"check {state}: {ver.legs_passed}/{ver.legs} legs re-simulated safe at their mass, least separation "
              f"{ver.min_separation_m:.3f} m (>= {ver.separation_m:g} m) every {ver.dt:g} s"
              + "".join(f"\n  {p}" for p in ver.problems))
        print_written(("the fleet plan", args.output), ("the plot", args.plot), ("the animation", args.animation))
    return 0 if ver.passed else 1


COMMAND = Command.of(__doc__, configure, run)
