"""The OMPL side of ompl-slip: everything that imports ``ompl`` lives in this package.

Rooms
-----
checker/
    The state validity checker and propagator over the precomputed risk table (``validity``),
    the wrapper for a user's propagator (``embedding``), the step check as a callable
    (``stepper``).
planners/
    The Python control planners (SST, PDST, Syclop, steered RRT*) and their helpers.
planning/
    Running a plan: ``solve`` (``plan()``), ``setup``, the one planner ``registry`` and what the
    wheel provides (``native``), ``optimizing``, ``seeding``, ``isolation``, ``interrupts``.
benchmark/
    ``ompl.tools.Benchmark`` runs and Planner Arena's database (``run``), OMPL's log (``log``).

Nothing is imported here eagerly, so that importing :mod:`ompl_slip` does not import OMPL.
"""
