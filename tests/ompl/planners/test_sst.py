"""SST (Python, ob.Planner subclass) on the toy car problem, with real OMPL, plus the shared
SE2 metric and nearest-neighbour index it relies on."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ompl import base as ob
from ompl import tools as ot

from ompl_slip.errors import ParameterError, PlanningError
from ompl_slip.ompl.planners.nearest import SE2Index
from ompl_slip.ompl.planners.python_planner import SE2Access
from ompl_slip.ompl.planners.sst import SST

# The toy world is 20 m across: OMPL's default radii (0.2, 0.1) suit unit-sized problems, so the
# tests use radii scaled to it (the defaults are tested separately).
RADII = {"selection_radius": 1.0, "pruning_radius": 0.5}
EXACT = ob.PlannerStatus.EXACT_SOLUTION
APPROX = ob.PlannerStatus.APPROXIMATE_SOLUTION
# iterations by which these seeds have found an exact solution on the toy (first ones at ~1150-1750)
SEED, BUDGET = 1, 2500


def plan(toy, planner, time_limit=120.0):
    """Solve with a generous time limit: the planners' ``max_iterations`` ends the runs, so the
    result does not depend on the machine's speed."""
    toy.ss.setPlanner(planner)
    return toy.ss.solve(time_limit)


def test_exact_solution_rechecked_independently(make_toy, toy_lib):
    toy = make_toy()
    planner = SST(toy.si, seed=SEED, max_iterations=BUDGET, **RADII)
    status = plan(toy, planner)
    res = toy_lib.assert_exact_and_valid(toy, status)
    assert planner.getName() == "pySST"
    assert planner.cost_source == "duration"
    # cost is travel time: the best cost is the solution's total control duration
    assert planner.best_cost == pytest.approx(res.duration, abs=1e-9)
    assert planner.last_iterations == BUDGET


def test_same_seed_same_path_other_seed_other_path(make_toy, toy_lib):
    arrays = []
    for seed in (7, 7, 6):
        toy = make_toy()
        plan(toy, SST(toy.si, seed=seed, max_iterations=1500, **RADII))
        arrays.append(toy_lib.path_arrays(toy.pdef.getSolutionPath()))
    for a, b in zip(arrays[0], arrays[1]):
        np.testing.assert_array_equal(a, b)
    assert arrays[0][0].shape != arrays[2][0].shape or not np.array_equal(arrays[0][0], arrays[2][0])


def test_cost_does_not_increase_with_more_iterations_and_solving_continues(make_toy, toy_lib):
    short, long_ = 2500, 6000
    toy = make_toy()
    fresh = SST(toy.si, seed=SEED, max_iterations=long_, **RADII)
    assert plan(toy, fresh) == EXACT
    history = [c for _, c in fresh.solution_costs]
    assert len(history) >= 2, "the seed improves its first solution within the budget"
    assert all(b < a for a, b in zip(history, history[1:])), history
    assert history[-1] == fresh.best_cost
    long_path = toy_lib.path_arrays(toy.pdef.getSolutionPath())

    toy2 = make_toy()
    resumed = SST(toy2.si, seed=SEED, max_iterations=short, **RADII)
    assert plan(toy2, resumed) == EXACT
    cost_short = resumed.best_cost
    resumed.setMaxIterations(long_ - short)
    assert toy2.ss.solve(120.0) == EXACT   # continues the same tree and generator
    assert resumed.best_cost <= cost_short
    # a run split in two equals the run in one go: same tree, same generator stream
    assert resumed.best_cost == fresh.best_cost
    for a, b in zip(toy_lib.path_arrays(toy2.pdef.getSolutionPath()), long_path):
        np.testing.assert_array_equal(a, b)
    # the problem definition holds only the best solution
    assert toy2.pdef.getSolutionCount() == 1


def test_pruning_removes_dominated_nodes(make_toy):
    toy = make_toy()
    planner = SST(toy.si, seed=SEED, max_iterations=BUDGET, **RADII)
    plan(toy, planner)
    assert planner.num_witnesses < planner.num_nodes
    assert planner.num_active == planner.num_witnesses       # each witness represents one active node
    assert planner.num_pruned > 0
    assert planner.num_nodes == planner.num_created - planner.num_pruned

    toy2 = make_toy()
    unpruned = SST(toy2.si, seed=SEED, max_iterations=BUDGET, selection_radius=1.0, pruning_radius=0.0)
    plan(toy2, unpruned)
    assert unpruned.num_pruned == 0
    assert unpruned.num_nodes == unpruned.num_created == unpruned.num_witnesses


