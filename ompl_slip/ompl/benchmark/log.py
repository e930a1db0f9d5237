"""Check that an OMPL benchmark log is complete before anyone trusts it or converts it.

OMPL's ``Benchmark::saveResultsToFile`` returns true even when the disk filled up and the log
was cut (at 4096 bytes, its stream buffer), and OMPL's reader (``ompl.tools.readBenchmarkLog``)
loops forever on a log cut inside a ``<<<| ... |>>>`` block: it waits for the closing ``|>>>``
with ``readline()``, which returns ``""`` at the end of the file for ever. So this package never
reports a log as written, nor hands it to the reader, before :func:`check_log` has read it through
once with the grammar of ``Benchmark::saveResultsToStream`` (the one the reader expects):

.. code-block:: text

    OMPL version V                   Experiment NAME
    [N experiment properties]        N lines "name TYPE = value"
    Running on HOST                  Starting at DATE
    <<<| setup |>>>                  [<<<| cpu info |>>>]
    SEED is the random seed          T seconds per run        M MB per run
    [R runs per planner]             D seconds spent to collect the data
    [K enum type(s)]                 K lines
    P planners
      per planner: NAME; C common properties + C lines; N properties for each run + N lines;
      R runs + R lines of N values each ending "; "; [progress section]; "."

and nothing after the last planner's ``.``. Each step reads one line and fails at the end of
the file, so the check itself always ends (in time linear in the file's size).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from pathlib import Path

from ompl_slip.errors import OmplSlipError

__all__ = ["BenchmarkLogError", "check_log"]


class BenchmarkLogError(OmplSlipError, ValueError):
    """An OMPL benchmark log is incomplete or not in OMPL's format (names the file and line)."""


