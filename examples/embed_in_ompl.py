"""Use ompl-slip's validity checker inside your own OMPL setups.

1. ``control``: a control ``oc.SimpleSetup`` you build yourself on an SE2 state space, with the
   planner you choose (here ``oc.EST``), our checker and our propagator (wheel-speed controls).
2. ``unicycle``: the structure of OMPL's own demo ``RigidBodyPlanningWithControls``: unicycle
   controls (v, omega) in the demo's box, unchanged (v in [0, 0.3] m/s, omega in [-0.5, 0.5]
   rad/s), your own ``propagate`` (an explicit Euler step, as the demo's), and our checker
   wrapped around it (``checker.wrap(propagate, control="unicycle")``) so that it checks every
   state at the speed and turn rate that really produced it, on the paper's rover. Its wheels
   reach a diamond inside that box (both wheel speeds (v -+ omega d / 2) / r within [0, 1.786]
   rad/s: |omega| <= 2 v / d and |omega| <= 2 (0.3 - v) / d): the wrapper drops the box's
   corners the rover cannot drive, as OMPL drops a motion a system cannot make, and says how
   many it dropped. ``--planner`` RRT, KPIECE1, EST (OMPL's) or SST (this package's, the wheel
   has no SST constructor).
3. ``geometric``: an ``og.SimpleSetup`` on a Dubins state space with ``og.RRTConnect``; with no
   controls, the checker evaluates each state at a nominal speed, and the path is safe only if
   it is driven at that speed.

All run on ``terrains/slope15.ply``, the paper's 15 deg ramp, from (10, 3) facing +y to
(10, 17), and print what the planner found and the independent re-check of the path
(:func:`ompl_slip.ompl.checker.embedding.verify_ompl_path`): the largest risks and whether it passed.

Run: ``python examples/embed_in_ompl.py [--case all|control|unicycle|geometric]
[--planner RRT] [--seed N] [--time S]``
"""

from __future__ import annotations

import argparse
import gc
import math
from pathlib import Path

from ompl import base as ob
from ompl import control as oc
from ompl import geometric as og
from ompl import util as ou

from ompl_slip import RiskModel, Rover, SlipModel, SlipRiskValidityChecker, Terrain
from ompl_slip.safety.lower_bound import lower_bound
from ompl_slip.ompl.planning import seeding
from ompl_slip.ompl.checker.embedding import verify_ompl_path

TERRAIN = Path(__file__).resolve().parents[1] / "terrains" / "slope15.ply"
START, GOAL = (10.0, 3.0, math.pi / 2), (10.0, 17.0)
GOAL_TOLERANCE = 0.5  # m, position only
MASS = 80.0  # kg, rover + cargo: at 80 kg Table 2 predicts less slip on the ramp than at 50 kg

# The unicycle case: OMPL demo's control space on this terrain.
V_RANGE = (0.0, 0.3)        # m/s
OMEGA_RANGE = (-0.5, 0.5)   # rad/s
UNICYCLE_STEP = 0.1         # s, the demo's propagation step
# Controls held 1 to 100 steps (0.1 to 10 s; OMPL's default is 1 to 10): next to the ramp's
# edges the step bound accepts only a few cm/s, and one slow control then crosses an edge.
UNICYCLE_STEPS = (1, 100)
# The paper's rover (r = 0.168 m, d = 0.5 m, wheels 0 .. 0.3 / 0.168 = 1.786 rad/s): the box's
# wheel speeds range from (0 - 0.125) / 0.168 = -0.744 rad/s (turning on the spot) to
# (0.3 + 0.125) / 0.168 = 2.530 rad/s (the outer wheel of a fast turn), so part of the box is
# out of its reach; checker.wrap drops those steps (their results are invalid).
UNICYCLE_ROVER = Rover(mass=MASS)
#: The planners of the unicycle case: OMPL's classes, and this package's SST.
UNICYCLE_PLANNERS = ("RRT", "KPIECE1", "EST", "SST")


