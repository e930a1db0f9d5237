"""``python -m ompl_slip.cli``: the same as the ``ompl-slip`` command."""

import sys

from ompl_slip.__main__ import entry

sys.exit(entry())
