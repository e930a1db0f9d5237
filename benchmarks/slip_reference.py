"""An independent slip-aware reference for slope15 (issue 29): how fast can a rover that KNOWS the
soil really drive from the start to the goal disc, against the true-soil lower bound?

No planner of the package is used. A path is a sequence of legs, each a turn in place to a yaw
(both wheels at the top speed, opposite: no forward speed, so the slip model's omega is 0 and
the slip the standstill one), then straight steps of at most 0.25 s driven through a
:class:`~ompl_slip.adaptation.truth_world.TruthWorld` without noise (its true model, the slip of each
step's start held over the step: the drive's own motion). Each straight step runs at the largest
wheel speed whose true risks are below 1 at the step's start and at five points along it
(bisection over the speed: the safe speeds at one ground and heading are an interval from 0),
and the last step of a leg is shortened to end on the leg's line (a straight step's
displacement is linear in its duration). The family, after the analysis in benchmarks/RESULTS.md
(the best climb on the 15 deg ramp is about 27 deg off the fall line, where the slip ratio and the
slip angle reach their limits together):

- a leg on the lower flat ground at yaw ``theta0`` (deg off the +y axis) up to y = ``y1``;
- ``legs`` legs on the ramp at +-``psi`` deg off the fall line (alternating, the first to the
  side ``sign``), each climbing an equal share of [y1, 14 m + ``over``];
- a last leg aimed at the goal's centre until the rover is in the goal disc.

A coarse grid, then a coordinate search round the best, minimises the arrival time. The best path
is then checked again, two ways: re-driven through a fresh truth world (every step's true risk
< 1), and verified by the package's :meth:`Problem.verify` with the true model and the slip-aware
motion (every 0.05 s sample on the source surface, risks < 1).

Run: ``python benchmarks/slip_reference.py [--soil 1.0]``; prints JSON lines (each candidate
family's best, the overall best, the bounds beside it).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time

import numpy as np

from ompl_slip import Problem, Rover, RiskModel, SlipModel
from ompl_slip.adaptation.drive import true_bound
from ompl_slip.adaptation.truth_world import TruthWorld, looser
from ompl_slip.safety.lower_bound import lower_bound
from ompl_slip.terrain import raster
from ompl_slip.terrain.scenarios import load_scenario

STEP = 0.25
START = (10.0, 3.0, math.pi / 2)
GOAL = (10.0, 17.0)
TOL = 0.5
RAMP_TOP = 14.0
LIMIT = 1.0 - 1e-9


class Driver:
    """Drives legs through a noise-free truth world and records the steps."""

    def __init__(self, terrain, model, rover, risk):
        self.terrain, self.model, self.rover, self.risk = terrain, model, rover, risk
        self.world = TruthWorld(terrain, model, rover=rover, risk=risk, model_error=(0.0, 0.0),
                                measurement_noise=(0.0, 0.0))
        self.w_max = rover.max_speed / rover.wheel_radius

    def risk_at(self, x, y, yaw, omega):
        gm, az = self.terrain.source_slope(np.atleast_1d(x), np.atleast_1d(y))
        g, psi = raster.slope_and_heading(gm, az, np.full(np.size(x), yaw))
        if not np.all(np.isfinite(g)) or not np.all(self.model.in_domain(g)):
            return math.inf
        s, b = self.model.slip(g, psi, np.full(np.size(x), omega), self.rover.mass)
        rs, rb = self.risk.risks(s, b)
        return float(max(np.max(rs), np.max(rb)))

    def safe_step(self, pose, omega):
        """True risks < 1 at the step's start and at five points of the straight step."""
        if self.risk_at(pose[0], pose[1], pose[2], omega) >= LIMIT:
            return False
        new, _ = self.world.step(pose, (omega, omega), STEP, 0.0)
        f = np.linspace(0.2, 1.0, 5)
        return self.risk_at(pose[0] + f * (new[0] - pose[0]), pose[1] + f * (new[1] - pose[1]), pose[2], omega) < LIMIT

    def top_omega(self, pose):
        if self.safe_step(pose, self.w_max):
            return self.w_max
        # the start's ground first (one slope lookup, the model's scalar path), then the whole step
        gm, az = self.terrain.source_slope(np.array([pose[0]]), np.array([pose[1]]))
        g, psi = raster.slope_and_heading(gm, az, np.array([pose[2]]))
        g, psi = float(g[0]), float(psi[0])

        def start_safe(w):
            return max(self.risk.risks(*self.model.slip(g, psi, w, self.rover.mass))) < LIMIT

        for test in (start_safe, lambda w: self.safe_step(pose, w)):
            lo, hi = 0.0, self.w_max
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if test(mid) else (lo, mid)
            if self.safe_step(pose, lo):
                return lo
        return lo if self.safe_step(pose, lo) else 0.0

    def turn(self, pose, yaw, steps):
        delta = (yaw - pose[2] + math.pi) % (2 * math.pi) - math.pi
        rate = 2.0 * self.rover.wheel_radius * self.w_max / self.rover.track
        left = abs(delta) / rate
        c = (-self.w_max, self.w_max) if delta > 0 else (self.w_max, -self.w_max)
        while left > 1e-12:
            d = min(STEP, left)
            pose, _ = self.world.step(pose, c, d, 0.0)
            steps.append((c, d))
            left -= d
        return pose

    def straight(self, pose, stop, steps, max_steps=2000):
        """Straight steps at the top safe speed until ``stop(p0, p1)`` gives the fraction of the
        step at which to end (None: go on)."""
        for _ in range(max_steps):
            w = self.top_omega(pose)
            if w <= 1e-6:
                return None
            new, _ = self.world.step(pose, (w, w), STEP, 0.0)
            f = stop(pose, new)
            if f is not None:
                d = max(1e-6, f * STEP)
                new, _ = self.world.step(pose, (w, w), d, 0.0)
                steps.append(((w, w), d))
                return new
            steps.append(((w, w), STEP))
            pose = new
        return None