def test_objective_cost_when_the_problem_has_one(make_toy, toy_lib):
    toy = make_toy()
    objective = ob.PathLengthOptimizationObjective(toy.si)
    toy.pdef.setOptimizationObjective(objective)
    planner = SST(toy.si, seed=SEED, max_iterations=BUDGET, **RADII)
    toy_lib.assert_exact_and_valid(toy, plan(toy, planner))
    assert planner.cost_source == "objective"
    states = toy.pdef.getSolutionPath().getStates()
    expected = sum(objective.motionCost(a, b).value() for a, b in zip(states[:-1], states[1:]))
    assert planner.best_cost == pytest.approx(expected, rel=1e-12)


def test_motion_cost_callback_gets_python_floats(make_toy, toy_lib):
    seen = []

    def cost(s0, control, duration, s1):
        seen.append(type(duration))
        return 2.0 * duration + 1.0   # per motion: a fixed 1 + twice its duration

    toy = make_toy()
    planner = SST(toy.si, seed=SEED, max_iterations=BUDGET, motion_cost=cost, **RADII)
    res = toy_lib.assert_exact_and_valid(toy, plan(toy, planner))
    assert planner.cost_source == "callback"
    assert set(seen) == {float}
    n_motions = len(toy.pdef.getSolutionPath().getControls())
    assert planner.best_cost == pytest.approx(2.0 * res.duration + n_motions, abs=1e-9)


def test_time_out_reports_closest_approximate_solution(make_toy, toy_lib):
    toy = make_toy()
    planner = SST(toy.si, seed=SEED, **RADII)
    planner.setProblemDefinition(toy.pdef)
    planner.setMaxIterations(40)
    status = planner.solve(30.0)          # seconds work too when called from Python
    assert status == APPROX
    assert status.asString() == "Approximate solution"
    assert toy.pdef.hasApproximateSolution() and not toy.pdef.hasExactSolution()
    res = toy_lib.check_path(toy.pdef.getSolutionPath())
    assert res.all_valid and res.end_goal_distance > toy_lib.GOAL_TOLERANCE
    assert toy.pdef.getSolutionDifference() == pytest.approx(res.end_goal_distance, abs=1e-6)


def test_termination_condition_stops_promptly(make_toy):
    toy = make_toy()
    planner = SST(toy.si, seed=SEED, **RADII)
    toy.ss.setPlanner(planner)
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 25

    status = toy.ss.solve(ob.PlannerTerminationCondition(stop))
    assert status in (EXACT, APPROX)
    assert planner.last_iterations == 25


def test_start_inside_the_goal_is_a_zero_cost_solution(make_toy):
    toy = make_toy()
    start = toy.si.allocState()
    start.setX(17.9)
    start.setY(18.1)
    start.setYaw(0.0)
    toy.ss.setStartState(start)
    planner = SST(toy.si, seed=SEED, max_iterations=50, **RADII)
    assert plan(toy, planner) == EXACT
    assert planner.best_cost == 0.0
    assert toy.pdef.getSolutionPath().getStateCount() == 1


def test_defaults_are_ompls(make_toy):
    planner = SST(make_toy().si)
    assert planner.getSelectionRadius() == 0.2
    assert planner.getPruningRadius() == 0.1
    assert planner.getGoalBias() == 0.05
    assert planner.getMaxIterations() is None


@pytest.mark.parametrize("kwargs, match", [
    ({"selection_radius": 0.0}, "selection_radius"),
    ({"selection_radius": math.inf}, "selection_radius"),
    ({"pruning_radius": -0.1}, "pruning_radius"),
    ({"goal_bias": 1.5}, "goal_bias"),
    ({"goal_bias": "high"}, "goal_bias"),
    ({"max_iterations": 0}, "max_iterations"),
    ({"motion_cost": 3.0}, "motion_cost"),
])
def test_bad_parameters_name_the_parameter(make_toy, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        SST(make_toy().si, **kwargs)


def test_setters_validate_parameters(make_toy):
    planner = SST(make_toy().si)
    with pytest.raises(ParameterError, match="pruning_radius"):
        planner.setPruningRadius(-1.0)
    assert planner.getPruningRadius() == 0.1


def test_benchmark_runs_and_writes_log(make_toy, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    toy = make_toy()
    bench = ot.Benchmark(toy.ss, "toy_sst")
    bench.addPlanner(SST(toy.si, seed=SEED, **RADII))
    req = ot.Request()
    req.maxTime = 0.5
    req.runCount = 1
    req.displayProgress = False
    req.saveConsoleOutput = False   # else OMPL writes <host>_<date>.console into the cwd
    bench.benchmark(req)
    log = tmp_path / "sst.log"
    bench.saveResultsToFile(str(log))
    text = log.read_text()
    assert "control_pySST" in text and "1 runs" in text
    db = tmp_path / "sst.db"
    ot.readBenchmarkLog(str(db), [str(log)], False)
    assert db.stat().st_size > 0
    del bench


# -- the SE2 metric and index the Python planners share ------------------------------------------


def se2_distance(xyt, q, pos_weight=1.0, rot_weight=0.5):
    """Reference: OMPL's SE2 distance from each row of ``xyt`` to ``q``,
    ``pos_weight * |dp| + rot_weight * min(|dyaw|, 2 pi - |dyaw|)`` (``SE2StateSpace::distance``)."""
    dth = np.abs(xyt[:, 2] - q[2])
    dth = np.where(dth > math.pi, 2.0 * math.pi - dth, dth)
    return pos_weight * np.hypot(xyt[:, 0] - q[0], xyt[:, 1] - q[1]) + rot_weight * dth


def _set(state, x, y, yaw):
    state.setXY(float(x), float(y))
    state.setYaw(float(yaw))


def test_se2_distance_matches_ompl(make_toy):
    toy = make_toy()
    si = toy.si
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 20, 200), rng.uniform(0, 20, 200), rng.uniform(-math.pi, math.pi, 200)])
    a, b = si.allocState(), si.allocState()
    acc = SE2Access(si.getStateSpace())
    assert (acc.pos_weight, acc.rot_weight) == (1.0, 0.5)
    ours = se2_distance(pts[1:], pts[0])
    _set(a, *pts[0])
    for q, d in zip(pts[1:], ours):
        _set(b, *q)
        assert d == pytest.approx(si.distance(a, b), rel=1e-14, abs=1e-14)


