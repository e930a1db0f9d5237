"""ompl-slip: slip-aware, risk-constrained kinodynamic planning for wheeled rovers on OMPL.

Implements Nishishita & Ishigami (2025), "Slip estimation model for traversability-based
motion planning of cargo rover on extraterrestrial surface", Front. Robot. AI 12:1638667.
"""

from __future__ import annotations

__version__ = "0.1.0"

from ompl_slip import _compat

_compat.install()     # former module paths (ompl_slip.risk, ...) resolve to their rooms, with a warning

# Every public name is imported on first use (PEP 562), so that ``import ompl_slip`` (and the
# ``ompl-slip`` command's start) costs almost nothing: a Ctrl-C then never lands in a half-done
# import of numpy or OMPL, and the models, terrain and risk maps work without touching OMPL.
_LAZY = {
    "plan": ("ompl_slip.ompl.planning.solve", "plan"),
    "SlipRiskValidityChecker": ("ompl_slip.ompl.checker.validity", "SlipRiskValidityChecker"),
    "PLANNERS": ("ompl_slip.ompl.planning.registry", "PLANNERS"),
    **{name: ("ompl_slip.errors", name) for name in (
        "DatasetError", "ModelDomainError", "ModelFileError", "OmplSlipError", "ParameterError", "PlanningError",
        "TerrainError", "UnknownNameError", "UnrecordedStateError")},
    **{name: ("ompl_slip.models.dataset", name) for name in (
        "SlipDataset", "read_dataset", "synthetic_dataset", "write_dataset")},
    "FitResult": ("ompl_slip.models.fitting", "FitResult"),
    "fit_slip_model": ("ompl_slip.models.fitting", "fit_slip_model"),
    "RiskModel": ("ompl_slip.models.risk", "RiskModel"),
    "cvar_gaussian": ("ompl_slip.models.risk", "cvar_gaussian"),
    **{name: ("ompl_slip.models.slip_model", name) for name in (
        "TABLE2_A", "TABLE2_B", "SlipModel", "slip_angle", "slip_ratio")},
    "PlanResult": ("ompl_slip.planning.plan_result", "PlanResult"),
    "PlanningOptions": ("ompl_slip.planning.problem", "PlanningOptions"),
    "Problem": ("ompl_slip.planning.problem", "Problem"),
    "Pose": ("ompl_slip.pose", "Pose"),
    "Rover": ("ompl_slip.motion.rover", "Rover"),
    "Terrain": ("ompl_slip.terrain.terrain", "Terrain"),
    "Trajectory": ("ompl_slip.motion.trajectory", "Trajectory"),
    "Verification": ("ompl_slip.motion.trajectory", "Verification"),
    "InputUncertainty": ("ompl_slip.safety.uncertainty", "InputUncertainty"),
    "robustness": ("ompl_slip.safety.robustness", "robustness"),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ompl_slip' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

#: What ``import ompl_slip`` gives: the lazy table's names (``__init__.pyi`` spells them out with
#: their types for editors and type checkers; tests/test_compat.py keeps the two equal).
__all__ = list(_LAZY)
