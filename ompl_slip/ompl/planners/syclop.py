"""Syclop (SyclopRRT, SyclopEST) as Python ``ob.Planner`` subclasses, with their own decomposition.

Plaku, Kavraki & Vardi, "Motion planning with dynamics by a synergistic combination of layers of
planning", IEEE T-RO 26(3), 2010.

Two layers:

* **High level** over a :class:`GridDecomposition` of (x, y): a *lead*, a sequence of adjacent
  regions from a start region to a goal region, is the shortest path in the region graph
  (Dijkstra) with probability ``prob_shortest_path_lead``, else a random depth-first path. The
  cost of the edge (r, s) is ``(1 + sel^2) / (1 + conn^2) * alpha(r) * alpha(s)`` with
  ``alpha(t) = 1 / ((1 + cov(t)) * freeVol(t)^4)``, where ``sel`` counts lead inclusions (before
  the tree has crossed the edge) or crossings (after), ``conn`` the coverage cells of the tree's
  crossings, ``cov(t)`` the coverage cells reached in ``t`` and ``freeVol(t)`` the free volume
  of ``t``. Edge costs are computed from the current estimates each time a lead is computed.
* **Low level**: regions of the lead that the tree has reached are *available* (from the end of
  the lead backwards, each further one with probability ``prob_add_available_regions``); an
  available region is chosen with weight ``freeVol^4 / ((1 + cov) (1 + sel^2))`` and the tree is
  extended from it ``num_tree_selections`` times: SyclopRRT steers from the nearest tree node
  towards a random point of the region, SyclopEST propagates from a random node of the region.
  Each lead is used for ``num_region_expansions`` region selections, or abandoned early (with
  probability ``prob_abandon_lead_early``) after an expansion that did not improve coverage.

Free volume: the decomposition's ``free_volume(region)`` hook (a fraction in [0, 1], for
example from a terrain's traversability) when given, else the fraction of
``num_free_volume_samples`` uniform states (this planner's generator) that the validity checker
accepts. Coverage is measured on a ``coverage_grid_length`` x ``coverage_grid_length`` grid (OMPL:
128) over the decomposition's bounds.

Differences from OMPL's native classes (which the ompl 2.0.1 wheel cannot guide, see
:mod:`ompl_slip.ompl.planning.native`): the status is ``EXACT_SOLUTION`` only for an exact solution
(native Syclop returns it for an approximate one too); shortest leads use Dijkstra with the
current edge costs (OMPL: A* with edge costs updated only at some events).

Directed extensions (``control_samples``, default 10)
----------------------------------------------------
Each low-level extension tries ``control_samples`` random (control, duration) pairs and keeps
the one ending closest to its target: SyclopRRT's target is the random point of the selected
region it steers to (OMPL's SyclopRRT steers with ``DirectedControlSampler::sampleTo``, whose
``SimpleDirectedControlSampler`` keeps the closest of k, by default 1); SyclopEST, which in OMPL
propagates one random control without a target, steers towards a random point of the selected
region when k > 1 (a departure). Why 10: on ``terrains/slope15`` at 50 kg the ramp's edges are
safe only below about 0.01-0.02 m/s, a fraction of a per cent of the uniformly sampled controls;
with one control per extension SyclopRRT solved 6 of 20 seeds and SyclopEST 17 of 20 within
10 s, with 10 each solved all 20, median 1.4 s and 1.1 s (``benchmarks/bench_python_planners.py``;
``--published`` for the single-control runs). ``control_samples=1`` is the published behaviour (``PUBLISHED``).
"""

from __future__ import annotations

import logging
import math
from collections import deque
from typing import Callable, Sequence

import numpy as np
from ompl import base as ob
from ompl import control as oc
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ompl_slip.errors import ParameterError, PlanningError
from ompl_slip.validation import check_int_at_least, check_probability
from ompl_slip.ompl.planners.nearest import SE2Index
from ompl_slip.ompl.planners.python_planner import PythonControlPlanner, at_least, planner_param

__all__ = ["GridDecomposition", "SyclopEST", "SyclopRRT"]