class _Lines:
    """The log's lines with a cursor; every read past the end is an error naming what was due."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = text.split("\n")
        if self.lines and self.lines[-1] == "":
            self.lines.pop()                       # the final newline
        self.i = 0

    def fail(self, what: str) -> BenchmarkLogError:
        where = (f"line {self.i + 1}" if self.i < len(self.lines)
                 else f"the end of the file (line {len(self.lines)})")
        return BenchmarkLogError(f"benchmark log {self.path}: incomplete or not OMPL's format: "
                                 f"expected {what} at {where}")

    def peek(self) -> str | None:
        return self.lines[self.i] if self.i < len(self.lines) else None

    def next(self, what: str) -> str:
        line = self.peek()
        if line is None:
            raise self.fail(what)
        self.i += 1
        return line

    def match(self, pattern: str, what: str) -> re.Match[str]:
        line = self.peek()
        m = re.fullmatch(pattern, line) if line is not None else None
        if m is None:
            raise self.fail(what)
        self.i += 1
        return m

    def optional(self, pattern: str) -> re.Match[str] | None:
        line = self.peek()
        m = re.fullmatch(pattern, line) if line is not None else None
        if m is not None:
            self.i += 1
        return m

    def block(self, what: str) -> None:
        self.match(r"<<<\|", f"'<<<|' opening the {what}")
        while not self.next(f"'|>>>' closing the {what}").startswith("|>>>"):
            pass

    def count(self, pattern: str, what: str) -> int:
        return int(self.match(pattern, what).group(1))


def _planners(lines: _Lines) -> Iterator[tuple[str, int]]:
    """(name, run count) of each planner section, each checked through its closing '.'."""
    n_planners = lines.count(r"(\d+) planners", "'P planners'")
    for _ in range(n_planners):
        name = lines.next("a planner name")
        if not name or name == ".":
            raise lines.fail("a planner name")
        for _ in range(lines.count(r"(\d+) common properties", f"{name}'s 'C common properties'")):
            lines.next(f"{name}'s common property")
        n_props = lines.count(r"(\d+) properties for each run", f"{name}'s 'N properties for each run'")
        for _ in range(n_props):
            lines.match(r"\S.* [A-Z]+", f"{name}'s run property 'name TYPE'")
        n_runs = lines.count(r"(\d+) runs", f"{name}'s 'R runs'")
        for j in range(n_runs):
            record = lines.next(f"{name}'s run {j + 1} of {n_runs}")
            if not record.endswith("; ") and not (n_props == 0 and record == ""):
                lines.i -= 1
                raise lines.fail(f"{name}'s run {j + 1}: {n_props} values each ending in '; '")
            if record.count("; ") != n_props:
                lines.i -= 1
                raise lines.fail(f"{name}'s run {j + 1}: {n_props} values")
        progress = lines.optional(r"(\d+) progress properties for each run")
        if progress is not None:
            for _ in range(int(progress.group(1))):
                lines.next(f"{name}'s progress property")
            for _ in range(lines.count(r"(\d+) runs", f"{name}'s progress 'R runs'")):
                lines.next(f"{name}'s progress record")
        lines.match(r"\.", f"'.' closing {name}'s section")
        yield name, n_runs


def check_log(path: str | os.PathLike[str], *, planners: int | None = None,
              runs: int | None = None) -> dict[str, int]:
    """Read an OMPL benchmark log through once; raise unless it is complete.

    Parameters
    ----------
    path : path
        The log (as written by ``Benchmark.saveResultsToFile``).
    planners : int, optional
        The number of planner sections the log must hold (the benchmark's planners).
    runs : int, optional
        The number of runs each planner section must hold.

    Returns
    -------
    dict
        ``{planner name in the log: runs recorded}``.

    Raises
    ------
    BenchmarkLogError
        The file is empty, cut (a missing line, a run record with too few values, no closing
        ``.``), has the wrong number of planners or runs, or has text after the last section;
        the message names the file and the line.
    """
    p = Path(os.fspath(path))
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise BenchmarkLogError(f"benchmark log {p}: cannot read: {exc.strerror or exc}") from None
    if not text:
        raise BenchmarkLogError(f"benchmark log {p}: empty")
    if not text.endswith("\n"):
        raise BenchmarkLogError(f"benchmark log {p}: incomplete: the last line is cut "
                                f"({len(text.encode('utf-8', 'replace'))} bytes, no final newline)")
    lines = _Lines(p, text)
    lines.match(r"\S+ version .*", "'OMPL version V'")
    lines.match(r"Experiment .+", "'Experiment NAME'")
    n_exp = lines.optional(r"(\d+) experiment properties")
    for _ in range(int(n_exp.group(1)) if n_exp else 0):
        lines.match(r".+ = .*", "an experiment property 'name TYPE = value'")
    lines.match(r"Running on .*", "'Running on HOST'")
    lines.match(r"Starting at .*", "'Starting at DATE'")
    lines.block("setup description")
    if lines.peek() == "<<<|":
        lines.block("CPU description")
    lines.match(r"\S+ is the random seed", "'SEED is the random seed'")
    lines.match(r"\S+ seconds per run", "'T seconds per run'")
    lines.match(r"\S+ MB per run", "'M MB per run'")
    lines.optional(r"\d+ runs per planner")
    lines.match(r"\S+ seconds spent to collect the data", "'D seconds spent to collect the data'")
    n_enum = lines.optional(r"(\d+) enum types?")
    for _ in range(int(n_enum.group(1)) if n_enum else 0):
        lines.next("an enum line")
    found = dict(_planners(lines))
    if lines.peek() is not None:
        raise lines.fail("the end of the log after the last planner's '.'")
    if planners is not None and len(found) != planners:
        raise BenchmarkLogError(f"benchmark log {p}: {len(found)} planner sections, expected {planners}")
    if runs is not None:
        short = {k: v for k, v in found.items() if v != runs}
        if short:
            raise BenchmarkLogError(f"benchmark log {p}: expected {runs} runs per planner, found "
                                    + ", ".join(f"{v} for {k}" for k, v in short.items()))
    return found
