"""The planner registry: one dict, the single source of truth for the API, the CLI and the docs.

Each entry knows how to build the native OMPL planner and, where the installed wheel cannot
build it (``oc.SST``, ``oc.PDST`` have no Python constructor in ompl 2.0.1) or cannot make it
work (Syclop's decomposition loses ``project``'s out-argument, so every state lands in region
0), this package's implementation of the published algorithm. The choice is made at run time,
so a future wheel that binds them gets the native class.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from ompl import base as ob
from ompl import control as oc

from ompl_slip.errors import ParameterError, unknown_name
from ompl_slip.ompl.planning.setup import BuildContext


@dataclass(frozen=True)
class PlannerSpec:
    """One registry entry.

    Attributes
    ----------
    name : str
    summary : str
        One line for ``--help`` and the README.
    native : callable or None
        ``native(si, ctx) -> ob.Planner``; None when OMPL has no such class.
    python : callable or None
        ``python(si, ctx) -> ob.Planner``: this package's implementation.
    native_works : callable
        ``native_works(si) -> bool``: can the installed wheel build and run the native class?
    optimizing : bool
        Keeps improving the solution until the time limit.
    """

    name: str
    summary: str
    native: Callable[[Any, BuildContext], Any] | None
    python: Callable[[Any, BuildContext], Any] | None
    native_works: Callable[[Any], bool]
    optimizing: bool = False


def _always(_si: Any) -> bool:
    return True


def _constructible(cls_name: str) -> Callable[[Any], bool]:
    def check(si: Any) -> bool:
        from ompl_slip.ompl.planning.native import native_constructible

        return native_constructible(cls_name, si)

    return check


def _syclop_guidance(_si: Any) -> bool:
    from ompl_slip.ompl.planning.native import native_syclop_guidance_works

    return native_syclop_guidance_works()


def _sst_cost(ctx: BuildContext):
    if ctx.objective == "time":
        return None  # SST's default: the duration of each motion (travel time)
    from ompl_slip.ompl.planners.objectives import risk_weighted_cost

    return risk_weighted_cost(ctx.checker, ctx.risk_weight)


def _native_sst(si: Any, ctx: BuildContext) -> Any:
    planner = oc.SST(si)
    if ctx.objective != "time":
        raise ParameterError("objective='risk' needs this package's SST (the native class takes OMPL objectives only)")
    return planner


#: SST's radii (m of the SE2 distance, position only by default). The ramp edges of slope15 admit
#: only very slow motions (<= ~0.02 m/s at 50 kg, i.e. 0.1-0.3 m per motion); with larger radii
#: a node that crawls over the edge lies within the pruning radius of its parent's witness, costs
#: more, and is pruned: measured, (1.0, 0.5) never crosses the edge, (0.3, 0.15) solves 3/8 seeds,
#: (0.2, 0.05) 20/20 (see ompl_slip/ompl/planners/sst.py).
SST_SELECTION_RADIUS = 0.2
SST_PRUNING_RADIUS = 0.05
#: Random (control, duration) pairs SST tries per extension, keeping the one that ends closest
#: to the sample (as OMPL's directed control sampler does): 20/20 seeds on slope15 at 50 kg.
SST_CONTROL_SAMPLES = 10


def _py_sst(si: Any, ctx: BuildContext) -> Any:
    from ompl_slip.ompl.planners.sst import SST

    return SST(si, seed=ctx.seed, motion_cost=_sst_cost(ctx), selection_radius=SST_SELECTION_RADIUS,
               pruning_radius=SST_PRUNING_RADIUS, control_samples=SST_CONTROL_SAMPLES)


def _py_pdst(si: Any, ctx: BuildContext) -> Any:
    from ompl_slip.ompl.planners.pdst import PDST

    return PDST(si, seed=ctx.seed)


def _decomposition(si: Any, ctx: BuildContext):
    from ompl_slip.ompl.planners.syclop import GridDecomposition

    x0, y0, x1, y1 = ctx.checker.bounds
    free = ctx.checker.free_fraction(ctx.grid, ctx.grid)
    ny = ctx.grid

    def free_volume(region: int) -> float:  # OMPL's numbering: region = ix * ny + iy
        return float(free[region // ny, region % ny])

    return GridDecomposition(ctx.grid, (x0, y0), (x1, y1), free_volume=free_volume)


def _py_syclop(kind: str) -> Callable[[Any, BuildContext], Any]:
    def build(si: Any, ctx: BuildContext) -> Any:
        from ompl_slip.ompl.planners import syclop

        cls = getattr(syclop, f"Syclop{kind}")
        return cls(si, _decomposition(si, ctx), seed=ctx.seed)

    return build


def _steered(kind: str) -> Callable[[Any, BuildContext], Any]:
    def build(si: Any, ctx: BuildContext) -> Any:
        from ompl_slip.ompl.planners.optimal import SteeredOptimalPlanner

        if ctx.objective != "time":
            raise ParameterError(f"{kind}: only objective='time' (travel time of the steered motions)")
        return SteeredOptimalPlanner(si, ctx.checker, kind=kind)

    return build


def _native(cls_name: str) -> Callable[[Any, BuildContext], Any]:
    def build(si: Any, ctx: BuildContext) -> Any:
        return getattr(oc, cls_name)(si)

    return build


#: The registry. Keys are the names users pass (``plan(planner=...)``, ``--planner``).
PLANNERS: dict[str, PlannerSpec] = {
    spec.name: spec
    for spec in (
        PlannerSpec("RRT", "kinodynamic RRT (LaValle & Kuffner 2001): the paper's Algorithm 1",
                    _native("RRT"), None, _always),
        PlannerSpec("KPIECE1", "Kinodynamic Planning by Interior-Exterior Cell Exploration (Sucan & Kavraki 2009)",
                    _native("KPIECE1"), None, _always),
        PlannerSpec("EST", "Expansive Space Trees (Hsu et al. 2002)", _native("EST"), None, _always),
        PlannerSpec("SST", "Stable Sparse RRT, asymptotically near-optimal (Li, Littlefield & Bekris 2016)",
                    _native_sst, _py_sst, _constructible("SST"), optimizing=True),
        PlannerSpec("PDST", "Path-Directed Subdivision Tree (Ladd & Kavraki 2004)",
                    _native("PDST"), _py_pdst, _constructible("PDST")),
        PlannerSpec("SyclopRRT", "Syclop lead-guided RRT over a grid decomposition (Plaku, Kavraki & Vardi 2010)",
                    None, _py_syclop("RRT"), _syclop_guidance),
        PlannerSpec("SyclopEST", "Syclop lead-guided EST over a grid decomposition (Plaku, Kavraki & Vardi 2010)",
                    None, _py_syclop("EST"), _syclop_guidance),
        PlannerSpec("RRTstar", "asymptotically optimal in travel time: OMPL's geometric RRT* (Karaman & Frazzoli "
                    "2011) over SE2, each motion steered (Dubins) and driven at the checker's top safe speed",
                    _steered("RRTstar"), None, _always, optimizing=True),
    )
}


def planner_names() -> tuple[str, ...]:
    """The registry's names, in order."""
    return tuple(PLANNERS)


def build_planner(planner: str | Callable[[Any], Any], si: Any, ctx: BuildContext) -> tuple[Any, str]:
    """Build a planner by registry name, or call a user's factory.

    Parameters
    ----------
    planner : str or callable
        A registry name (see :data:`PLANNERS`), or ``factory(si) -> ob.Planner``.
    si : oc.SpaceInformation
    ctx : BuildContext

    Returns
    -------
    planner : ob.Planner
    implementation : {"native", "python", "custom"}
    """
    if callable(planner) and not isinstance(planner, str):
        built = planner(si)
        if not isinstance(built, ob.Planner):
            raise ParameterError(f"planner factory {planner!r} returned {type(built).__name__}, not an ompl.base.Planner")
        return built, "custom"
    spec = PLANNERS.get(planner) if isinstance(planner, str) else None
    if spec is None:
        raise unknown_name("planner", planner, planner_names())
    if spec.native is not None and spec.native_works(si):
        return spec.native(si, ctx), "native"
    if spec.python is None:  # pragma: no cover - every entry without a Python fallback is always native
        raise ParameterError(f"planner {spec.name!r} cannot be built by this ompl wheel")
    return spec.python(si, ctx), "python"
