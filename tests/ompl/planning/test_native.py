"""Run-time detection of the wheel's native planners, and a clean interpreter exit after planning."""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from ompl import base as ob
from ompl import control as oc

from ompl_slip.ompl.planning.native import (
    _make_grid_decomposition_class,
    native_constructible,
    native_syclop_guidance_works,
)

OMPL_VERSION = importlib.metadata.version("ompl")


def _builds(cls_name, si):
    """Independent of the helper: does oc.<cls_name>(si) construct?"""
    try:
        getattr(oc, cls_name)(si)
    except TypeError as exc:
        assert "no constructor defined" in str(exc)
        return False
    return True


@pytest.mark.parametrize("name", ["RRT", "KPIECE1", "EST"])
def test_always_bound_planners_are_constructible(make_toy, name):
    assert native_constructible(name, make_toy().si) is True


@pytest.mark.parametrize("name", ["SST", "PDST"])
def test_helper_agrees_with_construction(make_toy, name):
    si = make_toy().si
    assert native_constructible(name, si) is _builds(name, si)


@pytest.mark.parametrize("name", ["SyclopRRT", "SyclopEST"])
def test_syclop_is_constructible_with_a_python_decomposition(make_toy, name):
    assert native_constructible(name, make_toy().si) is True


def test_unknown_class_is_not_constructible(make_toy):
    assert native_constructible("NoSuchPlanner", make_toy().si) is False


@pytest.mark.skipif(OMPL_VERSION != "2.0.1", reason="records the state of the ompl 2.0.1 wheel")
def test_known_defects_of_the_2_0_1_wheel(make_toy):
    si = make_toy().si
    assert not native_constructible("SST", si)
    assert not native_constructible("PDST", si)
    assert not native_syclop_guidance_works()


def test_guidance_helper_agrees_with_locate_region(make_toy):
    # one more independent probe: two far-apart states of a 2 x 2 grid over the toy's 20 m world
    toy = make_toy()
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(20.0)
    dec = _make_grid_decomposition_class()(2, 2, bounds)
    a, b = toy.si.allocState(), toy.si.allocState()
    a.setXY(5.0, 5.0)
    b.setXY(15.0, 15.0)
    a.setYaw(0.0)
    b.setYaw(0.0)
    distinct = dec.locateRegion(a) != dec.locateRegion(b)
    assert native_syclop_guidance_works() is distinct


SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    import conftest as toy
    from ompl import base as ob
    from ompl_slip.ompl.planning.native import native_constructible, native_syclop_guidance_works
    from ompl_slip.ompl.planners.sst import SST
    from ompl_slip.ompl.planners.pdst import PDST
    from ompl_slip.ompl.planners.syclop import SyclopRRT, SyclopEST

    def main():
        native_syclop_guidance_works()
        for make in (lambda si: SST(si, seed=1, selection_radius=1.0, pruning_radius=0.5, max_iterations=300),
                     lambda si: PDST(si, seed=1, max_iterations=300),
                     lambda si: SyclopRRT(si, seed=1, num_free_volume_samples=2000, max_iterations=300),
                     lambda si: SyclopEST(si, seed=1, num_free_volume_samples=2000, max_iterations=300)):
            problem = toy.build_toy()
            native_constructible("SST", problem.si)
            planner = make(problem.si)
            problem.ss.setPlanner(planner)
            status = problem.ss.solve(30.0)
            assert status in (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION)
            toy.check_path(problem.pdef.getSolutionPath())
            print(planner.getName(), status.asString())

    main()
""")


def test_planning_script_exits_without_nanobind_leaks(tmp_path):
    tests = str(Path(__file__).parents[1])          # tests/ompl: its conftest is the toy
    script = tmp_path / "plan_and_exit.py"
    script.write_text(SCRIPT.format(tests=tests))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ("pySST", "pyPDST", "pySyclopRRT", "pySyclopEST"):
        assert name in proc.stdout
    assert "nanobind: leaked" not in proc.stderr, proc.stderr[-2000:]
