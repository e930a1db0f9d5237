"""Running a plan: a :class:`~ompl_slip.problem.Problem` as an OMPL SimpleSetup, solved by a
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



def _names():
    import importlib

    return importlib.import_module("ompl_slip.ompl.planning.solve")


def __getattr__(name: str):
    # the names of the former module ompl_slip.ompl.planning (``from ompl_slip.ompl.planning import
    # plan``), imported on first use so that importing a sibling module does not import
    # OMPL; a submodule's name is left to the import system
    import importlib.util

    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is None:
        mod = _names()
        if name in mod.__all__:
            return getattr(mod, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_names().__all__))
