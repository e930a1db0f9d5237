"""An independent reference planner for the benchmarks: a lattice search whose paths are feasible
by construction and then verified on the source, with none of the package's checker.

States are lattice points (spacing ``spacing`` m) with one of 16 headings (the directions of the
vectors (1, 0), (2, 1), (1, 1), (1, 2), ... between lattice points). A move turns by up to two
heading steps at the point, on the tightest arc the rover drives (one wheel stopped: radius
track / 2, the arc inside the corner, tangent to both segments), then drives straight to the next
lattice point in the new heading. Each straight segment is driven at the largest speed of a grid
that is safe (rho(R_s) < 1 and rho(R_beta) < 1, Eqs. 3-4, 11-13) at every sample along it
(every ``sample`` m, each on the faces within 1e-6 m: a segment along a crease has both) on every
surface given; each arc at the largest safe speed of the turning
wheel the same way (the slip model's omega is the wheels' mean). Dijkstra over (point,
heading) with those durations; the path's controls (straight segments shortened by the arcs'
tangent lengths, and the arcs) are then re-simulated and verified like any plan
(:meth:`ompl_slip.planning.problem.Problem.verify`). The model is the package's (``SlipModel``,
``RiskModel``, ``Rover``): what is independent is the search and the safety check.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

DIRS = np.array([(1, 0), (2, 1), (1, 1), (1, 2), (0, 1), (-1, 2), (-1, 1), (-2, 1),
                 (-1, 0), (-2, -1), (-1, -1), (-1, -2), (0, -1), (1, -2), (1, -1), (2, -1)], dtype=float)
ANGLES = np.arctan2(DIRS[:, 1], DIRS[:, 0])
#: Offset (m) of the four points each sample is evaluated at: the faces on both sides of an edge.
EDGE = 1e-6


def risk_at(surfaces, p, x, y, travel, omega):
    """Largest (rho_s, rho_beta) over the ``surfaces`` (gradient functions) at points; inf where
    any has no ground or is off the slip model's domain."""
    rs_all = np.full(np.shape(x), -np.inf)
    rb_all = np.full(np.shape(x), -np.inf)
    # a point on an edge between faces stands on both (a segment along a crease): every face
    # within EDGE of the point counts
    for (ex, ey), grad in ((e, g) for g in surfaces for e in ((EDGE, EDGE), (EDGE, -EDGE), (-EDGE, EDGE), (-EDGE, -EDGE))):
        gx, gy = grad(x + ex, y + ey)
        gm = np.arctan(np.hypot(gx, gy))
        az = np.arctan2(gy, gx)
        delta = np.abs((travel - az + math.pi) % (2 * math.pi) - math.pi)
        up = delta <= math.pi / 2
        gamma = np.where(up, gm, -gm)
        psi = np.where(up, delta, math.pi - delta)
        ok = np.isfinite(gamma) & np.asarray(p.slip_model.in_domain(np.nan_to_num(gamma)))
        rs, rb = p.risk.risks(*p.slip_model.slip(np.where(ok, gamma, 0.0), np.where(ok, psi, 0.0), omega, p.rover.mass))
        rs_all = np.maximum(rs_all, np.where(ok, rs, np.inf))
        rb_all = np.maximum(rb_all, np.where(ok, rb, np.inf))
    return rs_all, rb_all


def top_speeds(surfaces, p, x, y, travel, omegas, wheel_factor, limit=1.0):
    """Per row of sample points (x, y, travel: (n, m)), the largest wheel speed of ``omegas``
    (descending) safe at every sample (0 where none): the slip model's omega is
    ``wheel_factor * omega``."""
    best = np.zeros(x.shape[0])
    open_ = np.ones(x.shape[0], dtype=bool)
    for om in omegas:
        if not open_.any():
            break
        rs, rb = risk_at(surfaces, p, x[open_], y[open_], travel[open_], wheel_factor * om)
        safe = ((rs < limit) & (rb < limit)).all(axis=1)
        idx = np.flatnonzero(open_)[safe]
        best[idx] = om
        open_[idx] = False
    return best


def plan_lattice(problem, surfaces, *, spacing=1.0, sample=0.02, speeds=24, max_turn=2, breaks=None,
                 arc_sample=None, limit=1.0):
    """A verified-feasible path from the problem's start (a lattice point and heading) to a lattice
    point in its goal disc: (states, controls, durations) or None. ``surfaces``: gradient functions
    ``(x, y) -> (gx, gy)`` the path must be safe on."""
    return search_lattice(problem, lattice_tables(problem, surfaces, spacing=spacing, sample=sample, speeds=speeds,
                                                  max_turn=max_turn, breaks=breaks, arc_sample=arc_sample,
                                                  limit=limit))


