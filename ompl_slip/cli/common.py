"""What several ``ompl-slip`` commands share: the :class:`Command` record, the terrain/pose and
model options, the loaders of rover/slip/risk models and of the planning problem, and the
checks and writers of output files.

Each loader imports the library lazily, so ``ompl-slip model`` never imports OMPL.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from ompl_slip.errors import OmplSlipError

__all__ = ["PROG", "Command", "add_model_args", "add_output_args", "add_planner_arg", "add_terrain_args",
           "check_outputs", "figure_extensions", "figure_output", "load_models", "load_problem", "load_terrain",
           "print_json", "print_written", "save_figure"]

PROG = "ompl-slip"


@dataclass(frozen=True)
class Command:
    """One subcommand.

    Attributes
    ----------
    help : str
        One-line summary (shown by ``ompl-slip --help``).
    configure : callable
        Adds the subcommand's arguments to its parser.
    run : callable
        Takes the parsed namespace, prints results to stdout, returns the exit code.
        Raises OmplSlipError on bad input (main turns it into exit code 2).
    description : str
        Longer text for ``ompl-slip NAME --help``.
    """

    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    description: str = ""

    @classmethod
    def of(cls, doc: str, configure: Callable[[argparse.ArgumentParser], None],
           run: Callable[[argparse.Namespace], int]) -> "Command":
        """The command a module's docstring describes: its first line ````ompl-slip NAME``: HELP.``
        gives the help, the paragraphs after it the description (the module's docs are its
        ``--help``)."""
        first, _, rest = doc.strip().partition("\n\n")
        help = " ".join(first.split()).split(": ", 1)[-1].rstrip(".")
        return cls(help=help, configure=configure, run=run, description=" ".join(rest.split()))


def add_planner_arg(p: argparse.ArgumentParser) -> None:
    """--planner: one name of the registry."""
    p.add_argument("--planner", default="RRT", metavar="NAME",
                   help="planner name of the registry (default RRT, the paper's Algorithm 1; an unknown "
                        "name lists the valid ones)")


def add_output_args(p: argparse.ArgumentParser, *, output: "tuple[str, str] | None" = None,
                    plot: "tuple[str, str] | None" = None, json: "str | None" = "print one JSON object",
                    progress: bool = False) -> None:
    """The output options a command has: --output/-o and --plot as (METAVAR, help), --json with
    its help, --no-progress."""
    if output is not None:
        p.add_argument("--output", "-o", type=Path, default=None, metavar=output[0], help=output[1])
    if plot is not None:
        p.add_argument("--plot", type=Path, default=None, metavar=plot[0], help=plot[1])
    if progress:
        p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    if json is not None:
        p.add_argument("--json", action="store_true", help=json)


def figure_output(path: "Path | None") -> "tuple[Path | None, Sequence[str] | None]":
    """``(path, the image extensions)`` of a --plot option for :func:`check_outputs`."""
    return path, figure_extensions() if path is not None else None


def print_written(*files: "tuple[str, Path | None]") -> None:
    """``wrote WHAT to PATH`` for each (what, path) given a path."""
    for what, path in files:
        if path is not None:
            print(f"wrote {what} to {path}")


def add_terrain_args(p: argparse.ArgumentParser, *, scenario: bool, required: bool = True) -> None:
    """--terrain (or --scenario), --resolution, --cell-size, --bounds, --reproject; with ``scenario`` the
    pose options and --map-coordinates too (``required``: one of --terrain/--scenario must be given)."""
    terrain_help = "terrain mesh (PLY, STL, OBJ, GLB...) or DEM (.npy, .tif, PDS3 .img, ISIS3 .cub, .vrt...)"
    if scenario:
        where = p.add_mutually_exclusive_group(required=required)
        where.add_argument("--terrain", type=Path, metavar="FILE", help=terrain_help + "; needs --start and --goal")
        where.add_argument("--scenario", metavar="NAME",
                           help="a shipped scenario of terrains/scenarios.json (slope15, cross_slope, crater, "
                                "rough): terrain, start, goal and goal tolerance")
        p.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "YAW_DEG"), default=None,
                       help="start pose [m m deg] (yaw counter-clockwise from +x; the rover starts standing "
                            "still); overrides the scenario's")
        p.add_argument("--goal", type=float, nargs=2, metavar=("X", "Y"), default=None,
                       help="goal position [m m] (any heading); overrides the scenario's")
        p.add_argument("--goal-tolerance", type=float, default=None, metavar="M",
                       help="goal radius [m] (default: the scenario's, else 0.5)")
    else:
        p.add_argument("--terrain", type=Path, required=True, metavar="FILE", help=terrain_help)
    p.add_argument("--resolution", type=float, default=None, metavar="M",
                   help="raster cell size [m] (default: the scenario's, 0.1 for a mesh, the DEM's own)")
    p.add_argument("--cell-size", type=float, default=None, metavar="M",
                   help="cell size [m] of a .npy DEM, which does not carry one")
    p.add_argument("--bounds", type=float, nargs=4, default=None, metavar=("XMIN", "YMIN", "XMAX", "YMAX"),
                   help="plan in this window only, in the terrain file's coordinates (a DEM's CRS, degrees "
                        "for a geographic DEM); only that part of a DEM is read")
    p.add_argument("--surface", default=None, metavar="any|bilinear|sw-ne|nw-se",
                   help="what a DEM's posts stand for between them (docs/ground.md): any surface linear "
                        "along the cell edges (default), the bilinear patch, or the triangulation along the "
                        "sw-ne or nw-se diagonals; the checker, risk map, lower bound and verification use it")
    p.add_argument("--reproject", action="store_true",
                   help="warp a geographic DEM (degrees) onto a local transverse Mercator (metres) on its "
                        "own body; without it such a DEM is refused")
    if scenario:
        p.add_argument("--map-coordinates", action="store_true",
                       help="--start and --goal are in the DEM file's CRS (longitude/latitude of a reprojected "
                            "geographic DEM; a projected DEM's x, y are its map coordinates already)")


def add_model_args(p: argparse.ArgumentParser, *, propagator: bool, mass_required: bool = False) -> None:
    """--alpha, --mass (``mass_required``: no default), --slip-model (and --propagator)."""
    p.add_argument("--alpha", type=float, default=None, metavar="A",
                   help="CVaR risk level in (0, 1) for both risks (default 0.7, Table 3 / Fig. 12)")
    p.add_argument("--mass", type=float, default=None, metavar="KG", required=mass_required,
                   help="total mass [kg]" + ("" if mass_required else " (default 50, the paper's Section 4.3)"))
    p.add_argument("--slip-model", type=Path, default=None, metavar="FILE",
                   help="model file from `ompl-slip fit` (default: Table 2, m0 = 60 kg)")
    if propagator:
        p.add_argument("--propagator", default="ideal", metavar="ideal|slip",
                       help="motion model: ideal (Eq. 14, the paper's; default) or slip (slip-aware)")


def add_uncertainty_args(p: argparse.ArgumentParser, *, per_terrain: bool = True) -> None:
    """The declared input errors (:mod:`ompl_slip.safety.uncertainty`); none given: exact inputs.
    ``per_terrain``: also --dem-error and --slope-sigma-raster, which need the terrain."""
    g = p.add_argument_group("input errors", "standard deviations of the slip model's inputs "
                             "(the risk's CVaR is taken over them; docs/uncertainty.md)")
    g.add_argument("--slope-sigma", type=float, default=None, metavar="DEG", help="slope error [deg]")
    if per_terrain:
        g.add_argument("--dem-error", type=float, default=None, metavar="M",
                       help="vertical error of the terrain's heights [m]: a slope error of atan(err / (sqrt(2) "
                            "cell size)) (instead of --slope-sigma)")
        g.add_argument("--slope-sigma-raster", type=Path, default=None, metavar="FILE.npy",
                       help="slope error per raster cell [deg] (.npy of the terrain's raster shape; instead of "
                            "--slope-sigma)")
    g.add_argument("--heading-sigma", type=float, default=None, metavar="DEG",
                   help="error of the heading relative to the slope [deg]")
    g.add_argument("--mass-sigma", type=float, default=None, metavar="KG", help="mass error [kg]")
    g.add_argument("--speed-sigma", type=float, default=None, metavar="FRACTION",
                   help="wheel-speed tracking error relative to the command (0.05 = 5 %%)")


def load_uncertainty(args: argparse.Namespace, terrain):
    """The :class:`~ompl_slip.safety.uncertainty.InputUncertainty` of the input-error options, or None."""
    import numpy as np

    from ompl_slip.errors import ParameterError
    from ompl_slip.inputs import check_input_file
    from ompl_slip.terrain.loading import one_line
    from ompl_slip.safety.uncertainty import InputUncertainty, as_uncertainty

    slopes = [f for f, v in (("--slope-sigma", args.slope_sigma), ("--dem-error", args.dem_error),
                              ("--slope-sigma-raster", args.slope_sigma_raster)) if v is not None]
    if len(slopes) > 1:
        raise ParameterError(f"give one of {', '.join(slopes)} (each sets the slope error)")
    others = scalar_sigmas(args, ("heading", "mass", "speed"))
    if args.dem_error is not None:
        unc = InputUncertainty.from_dem_error(_flag_sigma("--dem-error", args.dem_error), terrain.cell_size, **others)
    elif args.slope_sigma_raster is not None:
        path = args.slope_sigma_raster
        check_input_file(path, ".npy array", lambda m: ParameterError(f"--slope-sigma-raster {m}"))
        try:
            raster = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise ParameterError(f"--slope-sigma-raster {path}: not a readable .npy array ({one_line(exc)})") from None
        try:
            unc = InputUncertainty(slope=raster, **others)
            unc.check_raster(terrain.shape, terrain.mask)
        except ParameterError as exc:
            raise ParameterError(f"--slope-sigma-raster {path}: {exc}") from None
    else:
        slope = 0.0 if args.slope_sigma is None else _flag_sigma("--slope-sigma", args.slope_sigma)
        unc = InputUncertainty(slope=slope, **others)
    return as_uncertainty(unc)


def scalar_sigmas(args: argparse.Namespace, names=("slope", "heading", "mass", "speed")) -> dict[str, float]:
    """``{name: sigma}`` of the --NAME-sigma options given (each checked, naming its flag)."""
    out = {}
    for name in names:
        value = getattr(args, f"{name}_sigma")
        if value is not None:
            out[name] = _flag_sigma(f"--{name}-sigma", value)
    return out


def _flag_sigma(flag: str, value: float) -> float:
    from ompl_slip.errors import ParameterError
    from ompl_slip.safety.uncertainty import MAX_SIGMA
    from ompl_slip.validation import check_finite

    v = check_finite(flag, value)
    if v < 0.0:
        raise ParameterError(f"{flag} must be >= 0 (a standard deviation), got {value!r}")
    name = flag[2:].removesuffix("-sigma")
    if name in MAX_SIGMA and v > MAX_SIGMA[name]:
        unit = {"slope": " deg", "heading": " deg", "mass": " kg"}.get(name, "")
        raise ParameterError(f"{flag} must be at most {MAX_SIGMA[name]:g}{unit} "
                             f"(ompl_slip.safety.uncertainty.MAX_SIGMA), got {v:g}")
    return v


def add_wheel_radius_arg(p: argparse.ArgumentParser, what: str) -> None:
    """--wheel-radius [m], which converts a speed to a wheel angular speed ``what`` for."""
    p.add_argument("--wheel-radius", type=float, default=None, metavar="M",
                   help=f"wheel radius [m] {what} (default 0.168)")


def load_models(args: argparse.Namespace, slip_model=None):
    """(rover, slip model, risk model) from --mass, --slip-model and --alpha (names the option);
    ``slip_model``: the model to use when --slip-model is not given (default Table 2's)."""
    from ompl_slip.errors import ParameterError
    from ompl_slip.models.risk import DEFAULT_ALPHA, RiskModel
    from ompl_slip.motion.rover import Rover
    from ompl_slip.models.slip_model import SlipModel
    from ompl_slip.validation import check_finite, check_positive

    alpha = DEFAULT_ALPHA if args.alpha is None else check_finite("--alpha", args.alpha)
    if not 0.0 < alpha < 1.0:
        raise ParameterError(f"--alpha must lie in the open interval (0, 1), got {args.alpha!r}")
    rover = Rover() if args.mass is None else Rover(mass=check_positive("--mass", args.mass, "kg"))
    model = SlipModel.load(args.slip_model) if args.slip_model else slip_model or SlipModel()
    return rover, model, RiskModel(alpha=alpha)


#: Input options whose files an output may not replace (the commands that have them).
INPUT_OPTIONS = ("--terrain", "--slip-model", "--slope-sigma-raster")


def figure_extensions() -> tuple[str, ...]:
    """The image extensions matplotlib can write (``.png``, ``.svg``, ``.pdf``...)."""
    from matplotlib.figure import Figure

    return tuple("." + k for k in sorted(Figure().canvas.get_supported_filetypes()))


def check_outputs(args: argparse.Namespace, outputs: "dict[str, tuple[Path | None, Sequence[str] | None]]",
                  inputs: "dict[str, Path | None] | None" = None) -> None:
    """Validate every output option before any work (:func:`ompl_slip.outputs.check_outputs`).

    ``outputs`` maps an option to (path, allowed extensions); the inputs are ``inputs`` plus
    the command's :data:`INPUT_OPTIONS` (and a scenario's terrain file). One line naming the option.
    """
    from ompl_slip import outputs as out

    files: dict[str, Path | None] = dict(inputs or {})
    for flag in INPUT_OPTIONS:
        files.setdefault(flag, getattr(args, flag.lstrip("-").replace("-", "_"), None))
    if getattr(args, "scenario", None):
        from ompl_slip.terrain.scenarios import load_scenario

        try:
            files["--scenario"] = Path(load_scenario(args.scenario).terrain_file)
        except (AttributeError, OmplSlipError):
            pass                        # an unknown scenario is reported by the loader
    out.check_outputs(outputs, inputs=files)


def save_figure(fig, path: Path, dpi: int = 110) -> None:
    """Write a matplotlib figure atomically; a failure is one line naming the file."""
    from ompl_slip.outputs import atomic_path

    try:
        with atomic_path(path, what="plot") as tmp:
            fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".").lower() or None)
    except ValueError as exc:
        raise OmplSlipError(f"{path}: cannot write plot: {exc}") from None


