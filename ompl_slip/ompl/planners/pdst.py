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
from ompl_slip.validation import check_probability
from ompl_slip.ompl.planners.python_planner import PythonControlPlanner, at_least, planner_param

__all__ = ["PDST", "Cell", "Motion", "Path"]

log = logging.getLogger(__name__)

ProjectionFn = Callable[[float, float, float], Sequence[float]]


class Path:
    """One propagated control of the tree: from ``start`` (step 0, at step ``pstep`` of
    ``parent``; None for a root) for ``steps`` steps to ``end``, with its recorded (x, y, yaw) per
    step, their projections, and the :class:`Motion` pieces it is split into."""

    __slots__ = ("start", "end", "parent", "pstep", "control", "steps", "xyt", "pts", "motions")

    def __init__(self, start, end, parent: "Path | None", pstep: int, control: list[float], steps: int,
                 xyt: list[tuple], pts: list[tuple]) -> None:
        self.start, self.end, self.parent, self.pstep = start, end, parent, pstep
        self.control, self.steps, self.xyt, self.pts = control, steps, xyt, pts
        self.motions: list[Motion] = []


class Motion:
    """A piece of a :class:`Path`, steps ``lo``..``hi`` inside one leaf ``cell``, with its selection
    ``priority`` (OMPL's ``PDST::Motion``); ``version`` marks its live priority-queue entry."""

    __slots__ = ("path", "lo", "hi", "priority", "cell", "version")

    def __init__(self, path: Path, lo: int, hi: int, priority: float, cell: "Cell") -> None:
        self.path, self.lo, self.hi, self.priority, self.cell = path, lo, hi, priority, cell
        self.version = 0


class Cell:
    """A cell of the binary space partition of the projection (OMPL's ``PDST::Cell``): bounds
    ``lo``..``hi``, ``volume`` relative to the root, split at ``value`` along ``dim`` into
    ``left`` (below) and ``right`` once subdivided; a leaf holds its ``motions``."""

    __slots__ = ("lo", "hi", "dim", "value", "left", "right", "volume", "motions")

    def __init__(self, lo: tuple, hi: tuple, dim: int, volume: float) -> None:
        self.lo, self.hi, self.dim, self.volume = lo, hi, dim, volume
        self.value = math.nan
        self.left: Cell | None = None
        self.right: Cell | None = None
        self.motions: list[Motion] = []

    def stab(self, p: Sequence[float]) -> "Cell":
        """The leaf cell below this one that contains the projected point ``p``."""
        c = self
        while c.left is not None:
            c = c.left if p[c.dim] < c.value else c.right
        return c

    def subdivide(self, k: int) -> list[Motion]:
        """Split at the middle of the split dimension into two halves (split next along the
        following of ``k`` dimensions); returns the motions this cell held, for re-splitting."""
        d = self.dim
        lo, hi = self.lo, self.hi
        v = 0.5 * (lo[d] + hi[d])
        nd = (d + 1) % k
        vol = 0.5 * self.volume
        self.left = Cell(lo, hi[:d] + (v,) + hi[d + 1:], nd, vol)
        self.right = Cell(lo[:d] + (v,) + lo[d + 1:], hi, nd, vol)
        self.value = v
        held, self.motions = self.motions, []
        return held


