"""Run the code blocks of README.md and docs/*.md, and regenerate their sample outputs.

    python docs/make_samples.py            # run every block, rewrite the samples in place
    python docs/make_samples.py --check    # compare instead (exit 1 on a difference)
    python docs/make_samples.py --suite    # only the blocks the test suite runs

A fenced block is run by the suite (``tests/test_docs.py``) unless the line before its fence
is a marker comment:

- ``<!-- not run: REASON -->``: never run (an install, a fragment, a file of your own);
- ``<!-- slow: REASON -->``: run here only, not in the suite (tens of seconds and more).

What a block is:

- ``python``: executed as a script, in a scratch folder where ``terrains/`` and ``examples/``
  are the repository's;
- ``json``: parsed;
- ``console``: commands. Where lines start with ``$ ``, those are the commands (a trailing
  ``\\`` continues one) and the lines after each, up to the next, are its sample output, which
  this script rewrites with what the command prints today (stdout; ``--check`` compares it). A
  block without ``$ `` is a list of commands, one a line (``# comments`` dropped), run without
  a sample. ``ompl-slip ...`` runs in-process (``ompl_slip.cli.main``), ``python FILE ...``
  with :mod:`runpy`; every command must exit 0. The blocks of one file share one scratch folder
  in order, so a later command reads what an earlier one wrote.

Samples of deterministic commands (:data:`EXACT_COMMANDS`) must match word for word; the others
(planning, whose numbers depend on time budgets and the machine) match once every number is
replaced by ``#`` (:func:`normalise`): their words, lines and layout are checked, and
regenerating them is this one command.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import re
import runpy
import shlex
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The files whose blocks are run, in this order.
FILES = ("README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md")))
#: Commands whose output is the same on every run: their samples match exactly.
EXACT_COMMANDS = ("model", "riskmap", "fit")
FENCE = re.compile(r"^```(\w*)\n(.*?)^```\n", re.S | re.M)
MARKER = re.compile(r"<!--\s*(not run|slow):\s*(.+?)\s*-->\s*$")
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


@dataclass
class Command:
    """One ``$ `` command of a console block and its sample output lines."""

    argv: list[str]
    text: str                      # as the doc writes it (continuations included)
    sample: list[str] = field(default_factory=list)


@dataclass
class Block:
    """A fenced code block of a doc."""

    file: str
    line: int                      # of the opening fence, 1-based
    lang: str
    body: str
    start: int                     # character offsets of the body in the file
    end: int
    marker: str | None = None      # "not run" or "slow"
    reason: str = ""

    @property
    def where(self) -> str:
        return f"{self.file}:{self.line}"

    def commands(self) -> list[Command]:
        """The console block's commands (with their sample outputs)."""
        lines = self.body.splitlines()
        if not any(line.startswith("$ ") for line in lines):
            out = []
            for line in lines:
                text = line.split(" #", 1)[0].strip()
                if text and not text.startswith("#"):
                    out.append(Command(shlex.split(text), text))
            return out
        out, i = [], 0
        while i < len(lines):
            if not lines[i].startswith("$ "):
                raise ValueError(f"{self.where}: a line before the first '$ ' command: {lines[i]!r}")
            text = [lines[i]]
            while text[-1].endswith("\\") and i + 1 < len(lines):
                i += 1
                text.append(lines[i])
            i += 1
            sample = []
            while i < len(lines) and not lines[i].startswith("$ "):
                sample.append(lines[i])
                i += 1
            joined = " ".join(t.rstrip("\\").strip() for t in text)[2:]
            out.append(Command(shlex.split(joined.split(" #", 1)[0]), "\n".join(text), sample))
        return out