def drive_family(driver, theta0, y1, psi, legs, sign, over):
    """The arrival time of one path of the family and its steps (inf if it fails)."""
    steps = []
    pose = tuple(START)

    def at_y(level):
        def stop(p0, p1):
            if p1[1] >= level:
                return (level - p0[1]) / (p1[1] - p0[1]) if p1[1] > p0[1] else 1.0
            return None
        return stop

    pose = driver.turn(pose, math.pi / 2 - math.radians(theta0), steps)
    pose = driver.straight(pose, at_y(y1), steps)
    if pose is None:
        return math.inf, steps
    top = RAMP_TOP + over
    for k in range(legs):
        side = sign * (1 if k % 2 == 0 else -1)
        pose = driver.turn(pose, math.pi / 2 - side * math.radians(psi), steps)
        pose = driver.straight(pose, at_y(y1 + (top - y1) * (k + 1) / legs), steps)
        if pose is None:
            return math.inf, steps
    pose = driver.turn(pose, math.atan2(GOAL[1] - pose[1], GOAL[0] - pose[0]), steps)

    def in_goal(p0, p1):
        d0, d1 = np.subtract(p0[:2], GOAL), np.subtract(p1[:2], GOAL)
        if np.hypot(*d1) > TOL:
            return None
        # the straight step is linear in its duration: the first fraction inside the disc
        a, b, c = np.dot(d1 - d0, d1 - d0), 2 * np.dot(d0, d1 - d0), np.dot(d0, d0) - (TOL - 1e-6) ** 2
        return float(min(1.0, max(0.0, (-b - math.sqrt(max(b * b - 4 * a * c, 0.0))) / (2 * a))))

    pose = driver.straight(pose, in_goal, steps)
    if pose is None:
        return math.inf, steps
    return float(sum(d for _, d in steps)), steps


