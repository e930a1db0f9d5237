"""Stable Sparse RRT (SST) as a Python ``ob.Planner``.

Li, Littlefield & Bekris, "Asymptotically optimal sampling-based kinodynamic planning",
IJRR 35(5), 2016, Algorithm 3 (SST with best-first selection and witness-based pruning).

Each iteration
    1. samples a target (the goal with probability ``goal_bias``, else uniform over SE2);
    2. selects, among the *active* nodes within ``selection_radius`` (delta_BN) of the target, the
       one with the lowest cost from the start; if there is none, the nearest active node;
    3. applies a uniformly random control for a uniformly random number of steps in
       [min, max] control duration (Monte-Carlo propagation). With ``propagation="whole"`` (the
       paper's MonteCarlo-Prop, and OMPL's ``control::SST``) the motion is kept only if every
       step is valid; with ``"prefix"`` (the default) its valid prefix is kept when it spans at
       least the minimum duration, as OMPL's RRT, EST, KPIECE1 and PDST keep what
       ``propagateWhileValid`` returns. With ``control_samples`` k > 1, k such (control,
       duration) pairs are tried and the one ending closest to the target is kept (OMPL's
       ``SimpleDirectedControlSampler`` with k samples; the paper: k = 1);
    4. looks up the nearest witness: if it is farther than ``pruning_radius`` (delta_s) the new
       state becomes a new witness; otherwise the new node is kept only if it is cheaper than the
       witness's representative, which it then replaces;
    5. marks the replaced representative inactive, and removes it, and then each inactive
       ancestor, while it has no children.

Active nodes and witnesses are in one-to-one correspondence (each witness represents one active
node). Solutions keep improving until the termination condition (or ``max_iterations``); each
improvement replaces the previous one in the problem definition.

Cost of a motion: ``motion_cost(state_from, control, duration_s, state_to)`` if given; else the
problem definition's optimization objective through ``objective.motionCost(s1, s2)`` (the
bindings do not expose ``controlMotionCost``); else the duration in seconds (travel time).

Where the defaults depart from the paper, and why
-------------------------------------------------
``propagation="prefix"``: a motion that turns invalid after its minimum duration still adds the
states it reached; "whole" throws it away. On the toy problem the two give the same searches. On
``terrains/slope15`` at 50 kg (radii 0.2, 0.05; medians over 20 seeds,
``benchmarks/bench_python_planners.py``) they are alike with one control per iteration (10
seeds: 0.64 vs 0.67 s CPU to the first solution), and with 10 controls "prefix" needs 1.5 times
fewer iterations (740 vs 1086; 0.17 vs 0.25 s CPU): a directed candidate that reaches towards
the sample and then turns invalid is often the best one. ``SST.PUBLISHED`` holds the paper's
settings. ``control_samples`` stays 1 by default (the paper's random control; more of them find
a first solution sooner but improve it less often afterwards: on slope15 10 controls solve in a
median 0.17 s CPU against 0.5 s with one): it is the caller's choice.

Choosing the radii (measured on slope15)
----------------------------------------
A new node within ``pruning_radius`` of an existing witness survives only if it is cheaper than
that witness's representative; a motion that ends within delta_s of its own parent's witness
costs more than the parent and is always dropped. Where the safe motions are all slow (crossing
the edges of the 15 deg ramp at 50 kg is safe only below about 0.01-0.02 m/s, so a 10 s motion
covers at most 0.1-0.2 m), delta_s must be below that distance or the tree can never cross:
measured at 50 kg, 10 s per seed, radii (delta_BN, delta_s) = (1.0, 0.5): 0 of 6 seeds solved,
(0.3, 0.15): 3 of 8, (0.2, 0.1) and smaller: all. OMPL's defaults (0.2, 0.1) work there;
(0.2, 0.05) leaves a margin.

Note on OMPL's own ``control::SST``: since commit 467bf41 (2018) it never sets ``inactive_``,
so its pruning loop never runs and dominated nodes stay selectable; this implementation follows
the paper.
"""

from __future__ import annotations

import logging
import math
from operator import attrgetter
from typing import Callable

import numpy as np
from ompl import base as ob
from ompl import control as oc

