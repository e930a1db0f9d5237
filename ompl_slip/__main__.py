"""The ``ompl-slip`` command's entry point (and ``python -m ompl_slip``).

It imports and runs the command line inside a guard: a Ctrl-C while its modules load (numpy,
SciPy, the commands; a second or more on a loaded machine) or while the parser is built is then
the same one line and exit 130 as a Ctrl-C during the work (which ``main`` handles), not a
traceback through the imports.
"""

import signal
import sys


def entry() -> int:
    """Import :mod:`ompl_slip.cli` and run its ``main``; 130 when interrupted before its work."""
    try:
        from ompl_slip.cli import main

        return main()
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        print("ompl-slip: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(entry())
