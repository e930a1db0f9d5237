"""The ``ompl-slip`` command line: a thin argparse layer over the library.

One module per subcommand (``model``, ``fit``, ``riskmap``, ``plan``, ``benchmark``,
``campaign``), each
exporting ``COMMAND`` (a :class:`~ompl_slip.cli.common.Command`: help, ``configure(parser)``,
``run(args) -> int``); :mod:`ompl_slip.cli.common` holds the options and loaders several
commands share. :data:`COMMANDS` (name -> Command) is the single source of the parser's
choices; add a command by adding its module and one entry. Each ``run`` imports what it needs
lazily, so ``ompl-slip model`` never imports OMPL.

Exit codes: 0 success, 1 the work ran but did not succeed (e.g. a fit that did not converge)
or an output could not be written (a full disk: the existing file is untouched), 2 bad input
(a one-line ``ompl-slip: error: ...`` on stderr, no traceback), 130 interrupted (Ctrl-C: one
line, no traceback; outputs are written atomically, so existing files are intact), 141 stdout
closed by the reader (``| head``: no traceback). With ``--json`` an error of exit 1 or 2 (also a
usage error argparse finds) is also one JSON object on stdout, ``{"status": "error", "error":
MESSAGE, "exit_code": CODE}``, so that a script reading stdout always gets one document.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from typing import Sequence

from ompl_slip.cli import benchmark, campaign, common, drive, fit, fleet, model, plan, riskmap, robustness
from ompl_slip.cli.common import PROG, Command
from ompl_slip.errors import OmplSlipError, OutputError

__all__ = ["COMMANDS", "Command", "build_parser", "main"]

#: name -> Command: the subcommands and the parser's choices. Add an entry to add one.
COMMANDS: dict[str, Command] = {
    "model": model.COMMAND,
    "fit": fit.COMMAND,
    "riskmap": riskmap.COMMAND,
    "plan": plan.COMMAND,
    "benchmark": benchmark.COMMAND,
    "campaign": campaign.COMMAND,
    "robustness": robustness.COMMAND,
    "drive": drive.COMMAND,
    "fleet": fleet.COMMAND,
}


class _UsageError(SystemExit):
    """argparse's usage error (exit 2), carrying its message for ``--json``."""

    def __init__(self, message: str) -> None:
        super().__init__(2)
        self.message = message


class _Parser(argparse.ArgumentParser):
    """argparse's parser whose usage errors keep their message (printed as argparse does)."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise _UsageError(message)


def _json_error(wanted: bool, message: str, code: int) -> int:
    """With ``--json``, the error as the one JSON document on stdout (unless one was printed)."""
    if wanted and not common.JSON_PRINTED:
        common.print_json({"status": "error", "error": message, "exit_code": code})
    return code


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser with one subparser per entry of :data:`COMMANDS`."""
    parser = _Parser(   # no prefixes: --tim 2 is an error, not --time 2
        prog=PROG, description="Slip-aware, risk-constrained motion planning for wheeled rovers "
                               "(Nishishita & Ishigami 2025) on OMPL.", allow_abbrev=False)
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, cmd in COMMANDS.items():
        p = sub.add_parser(name, help=cmd.help, description=cmd.description or cmd.help, allow_abbrev=False)
        cmd.configure(p)
    return parser


def main(argv: "Sequence[str] | None" = None) -> int:
    """Run ``ompl-slip`` with ``argv`` (default: sys.argv[1:]); return the exit code."""
    parser = build_parser()
    common.JSON_PRINTED = False
    tokens = list(sys.argv[1:] if argv is None else argv)
    wants_json = "--json" in (tokens[:tokens.index("--")] if "--" in tokens else tokens)
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        return _json_error(wants_json, exc.message, 2)
    except SystemExit as exc:          # --help (0): return, don't exit
        return exc.code if isinstance(exc.code, int) else 2
    wants_json = bool(getattr(args, "json", False))
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format=f"{PROG}: %(levelname)s: %(message)s")
    try:
        return COMMANDS[args.command].run(args)
    except KeyboardInterrupt:
        # A second Ctrl-C during the clean-up ends the process at once (default action) rather
        # than raising inside OMPL's teardown, where an exception cannot unwind C++ frames.
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        if not _stdout_closed():
            raise                       # another pipe (a worker's): not the reader going away
        # stdout went away (``ompl-slip ... | head``): stop quietly, as a shell tool does; stdout
        # goes to /dev/null so that the interpreter's final flush does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OutputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return _json_error(wants_json, str(exc), 1)
    except OmplSlipError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return _json_error(wants_json, str(exc), 2)


def _stdout_closed() -> bool:
    """Whether stdout is a pipe whose reader has gone (poll reports an error on it)."""
    import select

    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):      # no poll, or stdout is no file
        return False
