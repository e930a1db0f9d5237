"""OMPL's benchmark with the slip quantities (OMPL's ``tools/benchmark/``).

Modules
-------
run
    ``ompl.tools.Benchmark`` runs over registry planners with the slip quantities as run
    properties; Planner Arena's database; the summary per planner.
log
    OMPL's benchmark log checked line by line before it replaces an existing one.

``from ompl_slip.ompl.benchmark import run_benchmark`` (and the rest of ``run``'s names) still
works.
"""



def _names():
    import importlib

    return importlib.import_module("ompl_slip.ompl.benchmark.run")


def __getattr__(name: str):
    # the names of the former module ompl_slip.ompl.benchmark (``from ompl_slip.ompl.benchmark import
    # run_benchmark``), imported on first use so that importing a sibling module does not import
    # OMPL; a submodule's name is left to the import system
    import importlib.util

    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is None:
        mod = _names()
        if name in mod.__all__:
            return getattr(mod, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_names().__all__))