def check(terrain, model, rover, risk, steps):
    """Re-drive the steps through a fresh noise-free truth world (the largest true risk at a step's
    start, the end's distance to the goal) and verify them with the package's slip-aware check."""
    world = TruthWorld(terrain, model, rover=rover, risk=risk, model_error=(0.0, 0.0), measurement_noise=(0.0, 0.0))
    pose, worst, states, t = tuple(START), 0.0, [tuple(START)], 0.0
    for c, d in steps:
        pose, tel = world.step(pose, c, d, t)
        t += d
        worst = max(worst, tel.true_rho_s, tel.true_rho_beta)
        states.append(pose)
    problem = Problem(terrain, START, GOAL, TOL, rover=rover, slip_model=model, risk=risk, propagator="slip")
    v = problem.verify(np.array(states), np.array([c for c, _ in steps], dtype=float),
                       np.array([d for _, d in steps], dtype=float))
    return {"max_true_rho_step_starts": worst, "goal_distance": float(math.hypot(pose[0] - GOAL[0], pose[1] - GOAL[1])),
            "verify_passed": bool(v.passed), "verify_max_rho": max(v.max_rho_s, v.max_rho_beta),
            "verify_goal_distance": v.goal_distance, "verify_state_error": v.max_state_error}


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    ap.add_argument("--soil", type=float, default=1.0, help="true amplitude factor (a1, b1 x)")
    ap.add_argument("--psi", default="25,27,29", help="the coarse grid's ramp headings, deg off the fall line "
                                                     "(1.45 soil: 0,3,6,10: its best climb is near the fall line)")
    args = ap.parse_args()
    terrain = load_scenario("slope15").terrain()
    model, rover, risk = looser(SlipModel(), args.soil), Rover(), RiskModel()
    driver = Driver(terrain, model, rover, risk)
    w0 = time.perf_counter()
    best = (math.inf, None, None)
    coarse = itertools.product((0.0, -15.0, 15.0, -30.0, 30.0), (5.9,), [float(v) for v in args.psi.split(",")], (1, 2, 3),
                               (1, -1), (0.0,))
    for params in coarse:
        t, steps = drive_family(driver, *params)
        if t < best[0]:
            best = (t, params, steps)
    print(json.dumps({"stage": "coarse", "arrival_s": best[0], "params": best[1],
                      "wall_s": time.perf_counter() - w0}), flush=True)
    # coordinate search round the best (steps halved when nothing improves)
    deltas = [4.0, 0.3, 1.0, 0, 0, 0.3]
    params = list(best[1])
    for _ in range(6):
        improved = False
        for i, d in enumerate(deltas):
            if d == 0:
                continue
            for sgn in (1, -1):
                trial = list(params)
                trial[i] += sgn * d
                t, steps = drive_family(driver, *trial)
                if t < best[0] - 1e-9:
                    best, params, improved = (t, tuple(trial), steps), trial, True
        if not improved:
            deltas = [d / 2 for d in deltas]
    t, params, steps = best
    bounds = {"true_bound_s": true_bound(terrain, START, GOAL, TOL, TruthWorld(terrain, model, rover=rover, risk=risk)),
              "noise_free_s": lower_bound(terrain, START, GOAL, TOL, rover=rover, slip_model=model, risk=risk,
                                          motion="slip", slip_margin=(0.0, 0.0), sectors_per_quarter=384).seconds}
    out = {"stage": "best", "soil": args.soil, "arrival_s": t,
           "params": dict(zip(("theta0_deg", "y1_m", "psi_deg", "legs", "sign", "over_m"), params)),
           "steps": len(steps), **check(terrain, model, rover, risk, steps), "bounds": bounds,
           "over_noise_free_bound": t / bounds["noise_free_s"], "over_true_bound": t / bounds["true_bound_s"],
           "wall_s": time.perf_counter() - w0}
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
