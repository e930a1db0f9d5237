"""Running a plan: a :class:`~ompl_slip.planning.problem.Problem` as an OMPL SimpleSetup, solved by a
registry planner, optimised, in this process or a fresh one.

Modules
-------
solve
    :func:`~ompl_slip.ompl.planning.solve.plan` (``ompl_slip.plan``): set up, solve, verify,
    optimise; seeded runs in a fresh process when this one's generator was used.
setup
    :func:`~ompl_slip.ompl.planning.setup.build_setup`: the SE2 space, checker, propagator,
    goal and planner context of a problem.
registry, native
    The one planner registry (name -> native class or this package's fallback) and the run-time
    detection of what the installed wheel can build and run.
optimizing
    ``plan(..., optimize=SECONDS)``: the path optimiser wired to the checker's step check.
seeding, isolation, interrupts
    OMPL's process-wide generator (seeded once per process); calls in fresh processes (the
    terrain through memory); Ctrl-C during a solve.

``from ompl_slip.ompl.planning import plan`` (and the rest of ``solve``'s names) still works.
"""

from ompl_slip._compat import module_getattr

__getattr__, __dir__ = module_getattr(__name__)