def test_se2_index_queries_are_exact():
    rng = np.random.default_rng(1)
    n = 3000   # above the brute-force threshold, so the KD-tree path runs
    pts = np.column_stack([rng.uniform(0, 20, n), rng.uniform(0, 20, n), rng.uniform(-math.pi, math.pi, n)])
    index = SE2Index(1.0, 0.5, extent=math.hypot(20, 20))
    for p in pts:
        index.add(*p)
    mask = rng.random(n) < 0.2
    for _ in range(100):
        q = (rng.uniform(0, 20), rng.uniform(0, 20), rng.uniform(-math.pi, math.pi))
        d = se2_distance(pts, q)
        assert index.nearest(q) == (int(np.argmin(d)), pytest.approx(d.min()))
        assert index.nearest(q, mask)[0] == int(np.argmin(np.where(mask, d, np.inf)))
        r = rng.uniform(0.1, 3.0)
        idx, dd = index.within(q, r)
        assert sorted(idx.tolist()) == np.flatnonzero(d <= r).tolist()


def test_state_space_must_be_se2(make_toy):
    from ompl import control as oc

    space = ob.RealVectorStateSpace(2)
    b = ob.RealVectorBounds(2)
    b.setLow(0.0)
    b.setHigh(1.0)
    space.setBounds(b)
    cspace = oc.RealVectorControlSpace(space, 2)
    cspace.setBounds(b)
    si = oc.SpaceInformation(space, cspace)
    si.setStatePropagator(lambda s, c, d, r: None)
    si.setStateValidityChecker(lambda s: True)
    with pytest.raises(PlanningError, match="SE2StateSpace"):
        SST(si).setup()


def test_tree_stays_consistent_through_pruning_and_compaction(make_toy, toy_lib):
    paths = []
    for capacity in (64, SST._INITIAL_CAPACITY):
        toy = make_toy()
        planner = SST(toy.si, seed=SEED, max_iterations=BUDGET, selection_radius=1.0, pruning_radius=0.8)
        planner._INITIAL_CAPACITY = capacity      # 64: the arrays fill, and get compacted, early
        status = plan(toy, planner)
        planner.check_invariants()
        toy_lib.assert_exact_and_valid(toy, status)
        paths.append(toy_lib.path_arrays(toy.pdef.getSolutionPath()))
        if capacity == 64:
            assert planner.num_compactions >= 1   # removed nodes were dropped, indices renumbered
    # compaction keeps the nodes' order, so it changes nothing in the search
    for a, b in zip(*paths):
        np.testing.assert_array_equal(a, b)


def test_compound_state_space_gives_the_same_search(make_toy, toy_lib):
    paths = []
    for space in ("se2", "compound"):
        toy = make_toy("position", space)
        plan(toy, SST(toy.si, seed=SEED, max_iterations=800, **RADII))
        paths.append(toy_lib.path_arrays(toy.pdef.getSolutionPath()))
    for a, b in zip(*paths):
        np.testing.assert_array_equal(a, b)


# -- directed Monte-Carlo propagation ------------------------------------------------------------