log = logging.getLogger(__name__)

_EPS = np.finfo(float).eps

FreeVolumeFn = Callable[[int], float]


class GridDecomposition:
    """A grid of ``nx`` x ``ny`` rectangular regions over (x, y).

    Regions are numbered x-major as in OMPL's GridDecomposition: ``region = ix * ny + iy``.
    Neighbours are the 8 surrounding cells (OMPL's 2-D grid adjacency).

    Parameters
    ----------
    cells : int or (int, int)
        Cells per axis (an int: the same in x and y).
    low, high : (float, float), m
        Bounds of the grid.
    free_volume : callable or None
        ``free_volume(region) -> fraction in [0, 1]`` of the region that is free (traversable);
        None: Syclop estimates it by sampling.
    """

    def __init__(self, cells: int | tuple[int, int], low: Sequence[float], high: Sequence[float], *,
                 free_volume: FreeVolumeFn | None = None) -> None:
        if isinstance(cells, (int, np.integer)):
            cells = (int(cells), int(cells))
        try:
            nx, ny = (int(c) for c in cells)
        except (TypeError, ValueError):
            raise ParameterError(f"cells: expected an int or (nx, ny), got {cells!r}") from None
        if nx < 1 or ny < 1:
            raise ParameterError(f"cells: expected >= 1 cells per axis, got {cells!r}")
        lo = tuple(float(v) for v in low)
        hi = tuple(float(v) for v in high)
        if len(lo) != 2 or len(hi) != 2 or not (hi[0] > lo[0] and hi[1] > lo[1]):
            raise ParameterError(f"low, high: expected (x, y) bounds with low < high, got {low!r}, {high!r}")
        if free_volume is not None and not callable(free_volume):
            raise ParameterError(f"free_volume: expected a callable or None, got {type(free_volume).__name__}")
        self.nx, self.ny = nx, ny
        self.low, self.high = lo, hi
        self.cell_size = ((hi[0] - lo[0]) / nx, (hi[1] - lo[1]) / ny)
        self.free_volume = free_volume

    @property
    def num_regions(self) -> int:
        return self.nx * self.ny

    def region_of(self, x: float, y: float) -> int:
        """Region containing (x, y); points outside the bounds go to the nearest border cell."""
        ix = int((x - self.low[0]) / self.cell_size[0])
        iy = int((y - self.low[1]) / self.cell_size[1])
        ix = 0 if ix < 0 else (self.nx - 1 if ix >= self.nx else ix)
        iy = 0 if iy < 0 else (self.ny - 1 if iy >= self.ny else iy)
        return ix * self.ny + iy

    def regions_of(self, x, y) -> np.ndarray:
        """Vectorised :meth:`region_of`."""
        ix = np.clip(np.floor((np.asarray(x) - self.low[0]) / self.cell_size[0]), 0, self.nx - 1).astype(int)
        iy = np.clip(np.floor((np.asarray(y) - self.low[1]) / self.cell_size[1]), 0, self.ny - 1).astype(int)
        return ix * self.ny + iy

    def coords(self, region: int) -> tuple[int, int]:
        """(ix, iy) of ``region``."""
        return divmod(int(region), self.ny)

    def region_bounds(self, region: int) -> tuple[tuple[float, float], tuple[float, float]]:
        """((x_lo, y_lo), (x_hi, y_hi)) of ``region``, m."""
        ix, iy = self.coords(region)
        wx, wy = self.cell_size
        x0, y0 = self.low[0] + ix * wx, self.low[1] + iy * wy
        return (x0, y0), (x0 + wx, y0 + wy)

    def region_volume(self, region: int) -> float:
        """Area of a region, m^2."""
        return self.cell_size[0] * self.cell_size[1]

    def neighbors(self, region: int) -> list[int]:
        """The up to 8 regions around ``region``, in increasing order."""
        ix, iy = self.coords(region)
        out = []
        for jx in (ix - 1, ix, ix + 1):
            if 0 <= jx < self.nx:
                for jy in (iy - 1, iy, iy + 1):
                    if 0 <= jy < self.ny and (jx, jy) != (ix, iy):
                        out.append(jx * self.ny + jy)
        return out

    def sample(self, region: int, u1: float, u2: float) -> tuple[float, float]:
        """The point of ``region`` at fractions (u1, u2) in [0, 1) of its extent."""
        (x0, y0), _ = self.region_bounds(region)
        return x0 + u1 * self.cell_size[0], y0 + u2 * self.cell_size[1]