def se2_bounds(space, terrain: Terrain) -> None:
    b = ob.RealVectorBounds(2)
    x0, y0, x1, y1 = terrain.bounds
    b.setLow(0, x0)
    b.setLow(1, y0)
    b.setHigh(0, x1)
    b.setHigh(1, y1)
    space.setBounds(b)


def start_and_goal(ss, space, checker) -> None:
    start, goal = space.allocState(), space.allocState()
    start.setXY(*START[:2])
    start.setYaw(START[2])
    goal.setXY(*GOAL)
    goal.setYaw(0.0)
    checker.register(*START)  # the rover starts standing still
    ss.setStartAndGoalStates(start, goal, GOAL_TOLERANCE)


def solved(ss, status, checker, control: str, top_speed: Rover) -> dict:
    """The outcome of a control setup's solve and the independent re-check of its path.

    ``duration_over_bound`` compares the path's duration with the lower bound on any safe
    path's (:func:`ompl_slip.safety.lower_bound.lower_bound`) for a rover of ``top_speed``'s speed
    limits, which must include every speed the control space can command.
    """
    exact = status == ob.PlannerStatus.EXACT_SOLUTION and ss.getProblemDefinition().hasExactSolution()
    out = {"status": status.asString(), "exact": exact}
    if exact:
        path = ss.getSolutionPath()
        ver = verify_ompl_path(path, checker, control=control, goal=GOAL)
        duration = float(sum(path.getControlDurations()))
        bound = lower_bound(checker.terrain, START, GOAL, GOAL_TOLERANCE, rover=top_speed,
                            slip_model=checker.slip_model, risk=checker.risk_model)
        out.update(duration=duration, duration_over_bound=bound.ratio(duration), max_rho_s=ver.max_rho_s,
                   max_rho_beta=ver.max_rho_beta, passed=ver.passed)
    return out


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
    si.setPropagationStepSize(0.25)  # before the checker: it covers steps of this length
    si.setMinMaxControlDuration(4, 40)
    checker = SlipRiskValidityChecker(si, terrain, rover, SlipModel(), RiskModel(alpha=0.7))
    ss.setStateValidityChecker(checker)
    ss.setStatePropagator(checker.propagate)
    start_and_goal(ss, space, checker)
    ss.setPlanner(oc.EST(si))  # your planner, configured as you like
    return solved(ss, ss.solve(time_limit), checker, "wheels", rover)


def propagate(start, control, duration, state):
    """Your unicycle propagator: one explicit Euler step of (v, omega), the yaw kept in [-pi, pi)."""
    v, omega = control[0], control[1]
    yaw = start.getYaw()
    state.setX(start.getX() + v * duration * math.cos(yaw))
    state.setY(start.getY() + v * duration * math.sin(yaw))
    state.setYaw(math.remainder(yaw + omega * duration, 2.0 * math.pi))


