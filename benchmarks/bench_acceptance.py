"""Acceptance rate of random controls by the step check, on every shipped terrain (issue 9.1).

For each scenario: ``--samples`` random poses on the terrain (1 m from its edge), each
registered as standing still and kept only if safe so; from each, one 0.25 s step with uniform
random wheel speeds in the rover's range (50 kg, alpha 0.7, ideal propagation) is propagated
with the checker's own propagator and checked with ``isValid``. Printed per terrain:

- **accepted**: the fraction of steps the checker accepts;
- **safe**: the fraction that is really safe, the models (``SlipModel``/``RiskModel``)
  evaluated at 200 points along the step on the terrain's source (the mesh's faces: ``evaluate``
  reads :meth:`Terrain.source_slope`; a sound check cannot accept more than this);
- **tightness** = accepted / safe, and the number of accepted steps that are not safe (must
  be 0).

The checker is the one ``plan()`` builds (``build_setup``), and only its public API is used, so
the same script measures another checkout: run it with ``PYTHONPATH=/path/to/other/checkout``
(``--label`` names the run in the output).

Usage: ``python benchmarks/bench_acceptance.py [--scenarios slope15 ...] [--samples 3000]
[--seed 1] [--label after] [--json [PATH]]``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from _common import loadavg, machine, print_machine, table, write_json

from ompl_slip import RiskModel, Rover, SlipModel
from ompl_slip.ompl.planning.solve import build_setup
from ompl_slip.planning.problem import PlanningOptions, Problem
from ompl_slip.motion.trajectory import evaluate, simulate

try:
    from ompl_slip.terrain.scenarios import load_scenario, scenario_names
except ImportError:  # an older checkout
    from ompl_slip.terrain.scenarios import load_scenario, scenario_names

STEP = 0.25


def measure(name: str, samples: int, seed: int) -> dict:
    sc = load_scenario(name)
    terrain = sc.terrain()
    rover, model, risk = Rover(mass=50.0), SlipModel(), RiskModel(alpha=0.7)
    setup = build_setup(Problem(terrain, (sc.start[0], sc.start[1], math.radians(sc.start[2])), sc.goal,
                                sc.goal_tolerance, rover=rover, slip_model=model, risk=risk, propagator="ideal",
                                options=PlanningOptions(step_size=STEP)))
    space, si, chk = setup.ss.getStateSpace(), setup.si, setup.checker
    rng = np.random.default_rng(seed)
    a, b = space.allocState(), space.allocState()
    u = si.allocControl()
    x0, y0, x1, y1 = terrain.bounds
    n = accepted = safe = unsound = 0
    while n < samples:
        x, y, th = rng.uniform(x0 + 1, x1 - 1), rng.uniform(y0 + 1, y1 - 1), rng.uniform(-math.pi, math.pi)
        wl, wr = rng.uniform(rover.omega_min, rover.omega_max, 2)
        a.setXY(x, y)
        a.setYaw(th)
        chk.register(x, y, th)
        if not chk.isValid(a):
            continue
        u[0], u[1] = wl, wr
        chk.propagate(a, u, STEP, b)
        ok = chk.isValid(b)
        pts, _ = simulate((x, y, th), [(wl, wr)], [STEP], rover, dt=STEP / 200)
        tr = evaluate(terrain, rover, model, risk, pts, [(wl, wr)])
        really = bool(np.all(tr.rho_s < 1.0) and np.all(tr.rho_beta < 1.0))
        n += 1
        accepted += ok
        safe += really
        unsound += ok and not really
    return {"scenario": name, "samples": n, "accepted": accepted / n, "safe": safe / n,
            "tightness": accepted / safe if safe else math.nan, "accepted_unsafe": unsound}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=None, help="default: every scenario")
    parser.add_argument("--samples", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--label", default="this checkout")
    parser.add_argument("--json", nargs="?", const="", default=None, metavar="PATH")
    args = parser.parse_args(argv)
    info = machine()
    print_machine(info)
    rows = [measure(name, args.samples, args.seed) for name in (args.scenarios or list(scenario_names()))]
    print(f"\n{args.label}: one 0.25 s step of uniform random wheel speeds from a safe standing pose")
    print(table(("terrain", "steps", "accepted", "really safe", "accepted / safe", "accepted but unsafe"),
                [(r["scenario"], r["samples"], f"{r['accepted']:.3f}", f"{r['safe']:.3f}",
                  f"{r['tightness']:.3f}", r["accepted_unsafe"]) for r in rows]))
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in loadavg())}")
    if args.json is not None:
        print(f"wrote {write_json('bench_acceptance', args.json, {'machine': info, 'label': args.label, 'rows': rows})}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