class _Syclop(PythonControlPlanner):
    """Syclop's high level and bookkeeping; subclasses provide the low-level tree."""

    def __init__(self, si: "oc.SpaceInformation", decomposition: GridDecomposition | None, *,
                 seed: int | None, name: str, num_free_volume_samples: int = 100000,
                 prob_shortest_path_lead: float = 0.95, prob_add_available_regions: float = 0.5,
                 num_region_expansions: int = 100, num_tree_selections: int = 1,
                 prob_abandon_lead_early: float = 0.25, coverage_grid_length: int = 128,
                 grid_cells: int | tuple[int, int] = 10, max_iterations: int | None = None,
                 control_samples: int = 10) -> None:
        super().__init__(si, name, seed=seed, goal_bias=0.0, max_iterations=max_iterations,
                         control_samples=control_samples)
        if decomposition is not None and not isinstance(decomposition, GridDecomposition):
            raise ParameterError(f"decomposition: expected a GridDecomposition or None, "
                                 f"got {type(decomposition).__name__}")
        self._decomposition = decomposition
        self._grid_cells = grid_cells
        self.setNumFreeVolumeSamples(num_free_volume_samples)
        self.setProbShortestPathLead(prob_shortest_path_lead)
        self.setProbAddingToAvailableRegions(prob_add_available_regions)
        self.setNumRegionExpansions(num_region_expansions)
        self.setNumTreeExpansions(num_tree_selections)
        self.setProbAbandonLeadEarly(prob_abandon_lead_early)
        self._cov_len = check_int_at_least("coverage_grid_length", coverage_grid_length, 1)
        self._reset()

    # -- parameters (OMPL's setter names) ------------------------------------------------------------
    setNumFreeVolumeSamples, getNumFreeVolumeSamples = planner_param(
        "num_free_volume_samples", at_least(0),
        "States sampled to estimate free volumes (OMPL param ``free_volume_samples``).")
    setProbShortestPathLead, getProbShortestPathLead = planner_param(
        "prob_shortest_path_lead", check_probability,
        "Probability that a lead is the shortest path (else a random one).")
    setProbAddingToAvailableRegions, getProbAddingToAvailableRegions = planner_param(
        "prob_add_available_regions", check_probability,
        "Probability of adding each further lead region to the available ones.")
    setNumRegionExpansions, getNumRegionExpansions = planner_param(
        "num_region_expansions", at_least(1), "Region selections per lead.")
    setNumTreeExpansions, getNumTreeExpansions = planner_param(
        "num_tree_selections", at_least(1),
        "Tree extensions per region selection (OMPL param ``num_tree_expansions``).")
    setProbAbandonLeadEarly, getProbAbandonLeadEarly = planner_param(
        "prob_abandon_lead_early", check_probability,
        "Probability of dropping the lead after an expansion that did not improve coverage.")

    @property
    def decomposition(self) -> GridDecomposition | None:
        """The decomposition (built from the state-space bounds at setup when none was given)."""
        return self._decomposition

    # -- setup ----------------------------------------------------------------------------------------
    def _setup(self) -> None:
        super()._setup()
        if self._decomposition is None:
            self._decomposition = GridDecomposition(self._grid_cells, self._space.low, self._space.high)
        self._build_graph()

    def _build_graph(self) -> None:
        dec = self._decomposition
        n = dec.num_regions
        src, dst, indptr = [], [], [0]
        self._adj: list[list[int]] = []
        for r in range(n):
            nb = dec.neighbors(r)
            self._adj.append(nb)
            src.extend([r] * len(nb))
            dst.extend(nb)
            indptr.append(len(dst))
        self._src = np.array(src, dtype=np.int64)
        self._dst = np.array(dst, dtype=np.int64)
        self._indptr = np.array(indptr, dtype=np.int64)
        self._edge_of = {(a, b): i for i, (a, b) in enumerate(zip(src, dst))}

    def _reset(self) -> None:
        self._estimates_ready = False
        self._start_regions: dict[int, int] = {}
        self._goal_regions: dict[int, int] = {}
        self._goal_samples = 0
        self._n_nodes = 0
        self._node_parent: list[int] = []
        self._node_ctrl: list[list[float]] = []
        self._node_steps: list[int] = []
        self._node_states: list = []
        self._node_region: list[int] = []
        self._node_region_arr = np.zeros(1024, dtype=np.int64)   # the same, for vectorised masks
        #: the most recent leads (at most 1000), each a list of regions from start to goal
        self.leads: deque[list[int]] = deque(maxlen=1000)
        self.num_leads = 0

    def _clear(self) -> None:
        super()._clear()
        self._reset()

    def _setup_estimates(self, template_state, ptc=None) -> None:
        """Free volume per region (hook or sampling), and zeroed coverage/selection statistics."""
        dec = self._decomposition
        n = dec.num_regions
        vol = np.array([dec.region_volume(r) for r in range(n)])
        if dec.free_volume is not None:
            frac = np.array([float(dec.free_volume(r)) for r in range(n)])
            if not np.all((frac >= 0.0) & (frac <= 1.0)):
                bad = int(np.flatnonzero(~((frac >= 0.0) & (frac <= 1.0)))[0])
                raise ParameterError(f"free_volume: expected a fraction in [0, 1] for every region, "
                                     f"got {frac[bad]!r} for region {bad}")
        else:
            frac = self._sample_free_fraction(template_state, ptc)
        self.free_fraction = frac
        self._free_vol = np.maximum(frac * vol, _EPS)
        self._fv4 = self._free_vol ** 4
        self._region_sel = np.zeros(n)
        self._region_cov = np.zeros(n)
        self._region_motions: list[list[int]] = [[] for _ in range(n)]
        self._cov_seen: set[int] = set()
        ne = len(self._src)
        self._edge_lead = np.zeros(ne)
        self._edge_sel = np.zeros(ne)
        self._edge_empty = np.ones(ne, dtype=bool)
        self._edge_conn = np.zeros(ne)
        self._edge_cells: list[set[int]] = [set() for _ in range(ne)]
        lo, hi = dec.low, dec.high
        self._cov_scale = (self._cov_len / (hi[0] - lo[0]), self._cov_len / (hi[1] - lo[1]))
        self._estimates_ready = True

    def _sample_free_fraction(self, template_state, ptc) -> np.ndarray:
        """Fraction of valid states per region from ``num_free_volume_samples`` uniform states.

        Draws positions and yaws in blocks from this planner's generator; stops early (with the
        samples so far) when ``ptc`` fires, so a short time limit is respected. Regions without a
        sample count as free.
        """
        dec = self._decomposition
        n = dec.num_regions
        total = np.zeros(n)
        valid = np.zeros(n)
        s = self._si.allocState()
        self._si.copyState(s, template_state)  # other subspaces (compound spaces) from the start
        part = s[0] if self._space.compound else s
        set_x, set_y, set_yaw = part.setX, part.setY, part.setYaw
        is_valid = self._si.isValid
        lo, hi = dec.low, dec.high
        remaining = self._num_free_volume_samples
        while remaining > 0:
            m = min(4096, remaining)
            r = self._rng.random((m, 3))
            xs = lo[0] + (hi[0] - lo[0]) * r[:, 0]
            ys = lo[1] + (hi[1] - lo[1]) * r[:, 1]
            yaws = 2.0 * math.pi * r[:, 2] - math.pi
            ok = np.empty(m, dtype=bool)
            for i, (x, y, yaw) in enumerate(zip(xs.tolist(), ys.tolist(), yaws.tolist())):
                set_x(x)
                set_y(y)
                set_yaw(yaw)
                ok[i] = is_valid(s)
            regions = dec.regions_of(xs, ys)
            total += np.bincount(regions, minlength=n)
            valid += np.bincount(regions[ok], minlength=n)
            remaining -= m
            if ptc is not None and ptc():
                log.info("%s: free-volume estimation stopped by the termination condition after %d samples",
                         self.getName(), int(total.sum()))
                break
        del s, part
        return np.where(total > 0, valid / np.maximum(total, 1.0), 1.0)

    # -- estimates ---------------------------------------------------------------------------------------
    def _cov_cell(self, x: float, y: float) -> int:
        L = self._cov_len
        lo = self._decomposition.low
        i = int((x - lo[0]) * self._cov_scale[0])
        j = int((y - lo[1]) * self._cov_scale[1])
        i = 0 if i < 0 else (L - 1 if i >= L else i)
        j = 0 if j < 0 else (L - 1 if j >= L else j)
        return i * L + j

    def region_weight(self, r: int) -> float:
        """Selection weight of region ``r``: freeVol^4 / ((1 + cov) (1 + sel^2))."""
        return float(self._fv4[r] / ((1.0 + self._region_cov[r]) * (1.0 + self._region_sel[r] ** 2)))

    def edge_costs(self) -> np.ndarray:
        """Current cost of every edge (in CSR order of the region graph)."""
        alpha = 1.0 / ((1.0 + self._region_cov) * self._fv4)
        nsel = np.where(self._edge_empty, self._edge_lead, self._edge_sel)
        return (1.0 + nsel * nsel) / (1.0 + self._edge_conn ** 2) * alpha[self._src] * alpha[self._dst]

    def compute_lead(self, start: int, goal: int, *, shortest: bool | None = None) -> list[int]:
        """A lead from region ``start`` to ``goal`` (shortest with probability
        ``prob_shortest_path_lead`` unless ``shortest`` says); updates lead-inclusion counts."""
        if not self._estimates_ready:
            raise PlanningError("compute_lead: call after the planner's estimates exist (after solve() "
                                "started, or call prepare_estimates())")
        if start == goal:
            return [start]
        if shortest is None:
            shortest = self._uniform() < self._prob_shortest_path_lead
        n = self._decomposition.num_regions
        lead: list[int] = []
        if shortest:
            graph = csr_matrix((self.edge_costs(), self._dst, self._indptr), shape=(n, n))
            _, pred = dijkstra(graph, directed=True, indices=start, return_predecessors=True)
            if pred[goal] >= 0:
                r = goal
                while r != start:
                    lead.append(r)
                    r = int(pred[r])
                lead.append(start)
                lead.reverse()
        else:
            lead = self._random_lead(start, goal)
        if not lead:
            raise PlanningError(f"compute_lead: region {goal} is not reachable from region {start}")
        for a, b in zip(lead[:-1], lead[1:]):
            e = self._edge_of[(a, b)]
            if self._edge_empty[e]:
                self._edge_lead[e] += 1.0
        return lead

    def _random_lead(self, start: int, goal: int) -> list[int]:
        """Randomised depth-first search from ``start`` until ``goal`` is discovered."""
        parents = {start: start}
        stack = [start]
        u = self._uniform
        while stack:
            v = stack.pop()
            fresh = [w for w in self._adj[v] if w not in parents]
            for w in fresh:
                parents[w] = v
            for i in range(len(fresh)):  # Fisher-Yates with this planner's generator
                j = i + min(len(fresh) - 1 - i, int((len(fresh) - i) * u()))
                fresh[i], fresh[j] = fresh[j], fresh[i]
                if fresh[i] == goal:
                    lead = [goal]
                    while lead[-1] != start:
                        lead.append(parents[lead[-1]])
                    lead.reverse()
                    return lead
                stack.append(fresh[i])
        return []

    def _available(self, lead: list[int]) -> dict[int, float]:
        avail: dict[int, float] = {}
        for r in reversed(lead):
            if self._region_motions[r]:
                avail[r] = self.region_weight(r)
                if self._uniform() >= self._prob_add_available_regions:
                    break
        return avail

    def _select_region(self, avail: dict[int, float]) -> int:
        total = sum(avail.values())
        x = self._uniform() * total
        region = -1
        for region, w in avail.items():
            x -= w
            if x < 0.0:
                break
        self._region_sel[region] += 1.0
        avail[region] = self.region_weight(region)
        return region

    def _update_coverage(self, r: int, x: float, y: float) -> bool:
        key = r * self._cov_len * self._cov_len + self._cov_cell(x, y)
        if key in self._cov_seen:
            return False
        self._cov_seen.add(key)
        self._region_cov[r] += 1.0
        return True

    def _update_connection(self, e: int, x: float, y: float) -> bool:
        cell = self._cov_cell(x, y)
        cells = self._edge_cells[e]
        if cell in cells:
            return False
        cells.add(cell)
        self._edge_conn[e] = len(cells)
        return True

    # -- tree ------------------------------------------------------------------------------------------
    def _add_node(self, state, x: float, y: float, yaw: float, parent: int, ctrl, steps: int) -> int:
        i = self._n_nodes
        self._node_states.append(state)
        self._node_parent.append(parent)
        self._node_ctrl.append(ctrl)
        self._node_steps.append(steps)
        r = self._decomposition.region_of(x, y)
        self._node_region.append(r)
        if i == len(self._node_region_arr):
            grown = np.zeros(2 * i, dtype=np.int64)
            grown[:i] = self._node_region_arr
            self._node_region_arr = grown
        self._node_region_arr[i] = r
        self._region_motions[r].append(i)
        self._n_nodes = i + 1
        self._index_node(i, x, y, yaw)
        return i

    def _index_node(self, i: int, x: float, y: float, yaw: float) -> None:
        """Hook for subclasses that keep a nearest-neighbour index."""

    def selectAndExtend(self, region: int, ctrl, result) -> tuple[int, object]:  # noqa: N802
        """Extend the tree from ``region``; returns (new node index or -1, a fresh result state)."""
        raise NotImplementedError

    def _path_to(self, i: int) -> "oc.PathControl":
        states, controls, steps = [], [], []
        while i >= 0:
            states.append(self._node_states[i])
            if self._node_parent[i] >= 0:
                controls.append(self._node_ctrl[i])
                steps.append(self._node_steps[i])
            i = self._node_parent[i]
        states.reverse()
        controls.reverse()
        steps.reverse()
        return self._make_path(states, controls, steps)

    @property
    def num_nodes(self) -> int:
        return self._n_nodes

    def region_of_state(self, state) -> int:
        """Region of the decomposition containing ``state``."""
        x, y, _ = self._space.read(state)
        return self._decomposition.region_of(x, y)

    def prepare_estimates(self) -> None:
        """Estimate free volumes now (solve() does it on first use); needs a start state."""
        self._ensure_setup()
        if self._node_states:
            self._setup_estimates(self._node_states[0])
            return
        # not pdef.getStartState(i): the binding hands Python ownership of the pdef's own state
        # (freed twice at exit); PlannerInputStates returns a reference
        pis = self.getPlannerInputStates()
        start = pis.nextStart()
        if start is None:
            raise PlanningError("prepare_estimates: the problem definition has no valid start state")
        template = self._si.allocState()
        self._si.copyState(template, start)
        pis.restart()
        self._setup_estimates(template)

    # -- solve --------------------------------------------------------------------------------------
    # -- the search (solve() is the base class's) ------------------------------------------------
    def _initialize(self, starts, goal, ptc):
        """Free-volume estimates on the first call, then the start states (``initializeTree``) and
        a first goal region."""
        read = self._read
        if not self._estimates_ready:
            template = starts[0] if starts else (self._node_states[0] if self._node_states else None)
            if template is None:
                return self._no_start()
            self._setup_estimates(template, ptc)
        check = goal.check
        for s in starts:
            x, y, yaw = read(s)
            i = self._add_node(s, x, y, yaw, -1, None, 0)
            r = self._node_region[i]
            self._start_regions[r] = self._start_regions.get(r, 0) + 1
            self._update_coverage(r, x, y)
            ok, d = check(s)
            if ok:
                self._found_exact(i, d)
            elif d < (self._approx[1] if self._approx is not None else math.inf):
                self._offer_approximate(i, d)
        if not self._start_regions:
            return self._no_start()
        if not self._goal_regions:
            if not goal.can_sample():
                log.error("%s: unable to sample a goal state (the goal is not sampleable)", self.getName())
                return ob.PlannerStatus(ob.PlannerStatus.INVALID_GOAL)
            gstate = self._si.allocState()
            goal.sample(gstate)
            self._goal_samples += 1
            self._goal_regions[self.region_of_state(gstate)] = 1
        return None

    def _solution_path(self, key) -> "oc.PathControl":
        return self._path_to(key)

    def _statistics(self) -> dict:
        return {"nodes": self._n_nodes, "leads": self.num_leads}

    def _grow(self, goal, ptc, budget) -> int:
        """Syclop's high level: compute a lead from a start region to a goal region, then select
        regions of it and extend the low-level tree there (``selectAndExtend``), updating the
        coverage and connection estimates, until an exact solution."""
        si = self._si
        read = self._read
        check = goal.check
        gstate = si.allocState()
        u = self._uniform
        ctrl = self._ctrl_work
        result = si.allocState()
        self._spare = si.allocState()
        iterations = 0
        solved = False
        while not solved and iterations < budget and not ptc():
            start_r = self._pick(self._start_regions)
            if (goal.can_sample() and goal.goal.maxSampleCount() > self._goal_samples
                    and len(self._goal_regions) < self._n_nodes / 2):
                goal.sample(gstate)
                self._goal_samples += 1
                gr = self.region_of_state(gstate)
                self._goal_regions[gr] = self._goal_regions.get(gr, 0) + 1
                goal_r = gr
            else:
                goal_r = self._pick(self._goal_regions)
            lead = self.compute_lead(start_r, goal_r)
            self.leads.append(lead)
            self.num_leads += 1
            in_lead = set(lead)
            avail = self._available(lead)
            if not avail:
                continue
            for _ in range(self._num_region_expansions):
                if solved or iterations >= budget or ptc():
                    break
                region = self._select_region(avail)
                improved = False
                for _ in range(self._num_tree_selections):
                    if iterations >= budget:
                        break
                    iterations += 1
                    node, result = self.selectAndExtend(region, ctrl, result)
                    if node < 0:
                        continue
                    ok, d = check(self._node_states[node])
                    if ok:
                        self._found_exact(node, d)
                        solved = True
                        break
                    if d < (self._approx[1] if self._approx is not None else math.inf):
                        self._offer_approximate(node, d)
                    x, y, _ = read(self._node_states[node])
                    nr = self._node_region[node]
                    improved |= self._update_coverage(nr, x, y)
                    if nr != region:
                        e = self._edge_of.get((region, nr))
                        if e is not None:
                            self._edge_empty[e] = False
                            self._edge_sel[e] += 1.0
                            improved |= self._update_connection(e, x, y)
                    if nr in avail or nr in in_lead:
                        avail[nr] = self.region_weight(nr)
                if solved:
                    break
                if not improved and u() < self._prob_abandon_lead_early:
                    break

        self._spare = None
        return iterations

    def _pick(self, counts: dict[int, int]) -> int:
        """A key of ``counts`` with probability proportional to its count."""
        x = self._uniform() * sum(counts.values())
        key = -1
        for key, c in counts.items():
            x -= c
            if x < 0.0:
                break
        return key

    def _extend(self, src, ctrl, result, target):
        """The low level's motion from tree node ``src``: the best of the control samples (towards
        ``target``, None: at random), its end added as a node. ``(node, a fresh result state)``, or
        ``(-1, result)`` when no sample moved validly."""
        vals, steps, result, self._spare = self._propagate_best(self._node_states[src], ctrl, result,
                                                                 self._spare, target=target)
        if vals is None:
            return -1, result
        x, y, yaw = self._read(result)
        node = self._add_node(result, x, y, yaw, src, vals, steps)
        return node, self._si.allocState()


