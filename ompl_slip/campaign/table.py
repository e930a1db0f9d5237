"""The campaign's tidy table: one row per run, written so that no finished row is lost.

Columns (:data:`COLUMNS`, units in the names): the run's parameters (``run_id`` ... ``seed``, with
the standard deviations of its declared input errors, empty for exact inputs), its
outcome (``status`` is OMPL's status name, ``"failed"`` when the run's process died or hung and
``"error"`` when the planner refused the request; ``attempts`` and ``failure`` say what happened to
earlier attempts), times (UTC start and end, solve, wall and CPU time in the run's process, and
the run's whole time with process start), the path (duration, the case's certified lower bound
on any safe path's duration (:mod:`ompl_slip.safety.lower_bound`) and ``duration / bound``; with
``optimize`` the optimised path, and the planner's and the re-timed durations, the shortcuts
tried and kept and the time spent by the optimiser), verification
by re-simulation, max risks, the Section 4.3 statistics of :mod:`ompl_slip.campaign.metrics`) and where it ran
(``worker``, ``host``, ``pid``).

Writing (:class:`TableWriter`): every finished row is appended to a journal next to the table
(``.<name>.journal``, one JSON line, flushed and fsync'ed before the next row is taken), and the
table itself is rewritten atomically (:func:`ompl_slip.outputs.atomic_write`) every
``flush_every`` seconds and at the end, when the journal is removed. A crash loses at most the
run in flight; :func:`read_rows` merges the table and a journal left behind (a torn last journal
line is ignored; every value is checked against its column's type), which is how a campaign
resumes. A resumed writer starts a fresh journal with the rows it keeps (written beside and
renamed into place), so a torn line never has records appended to it and the journal holds one
record per run however often the campaign is resumed. A journal or table that cannot be written
(a full disk) is an :class:`~ompl_slip.errors.OutputError` naming the file. CSV always; also
Parquet (same stem) when ``pyarrow`` is installed.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import logging
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ompl_slip.errors import OutputError, ParameterError
from ompl_slip.outputs import atomic_path, atomic_write

__all__ = ["COLUMNS", "CaseStats", "TableWriter", "case_medians", "case_stats", "journal_path",
           "markdown_table", "parquet_available", "read_rows", "summary_rows", "write_table"]

log = logging.getLogger(__name__)

_S, _F, _I, _B = "str", "float", "int", "bool"
#: Column name -> type, in table order.
COLUMNS: dict[str, str] = {
    "run_id": _S, "case": _S, "site": _S, "terrain": _S, "start_x_m": _F, "start_y_m": _F,
    "start_yaw_rad": _F, "goal_x_m": _F, "goal_y_m": _F, "goal_tolerance_m": _F, "mass_kg": _F,
    "alpha": _F, "planner": _S, "propagator": _S, "time_limit_s": _F, "optimize_s": _F,
    "first_solution": _B,
    "slope_sigma_deg": _F, "heading_sigma_deg": _F, "mass_sigma_kg": _F, "speed_sigma": _F, "seed": _I, "run": _I,
    "status": _S, "solved": _B, "message": _S, "attempts": _I, "failure": _S, "planner_ran": _S,
    "implementation": _S, "started_utc": _S, "finished_utc": _S, "solve_time_s": _F,
    "wall_time_s": _F, "cpu_time_s": _F, "run_time_s": _F, "duration_s": _F, "duration_lower_bound_s": _F,
    "duration_ratio": _F, "planned_duration_s": _F, "retimed_duration_s": _F, "shortcut_attempts": _I,
    "shortcuts_accepted": _I, "optimize_time_s": _F, "time_to_first_s": _F, "first_duration_s": _F,
    "improvements": _I, "stop_reason": _S, "n_controls": _I,
    "goal_distance_m": _F, "verified": _B, "min_margin": _F, "off_domain_samples": _I,
    "max_rho_s": _F, "max_rho_beta": _F, "ramp_time_s": _F, "ramp_top_speed_mps": _F,
    "ramp_mean_speed_mps": _F, "ramp_mean_psi_rad": _F, "flat_rho_s": _F, "flat_rho_beta": _F,
    "top_speed_mps": _F, "fresh_rng": _B, "worker": _S, "host": _S, "pid": _I,
}
#: Statuses that mean "no result": the run is done again when the campaign resumes (FAILED), or
#: never gives one (ERROR).
NO_RESULT = ("failed", "error")


def parquet_available() -> bool:
    """Whether ``pyarrow`` is installed (then a Parquet copy is written beside the CSV)."""
    return importlib.util.find_spec("pyarrow") is not None


def journal_path(table: str | os.PathLike[str]) -> Path:
    """The journal of a table: ``.<name>.journal`` in the same folder."""
    p = Path(os.fspath(table))
    return p.with_name(f".{p.name}.journal")


def parquet_path(table: str | os.PathLike[str]) -> Path:
    """The Parquet copy of a CSV table: same stem, ``.parquet``."""
    return Path(os.fspath(table)).with_suffix(".parquet")


# -------------------------------------------------------------------------------- cells
def _cell(value: Any, kind: str) -> str:
    if value is None:
        return ""
    if kind == _F:
        return repr(float(value))           # round-trips exactly; nan and inf as text
    if kind == _B:
        return "True" if value else "False"
    return str(int(value)) if kind == _I else str(value)


def _parse(text: str, kind: str, where: str) -> Any:
    if text == "":
        return None
    try:
        if kind == _F:
            return float(text)
        if kind == _I:
            return int(text)
        if kind == _B:
            if text not in ("True", "False"):
                raise ValueError(text)
            return text == "True"
    except ValueError:
        raise ParameterError(f"{where}: {text!r} is not a {kind}") from None
    return text


def normal_row(row: dict) -> dict:
    """``row`` restricted to :data:`COLUMNS` (numpy scalars as Python values, empty text as None,
    as the CSV reads it back)."""
    out = {}
    for name in COLUMNS:
        v = row.get(name)
        out[name] = None if isinstance(v, str) and not v else v.item() if isinstance(v, np.generic) else v
    return out


# -------------------------------------------------------------------------------- read
def _read_csv(path: Path) -> list[dict]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            header = reader.fieldnames or []
            if "run_id" not in header:
                raise ParameterError(f"{path}: not a campaign table (no run_id column); give another "
                                     "output or start afresh")
            rows = []
            for i, rec in enumerate(reader, start=2):
                rows.append({name: _parse(rec.get(name) or "", kind, f"{path} line {i} column {name}")
                             for name, kind in COLUMNS.items()})
            return rows
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ParameterError(f"{path}: not a campaign table ({exc})") from None


def _typed(value: Any, kind: str) -> bool:
    """Is a JSON value of the column kind (None always is)?"""
    if value is None:
        return True
    if kind == _S:
        return isinstance(value, str)
    if kind == _B:
        return isinstance(value, bool)
    if isinstance(value, bool):
        return False
    if kind == _I:
        return isinstance(value, int) and -(2**63) <= value < 2**63
    return isinstance(value, (int, float))


def _check_record(rec: Any, where: str) -> dict:
    if not isinstance(rec, dict) or not isinstance(rec.get("run_id"), str) or not rec["run_id"]:
        raise ParameterError(f"{where}: not a journal record (no run_id)")
    for name, kind in COLUMNS.items():
        if not _typed(rec.get(name), kind):
            shown = repr(rec.get(name))
            raise ParameterError(f"{where}: column {name} must be a {kind}, got "
                                 f"{shown if len(shown) <= 60 else shown[:57] + '...'}")
    return normal_row(rec)


def _read_journal(path: Path) -> list[dict]:
    rows = []
    try:
        lines = path.read_bytes().split(b"\n")
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the campaign journal: {exc.strerror or exc}") from None
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            if i >= len(lines) - 2:            # the last line, torn by a crash mid-write
                log.warning("%s: ignoring a torn last line", path)
                continue
            raise ParameterError(f"{path} line {i + 1}: not a journal record") from None
        rows.append(_check_record(rec, f"{path} line {i + 1}"))
    return rows


def read_rows(table: str | os.PathLike[str]) -> list[dict]:
    """Rows already recorded for ``table``: its CSV (if any) updated by its journal (if any);
    the last row of each ``run_id`` wins."""
    p = Path(os.fspath(table))
    rows: dict[str, dict] = {}
    if p.exists():
        for r in _read_csv(p):
            rows[r["run_id"]] = r
    j = journal_path(p)
    if j.exists():
        for r in _read_journal(j):
            rows[r["run_id"]] = r
    return list(rows.values())


# -------------------------------------------------------------------------------- write
def write_table(path: str | os.PathLike[str], rows: Sequence[dict], parquet: bool | None = None) -> list[Path]:
    """Write ``rows`` as CSV at ``path`` (atomically) and, when ``parquet`` (default: when
    pyarrow is installed), as Parquet beside it; return the paths written."""
    p = Path(os.fspath(path))
    with atomic_write(p, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([_cell(r.get(name), kind) for name, kind in COLUMNS.items()])
    written = [p]
    if parquet is None:
        parquet = parquet_available()
    if parquet:
        import pyarrow as pa
        import pyarrow.parquet as pq

        types = {_S: pa.string(), _F: pa.float64(), _I: pa.int64(), _B: pa.bool_()}
        table = pa.table({name: pa.array([normal_row(r)[name] for r in rows], type=types[kind])
                          for name, kind in COLUMNS.items()})
        q = parquet_path(p)
        with atomic_path(q) as tmp:
            pq.write_table(table, tmp)
        written.append(q)
    return written


class TableWriter:
    """Journal every row as it comes, rewrite the table atomically now and then (module docstring).

    Parameters
    ----------
    path : path
        The CSV table.
    rows : sequence of dict
        Rows already there (a resumed campaign); kept, in order, before the new ones.
    flush_every : float, s
        Longest time between two rewrites of the table while rows arrive.
    parquet : bool, optional
        Also write Parquet (default: when pyarrow is installed).
    order : sequence of str, optional
        Run ids in the order the table lists them (others follow in arrival order).
    """

    def __init__(self, path: str | os.PathLike[str], rows: Iterable[dict] = (), *,
                 flush_every: float = 10.0, parquet: bool | None = None,
                 order: Sequence[str] = ()) -> None:
        self._rank = {run_id: i for i, run_id in enumerate(order)}
        self.path = Path(os.fspath(path))
        self.journal = journal_path(self.path)
        self.rows: dict[str, dict] = {r["run_id"]: normal_row(r) for r in rows}
        self.flush_every = float(flush_every)
        self.parquet = parquet_available() if parquet is None else bool(parquet)
        self._last = time.monotonic()
        # a fresh journal with the kept rows (the journal alone must be enough to resume from),
        # renamed over the old one: no record is ever appended to a torn line
        with atomic_write(self.journal, what="the campaign journal") as fh:
            for r in self.rows.values():
                fh.write(json.dumps(r, default=str) + "\n")
        try:
            self._fd = os.open(self.journal, os.O_WRONLY | os.O_APPEND)
        except OSError as exc:
            raise OutputError(f"{self.journal}: cannot write the campaign journal: {exc.strerror or exc}") from None

    def _journal(self, row: dict) -> None:
        try:
            os.write(self._fd, (json.dumps(row, default=str) + "\n").encode("utf-8"))
            os.fsync(self._fd)
        except OSError as exc:
            raise OutputError(f"{self.journal}: cannot write the campaign journal: {exc.strerror or exc}") from None

    def add(self, row: dict) -> None:
        """Record one finished row (journal first), and rewrite the table if it is time."""
        row = normal_row(row)
        self._journal(row)
        self.rows[row["run_id"]] = row
        if time.monotonic() - self._last >= self.flush_every:
            self.flush()

    def flush(self) -> list[Path]:
        """Rewrite the table (and its Parquet copy) from every row so far."""
        self._last = time.monotonic()
        n = len(self._rank)
        rows = sorted(self.rows.values(), key=lambda r: self._rank.get(r["run_id"], n))
        return write_table(self.path, rows, parquet=self.parquet)

    def close(self, complete: bool = True) -> list[Path]:
        """Write the table a last time; remove the journal when that worked and ``complete``."""
        try:
            written = self.flush()
        finally:
            os.close(self._fd)
        if complete:
            self.journal.unlink(missing_ok=True)
        return written


# -------------------------------------------------------------------------------- summary
#: Medians of these columns are taken over the solved runs of a case.
MEDIAN_COLUMNS = ("duration_s", "duration_ratio", "ramp_top_speed_mps", "ramp_mean_speed_mps", "ramp_mean_psi_rad",
                  "max_rho_s", "max_rho_beta", "flat_rho_s", "flat_rho_beta")


def _median(values: Sequence[Any]) -> float:
    v = [float(x) for x in values if x is not None]
    return float(np.median(v)) if v else math.nan


def case_medians(rows: Sequence[dict]) -> dict[str, float]:
    """Medians of one case's rows: ``solve_time_s`` over every run that ran (an unsolved run
    counts with the time it took; failed and refused runs have none), :data:`MEDIAN_COLUMNS`
    over the solved runs (NaN when there are none)."""
    ran = [r for r in rows if r.get("status") not in NO_RESULT]
    solved = [r for r in rows if r.get("solved")]
    out = {"solve_time_s": _median([r.get("solve_time_s") for r in ran])}
    out.update({c: _median([r.get(c) for r in solved]) for c in MEDIAN_COLUMNS})
    return out


@dataclass(frozen=True)
class CaseStats:
    """One case of a campaign, summarised (computed here, drawn by :func:`ompl_slip.plotting.plot_campaign`).

    Attributes
    ----------
    case : str
    n_runs, n_solved, n_failed, n_error : int
    medians : dict
        :func:`case_medians`.
    solve_times : (k,) array, s
        Of every run that ran.
    durations : (j,) array, s
        Of the solved runs.
    planners_ran : tuple of str
    """

    case: str
    n_runs: int
    n_solved: int
    n_failed: int
    n_error: int
    medians: dict
    solve_times: np.ndarray
    durations: np.ndarray
    planners_ran: tuple[str, ...] = ()


def case_stats(rows: Sequence[dict], cases: Sequence[str] | None = None) -> list[CaseStats]:
    """Per-case statistics, in ``cases`` order (default: order of first appearance)."""
    order = list(cases) if cases is not None else list(dict.fromkeys(r["case"] for r in rows))
    out = []
    for c in order:
        rs = [r for r in rows if r["case"] == c]
        ran = [r for r in rs if r.get("status") not in NO_RESULT]
        out.append(CaseStats(
            case=c, n_runs=len(rs), n_solved=sum(bool(r.get("solved")) for r in rs),
            n_failed=sum(r.get("status") == "failed" for r in rs),
            n_error=sum(r.get("status") == "error" for r in rs), medians=case_medians(rs),
            solve_times=np.array([r["solve_time_s"] for r in ran if r.get("solve_time_s") is not None], dtype=float),
            durations=np.array([r["duration_s"] for r in rs if r.get("solved") and r.get("duration_s") is not None], dtype=float),
            planners_ran=tuple(dict.fromkeys(f"{r['planner_ran']} ({r['implementation']})"
                                             for r in ran if r.get("planner_ran")))))
    return out


def _fmt(value: float, spec: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


SUMMARY_HEADER = ("case", "planner", "solved", "failed", "solve [s]", "duration [s]",
                  "duration / bound", "max rho_s", "max rho_beta", "v_max ramp [m/s]")


def summary_rows(stats: Sequence[CaseStats]) -> list[list[str]]:
    """The summary table's rows (strings, :data:`SUMMARY_HEADER`), one per case (medians)."""
    rows = []
    for s in stats:
        m = s.medians
        rows.append([s.case, ", ".join(s.planners_ran) or "-", f"{s.n_solved}/{s.n_runs}",
                     str(s.n_failed + s.n_error), _fmt(m["solve_time_s"], ".2f"), _fmt(m["duration_s"], ".0f"),
                     _fmt(m["duration_ratio"], ".2f"), _fmt(m["max_rho_s"], ".3f"), _fmt(m["max_rho_beta"], ".3f"),
                     _fmt(m["ramp_top_speed_mps"], ".3f")])
    return rows


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Rows as a Markdown table (readable as text, pasteable into docs)."""
    cols = [list(header), *map(list, rows)]
    widths = [max(len(r[i]) for r in cols) for i in range(len(header))]
    line = lambda r: "| " + " | ".join(v.ljust(w) for v, w in zip(r, widths)) + " |"  # noqa: E731
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(header), sep, *map(line, cols[1:])])