def lattice_tables(problem, surfaces, *, spacing=1.0, sample=0.02, speeds=24, max_turn=2, breaks=None,
                   arc_sample=None, limit=1.0):
    """The top safe speeds of every straight move and turn of the lattice through the problem's
    start (they depend on the terrain, the models and the lattice, not on the start or the goal:
    :func:`search_lattice` reuses them for every start on the same lattice).

    ``breaks(x, y, dx, dy)``: optional extra sample parameters in [0, 1] of the straight move from
    the lattice point (x, y) by (dx, dy), the same for every point (a lattice commensurate with a
    mesh's grid: its face crossings and the midpoints between them, so that every face a move
    crosses is sampled however thin the sliver); ``arc_sample``: the turns' sample spacing (m,
    default ``sample``); ``limit``: the risk every sample must stay below (default 1; a margin
    below 1 where a path at 1 failed verification)."""
    p = problem
    rover = p.rover
    d = rover.track
    x0, y0, x1, y1 = p.terrain.bounds
    sx, sy, syaw = p.start
    ox = sx - spacing * math.floor((sx - x0) / spacing)          # the lattice through the start
    oy = sy - spacing * math.floor((sy - y0) / spacing)
    nx = int(math.floor((x1 - 1e-9 - ox) / spacing)) + 1
    ny = int(math.floor((y1 - 1e-9 - oy) / spacing)) + 1
    omegas = np.linspace(rover.omega_max, rover.omega_max / speeds, speeds)
    jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
    px, py = ox + jj.ravel() * spacing, oy + ii.ravel() * spacing
    n = px.size
    # straight segments: speed per (node, heading)
    seg_omega = np.zeros((n, 16))
    for k in range(16):
        dx, dy = DIRS[k] * spacing
        length = math.hypot(dx, dy)
        m = int(math.ceil(length / sample)) + 1
        s = np.linspace(0.0, 1.0, m)
        if breaks is not None:
            s = np.unique(np.concatenate([s, np.clip(breaks(px[0], py[0], dx, dy), 0.0, 1.0)]))
        inside = (px + dx >= x0) & (px + dx < x1) & (py + dy >= y0) & (py + dy < y1)
        q = np.flatnonzero(inside)
        xs, ys = px[q, None] + s * dx, py[q, None] + s * dy
        seg_omega[q, k] = top_speeds(surfaces, p, xs, ys, np.full(xs.shape, ANGLES[k]), omegas, 1.0, limit)
    # arcs at a node from heading k1 to k1 + dk: one wheel stopped, radius d / 2
    R = 0.5 * d
    arcs = {}
    for dk in [v for v in range(-max_turn, max_turn + 1) if v != 0]:
        arc_omega = np.zeros((n, 16))
        for k in range(16):
            k2 = (k + dk) % 16
            dth = math.remainder(ANGLES[k2] - ANGLES[k], 2 * math.pi)
            t = R * math.tan(abs(dth) / 2)
            u1 = np.array([math.cos(ANGLES[k]), math.sin(ANGLES[k])])
            side = 1.0 if dth > 0 else -1.0
            nrm = side * np.array([-u1[1], u1[0]])
            start = np.stack([px, py], -1) - t * u1
            centre = start + R * nrm
            th = ANGLES[k] + np.linspace(0.0, dth, max(3, int(math.ceil(abs(dth) * R / (arc_sample or sample))) + 1))
            # position on the arc: centre - R * (left normal of heading th) * side
            ax = centre[:, 0, None] + side * R * np.sin(th)[None, :]
            ay = centre[:, 1, None] - side * R * np.cos(th)[None, :]
            ok = (ax.min(1) >= x0) & (ax.max(1) < x1) & (ay.min(1) >= y0) & (ay.max(1) < y1)
            q = np.flatnonzero(ok)
            arc_omega[q, k] = top_speeds(surfaces, p, ax[q], ay[q], np.broadcast_to(th, ax[q].shape), omegas, 0.5, limit)
        arcs[dk] = arc_omega
    return dict(origin=(ox, oy), shape=(ny, nx), spacing=spacing, seg_omega=seg_omega, arcs=arcs,
                max_turn=max_turn)