def unicycle_setup(terrain: Terrain, planner: str = "RRT", time_limit: float = 20.0, *,
                   rover: Rover = UNICYCLE_ROVER, wrap: bool = True, seed: int | None = None,
                   unreachable: str = "drop", **checker_options) -> dict:
    """OMPL's RigidBodyPlanningWithControls structure on the terrain, with our checker.

    ``planner`` names an OMPL control planner class (``oc.RRT``, ``oc.KPIECE1``, ``oc.EST``) or
    ``"SST"`` (:class:`ompl_slip.ompl.planners.sst.SST`, seeded with ``seed``).
    ``wrap=False`` sets the bare propagator, as the issue that asked for ``wrap`` did: the
    checker then cannot see the controls and, in this control setup, refuses the first state
    it did not record (or checks it at ``nominal_speed`` with ``unrecorded="nominal"``).
    Returns the outcome and, for an exact solution, the re-check at the controls' real speeds
    and the path's arrays.
    """
    space = ob.SE2StateSpace()
    se2_bounds(space, terrain)
    space.setSubspaceWeight(1, 0.0)
    cspace = oc.RealVectorControlSpace(space, 2)
    cbounds = ob.RealVectorBounds(2)
    cbounds.setLow(0, V_RANGE[0])
    cbounds.setHigh(0, V_RANGE[1])
    cbounds.setLow(1, OMEGA_RANGE[0])
    cbounds.setHigh(1, OMEGA_RANGE[1])
    cspace.setBounds(cbounds)
    ss = oc.SimpleSetup(cspace)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(UNICYCLE_STEP)  # before the checker, which reads it
    si.setMinMaxControlDuration(*UNICYCLE_STEPS)
    checker = SlipRiskValidityChecker(si, terrain, rover, **checker_options)
    ss.setStateValidityChecker(checker)
    ss.setStatePropagator(checker.wrap(propagate, control="unicycle", unreachable=unreachable) if wrap else propagate)
    start_and_goal(ss, space, checker)
    if planner == "SST":
        from ompl_slip.ompl.planners.sst import SST

        ss.setPlanner(SST(si, seed=seed, selection_radius=0.2, pruning_radius=0.05, control_samples=10))
    else:
        ss.setPlanner(getattr(oc, planner)(si))
    # the bound's rover: forward only, up to the box's top speed V_RANGE[1] (0.3 m/s = the paper's)
    top_speed = Rover(mass=rover.mass, omega_min=0.0, omega_max=V_RANGE[1] / rover.wheel_radius)
    out = solved(ss, ss.solve(time_limit), checker, "unicycle", top_speed)
    stats = checker.wrap_stats
    out["dropped"] = f"{stats.dropped}/{stats.steps}"
    if out["exact"]:
        path = ss.getSolutionPath()
        out["states"] = [[s.getX(), s.getY(), s.getYaw()] for s in path.getStates()]
        out["controls"] = [[c[0], c[1]] for c in path.getControls()]
        out["durations"] = list(path.getControlDurations())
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
        ver = verify_ompl_path(path, checker, goal=GOAL)  # at the nominal speed, the only one it is safe at
        out.update(length=float(path.length()), speed=nominal_speed, max_rho_s=ver.max_rho_s,
                   max_rho_beta=ver.max_rho_beta, passed=ver.passed)
    return out


CASES = ("control", "unicycle", "geometric")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=("all",) + CASES, default="all", help="which setup to run (default all)")
    parser.add_argument("--planner", default="RRT", help="OMPL control planner of the unicycle case (default RRT)")
    parser.add_argument("--seed", type=int, default=None, help="seed OMPL's generator (once per process)")
    parser.add_argument("--time", type=float, default=20.0, help="time limit per solve, s (default 20)")
    args = parser.parse_args(argv)
    if args.planner not in UNICYCLE_PLANNERS:
        parser.error(f"--planner: one of {', '.join(UNICYCLE_PLANNERS)}, got {args.planner!r}")
    if args.seed is not None and not seeding.seed_ompl(args.seed):
        print(f"warning: OMPL's generator was used before in this process; seed {args.seed} has no effect")
    seeding.mark_used()
    ou.setLogLevel(ou.LOG_WARN)
    terrain = Terrain.load(TERRAIN)
    run = {
        "control (oc.EST)": lambda: control_setup(terrain, Rover(mass=MASS), args.time),
        f"unicycle ({args.planner}, wrapped)": lambda: unicycle_setup(terrain, args.planner, args.time, seed=args.seed),
        "geometric (Dubins, og.RRTConnect)": lambda: geometric_setup(terrain, args.time),
    }
    chosen = CASES if args.case == "all" else (args.case,)
    results = {name: fn() for (name, fn), case in zip(run.items(), CASES) if case in chosen}
    gc.collect()  # release OMPL objects before exit
    for name, out in results.items():
        shown = {k: v for k, v in out.items() if k not in ("states", "controls", "durations")}
        print(f"{name}: " + ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                                      for k, v in shown.items()))
    return 0 if all(out["exact"] and out["passed"] for out in results.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
