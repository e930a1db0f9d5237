"""``ompl-slip campaign``: run a campaign of seeded plans on Dask; one table row per run.

Run a campaign (sites x masses x alphas x planners x propagators, or x the cases SPEC lists, once
per seed) on Dask: an embedded LocalCluster of --workers processes by default, or an existing
cluster with --scheduler (or DASK_SCHEDULER_ADDRESS). The campaign comes from SPEC (a JSON or YAML
file; docs/campaigns.md) and/or the flags, which override the file's values. Every run plans in a
fresh process (same seed, same path, on any worker) and becomes one row of --output (CSV; a Parquet
copy when pyarrow is installed). A run whose process dies or hangs past its limit is recorded as
failed and retried once. Running the same command again resumes: finished runs are kept, the rest
are run. Exit status 0 when every run gave a result, 1 when some failed, 2 on bad input, 130 when
interrupted (the finished rows are kept).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ompl_slip.cli.common import PROG, Command, add_output_args, add_uncertainty_args, save_figure, scalar_sigmas


def _names(option: str, text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _numbers(option: str, text: str) -> list[float]:
    from ompl_slip.errors import ParameterError

    try:
        return [float(t) for t in _names(option, text)]
    except ValueError:
        raise ParameterError(f"{option} must be comma-separated numbers, got {text!r}") from None


def _seeds(option: str, text: str):
    from ompl_slip.errors import ParameterError

    try:
        values = [int(t) for t in _names(option, text)]
    except ValueError:
        raise ParameterError(f"{option} must be a count N or comma-separated seeds, got {text!r}") from None
    return values[0] if len(values) == 1 and "," not in text else values


def _number(option: str, value: float) -> float:
    return value                        # argparse read it (type=float)


#: The flags that set a field of the campaign (over SPEC's value): flag -> (field, reader of the
#: flag's value, METAVAR, help). One table for the parser and for the campaign.
OVERRIDES = {
    "--masses": ("masses", _numbers, "KG,...", "total masses [kg] (default 50)"),
    "--alphas": ("alphas", _numbers, "A,...", "CVaR risk levels in (0, 1) (default 0.7)"),
    "--planners": ("planners", _names, "A,B", "registry planner names (default RRT)"),
    "--propagators": ("propagators", _names, "ideal,slip", "motion models (default ideal)"),
    "--seeds": ("seeds", _seeds, "N|S,T,...", "a count N (seeds 0..N-1) or comma-separated seeds (default 3)"),
    "--time": ("time_limit", _number, "S", "budget of one run [s] (default 10): the best path found within it, "
               "as plan's"),
    "--optimize": ("optimize", _number, "S", "the explicit split (as plan --optimize): the planner's --time, "
                   "then S more seconds of improvement (default 0: one budget, --time)"),
    "--timeout-margin": ("timeout_margin", _number, "S", "kill a run still going this long after its time "
                         "limit (default 60)"),
}


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", nargs="?", type=Path, default=None, metavar="SPEC",
                   help="campaign file (.json, .yaml, .yml); optional when --scenarios is given")
    p.add_argument("--output", "-o", type=Path, required=True, metavar="CSV",
                   help="the table, one row per run (resumed if it exists, unless --fresh)")
    p.add_argument("--scenarios", default=None, metavar="A,B", help="shipped scenarios (e.g. slope15,crater)")
    for flag, (_, read, metavar, text) in OVERRIDES.items():
        p.add_argument(flag, default=None, metavar=metavar, help=text, type=float if read is _number else str)
    p.add_argument("--first-solution", action="store_true", default=None,
                   help="the paper's Algorithm 1 in every run: the planner's first solution as it is")
    add_uncertainty_args(p, per_terrain=False)
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the embedded LocalCluster (default min(2, CPUs))")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786 (default DASK_SCHEDULER_ADDRESS)")
    p.add_argument("--executor", default="auto", choices=("auto", "dask", "local"),
                   help="dask, local threads (no Dask), or auto: dask when installed (default)")
    p.add_argument("--dashboard", default="127.0.0.1:8787", metavar="ADDR|none",
                   help="address of the embedded cluster's dashboard (default 127.0.0.1:8787; "
                        "needs bokeh; 'none' turns it off)")
    p.add_argument("--fresh", action="store_true", help="start afresh instead of resuming --output")
    add_output_args(p, plot=("PNG", "write a figure: solve time, success rate and path duration per case"),
                    json=None, progress=True)


class _Bar:
    """tqdm on a terminal (when installed), else nothing: the rows are the record."""

    def __init__(self, enabled: bool) -> None:
        self.bar = None
        self.enabled = enabled and sys.stderr.isatty()

    def __call__(self, p) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            try:
                from tqdm import tqdm
            except ImportError:
                self.enabled = False
                return
            self.bar = tqdm(total=p.total, initial=p.done - 1, unit="run", file=sys.stderr,
                            dynamic_ncols=True)
        self.bar.update(1)
        self.bar.set_postfix_str(f"{p.row['case']} seed {p.row['seed']}: {p.row['status']}", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _campaign(args: argparse.Namespace):
    from dataclasses import replace

    from ompl_slip.campaign import Campaign, Site, load_campaign
    from ompl_slip.errors import ParameterError

    overrides = {}
    for flag, (key, read, _, _) in OVERRIDES.items():
        value = getattr(args, flag.lstrip("-").replace("-", "_"))
        if value is not None:
            overrides[key] = read(flag, value)
    if args.first_solution:
        overrides["first_solution"] = True
    sigmas = scalar_sigmas(args)
    if sigmas:                          # every case's errors (a listed case's own still wins)
        from ompl_slip.safety.uncertainty import InputUncertainty

        overrides["uncertainty"] = InputUncertainty(**sigmas)
    sites = tuple(Site(name=n, scenario=n) for n in _names("--scenarios", args.scenarios or ""))
    if args.spec is not None:
        c = load_campaign(args.spec)
        own = [case.label for case in c.cases if case.time_limit is not None]
        if own and args.time is not None:
            raise ParameterError(f"--time: case {own[0]!r} of {args.spec} has its own time_limit (set it there)")
        return replace(c, **overrides, **({"sites": sites} if sites else {}))
    if not sites:
        raise ParameterError("give a campaign file SPEC or --scenarios")
    return Campaign(sites=sites, **overrides)


def _quiet_dask(verbose: bool) -> None:
    """Dask logs its cluster's life at INFO and warns when 8787 is taken (it picks another port,
    and the link printed here is the real one): shown with -v only."""
    import logging
    import warnings

    if not verbose:
        import importlib

        try:   # importing distributed sets its loggers' levels: set them after
            importlib.import_module("distributed")
        except ImportError:
            return
        logging.getLogger("distributed").setLevel(logging.WARNING)
        warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)


def run(args: argparse.Namespace) -> int:
    from ompl_slip.campaign import run_campaign
    from ompl_slip.campaign.spec import seeds_text
    from ompl_slip.outputs import check_outputs

    campaign = _campaign(args)
    _quiet_dask(getattr(args, "verbose", False))
    if args.plot is not None:
        check_outputs({"--plot": (args.plot, (".png", ".svg", ".pdf"))},
                      inputs={"--output": args.output, "SPEC": args.spec})
    check_outputs({"--output": (args.output, (".csv",))}, inputs={"SPEC": args.spec})
    dashboard = None if args.dashboard.lower() == "none" else args.dashboard
    limits = sorted({case.time_limit for _, case in campaign.site_cases()})
    n = len(campaign.seeds) * campaign.n_cases
    print(f"{campaign.name}: {campaign.n_cases} case(s) x {len(campaign.seeds)} seed(s) "
          f"({seeds_text(campaign.seeds)}) = {n} runs, {'/'.join(f'{t:g}' for t in limits)} s limit"
          + (f" + {campaign.optimize:g} s optimisation" if campaign.optimize > 0.0 else
             " (first solution)" if campaign.first_solution else " (anytime)")
          + ("" if campaign.uncertainty is None else
             "; input errors " + ", ".join(f"{k} {v:g}" for k, v in campaign.uncertainty.as_dict().items() if v)),
          flush=True)

    def started(ex) -> None:
        where = f"Dask, {ex.workers} worker thread(s)" if ex.name == "dask" else f"{ex.workers} local thread(s)"
        print(f"running on {where}" + (f"; dashboard {ex.dashboard_link}" if ex.dashboard_link else ""),
              file=sys.stderr, flush=True)

    bar = _Bar(not args.no_progress)
    try:
        result = run_campaign(campaign, args.output, executor=args.executor, workers=args.workers,
                              scheduler=args.scheduler, dashboard=dashboard, resume=not args.fresh,
                              progress=bar, on_executor=started, inputs={"SPEC": args.spec})
    except KeyboardInterrupt:
        bar.close()
        print(f"{PROG}: interrupted; the finished runs are in {args.output}: run the same command "
              "again to resume", file=sys.stderr)
        return 130

    bar.close()
    if result.resumed:
        print(f"resumed: {result.resumed} run(s) were already in {args.output}")
    print()
    print("Medians per case over its runs (path statistics over the solved runs); "
          "'failed' counts runs without a result")
    print(result.summary_table())
    written = list(result.outputs)
    if args.plot is not None:
        from ompl_slip.plotting import plot_campaign

        fig = plot_campaign(result.stats, title=f"{campaign.name}: {n} runs")["figure"]
        save_figure(fig, args.plot)
        written.append(args.plot)
    print()
    print(f"wrote {', '.join(map(str, written))}; {result.wall_time:.0f} s on {result.executor} "
          f"({result.workers} at a time)")
    failed = [r for r in result.rows if r["status"] in NOT_RUN or str(r["status"]).startswith("Invalid")]
    for r in failed[:5]:
        print(f"{PROG}: warning: {r['case']} seed {r['seed']}: {r['status']}: {r['failure'] or r['message']}",
              file=sys.stderr)
    return 1 if failed else 0


#: Statuses of runs that produced no plan because something is wrong (OMPL's "Invalid start",
#: "Invalid goal" ... count too): the command then exits 1.
NOT_RUN = ("failed", "error", "Crash", "Abort", "Unrecognized goal type")


COMMAND = Command.of(__doc__, configure, run)
