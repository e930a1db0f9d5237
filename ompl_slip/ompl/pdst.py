"""Path-Directed Subdivision Tree (PDST) as a Python ``ob.Planner``.

Ladd & Kavraki, "Fast tree-based exploration of state space for robots with dynamics",
WAFR 2004 (and "Motion planning in the presence of drift, underactuation and discrete system
changes", RSS 2005).

The tree is a set of *paths* (propagated controls). A binary space partition (BSP) over a
projection of the state (x, y by default) splits every path into *segments* that each lie in one
cell. Each iteration

    1. takes the segment with the lowest score ``priority / cell volume`` from a priority queue
       and doubles its priority (``p <- 2 p + 1``), so repeatedly chosen segments fade; with
       probability ``voronoi_bias`` (a departure, see below) it takes instead the end of the path
       nearest to a random target (a goal sample with probability ``goal_bias``, else uniform)
       and treats the segment holding it the same way;
    2. picks a uniformly random point along that segment (the path's end after a Voronoi
       selection) and propagates from it: towards a random target, the best of
       ``control_samples`` random (control, duration) pairs, the one ending closest to the target
       (OMPL's PDST steers with ``DirectedControlSampler::sampleTo`` towards a uniform or, with
       probability ``goal_bias``, goal sample; its ``SimpleDirectedControlSampler`` keeps the
       closest of k, by default 1); towards the goal, the best of ``goal_control_samples`` by
       goal distance. The new path stops at its first invalid step, and is kept if it has at
       least the minimum duration;
    3. inserts the new path (its segments get the iteration number as priority, so newer paths
       come later) and splits the selected segment's cell in half along the next dimension,
       re-splitting the segments it held.

Sampled cells therefore shrink where the tree has been. The goal is tested at every step of a new
path (the path is cut at the first step that satisfies it). Stops at the first exact solution
(PDST is not an optimising planner).

Where the defaults depart from the paper, and why
-------------------------------------------------
PDST's selection keeps the tree's segments at about equal scores, so it picks regions in
proportion to the segments they hold: where the tree is dense (and its cells finely split, which
cuts every path crossing them into more segments) it is picked more, and nothing pulls it past
its frontier. On ``terrains/slope15`` the rover can cross the ramp's upper and lower edges only
below about 0.03 m/s at 80 kg (0.01-0.02 m/s at 50 kg), a few per cent of the uniformly sampled
controls, so crossing needs many attempts right at the edge. The published PDST kept ~60% of
its selections in the explored flat band below the ramp and solved 0 of 20 seeds at 50 kg and
2 of 20 at 80 kg within 10 s (``benchmarks/bench_python_planners.py``; ``--published`` gives
that algorithm); ``control_samples=10`` alone solved 2 of 3 seeds at 80 kg within 15,000
iterations (~0.7 ms each).

``voronoi_bias`` adds RRT's pull towards unexplored space for part of the selections (the
segment so chosen fades and its cell is split as PDST does, so the subdivision invariants hold),
and ``control_samples`` makes each expansion at an edge likely to hold one of the rare safe
controls. Median CPU time to a solution at 50 kg (all of 4-10 seeds solved): voronoi_bias 0.5
with 1 control 2.1 s; 0.25 / 5 controls 1.5 s; 0.5 / 5 0.7 s; 0.5 / 10 0.6 s; 0.75 / 10 0.4 s;
1.0 / 5 (no queue selection left) 0.4 s. The defaults, 0.5 and 10, keep half of the selections
PDST's own: 20 of 20 seeds at 50 and 80 kg, median 0.7 s and 0.2 s. ``PDST.PUBLISHED`` holds the
paper's settings (``voronoi_bias=0``, one random control).
"""

from __future__ import annotations

import heapq
import logging
import math
from typing import Callable, Sequence

from ompl import base as ob
from ompl import control as oc

from ompl_slip.errors import ParameterError
from ompl_slip.validation import check_int_at_least, check_probability
from ompl_slip.ompl.python_planner import PythonControlPlanner

__all__ = ["PDST"]

log = logging.getLogger(__name__)

ProjectionFn = Callable[[float, float, float], Sequence[float]]


