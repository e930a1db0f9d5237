"""A lower bound on the duration of any safe path, and an admissible cost-to-go field.

:func:`lower_bound` returns, for a terrain, rover, slip and risk models, a start and a goal disc,
a number of seconds that **no** safe motion of the rover can beat, whatever the planner, the
controls or the path. Pure numpy/scipy; nothing here imports OMPL.

What "safe" means here
----------------------
A motion is a Lipschitz path p(t) in the plane over [0, T] from the start to a point of the
goal disc. Its velocity p'(t) is the rover's velocity over the ground: with the ideal motion
model (the planner's default) that is v u(θ), v the commanded speed and θ the direction of
travel (the yaw, or yaw + π when reversing). It is safe when at (almost) every instant the cell
under p(t) has ground, its slope lies in the slip model's domain and ρ(R_s) < 1, ρ(R_β) < 1 at
speed v and heading θ (Eqs. 3-4, 11-13), as :class:`ompl_slip.safety.riskmap.RiskMap` evaluates them.
Everything else about the rover (its yaw rate, the time it takes to turn, the control durations,
the planner's propagation step) is left free: relaxing a constraint can only lower the minimum,
so what follows bounds the real rover from below.

The ground of a cell
--------------------
Safety is judged as the checker judges it (:mod:`ompl_slip.ground`): in cell c the rover may be
on any ground of the cell's set, slopes in [γ_lo, γ_hi] and uphill azimuths in [az_lo, az_hi]
(:attr:`Terrain.slope_sets`), and a velocity is safe there when it is safe for all of them. The
checker bounds the set part by part (:attr:`Terrain.ground_sets`: a polar box per part, every
ground of the cell in one of them), so a velocity it accepts is safe for every plane of every
part's box; in particular for the set's steepest slope γ_hi (the largest of the parts') at the
centre azimuth (az_lo + az_hi) / 2 of the part it comes from. So the velocity set of that one
plane contains the cell's safe velocities: that plane is what the polygons below are built from. So the bound holds for every path the checker can accept (and the
package returns), the paths safe on every ground the definition allows. (A path safe only on one
particular surface consistent with a crease cell, and unsafe on another, is not a safe path here.)

The velocity set of a cell
--------------------------
In cell c the safe velocities are V_c = {v u(θ): 0 <= v < v_c(θ)}, v_c(θ) the top safe speed at
heading θ (at most the rover's max speed; empty for cells without ground, off the model's domain
or where nothing is safe: obstacles). Headings are measured as δ from the cell's uphill azimuth;
on each branch of Table 1 (climbing |δ| <= π/2 with ψ = |δ|, descending with ψ = π - |δ|) the
safe speed is min(ω_s(ψ), ω_β(ψ)) r with ω_s non-decreasing and ω_β non-increasing in ψ
(:func:`ompl_slip.safety.riskmap.heading_omega_limits`). So over a sector [ψ_a, ψ_b] of one branch,
v_c <= r min(ω_s(ψ_b), ω_β(ψ_a)) =: R: the sector of velocities lies inside the circular sector
of radius R, which lies inside the triangle (0, R' u(δ_a), R' u(δ_b)) with R' = R / cos(Δ/2)
(Δ = δ_b - δ_a; the chord between the two far corners touches the circle). The sectors tile the
headings (``sectors_per_quarter`` per quarter turn, aligned with δ = 0, ±π/2, π where the branch
changes), so V_c lies inside K_c, the convex hull of 0 and those corner points. K_c is convex, so
it also contains every *average* velocity a rover can reach by switching between headings
(zig-zagging up a ramp): the bound allows zig-zags, as it must.

With the slip motion model the velocity over the ground is v (1 - s) along θ plus
|v (1 - s) tan β| across it; on safe states s > -s_low and |β| < β_lim, so each sector's ground
velocities lie within β_lim of the sector in direction and within R (1 + s_low) / cos β_lim in
magnitude; K_c is built from those enlarged sectors.

The slip the model gives (``slip_margin``)
------------------------------------------
Any safe slip includes s = -s_low, faster than commanded, even on a climb, where the model's own
slip slows the rover. For a rover whose slip *is* the model's (a truth world: its soil's model,
realised with noise), ``slip_margin`` = (d_s, d_β) bounds it instead: at every step the realised
slip ratio is at least the model's minus d_s and the realised slip angle at most β_lim + d_β in
magnitude. On a climbing sector k of a cell (ψ in [ψ_a, ψ_b] from the fall line, commanded wheel
speed ω <= W, the sector's bound above) the model's slip is s = A cos ψ tanh(a3 ω) + a5 with
A >= 0 at least the amplitude A_lo of the cell's least steep ground (A = a1 tan(a2 γ) exp(-a4 k_m)
grows with γ when a1 a2 > 0), so the ground speed along the travel direction is

    r ω (1 - s + d_s) <= r ω (1 - a5 + d_s - c tanh(a3 ω)),   c = A_lo cos ψ_b,

which grows with ω while 1 - a5 + d_s - c (tanh x + x sech² x) > 0 (x = a3 ω; the bracket is at
most 1.2 for x >= 0): then it is at most r W (1 - a5 + d_s - c tanh(a3 W)). Elsewhere, and never
above it, the factor is that of any safe slip, 1 + s_low + d_s (descending sectors always). The
slip angle's lateral velocity |v (1 - s) tan β| points to the downhill side (Eqs. 1-2 as the
propagators implement them), so the velocity turns from the travel direction only away from the
uphill direction, by at most β_lim + d_β, and its magnitude grows by at most 1 / cos(β_lim + d_β).
Both need the cell's fall line: where the ground set is one sloping plane's (one azimuth, least
slope > 0) the polygon is built so; elsewhere (flat cells, creases, rough cells) no slip is
credited (A_lo = 0) and the turn goes either way. A group of cells takes the smallest A_lo of its
members and the symmetric turn if any member needs it. The certificates are unchanged.

With noise of standard deviation σ per step (the truth world's model error), d = z σ holds at
every step of a drive of N steps except with probability at most N Φ(-z) (a union bound over
the steps; z = 4.5: 3.4e-6 per step).

Speed and slip together. On a climbing sector of a cell whose ground set is one sloping plane's
(any slope in [γ_lo, γ_hi], one azimuth) the bound above takes the sector's fastest speed with
its least slip and the largest turn. :func:`_model_slip_pieces` bounds them together instead: on
each of ``OMEGA_BINS`` bins [ω_lo, ω_hi] of the sector's wheel speeds the slip ratio is at least
s_lo = a5 + A_lo cos ψ_b tanh(a3 ω_lo), the slip angle's magnitude at least β_lo = |B_lo| sin ψ_a
tanh(|b3| ω_lo) + |b5| (when b5 has the sign of the varying term, as in Table 2; else that less
|b5|, at least 0) and at most β_hi = min(β_lim, |B_hi| sin ψ_b tanh(|b3| ω_hi) + |b5|) (B_lo, B_hi
the amplitudes of the least and the steepest ground). So a velocity of the bin points within
[ψ_a + β_lo - d_β, ψ_b + β_hi + d_β] of uphill (the slip angle turns it away from uphill by
exactly |β|: r ω (1 - s) along the body, |r ω (1 - s) tan β| across it) and is at most
r ω_hi (min(1 + s_low, 1 - s_lo) + d_s) / cos(β_hi + d_β) long; each direction piece of the
polygon takes the largest length of the bins that can point into it. Level cells (every ground
flat) have s = a5 and β = b5 at every speed: 1 - a5 + d_s and a turn of |b5| + d_β either way.

The slip ratio's noise averages (``drive``'s true-soil bound, :func:`slip_noise_allowance`).
The truth world holds each step's realised slip over the step, and the slip ratio scales the
whole ground velocity (both parts are proportional to 1 - s): the velocity with slip s0 - σ ε
is λ = 1 + σ ε / (1 - s0) times the one with the model's s0. So with the bound φ of
``slip_margin`` = (0, d_β) (a certificate: φ falls at rate at most 1 along the velocities with
the model's slip ratio), φ falls at rate at most λ_i in step i, and φ(start) <= T + Σ (λ_i - 1)
dt_i. The sum is Σ c_i ε_i with c_i = σ dt_i / (1 - s0_i), fixed before step i's noise is drawn
(the rover chooses its controls from what it saw), |c_i| <= σ dt_i / (1 - s_up) on a safe step
(s0 < s_up), the ε_i independent standard normals. Stopped at the first step that starts after
φ(start), Σ c_i² <= V = (σ / (1 - s_up))² h (φ(start) + h) (steps of at most h s), and
exp(θ M_n - θ² Σ_{i<=n} c_i² / 2) is a martingale: by Ville's inequality (θ = a / V) a drive
ends before φ(start) - a with probability at most exp(-a² / (2 V)); a = z √V with z = 4.5 is
4.0e-5 for the whole drive (and a step with s0 - σ ε > 1, which the world clips, has
probability Φ(-(1 - s_up) / σ), below 1e-300 at σ = 0.01). The slip angle's noise stays a
margin at every step.

The certificate (why the number is a bound)
-------------------------------------------
Let φ be continuous and piecewise linear on a triangulation where every triangle T lies in one
raster cell c(T) (two triangles per cell, split along the diagonal from the lower-left corner),
with

(1) h_c(T)(-∇φ_T) <= 1 on every triangle of a cell a safe path can reach, where h_K(q) = max_{w in K} q·w
    is the support function (the fastest rate at which any safe velocity can make φ fall), and
(2) φ <= 0 on the part of the goal disc that lies in traversable cells.

Then every safe path takes at least φ(start) seconds. Proof: φ is Lipschitz, so f(t) = φ(p(t))
is absolutely continuous and f(T) - f(0) = ∫ f'(t) dt. At almost every t, p(t) lies inside a
triangle (f' = ∇φ_T · p'), or moves along an edge (f' is the same for both triangles of the
edge, so take the one in the cell that owns the point), or stays at a vertex (f' = 0). The point
is in a traversable cell c (the path is safe) and p'(t) is in V_c ⊆ K_c, so
f'(t) >= -h_c(-∇φ_T) >= -1 by (1). Hence f(0) - f(T) <= T, and f(T) <= 0 by (2), so
T >= φ(start). The same argument from any point (x, y) shows φ(x, y) is a lower bound on the
time from there to the goal: an admissible cost-to-go (and a consistent one, by (1)). The
argument only uses that φ is Lipschitz and that along any safe velocity in cell c it falls at
rate at most 1, which is what (1) says on a triangle, and what the two smooth kinds below
satisfy directly.

Neither condition depends on how φ was found, and three kinds of φ are used; the bound is the
largest of their values at the start (the maximum of two such functions satisfies (1) and (2)
too, at almost every instant the derivative along the path is that of one of them):

- **Raster.** A Dijkstra search over the raster's vertices (16-connected; each move costs its
  length divided by the radius of K_c in its direction, over the cells it crosses in proportion;
  along a cell side the slower of the two cells) from value 0 on the vertices of every
  traversable cell that touches the goal disc, which gives (2). A raster of more than
  ``search_cells`` cells is searched over square blocks of cells instead, each block as fast
  in each direction as its fastest reachable cell, and the result interpolated on the blocks'
  triangles; each cell's two triangles lie inside one block triangle (the blocks split along
  the same diagonal), so the field is still piecewise linear on the cells' triangles, and the
  check below is made on those, cell by cell: the search's cost falls with the block's area
  while the certificate loses nothing of its rigour. A graph search bends round the
  grid, so (1) is then *checked* on every triangle: λ_T = h_c(T)(-∇φ_T) exactly (the support
  function of K_c is a maximum over its corners). The field used is ψ(φ) with
  ψ(s) = ∫_0^s dσ / Λ(σ), Λ(σ) = max(1, λ_T over the triangles whose values span σ): on each
  triangle ψ' <= 1 / λ_T, so ψ(φ) satisfies (1), and ψ(0) = 0 keeps (2). Violations cost only
  at the levels where they occur; ``scale`` reports φ(start) / ψ(φ(start)).
- **Slabs.** For a unit direction e, let R(σ) be the largest h_c(e) over the reachable cells
  that meet the line e·p = σ (in bins of h/2, a cell counted in every bin its square meets; any
  upper bound on h_c(e) will do, and a tabulated one within 0.15 % is used), and
  b = e·goal - tolerance. Then φ_e(p) = max(0, ∫_{e·p}^{b} dσ / R(σ)) satisfies (1) (-∇φ_e is
  e / R, so h_c(-∇φ_e) = h_c(e) / R <= 1) and (2) (e·p >= b on the disc). Any route must
  cross every level between the start's and the goal's: on slope15 with e uphill this is
  exactly the analytic bound, flat parts at top speed and the ramp at the best rate of climb
  max_ψ v(ψ) cos ψ. ``slab_directions`` directions within ±45° of the start-to-goal line.
- **Straight line**: (|p - goal| - tolerance) / max speed.

Under declared input errors the checker's risk is the larger of the exact one and the moment
bound (:mod:`ompl_slip.safety.uncertainty`); each sector's radius is then also at most the moment
bound's speed limit over the sector, a convex minorant of the checker's kernel bisected per
sector (:func:`ompl_slip.safety.uncertainty.moment_speed_limits`, proof in docs/lower_bound.md,
"Under input errors"), so K_c still contains every velocity the checker accepts in cell c.

Unreachable goals: the bound is inf when no traversable cell touching the goal disc is
8-connected to the start's cell through traversable cells (any continuous path passes from cell
to cell through shared edges or corners), or when the start's cell is not traversable (no safe
path starts there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, sparse, spatial
from scipy.sparse import csgraph

from ompl_slip.errors import ParameterError
from ompl_slip.formatting import coord
from ompl_slip.models.risk import RiskModel
from ompl_slip.safety.risk_table import slip_amplitudes
from ompl_slip.safety.riskmap import checked_models, heading_omega_limits, risk_limits
from ompl_slip.motion.rover import Rover
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.tolerances import TOL
from ompl_slip.motion.trajectory import MOTION_MODELS as MOTIONS
from ompl_slip.safety.uncertainty import (SPEED_REDUCE, as_uncertainty, cell_moments, moment_speed_limits,
                                          speed_limit_inputs, uncertain_inputs)
from ompl_slip.validation import check_finite, check_int_at_least, check_positive

__all__ = ["LowerBound", "ground_speeds", "lower_bound", "slip_noise_allowance", "speed_polygon"]

#: Default number of heading sectors per quarter turn of the speed polygons (3.75 deg each: the
#: polygon lies at most 1/cos(1.875 deg) - 1 = 0.05 % outside the true speed polar's sectors).
DEFAULT_SECTORS = 96
#: Default number of slab certificates (directions within 45 deg of the start-to-goal line).
DEFAULT_SLAB_DIRECTIONS = 7
#: Default most cells of the raster search's grid (2^18: a 512 x 512 raster is searched cell by
#: cell; a 3.4 M-cell site over blocks of 4 x 4 cells).
DEFAULT_SEARCH_CELLS = 1 << 18
# Bounds kept per terrain (``Terrain.cache("lower_bounds")``: they go when it goes, and go with
# its pickles to a fresh worker), the least recently used dropped first.
_CACHE_SIZE = 4
# Floats per block of the chunked polygon computations.
_CHUNK = 1 << 21
# Direction bins of the slabs' tabulated upper bound on a polygon's support function (the
# bound exceeds the support by at most r_max * 2π / 4096 = 0.15 % of the polygon's radius).
_UPPER_BINS = 4096

_HALF_PI = 0.5 * math.pi
# Lattice moves of the Dijkstra search (16-connected): (di, dj) in rows (y) and columns (x).
_MOVES = ((0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1),
          (1, 2), (2, 1), (2, -1), (1, -2), (-1, -2), (-2, -1), (-2, 1), (-1, 2))


# --------------------------------------------------------------------------------------------
# The speed polygon of a cell
# --------------------------------------------------------------------------------------------


def speed_polygon(A: Any, B: Any, *, rover: Rover, slip_model: SlipModel, risk: RiskModel,
                  sectors_per_quarter: int = DEFAULT_SECTORS, motion: str = "ideal",
                  speed_inputs: Any = None, uncertainty: Any = None,
                  slip_margin: tuple[float, float] | None = None, A_least: Any = None,
                  downhill: Any = None, B_least: Any = None,
                  B_most: Any = None, flat: Any = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Corner points of a convex polygon K containing every safe velocity of a cell.

    Parameters
    ----------
    A, B : (n,) array
        Slip amplitudes of the cells' slopes (:func:`ompl_slip.safety.risk_table.slip_amplitudes`).
    rover, slip_model, risk
        The rover's wheel radius and max speed, the models' constants.
    sectors_per_quarter : int
        Heading sectors per quarter turn (module docstring).
    motion : {"ideal", "slip"}
    speed_inputs : (n, 7) array, optional
        Under declared input errors (``uncertainty``, ideal motion): each cell's
        :func:`ompl_slip.safety.uncertainty.speed_limit_inputs`; every sector's radius is then also at
        most the moment bound's speed limit (:func:`ompl_slip.safety.uncertainty.moment_speed_limits`).
    uncertainty : InputUncertainty, optional
    slip_margin : (float, float), optional
        With ``motion="slip"``: the rover's slip is the slip model's own within these margins
        (slip ratio, slip angle in rad) rather than any safe slip (:func:`_slip_factors`).
    A_least : (n,) array, optional
        With ``slip_margin``: slip-ratio amplitudes of the cells' least steep ground, which
        slips least on a climb (default ``A``).
    downhill : (n,) bool array, optional
        With ``slip_margin``: the cells whose fall line is known exactly (a sloping set of one
        azimuth), where the slip angle turns the velocity only downhill (default all).
    B_least : (n,) array, optional
        With ``slip_margin``: slip-angle amplitudes |B| of the cells' least steep ground, whose
        slip angle turns a climb's velocity least (default 0: no turn credited). The climbing
        sectors of the ``downhill`` cells are then bounded speed and slip together
        (:func:`_model_slip_pieces`).
    B_most : (n,) array, optional
        With ``slip_margin``: the largest |B| of the cells' ground (its steepest plane), which
        turns a climb's velocity most (default: the turn up to beta_lim).
    flat : (n,) bool array, optional
        With ``slip_margin``: the cells whose every ground is level, where the model's slip is
        its standstill value (s = a5, β = b5) at every speed and heading (default none).

    Returns
    -------
    angles : (m,) array, rad
        Directions δ of the corner points, counter-clockwise from the uphill azimuth; m = 4 x
        ``sectors_per_quarter``.
    radii : (n, m) array, m/s
        Distance of each corner from the origin; K is the convex hull of 0 and the corners.
        All 0 when standstill is unsafe (nothing is).
    """
    n_q = check_int_at_least("sectors_per_quarter", sectors_per_quarter, 1)
    if motion not in MOTIONS:
        raise ParameterError(f"motion must be one of {', '.join(MOTIONS)}, got {motion!r}")
    limits = risk_limits(slip_model, risk)
    A = np.asarray(A, dtype=float).reshape(-1)
    B = np.asarray(B, dtype=float).reshape(-1)
    m = 4 * n_q
    width = 2.0 * math.pi / m
    edges = np.linspace(0.0, _HALF_PI, n_q + 1)                    # sector ends in ψ
    r = rover.wheel_radius
    omega_max = rover.max_speed / r
    if not limits.standstill_safe:
        return -math.pi + width * np.arange(m), np.zeros((A.size, m))
    w_s, w_b = heading_omega_limits(A, B, edges, omega_max, limits)    # (n, 2, n_q + 1)
    # climbing sector k: ψ in [edges[k], edges[k+1]]; descending the same ψ range
    R = r * np.minimum(w_s[..., 1:], w_b[..., :-1])                 # (n, 2, n_q)
    if speed_inputs is not None and motion == "ideal":              # the moment bound's limits too
        lo_e, hi_e = edges[:-1], edges[1:]
        w_u = [moment_speed_limits(speed_inputs, c0, c1, np.sin(lo_e), np.sin(hi_e), omega_max, uncertainty,
                                   slip_model, risk) for c0, c1 in ((np.cos(hi_e), np.cos(lo_e)),
                                                                    (-np.cos(lo_e), -np.cos(hi_e)))]
        R = np.minimum(R, r * np.stack(w_u, axis=1))
    # sectors by δ in [0, π]: climbing δ = ψ (k = 0..n_q-1), descending δ = π - ψ (reversed)
    half = np.concatenate([R[:, 0, :], R[:, 1, ::-1]], axis=1)      # (n, 2 n_q), δ ascending
    sectors = np.concatenate([half[:, ::-1], half], axis=1)         # δ in [-π, π], (n, m)
    angle = width                                                   # angular width of a piece
    if motion == "slip":
        turn = limits.beta_lim
        if slip_margin is None:
            scale = 1.0 + limits.s_low                              # any safe slip: s > -s_low
        else:
            d_s, d_beta = (check_finite("slip_margin", v) for v in slip_margin)
            if d_s < 0.0 or d_beta < 0.0 or d_beta >= _HALF_PI - turn:
                raise ParameterError(f"slip_margin must be two margins >= 0 (slip ratio, slip angle in rad, "
                                     f"below {_HALF_PI - turn:.3f} rad), got {slip_margin!r}")
            least = A if A_least is None else np.asarray(A_least, dtype=float).reshape(-1)
            climb = _slip_factors(least, R[:, 0, :] / r, edges, limits, d_s)   # (n, n_q)
            down = np.full_like(climb, 1.0 + limits.s_low + d_s)
            half = np.concatenate([climb, down[:, ::-1]], axis=1)
            scale = np.concatenate([half[:, ::-1], half], axis=1)   # per sector, as ``sectors``
            turn += d_beta
        # level ground: s = a5, β = b5 exactly (A = B = 0), the turn either way
        level = (np.zeros(A.size, bool) if flat is None or slip_margin is None
                 else np.asarray(flat, bool).reshape(-1))
        if level.any():
            scale = np.where(level[:, None], min(1.0 - limits.a5 + d_s, 1.0 + limits.s_low + d_s), scale)
        turns = np.where(level, abs(limits.b5) + (d_beta if slip_margin is not None else 0.0), turn)
        sectors = sectors * scale
        reach = int(math.ceil(turn / width))
        reaches = np.ceil(turns / width)[:, None]
        # a sector's velocities turn by up to the slip angle: either way for any safe slip; with
        # the model's slip only downhill (Eqs. 1-2: the lateral slip |v (1 - s) tan β| is towards
        # the fall line's downhill side), away from δ = 0 on each side (a superset where the
        # roll crosses δ = 0 or π)
        grown = sectors.copy()
        left = np.arange(m) >= m // 2                                # δ >= 0
        one_sided = (np.zeros(A.size, bool) if slip_margin is None else np.ones(A.size, bool)
                     if downhill is None else np.asarray(downhill, bool).reshape(-1))[:, None]
        if slip_margin is not None:
            # the downhill cells' climbing sectors are bounded speed and slip together below:
            # only their descending sectors go through the rolls
            climbing = np.zeros(m, bool)
            climbing[m // 2 - n_q:m // 2 + n_q] = True
            sectors = np.where(one_sided & climbing, 0.0, sectors)
            grown = sectors.copy()
        for k in range(1, reach + 1):
            up, down = np.roll(sectors, k, axis=1), np.roll(sectors, -k, axis=1)
            rolled = np.where(one_sided, np.where(left, up, down), np.maximum(up, down))
            grown = np.maximum(grown, np.where(k <= reaches, rolled, 0.0))
        sectors = grown / (np.cos(turns)[:, None] if level.any() else math.cos(turn))
        if slip_margin is not None:
            B_lo = np.zeros(A.size) if B_least is None else np.asarray(B_least, dtype=float).reshape(-1)
            B_hi = np.full(A.size, np.inf) if B_most is None else np.asarray(B_most, dtype=float).reshape(-1)
            joint = _model_slip_pieces(least, B_lo, B_hi, R[:, 0, :] / r, limits, d_s, d_beta, r, width,
                                       math.copysign(1.0, slip_model.b[0] * slip_model.b[1]))
            joint = np.where(one_sided, joint, 0.0)               # (n, n_q + extra), δ >= 0
            half_m = m // 2
            k = joint.shape[1]
            sectors[:, half_m:half_m + k] = np.maximum(sectors[:, half_m:half_m + k], joint)
            sectors[:, half_m - k:half_m] = np.maximum(sectors[:, half_m - k:half_m], joint[:, ::-1])
    # piece k spans [-π + k w, -π + (k+1) w]; its outer triangle's corners have radius R/cos(w/2)
    corner = sectors / math.cos(0.5 * angle)
    radii = np.maximum(corner, np.roll(corner, 1, axis=1))          # corner k at -π + k w
    return -math.pi + width * np.arange(m), radii


#: Wheel-speed bins of each climbing sector in :func:`_model_slip_pieces` (the ground speed's bound
#: over a bin [W j / J, W (j + 1) / J] is at most r W c a3 / J above its true top: 0.1 % at J = 32).
OMEGA_BINS = 32


def _model_slip_pieces(A_lo, B_lo, B_hi, W, limits, d_s: float, d_beta: float, r: float, width: float,
                       sign_b: float, bins: int = OMEGA_BINS):
    """The largest ground speed in each direction piece of a downhill cell's climbing side, speed
    and slip taken together (module docstring, "The slip the model gives").

    Climbing sector k holds the headings ψ in [k w, (k + 1) w] from uphill (``width`` w), wheel
    speeds ω in [0, W[:, k]]. On a bin [ω_lo, ω_hi] of them the model's slip is at least
    s_lo = a5 + A_lo cos((k + 1) w) tanh(a3 ω_lo) (A >= A_lo >= 0, a3 > 0; else A_lo is taken as
    0) and the slip angle's magnitude |β| = |B sin ψ tanh(b3 ω) + b5| at least
    β_lo = m + |b5| (the two terms of one sign; else max(0, m - |b5|)), m = B_lo sin(k w)
    tanh(|b3| ω_lo). The realised slip is within ``d_s``, ``d_beta`` of the model's, and the
    velocity over the ground is r ω (1 - s) along the body turned away from uphill by
    τ = |β| <= β_lim + d_beta, of magnitude r ω (1 - s) / cos τ: so its direction lies in
    [k w + max(0, β_lo - d_beta), (k + 1) w + β_hi + d_beta] (β_hi the bin's largest |β|, at most
    β_lim), its part along the body is at most r ω_hi (min(1 + s_low, 1 - s_lo) + d_s) (each
    factor bounded by its bin's end; 0 where 1 - s_lo + d_s < 0: the rover does not move back)
    and its length that over cos τ, τ <= min(β_hi + d_beta, (p + 1 - k) w) for a velocity in piece
    p. Every piece [p w, (p + 1) w] that range meets takes the largest such length.

    Returns (n, n_q + extra) magnitudes, m/s, piece p covering δ in [p w, (p + 1) w]."""
    W = np.asarray(W, dtype=float)
    n, n_q = W.shape
    tau_hi = limits.beta_lim + d_beta
    extra = 1 + int(math.floor(tau_hi / width))
    out = np.zeros((n, n_q + extra))
    k = np.arange(n_q)
    lo_edge, hi_edge = k * width, (k + 1) * width
    c = (np.maximum(np.asarray(A_lo, dtype=float), 0.0)[:, None] * np.cos(hi_edge)[None, :]
         if limits.a3 > 0.0 else np.zeros((n, n_q)))
    mag = np.abs(np.asarray(B_lo, dtype=float))[:, None] * np.sin(lo_edge)[None, :]
    mag_hi = np.abs(np.asarray(B_hi, dtype=float))[:, None] * np.sin(hi_edge)[None, :]
    same = sign_b * math.copysign(1.0, limits.b3) * limits.b5 >= 0.0
    base, cap = 1.0 - limits.a5 + d_s, 1.0 + limits.s_low + d_s
    for j in range(bins):
        w_lo, w_hi = W * (j / bins), W * ((j + 1) / bins)
        with np.errstate(invalid="ignore"):                      # inf |B|: no turn bound but beta_lim
            top = np.minimum(limits.beta_lim, mag_hi * np.tanh(abs(limits.b3) * w_hi) + abs(limits.b5))
        turn = np.where(np.isfinite(top), top, limits.beta_lim) + d_beta
        along = r * w_hi * np.clip(base - c * np.tanh(limits.a3 * w_lo), 0.0, cap)   # the body's part
        m_lo = mag * np.tanh(abs(limits.b3) * w_lo)
        beta_lo = m_lo + abs(limits.b5) if same else np.maximum(0.0, m_lo - abs(limits.b5))
        tau_lo = np.clip(beta_lo - d_beta, 0.0, turn)
        first = np.floor(tau_lo / width * (1.0 - 1e-12)).astype(int)     # pieces k + first ..
        last = 1 + np.floor(turn / width * (1.0 + 1e-12)).astype(int)     # .. k + last
        for off in range(extra + 1):
            # a velocity pointing into piece k + off is turned by tau <= min(turn, (off + 1) w) from
            # the body (at least k w from uphill), so it is along / cos(tau) long at most
            speed = along / np.cos(np.minimum(turn, (off + 1) * width))
            np.maximum(out[:, off:off + n_q], np.where((off >= first) & (off <= last), speed, 0.0),
                       out=out[:, off:off + n_q])
    return out


#: max over x >= 0 of d/dx (x tanh x) = tanh x + x sech^2 x (1.1997 at x = 1.1997; rounded up).
_XTANH_SLOPE = 1.2


def _slip_factors(A, W, edges, limits, margin: float):
    """Upper bounds on the ground speed's ratio to the commanded speed bound, 1 - s, over each
    climbing sector (module docstring, "The slip the model gives").

    On a climb at heading ψ from the fall line the model's slip is s = A cos ψ tanh(a3 ω) + a5
    (A >= 0: the amplitude of the cell's least steep ground ``A``), the realised one at least
    s - ``margin``. Over sector k (ψ in [edges[k], edges[k+1]], wheel speeds up to ``W[:, k]``,
    rad/s) the ground speed r ω (1 - s) is at most r W (1 - a5 + margin - c tanh(a3 W)), c = A
    cos(edges[k+1]), when it grows with ω: d/dω = 1 - a5 + margin - c d/dx (x tanh x) > 0 for
    c x_max < 1 - a5 + margin (:data:`_XTANH_SLOPE`). Elsewhere, and never above it, the bound of
    any safe slip, 1 + s_low + margin. (n, n_q) factors."""
    A = np.maximum(np.asarray(A, dtype=float), 0.0)[:, None]
    c = A * np.cos(edges[1:])[None, :]
    base = 1.0 - limits.a5 + margin
    model = base - c * np.tanh(limits.a3 * W)
    cap = 1.0 + limits.s_low + margin
    return np.where(_XTANH_SLOPE * c < base, np.minimum(model, cap), cap)


# --------------------------------------------------------------------------------------------
# The bound
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LowerBound:
    """The result of :func:`lower_bound` (see the module docstring for why it is a bound).

    Attributes
    ----------
    seconds : float, s
        No safe path from the start to the goal disc takes less time; inf if none exists.
    field : (ny + 1, nx + 1) array, s
        The raster certificate at the raster's vertices (vertex (i, j) at x0 + j h, y0 + i h):
        a lower bound on the time from each to the goal; inf where the goal cannot be reached.
    scale : float, 1
        What the raster search's value at the start was divided by to become a certificate
        (>= 1; 1.0 when the start is in the goal disc or nothing is reachable).
    method : str
        Which certificate gave ``seconds``: ``"raster"``, ``"slab"``, ``"straight"`` (the
        straight-line distance at max speed), ``"goal"`` (start inside the goal disc) or
        ``"unreachable"``.
    start, goal : (x, y), m
    goal_tolerance : float, m
    max_speed : float, m/s
        The fastest ground speed of any safe velocity (the rover's top speed with the ideal
        motion; with the slip motion that enlarged by the fastest safe slip and turn).
    terrain : Terrain
    reachable : (ny, nx) bool array
        Traversable cells 8-connected to the start's cell (where a safe path can go).
    search_block : int
        Side, in cells, of the blocks the raster search ran over (1: the cells themselves).
    """

    seconds: float
    field: NDArray[np.float64]
    scale: float
    method: str
    start: tuple[float, float]
    goal: tuple[float, float]
    goal_tolerance: float
    max_speed: float
    terrain: Terrain
    reachable: NDArray[np.bool_]
    search_block: int = 1
    _phi: "NDArray[np.float64] | None" = dataclass_field(default=None, repr=False)
    _levels: tuple = dataclass_field(default=(np.zeros(2), 1.0), repr=False)
    _slabs: tuple = dataclass_field(default=(), repr=False)

    def cost_to_go(self, x: float, y: float) -> float:
        """Lower bound on the time from (x, y) to the goal disc, s; O(1) (a few table lookups).

        The largest of the certificates (raster, slabs, straight line) at the point: admissible
        (never above the fastest safe path's time from there) and consistent. inf off the
        terrain, outside the cells a safe path from the start can reach, and when the goal
        cannot be reached.
        """
        i, j = self.terrain.cell_index(x, y)
        if i < 0 or not self.reachable[i, j] or self.seconds == math.inf:
            return math.inf
        dist = math.hypot(x - self.goal[0], y - self.goal[1]) - self.goal_tolerance
        if dist <= 0.0:
            return 0.0
        best = dist / self.max_speed
        if self._phi is not None:
            best = max(best, _levels_at(_pl(self._phi, self.terrain, x, y), *self._levels))
        for ex, ey, target, width, table in self._slabs:
            best = max(best, _table_at(target - (ex * x + ey * y), table, width))
        return float(best)

    def ratio(self, duration: float) -> float:
        """``duration / seconds``: how far a path's duration is from the bound (>= 1 for any
        safe path; NaN when the bound is 0 or inf)."""
        if not (0.0 < self.seconds < math.inf):
            return math.nan
        return float(duration) / self.seconds


def slip_noise_allowance(seconds: float, step: float, sd: float, s_up: float, z: float) -> float:
    """What the slip ratio's noise can take off a bound over a whole drive, s (module docstring,
    "The slip ratio's noise averages").

    Parameters
    ----------
    seconds : float, s
        The bound for the model's own slip ratio (``slip_margin`` (0, d_beta)).
    step : float, s
        The longest step the slip is held over (the drive's ``step_size``).
    sd : float, 1
        Standard deviation of the slip ratio's noise per step.
    s_up : float, 1
        The largest safe slip ratio (:attr:`RiskLimits.s_up`).
    z : float
        Standard deviations: a drive ends before ``seconds`` less the allowance with probability
        at most exp(-z² / 2).

    Returns
    -------
    float, s
        z σ / (1 - s_up) √(step (seconds + step)); 0 for a bound of 0 or inf (inf stays inf).
    """
    for name, value in (("step", step), ("sd", sd), ("z", z)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ParameterError(f"{name} must be a finite number >= 0, got {value!r}")
    if not (0.0 < seconds < math.inf):
        return 0.0
    return z * sd / (1.0 - s_up) * math.sqrt(step * (seconds + step))


def _table_at(value: float, table, width: float) -> float:
    """The piecewise-linear function with values ``table`` at 0, width, 2 width, ... at
    ``value`` (0 below 0, the last entry beyond the end, inf from an inf entry on)."""
    if not value > 0.0:
        return 0.0 if value == value else math.inf
    k = value / width
    k0 = int(k) if k < table.size - 1 else table.size - 1
    lo = float(table[k0])
    if k0 == table.size - 1 or lo == math.inf:
        return lo
    hi = float(table[k0 + 1])
    if hi == math.inf:
        return lo if k == k0 else math.inf
    return lo + (k - k0) * (hi - lo)


def _levels_at(value: float, table, width: float) -> float:
    """ψ(value) of the level scaling (:func:`_level_scaling`); the last level's value beyond
    the table (which covers every value of the field, so that is never used but stays a
    lower bound)."""
    if value == math.inf or value != value:
        return math.inf
    return _table_at(value, table, width)


def lower_bound(terrain: Terrain, start: Sequence[float], goal: Sequence[float],
                goal_tolerance: float, *, rover: Rover | None = None,
                slip_model: SlipModel | None = None, risk: RiskModel | None = None,
                motion: str = "ideal", sectors_per_quarter: int = DEFAULT_SECTORS,
                slab_directions: int = DEFAULT_SLAB_DIRECTIONS,
                search_cells: int = DEFAULT_SEARCH_CELLS, cached_only: bool = False,
                uncertainty: Any = None, slip_margin: tuple[float, float] | None = None) -> LowerBound:
    """A lower bound on the duration of any safe path from ``start`` to the goal disc.

    Parameters
    ----------
    terrain : Terrain
    start : (x, y) or (x, y, yaw), m (rad)
        The heading is not used (turning is free in the relaxation).
    goal : (x, y) or (x, y, yaw), m
    goal_tolerance : float, m
        Radius of the goal disc (> 0).
    rover, slip_model, risk : optional
        Defaults: ``Rover()``, ``SlipModel()``, ``RiskModel()``.
    motion : {"ideal", "slip"}
        The motion model the planner propagates with.
    sectors_per_quarter : int
        Heading sectors per quarter turn of the speed polygons (module docstring).
    slab_directions : int
        Number of slab certificates (directions within ±45° of the start-to-goal line; 0: none).
    search_cells : int
        Most cells of the raster search's grid: a larger raster is searched over square blocks
        of cells (each as fast as its fastest cell), which keeps the search's cost bounded; the
        certificate is still checked on every cell, so the result stays a bound. The block side
        is reported as :attr:`LowerBound.search_block`.
    cached_only : bool
        Return the bound only if it is already computed (None otherwise): for callers that use
        it when it is free.
    uncertainty : InputUncertainty, optional
        Declared input errors (:mod:`ompl_slip.safety.uncertainty`). With ``motion="ideal"`` each
        polygon's sectors are also limited by the checker's moment bound (its cells' own moment
        rows, :func:`ompl_slip.safety.uncertainty.moment_speed_limits`; docs/lower_bound.md, "Under
        input errors"), and the domain rule's cells are obstacles; with ``"slip"`` the exact-input
        bound is returned (still a bound: the checker's safe set under errors lies inside the exact
        one, and the slip-aware motion is the nominal model's).
    slip_margin : (float, float), optional
        With ``motion="slip"``: bound a rover whose slip is the slip model's own at each slope,
        heading and speed, realised within these margins (slip ratio, slip angle in rad; e.g. a
        truth world's noise at z standard deviations), instead of any safe slip (module
        docstring, "The slip the model gives"). Tighter on a climb, where the model's slip
        slows the rover (any safe slip includes s = -s_low: faster than commanded).

    Returns
    -------
    LowerBound
        Computed once per terrain, models, motion, start, goal and settings: a second call
        with the same arguments returns the same object (the four last asked for kept per terrain).

    Raises
    ------
    ParameterError
        A bad argument (named), the start or the goal without ground under it.
    """
    rover, slip_model, risk = checked_models(terrain, rover, slip_model, risk)
    if motion not in MOTIONS:
        raise ParameterError(f"motion must be one of {', '.join(MOTIONS)}, got {motion!r}")
    if motion == "ideal":
        terrain, slip_model, risk = uncertain_inputs(terrain, rover, slip_model, risk, uncertainty)
    unc = as_uncertainty(uncertainty) if motion == "ideal" else None
    n_q = check_int_at_least("sectors_per_quarter", sectors_per_quarter, 1)
    n_slab = check_int_at_least("slab_directions", slab_directions, 0)
    n_search = check_int_at_least("search_cells", search_cells, 1)
    sx, sy = _point("start", start)
    gx, gy = _point("goal", goal)
    tol = check_positive("goal_tolerance", goal_tolerance, "m")
    for name, (px, py) in (("start", (sx, sy)), ("goal", (gx, gy))):
        if not terrain.contains(px, py):
            raise ParameterError(f"{name}: no ground at ({coord(px)}, {coord(py)}) on {terrain.source}")

    if slip_margin is not None:
        if motion != "slip":
            raise ParameterError(f"slip_margin needs motion='slip' (the ideal motion does not slip), got motion={motion!r}")
        slip_margin = tuple(float(v) for v in slip_margin)
    key = (rover, slip_model, risk, motion, (sx, sy), (gx, gy), tol, n_q, n_slab, n_search, slip_margin, unc)
    cache = terrain.cache("lower_bounds")
    if key in cache:                     # the most recently used goes last: the oldest use goes first
        cache[key] = cache.pop(key)
        return cache[key]
    if cached_only:
        return None
    bound = _compute(terrain, key)
    while len(cache) >= _CACHE_SIZE:
        cache.pop(next(iter(cache)))
    cache[key] = bound
    return bound


def _compute(terrain: Terrain, key) -> LowerBound:
    rover, slip_model, risk, motion, (sx, sy), (gx, gy), tol, n_q, n_slab, n_search, slip_margin, unc = key
    ny, nx = terrain.shape
    h = terrain.cell_size
    ground = terrain.mask
    sets = terrain.slope_sets                      # the cell's ground set (module docstring)
    gm = np.where(ground & np.isfinite(sets[..., 1]), sets[..., 1], np.inf)
    in_domain = ground & (gm <= slip_model.max_slope)
    v_max = rover.max_speed
    limits = risk_limits(slip_model, risk)
    # the fastest ground speed of any safe velocity: the commanded top speed, and with the slip
    # motion r ω (1 - s) / cos β with s > -s_low - d_s, |β| < β_lim + d_β (the straight line's
    # certificate and the cost-to-go's floor: the slip motion's must not use the commanded speed)
    d_s, d_beta = slip_margin if slip_margin is not None else (0.0, 0.0)
    v_fast = (v_max if motion == "ideal"
              else v_max * (1.0 + limits.s_low + d_s) / math.cos(limits.beta_lim + d_beta))
    free = in_domain & limits.standstill_safe
    si, sj = terrain.cell_index(sx, sy)
    reachable = _component(free, (si, sj))
    goal_cells = _goal_cells(terrain, reachable, gx, gy, tol)
    common = dict(start=(sx, sy), goal=(gx, gy), goal_tolerance=tol, max_speed=v_fast,
                  terrain=terrain, reachable=_readonly(reachable))
    straight = math.hypot(sx - gx, sy - gy) - tol
    if straight <= 0.0 and reachable[si, sj]:
        return LowerBound(seconds=0.0, field=_readonly(np.zeros((ny + 1, nx + 1))), scale=1.0,
                          method="goal", **common)
    if not goal_cells.any():
        return LowerBound(seconds=math.inf, field=_readonly(np.full((ny + 1, nx + 1), np.inf)),
                          scale=1.0, method="unreachable", **common)

    cells = np.flatnonzero(reachable.ravel())
    polys = _cell_polygons(terrain, cells, rover=rover, slip_model=slip_model, risk=risk, n_q=n_q, motion=motion,
                           slip_margin=slip_margin, unc=unc)
    block = max(1, math.ceil(math.sqrt(ny * nx / n_search)))
    phi = _search(terrain, cells, polys, goal_cells, block)
    table, width = _certify(terrain, cells, polys, phi, h / v_max)
    field = np.where(np.isfinite(phi), np.interp(phi, width * np.arange(table.size), table), np.inf)
    ci, cj = np.divmod(cells, nx)
    centres = (terrain.origin[0] + (cj + 0.5) * h, terrain.origin[1] + (ci + 0.5) * h)
    del ci, cj
    slabs = _slabs(h, centres, polys, (sx, sy), (gx, gy), tol, n_slab)
    raw = _pl(phi, terrain, sx, sy)
    raster = _levels_at(raw, table, width)
    slab = max((_table_at(tg - (ex * sx + ey * sy), tb, w) for ex, ey, tg, w, tb in slabs),
               default=0.0)
    line = straight / v_fast
    seconds = max(raster, slab, line)
    method = "raster" if seconds == raster else ("slab" if seconds == slab else "straight")
    scale = raw / raster if 0.0 < raster < math.inf else 1.0
    return LowerBound(seconds=float(seconds), field=_readonly(field), scale=float(scale),
                      method=method, search_block=block, _phi=_readonly(phi),
                      _levels=(table, width), _slabs=slabs, **common)


def _cell_polygons(terrain: Terrain, cells, *, rover, slip_model, risk, n_q: int, motion: str, slip_margin,
                   unc) -> "_Polygons":
    """The speed polygons of the raster cells ``cells`` (flat indices; module docstring)."""
    sets = terrain.slope_sets
    ground = terrain.mask
    gm = np.where(ground & np.isfinite(sets[..., 1]), sets[..., 1], np.inf)
    # the plane: the steepest slope of the set at the centre azimuth of the part that holds it
    # (the checker bounds each part's box: module docstring); the parts' steepest is the set's
    parts = terrain.ground_sets
    steep = np.argmax(np.nan_to_num(parts[..., 1], nan=-np.inf), axis=2)[..., None, None]
    part = np.take_along_axis(parts, steep, axis=2)[:, :, 0, :]
    azimuth = np.nan_to_num(0.5 * (part[..., 2] + part[..., 3])).ravel()[cells]
    del parts, part, steep
    speed = None
    if unc is not None:   # the checker's own moment rows (uncertainty.moment_tables) of these cells
        sig = unc.slope_raster(terrain.shape, ground).ravel()[cells]
        speed = speed_limit_inputs(cell_moments(sets[..., 0].ravel()[cells], sets[..., 1].ravel()[cells], sig,
                                                unc, slip_model, rover.mass))
    least = exact = None
    if slip_margin is not None:
        # the model's slip needs the ground's fall line: a sloping set of one azimuth (a plane);
        # elsewhere (flat, creases, rough cells) no slip is credited and the slip angle may turn
        # either way
        lo = np.nan_to_num(sets[..., 0], nan=0.0)
        exact = ((lo > TOL.zero) & (np.abs(sets[..., 3] - sets[..., 2]) <= TOL.zero)).ravel()[cells]
        least = np.where(exact, lo.ravel()[cells], 0.0)
    return _Polygons(gm.ravel()[cells], azimuth, rover=rover, slip_model=slip_model, risk=risk,
                     sectors_per_quarter=n_q, motion=motion, speed_inputs=speed, uncertainty=unc,
                     slip_margin=slip_margin, least_slopes=least, exact_azimuth=exact)


def ground_speeds(terrain: Terrain, *, rover: Rover, slip_model: SlipModel, risk: RiskModel,
                  slip_margin: tuple[float, float] = (0.0, 0.0), sectors_per_quarter: int = DEFAULT_SECTORS):
    """The fastest ground speed along a direction, for a rover whose slip is the model's: a
    vectorised ``(x, y, direction) -> m/s`` (0 off the ground, off the model's domain and where
    nothing is safe).

    The radius along the direction of the cell's polygon with the slip motion and ``slip_margin``
    (module docstring, "Speed and slip together": the chord between the corners the ray passes;
    at most 0.05 % + the polygon's margin above the truth). A planner's pricing: a lattice route
    priced so goes where the slipping rover is fast over the ground, not where its commanded
    speed is (:func:`ompl_slip.planning.lattice.lattice_routes`).
    """
    rover, slip_model, risk = checked_models(terrain, rover, slip_model, risk)
    n_q = check_int_at_least("sectors_per_quarter", sectors_per_quarter, 1)
    sets = terrain.slope_sets
    gm = np.where(terrain.mask & np.isfinite(sets[..., 1]), sets[..., 1], np.inf)
    free = terrain.mask & (gm <= slip_model.max_slope) & risk_limits(slip_model, risk).standstill_safe
    cells = np.flatnonzero(free.ravel())
    polys = _cell_polygons(terrain, cells, rover=rover, slip_model=slip_model, risk=risk, n_q=n_q, motion="slip",
                           slip_margin=tuple(float(v) for v in slip_margin), unc=None)
    row = np.full(free.size, -1)
    row[cells] = np.arange(cells.size)
    m = polys.angles.size
    width = 2.0 * math.pi / m
    sin_w = math.sin(width)

    def many(x, y, direction):
        x, y, direction = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, direction)))
        i, j = terrain.cell_index(x, y)
        ok = i >= 0
        flat = np.where(ok, i * terrain.shape[1] + j, 0)
        r = row[flat]
        ok &= r >= 0
        r = np.where(ok, r, 0)
        g = polys.group[r]
        alpha = (direction - polys.azimuth[r] + math.pi) % (2.0 * math.pi)     # from -π, [0, 2π)
        k = np.minimum((alpha / width).astype(int), m - 1)
        f = alpha - k * width
        r0, r1 = polys.radii[g, k], polys.radii[g, (k + 1) % m]
        with np.errstate(invalid="ignore", divide="ignore"):
            rho = r0 * r1 * sin_w / (r0 * np.sin(f) + r1 * np.sin(width - f))
        return np.where(ok & np.isfinite(rho), rho, 0.0)

    return many


