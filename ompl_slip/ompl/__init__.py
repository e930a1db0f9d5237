"""The OMPL side of ompl-slip: everything that imports ``ompl`` lives in this package.

Modules
-------
glue
    :class:`~ompl_slip.ompl.glue.SlipRiskValidityChecker`: the state validity checker and the
    rover's state propagator over the precomputed risk table.
planning
    :func:`~ompl_slip.ompl.planning.plan` and :func:`~ompl_slip.ompl.planning.build_setup`: a
    :class:`~ompl_slip.problem.Problem` as an OMPL SimpleSetup, solved by a registry planner.
registry, native
    The one planner registry (name -> native class or this package's fallback) and the run-time
    detection of what the installed wheel can build and run.
python_planner, nearest, sampling
    The base of this package's Python control planners (``solve()`` and its bookkeeping), their
    nearest-neighbour index in OMPL's SE2 metric, and their seeded draws.
sst, pdst, syclop
    SST (Li, Littlefield & Bekris 2016), PDST (Ladd & Kavraki 2004), SyclopRRT / SyclopEST
    (Plaku, Kavraki & Vardi 2010) as ``ob.Planner`` subclasses.
objectives
    SST's optimisation objectives (time, time + risk).
optimal
    Steered RRT*: OMPL's geometric optimal planners over SE2 with each motion steered and driven
    through the checker (the registry's asymptotically optimal planner, time objective).
optimizing, stepper
    ``plan(..., optimize=SECONDS)``: the path optimiser wired to the checker's step check.
embedding
    ``checker.wrap`` for a user's propagator and control convention; verification of a user's
    ``oc.PathControl``.
benchmark, benchmark_log
    ``ompl.tools.Benchmark`` runs with the slip quantities as run properties; Planner Arena's
    database; OMPL's log checked before it replaces an existing one.
seeding, isolation, interrupts
    OMPL's process-wide generator (seeded once per process); runs in fresh processes; Ctrl-C during
    a solve.

Nothing is imported here eagerly, so that importing :mod:`ompl_slip` does not import OMPL.
"""
