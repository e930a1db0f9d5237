"""Type stub of the lazy top level (SPEC 1): what ``import ompl_slip`` gives, for editors and
type checkers. ``tests/test_stub.py`` keeps it equal to ``ompl_slip._LAZY`` and ``__all__``."""

__version__: str

from ompl_slip.errors import (
    DatasetError as DatasetError,
    ModelDomainError as ModelDomainError,
    ModelFileError as ModelFileError,
    OmplSlipError as OmplSlipError,
    ParameterError as ParameterError,
    PlanningError as PlanningError,
    TerrainError as TerrainError,
    UnknownNameError as UnknownNameError,
    UnrecordedStateError as UnrecordedStateError,
)
from ompl_slip.models.dataset import (
    read_dataset as read_dataset,
    SlipDataset as SlipDataset,
    synthetic_dataset as synthetic_dataset,
    write_dataset as write_dataset,
)
from ompl_slip.models.fitting import fit_slip_model as fit_slip_model, FitResult as FitResult
from ompl_slip.models.risk import cvar_gaussian as cvar_gaussian, RiskModel as RiskModel
from ompl_slip.models.slip_model import (
    slip_angle as slip_angle,
    slip_ratio as slip_ratio,
    SlipModel as SlipModel,
    TABLE2_A as TABLE2_A,
    TABLE2_B as TABLE2_B,
)
from ompl_slip.motion.rover import Rover as Rover
from ompl_slip.motion.trajectory import Trajectory as Trajectory, Verification as Verification
from ompl_slip.ompl.checker.validity import SlipRiskValidityChecker as SlipRiskValidityChecker
from ompl_slip.ompl.planning.registry import PLANNERS as PLANNERS
from ompl_slip.ompl.planning.solve import plan as plan
from ompl_slip.planning.plan_result import PlanResult as PlanResult
from ompl_slip.planning.problem import PlanningOptions as PlanningOptions, Problem as Problem
from ompl_slip.pose import Pose as Pose
from ompl_slip.safety.robustness import robustness as robustness
from ompl_slip.safety.uncertainty import InputUncertainty as InputUncertainty
from ompl_slip.terrain.terrain import Terrain as Terrain

__all__ = [
    "InputUncertainty",
    "robustness",
    "PLANNERS",
    "PlanResult",
    "PlanningOptions",
    "Pose",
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
