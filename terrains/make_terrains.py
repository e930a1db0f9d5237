"""Generate the shipped terrains and scenarios.json with their starts and goals.

They are package data, ``ompl_slip/data/terrains/`` (so an installed wheel has them); the files
of this folder link there. Run from anywhere: ``python terrains/make_terrains.py`` (rewrites the
.ply files and scenarios.json in the package data folder; deterministic: the rough terrain's noise
is seeded). Alter the parameters
below to make variants; ``--out DIR`` writes elsewhere. Each terrain is a regular grid of
vertices, two triangles per grid square, in binary PLY with float64 vertices (z up, metres).
Needs the ompl_slip package importable (``pip install -e .`` in the repository).

The geometry of each terrain, what it tests and its start and goal are listed in README.md here.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
from pathlib import Path

import numpy as np
import trimesh

from ompl_slip.exchange.mesh import grid_mesh, write_ply

HERE = Path(__file__).resolve().parent
#: Where the shipped terrains live: the package's data folder (this folder links to it).
DATA = HERE.parent / "ompl_slip" / "data" / "terrains"
log = logging.getLogger("make_terrains")

#: Goal tolerance written for every scenario, m (a disc around the goal point).
GOAL_TOLERANCE_M = 0.5
#: Raster cell size the scenarios are meant to be built at, m.
RESOLUTION_M = 0.1

# slope15: the paper's Section 4.3 scenario (slope and points from the paper, the rest ours).
SLOPE15_DEG = 15.0
SLOPE15_RAMP = (6.0, 14.0)  # y where the ramp starts and ends, m
# cross_slope: a plane tilted about the y axis, rising in +x.
CROSS_SLOPE_DEG = 12.0
# crater: bowl + rim around the centre.
CRATER_CENTRE = (10.0, 10.0)
CRATER_DEPTH = 1.0  # floor below the surroundings, m
CRATER_WALL_RADIUS = 3.5  # radius of the steepest point of the inner wall, m
CRATER_WALL_WIDTH = 0.8  # tanh width of the inner wall, m (steepest slope depth / (2 width))
CRATER_RIM_RADIUS = 5.0  # rim crest radius, m
CRATER_RIM_HEIGHT = 0.5  # rim crest above the surroundings, m
CRATER_RIM_WIDTH = 1.4  # Gaussian width of the rim, m
# rough: seeded Gaussian random field.
ROUGH_SEED = 20250
ROUGH_CORRELATION_M = 1.5  # Gaussian filter length of the noise, m
ROUGH_MAX_SLOPE_DEG = 26.0  # steepest face after scaling
ROUGH_CALM_RADIUS_M = 1.5  # the field is faded out within about this distance of start and goal
GRID_M = 0.2  # vertex spacing of the curved terrains, m
EXTENT_M = 20.0


def face_slopes_deg(mesh: trimesh.Trimesh) -> np.ndarray:
    n = mesh.face_normals
    return np.degrees(np.arctan2(np.hypot(n[:, 0], n[:, 1]), np.abs(n[:, 2])))


def make_slope15() -> trimesh.Trimesh:
    # 1 m grid; the ramp's start and end (y = 6, 14) are grid lines, so every face is planar.
    xs = np.arange(0.0, EXTENT_M + 0.5, 1.0)
    ys = xs.copy()
    y0, y1 = SLOPE15_RAMP
    z = np.clip(ys - y0, 0.0, y1 - y0) * math.tan(math.radians(SLOPE15_DEG))
    return grid_mesh(xs, ys, np.repeat(z[:, None], len(xs), axis=1))


def make_cross_slope() -> trimesh.Trimesh:
    xs = np.arange(0.0, EXTENT_M + 0.5, 2.0)
    ys = xs.copy()
    z = np.tile(xs * math.tan(math.radians(CROSS_SLOPE_DEG)), (len(ys), 1))
    return grid_mesh(xs, ys, z)


def crater_height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    r = np.hypot(x - CRATER_CENTRE[0], y - CRATER_CENTRE[1])
    bowl = -CRATER_DEPTH * 0.5 * (1.0 - np.tanh((r - CRATER_WALL_RADIUS) / CRATER_WALL_WIDTH))
    rim = CRATER_RIM_HEIGHT * np.exp(-(((r - CRATER_RIM_RADIUS) / CRATER_RIM_WIDTH) ** 2))
    return bowl + rim


def make_crater() -> trimesh.Trimesh:
    xs = np.linspace(0.0, EXTENT_M, round(EXTENT_M / GRID_M) + 1)
    gx, gy = np.meshgrid(xs, xs)
    return grid_mesh(xs, xs, crater_height(gx, gy))


def rough_field(xs: np.ndarray, seed: int, calm_points: list[tuple[float, float]]) -> np.ndarray:
    """Unit-free smooth noise on the grid xs x xs, faded out around ``calm_points``."""
    rng = np.random.default_rng(seed)
    n = len(xs)
    white = rng.standard_normal((n, n))
    k = np.fft.fftfreq(n, d=xs[1] - xs[0])
    kx, ky = np.meshgrid(k, k)
    # Gaussian low-pass (correlation length ROUGH_CORRELATION_M) plus a weaker finer octave.
    spectrum = np.exp(-0.5 * (2 * np.pi * ROUGH_CORRELATION_M) ** 2 * (kx**2 + ky**2))
    spectrum += 0.15 * np.exp(-0.5 * (2 * np.pi * ROUGH_CORRELATION_M / 3.0) ** 2 * (kx**2 + ky**2))
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * spectrum))
    field -= field.mean()
    gx, gy = np.meshgrid(xs, xs)
    for px, py in calm_points:
        d2 = (gx - px) ** 2 + (gy - py) ** 2
        field *= 1.0 - np.exp(-d2 / (2.0 * ROUGH_CALM_RADIUS_M**2))
    return field


def make_rough(start: tuple[float, float], goal: tuple[float, float]) -> trimesh.Trimesh:
    xs = np.linspace(0.0, EXTENT_M, round(EXTENT_M / GRID_M) + 1)
    field = rough_field(xs, ROUGH_SEED, [start, goal])
    unit = grid_mesh(xs, xs, field)
    # Face slopes scale as tan(slope) = amplitude * |grad field|: scale so the steepest face is
    # ROUGH_MAX_SLOPE_DEG.
    steepest = math.tan(math.radians(face_slopes_deg(unit).max()))
    amplitude = math.tan(math.radians(ROUGH_MAX_SLOPE_DEG)) / steepest
    return grid_mesh(xs, xs, amplitude * field)


SCENARIOS = [
    {
        "name": "slope15",
        "file": "slope15.ply",
        "description": (
            "Paper Sec. 4.3: flat z=0 for y<6, 15 deg ramp rising in +y for 6<=y<=14 (2.144 m), "
            "flat plateau beyond; 20 m x 20 m. Climbing: slip ratio vs. slip angle trade-off."
        ),
        "start": [10.0, 3.0, 90.0],
        "goal": [10.0, 17.0],
    },
    {
        "name": "cross_slope",
        "file": "cross_slope.ply",
        "description": (
            f"Plane tilted {CROSS_SLOPE_DEG:g} deg, rising in +x, 20 m x 20 m; start and goal on the same "
            "contour x=10: driving along the contour, slip angle dominates."
        ),
        "start": [10.0, 2.0, 90.0],
        "goal": [10.0, 18.0],
    },
    {
        "name": "crater",
        "file": "crater.ply",
        "description": (
            f"Crater at (10, 10): floor {CRATER_DEPTH:g} m deep, inner wall up to about 42 deg (untraversable), "
            f"rim {CRATER_RIM_HEIGHT:g} m high at r={CRATER_RIM_RADIUS:g} m; the straight line crosses it, "
            "the path must go round."
        ),
        "start": [10.0, 1.0, 90.0],
        "goal": [10.0, 19.0],
    },
    {
        "name": "rough",
        "file": "rough.ply",
        "description": (
            f"Seeded smooth noise (seed {ROUGH_SEED}), steepest face {ROUGH_MAX_SLOPE_DEG:g} deg, a few "
            "patches above the 20 deg model domain; calm around start and goal."
        ),
        "start": [2.0, 2.0, 45.0],
        "goal": [18.0, 18.0],
    },
]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DATA, help="output folder (default: ompl_slip/data/terrains)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    rough = next(s for s in SCENARIOS if s["name"] == "rough")
    meshes = {
        "slope15": make_slope15(),
        "cross_slope": make_cross_slope(),
        "crater": make_crater(),
        "rough": make_rough(tuple(rough["start"][:2]), tuple(rough["goal"])),
    }
    for scenario in SCENARIOS:
        mesh = meshes[scenario["name"]]
        path = out / scenario["file"]
        write_ply(mesh, path)  # float64 vertices: the planar terrains are exact
        slopes = face_slopes_deg(mesh)
        log.info(
            "%s: %d faces, %.0f kB, z %.3f..%.3f m, face slope max %.2f deg, %.1f%% of area above 20 deg",
            path.name,
            len(mesh.faces),
            path.stat().st_size / 1e3,
            mesh.bounds[0, 2],
            mesh.bounds[1, 2],
            slopes.max(),
            100.0 * mesh.area_faces[slopes > 20.0].sum() / mesh.area,
        )
    doc = {
        "comment": "Written by make_terrains.py. start: [x m, y m, yaw deg (ccw from +x)], goal: [x m, y m].",
        "scenarios": [
            {**s, "goal_tolerance_m": GOAL_TOLERANCE_M, "resolution_m": RESOLUTION_M} for s in SCENARIOS
        ],
    }
    (out / "scenarios.json").write_text(json.dumps(doc, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
