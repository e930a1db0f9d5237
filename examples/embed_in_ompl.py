"""Use ompl-slip's validity checker inside your own OMPL setups.

1. A control ``oc.SimpleSetup`` you build yourself on an SE2 state space, with the planner you
   choose and configure (here ``oc.EST``), our checker and our propagator.
2. A geometric ``og.SimpleSetup`` on a Dubins state space (SE2 and Reeds-Shepp work the same
   way) with ``og.RRTConnect``; the checker evaluates each state at a nominal speed.

Both run on ``terrains/slope15.ply``, the paper's 15 deg ramp, from (10, 3) to (10, 17), and
print what the planner found and the largest risks along the path.

Run: ``python examples/embed_in_ompl.py [--time S]``
"""

from __future__ import annotations

import argparse
import gc
import math
from pathlib import Path

import numpy as np
from ompl import base as ob
from ompl import control as oc
from ompl import geometric as og
from ompl import util as ou

from ompl_slip import RiskModel, Rover, SlipModel, SlipRiskValidityChecker, Terrain
from ompl_slip.trajectory import evaluate, simulate

TERRAIN = Path(__file__).resolve().parents[1] / "terrains" / "slope15.ply"
START, GOAL = (10.0, 3.0, math.pi / 2), (10.0, 17.0)


def se2_bounds(space, terrain: Terrain) -> None:
    b = ob.RealVectorBounds(2)
    x0, y0, x1, y1 = terrain.bounds
    b.setLow(0, x0)
    b.setLow(1, y0)
    b.setHigh(0, x1)
    b.setHigh(1, y1)
    space.setBounds(b)


def control_setup(terrain: Terrain, rover: Rover, time_limit: float) -> dict:
    """Your own control SimpleSetup, with ompl-slip's checker and propagator."""
    space = ob.SE2StateSpace()
    se2_bounds(space, terrain)
    space.setSubspaceWeight(1, 0.0)  # goal distance by position only: the goal heading is free
    cspace = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(rover.omega_min)
    cb.setHigh(rover.omega_max)
    cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(0.25)
    si.setMinMaxControlDuration(4, 40)
    checker = SlipRiskValidityChecker(si, terrain, rover, SlipModel(), RiskModel(alpha=0.7))
    ss.setStateValidityChecker(checker)
    ss.setStatePropagator(checker.propagate)
    start, goal = space.allocState(), space.allocState()
    start.setXY(*START[:2])
    start.setYaw(START[2])
    goal.setXY(*GOAL)
    goal.setYaw(0.0)
    checker.register(*START)  # the rover starts standing still
    ss.setStartAndGoalStates(start, goal, 0.5)
    ss.setPlanner(oc.EST(si))  # your planner, configured as you like
    status = ss.solve(time_limit)
    out = {"status": status.asString(), "exact": ss.getProblemDefinition().hasExactSolution()}
    if out["exact"]:
        path = ss.getSolutionPath()
        controls = [(c[0], c[1]) for c in path.getControls()]
        durations = list(path.getControlDurations())
        samples, _ = simulate(START, controls, durations, rover, dt=0.05)
        traj = evaluate(terrain, rover, SlipModel(), RiskModel(alpha=0.7), samples, controls)
        out.update(duration=float(sum(durations)), max_rho_s=float(traj.rho_s.max()),
                   max_rho_beta=float(traj.rho_beta.max()))
    return out


def geometric_setup(terrain: Terrain, time_limit: float, nominal_speed: float = 0.08) -> dict:
    """A geometric SimpleSetup on a Dubins space; states checked at a nominal speed."""
    space = ob.DubinsStateSpace(1.0)  # turning radius 1 m
    se2_bounds(space, terrain)
    ss = og.SimpleSetup(space)
    checker = SlipRiskValidityChecker(ss.getSpaceInformation(), terrain, nominal_speed=nominal_speed)
    ss.setStateValidityChecker(checker)
    ss.getSpaceInformation().setStateValidityCheckingResolution(0.002)
    start, goal = space.allocState(), space.allocState()
    start.setXY(*START[:2])
    start.setYaw(START[2])
    goal.setXY(*GOAL)
    goal.setYaw(START[2])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    status = ss.solve(time_limit)
    out = {"status": status.asString(), "exact": status == ob.PlannerStatus.EXACT_SOLUTION}
    if out["exact"]:
        path = ss.getSolutionPath()
        path.interpolate(400)
        xyz = np.array([[s.getX(), s.getY(), s.getYaw()] for s in path.getStates()])
        g, psi = terrain.slope_and_heading(xyz[:, 0], xyz[:, 1], xyz[:, 2])
        rs, rb = RiskModel().risks(*SlipModel().slip(g, psi, nominal_speed / 0.168, 50.0))
        out.update(length=float(path.length()), max_rho_s=float(rs.max()), max_rho_beta=float(rb.max()))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time", type=float, default=20.0, help="time limit per solve, s (default 20)")
    args = parser.parse_args(argv)
    ou.setLogLevel(ou.LOG_WARN)
    terrain = Terrain.load(TERRAIN)
    results = {"control (oc.EST)": control_setup(terrain, Rover(mass=80.0), args.time),
               "geometric (Dubins, og.RRTConnect)": geometric_setup(terrain, args.time)}
    gc.collect()  # release OMPL objects before exit
    for name, out in results.items():
        print(f"{name}: " + ", ".join(f"{k} = {v:.3f}" if isinstance(v, float) else f"{k} = {v}"
                                      for k, v in out.items()))
    return 0 if all(out["exact"] for out in results.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
