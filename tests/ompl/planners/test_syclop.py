"""SyclopRRT / SyclopEST (Python, ob.Planner subclasses) and their GridDecomposition, with real
OMPL on the toy car problem."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from ompl import base as ob
from ompl import tools as ot

from ompl_slip.errors import ParameterError, PlanningError
from ompl_slip.ompl.planners.syclop import GridDecomposition, SyclopEST, SyclopRRT

EXACT = ob.PlannerStatus.EXACT_SOLUTION
APPROX = ob.PlannerStatus.APPROXIMATE_SOLUTION
PLANNERS = [SyclopRRT, SyclopEST]


def plan(toy, planner, time_limit=120.0):
    toy.ss.setPlanner(planner)
    return toy.ss.solve(time_limit)


# -- decomposition ----------------------------------------------------------------------------------


def test_regions_are_numbered_x_major_like_ompl():
    dec = GridDecomposition(10, (0.0, 0.0), (20.0, 20.0))   # 2 m cells
    assert dec.num_regions == 100
    # region = ix * ny + iy with ix = floor(x / 2), iy = floor(y / 2)
    assert dec.region_of(2.0, 2.0) == 1 * 10 + 1 == 11
    assert dec.region_of(18.0, 18.0) == 9 * 10 + 9 == 99
    assert dec.region_of(19.99, 0.5) == 9 * 10 + 0 == 90
    assert dec.region_of(0.5, 19.99) == 0 * 10 + 9 == 9
    assert dec.region_of(20.0, 20.0) == 99          # the upper border belongs to the last cell
    assert dec.region_of(-1.0, 25.0) == 9           # outside: nearest border cell
    assert dec.region_bounds(11) == ((2.0, 2.0), (4.0, 4.0))
    assert dec.region_volume(11) == 4.0
    xs = np.array([2.0, 18.0, 19.99, 0.5, 20.0, -1.0])
    ys = np.array([2.0, 18.0, 0.5, 19.99, 20.0, 25.0])
    assert dec.regions_of(xs, ys).tolist() == [dec.region_of(x, y) for x, y in zip(xs, ys)]


def test_neighbours_are_the_eight_around():
    dec = GridDecomposition((4, 3), (0.0, 0.0), (4.0, 3.0))
    assert dec.neighbors(0) == [1, 3, 4]                      # corner (0, 0)
    assert dec.neighbors(4) == [0, 1, 2, 3, 5, 6, 7, 8]       # (1, 1): all eight
    assert dec.neighbors(11) == [7, 8, 10]                    # corner (3, 2)
    for r in range(dec.num_regions):
        assert all(r in dec.neighbors(s) for s in dec.neighbors(r))


def test_region_samples_stay_in_their_region():
    dec = GridDecomposition((5, 7), (-3.0, 1.0), (7.0, 8.0))
    rng = np.random.default_rng(0)
    for r in range(dec.num_regions):
        for u1, u2 in rng.random((20, 2)):
            assert dec.region_of(*dec.sample(r, u1, u2)) == r


def test_region_of_a_planner_state(make_toy):
    toy = make_toy()
    planner = SyclopRRT(toy.si, GridDecomposition(10, (0.0, 0.0), (20.0, 20.0)))
    planner.setup()
    s = toy.si.allocState()
    for (x, y), region in (((2.0, 2.0), 11), ((18.0, 3.0), 91), ((5.0, 17.0), 28)):
        s.setX(x)
        s.setY(y)
        s.setYaw(1.0)
        assert planner.region_of_state(s) == region


@pytest.mark.parametrize("args, match", [
    ((0, (0, 0), (1, 1)), "cells"),
    (("x", (0, 0), (1, 1)), "cells"),
    ((2, (0, 0), (0, 1)), "low, high"),
])
def test_bad_decomposition_names_the_argument(args, match):
    with pytest.raises(ParameterError, match=match):
        GridDecomposition(*args)


# -- high level -------------------------------------------------------------------------------------


def test_sampled_free_volume_matches_the_geometry(make_toy, toy_lib):
    toy = make_toy()
    planner = SyclopRRT(toy.si, seed=0, num_free_volume_samples=40000)   # 400 per region
    toy.ss.setPlanner(planner)
    toy.ss.setup()
    planner.prepare_estimates()
    dec = planner.decomposition
    # the fraction of each 2 m cell that the (inflated) checker accepts, on a 5 cm grid
    g = (np.arange(400) + 0.5) * 0.05
    gx, gy = np.meshgrid(g, g, indexing="ij")
    ok = toy_lib.valid_xy(gx, gy, toy_lib.PLANNING_MARGIN)
    expected = ok.reshape(10, 40, 10, 40).mean(axis=(1, 3)).ravel()   # x-major, as the regions
    # binomial sampling error with 400 samples: sd <= 0.025; allow 4 sd
    assert np.max(np.abs(planner.free_fraction - expected)) < 0.1
    wall = [dec.region_of(9.0, 5.0), dec.region_of(11.0, 5.0)]
    assert np.all(planner.free_fraction[wall] < 0.8)


def test_shortest_lead_avoids_blocked_regions_given_by_the_hook(make_toy):
    # regions in column ix = 5 are blocked except (5, 7): the lead must pass there
    def free(region):
        ix, iy = divmod(region, 10)
        return 0.0 if ix == 5 and iy != 7 else 1.0

    toy = make_toy()
    dec = GridDecomposition(10, (0.0, 0.0), (20.0, 20.0), free_volume=free)
    planner = SyclopRRT(toy.si, dec, seed=0)
    toy.ss.setPlanner(planner)
    toy.ss.setup()
    planner.prepare_estimates()
    start, goal = dec.region_of(2.0, 2.0), dec.region_of(18.0, 18.0)
    lead = planner.compute_lead(start, goal, shortest=True)
    assert lead[0] == start and lead[-1] == goal
    assert all(b in dec.neighbors(a) for a, b in zip(lead[:-1], lead[1:]))
    assert all(free(r) > 0.0 for r in lead)
    assert 5 * 10 + 7 in lead
    random_lead = planner.compute_lead(start, goal, shortest=False)
    assert random_lead[0] == start and random_lead[-1] == goal
    assert all(b in dec.neighbors(a) for a, b in zip(random_lead[:-1], random_lead[1:]))


def test_sampled_lead_crosses_the_wall_through_the_gap(make_toy):
    toy = make_toy()
    planner = SyclopRRT(toy.si, seed=0, num_free_volume_samples=40000)
    toy.ss.setPlanner(planner)
    toy.ss.setup()
    planner.prepare_estimates()
    dec = planner.decomposition
    lead = planner.compute_lead(dec.region_of(2.0, 2.0), dec.region_of(18.0, 18.0), shortest=True)
    coords = [dec.coords(r) for r in lead]
    # the wall (x in [9.5, 10.5]) lies in columns 4 and 5; its gap (y in [12, 15]) in rows 6 and 7
    assert all(iy in (6, 7) for ix, iy in coords if ix in (4, 5)), coords


# -- planning ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", PLANNERS)
def test_exact_solution_well_within_the_time_limit(make_toy, toy_lib, cls):
    toy = make_toy()
    planner = cls(toy.si, seed=1)
    limit = 60.0
    t0 = time.process_time()
    status = plan(toy, planner, limit)
    cpu = time.process_time() - t0
    toy_lib.assert_exact_and_valid(toy, status)
    # it stops at its solution, about a CPU second here (native Syclop runs to the limit); CPU
    # time, not wall time, so that a loaded machine does not fail it
    assert cpu < limit / 6, cpu
    assert len(planner.leads) >= 1 and planner.getName() == "py" + cls.__name__


def test_regional_nearest_neighbours(make_toy, toy_lib):
    toy = make_toy()
    planner = SyclopRRT(toy.si, seed=2, regional_nn=True, num_free_volume_samples=5000)
    toy_lib.assert_exact_and_valid(toy, plan(toy, planner, 60.0))


@pytest.mark.parametrize("cls", PLANNERS)
def test_goal_state_and_compound_state_space(make_toy, toy_lib, cls):
    # SE2 x wheel speeds (weight 0) behaves as plain SE2: same seed, same path
    paths = []
    for space in ("se2", "compound"):
        toy = make_toy("state", space)
        toy_lib.assert_exact_and_valid(toy, plan(toy, cls(toy.si, seed=1)))
        paths.append(toy_lib.path_arrays(toy.pdef.getSolutionPath()))
    for a, b in zip(*paths):
        np.testing.assert_array_equal(a, b)


def test_same_seed_same_path(make_toy, toy_lib):
    arrays = []
    for seed in (3, 3, 4):
        toy = make_toy()
        plan(toy, SyclopRRT(toy.si, seed=seed, num_free_volume_samples=5000))
        arrays.append(toy_lib.path_arrays(toy.pdef.getSolutionPath()))
    for a, b in zip(arrays[0], arrays[1]):
        np.testing.assert_array_equal(a, b)
    assert arrays[0][0].shape != arrays[2][0].shape or not np.array_equal(arrays[0][0], arrays[2][0])


@pytest.mark.parametrize("cls", PLANNERS)
def test_approximate_solution_is_reported_as_approximate(make_toy, toy_lib, cls):
    # native Syclop returns EXACT_SOLUTION for an approximate one; these do not
    toy = make_toy()
    status = plan(toy, cls(toy.si, seed=1, num_free_volume_samples=1000, max_iterations=30))
    assert status == APPROX and status.asString() == "Approximate solution"
    assert toy.pdef.hasApproximateSolution() and not toy.pdef.hasExactSolution()
    res = toy_lib.check_path(toy.pdef.getSolutionPath())
    assert res.all_valid and res.end_goal_distance > toy_lib.GOAL_TOLERANCE


def test_short_time_limit_is_respected_during_estimation(make_toy):
    toy = make_toy()
    planner = SyclopRRT(toy.si, seed=1, num_free_volume_samples=10_000_000)   # minutes to sample
    t0 = time.perf_counter()
    status = plan(toy, planner, 0.3)
    assert time.perf_counter() - t0 < 10.0     # sampling 1e7 free-volume points takes minutes; 10 s allows a loaded machine
    assert status in (APPROX, ob.PlannerStatus.TIMEOUT)


def test_non_sampleable_goal_is_invalid_goal(make_toy, toy_lib):
    class Disc(ob.GoalRegion):
        def distanceGoal(self, state):
            return math.hypot(state.getX() - 18.0, state.getY() - 18.0)

    toy = make_toy()
    goal = Disc(toy.si)
    goal.setThreshold(0.5)
    toy.ss.setGoal(goal)
    status = plan(toy, SyclopEST(toy.si, seed=1, num_free_volume_samples=1000), 5.0)
    assert status == ob.PlannerStatus.INVALID_GOAL


def test_hook_must_return_fractions(make_toy):
    toy = make_toy()
    dec = GridDecomposition(4, (0.0, 0.0), (20.0, 20.0), free_volume=lambda r: 2.0)
    planner = SyclopEST(toy.si, dec, seed=1)
    toy.ss.setPlanner(planner)
    with pytest.raises(ParameterError, match="free_volume"):
        toy.ss.solve(5.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"prob_shortest_path_lead": 1.2}, "prob_shortest_path_lead"),
    ({"prob_add_available_regions": -0.5}, "prob_add_available_regions"),
    ({"prob_abandon_lead_early": 2}, "prob_abandon_lead_early"),
    ({"num_region_expansions": 0}, "num_region_expansions"),
    ({"num_tree_selections": 1.5}, "num_tree_selections"),
    ({"num_free_volume_samples": -1}, "num_free_volume_samples"),
    ({"decomposition": "grid"}, "decomposition"),
])
def test_bad_parameters_name_the_parameter(make_toy, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        SyclopRRT(make_toy().si, **kwargs)


def test_defaults_are_ompls(make_toy):
    p = SyclopRRT(make_toy().si)
    assert (p.getNumFreeVolumeSamples(), p.getProbShortestPathLead(), p.getProbAddingToAvailableRegions(),
            p.getNumRegionExpansions(), p.getNumTreeExpansions(), p.getProbAbandonLeadEarly()) == \
        (100000, 0.95, 0.5, 100, 1, 0.25)


def test_lead_before_estimates_is_an_error(make_toy):
    planner = SyclopRRT(make_toy().si)
    with pytest.raises(PlanningError, match="compute_lead"):
        planner.compute_lead(0, 5)


@pytest.mark.parametrize("cls", PLANNERS)
def test_benchmark_runs_and_writes_log(make_toy, tmp_path, monkeypatch, cls):
    monkeypatch.chdir(tmp_path)
    toy = make_toy()
    bench = ot.Benchmark(toy.ss, "toy_syclop")
    bench.addPlanner(cls(toy.si, seed=1, num_free_volume_samples=5000))
    req = ot.Request()
    req.maxTime = 1.0
    req.runCount = 1
    req.displayProgress = False
    req.saveConsoleOutput = False   # else OMPL writes <host>_<date>.console into the cwd
    bench.benchmark(req)
    log = tmp_path / "syclop.log"
    bench.saveResultsToFile(str(log))
    text = log.read_text()
    assert f"control_py{cls.__name__}" in text and "1 runs" in text
    del bench


# -- slope15 at 50 kg, the paper's Section 4.3 problem -------------------------------------------


@pytest.mark.parametrize("name, seed", [("SyclopRRT", 2), ("SyclopEST", 0)])
def test_slope15_registry_syclop_solves_within_budget(slope15_run, name, seed):
    # built as ompl_slip.plan builds it: the registry's 20 x 20 grid with free volumes from the risk
    # table, and this module's defaults (10 directed controls per extension; these seeds solve at
    # ~2300 and ~1700 extensions)
    from ompl_slip.ompl.planning.registry import build_planner

    def make(setup):
        planner, implementation = build_planner(name, setup.si, setup.context(seed))
        assert implementation == "python" and planner.getControlSamples() == 10
        planner.setMaxIterations(4000)
        return planner

    run = slope15_run(make, seed=seed)
    assert run.exact
    ver = run.result.verify()
    assert ver.passed, ver
    assert ver.goal_distance < 0.5 + 1e-6

