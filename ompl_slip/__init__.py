"""ompl-slip: slip-aware, risk-constrained kinodynamic planning for wheeled rovers on OMPL.

Implements Nishishita & Ishigami (2025), "Slip estimation model for traversability-based
motion planning of cargo rover on extraterrestrial surface", Front. Robot. AI 12:1638667.
"""

from __future__ import annotations

from ompl_slip.errors import (
    DatasetError,
    ModelDomainError,
    OmplSlipError,
    ParameterError,
    PlanningError,
    TerrainError,
    UnknownNameError,
)
from ompl_slip.terrain import Terrain

__version__ = "0.1.0"

__all__ = [
    "DatasetError",
    "ModelDomainError",
    "OmplSlipError",
    "ParameterError",
    "PlanningError",
    "Terrain",
    "TerrainError",
    "UnknownNameError",
]