@pytest.mark.parametrize("whole", [False, True])
def test_directed_propagation_keeps_the_candidate_closest_to_the_target(make_toy, whole):
    toy = make_toy()
    si = toy.si
    planner = SST(toy.si, seed=3, **RADII)
    planner.setup()
    start, a, b = si.allocState(), si.allocState(), si.allocState()
    start.setX(9.1)      # just left of the wall (x > 9.4 inflated), facing it: controls turn invalid
    start.setY(5.0)
    start.setYaw(0.0)
    target = (9.3, 7.0, 1.0)
    ctrl = planner._ctrl_work
    # replay the five candidates from the same generator state, by hand
    planner.reseed(3)
    candidates = []
    for _ in range(5):
        values = planner._sampler.control(ctrl)
        steps = planner._sampler.steps()
        valid = si.propagateWhileValid(start, ctrl, steps, a)
        candidates.append((values, steps, valid, (a.getX(), a.getY(), a.getYaw())))
    truncated = [c for c in candidates if c[2] < c[1]]
    counting = [c for c in candidates if (c[2] == c[1] if whole else c[2] >= si.getMinControlDuration())]
    assert counting and truncated, "some candidates turn invalid (else the test shows nothing)"
    assert whole or any(c in counting for c in truncated), "a truncated prefix competes"
    best = min(counting, key=lambda c: se2_distance(np.array([c[3]]), target)[0])

    planner.reseed(3)
    values, steps, result, spare = planner._propagate_best(start, ctrl, a, b, target=target, k=5, whole=whole)
    assert values == best[0]
    assert steps == (best[1] if whole else best[2])
    assert (result.getX(), result.getY(), result.getYaw()) == best[3]
    assert [ctrl[0], ctrl[1]] == values      # the winner's control is left in the scratch control
    assert {id(result), id(spare)} == {id(a), id(b)}


def test_published_settings_are_the_papers(make_toy):
    planner = SST(make_toy().si, **SST.PUBLISHED)
    assert planner.getPropagation() == "whole"
    assert planner.getControlSamples() == 1
    with pytest.raises(ParameterError, match="propagation"):
        planner.setPropagation("all")
    with pytest.raises(ParameterError, match="control_samples"):
        SST(make_toy().si, control_samples=0)


def test_prefix_and_whole_agree_where_no_motion_turns_invalid(make_toy, toy_lib):
    # in the toy's open space nearly every motion is wholly valid; the two searches coincide
    # until the first truncated motion, and both solve
    paths = []
    for propagation in ("prefix", "whole"):
        toy = make_toy()
        planner = SST(toy.si, seed=SEED, max_iterations=BUDGET, propagation=propagation, **RADII)
        toy_lib.assert_exact_and_valid(toy, plan(toy, planner))
        paths.append(toy_lib.path_arrays(toy.pdef.getSolutionPath()))
    for a, b in zip(*paths):
        np.testing.assert_array_equal(a, b)


# -- slope15 at 50 kg, the paper's Section 4.3 problem -------------------------------------------
# (under the old neighbourhood step bound its ramp edges were safe only below ~0.01-0.02 m/s at
# 50 kg, and delta_s = 0.5 m pruned every slow motion across them; the tight bound, exact over the
# cells a step crosses, lets both radii climb)

SLOPE15_BUDGET = 2000   # iterations; with (0.2, 0.05) and 10 controls seed 0 solves at ~750


@pytest.mark.parametrize("radii, solves", [((0.2, 0.05), True), ((1.0, 0.5), True)])
def test_slope15_needs_a_pruning_radius_below_the_slow_motions_reach(slope15_run, radii, solves):
    run = slope15_run(lambda setup: SST(setup.si, seed=0, selection_radius=radii[0], pruning_radius=radii[1],
                                        control_samples=10, max_iterations=SLOPE15_BUDGET))
    planner = run.planner
    # plan()'s space weighs the heading 0: witnesses and selection measure position only
    assert (planner._nodes.wp, planner._nodes.wr) == (1.0, 0.0)
    n = planner._n
    y_max = float(planner._nodes.y[:n][planner._alive[:n]].max())
    if solves:
        assert run.exact
        ver = run.result.verify()
        assert ver.passed, ver
        assert ver.goal_distance < 0.5 + 1e-6
        assert y_max > 16.5
    else:
        # a node within delta_s of its parent's witness costs more than the parent and is dropped:
        # with delta_s = 0.5 m the slow motions that cross the ramp's lower edge (y = 6) never stay
        assert not run.exact
        assert y_max < 6.0


def test_slope15_same_seed_same_path(slope15_run):
    arrays = []
    for _ in range(2):
        run = slope15_run(lambda setup: SST(setup.si, seed=2, selection_radius=0.2, pruning_radius=0.05,
                                            control_samples=10, max_iterations=600))
        assert run.exact
        arrays.append((run.result.states, run.result.controls, run.result.durations))
    for a, b in zip(*arrays):
        np.testing.assert_array_equal(a, b)
