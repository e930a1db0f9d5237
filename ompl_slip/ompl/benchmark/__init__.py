"""OMPL's benchmark with the slip quantities (OMPL's ``tools/benchmark/``).

Modules
-------
run
    ``ompl.tools.Benchmark`` runs over registry planners with the slip quantities as run
    properties; the summary per planner.
database
    The slip quantities' columns; OMPL's log written through a checked temporary; Planner
    Arena's SQLite database by OMPL's own reader.
log
    OMPL's benchmark log checked line by line before it replaces an existing one.

``from ompl_slip.ompl.benchmark import run_benchmark`` (and the rest of ``run``'s names) still
works.
"""

from ompl_slip._compat import module_getattr

__getattr__, __dir__ = module_getattr(__name__)