class PDST(PythonControlPlanner):
    """Path-Directed Subdivision Tree.

    Parameters
    ----------
    si, seed, name
        As :class:`PythonControlPlanner` (``seed``: of the planner's generator).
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
    setGoalControlSamples, getGoalControlSamples = planner_param(
        "goal_control_samples", at_least(1), "Random controls tried per goal-directed expansion (>= 1).")
    setVoronoiBias, getVoronoiBias = planner_param(
        "voronoi_bias", check_probability,
        "Probability of an RRT-like selection (the path end nearest to a random target) instead of "
        "the priority queue's top segment (0: PDST as published).")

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
        self._paths: list[Path] = []        # every propagated control, in the order added
        self._motions: list[Motion] = []    # every piece of a path inside one cell
        self._cells: list[Cell] = []        # the BSP, root first
        self._root: Cell | None = None
        self._heap: list[tuple] = []        # (priority / volume, sequence, motion, motion's version)
        self._seq = 0
        self._iteration = 0            # solutions are keyed (path, step)
        self._ends = None              # SE2Index over path end states (Voronoi selection)

    def _clear(self) -> None:
        super()._clear()
        self._reset()

    def _init_bsp(self) -> None:
        if self._projection_bounds is not None:
            lo, hi = self._projection_bounds
        else:
            lo, hi = self._space.low, self._space.high
        self._k = len(lo)
        self._root = Cell(tuple(lo), tuple(hi), 0, 1.0)
        self._cells.append(self._root)

    def _project(self, x: float, y: float, yaw: float) -> tuple:
        if self._projection is None:
            return (x, y)
        return tuple(float(v) for v in self._projection(x, y, yaw))

    def _push(self, m: "Motion") -> None:
        """(Re)queue ``m`` with score priority / cell volume; older entries of it go stale."""
        m.version += 1
        self._seq += 1
        heapq.heappush(self._heap, (m.priority / m.cell.volume, self._seq, m, m.version))

    def _add_motion(self, path: "Path", lo: int, hi: int, priority: float, cell: "Cell") -> "Motion":
        m = Motion(path, lo, hi, priority, cell)
        self._motions.append(m)
        cell.motions.append(m)
        path.motions.append(m)
        self._push(m)
        return m

    def _add_path(self, start, end, parent: "Path | None", pstep: int, ctrl: list[float], steps: int,
                  xyt: list[tuple]) -> "Path":
        pts = xyt if self._projection is None else [self._project(*q) for q in xyt]  # the BSP reads dims 0, 1
        path = Path(start, end, parent, pstep, ctrl, steps, xyt, pts)
        self._paths.append(path)
        if self._ends is None:
            self._ends = self._new_index()
        self._ends.add(*xyt[-1])
        return path

    def _place_path(self, path: "Path", prio: float) -> None:
        """Insert ``path`` (points 1..steps; 0..0 for a root) as motions of the leaf cells it crosses."""
        rows = path.pts
        n = path.steps
        stab = self._root.stab
        if n == 0:
            self._add_motion(path, 0, 0, prio, stab(rows[0]))
            return
        cell = stab(rows[1])
        lo_c, hi_c = cell.lo, cell.hi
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
            c = stab(p)
            if c is cell:
                continue
            self._add_motion(path, first, i - 1, prio, cell)
            cell, first = c, i
            lo_c, hi_c = cell.lo, cell.hi
        self._add_motion(path, first, n, prio, cell)

    def _subdivide(self, cell: "Cell") -> None:
        """:meth:`Cell.subdivide`, then re-split the motions the cell held between its halves."""
        held = cell.subdivide(self._k)
        left, right = cell.left, cell.right
        self._cells += (left, right)
        d, v = cell.dim, cell.value
        for m in held:
            path, a, b = m.path, m.lo, m.hi
            rows = path.pts
            side = rows[a][d] >= v
            first = True
            start = a
            for i in range(a + 1, b + 2):
                if i <= b and (rows[i][d] >= v) == side:
                    continue
                c = right if side else left   # run start..i-1 lies on one side
                if first:
                    m.hi = i - 1
                    m.cell = c
                    c.motions.append(m)
                    self._push(m)
                    first = False
                else:
                    self._add_motion(path, start, i - 1, m.priority, c)
                if i <= b:
                    start, side = i, not side

    def _pop_top(self) -> "Motion":
        """The queued motion of lowest score (stale heap entries are dropped on the way)."""
        heap = self._heap
        while True:
            _, _, m, v = heap[0]
            if v == m.version:
                return m
            heapq.heappop(heap)

    # -- statistics -------------------------------------------------------------------------------------
    @property
    def num_paths(self) -> int:
        """Propagated controls in the tree (roots included)."""
        return len(self._paths)

    @property
    def num_segments(self) -> int:
        """Motions: pieces of the paths, each inside one leaf cell."""
        return len(self._motions)

    @property
    def num_cells(self) -> int:
        """Cells of the BSP (leaves and internal)."""
        return len(self._cells)

    def leaf_cells(self) -> list["Cell"]:
        return [c for c in self._cells if c.left is None]

    def check_invariants(self) -> None:
        """Raise AssertionError unless every motion's points lie in its (leaf) cell, the
        motions of each path cover its points exactly once and every motion has one live
        priority-queue entry with score priority / cell volume (a test hook)."""
        covered: dict[int, list[tuple[int, int]]] = {}
        for s, m in enumerate(self._motions):
            c = m.cell
            assert c.left is None, f"motion {s} in an internal cell"
            assert any(x is m for x in c.motions), f"motion {s} not listed in its cell"
            for p in m.path.pts[m.lo:m.hi + 1]:
                assert self._root.stab(p) is c, f"motion {s} point {p} not in its cell"
            covered.setdefault(id(m.path), []).append((m.lo, m.hi))
        live = {}
        for score, _, m, v in self._heap:
            if v == m.version:
                assert id(m) not in live, "a motion has two live queue entries"
                live[id(m)] = (m, score)
        assert len(live) == len(self._motions), "a motion is missing from the priority queue"
        for m, score in live.values():
            assert score == m.priority / m.cell.volume, "stale score"
        for path in self._paths:
            runs = sorted(covered[id(path)])
            expect = 0 if path.steps == 0 else 1
            for a, b in runs:
                assert a == expect, f"gap or overlap at {a} (expected {expect})"
                expect = b + 1
            assert expect == path.steps + 1, f"path covered up to {expect - 1}, has {path.steps} steps"

    # -- planning ---------------------------------------------------------------------------------------
    def _state_at(self, path: "Path", k: int, out) -> "ob.State":
        """The state at step ``k`` of ``path`` (re-propagated; the end state is stored)."""
        if k == path.steps:
            return path.end
        if k == 0:
            return path.start
        if not self._space.compound:   # an SE2 state is its (x, y, yaw): write the recorded step
            x, y, yaw = path.xyt[k]
            out.setX(x)
            out.setY(y)
            out.setYaw(yaw)
            return out
        self._write_control(self._ctrl_scratch, path.control)
        self._si.propagate(path.start, self._ctrl_scratch, k, out)
        return out

    def _path_to(self, path: "Path", k: int) -> "oc.PathControl":
        """PathControl from the root to step ``k`` of ``path``."""
        chain = []
        while path.parent is not None:
            chain.append((path, k))
            path, k = path.parent, path.pstep
        chain.reverse()
        states = [path.start]
        controls, steps = [], []
        for i, (pi, ki) in enumerate(chain):
            if i + 1 < len(chain):
                states.append(chain[i + 1][0].start)
            elif ki == pi.steps:
                states.append(pi.end)
            else:
                s = self._si.allocState()
                self._write_control(self._ctrl_scratch, pi.control)
                self._si.propagate(pi.start, self._ctrl_scratch, ki, s)
                states.append(s)
            controls.append(pi.control)
            steps.append(ki)
        return self._make_path(states, controls, steps)

    # -- the search (solve() is the base class's) ------------------------------------------------
    def _initialize(self, starts, goal, ptc):
        if self._root is None:
            self._init_bsp()
        read = self._read
        for s in starts:
            x, y, yaw = read(s)
            e = self._add_path(s, s, None, -1, [0.0] * self._ctrl_dim, 0, [(x, y, yaw)])
            self._place_path(e, 0.0)
            ok, dist = goal.check(s)
            if ok:
                self._found_exact((e, 0), dist)
            else:
                self._offer_approximate((e, 0), dist)
        if not self._paths:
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
        goal_k = self._goal_control_samples

        def goal_distance(state):
            return check(state)[1]

        step_a = si.allocState()
        step_b = si.allocState()
        paths, pop_top, push, state_at = self._paths, self._pop_top, self._push, self._state_at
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
                e = paths[self._ends.nearest(target)[0]]
                k = e.steps
                m = next(g for g in e.motions if g.lo <= k <= g.hi)
            else:
                m = pop_top()
                e, a, b = m.path, m.lo, m.hi
                k = a + min(b - a, int((b - a + 1) * u()))
            m.priority = 2.0 * m.priority + 1.0
            push(m)
            start = state_at(e, k, scratch)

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
            ne = self._add_path(new_start, end, e, k, vals, steps, rows)
            self._place_path(ne, float(self._iteration))
            if reached:
                self._found_exact((ne, steps), best_d)
                break
            self._offer_approximate((ne, best_k), best_d)
            self._subdivide(m.cell)

        return iterations