def _certify(terrain: Terrain, cells, polys: "_Polygons", phi, width: float):
    """Condition (1) checked on both triangles of every reachable cell: λ_T exactly, then the
    level scaling that divides it out level by level (module docstring)."""
    nx = terrain.shape[1]
    h = terrain.cell_size
    ci, cj = np.divmod(cells, nx)
    p00, p10 = phi[ci, cj], phi[ci, cj + 1]
    p01, p11 = phi[ci + 1, cj], phi[ci + 1, cj + 1]
    lo, hi, lam = [], [], []
    every = np.arange(cells.size)
    top = 0.0
    for (gx, gy), tri in ((((p10 - p00) / h, (p11 - p10) / h), (p00, p10, p11)),
                          (((p11 - p01) / h, (p01 - p00) / h), (p00, p11, p01))):
        rate = polys.support(every, -gx, -gy)
        top = max(top, float(np.max(tri[1], initial=0.0)), float(np.max(tri[2], initial=0.0)))
        # only a triangle where the field falls too fast (λ > 1) scales a level: Λ >= 1 anyway
        bad = np.flatnonzero(rate > 1.0)
        t0, t1, t2 = tri[0][bad], tri[1][bad], tri[2][bad]
        lam.append(rate[bad])
        lo.append(np.minimum(np.minimum(t0, t1), t2))
        hi.append(np.maximum(np.maximum(t0, t1), t2))
    top = max(top, float(np.max(p00, initial=0.0)))
    table, _ = _level_scaling(np.concatenate(lo), np.concatenate(hi), np.concatenate(lam), width, top)
    return table, width


