"""What a campaign gives back: its rows and per-case statistics, and, when the paths are kept,
each run with its path (:class:`RunResult`) and each case's medians and representative run
(:class:`CaseSummary`).

Per case (:func:`summarize`): solved k of N (exact solutions that passed the independent
re-simulation), the median solve time over all runs (an unsolved run counts with the time it
took), and the medians of the path statistics over the solved runs
(:func:`ompl_slip.campaign.table.case_medians`). The representative run of a case (the one to
plot) is its median-duration solved run (the lower median for an even count).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ompl_slip.campaign.metrics import RunMetrics
from ompl_slip.campaign.run import METRIC_COLUMNS, RunOutcome
from ompl_slip.campaign.spec import Campaign, Case, RunSpec
from ompl_slip.campaign.table import NO_RESULT, SUMMARY_HEADER, case_medians, markdown_table, summary_rows
from ompl_slip.motion.trajectory import Trajectory

__all__ = ["CampaignResult", "CaseSummary", "RunResult", "summarize"]


@dataclass(frozen=True, eq=False)
class RunResult:
    """One run of a case with its path: what :func:`ompl_slip.plan` returned, without the terrain.

    Attributes
    ----------
    case : Case
    case_index : int
        Position of the case in the campaign.
    run : int
        Run index within the case (0-based).
    seed : int
    status : str
        OMPL's status ("Exact solution", "Approximate solution", "Timeout", ...).
    solved : bool
        Exact solution that passed the independent re-simulation.
    planner_ran : str
    implementation : {"native", "python", "custom"}
    solve_time : float, s
    wall_time : float, s
        Whole run in its worker (setup, solve, re-simulation).
    message : str
    states : (n, 3) array
    controls : (n - 1, 2) array, rad/s
    durations : (n - 1,) array, s
    trajectory : Trajectory or None
        Re-simulated every ``dt``; None when there is no path.
    metrics : RunMetrics or None
        None when there is no path.
    """

    case: Case
    case_index: int
    run: int
    seed: int
    status: str
    solved: bool
    planner_ran: str
    implementation: str
    solve_time: float
    wall_time: float
    message: str
    states: np.ndarray
    controls: np.ndarray
    durations: np.ndarray
    trajectory: Trajectory | None
    metrics: RunMetrics | None

    @classmethod
    def of(cls, case: Case, spec: RunSpec, outcome: RunOutcome) -> "RunResult":
        """The run ``spec`` of ``case`` from the engine's outcome."""
        row = outcome.row
        empty = outcome.states is None
        return cls(case=case, case_index=spec.case_index, run=spec.run, seed=spec.seed, status=row["status"],
                   solved=bool(row.get("solved")), planner_ran=row.get("planner_ran") or "",
                   implementation=row.get("implementation") or "",
                   solve_time=float(row["solve_time_s"]) if row.get("solve_time_s") is not None else math.nan,
                   wall_time=float(row.get("run_time_s") or math.nan), message=row.get("message") or "",
                   states=np.empty((0, 3)) if empty else outcome.states,
                   controls=np.empty((0, 2)) if empty else outcome.controls,
                   durations=np.empty(0) if empty else outcome.durations,
                   trajectory=outcome.trajectory, metrics=outcome.metrics)

    @property
    def duration(self) -> float:
        """Travel time of the path (s), NaN without a path."""
        return float(np.sum(self.durations)) if len(self.durations) else math.nan

    def row(self) -> dict:
        """The columns of :func:`~ompl_slip.campaign.table.case_medians` of this run."""
        row = {"status": self.status, "solved": self.solved and self.metrics is not None,
               "solve_time_s": None if self.status in NO_RESULT else self.solve_time}
        if self.metrics is not None:
            row.update({col: getattr(self.metrics, name) for name, col in METRIC_COLUMNS.items()})
        return row


@dataclass(frozen=True, eq=False)
class CaseSummary:
    """Medians over the runs of one case (module docstring).

    Attributes
    ----------
    case : Case
    runs : tuple of RunResult
        In run order.
    n_solved, n_runs : int
    solve_time : float, s
        Median over all runs.
    medians : RunMetrics
        Per path statistic, the median over the solved runs (NaN when none solved; ramp time and
        top speed are not summarised: NaN). Each is also an attribute of the summary:
        ``summary.duration`` is ``summary.medians.duration``.
    representative : RunResult or None
        The median-duration solved run (lower median), the one to plot.
    planners_ran : tuple of str
        Distinct planners that ran, with their implementation ("RRT (native)").
    """

    case: Case
    runs: tuple[RunResult, ...]
    n_solved: int
    n_runs: int
    solve_time: float
    medians: RunMetrics
    representative: RunResult | None
    planners_ran: tuple[str, ...] = ()

    def __getattr__(self, name: str) -> float:
        medians = self.__dict__.get("medians")
        if medians is not None and name in METRIC_COLUMNS:
            return getattr(medians, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def values(self, name: str) -> np.ndarray:
        """One statistic of :class:`RunMetrics` over the solved runs, in run order."""
        return np.array([getattr(r.metrics, name) for r in self.runs if r.solved], dtype=float)


def summarize(case: Case, runs: Sequence[RunResult]) -> CaseSummary:
    """Medians of a case's runs (module docstring) and its representative run."""
    runs = tuple(sorted(runs, key=lambda r: r.run))
    solved = [r for r in runs if r.solved and r.metrics is not None]
    med = case_medians([r.row() for r in runs])
    representative = None
    if solved:
        by_duration = sorted(solved, key=lambda r: (r.metrics.duration, r.run))
        representative = by_duration[(len(by_duration) - 1) // 2]
    ran = tuple(dict.fromkeys(f"{r.planner_ran} ({r.implementation})" for r in runs if r.planner_ran))
    medians = RunMetrics(**{name: med.get(col, math.nan) for name, col in METRIC_COLUMNS.items()})
    return CaseSummary(case=case, runs=runs, n_solved=len(solved), n_runs=len(runs),
                       solve_time=med["solve_time_s"], medians=medians, representative=representative,
                       planners_ran=ran)


@dataclass(frozen=True, eq=False)
class CampaignResult:
    """Outcome of :func:`~ompl_slip.campaign.run_campaign`.

    Attributes
    ----------
    campaign : Campaign
    rows : list of dict
        One per run of the campaign, in run order (resumed rows included).
    stats : list of CaseStats
        Per case, in case order (computed; :func:`ompl_slip.plotting.plot_campaign` draws them).
    outputs : list of Path
        Files written (the CSV, and the Parquet copy when pyarrow is installed).
    resumed : int
        Runs found already finished in the output table.
    executor : str
    workers : int
    dashboard_link : str or None
    wall_time : float, s
    cases : tuple of CaseSummary
        With ``keep_paths``: per case, in case order, its runs with their paths (resumed runs,
        whose paths were not kept, are left out); else empty.
    """

    campaign: Campaign
    rows: list
    stats: list
    outputs: list
    resumed: int
    executor: str
    workers: int
    dashboard_link: str | None
    wall_time: float
    cases: tuple[CaseSummary, ...] = ()

    def summary_table(self) -> str:
        """Medians per case as a Markdown table."""
        return markdown_table(SUMMARY_HEADER, summary_rows(self.stats))

    def all_runs(self) -> list[RunResult]:
        """Every kept run of every case."""
        return [r for c in self.cases for r in c.runs]