#: Whether this process has printed its JSON document (``--json``): an error after it (an output
#: that could not be written) is then not printed as a second document.
JSON_PRINTED = False


def print_json(doc) -> None:
    """Print ``doc`` as one line of strict JSON (the package's one encoder, ``plan_result.json_text``)."""
    global JSON_PRINTED
    from ompl_slip.planning.plan_result import json_text

    print(json_text(doc))
    JSON_PRINTED = True


def load_problem(args: argparse.Namespace, slip_model=None):
    """The :class:`~ompl_slip.planning.problem.Problem` of --terrain/--scenario, the pose options, the
    models (:func:`load_models`; ``slip_model`` without --slip-model) and --propagator."""
    from ompl_slip.errors import ParameterError
    from ompl_slip.planning.problem import DEFAULT_GOAL_TOLERANCE, Problem
    from ompl_slip.terrain.scenarios import load_scenario
    from ompl_slip.validation import check_finite, check_positive

    rover, slip_model, risk = load_models(args, slip_model)
    scenario = load_scenario(args.scenario) if args.scenario else None
    if scenario is None and (args.start is None or args.goal is None):
        raise ParameterError("--terrain needs --start X Y YAW_DEG and --goal X Y")
    start = tuple(args.start) if args.start is not None else scenario.start
    goal = tuple(args.goal) if args.goal is not None else scenario.goal
    for flag, values, names in (("--start", start, ("X", "Y", "YAW_DEG")), ("--goal", goal, ("X", "Y"))):
        for name, v in zip(names, values):
            check_finite(f"{flag} {name}", v, "deg" if name == "YAW_DEG" else "m")
    tolerance = (check_positive("--goal-tolerance", args.goal_tolerance, "m") if args.goal_tolerance is not None
                 else scenario.goal_tolerance if scenario is not None else DEFAULT_GOAL_TOLERANCE)
    terrain = load_terrain(args, scenario)
    yaw = math.radians(start[2])
    if getattr(args, "map_coordinates", False):
        if terrain.georef is None:
            raise ParameterError(f"--map-coordinates: {terrain.source} has no CRS (not a georeferenced DEM)")
        g = terrain.georef
        try:
            yaw = g.yaw_to_terrain(start[0], start[1], yaw)
            xs, ys = g.to_terrain([start[0], goal[0]], [start[1], goal[1]])
        except ParameterError as exc:
            raise ParameterError(f"--map-coordinates: --start/--goal: {exc} (x, y in the file's CRS: "
                                 f"longitude, latitude for a geographic DEM)") from None
        start, goal = (float(xs[0]), float(ys[0]), start[2]), (float(xs[1]), float(ys[1]))
    uncertainty = load_uncertainty(args, terrain) if hasattr(args, "slope_sigma") else None
    return Problem(terrain, (start[0], start[1], yaw), goal, tolerance, rover=rover,
                   slip_model=slip_model, risk=risk, propagator=args.propagator, uncertainty=uncertainty)


def load_terrain(args: argparse.Namespace, scenario=None):
    """The terrain of --terrain (or of a scenario) with --resolution, --cell-size, --bounds, --reproject,
    --surface (a DEM's only: a mesh refuses it, naming the file)."""
    from ompl_slip.terrain.terrain import Terrain
    from ompl_slip.validation import check_positive

    for flag, value in (("--resolution", args.resolution), ("--cell-size", args.cell_size)):
        if value is not None:
            check_positive(flag, value, "m")
    kwargs = {}
    if args.bounds is not None:
        kwargs["bounds"] = tuple(args.bounds)
    if args.reproject:
        kwargs["reproject"] = True
    if getattr(args, "surface", None) is not None:
        from ompl_slip.errors import ParameterError
        from ompl_slip.ground.dem import SURFACES

        if args.surface not in SURFACES:
            raise ParameterError(f"--surface must be one of {', '.join(SURFACES)}, got {args.surface!r}")
        kwargs["surface"] = args.surface
    if scenario is not None:
        if args.resolution is not None:
            kwargs["resolution"] = args.resolution
        return scenario.terrain(**kwargs)
    return Terrain.load(args.terrain, resolution=args.resolution, cell_size=args.cell_size, **kwargs)

