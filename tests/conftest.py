"""Shared fixtures: canonical terrains and mesh builders (terrain tests and anyone who needs ground).

Builders are fixtures returning functions (not importable names: tests/ompl has its own conftest).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from typing import TYPE_CHECKING

import numpy as np
import pytest

from ompl_slip import Terrain
from ompl_slip.exchange.mesh import grid_mesh
from ompl_slip.scenarios import SCENARIOS_DIR, load_scenario

if TYPE_CHECKING:  # trimesh is imported by the first test that builds a mesh, not by collection
    import trimesh


def _plane_height(x: np.ndarray, y: np.ndarray, slope_deg: float, azimuth_deg: float, z0: float = 0.0) -> np.ndarray:
    """Height of the plane with slope ``slope_deg`` rising towards yaw ``azimuth_deg``."""
    t = math.tan(math.radians(slope_deg))
    a = math.radians(azimuth_deg)
    return z0 + t * (math.cos(a) * np.asarray(x) + math.sin(a) * np.asarray(y))


def _plane_mesh(
    slope_deg: float, azimuth_deg: float, size: float = 4.0, step: float = 1.0, z0: float = 0.0
) -> "trimesh.Trimesh":
    """A tilted plane over [0, size]^2 as a grid mesh of ``step`` squares."""
    xs = np.linspace(0.0, size, round(size / step) + 1)
    gx, gy = np.meshgrid(xs, xs)
    return grid_mesh(xs, xs, _plane_height(gx, gy, slope_deg, azimuth_deg, z0))


@pytest.fixture(scope="session")
def plane_mesh() -> Callable[..., "trimesh.Trimesh"]:
    """``plane_mesh(slope_deg, azimuth_deg, size=4, step=1, z0=0)``: a tilted plane mesh over [0, size]^2."""
    return _plane_mesh


@pytest.fixture(scope="session")
def plane_height() -> Callable[..., np.ndarray]:
    """``plane_height(x, y, slope_deg, azimuth_deg, z0=0)``: height of that plane."""
    return _plane_height


@pytest.fixture(scope="session")
def make_grid_mesh() -> Callable[..., "trimesh.Trimesh"]:
    """``make_grid_mesh(xs, ys, z)``: :func:`ompl_slip.exchange.mesh.grid_mesh`."""
    return grid_mesh


@pytest.fixture(scope="session")
def terrains_dir() -> Path:
    """The shipped terrains (package data) and their scenarios.json."""
    return SCENARIOS_DIR


@pytest.fixture(scope="session")
def slope15() -> Terrain:
    """The paper's Section 4.3 terrain (terrains/slope15.ply) at 0.1 m."""
    return load_scenario("slope15").terrain()


@pytest.fixture(scope="session")
def cross_slope() -> Terrain:
    """A 12 deg plane rising in +x (terrains/cross_slope.ply) at 0.1 m."""
    return load_scenario("cross_slope").terrain()


@pytest.fixture(scope="session")
def crater() -> Terrain:
    """The crater terrain (terrains/crater.ply) at 0.1 m."""
    return load_scenario("crater").terrain()


@pytest.fixture(scope="session")
def rough() -> Terrain:
    """The seeded rough terrain (terrains/rough.ply) at 0.1 m."""
    return load_scenario("rough").terrain()


@pytest.fixture(scope="session")
def flat_terrain() -> Terrain:
    """Level ground z = 0 over [0, 10]^2, 0.5 m cells, from a heightmap."""
    return Terrain.from_heightmap(np.zeros((20, 20)), 0.5)


def pytest_configure(config) -> None:
    """Markers of this suite (deselect with ``-m "not slow"``)."""
    config.addinivalue_line("markers", "slow: runs the planner many times (tens of seconds)")


@pytest.fixture
def cli(capsys) -> Callable[[list], tuple]:
    """``cli(argv) -> (exit code, stdout, stderr)``: the ``ompl-slip`` command run in-process."""
    from ompl_slip.cli import main

    def run(argv):
        code = main(argv)
        out, err = capsys.readouterr()
        return code, out, err

    return run


@pytest.fixture(scope="session")
def usage_error() -> Callable[[int, str, str], None]:
    """``usage_error(code, err, message)``: exit 2 with one ``ompl-slip: error:`` line holding ``message``."""

    def check(code, err, message):
        assert code == 2
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("ompl-slip: error: "), err
        assert message in lines[0] and "Traceback" not in err

    return check
