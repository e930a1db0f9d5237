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
)
from ompl_slip.dataset import SlipDataset, read_dataset, synthetic_dataset, write_dataset
from ompl_slip.fitting import FitResult, fit_slip_model
from ompl_slip.risk import RiskModel, cvar_gaussian
from ompl_slip.slip_model import TABLE2_A, TABLE2_B, SlipModel, slip_angle, slip_ratio
from ompl_slip.terrain import Terrain

__version__ = "0.1.0"

__all__ = [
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
    "cvar_gaussian",
    "fit_slip_model",
    "read_dataset",
    "slip_angle",
    "slip_ratio",
    "synthetic_dataset",
    "write_dataset",
]
