"""Run-time detection of what the installed ompl wheel can do natively.

Two defects of the ompl 2.0.1 wheel (nanobind bindings) decide where this package substitutes its
Python planners:

* ``oc.SST`` and ``oc.PDST`` are bound without constructors: ``oc.SST(si)`` raises
  ``TypeError: ... no constructor defined!``. :func:`native_constructible` tries.
* ``oc.GridDecomposition.project(state, coord)`` overridden in Python receives ``coord`` as a
  *copy* (a Python list converted from ``std::vector<double>&``), so its writes never reach C++:
  ``locateRegion`` maps every state to region 0 and native Syclop is unguided (it then runs to the
  time limit). :func:`native_syclop_guidance_works` checks on a small SE2 problem.

Both checks build small OMPL objects in function scope and release them, so they leave nothing
behind at interpreter exit.
"""

from __future__ import annotations

import gc
import logging
from functools import lru_cache
from typing import Any

from ompl import base as ob
from ompl import control as oc

__all__ = ["native_constructible", "native_syclop_guidance_works"]

log = logging.getLogger(__name__)

_NO_CONSTRUCTOR = "no constructor defined"


def _make_grid_decomposition_class():
    """A Python ``oc.GridDecomposition`` over the (x, y) of SE2 states (the demos' recipe)."""

    class XYGrid(oc.GridDecomposition):
        def project(self, state, coord):
            coord[0] = state.getX()
            coord[1] = state.getY()

        def sampleFullState(self, sampler, coord, state):
            sampler.sampleUniform(state)
            state.setXY(coord[0], coord[1])

    return XYGrid


def _small_se2_problem() -> tuple[Any, Any, Any]:
    """(space, control space, SpaceInformation) of a 10 m x 10 m SE2 problem, set up."""
    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(10.0)
    space.setBounds(bounds)
    cspace = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(-1.0)
    cb.setHigh(1.0)
    cspace.setBounds(cb)
    si = oc.SpaceInformation(space, cspace)
    si.setStateValidityChecker(_always_valid)
    si.setStatePropagator(_stay)
    si.setPropagationStepSize(0.1)
    si.setMinMaxControlDuration(1, 10)
    si.setup()
    return space, cspace, si


def _always_valid(state) -> bool:
    return True


def _stay(start, control, duration, result) -> None:
    result.setX(start.getX())
    result.setY(start.getY())
    result.setYaw(start.getYaw())


def native_constructible(cls_name: str, si: "oc.SpaceInformation", *args: Any) -> bool:
    """True when ``oc.<cls_name>(si, *args)`` builds a planner in this wheel.

    Parameters
    ----------
    cls_name : str
        Name of a planner class in ``ompl.control`` (``"SST"``, ``"PDST"``, ``"RRT"``, ...).
    si : oc.SpaceInformation
        The space information to build it on.
    *args
        Further constructor arguments. For the Syclop classes without arguments, a 2 x 2
        Python ``oc.GridDecomposition`` is supplied (constructibility only; whether its guidance
        works is :func:`native_syclop_guidance_works`).

    Returns
    -------
    bool
        False when the class is missing or bound without a constructor ("no constructor
        defined!"); other construction errors (wrong arguments) also give False, logged.
    """
    cls = getattr(oc, cls_name, None)
    if cls is None:
        log.info("ompl.control has no %s", cls_name)
        return False
    if not args and cls_name.startswith("Syclop"):
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0.0)
        bounds.setHigh(1.0)
        args = (_make_grid_decomposition_class()(2, 2, bounds),)
    try:
        planner = cls(si, *args)
    except TypeError as exc:
        if _NO_CONSTRUCTOR in str(exc):
            log.info("ompl.control.%s is bound without a constructor in this wheel", cls_name)
        else:
            log.info("ompl.control.%s(si, ...) failed: %s", cls_name, exc)
        return False
    del planner
    return True


@lru_cache(maxsize=1)
def native_syclop_guidance_works() -> bool:
    """True when a Python ``oc.GridDecomposition`` subclass locates states in their own regions.

    Builds a 4 x 4 grid over a 10 m x 10 m SE2 problem, puts a state at the centre of each of
    four cells in different rows and columns and checks that ``locateRegion`` returns four
    different regions, each the one ``project`` implies (OMPL numbers regions x-major:
    ``ix * 4 + iy``). Cached: the answer depends only on the installed wheel.
    """
    space, cspace, si = _small_se2_problem()
    try:
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0.0)
        bounds.setHigh(10.0)
        decomposition = _make_grid_decomposition_class()(4, 2, bounds)
        state = si.allocState()
        located, expected = [], []
        for ix, iy in ((0, 0), (1, 2), (2, 1), (3, 3)):
            state.setX(1.25 + 2.5 * ix)
            state.setY(1.25 + 2.5 * iy)
            state.setYaw(0.0)
            located.append(int(decomposition.locateRegion(state)))
            expected.append(ix * 4 + iy)
        works = located == expected
        if not works:
            log.info("native Syclop guidance is broken in this wheel: locateRegion gave %s for regions %s",
                     located, expected)
        del state, decomposition, bounds
        return works
    finally:
        del si, cspace, space
        gc.collect()
