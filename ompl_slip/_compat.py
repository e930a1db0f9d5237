"""Where moved modules and names live now: the one table of former import paths.

Every module path and name that the README, the docs or an example has shown keeps working.
A moved one resolves to the module or object at its new path (the same object, so a patch of
either is a patch of both) and warns once with a :class:`DeprecationWarning` that names the new
path, as scikit-learn does over a deprecation cycle. ``tests/test_compat.py`` imports every
former statement of the docs.

Three kinds of entries:

``MOVED_MODULES``
    a former module path -> its module now (a former package moves with everything under it:
    ``ompl_slip.step_check._fast`` is ``ompl_slip.safety.step_check._fast``). Served by a finder
    on ``sys.meta_path`` that :mod:`ompl_slip` installs on import.
``MOVED_NAMES``
    ``(module, name)`` -> ``(module now, name now)`` for a name that left a module that is still
    there (or that moved itself); resolved by that module's ``__getattr__`` (PEP 562), made here
    by :func:`module_getattr`.
``FORWARDS``
    a room's package -> the submodule whose public names (``__all__``) it hands on, without a
    warning: ``from ompl_slip.terrain import Terrain`` is how the room reads, not a former path.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from typing import Any, Callable

#: former module path -> module path now
MOVED_MODULES: dict[str, str] = {
    # the flat layout of ompl_slip/ (issue 31): each module went to the room of its concern
    "ompl_slip.slip_model": "ompl_slip.models.slip_model",
    "ompl_slip.risk": "ompl_slip.models.risk",
    "ompl_slip.fitting": "ompl_slip.models.fitting",
    "ompl_slip.dataset": "ompl_slip.models.dataset",
    "ompl_slip.raster": "ompl_slip.terrain.raster",
    "ompl_slip.rasterize": "ompl_slip.terrain.rasterize",
    "ompl_slip.terrain_io": "ompl_slip.terrain.loading",
    "ompl_slip.georef": "ompl_slip.terrain.georef",
    "ompl_slip.synthetic": "ompl_slip.terrain.synthetic",
    "ompl_slip.scenarios": "ompl_slip.terrain.scenarios",
    "ompl_slip.rover": "ompl_slip.motion.rover",
    "ompl_slip.trajectory": "ompl_slip.motion.trajectory",
    "ompl_slip.controls": "ompl_slip.motion.controls",
    "ompl_slip.path_verification": "ompl_slip.motion.path_verification",
    "ompl_slip.steering": "ompl_slip.planning.steering",
    "ompl_slip.problem": "ompl_slip.planning.problem",
    "ompl_slip.plan_result": "ompl_slip.planning.plan_result",
    "ompl_slip.optimize": "ompl_slip.planning.optimize",
    "ompl_slip.risk_table": "ompl_slip.safety.risk_table",
    "ompl_slip.riskmap": "ompl_slip.safety.riskmap",
    "ompl_slip.lower_bound": "ompl_slip.safety.lower_bound",
    "ompl_slip.uncertainty": "ompl_slip.safety.uncertainty",
    "ompl_slip.robustness": "ompl_slip.safety.robustness",
    "ompl_slip.step_check": "ompl_slip.safety.step_check",
    "ompl_slip.truth_world": "ompl_slip.adaptation.truth_world",
    "ompl_slip.online_estimator": "ompl_slip.adaptation.online_estimator",
    "ompl_slip.drive": "ompl_slip.adaptation.drive",
    "ompl_slip.sweep": "ompl_slip.campaign.sweep",
    "ompl_slip.anytime": "ompl_slip.planning.anytime",
    # the flat layout of ompl_slip/ompl/ (issue 20): its rooms
    "ompl_slip.ompl.glue": "ompl_slip.ompl.checker.validity",
    "ompl_slip.ompl.embedding": "ompl_slip.ompl.checker.embedding",
    "ompl_slip.ompl.stepper": "ompl_slip.ompl.checker.stepper",
    "ompl_slip.ompl.nearest": "ompl_slip.ompl.planners.nearest",
    "ompl_slip.ompl.objectives": "ompl_slip.ompl.planners.objectives",
    "ompl_slip.ompl.optimal": "ompl_slip.ompl.planners.optimal",
    "ompl_slip.ompl.pdst": "ompl_slip.ompl.planners.pdst",
    "ompl_slip.ompl.python_planner": "ompl_slip.ompl.planners.python_planner",
    "ompl_slip.ompl.sampling": "ompl_slip.ompl.planners.sampling",
    "ompl_slip.ompl.speed_control": "ompl_slip.ompl.planners.speed_control",
    "ompl_slip.ompl.sst": "ompl_slip.ompl.planners.sst",
    "ompl_slip.ompl.syclop": "ompl_slip.ompl.planners.syclop",
    "ompl_slip.ompl.interrupts": "ompl_slip.ompl.planning.interrupts",
    "ompl_slip.ompl.isolation": "ompl_slip.ompl.planning.isolation",
    "ompl_slip.ompl.native": "ompl_slip.ompl.planning.native",
    "ompl_slip.ompl.optimizing": "ompl_slip.ompl.planning.optimizing",
    "ompl_slip.ompl.registry": "ompl_slip.ompl.planning.registry",
    "ompl_slip.ompl.seeding": "ompl_slip.ompl.planning.seeding",
    "ompl_slip.ompl.setup": "ompl_slip.ompl.planning.setup",
    "ompl_slip.ompl.benchmark_log": "ompl_slip.ompl.benchmark.log",
}

#: (module, former name) -> (module now, name now)
MOVED_NAMES: dict[tuple[str, str], tuple[str, str]] = {
    **{("ompl_slip.terrain.loading", n): ("ompl_slip.exchange.mesh", n) for n in (
        "UP_AXES", "check_up_facing", "describe_source", "grid_mesh", "heightmap_mesh",
        "mesh_extensions", "rasterize_mesh", "read_mesh", "write_ply")},
    **{("ompl_slip.terrain.loading", n): ("ompl_slip.exchange.dem", n) for n in ("DemData", "read_dem")},
    **{("ompl_slip.terrain.loading", n): ("ompl_slip.terrain.scenarios", n) for n in (
        "DEFAULT_GOAL_TOLERANCE", "Scenario", "load_scenario", "scenario_names")},
    ("ompl_slip.terrain.loading", "TERRAINS_DIR"): ("ompl_slip.terrain.scenarios", "SCENARIOS_DIR"),
    ("ompl_slip.ompl.benchmark", "plot_benchmark"): ("ompl_slip.plotting", "plot_benchmark"),
    # files that held two things (issue 31): a campaign spec's loading left its schema
    **{("ompl_slip.campaign.spec", n): ("ompl_slip.campaign.spec_file", n) for n in (
        "CAMPAIGN_KEYS", "CASE_KEYS", "UNCERTAINTY_KEYS", "campaign_from_dict", "load_campaign")},
}

#: room package -> the submodule whose public names it hands on (no warning)
FORWARDS: dict[str, str] = {
    "ompl_slip.ompl.planning": "ompl_slip.ompl.planning.solve",
    "ompl_slip.ompl.benchmark": "ompl_slip.ompl.benchmark.run",
    "ompl_slip.terrain": "ompl_slip.terrain.terrain",
}


def _new_path(fullname: str) -> str | None:
    """The module path now of a former module path (or of a module under a former package)."""
    if fullname in MOVED_MODULES:
        return MOVED_MODULES[fullname]
    head, _, tail = fullname.rpartition(".")
    while head:
        if head in MOVED_MODULES:
            return MOVED_MODULES[head] + "." + fullname[len(head) + 1:]
        head, _, _ = head.rpartition(".")
    return None


def _caller_stacklevel() -> int:
    """The ``stacklevel`` for :func:`_warn` that points at the first frame outside the import system.

    :func:`warnings.warn` itself skips the frames of ``importlib._bootstrap``, so only this
    module's frames are counted.
    """
    frame, level = sys._getframe(2), 2      # 1 is _warn
    while frame is not None:
        name = frame.f_code.co_filename
        if name == __file__:
            level += 1
        elif not ("importlib" in name and "_bootstrap" in name):
            break
        frame = frame.f_back
    return level


def _warn(old: str, new: str) -> None:
    warnings.warn(f"{old} has moved to {new}; import it from there (the old path will be removed)",
                  DeprecationWarning, stacklevel=_caller_stacklevel())


class _MovedModuleFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Serves a former module path as the module at its new path (the same object)."""

    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith("ompl_slip.") or _new_path(fullname) is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec):
        new = _new_path(spec.name)
        _warn(spec.name, new)
        module = importlib.import_module(new)
        spec.loader_state = module.__spec__     # the import system sets __spec__ to ours next
        return module

    def exec_module(self, module):
        # the module at the new path is already executed: give it back its own spec
        module.__spec__ = module.__spec__.loader_state


FINDER = _MovedModuleFinder()


def install() -> None:
    """Put the finder of former module paths on ``sys.meta_path`` (once)."""
    if FINDER not in sys.meta_path:
        sys.meta_path.insert(0, FINDER)


def module_getattr(module: str) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``module``: its moved names and its forwarded submodule's."""
    forward = FORWARDS.get(module)
    moved = {name: target for (mod, name), target in MOVED_NAMES.items() if mod == module}

    def getattr_(name: str) -> Any:
        if name in moved:
            new_module, new_name = moved[name]
            _warn(f"{module}.{name}", f"{new_module}.{new_name}")
            value = getattr(importlib.import_module(new_module), new_name)
            sys.modules[module].__dict__[name] = value     # warned once
            return value
        if (forward is not None and not name.startswith("_")
                and importlib.util.find_spec(f"{module}.{name}") is None):
            target = importlib.import_module(forward)
            if name in getattr(target, "__all__", ()):
                return getattr(target, name)
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    def dir_() -> list[str]:
        names = set(importlib.import_module(module).__dict__)
        if forward is not None:
            names |= set(importlib.import_module(forward).__all__)
        return sorted(names)

    return getattr_, dir_