class SyclopRRT(_Syclop):
    """Syclop with an RRT low level: from the tree node nearest to a random point of the selected
    region, a random control for a random duration (kept up to its first invalid step); with
    ``control_samples`` k > 1 (default 10), the best of k towards that point.

    Parameters
    ----------
    si : oc.SpaceInformation
    decomposition : GridDecomposition or None
        None: a ``grid_cells`` grid over the SE2 position bounds.
    seed : int or None
    name : str
    num_free_volume_samples : int
        OMPL ``free_volume_samples`` (default 100000); unused with a ``free_volume`` hook.
    prob_shortest_path_lead : float
        Default 0.95.
    prob_add_available_regions : float
        Default 0.5.
    num_region_expansions : int
        Default 100.
    num_tree_selections : int
        OMPL ``num_tree_expansions`` (default 1).
    prob_abandon_lead_early : float
        Default 0.25.
    coverage_grid_length : int
        Coverage grid cells per axis (OMPL: 128).
    grid_cells : int or (int, int)
        Cells of the default decomposition (default 10 x 10).
    regional_nn : bool
        Search the nearest node only in the selected region and its neighbours (OMPL's
        ``setRegionalNearestNeighbors``); default False (whole tree).
    max_iterations : int or None
        Budget of tree extensions per solve.
    control_samples : int
        Random (control, duration) pairs per extension; the one ending closest to the target
        point is kept (default 10; 1: one random control). See the module notes.
    """

    def __init__(self, si: "oc.SpaceInformation", decomposition: GridDecomposition | None = None, *,
                 seed: int | None = None, name: str = "pySyclopRRT", regional_nn: bool = False,
                 **kwargs) -> None:
        super().__init__(si, decomposition, seed=seed, name=name, **kwargs)
        self._regional_nn = bool(regional_nn)
        self._index: SE2Index | None = None

    def _reset(self) -> None:
        super()._reset()
        self._index = None

    def _index_node(self, i, x, y, yaw) -> None:
        if self._index is None:
            self._index = self._new_index()
        self._index.add(x, y, yaw)

    def selectAndExtend(self, region, ctrl, result):  # noqa: N802 (OMPL's name)
        u = self._uniform
        dec = self._decomposition
        x, y = dec.sample(region, u(), u())
        q = (x, y, 2.0 * math.pi * u() - math.pi)
        mask = None
        if self._regional_nn:
            near = np.zeros(dec.num_regions, dtype=bool)
            near[self._adj[region]] = True
            near[region] = True
            mask = near[self._node_region_arr[: self._n_nodes]]
        nearest, _ = self._index.nearest(q, mask)
        if nearest < 0:
            nearest, _ = self._index.nearest(q)
        return self._extend(nearest, ctrl, result, q)


class SyclopEST(_Syclop):
    """Syclop with an EST low level: from a uniformly chosen tree node of the selected region, a
    random control for a random duration (kept up to its first invalid step); with
    ``control_samples`` k > 1, the best of k towards a random point of the region.

    Parameters are those of :class:`SyclopRRT` except ``regional_nn``.
    """

    def __init__(self, si: "oc.SpaceInformation", decomposition: GridDecomposition | None = None, *,
                 seed: int | None = None, name: str = "pySyclopEST", **kwargs) -> None:
        super().__init__(si, decomposition, seed=seed, name=name, **kwargs)

    def selectAndExtend(self, region, ctrl, result):  # noqa: N802 (OMPL's name)
        motions = self._region_motions[region]
        u = self._uniform
        src = motions[min(len(motions) - 1, int(len(motions) * u()))]
        target = None
        if self._control_samples > 1:   # toward a random point of the region
            x, y = self._decomposition.sample(region, u(), u())
            target = (x, y, 2.0 * math.pi * u() - math.pi)
        return self._extend(src, ctrl, result, target)
