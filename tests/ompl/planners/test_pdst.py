"""PDST (Python, ob.Planner subclass) on the toy car problem, with real OMPL."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ompl import base as ob
from ompl import tools as ot

from ompl_slip.errors import ParameterError
from ompl_slip.ompl.planners.pdst import PDST

EXACT = ob.PlannerStatus.EXACT_SOLUTION
APPROX = ob.PlannerStatus.APPROXIMATE_SOLUTION
SEED = 4   # solves the toy in ~5600 iterations (about a CPU second)


def plan(toy, planner, time_limit=120.0):
    toy.ss.setPlanner(planner)
    return toy.ss.solve(time_limit)


def test_exact_solution_rechecked_independently(make_toy, toy_lib):
    toy = make_toy()
    planner = PDST(toy.si, seed=SEED)
    toy_lib.assert_exact_and_valid(toy, plan(toy, planner))
    assert planner.getName() == "pyPDST"
    # a solve after an exact solution returns it again without planning
    assert toy.ss.solve(1.0) == EXACT
    assert planner.last_iterations == 0


def test_subdivision_tree_invariants(make_toy):
    toy = make_toy()
    planner = PDST(toy.si, seed=SEED, max_iterations=400)
    assert plan(toy, planner) == APPROX
    planner.check_invariants()
    # every iteration that adds a path splits one cell in two; the root path needs no split
    assert planner.num_cells == 1 + 2 * (planner.num_paths - 1)
    assert planner.num_segments >= planner.num_paths
    # the next selection is the motion of lowest priority / cell volume
    scores = [m.priority / m.cell.volume for m in planner._motions]
    top = planner._pop_top()
    assert top.priority / top.cell.volume == min(scores)


def test_first_iteration_priorities(make_toy):
    toy = make_toy()
    planner = PDST(toy.si, seed=SEED, max_iterations=1)
    plan(toy, planner)
    # the root segment (priority 0) was selected and doubled: 2 * 0 + 1; the new path got the
    # iteration number 1 as priority; the root's cell was split in two
    assert planner._motions[0].priority == 1.0
    new_motions = [m for m in planner._motions if m.path is planner._paths[1]]
    assert new_motions and all(m.priority == 1.0 for m in new_motions)
    assert planner.num_cells == 3
    assert all(c.volume == 0.5 for c in planner.leaf_cells())


def test_same_seed_same_path_other_seed_other_path(make_toy, toy_lib):
    arrays = []
    for seed in (2, 2, 3):
        toy = make_toy()
        plan(toy, PDST(toy.si, seed=seed, max_iterations=600))
        arrays.append(toy_lib.path_arrays(toy.pdef.getSolutionPath()))
    for a, b in zip(arrays[0], arrays[1]):
        np.testing.assert_array_equal(a, b)
    assert arrays[0][0].shape != arrays[2][0].shape or not np.array_equal(arrays[0][0], arrays[2][0])


def test_time_out_reports_closest_approximate_solution(make_toy, toy_lib):
    toy = make_toy()
    status = plan(toy, PDST(toy.si, seed=SEED, max_iterations=50))
    assert status == APPROX and status.asString() == "Approximate solution"
    assert toy.pdef.hasApproximateSolution() and not toy.pdef.hasExactSolution()
    res = toy_lib.check_path(toy.pdef.getSolutionPath())
    assert res.all_valid and res.max_state_mismatch < toy_lib.STATE_MATCH_ATOL
    assert toy.pdef.getSolutionDifference() == pytest.approx(res.end_goal_distance, abs=1e-6)


def test_custom_projection_with_yaw(make_toy):
    toy = make_toy()
    planner = PDST(toy.si, seed=SEED, max_iterations=300, projection=lambda x, y, yaw: (x, y, yaw),
                   projection_bounds=((0.0, 0.0, -math.pi), (20.0, 20.0, math.pi)))
    plan(toy, planner)
    planner.check_invariants()
    dims = {c.dim for c in planner._cells}
    assert dims == {0, 1, 2}   # splits cycle through x, y and yaw


@pytest.mark.parametrize("kwargs, match", [
    ({"goal_control_samples": 0}, "goal_control_samples"),
    ({"goal_bias": -0.1}, "goal_bias"),
    ({"projection": lambda x, y, t: (x,)}, "projection_bounds"),
    ({"projection": lambda x, y, t: (x,), "projection_bounds": ((1.0,), (0.0,))}, "projection_bounds"),
    ({"projection": "xy", "projection_bounds": ((0.0,), (1.0,))}, "projection"),
])
def test_bad_parameters_name_the_parameter(make_toy, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        PDST(make_toy().si, **kwargs)


def test_benchmark_runs_and_writes_log(make_toy, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    toy = make_toy()
    bench = ot.Benchmark(toy.ss, "toy_pdst")
    bench.addPlanner(PDST(toy.si, seed=SEED))
    req = ot.Request()
    req.maxTime = 0.5
    req.runCount = 1
    req.displayProgress = False
    req.saveConsoleOutput = False   # else OMPL writes <host>_<date>.console into the cwd
    bench.benchmark(req)
    log = tmp_path / "pdst.log"
    bench.saveResultsToFile(str(log))
    text = log.read_text()
    assert "control_pyPDST" in text and "1 runs" in text
    del bench


def test_compound_state_space_gives_the_same_search(make_toy, toy_lib):
    # SE2 x wheel speeds: states along a path are re-propagated instead of rebuilt from (x, y, yaw)
    paths = []
    for space in ("se2", "compound"):
        toy = make_toy("position", space)
        plan(toy, PDST(toy.si, seed=SEED, max_iterations=600))
        res = toy_lib.check_path(toy.pdef.getSolutionPath())
        assert res.all_valid and res.max_state_mismatch < toy_lib.STATE_MATCH_ATOL
        paths.append(toy_lib.path_arrays(toy.pdef.getSolutionPath()))
    for a, b in zip(*paths):
        np.testing.assert_array_equal(a, b)


def test_start_inside_the_wall_is_invalid_start(make_toy):
    toy = make_toy()
    start = toy.si.allocState()
    start.setX(10.0)
    start.setY(5.0)
    start.setYaw(0.0)
    toy.ss.setStartState(start)
    assert plan(toy, PDST(toy.si, seed=SEED), 5.0) == ob.PlannerStatus.INVALID_START


# -- Voronoi selection and directed expansions ---------------------------------------------------


def test_published_settings_are_the_papers(make_toy):
    planner = PDST(make_toy().si, **PDST.PUBLISHED)
    assert planner.getVoronoiBias() == 0.0
    assert planner.getControlSamples() == 1
    for kwargs, match in (({"voronoi_bias": 1.5}, "voronoi_bias"), ({"control_samples": 0}, "control_samples")):
        with pytest.raises(ParameterError, match=match):
            PDST(make_toy().si, **kwargs)


@pytest.mark.parametrize("voronoi_bias", [0.5, 1.0])
def test_voronoi_selection_keeps_the_subdivision_invariants(make_toy, voronoi_bias):
    toy = make_toy()
    planner = PDST(toy.si, seed=SEED, max_iterations=400, voronoi_bias=voronoi_bias)
    plan(toy, planner)
    planner.check_invariants()
    # a Voronoi-selected segment is split like a queue-selected one: one cell split per new path
    assert planner.num_cells == 1 + 2 * (planner.num_paths - 1)


# -- slope15 at 50 kg, the paper's Section 4.3 problem -------------------------------------------
# (its ramp edges are safe only below ~0.01-0.02 m/s at 50 kg, a fraction of a per cent of the
# uniformly sampled controls)

SLOPE15_BUDGET = 3000   # iterations; with the defaults seed 0 solves at ~1800


def test_slope15_defaults_solve_and_the_published_pdst_stays_below_the_ramp(slope15_run):
    run = slope15_run(lambda setup: PDST(setup.si, seed=0, max_iterations=SLOPE15_BUDGET))
    assert run.exact
    ver = run.result.verify()
    assert ver.passed, ver
    assert ver.goal_distance < 0.5 + 1e-6
    run.planner.check_invariants()

    published = slope15_run(lambda setup: PDST(setup.si, seed=0, max_iterations=SLOPE15_BUDGET, **PDST.PUBLISHED))
    assert not published.exact
    assert published.planner.last_iterations == SLOPE15_BUDGET
    # its selection stays where the tree is dense: no path end beyond the ramp's upper edge (y = 14)
    # (the lower edge, y = 6, until the step check became exact over the cells a step crosses)
    assert max(path.xyt[-1][1] for path in published.planner._paths) < 14.0


def test_slope15_same_seed_same_path(slope15_run):
    arrays = []
    for _ in range(2):
        run = slope15_run(lambda setup: PDST(setup.si, seed=3, max_iterations=SLOPE15_BUDGET))
        assert run.exact
        arrays.append((run.result.states, run.result.controls, run.result.durations))
    for a, b in zip(*arrays):
        np.testing.assert_array_equal(a, b)