def blocks(file: str) -> list[Block]:
    """The fenced blocks of ``file`` (relative to the repository), with their markers."""
    text = (ROOT / file).read_text()
    out = []
    for m in FENCE.finditer(text):
        before = text[:m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        mark = MARKER.search(before)
        out.append(Block(file, text[:m.start()].count("\n") + 1, m.group(1), m.group(2), m.start(2), m.end(2),
                         mark.group(1) if mark else None, mark.group(2) if mark else ""))
    return out


def normalise(lines: list[str]) -> list[str]:
    """Every number as ``#``, runs of spaces as one: what a sample of a timed run must keep."""
    return [re.sub(r"\s+", " ", NUMBER.sub("#", line)).strip() for line in lines]


def scratch() -> tempfile.TemporaryDirectory:
    """A scratch folder with the repository's ``terrains/`` and ``examples/``."""
    folder = tempfile.TemporaryDirectory(prefix="ompl-slip-docs-")
    for name in ("terrains", "examples"):
        os.symlink(ROOT / name, Path(folder.name) / name)
    return folder


@contextlib.contextmanager
def _in(folder: str):
    here = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(here)


def run_command(cmd: Command, where: str) -> list[str]:
    """Run one command in the current folder; its stdout lines (it must exit 0)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        if cmd.argv[0] == "ompl-slip":
            from ompl_slip.cli import main

            code = main(cmd.argv[1:])
        elif cmd.argv[0] in ("python", "python3") and cmd.argv[1].endswith(".py"):
            saved = sys.argv
            sys.argv = cmd.argv[1:]
            try:
                runpy.run_path(cmd.argv[1], run_name="__main__")
                code = 0
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            finally:
                sys.argv = saved
        else:                                         # a tool of the system (sqlite3)
            import shutil
            import subprocess

            if shutil.which(cmd.argv[0]) is None:
                raise ValueError(f"{where}: {cmd.argv[0]} is not installed (mark the block <!-- not run: reason -->)")
            proc = subprocess.run(cmd.argv, capture_output=True, text=True, check=False)
            print(proc.stdout, end="")
            print(proc.stderr, end="", file=sys.stderr)
            code = proc.returncode
    if code != 0:
        raise AssertionError(f"{where}: {cmd.text!r} exited {code}:\n{err.getvalue()[-2000:]}")
    # the package's own files by their place in the repository, the same in every checkout
    return [line.rstrip().replace(f"{ROOT}{os.sep}", "") for line in out.getvalue().splitlines()]


def run_block(block: Block) -> list[tuple[Command, list[str]]]:
    """Run ``block`` in the current folder; (command, fresh output) of a console block's commands."""
    if block.lang == "python":
        code = compile(block.body, block.where, "exec")
        with contextlib.redirect_stdout(io.StringIO()):
            exec(code, {"__name__": "__docs__"})
        return []
    if block.lang == "json":
        json.loads(block.body)
        return []
    if block.lang == "console":
        return [(cmd, run_command(cmd, block.where)) for cmd in block.commands()]
    raise ValueError(f"{block.where}: a block of language {block.lang!r} cannot run: give it one "
                     "(python, console, json) or mark it <!-- not run: reason -->")


def differences(block: Block, ran: list[tuple[Command, list[str]]]) -> list[str]:
    """How the block's samples differ from the fresh outputs (empty when they agree)."""
    out = []
    for cmd, fresh in ran:
        if not any(line.startswith("$ ") for line in block.body.splitlines()):
            continue                                    # a list of commands: no samples
        exact = cmd.argv[0] == "ompl-slip" and len(cmd.argv) > 1 and cmd.argv[1] in EXACT_COMMANDS
        want, got = (cmd.sample, fresh) if exact else (normalise(cmd.sample), normalise(fresh))
        if want != got:
            out.append(f"{block.where}: the sample of {cmd.text!r} is not what it prints today "
                       f"({'word for word' if exact else 'numbers aside'}):\n  doc:   "
                       + "\n         ".join(cmd.sample) + "\n  today: " + "\n         ".join(fresh))
    return out


def rewrite(file: str, results: list[tuple[Block, list[tuple[Command, list[str]]]]]) -> bool:
    """Put the fresh outputs of ``file``'s console blocks in its samples; True if it changed."""
    text = (ROOT / file).read_text()
    new = text
    for block, ran in sorted(results, key=lambda r: -r[0].start):
        if block.lang != "console" or not any(line.startswith("$ ") for line in block.body.splitlines()):
            continue
        body = "".join(f"{cmd.text}\n" + "".join(f"{line}\n" for line in fresh) for cmd, fresh in ran)
        new = new[:block.start] + body + new[block.end:]
    if new != text:
        from ompl_slip.outputs import atomic_write

        with atomic_write(ROOT / file, encoding="utf-8") as f:
            f.write(new)
    return new != text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="compare the samples, write nothing")
    ap.add_argument("--suite", action="store_true", help="only the blocks the test suite runs (no 'slow')")
    ap.add_argument("files", nargs="*", help="docs to run (default: README.md and docs/*.md)")
    args = ap.parse_args(argv)
    bad = []
    for file in args.files or FILES:
        chosen = [b for b in blocks(file) if b.marker is None or (b.marker == "slow" and not args.suite)]
        if not chosen:
            continue
        results = []
        with scratch() as folder, _in(folder):
            for b in chosen:
                t = time.perf_counter()
                ran = run_block(b)
                print(f"{b.where}: ran ({time.perf_counter() - t:.1f} s)", file=sys.stderr)
                results.append((b, ran))
                bad += differences(b, ran)
        if not args.check and rewrite(file, results):
            print(f"{file}: samples rewritten", file=sys.stderr)
    if args.check and bad:
        print("\n".join(bad), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
