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
from ompl_slip.terrain.scenarios import SCENARIOS_DIR, load_scenario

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


def _scene(name: str) -> "trimesh.Trimesh":
    """Hostile meshes over [0, 20]^2 m (issue 33), built in code: ground plus walls and steps.

    ``box``: level ground (2 m grid) and a 2 x 2 x 1 m box (trimesh.creation.box, vertical
    sides) on [9, 11]^2. ``wall_mid`` / ``wall_edge``: level ground and a zero-thickness wall,
    two vertical triangles 1 m high in the plane x = 10.05 (the middle of a 0.1 m cell) or
    x = 10.0 (a cell edge), from the mesh's edge y = 0 to y = 14. ``step``: ground z = 0 on
    x <= 10 and z = 0.3 on x >= 10, two unwelded grids and no riser. ``thin_riser``: one welded
    grid, level at z = 0 to x = 10 and at z = 1 from x = 10.001 (an 89.94 deg face 1 mm wide,
    not vertical). ``bridge``: a floor rising 5 deg in +x and a deck slab (a box) on
    x in [8, 12], y in [6, 14], z in [1.5, 1.7], above the floor. ``smooth`` /
    ``smooth_unwelded``: z = 0.3 sin(x / 3) cos(y / 4) on a 0.5 m grid, with shared vertices
    or with three vertices of its own per face (the same surface)."""
    import trimesh

    xs = np.linspace(0.0, 20.0, 11)
    level = grid_mesh(xs, xs, np.zeros((11, 11)))

    def wall(x: float) -> "trimesh.Trimesh":
        v = np.array([[x, 0.0, 0.0], [x, 14.0, 0.0], [x, 14.0, 1.0], [x, 0.0, 1.0]])
        return trimesh.Trimesh(vertices=v, faces=[[0, 1, 2], [0, 2, 3]], process=False)

    if name == "box":
        box = trimesh.creation.box(extents=(2.0, 2.0, 1.0))
        box.apply_translation((10.0, 10.0, 0.5))
        return trimesh.util.concatenate([level, box])
    if name in ("wall_mid", "wall_edge"):
        return trimesh.util.concatenate([level, wall(10.05 if name == "wall_mid" else 10.0)])
    if name == "step":
        half = np.linspace(0.0, 10.0, 6)
        low = grid_mesh(half, xs, np.zeros((11, 6)))
        high = grid_mesh(half + 10.0, xs, np.full((11, 6), 0.3))
        return trimesh.util.concatenate([low, high])
    if name == "thin_riser":
        cols = np.array([0.0, 10.0, 10.001, 20.0])
        return grid_mesh(cols, xs, np.tile([0.0, 0.0, 1.0, 1.0], (11, 1)))
    if name == "bridge":
        gx, _ = np.meshgrid(xs, xs)
        floor = grid_mesh(xs, xs, math.tan(math.radians(5.0)) * gx)
        deck = trimesh.creation.box(extents=(4.0, 8.0, 0.2))
        deck.apply_translation((10.0, 10.0, 1.6))
        return trimesh.util.concatenate([floor, deck])
    if name in ("smooth", "smooth_unwelded"):
        g = np.linspace(0.0, 20.0, 41)
        gx, gy = np.meshgrid(g, g)
        mesh = grid_mesh(g, g, 0.3 * np.sin(gx / 3.0) * np.cos(gy / 4.0))
        if name == "smooth":
            return mesh
        tri = mesh.triangles.reshape(-1, 3)
        return trimesh.Trimesh(vertices=tri, faces=np.arange(len(tri)).reshape(-1, 3), process=False)
    raise KeyError(name)


@pytest.fixture(scope="session")
def scene() -> Callable[[str], "trimesh.Trimesh"]:
    """``scene(name)``: a hostile mesh with walls, steps or an overhang (see ``_scene``)."""
    return _scene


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
