"""Generated terrains whose creases cross raster cells: the grounds the checker must be proven on.

The shipped terrains have their creases on cell edges (slope15's ramp starts and ends on grid
lines); real ground does not. These builders make the cases a mission would meet, seeded and
deterministic, as trimesh meshes or height arrays (pure numpy, trimesh for the mesh object):

- :func:`rotated_ramp`: the paper's Section 4.3 ramp (flat, 15 deg over y in [6, 14], plateau)
  rotated about the square's centre, so its two creases run diagonally through cells;
- :func:`offset_ramp`: the same ramp shifted by a fraction of a cell, creases inside cells;
- :func:`dem_like_heights`: a seeded spectral (fractal) height field scaled to a steepest slope,
  like a real DEM patch;
- :func:`triangulated_mesh`: a height grid as a mesh with each square split along a random
  diagonal (a real DEM turned into a mesh by some other tool);
- :func:`dem_site`: a real-DEM-like site of a given size as such a mesh (0.5 m posts by
  default: 201 m x 171.5 m is 276k faces, 3.4 M cells at the planner's 0.1 m).

Each ``*_scenario`` helper returns the start (x, y, yaw rad) and goal (x, y) that go with it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ompl_slip.exchange.mesh import grid_mesh

__all__ = ["RAMP", "dem_like_heights", "dem_site", "offset_ramp", "ramp_heights", "rotated_ramp",
           "rotated_ramp_scenario", "triangulated_mesh"]

#: The paper's ramp (Section 4.3; the geometry the paper leaves unstated is ours, as shipped in
#: slope15): 20 m square, 15 deg between y = 6 and 14 m, start (10, 3) facing +y, goal (10, 17).
RAMP = dict(extent=20.0, slope_deg=15.0, y0=6.0, y1=14.0, start=(10.0, 3.0), goal=(10.0, 17.0))


def ramp_heights(y: NDArray[np.float64], slope_deg: float = RAMP["slope_deg"], y0: float = RAMP["y0"],
                 y1: float = RAMP["y1"]) -> NDArray[np.float64]:
    """Height of the paper's ramp at coordinates ``y`` along its fall line, m."""
    return np.clip(np.asarray(y, dtype=float) - y0, 0.0, y1 - y0) * math.tan(math.radians(slope_deg))


def _ramp_vertices(step: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    e = RAMP["extent"]
    xs = np.arange(0.0, e + 0.5 * step, step)
    ys = np.union1d(xs, [RAMP["y0"], RAMP["y1"]])     # the creases are vertex lines: planar faces
    return xs, ys


def rotated_ramp(angle_deg: float = 30.0, step: float = 1.0):
    """The paper's ramp rotated by ``angle_deg`` counter-clockwise about (10, 10) (trimesh mesh).

    Every face is planar (the creases are vertex lines before the rotation); the mesh covers a
    rotated square, so the raster built over its bounding box has holes at the corners.
    """
    xs, ys = _ramp_vertices(step)
    gx, gy = np.meshgrid(xs, ys)
    mesh = grid_mesh(xs, ys, ramp_heights(gy))
    c = 0.5 * RAMP["extent"]
    a = math.radians(angle_deg)
    v = np.array(mesh.vertices)
    x, y = v[:, 0] - c, v[:, 1] - c
    v[:, 0] = c + math.cos(a) * x - math.sin(a) * y
    v[:, 1] = c + math.sin(a) * x + math.cos(a) * y
    mesh.vertices = v
    return mesh


def rotated_ramp_scenario(angle_deg: float = 30.0) -> tuple[tuple[float, float, float], tuple[float, float]]:
    """Start (x, y, yaw rad) and goal (x, y) of :func:`rotated_ramp`: the paper's, rotated."""
    c = 0.5 * RAMP["extent"]
    a = math.radians(angle_deg)

    def rot(p):
        x, y = p[0] - c, p[1] - c
        return (c + math.cos(a) * x - math.sin(a) * y, c + math.sin(a) * x + math.cos(a) * y)

    sx, sy = rot(RAMP["start"])
    return (sx, sy, 0.5 * math.pi + a), rot(RAMP["goal"])


def offset_ramp(offset: float = 0.05, step: float = 1.0):
    """The paper's ramp with its creases at y = 6 + offset and 14 + offset (trimesh mesh)."""
    xs, _ = _ramp_vertices(step)
    ys = np.union1d(xs, [RAMP["y0"] + offset, RAMP["y1"] + offset])
    gx, gy = np.meshgrid(xs, ys)
    return grid_mesh(xs, ys, ramp_heights(gy, y0=RAMP["y0"] + offset, y1=RAMP["y1"] + offset))


def dem_like_heights(n: int, cell: float, *, beta: float = 2.2, max_slope_deg: float = 18.0,
                     seed: int = 2026) -> NDArray[np.float64]:
    """An (n, n) seeded spectral height field (power ~ k^-(beta + 2)), scaled so that its
    steepest central-difference slope is ``max_slope_deg`` at post spacing ``cell`` (m)."""
    rng = np.random.default_rng(seed)
    kx = np.fft.fftfreq(n)[None, :]
    ky = np.fft.fftfreq(n)[:, None]
    k = np.hypot(kx, ky)
    k[0, 0] = 1.0
    spectrum = (rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))) / k ** (beta / 2 + 1)
    spectrum[0, 0] = 0.0
    z = np.real(np.fft.ifft2(spectrum))
    gy, gx = np.gradient(z, cell)
    return z * (math.tan(math.radians(max_slope_deg)) / np.max(np.hypot(gx, gy)))


def triangulated_mesh(heights: NDArray[np.float64], cell: float, *, seed: int | None = 0,
                      origin: tuple[float, float] = (0.0, 0.0)):
    """A height grid (posts at ``origin + (j, i) * cell``) as a trimesh mesh, each square split
    along a diagonal chosen at random (``seed``; None: always from the lower-left post)."""
    import trimesh

    z = np.asarray(heights, dtype=float)
    ny, nx = z.shape
    xs = origin[0] + np.arange(nx) * cell
    ys = origin[1] + np.arange(ny) * cell
    gx, gy = np.meshgrid(xs, ys)
    vertices = np.column_stack([gx.ravel(), gy.ravel(), z.ravel()])
    i, j = np.meshgrid(np.arange(ny - 1), np.arange(nx - 1), indexing="ij")
    a = (i * nx + j).ravel()
    b, c, d = a + 1, a + nx, a + nx + 1            # lower-right, upper-left, upper-right posts
    flip = (np.random.default_rng(seed).random(a.size) < 0.5) if seed is not None else np.zeros(a.size, bool)
    t1 = np.where(flip[:, None], np.column_stack([a, b, c]), np.column_stack([a, b, d]))
    t2 = np.where(flip[:, None], np.column_stack([b, d, c]), np.column_stack([a, d, c]))
    return trimesh.Trimesh(vertices, np.vstack([t1, t2]), process=False)


def dem_site(width: float = 201.0, height: float = 171.5, *, post: float = 0.5,
             max_slope_deg: float = 18.0, seed: int = 7):
    """A ``width`` x ``height`` m real-DEM-like site (:func:`dem_like_heights`, posts every
    ``post`` m from the origin) as a randomly triangulated mesh (:func:`triangulated_mesh`)."""
    nx = int(round(width / post)) + 1
    ny = int(round(height / post)) + 1
    z = dem_like_heights(max(nx, ny) + 1, post, max_slope_deg=max_slope_deg, seed=seed)[:ny, :nx]
    return triangulated_mesh(z, post, seed=seed)
