"""Plans are safe on the ground the user gave, where creases cross raster cells (issue 17).

Each plan is re-checked independently of the package's own verification: the controls are
integrated again by fine explicit Euler steps and the models are evaluated on the source (the
mesh's faces through :meth:`MeshGround.gradient_at`; a GeoTIFF's posts with the bilinear surface
and both triangulations).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import Terrain, plan
from ompl_slip.terrain.synthetic import dem_like_heights, offset_ramp, rotated_ramp, rotated_ramp_scenario


def euler_samples(result, n_per_second=200):
    """x, y, travel heading and |v| of the plan's controls integrated by explicit Euler."""
    rover = result.problem.rover
    x, y, th = result.states[0]
    out = []
    for (wl, wr), T in zip(result.controls, result.durations):
        v, w = rover.velocity(wl, wr)
        n = max(1, int(round(T * n_per_second)))
        h = T / n
        for _ in range(n + 1):
            out.append((x, y, th if v >= 0 else th + math.pi, abs(v)))
            x, y, th = x + v * math.cos(th) * h, y + v * math.sin(th) * h, th + w * h
        x, y, th = out[-1][0], out[-1][1], out[-1][2] if v >= 0 else out[-1][2] - math.pi
    return np.array(out)


def source_max_risks(result, gradient_at, n_per_second=200):
    """Largest (rho_s, rho_beta) of the models on a source surface along the Euler samples."""
    p = result.problem
    s = euler_samples(result, n_per_second)
    gx, gy = gradient_at(s[:, 0], s[:, 1])
    assert np.all(np.isfinite(gx)), "the path leaves the source surface"
    gm = np.arctan(np.hypot(gx, gy))
    az = np.arctan2(gy, gx)
    delta = np.abs((s[:, 2] - az + math.pi) % (2 * math.pi) - math.pi)
    up = delta <= math.pi / 2
    gamma = np.where(up, gm, -gm)
    psi = np.where(up, delta, math.pi - delta)
    assert np.all(p.slip_model.in_domain(gamma))
    rs, rb = p.risk.risks(*p.slip_model.slip(gamma, psi, s[:, 3] / p.rover.wheel_radius, p.rover.mass))
    return float(np.max(rs)), float(np.max(rb))


def trajectory_risks(p, traj, gx, gy):
    """(rho_s, rho_beta) of the models at the trajectory's samples on planes of gradient (gx, gy)."""
    gm, az = np.arctan(np.hypot(gx, gy)), np.arctan2(gy, gx)
    travel = np.where(traj.v >= 0.0, traj.yaw, traj.yaw + math.pi)
    delta = np.abs((travel - az + math.pi) % (2 * math.pi) - math.pi)
    up = delta <= math.pi / 2
    return p.risk.risks(*p.slip_model.slip(np.where(up, gm, -gm), np.where(up, delta, math.pi - delta),
                                           traj.omega, p.rover.mass))


@pytest.mark.parametrize("planner", ["RRT", "KPIECE1"])
def test_rotated_ramp_plans_are_safe_on_the_mesh(planner):
    """The paper's ramp rotated 30 deg: before the ground sets, verify() passed such paths at
    rho(R_s) 1.27 on the mesh (the issue's table)."""
    terrain = Terrain.from_mesh(rotated_ramp(30.0), 0.1)
    start, goal = rotated_ramp_scenario(30.0)
    result = plan(terrain, start, goal, planner, time_limit=20.0, seed=3, first_solution=True)
    assert result.status == "Exact solution", result.message
    ver = result.verify(dt=0.01)
    assert ver.passed and ver.surface.startswith("mesh faces"), ver
    rs, rb = source_max_risks(result, terrain.ground.gradient_at)
    assert rs < 1.0 + 1e-3 and rb < 1.0 + 1e-3      # Euler drifts ~1e-4 m from the exact arcs


def test_offset_ramp_optimised_plan_is_safe_on_the_mesh():
    terrain = Terrain.from_mesh(offset_ramp(0.05), 0.1)
    result = plan(terrain, (10.0, 3.0, math.pi / 2), (10.0, 17.0), "RRT", time_limit=10.0, seed=2, optimize=3.0)
    assert result.status == "Exact solution", result.message
    assert result.verify(dt=0.01).passed
    rs, rb = source_max_risks(result, terrain.ground.gradient_at)
    assert rs < 1.0 + 1e-3 and rb < 1.0 + 1e-3


