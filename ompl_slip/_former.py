"""The names of a module that became a room's submodule, handed on by the room's package.

``ompl_slip.ompl.planning`` was a module and is a package (its ``solve`` submodule holds what
the module held); ``from ompl_slip.ompl.planning import plan`` keeps working through the
package's ``__getattr__`` (PEP 562) built here. The submodule is imported on first use, so that
importing a sibling (``ompl_slip.ompl.planning.isolation``) does not import OMPL; a name that is
a submodule of the package is left to the import system.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any, Callable


def forward(package: str, module: str) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` that hand on the public names of ``module``."""

    def names():
        return importlib.import_module(module)

    def getattr_(name: str) -> Any:
        if not name.startswith("_") and importlib.util.find_spec(f"{package}.{name}") is None:
            mod = names()
            if name in mod.__all__:
                return getattr(mod, name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def dir_() -> list[str]:
        return sorted(set(importlib.import_module(package).__dict__) | set(names().__all__))

    return getattr_, dir_