def _pl(f, terrain: Terrain, x: float, y: float) -> float:
    """The piecewise-linear interpolant of vertex values ``f`` at (x, y) (two triangles per
    cell, split along the diagonal from the lower-left corner); inf if a corner is inf."""
    i, j = terrain.cell_index(x, y)
    x0, y0 = terrain.origin
    h = terrain.cell_size
    u = (x - x0) / h - j
    v = (y - y0) / h - i
    f00 = f[i, j]
    if u >= v:
        value = f00 + u * (f[i, j + 1] - f00) + v * (f[i + 1, j + 1] - f[i, j + 1])
    else:
        value = f00 + u * (f[i + 1, j + 1] - f[i + 1, j]) + v * (f[i + 1, j] - f00)
    return float(value) if value == value else math.inf


def _search(terrain: Terrain, cells, polys: "_Polygons", goal_cells, block: int):
    """Dijkstra from the goal over the 16-connected vertex lattice of blocks of ``block`` x
    ``block`` cells, each as fast in each direction as its fastest reachable cell; the result
    (PL on the blocks' triangles) at the raster's (ny+1, nx+1) vertices, inf where the goal is
    not reached. Any approximation would do: the certificate is checked afterwards, on the
    cells' own triangles (each lies in one block's triangle, so the field is PL on them too)."""
    ny, nx = terrain.shape
    k = block
    by, bx = -(-ny // k), -(-nx // k)
    moves = np.array(_MOVES)
    gauges = _search_gauges(polys, np.arctan2(moves[:, 0], moves[:, 1]))
    gauge = np.empty((by, bx, len(_MOVES)))
    flat = np.full(by * k * bx * k, np.inf, dtype=np.float32)    # an approximation: float32
    ci, cj = np.divmod(cells, nx)
    at = ci * (bx * k) + cj
    for m in range(len(_MOVES)):
        flat[at] = gauges(m)
        gauge[..., m] = _block_min(flat.reshape(by, k, bx, k))
    gy, gx = np.nonzero(goal_cells)
    goal = np.zeros((by, bx), dtype=bool)
    goal[gy // k, gx // k] = True
    coarse = _lattice_dijkstra(gauge, k * terrain.cell_size, goal)
    return coarse if k == 1 else _upsample(coarse, k, ny, nx)


def _block_min(a):
    """min over axes 1 and 3 of a (by, k, bx, k) array, slice by slice (8x numpy's reduction
    over a short inner axis)."""
    k = a.shape[1]
    m = a[:, :, :, 0].copy()
    for q in range(1, k):
        np.minimum(m, a[:, :, :, q], out=m)
    out = m[:, 0].copy()
    for q in range(1, k):
        np.minimum(out, m[:, q], out=out)
    return out


def _lattice_dijkstra(gauge, h: float, goal):
    """Shortest times to the goal blocks' vertices over the 16-connected lattice of a grid of
    (ny, nx) blocks of side h with time per metre ``gauge[i, j, move]``; (ny+1, nx+1)."""
    ny, nx = goal.shape
    rows, cols, costs = [], [], []
    nvx = nx + 1
    iv, jv = np.mgrid[0:ny + 1, 0:nx + 1]
    for k, (di, dj) in enumerate(_MOVES):
        i1, j1 = iv + di, jv + dj
        ok = (i1 >= 0) & (i1 <= ny) & (j1 >= 0) & (j1 <= nx)
        a_i, a_j, b_i, b_j = iv[ok], jv[ok], i1[ok], j1[ok]
        ci, cj = np.minimum(a_i, b_i), np.minimum(a_j, b_j)         # lower-left cell of the move
        length = h * math.hypot(di, dj)
        g = gauge[..., k]
        if di == 0 or dj == 0:
            # along a cell side: the slower of the two cells, since a certificate must hold on
            # the triangles of both (the free one if the other is an obstacle)
            c1 = _at(g, ci - 1, cj) if di == 0 else _at(g, ci, cj - 1)
            c2 = _at(g, ci, cj)
            cost = length * np.where(np.isinf(c1), c2,
                                     np.where(np.isinf(c2), c1, np.maximum(c1, c2)))
        elif abs(di) == 1:
            cost = length * (_at(g, ci, cj) if abs(dj) == 1
                             else 0.5 * (_at(g, ci, cj) + _at(g, ci, cj + 1)))
        else:
            cost = length * 0.5 * (_at(g, ci, cj) + _at(g, ci + 1, cj))
        fin = np.isfinite(cost)
        # reversed graph: an edge b -> a with the cost of the move a -> b
        rows.append((b_i * nvx + b_j)[fin])
        cols.append((a_i * nvx + a_j)[fin])
        costs.append(cost[fin])
    n_v = (ny + 1) * nvx
    graph = sparse.csr_matrix((np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(n_v, n_v))
    gi, gj = np.nonzero(goal)
    sources = np.unique(np.concatenate([(gi + di) * nvx + gj + dj
                                        for di in (0, 1) for dj in (0, 1)]))
    dist = csgraph.dijkstra(graph, directed=True, indices=sources, min_only=True)
    return dist.reshape(ny + 1, nx + 1)


def _upsample(coarse, k: int, ny: int, nx: int):
    """The PL interpolant of vertex values on blocks of k x k cells (two triangles per block,
    split from the lower-left corner) at the (ny+1, nx+1) cell vertices; inf where a corner
    with a positive weight is inf."""
    i = np.arange(ny + 1)
    j = np.arange(nx + 1)
    bi = np.minimum(i // k, coarse.shape[0] - 2)[:, None]
    bj = np.minimum(j // k, coarse.shape[1] - 2)[None, :]
    v = (i[:, None] - bi * k) / k
    u = (j[None, :] - bj * k) / k
    lower = u >= v                                   # weights of (00, 10, 11) or (00, 01, 11)
    w00 = np.where(lower, 1.0 - u, 1.0 - v)
    w10 = np.where(lower, u - v, 0.0)
    w01 = np.where(lower, 0.0, v - u)
    w11 = np.where(lower, v, u)
    out = np.zeros((ny + 1, nx + 1))
    for w, di, dj in ((w00, 0, 0), (w10, 0, 1), (w01, 1, 0), (w11, 1, 1)):
        out += w * np.where(w > 0.0, coarse[bi + di, bj + dj], 0.0)
    return out


def _slabs(h: float, centres, polys: "_Polygons", start, goal, tol: float, n: int):
    """The n slab certificates (module docstring) over the cells of side h centred at
    ``centres`` (x, y arrays): directions e within ±45° of start -> goal (the middle one along
    it), each cell's rate an upper bound on its support h_c(e) (:meth:`_Hulls.upper`, at most
    0.15 % of the polygon's radius above it).
    Returns a tuple of (ex, ey, target level, level width, table of the time ∫ dσ / R(σ) from
    the target level down, at depths 0, w, 2w, ...). The cells are taken in chunks, all
    directions per chunk, so that the work stays in cache."""
    if n == 0:
        return ()
    base = math.atan2(goal[1] - start[1], goal[0] - start[0])
    theta = [base] if n == 1 else [base + math.radians(-45.0 + 90.0 * k / (n - 1)) for k in range(n)]
    width = 0.5 * h
    xc, yc = centres
    corners = [(x, y) for x in (xc.min(initial=0.0), xc.max(initial=0.0))
               for y in (yc.min(initial=0.0), yc.max(initial=0.0))]
    out = []
    for t in theta:
        ex, ey = math.cos(t), math.sin(t)
        target = ex * goal[0] + ey * goal[1] - tol
        half = 0.5 * h * (abs(ex) + abs(ey))
        depth = max(target - (ex * x + ey * y) for x, y in corners) + half
        out.append([ex, ey, target, half, np.zeros(max(0, int(depth / width)) + 2), -1])
    for sl in _chunks(xc.size, 1 << 16):
        x, y = xc[sl], yc[sl]
        group, azimuth = polys.group[sl], polys.azimuth[sl]
        for slab, t in zip(out, theta):
            ex, ey, target, half, R, _ = slab
            centre = ex * x + ey * y
            deep = (target + half - centre) / width     # depths of the cell's projection, in
            keep = deep > 0.0                           # bins (bin j: depths [j w, (j+1) w])
            if not keep.any():
                continue
            deep = deep[keep]
            j0 = np.maximum(np.ceil(deep - 2.0 * half / width - 1.0), 0).astype(np.int64)
            j1 = np.floor(deep).astype(np.int64)
            rate = polys._hulls.upper(group[keep], t - azimuth[keep])
            slab[5] = max(slab[5], int(j1.max()))
            span = j1 - j0
            for d in range(int(span.max(initial=0)) + 1):
                sel = span >= d
                np.maximum.at(R, j0[sel] + d, rate[sel])
    slabs = []
    for ex, ey, target, _, R, deepest in out:
        with np.errstate(divide="ignore"):
            step = np.where(R[:deepest + 1] > 0.0, width / R[:deepest + 1], np.inf)
        slabs.append((ex, ey, target, width, np.concatenate([[0.0], np.cumsum(step)])))
    return tuple(slabs)


def _chunks(n: int, per: int):
    for a in range(0, n, per):
        yield slice(a, min(n, a + per))


class _Polygons:
    """The speed polygons of the traversable cells, one per group of similar slopes.

    Cells are grouped by slope (each distinct slope its own group when there are at most
    ``max_groups``, otherwise groups of consecutive slopes); a group's polygon is built from the
    smallest |A| and the smallest |B| of its members (same signs: the sign of a1 tan(a2 γ) does
    not change with γ > 0). Every safe speed limit is non-increasing in |A| and |B| (the
    deviation from the standstill slip grows with them), so the group's polygon contains each
    member's: a sound outer approximation.
    """

    def __init__(self, slopes, azimuth, *, rover, slip_model, risk, sectors_per_quarter, motion,
                 max_groups: int = 512, speed_inputs=None, uncertainty=None, slip_margin=None, least_slopes=None,
                 exact_azimuth=None):
        self.azimuth = azimuth
        self._cos_az, self._sin_az = np.cos(azimuth), np.sin(azimuth)
        k_m = rover.mass / slip_model.reference_mass
        A, B = slip_amplitudes(slopes, slip_model.a, slip_model.b, k_m)
        A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
        levels = np.linspace(0, 1, max_groups + 1)[1:-1]
        # a big raster's group edges from a regular sample of it (sorting millions of slopes
        # costs seconds; any grouping is sound, see above)
        sample = np.unique(slopes[::max(1, slopes.size >> 18)]) if slopes.size > (1 << 20) else None
        if sample is not None and sample.size > max_groups:
            group = np.searchsorted(np.quantile(sample, levels), slopes, side="right")
        else:
            distinct, inverse = np.unique(slopes, return_inverse=True)
            if distinct.size <= max_groups:
                group = inverse.reshape(-1)
            else:
                rank = np.searchsorted(np.quantile(distinct, levels), distinct, side="right")
                group = rank[inverse.reshape(-1)]
        n = int(group.max(initial=-1)) + 1
        amp = np.full((2, n), np.inf)
        np.minimum.at(amp[0], group, np.abs(A))
        np.minimum.at(amp[1], group, np.abs(B))
        sign_a = np.sign(slip_model.a[0] * slip_model.a[1]) or 1.0
        sign_b = np.sign(slip_model.b[0] * slip_model.b[1]) or 1.0
        least = least_b = most_b = level = None
        if slip_margin is not None:
            # the slip a climb has at least: the group's smallest amplitude on its least steep
            # ground (A = a1 tan(a2 gamma) exp(-a4 k_m) grows with gamma when a1 a2 > 0; else 0)
            A_lo, B_lo = slip_amplitudes(np.asarray(least_slopes, dtype=float), slip_model.a, slip_model.b, k_m)
            least = np.full(n, np.inf)
            np.minimum.at(least, group, np.abs(np.asarray(A_lo, dtype=float)) if sign_a > 0 else 0.0)
            # the slip angle a climb has at least (|B| grows with gamma too: the least steep ground's)
            least_b = np.full(n, np.inf)
            np.minimum.at(least_b, group, np.abs(np.asarray(B_lo, dtype=float)))
            least_b = np.where(np.isfinite(least_b), least_b, 0.0)
            most_b = np.full(n, -np.inf)                      # the steepest ground's |B| (the most turn)
            np.maximum.at(most_b, group, np.abs(B))
            most_b = np.where(np.isfinite(most_b), most_b, np.inf)
            one = np.ones(n, dtype=bool)
            np.logical_and.at(one, group, np.asarray(exact_azimuth, dtype=bool))
            level = np.ones(n, dtype=bool)                    # every member's ground level
            np.logical_and.at(level, group, np.asarray(slopes) <= TOL.zero)
        self.group = group
        if speed_inputs is not None:   # each field bounded over the group in its sound direction
            grouped = np.array([np.full(n, np.inf if how == "min" else -np.inf) for how in SPEED_REDUCE])
            for col, how in enumerate(SPEED_REDUCE):
                (np.minimum if how == "min" else np.maximum).at(grouped[col], group, speed_inputs[:, col])
            speed_inputs = np.where(np.isfinite(grouped), grouped, 0.0).T     # 0: a group with no cell
        self.angles, self.radii = speed_polygon(sign_a * amp[0], sign_b * amp[1], rover=rover,
                                                slip_model=slip_model, risk=risk,
                                                sectors_per_quarter=sectors_per_quarter,
                                                motion=motion, speed_inputs=speed_inputs,
                                                uncertainty=uncertainty, slip_margin=slip_margin, A_least=least,
                                                downhill=one if slip_margin is not None else None,
                                                B_least=least_b, B_most=most_b, flat=level)
        self._hulls = _Hulls(self.angles, self.radii)

    def support(self, cells, qx, qy):
        """max over the corners of each cell's polygon of q·w (q in absolute axes): exact."""
        ca, sa = self._cos_az[cells], self._sin_az[cells]
        return self._hulls.support(self.group[cells], qx * ca + qy * sa, -qx * sa + qy * ca)


class _Hulls:
    """The support functions h_K(q) = max(0, max_k q·w_k) of polygons with corners w_k at fixed
    angles and per-polygon radii, evaluated exactly with a few candidates per query instead of
    all m corners.

    Each polygon's convex hull (with the origin) is found once. Its vertex v_i maximises q·w for
    the directions of q between the outward normals of its two edges (its normal cone), and the
    cones follow the hull round in order. The circle of directions is cut into ``bins`` equal
    bins; for each polygon and bin the table holds the vertex whose cone contains the bin's
    start. A query in that bin is maximised by that vertex or one of the next ``count`` (the
    cones that start inside the bin); the value is the largest q·v over those, one more on each
    side (so that rounding of the query's angle at a bin's edge cannot matter) and the origin.
    Bins where more than ``cap`` cones start are answered over all corners.
    """

    def __init__(self, angles, radii, bins: int = 1024, cap: int = 2):
        cos_a, sin_a = np.cos(angles), np.sin(angles)
        self._angles, self._radii = angles, radii
        self._bins, self._cap = bins, cap
        edges = -math.pi + (2.0 * math.pi / bins) * np.arange(bins + 1)
        vx, vy, base, over, offsets = [], [], [], [], []
        count = 0
        for r in radii:
            hull = _hull(r * cos_a, r * sin_a)
            n = hull.shape[0]
            ex, ey = np.roll(hull[:, 0], -1) - hull[:, 0], np.roll(hull[:, 1], -1) - hull[:, 1]
            # vertex i + 1 maximises for directions from the normal of edge i on
            start = np.roll(np.arctan2(-ex, ey), 1) if n > 1 else np.array([-math.pi])
            order = np.argsort(start, kind="stable")
            start, hull = start[order], hull[order]
            # [guard, sentinel, v_0 .. v_{n-1}, v_0 .. v_cap]: the sentinel is the cone that holds
            # -π (the last one's, cyclic); v_i sits at i + 2
            ext = hull[np.concatenate([[n - 2, n - 1], np.arange(n), np.arange(cap + 1)]) % n]
            vx.append(ext[:, 0])
            vy.append(ext[:, 1])
            pos = np.searchsorted(start, edges, side="right")   # cones started by each edge
            base.append(count + 1 + pos[:-1])
            over.append(np.diff(pos) > cap)
            offsets.append(count)
            count += ext.shape[0]
        self._vx, self._vy = np.concatenate(vx), np.concatenate(vy)
        self._base = np.concatenate(base)
        self._over = np.concatenate(over)
        self._offsets = np.array(offsets, dtype=np.int64)
        self._upper = None

    def upper(self, group, phi):
        """An upper bound on h of polygon ``group[i]`` at the unit direction of angle ``phi[i]``
        (rad, any range), one table lookup each: the largest h over the direction's bin of
        ``_UPPER_BINS``. Over a bin [φ0, φ1], h(φ) = max_v |v| cos(φ - α_v) is at most the larger
        of h(φ0), h(φ1) and |v| for the hull vertices v at angles α_v inside the bin (each term
        peaks at α_v, else at an end, where it is at most h there)."""
        n_b = _UPPER_BINS
        if self._upper is None:
            n_g = self._radii.shape[0]
            edge = -math.pi + (2.0 * math.pi / n_b) * np.arange(n_b + 1)
            g = np.repeat(np.arange(n_g), n_b + 1)
            at = self.support(g, np.tile(np.cos(edge), n_g), np.tile(np.sin(edge), n_g))
            at = at.reshape(n_g, n_b + 1)
            table = np.maximum(at[:, :-1], at[:, 1:])
            vx, vy = self._vx, self._vy
            owner = np.searchsorted(self._offsets, np.arange(vx.size), side="right") - 1
            norm = np.hypot(vx, vy)
            b = np.clip(((np.arctan2(vy, vx) + math.pi) * (n_b / (2.0 * math.pi))).astype(np.int64),
                        0, n_b - 1)
            np.maximum.at(table, (owner, b), norm)
            self._upper = table.reshape(-1)
        k = np.floor(np.mod(phi + math.pi, 2.0 * math.pi) * (n_b / (2.0 * math.pi))).astype(np.int64)
        return self._upper[group * n_b + np.clip(k, 0, n_b - 1)]

    def support(self, group, a, b):
        """h of polygon ``group[i]`` at (a[i], b[i]) (in the polygons' own axes)."""
        out = np.empty(group.size)
        scale = self._bins / (2.0 * math.pi)
        for sl in _chunks(group.size, _CHUNK):
            g, qa, qb = group[sl], a[sl], b[sl]
            cell = np.clip(((np.arctan2(qb, qa) + math.pi) * scale).astype(np.int64), 0,
                           self._bins - 1) + g * self._bins
            first = self._base[cell] - 1
            best = np.zeros(g.size)
            for d in range(self._cap + 3):
                k = first + d
                np.maximum(best, qa * self._vx[k] + qb * self._vy[k], out=best)
            slow = np.flatnonzero(self._over[cell])
            if slow.size:
                r = self._radii[g[slow]]
                best[slow] = np.maximum(0.0, np.max(r * (qa[slow, None] * np.cos(self._angles)
                                                         + qb[slow, None] * np.sin(self._angles)),
                                                    axis=1))
            out[sl] = best
        return out


def _hull(x, y):
    """The convex hull of the points (x, y) and the origin, counter-clockwise, as an (n, 2)
    array (Qhull; a segment or a point when the points are collinear or all coincide)."""
    pts = np.column_stack([np.append(x, 0.0), np.append(y, 0.0)])
    try:
        return pts[spatial.ConvexHull(pts).vertices]              # counter-clockwise in 2-D
    except spatial.QhullError:                                    # all on one line or a point
        pts = np.unique(pts, axis=0)
    if pts.shape[0] <= 2:
        return pts
    # collinear: the two extreme points along the line
    d = pts - pts[0]
    axis = d[np.argmax(np.hypot(d[:, 0], d[:, 1]))]
    t = d @ axis
    return pts[[int(np.argmin(t)), int(np.argmax(t))]]


def _search_gauges(polys: _Polygons, directions, n_angles: int = 720, n_support: int = 96):
    """Time per metre to move in each absolute direction in each traversable cell, 1 / (radius
    of its polygon in that direction), for the search only (an approximation: radii tabulated
    on ``n_angles`` directions, from the support function on ``n_support`` directions; the
    certificate is checked exactly afterwards). Returns ``gauges(m)``: the (cells,) values for
    ``directions[m]``, computed on demand (one direction's array at a time in memory)."""
    ang = polys.angles
    r = polys.radii
    e = np.linspace(-math.pi, math.pi, n_support, endpoint=False)
    rel = 2.0 * math.pi * np.arange(n_angles) / n_angles
    c = np.cos(e[None, :] - rel[:, None])                              # (angles, e)
    g = np.empty((r.shape[0], n_angles))
    for sl in _chunks(r.shape[0], max(1, _CHUNK // (n_angles * n_support))):
        # support h(e) of each polygon on the directions e, then e·u / h(e) maximised over e
        h = np.max(r[sl, None, :] * np.cos(ang[None, None, :] - e[None, :, None]), axis=2)
        with np.errstate(divide="ignore", invalid="ignore"):
            g[sl] = np.where(c[None] > 1e-9, c[None] / h[:, None, :], 0.0).max(axis=2)
    # each polygon's row twice over, so that (offset - turn) mod n needs no mod per cell:
    # row start + n - turn + (offset mod n) stays inside the doubled row
    flat = np.concatenate([g, g], axis=1).astype(np.float32).ravel()
    turn = np.rint(polys.azimuth * (n_angles / (2.0 * math.pi))).astype(np.int64) % n_angles
    at = polys.group * (2 * n_angles) + n_angles - turn
    del turn

    def gauges(m: int):
        offset = int(round(directions[m] * (n_angles / (2.0 * math.pi)))) % n_angles
        return flat[at + offset]

    return gauges


def _level_scaling(lo, hi, lam, width: float, top: float):
    """The increasing map ψ(s) = ∫_0^s dσ / Λ(σ), Λ(σ) = max(1, λ_T over the triangles whose
    range of values [lo_T, hi_T] meets the level σ), tabulated on levels k width up to ``top``
    (at least the field's largest value): returns the cumulative table (ψ at each level) and
    Λ per level interval. Triangles with λ_T <= 1 may be left out: they change no level."""
    top = max(float(top), float(np.max(hi, initial=0.0)))
    n = int(math.ceil(top / width)) + 1
    Lam = np.ones(n)
    b0 = np.clip(np.floor(lo / width).astype(np.int64), 0, n - 1)
    b1 = np.clip(np.floor(hi / width).astype(np.int64), 0, n - 1)
    np.maximum.at(Lam, b0, lam)
    wide = np.flatnonzero(b1 > b0)                  # the triangles over more than one level
    b0, span, lam = b0[wide], (b1 - b0)[wide], lam[wide]
    for k in range(1, int(span.max(initial=0)) + 1):
        sel = span >= k
        np.maximum.at(Lam, b0[sel] + k, lam[sel])
    psi = np.concatenate([[0.0], np.cumsum(width / Lam)])
    return psi, Lam


def _at(g, i, j):
    ny, nx = g.shape
    ok = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
    return np.where(ok, g[np.clip(i, 0, ny - 1), np.clip(j, 0, nx - 1)], np.inf)


def _point(name: str, value: Any) -> tuple[float, float]:
    try:
        seq = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be (x, y) or (x, y, yaw) in metres, got {value!r}") from None
    if len(seq) not in (2, 3):
        raise ParameterError(f"{name} must be (x, y) or (x, y, yaw) in metres, got {value!r}")
    return check_finite(f"{name} x", seq[0], "m"), check_finite(f"{name} y", seq[1], "m")


def _goal_cells(terrain: Terrain, free, gx: float, gy: float, tol: float):
    """Traversable cells whose square meets the goal disc."""
    ny, nx = terrain.shape
    h = terrain.cell_size
    x0, y0 = terrain.origin
    xl = x0 + h * np.arange(nx)
    yl = y0 + h * np.arange(ny)
    dx = np.maximum(np.maximum(xl - gx, gx - (xl + h)), 0.0)
    dy = np.maximum(np.maximum(yl - gy, gy - (yl + h)), 0.0)
    return free & (dx[None, :] ** 2 + dy[:, None] ** 2 <= tol * tol)


def _component(free, start):
    """The free cells 8-connected to ``start`` (none if the start's cell is not free): any
    continuous path passes from cell to cell through a shared side or corner."""
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=int))
    lab = labels[start]
    return (labels == lab) if lab > 0 else np.zeros(free.shape, dtype=bool)


def _readonly(a):
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a
