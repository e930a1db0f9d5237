"""``ompl-slip robustness``: drive a plan in Monte-Carlo worlds drawn from declared input errors.

Re-simulate a plan file's path and evaluate its realised risk factors over runs whose slope (a
correlated error field), mass, heading and wheel speed are drawn from the declared errors, plus the
model error of Eq. 13: the CVaR at level alpha per sample and the share of samples and runs
exceeding 1 (docs/uncertainty.md). The terrain, pose, models and declared errors default to what
the plan file records; a terrain whose content differs from the plan's is refused unless
--other-terrain is given.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

from ompl_slip.cli.common import (Command, add_model_args, add_output_args, add_terrain_args, add_uncertainty_args,
                                  check_outputs, load_problem, load_uncertainty, print_json, print_written)

#: Largest plan file read (bytes).
MAX_PLAN_BYTES = 256 << 20


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("plan", type=Path, metavar="PLAN.json", help="a plan file of `ompl-slip plan --output`")
    add_terrain_args(p, scenario=True, required=False)
    p.add_argument("--other-terrain", action="store_true",
                   help="drive the path on --terrain/--scenario although its content differs from the plan's "
                        "terrain (the plan file's terrain.sha256); without it such a terrain is refused")
    add_model_args(p, propagator=True)
    add_uncertainty_args(p)
    p.add_argument("--runs", type=int, default=None, metavar="N", help="Monte-Carlo runs (default 2000)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the draws (default 0)")
    p.add_argument("--correlation-length", type=float, default=None, metavar="M",
                   help="correlation length of the slope error field [m] (default 1)")
    add_output_args(p, output=("R.json", "write the result with the per-sample CVaR along the path"))


def _read_plan(path: Path) -> dict:
    """The plan file's content, its keys checked for type (one line naming the file and the key)."""
    from ompl_slip.errors import ParameterError
    from ompl_slip.inputs import check_input_file
    from ompl_slip.safety.robustness import DEFAULT_CAPS, check_path

    check_input_file(path, "plan file")
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_PLAN_BYTES + 1)
        if len(data) > MAX_PLAN_BYTES:
            raise ParameterError(f"{path}: larger than {MAX_PLAN_BYTES >> 20} MiB: not a plan file")
        doc = json.loads(data.decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        if isinstance(exc, ParameterError):
            raise
        text = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        raise ParameterError(f"{path}: not a readable plan file ({type(exc).__name__}: {text})".splitlines()[0]) from None
    if not isinstance(doc, dict) or doc.get("format") != "ompl-slip-plan":
        raise ParameterError(f"{path}: not a plan file of `ompl-slip plan --output` (format ompl-slip-plan)")
    for key in ("states", "controls", "durations", "start", "goal"):
        if not isinstance(doc.get(key), list):
            raise ParameterError(f"{path}: the plan has no {key!r} list")
    if len(doc["states"]) < 2 or not doc["controls"]:
        raise ParameterError(f"{path}: the plan holds no path (status: {doc.get('status')!r})")
    if len(doc["controls"]) > DEFAULT_CAPS.max_controls:       # before the lists become arrays
        raise ParameterError(f"{path}: the path's controls {len(doc['controls']):.4g} exceed the limit "
                             f"{DEFAULT_CAPS.max_controls:.4g} (ompl_slip.safety.robustness.RobustnessCaps)")
    try:
        check_path(doc["states"], doc["controls"], doc["durations"])
    except ParameterError as exc:
        raise ParameterError(f"{path}: the path: {exc}") from None
    for key, n in (("start", 3), ("goal", 2)):
        value = doc[key]
        if len(value) != n or not all(_is_number(v) for v in value):
            raise ParameterError(f"{path}: key {key!r} must be {n} finite numbers, got {_short(value)}")
    for key in ("rover", "risk", "terrain", "uncertainty", "slip_model"):
        if key in doc and not isinstance(doc[key], dict):
            raise ParameterError(f"{path}: key {key!r} must be a JSON object, got {_short(doc[key])}")
    for key, lo in (("goal_tolerance_m", 0.0), ("rover.mass", 0.0), ("risk.alpha", 0.0)):
        value = _get(doc, key)
        if value is not None and not (_is_number(value) and value > lo):
            raise ParameterError(f"{path}: key {key!r} must be a finite number > {lo:g}, got {_short(value)}")
    alpha = _get(doc, "risk.alpha")
    if alpha is not None and not alpha < 1.0:
        raise ParameterError(f"{path}: key 'risk.alpha' must lie in (0, 1), got {alpha!r}")
    if "propagator" in doc and not isinstance(doc["propagator"], str):
        raise ParameterError(f"{path}: key 'propagator' must be a string, got {_short(doc['propagator'])}")
    terrain = doc.get("terrain", {})
    for key, test in (("source", lambda v: isinstance(v, str) and v), ("sha256", lambda v: isinstance(v, str)),
                      ("cell_size_m", lambda v: _is_number(v) and v > 0)):
        if key in terrain and not test(terrain[key]):
            raise ParameterError(f"{path}: key 'terrain.{key}' is malformed, got {_short(terrain[key])}")
    return doc


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _short(v) -> str:
    text = json.dumps(v) if not isinstance(v, float) else repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _get(doc: dict, dotted: str):
    head, _, tail = dotted.partition(".")
    value = doc.get(head)
    return value if not tail else (value.get(tail) if isinstance(value, dict) else None)


def _plan_terrain(args: argparse.Namespace, doc: dict) -> None:
    """Without --terrain/--scenario: the plan's terrain file (as recorded, or beside the plan file)
    at the plan's cell size."""
    from ompl_slip.errors import ParameterError

    source = (doc.get("terrain") or {}).get("source")
    if not source:
        raise ParameterError(f"{args.plan}: the plan records no terrain file; give --terrain or --scenario")
    candidates = [Path(source)] + ([] if os.path.isabs(source) else [args.plan.parent / source])
    found = next((c for c in candidates if c.is_file()), None)
    if found is None:
        raise ParameterError(f"{args.plan}: the plan's terrain {source} is not found; give --terrain or --scenario")
    args.terrain = found
    if args.resolution is None and args.cell_size is None:
        cell = doc["terrain"].get("cell_size_m")
        if found.suffix.lower() == ".npy":
            args.cell_size = cell
        else:
            args.resolution = cell


def _check_terrain(args: argparse.Namespace, doc: dict, terrain) -> None:
    """Refuse a terrain whose content differs from the plan's, unless --other-terrain."""
    from ompl_slip.errors import ParameterError

    recorded = doc.get("terrain") or {}
    if args.other_terrain:
        return
    if "sha256" in recorded:
        same, mine, theirs = (terrain.content_hash == recorded["sha256"], terrain.content_hash[:12],
                              recorded["sha256"][:12])
    else:                               # a plan file of before the hash: the raster's geometry
        cell, bounds = recorded.get("cell_size_m"), recorded.get("bounds_m")
        same = ((cell is None or math.isclose(cell, terrain.cell_size)) and
                (bounds is None or list(bounds) == list(terrain.bounds)))
        mine, theirs = f"{terrain.cell_size:g} m cells", f"{cell} m cells"
    if not same:
        # a DEM's raster changed on 2026-12-22 (cells on the patches, not centred on posts): a plan
        # file of before then has another hash for the same file and cell size
        dated = ("; a plan made on a DEM before 2026-12-22 hashed the older raster of the same file: re-plan it"
                 if terrain.surface is not None and "sha256" in recorded else "")
        raise ParameterError(f"{terrain.source} is not the terrain {args.plan} was planned on (content {mine} vs the "
                             f"plan's {theirs}: another ground, resolution or window{dated}); pass --other-terrain to "
                             "drive the path on it anyway")


def _plan_uncertainty(args: argparse.Namespace, doc: dict) -> dict:
    """Each sigma option not given takes the plan's declared error (validated, naming the key);
    returns the plan's amplitude scales (slip_scale, angle_scale), which have no option."""
    from ompl_slip.errors import ParameterError
    from ompl_slip.safety.uncertainty import MAX_SIGMA

    unc = doc.get("uncertainty")
    if not unc:
        return {}
    keys = {"slope": "slope_deg", "heading": "heading_deg", "mass": "mass_kg", "speed": "speed_relative",
            "slip_scale": "slip_scale", "angle_scale": "angle_scale"}
    values = {}
    for name, key in keys.items():
        v = unc.get(key)
        if v is None:
            continue
        if name == "slope" and isinstance(v, dict):
            if args.slope_sigma is None and args.dem_error is None and args.slope_sigma_raster is None:
                raise ParameterError(f"{args.plan}: the plan's slope error is a raster (shape "
                                     f"{v.get('raster_shape')}), which a plan file does not hold: give "
                                     "--slope-sigma-raster (or --slope-sigma)")
            continue
        if not (_is_number(v) and 0.0 <= v <= MAX_SIGMA[name]):
            raise ParameterError(f"{args.plan}: key 'uncertainty.{key}' must be a number in [0, {MAX_SIGMA[name]:g}], "
                                 f"got {_short(v)}")
        values[name] = float(v)
    if (args.slope_sigma is None and args.dem_error is None and args.slope_sigma_raster is None
            and values.get("slope")):
        args.slope_sigma = values["slope"]
    for name in ("heading", "mass", "speed"):
        if getattr(args, f"{name}_sigma") is None and values.get(name):
            setattr(args, f"{name}_sigma", values[name])
    return {k: values[k] for k in ("slip_scale", "angle_scale") if values.get(k)}


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ompl_slip.errors import ParameterError
    from ompl_slip.safety.robustness import DEFAULT_CORRELATION_LENGTH, DEFAULT_RUNS, robustness
    from ompl_slip.models.slip_model import model_from_dict
    from ompl_slip.validation import check_int_at_least, check_positive, check_seed

    # the options first, each blamed on its flag
    runs = DEFAULT_RUNS if args.runs is None else check_int_at_least("--runs", args.runs, 10)
    seed = check_seed("--seed", args.seed)
    length = (DEFAULT_CORRELATION_LENGTH if args.correlation_length is None
              else check_positive("--correlation-length", args.correlation_length, "m"))
    check_outputs(args, {"--output": (args.output, (".json",))}, inputs={"PLAN.json": args.plan})
    doc = _read_plan(args.plan)
    if args.terrain is None and args.scenario is None:
        _plan_terrain(args, doc)
    if args.start is None:      # the plan's own problem unless the options say otherwise
        x, y, yaw = doc["start"]
        args.start = [x, y, math.degrees(yaw)]
    if args.goal is None:
        args.goal = doc["goal"][:2]
    if args.goal_tolerance is None:
        args.goal_tolerance = doc.get("goal_tolerance_m")
    # the file's rover and risk, checked above as the file's keys (a bad mass is the file's, not --mass)
    if args.alpha is None:
        args.alpha = _get(doc, "risk.alpha")
    if args.mass is None:
        args.mass = _get(doc, "rover.mass")
    declared = (doc.get("terrain") or {}).get("surface")   # the plan's DEM surface (null: a mesh)
    if getattr(args, "surface", None) is None and declared not in (None, "any"):
        args.surface = declared
    if args.propagator == "ideal" and doc.get("propagator") == "slip":
        args.propagator = "slip"
    slip_model = None
    if args.slip_model is None and doc.get("slip_model") is not None:
        slip_model = model_from_dict(doc["slip_model"], f"{args.plan}: key 'slip_model'")[0]
    scales = _plan_uncertainty(args, doc)
    problem = load_problem(args, slip_model)
    _check_terrain(args, doc, problem.terrain)
    unc = load_uncertainty(args, problem.terrain)
    if scales:
        unc = replace(unc, **scales) if unc is not None else None
    if unc is None and scales:
        from ompl_slip.safety.uncertainty import InputUncertainty

        unc = InputUncertainty(**scales)
    if unc is None:
        raise ParameterError("declare the world's input errors: --slope-sigma/--dem-error/--slope-sigma-raster, "
                             "--heading-sigma, --mass-sigma or --speed-sigma (the plan file declares none)")
    result = robustness(problem, doc["states"], doc["controls"], doc["durations"], unc, runs=runs, seed=seed,
                        correlation_length=length)
    summary = {"plan": str(args.plan), "duration_s": float(sum(doc["durations"])),
               "planned_uncertainty": doc.get("uncertainty"), **result.as_dict()}
    if args.output is not None:
        from ompl_slip.outputs import atomic_write
        from ompl_slip.planning.plan_result import json_text

        with atomic_write(args.output, what="the robustness result") as fh:
            fh.write(json_text({**summary, **result.as_dict(samples=True)}, indent=1) + "\n")
    if args.json:
        print_json(summary)
    else:
        print(f"{args.plan}: {result.runs} runs, alpha {result.alpha:g}: largest CVaR of a realised risk factor "
              f"{result.max_cvar:.3f} ({'below 1' if result.cvar_below_one else 'ABOVE 1'} within Monte-Carlo "
              f"error, z = {result.worst_z:.1f}; unused margin 1 - {result.max_cvar:.3f} = {result.unused_margin:.3f}"
              f"); exceeds 1 in {100 * result.exceed_samples:.2f} % of samples and "
              f"{100 * result.exceed_runs:.1f} % of runs")
        print_written(("the result", args.output))
    return 0


COMMAND = Command.of(__doc__, configure, run)
