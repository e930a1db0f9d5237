"""Ground the command-line tests share."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ompl_slip.exchange.mesh import grid_mesh, write_ply


@pytest.fixture(scope="session")
def plane_ply(tmp_path_factory) -> Path:
    """An 8 m x 8 m plane rising 8 deg towards +y (1 m grid), as a PLY file whose path holds "NaN"
    (a path is never parsed as a number: test_cli_files)."""
    xs = np.linspace(0.0, 8.0, 9)
    _, gy = np.meshgrid(xs, xs)
    path = tmp_path_factory.mktemp("terrainNaN") / "plane8.ply"
    write_ply(grid_mesh(xs, xs, math.tan(math.radians(8.0)) * gy), path)
    return path