def test_geotiff_plan_is_safe_on_both_triangulations(tmp_path):
    """The default surface ("any") on the DEM's cells (the patches between the posts): safe on the
    bilinear patch and both triangulations. Euler at 2000 steps per second: at 200 its drift put
    one sample 3.7e-5 m across a cell edge the path runs along (y = 3.25 m), on a steeper triangle
    of the next patch that the step never touches (rho_s 1.037 there on sw-ne; 0.952 at 2000 and
    20000 steps per second, as on the exact arcs)."""
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import from_origin

    z = dem_like_heights(60, 0.5, max_slope_deg=16.0, seed=12).astype("float64")
    path = tmp_path / "site.tif"
    with rasterio.open(path, "w", driver="GTiff", width=60, height=60, count=1, dtype="float64",
                       transform=from_origin(0.0, 30.0, 0.5, 0.5)) as f:
        f.write(z[::-1], 1)
    terrain = Terrain.load(path)
    result = plan(terrain, (3.0, 3.0, math.pi / 4), (27.0, 27.0), "RRT", time_limit=20.0, seed=1, optimize=3.0)
    assert result.status == "Exact solution", result.message
    ver = result.verify(dt=0.01)
    assert ver.passed and "between posts" in ver.surface
    for surface in ("bilinear", "lower", "upper"):
        rs, rb = source_max_risks(result, lambda x, y: terrain.ground.gradient_at(x, y, surface), 2000)
        assert rs < 1.0 + 1e-3 and rb < 1.0 + 1e-3, surface


def test_declared_triangulation_plan_is_safe_on_it_and_recorded(tmp_path):
    """A DEM declared as its sw-ne triangulation (issue 36): the plan is checked, verified and
    bounded on that surface, its JSON records it, and an independent re-check on the triangles
    stays below risk 1. The re-check samples the exact arcs (the trajectory, every 2 ms), not
    fine Euler steps: with one gradient per triangle the plan runs within 1e-4 m of cell edges,
    and Euler's 2e-4 m drift put one sample (seed 1) in the neighbouring cell, on a steeper
    triangle the step never touches (risk 1.014 there; 0.998 on the arcs)."""
    import json

    z = dem_like_heights(60, 0.5, max_slope_deg=16.0, seed=12)
    path = tmp_path / "site.npy"
    np.save(path, z)
    terrain = Terrain.load(path, cell_size=0.5, surface="sw-ne")
    result = plan(terrain, (3.0, 3.0, math.pi / 4), (27.0, 27.0), "RRT", time_limit=10.0, seed=1, optimize=1.0)
    assert result.status == "Exact solution", result.message
    ver = result.verify(dt=0.01)
    assert ver.passed and "sw-ne triangulation" in ver.surface, ver
    p, traj = result.problem, result.trajectory(dt=0.002)
    rs, rb = trajectory_risks(p, traj, *terrain.ground.gradient_at(traj.x, traj.y, "sw-ne"))
    assert np.max(rs) < 1.0 and np.max(rb) < 1.0
    assert result.duration >= result.duration_lower_bound_s - 1e-9
    assert result.metadata()["terrain"]["surface"] == "sw-ne"
    result.to_json(tmp_path / "plan.json")
    assert json.loads((tmp_path / "plan.json").read_text())["terrain"]["surface"] == "sw-ne"


def test_footprint_plan_on_fine_cells_is_safe_on_the_fitted_plane():
    """A DEM with ``footprint=`` resampled to 0.25 m cells (issue 36): the footprint's sets come
    from its fitted plane at sub-cell corners and its curvature (ompl_slip.ground.footprint),
    not the hull of every gradient within R. The plan is verified (quadrature on the source) and
    re-checked independently: the exact fitted plane (the enclosure of its weighted mean, by exact
    integrals on the bilinear patches) at trajectory samples every 0.5 s stays below risk 1."""
    from ompl_slip.ground.footprint import fitted_enclosure

    z = dem_like_heights(40, 0.5, max_slope_deg=16.0, seed=12)
    terrain = Terrain._declared_dem(z, 0.5, (0.0, 0.0), "bilinear", footprint=(0.6, 0.5), source="dem",
                                    max_cells=10**7, resolution=0.25)
    result = plan(terrain, (3.0, 3.0, math.pi / 4), (17.0, 17.0), "RRT", time_limit=8.0, seed=1, optimize=1.0)
    assert result.status == "Exact solution", result.message
    ver = result.verify()
    assert ver.passed and "bilinear" in ver.surface, ver
    p, traj = result.problem, result.trajectory(dt=0.5)
    gx_lo, gx_hi, gy_lo, gy_hi, r, _ = fitted_enclosure(terrain.ground, traj.x, traj.y, 0.5 * math.hypot(0.6, 0.5))
    assert np.all(np.isfinite(gx_lo)) and np.all(r < 1e-3)
    rs, rb = trajectory_risks(p, traj, 0.5 * (gx_lo + gx_hi), 0.5 * (gy_lo + gy_hi))
    assert np.max(rs) < 1.0 and np.max(rb) < 1.0