def search_lattice(problem, tables):
    """Dijkstra over (point, heading) with the speeds of :func:`lattice_tables` (made for a start
    on the same lattice): (states, controls, durations) or None."""
    p = problem
    rover = p.rover
    r, d = rover.wheel_radius, rover.track
    sx, sy, syaw = p.start
    ox, oy = tables["origin"]
    ny, nx = tables["shape"]
    spacing, seg_omega, arcs, max_turn = tables["spacing"], tables["seg_omega"], tables["arcs"], tables["max_turn"]
    if abs((sx - ox) / spacing - round((sx - ox) / spacing)) > 1e-9 or \
            abs((sy - oy) / spacing - round((sy - oy) / spacing)) > 1e-9:
        raise ValueError("the start is not a point of the tables' lattice")
    jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
    px, py = ox + jj.ravel() * spacing, oy + ii.ravel() * spacing
    R = 0.5 * d

    def tangent(dk, k):
        k2 = (k + dk) % 16
        return R * math.tan(abs(math.remainder(ANGLES[k2] - ANGLES[k], 2 * math.pi)) / 2)

    # Dijkstra over (node, heading)
    sj, si = int(round((sx - ox) / spacing)), int(round((sy - oy) / spacing))
    k0 = int(np.argmin(np.abs(np.remainder(ANGLES - syaw + math.pi, 2 * math.pi) - math.pi)))
    gx, gy = p.goal
    goal = np.hypot(px - gx, py - gy) <= p.goal_tolerance
    src = (si * nx + sj) * 16 + k0
    dist = {src: 0.0}
    prev = {}
    heap = [(0.0, src)]
    found = None
    while heap:
        c, s = heapq.heappop(heap)
        if c > dist.get(s, math.inf):
            continue
        node, k = divmod(s, 16)
        if goal[node]:
            found = s
            break
        for dk in range(-max_turn, max_turn + 1):
            k2 = (k + dk) % 16
            if dk == 0:
                turn = 0.0
            else:
                om = arcs[dk][node, k]
                if om <= 0.0:
                    continue
                turn = abs(math.remainder(ANGLES[k2] - ANGLES[k], 2 * math.pi)) / (r * om / d)
            om = seg_omega[node, k2]
            if om <= 0.0:
                continue
            di, dj = int(DIRS[k2, 1]), int(DIRS[k2, 0])
            i2, j2 = node // nx + di, node % nx + dj
            if not (0 <= i2 < ny and 0 <= j2 < nx):
                continue
            nxt = (i2 * nx + j2) * 16 + k2
            nc = c + turn + spacing * math.hypot(dj, di) / (r * om)
            if nc < dist.get(nxt, math.inf):
                dist[nxt] = nc
                prev[nxt] = (s, dk)
                heapq.heappush(heap, (nc, nxt))
    if found is None:
        return None
    chain = [found]
    while chain[-1] in prev:
        chain.append(prev[chain[-1]][0])
    chain.reverse()
    # controls: for each move, the arc at its start node (if it turns), then the straight part
    states = [(px[src // 16], py[src // 16], ANGLES[k0])]
    controls, durations = [], []
    moves = [(chain[m], chain[m + 1], prev[chain[m + 1]][1]) for m in range(len(chain) - 1)]
    for idx, (a, b, dk) in enumerate(moves):
        node, k = divmod(a, 16)
        k2 = b % 16
        x, y = px[node], py[node]
        t_in = tangent(dk, k) if dk else 0.0
        nxt_dk = moves[idx + 1][2] if idx + 1 < len(moves) else 0
        t_out = tangent(nxt_dk, k2) if nxt_dk else 0.0
        if dk:
            om = arcs[dk][node, k]
            dth = math.remainder(ANGLES[k2] - ANGLES[k], 2 * math.pi)
            controls.append((0.0, om) if dth > 0 else (om, 0.0))
            durations.append(abs(dth) / (r * om / d))
            states.append((x + t_in * math.cos(ANGLES[k2]), y + t_in * math.sin(ANGLES[k2]), ANGLES[k2]))
        length = spacing * math.hypot(*DIRS[k2]) - t_in - t_out
        om = seg_omega[node, k2]
        controls.append((om, om))
        durations.append(length / (r * om))
        bx, by = px[b // 16], py[b // 16]
        states.append((bx - t_out * math.cos(ANGLES[k2]), by - t_out * math.sin(ANGLES[k2]), ANGLES[k2]))
    # the arcs' states come back from the re-simulation; these are for reporting only
    return np.array(states), np.array(controls), np.array(durations)