class PDST(PythonControlPlanner):
    """Path-Directed Subdivision Tree.

    Parameters
    ----------
    si : oc.SpaceInformation
    seed : int or None
        Seed of the planner's generator (see :class:`PythonControlPlanner`).
    name : str
    goal_bias : float
        OMPL's ``goal_bias`` (default 0.05): probability of a goal-directed expansion.
    goal_control_samples : int
        Random controls tried in a goal-directed expansion; the one ending closest to the goal is
        kept (OMPL's SimpleDirectedControlSampler with k samples). Default 10.
    control_samples : int
        Random (control, duration) pairs tried in an expansion towards a uniform target; the one
        ending closest to it (in the space's metric) is kept. Default 10; 1: one random control
        (OMPL's default directed sampler).
    voronoi_bias : float
        Probability of selecting the path end nearest to a random target instead of the priority
        queue's top segment. Default 0.5; 0: PDST as published (module notes).
    projection : callable or None
        ``projection(x, y, yaw) -> sequence of k floats``; None: (x, y).
    projection_bounds : (low, high) or None
        Bounds of the projection (required with ``projection``); None: the SE2 position bounds.
    max_iterations : int or None
        Per-solve iteration budget.
    """

    PUBLISHED = {"control_samples": 1, "voronoi_bias": 0.0}

    def __init__(self, si: "oc.SpaceInformation", *, seed: int | None = None, name: str = "pyPDST",
                 goal_bias: float = 0.05, goal_control_samples: int = 10,
                 projection: ProjectionFn | None = None,
                 projection_bounds: tuple[Sequence[float], Sequence[float]] | None = None,
                 max_iterations: int | None = None, control_samples: int = 10,
                 voronoi_bias: float = 0.5) -> None:
        super().__init__(si, name, seed=seed, goal_bias=goal_bias, max_iterations=max_iterations,
                         control_samples=control_samples)
        self.setVoronoiBias(voronoi_bias)
        self.setGoalControlSamples(goal_control_samples)
        self.setProjection(projection, projection_bounds)
        self._reset()

    # -- parameters -------------------------------------------------------------------------------
    def setGoalControlSamples(self, k: int) -> None:
        """Random controls tried per goal-directed expansion (>= 1)."""
        self._goal_controls = check_int_at_least("goal_control_samples", k, 1)

    def getGoalControlSamples(self) -> int:
        return self._goal_controls

    def setVoronoiBias(self, p: float) -> None:
        """Probability of an RRT-like selection (the path end nearest to a random target) instead
        of the priority queue's top segment (0: PDST as published)."""
        self._voronoi_bias = check_probability("voronoi_bias", p)

    def getVoronoiBias(self) -> float:
        return self._voronoi_bias

    def setProjection(self, projection: ProjectionFn | None,
                      bounds: tuple[Sequence[float], Sequence[float]] | None = None) -> None:
        """Set the projection the BSP subdivides (None: x, y with the state-space bounds)."""
        if projection is not None and not callable(projection):
            raise ParameterError(f"projection: expected a callable or None, got {type(projection).__name__}")
        if projection is not None and bounds is None:
            raise ParameterError("projection_bounds: required with a custom projection, got None")
        if bounds is not None:
            lo, hi = (tuple(float(v) for v in b) for b in bounds)
            if len(lo) != len(hi) or not lo or any(not h > l for l, h in zip(lo, hi)):
                raise ParameterError(f"projection_bounds: expected (low, high) with low < high per "
                                     f"dimension, got {bounds!r}")
            bounds = (lo, hi)
        self._projection = projection
        self._projection_bounds = bounds

    # -- data structures ------------------------------------------------------------------------------
    def _reset(self) -> None:
        # paths ("edges"): one propagated control each
        self._e_start: list = []      # OMPL state at step 0
        self._e_end: list = []        # OMPL state at the last step
        self._e_parent: list[int] = []
        self._e_pstep: list[int] = []  # step along the parent where this path starts
        self._e_ctrl: list[list[float]] = []
        self._e_steps: list[int] = []
        self._e_xyt: list[list[tuple]] = []  # (x, y, yaw) at steps 0..steps
        self._e_pts: list[list[tuple]] = []  # projections at steps 0..steps (the same list for x, y)
        # segments: points lo..hi (inclusive) of one path, inside one cell
        self._s_edge: list[int] = []
        self._s_lo: list[int] = []
        self._s_hi: list[int] = []
        self._s_prio: list[float] = []
        self._s_cell: list[int] = []
        self._s_ver: list[int] = []
        # BSP cells
        self._c_lo: list[tuple] = []
        self._c_hi: list[tuple] = []
        self._c_dim: list[int] = []
        self._c_val: list[float] = []
        self._c_left: list[int] = []
        self._c_right: list[int] = []
        self._c_vol: list[float] = []
        self._c_segs: list[list[int]] = []
        self._heap: list[tuple] = []
        self._seq = 0
        self._iteration = 0            # solutions are keyed (path, step)
        self._bsp_ready = False
        self._e_segs: list[list[int]] = []   # segments of each path
        self._ends = None                    # SE2Index over path end states (Voronoi selection)

    def _clear(self) -> None:
        super()._clear()
        self._reset()

    def _new_cell(self, lo: tuple, hi: tuple, dim: int, vol: float) -> int:
        self._c_lo.append(lo)
        self._c_hi.append(hi)
        self._c_dim.append(dim)
        self._c_val.append(math.nan)
        self._c_left.append(-1)
        self._c_right.append(-1)
        self._c_vol.append(vol)
        self._c_segs.append([])
        return len(self._c_lo) - 1

    def _init_bsp(self) -> None:
        if self._projection_bounds is not None:
            lo, hi = self._projection_bounds
        else:
            lo, hi = self._space.low, self._space.high
        self._k = len(lo)
        self._new_cell(tuple(lo), tuple(hi), 0, 1.0)
        self._bsp_ready = True

    def _project(self, x: float, y: float, yaw: float) -> tuple:
        if self._projection is None:
            return (x, y)
        return tuple(float(v) for v in self._projection(x, y, yaw))

    def _stab(self, p: Sequence[float]) -> int:
        c = 0
        left, right, dim, val = self._c_left, self._c_right, self._c_dim, self._c_val
        while left[c] >= 0:
            c = left[c] if p[dim[c]] < val[c] else right[c]
        return c

    def _push(self, s: int) -> None:
        self._s_ver[s] += 1
        self._seq += 1
        heapq.heappush(self._heap, (self._s_prio[s] / self._c_vol[self._s_cell[s]], self._seq, s, self._s_ver[s]))

    def _new_segment(self, e: int, lo: int, hi: int, prio: float, cell: int) -> int:
        self._s_edge.append(e)
        self._s_lo.append(lo)
        self._s_hi.append(hi)
        self._s_prio.append(prio)
        self._s_cell.append(cell)
        self._s_ver.append(0)
        s = len(self._s_edge) - 1
        self._c_segs[cell].append(s)
        self._e_segs[e].append(s)
        self._push(s)
        return s

    def _add_edge(self, start, end, parent: int, pstep: int, ctrl: list[float], steps: int,
                  xyt: list[tuple]) -> int:
        self._e_start.append(start)
        self._e_end.append(end)
        self._e_parent.append(parent)
        self._e_pstep.append(pstep)
        self._e_ctrl.append(ctrl)
        self._e_steps.append(steps)
        self._e_xyt.append(xyt)
        if self._projection is None:
            self._e_pts.append(xyt)   # the BSP reads dimensions 0 and 1 only
        else:
            self._e_pts.append([self._project(*q) for q in xyt])
        self._e_segs.append([])
        if self._ends is None:
            self._ends = self._new_index()
        self._ends.add(*xyt[-1])
        return len(self._e_steps) - 1

    def _place_edge(self, e: int, prio: float) -> None:
        """Insert path ``e`` (points 1..steps; 0..0 for a root) as segments of the leaf cells it crosses."""
        rows = self._e_pts[e]
        n = self._e_steps[e]
        if n == 0:
            self._new_segment(e, 0, 0, prio, self._stab(rows[0]))
            return
        cell = self._stab(rows[1])
        lo_c, hi_c = self._c_lo[cell], self._c_hi[cell]
        first = 1
        for i in range(2, n + 1):
            p = rows[i]
            inside = True
            for d in range(self._k):
                if not lo_c[d] <= p[d] < hi_c[d]:
                    inside = False
                    break
            if inside:
                continue
            c = self._stab(p)
            if c == cell:
                continue
            self._new_segment(e, first, i - 1, prio, cell)
            cell, first = c, i
            lo_c, hi_c = self._c_lo[cell], self._c_hi[cell]
        self._new_segment(e, first, n, prio, cell)

    def _subdivide(self, cell: int) -> None:
        """Split ``cell`` at the middle of its split dimension; re-split the segments it held."""
        d = self._c_dim[cell]
        lo, hi = self._c_lo[cell], self._c_hi[cell]
        v = 0.5 * (lo[d] + hi[d])
        nd = (d + 1) % self._k
        vol = 0.5 * self._c_vol[cell]
        left = self._new_cell(lo, hi[:d] + (v,) + hi[d + 1:], nd, vol)
        right = self._new_cell(lo[:d] + (v,) + lo[d + 1:], hi, nd, vol)
        self._c_val[cell] = v
        self._c_left[cell] = left
        self._c_right[cell] = right
        segs, self._c_segs[cell] = self._c_segs[cell], []
        for s in segs:
            e, a, b = self._s_edge[s], self._s_lo[s], self._s_hi[s]
            rows = self._e_pts[e]
            side = rows[a][d] >= v
            first = True
            start = a
            for i in range(a + 1, b + 2):
                if i <= b and (rows[i][d] >= v) == side:
                    continue
                c = right if side else left   # run start..i-1 lies on one side
                if first:
                    self._s_hi[s] = i - 1
                    self._s_cell[s] = c
                    self._c_segs[c].append(s)
                    self._push(s)
                    first = False
                else:
                    self._new_segment(e, start, i - 1, self._s_prio[s], c)
                if i <= b:
                    start, side = i, not side

    def _pop_top(self) -> int:
        heap, ver = self._heap, self._s_ver
        while True:
            _, _, s, v = heap[0]
            if v == ver[s]:
                return s
            heapq.heappop(heap)

    # -- statistics -------------------------------------------------------------------------------------
    @property
    def num_paths(self) -> int:
        """Propagated controls in the tree (roots included)."""
        return len(self._e_steps)

    @property
    def num_segments(self) -> int:
        return len(self._s_edge)

    @property
    def num_cells(self) -> int:
        """Cells of the BSP (leaves and internal)."""
        return len(self._c_lo)

    def leaf_cells(self) -> list[int]:
        return [c for c in range(len(self._c_lo)) if self._c_left[c] < 0]

    def check_invariants(self) -> None:
        """Raise AssertionError unless every segment's points lie in its (leaf) cell, the
        segments of each path cover its points exactly once and every segment has one live
        priority-queue entry with score priority / cell volume (a test hook)."""
        covered: dict[int, list[tuple[int, int]]] = {}
        for s in range(len(self._s_edge)):
            c = self._s_cell[s]
            assert self._c_left[c] < 0, f"segment {s} in internal cell {c}"
            assert s in self._c_segs[c], f"segment {s} not listed in cell {c}"
            e, a, b = self._s_edge[s], self._s_lo[s], self._s_hi[s]
            for p in self._e_pts[e][a:b + 1]:
                assert self._stab(p) == c, f"segment {s} point {p} not in cell {c}"
            covered.setdefault(e, []).append((a, b))
        live = {}
        for score, _, s, v in self._heap:
            if v == self._s_ver[s]:
                assert s not in live, f"segment {s} has two live queue entries"
                live[s] = score
        assert set(live) == set(range(len(self._s_edge))), "a segment is missing from the priority queue"
        for s, score in live.items():
            assert score == self._s_prio[s] / self._c_vol[self._s_cell[s]], f"segment {s}: stale score"
        for e, runs in covered.items():
            runs.sort()
            n = self._e_steps[e]
            expect = 0 if n == 0 else 1
            for a, b in runs:
                assert a == expect, f"path {e}: gap or overlap at {a} (expected {expect})"
                expect = b + 1
            assert expect == n + 1, f"path {e}: covered up to {expect - 1}, has {n} steps"

    # -- planning ---------------------------------------------------------------------------------------
    def _state_at(self, e: int, k: int, out) -> "ob.State":
        """The state at step ``k`` of path ``e`` (re-propagated; the end state is stored)."""
        if k == self._e_steps[e]:
            return self._e_end[e]
        if k == 0:
            return self._e_start[e]
        if not self._space.compound:   # an SE2 state is its (x, y, yaw): write the recorded step
            x, y, yaw = self._e_xyt[e][k]
            out.setX(x)
            out.setY(y)
            out.setYaw(yaw)
            return out
        self._write_control(self._ctrl_scratch, self._e_ctrl[e])
        self._si.propagate(self._e_start[e], self._ctrl_scratch, k, out)
        return out

    def _path_to(self, e: int, k: int) -> "oc.PathControl":
        """PathControl from the root to step ``k`` of path ``e``."""
        chain = []
        while self._e_parent[e] >= 0:
            chain.append((e, k))
            e, k = self._e_parent[e], self._e_pstep[e]
        chain.reverse()
        states = [self._e_start[e]]
        controls, steps = [], []
        for i, (ei, ki) in enumerate(chain):
            if i + 1 < len(chain):
                states.append(self._e_start[chain[i + 1][0]])
            elif ki == self._e_steps[ei]:
                states.append(self._e_end[ei])
            else:
                s = self._si.allocState()
                self._write_control(self._ctrl_scratch, self._e_ctrl[ei])
                self._si.propagate(self._e_start[ei], self._ctrl_scratch, ki, s)
                states.append(s)
            controls.append(self._e_ctrl[ei])
            steps.append(ki)
        return self._make_path(states, controls, steps)

    # -- the search (solve() is the base class's) ------------------------------------------------
    def _initialize(self, starts, goal, ptc):
        if not self._bsp_ready:
            self._init_bsp()
        read = self._read
        for s in starts:
            x, y, yaw = read(s)
            e = self._add_edge(s, s, -1, -1, [0.0] * self._ctrl_dim, 0, [(x, y, yaw)])
            self._place_edge(e, 0.0)
            ok, dist = goal.check(s)
            if ok:
                self._found_exact((e, 0), dist)
            else:
                self._offer_approximate((e, 0), dist)
        if not self._e_steps:
            return self._no_start()
        return None

    def _solution_path(self, key) -> "oc.PathControl":
        return self._path_to(*key)

    def _statistics(self) -> dict:
        return {"paths": self.num_paths, "segments": self.num_segments, "cells": self.num_cells}

    def _grow(self, goal, ptc, budget) -> int:
        """PDST's loop until an exact solution: select a segment, propagate from a point on it,
        add the new path, subdivide the selected segment's cell."""
        si = self._si
        read = self._read
        check = goal.check
        u = self._uniform
        goal_bias = self._goal_bias
        goal_sampling = goal.can_sample()
        propagate_valid = si.propagateWhileValid
        ctrl = self._ctrl_work
        scratch = si.allocState()
        trial = si.allocState()
        spare = si.allocState()
        best = self._propagate_best
        n_controls = self._control_samples
        voronoi = self._voronoi_bias
        gstate = si.allocState()
        goal_k = self._goal_controls

        def goal_distance(state):
            return check(state)[1]

        step_a = si.allocState()
        step_b = si.allocState()
        iterations = 0
        while iterations < budget and not ptc():
            iterations += 1
            target = None
            if voronoi > 0.0 and u() < voronoi:
                # RRT-like selection: the path end nearest to a random target
                if goal_sampling and u() < goal_bias:
                    goal.sample(gstate)
                    target = read(gstate)
                else:
                    target = self._sample_uniform_xyt()
                e = self._ends.nearest(target)[0]
                k = self._e_steps[e]
                s = next(g for g in self._e_segs[e] if self._s_lo[g] <= k <= self._s_hi[g])
            else:
                s = self._pop_top()
                e, a, b = self._s_edge[s], self._s_lo[s], self._s_hi[s]
                k = a + min(b - a, int((b - a + 1) * u()))
            self._s_prio[s] = 2.0 * self._s_prio[s] + 1.0
            self._push(s)
            start = self._state_at(e, k, scratch)

            # choose the control and duration
            if target is not None:
                vals, n, trial, spare = best(start, ctrl, trial, spare, target=target)
                if vals is None:
                    continue
            elif goal_sampling and u() < goal_bias:
                vals, n, trial, spare = best(start, ctrl, trial, spare, score=goal_distance, k=goal_k)
                if vals is None:
                    continue
            elif n_controls > 1:
                vals, n, trial, spare = best(start, ctrl, trial, spare, target=self._sample_uniform_xyt())
                if vals is None:
                    continue
            else:
                vals = self._sampler.control(ctrl)
                n = self._sampler.steps()

            # propagate step by step, recording projections; stop at an invalid step or the goal
            cur = start
            rows = [read(cur)]
            reached = False
            best_d, best_k = math.inf, 0
            nxt = step_a
            for i in range(1, n + 1):
                if propagate_valid(cur, ctrl, 1, nxt) != 1:
                    break
                x, y, yaw = read(nxt)
                rows.append((x, y, yaw))
                cur, nxt = nxt, (step_b if nxt is step_a else step_a)
                ok, d = check(cur)
                if d < best_d:
                    best_d, best_k = d, i
                if ok:
                    reached = True
                    break
            steps = len(rows) - 1
            if steps < self._min_steps:
                continue
            new_start = si.allocState()
            si.copyState(new_start, start)
            end = si.allocState()
            si.copyState(end, cur)
            self._iteration += 1
            ne = self._add_edge(new_start, end, e, k, vals, steps, rows)
            self._place_edge(ne, float(self._iteration))
            if reached:
                self._found_exact((ne, steps), best_d)
                break
            self._offer_approximate((ne, best_k), best_d)
            self._subdivide(self._s_cell[s])

        return iterations
