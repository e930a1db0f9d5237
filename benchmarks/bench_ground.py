"""Tight on the ground (issue 36): declared DEM surfaces, ground sets by parts, and footprints.

One generated site with real-DEM-like relief (:func:`ompl_slip.terrain.synthetic.dem_like_heights`: a
spectral field, 0.5 m posts, steepest slope 18 deg; ``--size`` metres, default 40 m, smaller than
the issue's 200 m x 170 m GeoTIFF so that every arm gets the same budget on a loaded machine),
start (2, 2, 45 deg), goal (size - 2, size - 2) within 0.5 m, 50 kg, alpha 0.7. Its arms, each
planned with RRT ``--time`` s then the optimiser ``--time`` s, seeds ``--seeds``:

- ``mesh``: the mesh of the posts' sw-ne triangulation (``Terrain.from_mesh``, 0.1 m cells: what
  ``Terrain.load(site.ply)`` gives);
- ``sw-ne``, ``nw-se``, ``bilinear``, ``any``: the DEM with that declared surface
  (``Terrain.from_heightmap(z, 0.5, surface=...)``; "any" is the default);
- ``sw-ne@0.1``: the sw-ne triangulation declared and resampled to 0.1 m cells (what
  ``Terrain.load(site.tif, resolution=0.1, surface="sw-ne")`` builds: the mesh's raster);
- ``any@patches``: the default surface on cells aligned to the patches (what ``Terrain.load``
  builds for "any" since issue 36; before, its cells were centred on the posts);
- ``tif:sw-ne``, ``tif:any``: the posts written as a north-up GeoTIFF and loaded as a user does
  (``Terrain.load(site.tif[, surface="sw-ne"])``; rasterio, the ``dem`` extra);
- ``any+fp``: the default surface with ``footprint=(0.6, 0.5)`` (``Terrain.from_heightmap(z, 0.5,
  footprint=...)``: since issue 36's last target planned on 0.1 m cells, about R / 4, by default:
  :data:`ompl_slip.terrain.terrain.FOOTPRINT_CELLS_PER_RADIUS`); ``tif:any+fp`` the same from the GeoTIFF;
- ``any@0.1``, ``any+fp@0.1``, ``bilinear@0.1``, ``bilinear+fp@0.1``: the DEM resampled to 0.1 m
  cells (``Terrain.load(site.tif, resolution=0.1[, surface="bilinear"])``), without and with
  ``footprint=(0.6, 0.5)``: the footprint's sets narrowed from its fitted plane at sub-cell centres
  (:mod:`ompl_slip.ground.footprint`) against the point plan on the same cells;
- ``any+fp/hull``: ``any+fp`` with the footprint's set as before (the hull of the gradients within R);
- ``sw-ne/box``, ``any/box``: the same terrains with each cell's ground set as one polar box (the
  representation before the parts: ``Terrain.ground_sets`` replaced by ``slope_sets``), to see
  what the parts buy.

The independent reference (``--reference``, :mod:`lattice_reference`: a lattice search with its own
safety check on the source, then verified like a plan), once safe on the sw-ne triangulation and
once safe on all three surfaces (the "any" promise), gives the feasible durations the plans are
compared with.

Per run: the planned duration, the lower bound (:func:`ompl_slip.safety.lower_bound.lower_bound`), the
verification on the declared surface, and the samples at risk >= 1 on every surface the arm
promises (a triangulation: itself; "bilinear": itself; "any" and the mesh: the bilinear patch and
both triangulations of the posts). Durations depend on the load (a fixed wall-clock budget):
the load average is printed next to them.

The issue's 200 m x 170 m site: ``--size 200 170 --margin 10 --site-seed 7`` (the posts cut from a
square field as :func:`ompl_slip.terrain.synthetic.dem_site` cuts them; start (10, 10, 45 deg), goal
(190, 160)).

Usage: ``python benchmarks/bench_ground.py [--size W [H]] [--margin M] [--site-seed S] [--time S]
[--seeds N ...] [--arms ...] [--reference [sw-ne] [all]] [--spacing M] [--subcells N] [--fp-cells N]
[--json PATH]`` (``--subcells``: the footprint's sub-cells per R; ``--fp-cells``: a footprint's
default cells per R).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import loadavg, machine, print_machine, table, write_json  # noqa: E402

ARMS = ("mesh", "sw-ne", "sw-ne@0.1", "nw-se", "bilinear", "any", "any@patches", "any+fp", "sw-ne/box", "any/box",
        "tif:sw-ne", "tif:any", "tif:any+fp",
        "any@0.1", "any+fp@0.1", "bilinear@0.1", "bilinear+fp@0.1", "any+fp/hull")
#: The site: post spacing (m), steepest slope (deg), seed.
SITE = dict(post=0.5, max_slope_deg=18.0, seed=2036)
FOOTPRINT = (0.6, 0.5)


def site_heights(size: float, height: float | None = None, seed: int | None = None) -> np.ndarray:
    """The site's posts: ``size`` m square (the 40 m site), or ``size`` x ``height`` m as
    :func:`ompl_slip.terrain.synthetic.dem_site` cuts them (the issue's 200 m x 170 m site)."""
    from ompl_slip.terrain.synthetic import dem_like_heights

    seed = SITE["seed"] if seed is None else seed
    n = int(round(size / SITE["post"])) + 1
    if height is None:
        return dem_like_heights(n, SITE["post"], max_slope_deg=SITE["max_slope_deg"], seed=seed)
    ny = int(round(height / SITE["post"])) + 1
    return dem_like_heights(max(n, ny) + 1, SITE["post"], max_slope_deg=SITE["max_slope_deg"], seed=seed)[:ny, :n]


def write_geotiff(path: Path, z: np.ndarray) -> Path:
    """The posts as a north-up GeoTIFF whose pixel centres are the posts of ``Terrain.from_heightmap(z,
    post)`` (west and south edges at 0: rasterio, the ``dem`` extra)."""
    import rasterio
    from rasterio.transform import from_origin

    h = SITE["post"]
    with rasterio.open(path, "w", driver="GTiff", width=z.shape[1], height=z.shape[0], count=1, dtype="float64",
                       transform=from_origin(0.0, z.shape[0] * h, h, h)) as f:
        f.write(z[::-1], 1)   # row 0 is the northern edge
    return path


def arm_terrain(arm: str, z: np.ndarray, tif: Path | None = None):
    """The terrain of an arm, and the surfaces its plans must be safe on (``tif``: the site's
    GeoTIFF, for the ``tif:`` arms)."""
    from ompl_slip import Terrain
    from ompl_slip.exchange.mesh import heightmap_mesh

    h = SITE["post"]
    every = ("bilinear", "sw-ne", "nw-se")
    if arm.startswith("tif:"):   # Terrain.load(site.tif[, surface=...][, footprint=...]) as a user loads it
        surface, _, fp = arm[4:].partition("+")
        terrain = Terrain.load(tif, surface=None if surface == "any" else surface, footprint=FOOTPRINT if fp else None)
        return terrain, (every if surface == "any" else (surface,))
    if arm == "mesh":
        return Terrain.from_mesh(heightmap_mesh(z, h, (0.0, 0.0), diagonal="sw-ne"), 0.1), ("sw-ne",)
    if arm == "sw-ne@0.1":   # what Terrain.load(site.tif, resolution=0.1, surface="sw-ne") builds
        return Terrain._declared_dem(z, h, (0.0, 0.0), "sw-ne", footprint=None, source="site", max_cells=10**8,
                                     resolution=0.1), ("sw-ne",)
    if arm == "any@patches":   # the default surface on cells aligned to the patches (not the default raster)
        return Terrain._declared_dem(z, h, (0.0, 0.0), "any", footprint=None, source="site",
                                     max_cells=10**8), ("bilinear", "sw-ne", "nw-se")
    if arm.endswith("@0.1") and arm != "sw-ne@0.1":   # load(tif, resolution=0.1[, surface=...][, footprint=...])
        name = arm[:-4]
        surface, _, fp = name.partition("+")
        return Terrain._declared_dem(z, h, (0.0, 0.0), surface, footprint=FOOTPRINT if fp else None, source="site",
                                     max_cells=10**8, resolution=0.1), (every if surface == "any" else (surface,))
    name, _, box = arm.partition("/")
    if box == "hull":   # the footprint's set as before issue 36.3: the hull of the gradients within R
        from ompl_slip.ground import DemGround
        from ompl_slip.ground.base import Ground

        narrowed, DemGround._footprint_narrowed = DemGround._footprint_narrowed, Ground._footprint_narrowed
        try:
            return Terrain.from_heightmap(z, h, footprint=FOOTPRINT), every
        finally:
            DemGround._footprint_narrowed = narrowed
    if name == "any+fp":
        terrain = Terrain.from_heightmap(z, h, footprint=FOOTPRINT)
    else:
        terrain = Terrain.from_heightmap(z, h, surface=name)
    if box:
        terrain._ground_sets = terrain.slope_sets[:, :, None, :]   # one polar box per cell
    return terrain, (every if name.startswith("any") else (name,))


def over_on(result, dem_ground, surface: str) -> int:
    """Samples of the result's trajectory at risk >= 1 (or off the model's domain) on a surface
    of the site's posts."""
    from ompl_slip.terrain import raster
    p = result.problem
    traj = result.trajectory()
    travel = np.where(traj.v >= 0.0, traj.yaw, traj.yaw + math.pi)
    if p.terrain.footprint is not None:
        from ompl_slip.ground import DemGround

        g = DemGround(dem_ground.z, dem_ground.h, dem_ground.origin, surface)
        gx, gy = g.footprint_gradient_at(traj.x, traj.y, 0.5 * math.hypot(*p.terrain.footprint))
    else:
        gx, gy = dem_ground.gradient_at(traj.x, traj.y, surface)
    n = raster.normals_from_gradient(np.stack([gx, gy], -1))
    gamma, psi = raster.slope_and_heading(raster.slope_from_normals(n), raster.azimuth_from_normals(n), travel)
    ok = np.isfinite(gamma) & np.asarray(p.slip_model.in_domain(np.nan_to_num(gamma)))
    rs, rb = p.risk.risks(*p.slip_model.slip(np.where(ok, gamma, 0.0), psi, traj.omega, p.rover.mass))
    return int((~ok | (np.asarray(rs) >= 1.0) | (np.asarray(rb) >= 1.0)).sum())


def run_arm(arm: str, z: np.ndarray, start, goal, budget: float, seed: int, tif: Path | None = None) -> dict:
    from ompl_slip import Rover, plan
    from ompl_slip.ground import DemGround

    c0 = time.perf_counter()
    terrain, surfaces = arm_terrain(arm, z, tif)
    build = time.perf_counter() - c0
    c0 = time.perf_counter()
    result = plan(terrain, start, goal, "RRT", rover=Rover(mass=50.0), goal_tolerance=0.5, time_limit=budget,
                  seed=seed, optimize=budget)
    wall = time.perf_counter() - c0
    out = {"arm": arm, "seed": seed, "solved": bool(result.solved), "wall_s": wall, "build_s": build,
           "cell_size": terrain.cell_size, "cells": int(terrain.mask.sum()), "load": loadavg()[0]}
    bound = result.duration_lower_bound_s
    out["bound_s"] = bound
    if result.solved:
        ver = result.verify()
        posts = DemGround(z, SITE["post"], (0.0, 0.0))
        over = {s: over_on(result, posts, s) for s in surfaces}
        out.update(duration_s=result.duration, ratio=result.duration / bound, verified=bool(ver.passed),
                   max_rho=max(ver.max_rho_s, ver.max_rho_beta), over=over, surface=ver.surface)
    return out


def run_reference(arm: str, z: np.ndarray, start, goal, spacing: float) -> dict:
    """The lattice reference on the arm's terrain, safe on the arm's surfaces, verified."""
    from lattice_reference import plan_lattice

    from ompl_slip import Rover
    from ompl_slip.ground import DemGround
    from ompl_slip.planning.problem import Problem

    terrain, surfaces = arm_terrain(arm, z)
    posts = DemGround(z, SITE["post"], (0.0, 0.0))
    fns = [lambda x, y, s=s: posts.gradient_at(x, y, s) for s in surfaces]
    problem = Problem(terrain, start, goal, 0.5, rover=Rover(mass=50.0))
    c0 = time.perf_counter()
    states, controls, durations = plan_lattice(problem, fns, spacing=spacing)
    search = time.perf_counter() - c0
    ver = problem.verify(states, controls, durations, dt=0.01)
    traj = problem.trajectory(states, controls, durations, dt=0.01)
    over = {}
    for s in surfaces:
        gx, gy = posts.gradient_at(traj.x, traj.y, s)
        from lattice_reference import risk_at
        travel = np.where(traj.v >= 0.0, traj.yaw, traj.yaw + math.pi)
        rs, rb = risk_at([lambda x, y, s=s: posts.gradient_at(x, y, s)], problem, traj.x, traj.y, travel, traj.omega)
        over[s] = int(((rs >= 1.0) | (rb >= 1.0)).sum())
    return {"duration_s": float(np.sum(durations)), "verified": bool(ver.passed),
            "max_rho": max(ver.max_rho_s, ver.max_rho_beta), "goal_distance": ver.goal_distance,
            "over": over, "search_s": search, "spacing": spacing}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=float, nargs="+", default=[40.0],
                        help="the site's width [and height], m (default 40: square)")
    parser.add_argument("--margin", type=float, default=2.0,
                        help="start (margin, margin, 45 deg), goal (width - margin, height - margin), m")
    parser.add_argument("--site-seed", type=int, default=SITE["seed"], help="the height field's seed")
    parser.add_argument("--time", type=float, default=15.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1])
    parser.add_argument("--arms", nargs="*", default=list(ARMS), choices=ARMS)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--reference", nargs="*", default=None, choices=("sw-ne", "all"),
                        help="also the lattice reference paths: safe on sw-ne, on all three surfaces (default both)")
    parser.add_argument("--spacing", type=float, default=1.0, help="the reference lattice's spacing [m]")
    parser.add_argument("--subcells", type=int, default=None,
                        help="footprint sub-cells per R (ompl_slip.ground.footprint.SUBCELLS_PER_RADIUS)")
    parser.add_argument("--fp-cells", type=float, default=None,
                        help="a footprint's cells per R by default (ompl_slip.terrain.terrain.FOOTPRINT_CELLS_PER_RADIUS)")
    args = parser.parse_args(argv)
    if args.fp_cells is not None:
        from ompl_slip.terrain import terrain as terrain_module

        terrain_module.FOOTPRINT_CELLS_PER_RADIUS = args.fp_cells
    if args.subcells is not None:
        from ompl_slip.ground import footprint

        footprint.SUBCELLS_PER_RADIUS = args.subcells
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    info = machine()
    print_machine(info)
    width, height = args.size[0], (args.size[1] if len(args.size) > 1 else None)
    z = site_heights(width, height, args.site_seed)
    m = args.margin
    start, goal = (m, m, math.pi / 4), (width - m, (width if height is None else height) - m)
    tmp = tempfile.TemporaryDirectory()
    tif = write_geotiff(Path(tmp.name) / "site.tif", z) if any(a.startswith("tif:") for a in args.arms) else None
    rows, runs = [], []
    refs = {}
    if args.reference is not None:
        args.reference = [("sw-ne", "sw-ne") if r == "sw-ne" else ("all three", "any")
                          for r in (args.reference or ["sw-ne", "all"])]
        for name, arm in args.reference:
            refs[name] = r = run_reference(arm, z, start, goal, args.spacing)
            print({"reference": name, **r}, flush=True)
    for arm in args.arms:
        for seed in args.seeds:
            r = run_arm(arm, z, start, goal, args.time, seed, tif)
            runs.append(r)
            print(r, flush=True)
            over = ", ".join(f"{k} {v}" for k, v in r.get("over", {}).items())
            rows.append([arm, f"{r['cell_size']:g}", f"{r['build_s']:.1f}", str(seed), f"{r['bound_s']:.1f}",
                         f"{r.get('duration_s', math.nan):.1f}",
                         f"{r.get('ratio', math.nan):.3f}", str(r.get("verified", False)),
                         f"{r.get('max_rho', math.nan):.3f}", over, f"{r['load']:.1f}"])
    print()
    print(table(["arm", "cells m", "build s", "seed", "bound s", "duration s", "ratio", "verified", "max rho", "samples >= 1", "load"], rows))
    for name, r in refs.items():
        print(f"reference safe on {name}: {r['duration_s']:.1f} s, verified {r['verified']}, max rho "
              f"{r['max_rho']:.3f}, samples >= 1: {r['over']}, search {r['search_s']:.0f} s")
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in loadavg())}")
    if args.json:
        write_json("bench_ground", args.json, {"machine": info, "args": vars(args) | {"json": str(args.json)},
                                               "runs": runs, "references": refs})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
