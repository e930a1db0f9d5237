"""ompl-slip: slip-aware, risk-constrained kinodynamic planning for wheeled rovers on OMPL.

Implements Nishishita & Ishigami (2025), "Slip estimation model for traversability-based
motion planning of cargo rover on extraterrestrial surface", Front. Robot. AI 12:1638667.
"""

from __future__ import annotations

from ompl_slip.errors import (
    DatasetError,
    ModelDomainError,
    ModelFileError,
    OmplSlipError,
    ParameterError,
    PlanningError,
    TerrainError,
    UnknownNameError,
    UnrecordedStateError,
)
from ompl_slip.dataset import SlipDataset, read_dataset, synthetic_dataset, write_dataset
from ompl_slip.fitting import FitResult, fit_slip_model
from ompl_slip.risk import RiskModel, cvar_gaussian
from ompl_slip.slip_model import TABLE2_A, TABLE2_B, SlipModel, slip_angle, slip_ratio
from ompl_slip.plan_result import PlanResult
from ompl_slip.problem import PlanningOptions, Problem
from ompl_slip.rover import Rover
from ompl_slip.terrain import Terrain
from ompl_slip.trajectory import Trajectory, Verification

__version__ = "0.1.0"

# The OMPL side is imported on first use, so that the models, terrain and risk maps work (and
# import fast) without touching OMPL.
_LAZY = {
    "plan": ("ompl_slip.ompl.planning", "plan"),
    "SlipRiskValidityChecker": ("ompl_slip.ompl.glue", "SlipRiskValidityChecker"),
    "PLANNERS": ("ompl_slip.ompl.registry", "PLANNERS"),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ompl_slip' has no attribute {name!r}")

__all__ = [
    "PLANNERS",
    "PlanResult",
    "PlanningOptions",
    "Problem",
    "Rover",
    "SlipRiskValidityChecker",
    "Trajectory",
    "Verification",
    "plan",
    "DatasetError",
    "FitResult",
    "ModelDomainError",
    "ModelFileError",
    "OmplSlipError",
    "ParameterError",
    "PlanningError",
    "RiskModel",
    "SlipDataset",
    "SlipModel",
    "TABLE2_A",
    "TABLE2_B",
    "Terrain",
    "TerrainError",
    "UnknownNameError",
    "UnrecordedStateError",
    "cvar_gaussian",
    "fit_slip_model",
    "read_dataset",
    "slip_angle",
    "slip_ratio",
    "synthetic_dataset",
    "write_dataset",
]