from ompl_slip.errors import ParameterError
from ompl_slip.validation import check_nonnegative, check_positive
from ompl_slip.ompl.planners.python_planner import PythonControlPlanner, planner_param

__all__ = ["SST"]

log = logging.getLogger(__name__)

#: Monte-Carlo propagation modes (see :meth:`SST.setPropagation`)
PROPAGATIONS = ("whole", "prefix")

MotionCostFn = Callable[["ob.State", "oc.Control", float, "ob.State"], float]


class SST(PythonControlPlanner):
    """Stable Sparse RRT (asymptotically near-optimal kinodynamic planner).

    Parameters
    ----------
    si, seed, name
        As :class:`PythonControlPlanner` (``seed``: of the planner's generator).
    selection_radius : float
        delta_BN, OMPL's ``selection_radius`` (default 0.2), in units of the state space's
        distance (m + w rad, w the heading weight: OMPL's 0.5, ``ompl_slip.plan``'s 0).
    pruning_radius : float
        delta_s, OMPL's ``pruning_radius`` (default 0.1); 0 disables pruning. The paper's
        guarantee needs ``delta_BN + 2 delta_s`` below the clearance of the optimal path (not
        checked). delta_s must also stay below the distance the slowest motions the problem
        needs can cover (module notes: "Choosing the radii").
    goal_bias : float
        OMPL's ``goal_bias`` (default 0.05).
    motion_cost : callable or None
        ``motion_cost(state_from, control, duration_s, state_to) -> float`` (>= 0), cost of one
        motion; overrides the problem's optimization objective. The arguments are OMPL objects
        valid only during the call (the control is a scratch object), ``duration_s`` a float.
    max_iterations : int or None
        Per-solve iteration budget (reproducible runs independent of machine speed).
    propagation : {"prefix", "whole"}
        Which Monte-Carlo propagations are kept: their valid prefix when it spans at least the
        minimum control duration ("prefix", default), or only wholly valid ones ("whole", the
        paper's). See the module notes.
    control_samples : int
        (control, duration) pairs tried per iteration; the one ending closest to the sample
        (in the space's metric, so position only with a heading weight of 0) is kept. 1 (default)
        is the paper's single random control.

    Attributes
    ----------
    solution_costs : list of (iteration, cost)
        Every improvement of the best exact solution since the last ``clear()``.
    """

    PUBLISHED = {"propagation": "whole", "control_samples": 1}
    ANYTIME = True

    def __init__(self, si: "oc.SpaceInformation", *, seed: int | None = None, name: str = "pySST",
                 selection_radius: float = 0.2, pruning_radius: float = 0.1, goal_bias: float = 0.05,
                 motion_cost: MotionCostFn | None = None, max_iterations: int | None = None,
                 propagation: str = "prefix", control_samples: int = 1) -> None:
        super().__init__(si, name, seed=seed, goal_bias=goal_bias, max_iterations=max_iterations,
                         control_samples=control_samples)
        self.setPropagation(propagation)
        self.setSelectionRadius(selection_radius)
        self.setPruningRadius(pruning_radius)
        self.setMotionCost(motion_cost)
        self._reset_tree()

    # -- parameters -----------------------------------------------------------------------------
    setSelectionRadius, getSelectionRadius = planner_param(
        "selection_radius", check_positive, "delta_BN: radius of the best-first selection (> 0).")
    setPruningRadius, getPruningRadius = planner_param(
        "pruning_radius", check_nonnegative, "delta_s: radius of a witness's region (>= 0; 0 disables pruning).")

    def setPropagation(self, propagation: str) -> None:
        """'whole' (the paper's MonteCarlo-Prop: keep a motion only if all its steps are valid) or
        'prefix' (keep its valid prefix when it spans at least the minimum duration)."""
        if propagation not in PROPAGATIONS:
            raise ParameterError(f"propagation: expected one of {', '.join(map(repr, PROPAGATIONS))}, "
                                 f"got {propagation!r}")
        self._propagation = propagation

    def getPropagation(self) -> str:
        return self._propagation

    def setMotionCost(self, motion_cost: MotionCostFn | None) -> None:
        """Set the cost of one motion (None: the problem's objective, else the duration)."""
        if motion_cost is not None and not callable(motion_cost):
            raise ParameterError(f"motion_cost: expected a callable or None, got {type(motion_cost).__name__}")
        self._motion_cost = motion_cost

    @property
    def cost_source(self) -> str:
        """What the motion cost is: 'callback', 'objective' or 'duration' (travel time, s)."""
        if self._motion_cost is not None:
            return "callback"
        pdef = self.getProblemDefinition()
        if pdef is not None and pdef.hasOptimizationObjective():
            return "objective"
        return "duration"

    @property
    def best_cost(self) -> float:
        """Cost of the best exact solution found since the last ``clear()`` (inf if none)."""
        return self._best_cost

    # -- tree ---------------------------------------------------------------------------------
    #: initial capacity of the node arrays (they double when full, after dropping removed nodes
    #: if an eighth or more were removed)
    _INITIAL_CAPACITY = 1024

    def _reset_tree(self, cap: int | None = None, m: int = 2) -> None:
        """Empty the tree; the indices are made by the next solve, in the space's metric."""
        cap = self._INITIAL_CAPACITY if cap is None else cap
        self._n = 0
        self._nodes = self._witnesses = None
        self._cost = np.empty(cap)
        self._parent = np.full(cap, -1, dtype=np.int64)
        self._nchild = np.zeros(cap, dtype=np.int64)
        self._steps = np.zeros(cap, dtype=np.int64)
        self._ctrl = np.zeros((cap, m))
        self._active = np.zeros(cap, dtype=bool)
        self._alive = np.zeros(cap, dtype=bool)
        self._states: list = []
        self._nw = 0
        self._wrep = np.empty(cap, dtype=np.int64)
        self._n_alive = 0
        self._n_created = 0
        self._n_pruned = 0
        self._best_cost = math.inf   # the exact solution's key is its (states, controls, steps)
        self.solution_costs: list[tuple[int, float]] = []
        self._total_iterations = 0
        self.num_compactions = 0

    def _clear(self) -> None:
        super()._clear()
        m = getattr(self, "_ctrl_dim", 2)
        self._reset_tree(m=m)

    def _grow_nodes(self) -> None:
        cap = 2 * len(self._cost)
        for name in ("_cost", "_parent", "_nchild", "_steps", "_ctrl", "_active", "_alive"):
            old = getattr(self, name)
            new = np.zeros((cap,) + old.shape[1:], dtype=old.dtype)
            new[: len(old)] = old
            setattr(self, name, new)

    def _add_node(self, state, x, y, yaw, parent, ctrl, steps, cost) -> int:
        i = self._n
        if i == len(self._cost):
            self._grow_nodes()
        self._nodes.add(x, y, yaw)
        self._cost[i] = cost
        self._parent[i] = parent
        self._nchild[i] = 0
        self._steps[i] = steps
        if ctrl is not None:
            self._ctrl[i, :] = ctrl
        self._active[i] = True
        self._alive[i] = True
        self._states.append(state)
        self._n = i + 1
        self._n_alive += 1
        self._n_created += 1
        if parent >= 0:
            self._nchild[parent] += 1
        return i

    def _add_witness(self, x, y, yaw, rep) -> int:
        j = self._nw
        if j == len(self._wrep):
            r = np.empty(2 * j, dtype=np.int64)
            r[:j] = self._wrep
            self._wrep = r
        self._witnesses.add(x, y, yaw)
        self._wrep[j] = rep
        self._nw = j + 1
        return j

    def _compact(self) -> None:
        """Drop removed nodes from the arrays (indices change; witnesses and parents remapped)."""
        n = self._n
        keep = np.flatnonzero(self._alive[:n])
        remap = np.full(n, -1, dtype=np.int64)
        remap[keep] = np.arange(len(keep))
        for name in ("_cost", "_nchild", "_steps", "_ctrl", "_active", "_alive"):
            arr = getattr(self, name)
            arr[: len(keep)] = arr[keep]
        self._nodes.compact(keep)
        par = self._parent[keep]
        self._parent[: len(keep)] = np.where(par >= 0, remap[np.maximum(par, 0)], -1)
        self._states = [self._states[i] for i in keep.tolist()]
        self._wrep[: self._nw] = remap[self._wrep[: self._nw]]
        if self._approx is not None:
            self._approx = (int(remap[self._approx[0]]), self._approx[1])
        self._n = len(keep)
        self.num_compactions += 1

    def _path_to(self, i: int) -> tuple[list, list, list]:
        """(states, controls, steps) from the root to node ``i`` (holds references to the states)."""
        states, controls, steps = [], [], []
        while i >= 0:
            states.append(self._states[i])
            if self._parent[i] >= 0:
                controls.append(self._ctrl[i].tolist())
                steps.append(int(self._steps[i]))
            i = int(self._parent[i])
        states.reverse()
        controls.reverse()
        steps.reverse()
        return states, controls, steps

    def selectNode(self, q) -> int:  # noqa: N802 (the paper's and OMPL's name)
        """Best-first selection: cheapest active node within delta_BN, else the nearest active node."""
        return self._nodes.best_within_else_nearest(q, self._selection_radius, self._cost, self._active)

    def findClosestWitness(self, q) -> tuple[int, float]:  # noqa: N802
        """(index, distance) of the nearest witness within the pruning radius, else (-1, inf)."""
        j, d = self._witnesses.nearest(q)
        return (j, d) if d <= self._pruning_radius else (-1, math.inf)

    def pruneDominatedNodes(self, old: int) -> None:  # noqa: N802
        """``old`` lost its witness: deactivate it; remove it and inactive ancestors while childless."""
        self._active[old] = False
        keep = self._approx[0] if self._approx is not None else -1
        while old >= 0 and not self._active[old] and self._nchild[old] == 0 and self._parent[old] >= 0:
            if old == keep:
                break  # keep the best approximate solution's branch reconstructible
            self._alive[old] = False
            self._states[old] = None
            self._n_alive -= 1
            self._n_pruned += 1
            p = int(self._parent[old])
            self._nchild[p] -= 1
            old = p

    # -- statistics -------------------------------------------------------------------------------
    num_nodes = property(attrgetter("_n_alive"), doc="Nodes currently in the tree (active and inactive-with-children).")
    num_witnesses = property(attrgetter("_nw"), doc="Witnesses, one per active node.")
    num_created = property(attrgetter("_n_created"), doc="Nodes ever added since the last ``clear()``.")
    num_pruned = property(attrgetter("_n_pruned"), doc="Nodes removed by pruning since the last ``clear()``.")

    @property
    def num_active(self) -> int:
        """Active (selectable) nodes; equals :attr:`num_witnesses`."""
        return int(self._active[: self._n].sum())

    def check_invariants(self) -> None:
        """Raise AssertionError unless the tree is consistent (a test hook): parents alive, child
        counts right, every witness represents one active node and every active node one witness,
        the index holds each node's own (x, y, yaw)."""
        n = self._n
        alive = self._alive[:n]
        assert int(alive.sum()) == self._n_alive
        children = np.zeros(n, dtype=np.int64)
        for i in np.flatnonzero(alive).tolist():
            p = int(self._parent[i])
            if p >= 0:
                assert alive[p], f"node {i}: parent {p} was removed"
                children[p] += 1
            x, y, yaw = self._read(self._states[i])
            ix = self._nodes
            assert (ix.x[i], ix.y[i], ix.t[i]) == (x, y, yaw), f"node {i}: index and state differ"
        assert np.array_equal(children[alive], self._nchild[:n][alive]), "child counts"
        reps = self._wrep[: self._nw]
        assert len(set(reps.tolist())) == self._nw, "two witnesses share a representative"
        assert np.all(alive[reps] & self._active[:n][reps]), "a representative is inactive or removed"
        assert int(self._active[:n].sum()) == self._nw, "active nodes and witnesses differ in number"
        assert not np.any(self._active[:n] & ~alive), "an active node was removed"

    # -- the search (solve() is the base class's) ------------------------------------------------
    def _initialize(self, starts, goal, ptc):
        read = self._read
        if self._n == 0:  # (re)build the indices with this space's weights and extent
            self._reset_tree(m=self._ctrl_dim)
            self._nodes, self._witnesses = self._new_index(), self._new_index()
        for s in starts:
            x, y, yaw = read(s)
            i = self._add_node(s, x, y, yaw, -1, None, 0, 0.0)
            self._add_witness(x, y, yaw, i)
            ok, dist = goal.check(s)
            if ok and self._best_cost > 0.0:   # the start is in the goal: a zero-cost solution
                self._best_cost = 0.0
                self._found_exact(self._path_to(i), dist)
            elif dist < (self._approx[1] if self._approx is not None else math.inf):
                self._offer_approximate(i, dist)
        if self._n_alive == 0:
            return self._no_start()
        return None

    def _solution_path(self, key) -> "oc.PathControl":
        return self._make_path(*key) if isinstance(key, tuple) else self._make_path(*self._path_to(key))

    def _statistics(self) -> dict:
        return {"nodes": self._n_alive, "created": self._n_created, "pruned": self._n_pruned,
                "witnesses": self._nw, "best_cost": self._best_cost, "cost_source": self.cost_source}

    def _grow(self, goal, ptc, budget) -> int:
        """Algorithm 3's loop: sample, selectNode, Monte-Carlo propagation, findClosestWitness,
        keep the new node if it is locally the best, pruneDominatedNodes."""
        si = self._si
        pdef = self.getProblemDefinition()
        read = self._read
        cost_source = self.cost_source
        user_cost = self._motion_cost
        objective = pdef.getOptimizationObjective() if cost_source == "objective" else None
        motion_cost = objective.motionCost if objective is not None else None
        dt = self._dt
        u = self._uniform
        goal_bias = self._goal_bias
        goal_sampling = goal.can_sample()
        gstate = si.allocState()
        ctrl = self._ctrl_work
        result = si.allocState()
        spare = si.allocState()
        best = self._propagate_best
        select, closest_witness, prune = self.selectNode, self.findClosestWitness, self.pruneDominatedNodes
        whole = self._propagation == "whole"
        check = goal.check
        iterations = 0

        while iterations < budget and not ptc():
            iterations += 1
            if self._n == len(self._cost) and 8 * (self._n - self._n_alive) >= self._n:
                self._compact()  # before any index is held in this iteration
            if goal_sampling and u() < goal_bias:
                goal.sample(gstate)
                q = read(gstate)
            else:
                q = self._sample_uniform_xyt()
            sel = select(q)
            uvals, steps, result, spare = best(self._states[sel], ctrl, result, spare, target=q, whole=whole)
            if uvals is None:
                continue
            q = read(result)
            x, y, yaw = q
            if user_cost is not None:
                inc = float(user_cost(self._states[sel], ctrl, steps * dt, result))
            elif motion_cost is not None:
                inc = float(motion_cost(self._states[sel], result).value())
            else:
                inc = steps * dt
            cost = float(self._cost[sel]) + inc
            old_rep = -1
            j, dw = closest_witness(q)
            if j >= 0:
                old_rep = int(self._wrep[j])
                if not cost < self._cost[old_rep]:
                    continue
            node = self._add_node(result, x, y, yaw, sel, uvals, steps, cost)
            result = si.allocState()
            if j < 0:
                self._add_witness(x, y, yaw, node)
            else:
                self._wrep[j] = node
            sat, dist = check(self._states[node])
            if sat:
                if cost < self._best_cost:
                    self._best_cost = cost
                    self._found_exact(self._path_to(node), dist)
                    self.solution_costs.append((self._total_iterations + iterations, cost))
                    log.info("%s: solution with cost %.3f after %d iterations", self.getName(), cost, iterations)
                    pdef.clearSolutionPaths()
                    self._report(self._solution_path(self._exact[0]), False, dist)
                    if objective is not None and objective.isSatisfied(ob.Cost(cost)):
                        if old_rep >= 0:
                            prune(old_rep)
                        break
            elif self._exact is None:
                self._offer_approximate(node, dist)
            if old_rep >= 0:
                prune(old_rep)

        self._total_iterations += iterations
        return iterations
