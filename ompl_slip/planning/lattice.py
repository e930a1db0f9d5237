"""Routes from a lattice search over the checker's safe-speed cap: seeds of an anytime plan.

Pure numpy and SciPy; nothing here imports OMPL. The lower bound's cell route
(:func:`ompl_slip.planning.anytime.bound_waypoints`) follows a relaxation (every heading as fast
as the cell's best, turning free), so on real relief it can lead over ground that is fast only
in the relaxation; RRT's first path is one homotopy class found at random. This search prices
every move the way the checker will: the rover's state is a lattice point (``spacing`` m, the
lattice through the start) and one of 16 headings (the directions of (1, 0), (2, 1), (1, 1),
(1, 2), ... between lattice points); a move turns by at most ``max_turn`` heading steps and drives
straight to the next lattice point in the new heading. A straight move takes its length over the
least safe speed of the direction of travel at samples every ``sample`` m along it (the speed cap
:func:`ompl_slip.planning.steering.heading_speed_cap`: the risk model's safe speed per cell and
direction of travel, the step check's first guess); a turn by dtheta takes dtheta (d / 2) /
min(cap, v_max / 2) (the tightest arc, one wheel stopped, its centre at the cap). Dijkstra
(``scipy.sparse.csgraph``) from the start pose to any lattice point whose goal-rim distance is
below ``spacing``.

The cap is not the step check (it is the cell's, not the step's swept ground), so a route is an
estimate: the caller drives its waypoints through the step check (:func:`ompl_slip.planning.anytime.seed_path`)
and only a path the checker accepted step by step is a candidate.

**Other homotopy classes.** After a route is found, the moves within ``corridor`` m of it cost
``penalty`` times more and the search runs again: the next route goes round the other side of
what the first went round (or through the next-best corridor); ``routes`` routes in all.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from ompl_slip.motion.rover import Rover
from ompl_slip.validation import check_int_at_least, check_positive

__all__ = ["DEFAULT_LATTICE_NODES", "DEFAULT_LATTICE_SPACING", "LATTICE_DIRECTIONS", "LATTICE_DIRECTIONS_FINE",
           "lattice_routes"]

#: The 16 headings of the lattice: directions between lattice points, counter-clockwise from +x.
LATTICE_DIRECTIONS = np.array([(1, 0), (2, 1), (1, 1), (1, 2), (0, 1), (-1, 2), (-1, 1), (-2, 1), (-1, 0),
                               (-2, -1), (-1, -1), (-1, -2), (0, -1), (1, -2), (1, -1), (2, -1)], dtype=float)
_ANGLES = np.arctan2(LATTICE_DIRECTIONS[:, 1], LATTICE_DIRECTIONS[:, 0])
#: 32 headings: the 16 and (3, 1), (3, 2), (2, 3), (1, 3), ... between them (18.4, 33.7, 56.3, 71.6 deg
#: in the first quadrant): a slipping rover's best climb (about 32 deg off the fall line over the ground
#: on the 15 deg ramp, its slip angle turning it 5 deg further than the body) is between the 16's.
_EXTRA = [(q * a, r * b) for a, b in ((3, 1), (3, 2), (2, 3), (1, 3)) for q in (1, -1) for r in (1, -1)]
LATTICE_DIRECTIONS_FINE = np.array(sorted({tuple(int(v) for v in d) for d in LATTICE_DIRECTIONS} | set(_EXTRA),
                                          key=lambda d: math.atan2(d[1], d[0]) % (2.0 * math.pi)), dtype=float)
#: Default lattice spacing (m); our choice (the issue's reference lattice uses 1 m too).
DEFAULT_LATTICE_SPACING = 1.0
#: Default largest number of lattice points: a larger terrain gets a coarser lattice (spacing
#: sqrt(area / nodes)), which keeps the search under a second.
DEFAULT_LATTICE_NODES = 20_000
#: Default corridor (m) round an earlier route whose moves cost ``DEFAULT_LATTICE_PENALTY`` times
#: more in the next route's search (our choice: about two rover lengths, so that the next route
#: goes round the other side of what the first went round rather than beside it).
DEFAULT_LATTICE_CORRIDOR = 2.0
#: Default cost factor of the moves in an earlier route's corridor (our choice).
DEFAULT_LATTICE_PENALTY = 3.0


def lattice_routes(speed: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                   bounds: Sequence[float], start: Sequence[float], goal: Sequence[float], goal_tolerance: float,
                   *, rover: Rover, spacing: float = DEFAULT_LATTICE_SPACING, routes: int = 1,
                   max_turn: int = 2, sample: float = 0.1, corridor: float = DEFAULT_LATTICE_CORRIDOR,
                   penalty: float = DEFAULT_LATTICE_PENALTY,
                   max_nodes: int = DEFAULT_LATTICE_NODES,
                   directions: np.ndarray = LATTICE_DIRECTIONS) -> list[tuple[np.ndarray, float]]:
    """The fastest lattice routes from ``start`` to the goal disc under a speed cap (module docstring).

    Parameters
    ----------
    speed : callable (x, y, heading) -> m/s
        Vectorised speed cap (``heading_speed_cap(...).many``); 0 where there is no safe speed.
    bounds : (x0, y0, x1, y1), m
        Where lattice points may lie.
    start : (x, y, yaw), m, m, rad
    goal : (x, y), m
    goal_tolerance : float, m
    rover : Rover
        Its top speed and track (the turns' cost).
    spacing : float, m
        Lattice spacing (made coarser when the bounds hold more than ``max_nodes`` points).
    routes : int
        How many routes (the first the fastest; each next one avoids the earlier ones' corridors).
    max_turn : int
        Most heading steps (360 / len(directions) deg each, nominally: 22.5 deg of the 16) a move
        turns by; a turn of k steps is priced at k nominal steps.
    sample : float, m
        Spacing of the speed samples along a move.
    corridor, penalty : float, m and 1
        Moves whose end lies within ``corridor`` of an earlier route cost ``penalty`` times more
        in the next search.
    max_nodes : int
    directions : (nd, 2) array
        The headings, integer steps between lattice points in counter-clockwise order
        (:data:`LATTICE_DIRECTIONS`, or the 32 of :data:`LATTICE_DIRECTIONS_FINE`).

    Returns
    -------
    list of ((k, 2) array, float)
        Per route, its points (m) from the start to the lattice point nearest the goal rim, and
        its estimated duration (s, without the penalties); fewer (or none) when no route exists.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    spacing = check_positive("spacing", spacing, "m")
    routes = check_int_at_least("routes", routes, 1)
    max_turn = check_int_at_least("max_turn", max_turn, 1)
    dirs = np.asarray(directions, dtype=float)
    nd = len(dirs)
    angles = np.arctan2(dirs[:, 1], dirs[:, 0])
    x0, y0, x1, y1 = (float(v) for v in bounds)
    spacing = max(spacing, math.sqrt((x1 - x0) * (y1 - y0) / max_nodes))
    sx, sy, syaw = (float(v) for v in start[:3])
    gx, gy = float(goal[0]), float(goal[1])
    ox = sx - spacing * math.floor((sx - x0) / spacing)
    oy = sy - spacing * math.floor((sy - y0) / spacing)
    nx = int(math.floor((x1 - ox) / spacing - 1e-9)) + 1
    ny = int(math.floor((y1 - oy) / spacing - 1e-9)) + 1
    px = ox + np.tile(np.arange(nx), ny) * spacing
    py = oy + np.repeat(np.arange(ny), nx) * spacing
    n = px.size
    v_max = rover.max_speed
    half_track = 0.5 * rover.track
    # straight moves: the least cap along each (node, heading) move; 0: no move
    seg_time = np.full((n, nd), np.inf)
    for k in range(nd):
        dx, dy = dirs[k] * spacing
        length = math.hypot(dx, dy)
        s = np.linspace(0.0, 1.0, int(math.ceil(length / sample)) + 1)
        v = speed(px[:, None] + s * dx, py[:, None] + s * dy, np.full((1, s.size), angles[k])).min(axis=1)
        v = np.minimum(v, v_max)
        ok = v > 0.02 * v_max
        seg_time[ok, k] = length / v[ok]
    node_cap = np.minimum(speed(px[:, None], py[:, None], angles[None, :]), 0.5 * v_max)   # (n, nd)
    # the moves: state (node, k) -> (node + dir[k2], k2), |k2 - k| <= max_turn
    ii, jj = np.divmod(np.arange(n), nx)
    src, dst, cost, end_node = [], [], [], []
    for dk in range(-max_turn, max_turn + 1):
        turn = abs(dk) * (2.0 * math.pi / nd) * half_track          # a heading step's nominal angle
        for k in range(nd):
            k2 = (k + dk) % nd
            di, dj = int(dirs[k2, 1]), int(dirs[k2, 0])
            i2, j2 = ii + di, jj + dj
            ok = (i2 >= 0) & (i2 < ny) & (j2 >= 0) & (j2 < nx) & np.isfinite(seg_time[:, k2])
            if dk:
                ok &= node_cap[:, k] > 0.02 * v_max
            q = np.flatnonzero(ok)
            t = seg_time[q, k2] + (turn / node_cap[q, k] if dk else 0.0)
            src.append(q * nd + k)
            dst.append((i2[q] * nx + j2[q]) * nd + k2)
            cost.append(t)
            end_node.append(i2[q] * nx + j2[q])
    src, dst, cost, end_node = (np.concatenate(a) for a in (src, dst, cost, end_node))
    # a source joined to the start node's headings (a turn on the spot's time: an estimate), a sink
    # joined from the nodes near the goal rim (the rest of the way at top speed)
    s_node = int(round((sy - oy) / spacing)) * nx + int(round((sx - ox) / spacing))
    source, sink = nd * n, nd * n + 1
    dth = np.abs((angles - syaw + math.pi) % (2.0 * math.pi) - math.pi)
    rim = np.hypot(px - gx, py - gy) - 0.8 * goal_tolerance
    near = np.flatnonzero(rim < spacing)
    if not near.size:
        return []
    tail = np.maximum(rim[near], 0.0) / v_max
    src0 = np.concatenate([np.full(nd, source), np.repeat(near * nd, nd) + np.tile(np.arange(nd), near.size), src])
    dst0 = np.concatenate([s_node * nd + np.arange(nd), np.full(nd * near.size, sink), dst])
    cost0 = np.concatenate([dth * half_track / (0.5 * v_max), np.repeat(tail, nd), cost])
    base = cost0.copy()
    ends = np.concatenate([np.full(nd, s_node), np.full(nd * near.size, -1), end_node])
    weight = np.ones(n)
    unpenalised = csr_matrix((np.maximum(base, 1e-9), (src0, dst0)), shape=(nd * n + 2, nd * n + 2))
    out: list[tuple[np.ndarray, float]] = []
    for _ in range(routes):
        w = base * np.where(ends >= 0, weight[np.maximum(ends, 0)], 1.0)
        graph = csr_matrix((np.maximum(w, 1e-9), (src0, dst0)), shape=(nd * n + 2, nd * n + 2))
        dist, pred = dijkstra(graph, indices=source, return_predecessors=True)
        if not math.isfinite(dist[sink]):
            break
        chain = []
        v = int(pred[sink])
        while v != source and v >= 0:
            chain.append(v // nd)
            v = int(pred[v])
        chain.reverse()
        nodes = [c for m, c in enumerate(chain) if m == 0 or c != chain[m - 1]]
        pts = np.column_stack([px[nodes], py[nodes]])
        pts[0] = (sx, sy)
        # the estimate without penalties: the chosen moves' own costs (each (state, state) pair
        # is one move: no duplicates in the graph)
        states = [sink]
        while states[-1] != source:
            states.append(int(pred[states[-1]]))
        states.reverse()
        out.append((pts, float(sum(unpenalised[a, b] for a, b in zip(states[:-1], states[1:])))))
        near_route = np.isfinite(cKDTree(pts).query(np.column_stack([px, py]), distance_upper_bound=corridor)[0])
        weight = np.where(near_route, weight * penalty, weight)
    return out
