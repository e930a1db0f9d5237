"""Re-simulate a plan's controls and evaluate slip and risk along it (pure numpy, no OMPL).

This is the independent check of a planner's output: it integrates the controls again with
:mod:`ompl_slip.motion.rover`'s arc formulas, reads the slope at every sample from the terrain's
*source* surface (:meth:`Terrain.source_slope`: the mesh face under the point, the DEM's surface
between its posts; :mod:`ompl_slip.ground`), not from the raster the planner used, asks the source
whether the ground is continuous between consecutive samples (:meth:`Terrain.source_continuous`:
no wall or step crossed; a sample after one has infinite risks), and evaluates
:class:`~ompl_slip.SlipModel` and :class:`~ompl_slip.RiskModel` vectorised, sharing nothing with
the OMPL callbacks but the parameters. (The slip-aware *motion* is the planner's model: the slip
held over each step is read from the raster's nominal plane, as the propagator does.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ompl_slip.terrain import raster
from ompl_slip.errors import ParameterError
from ompl_slip.pose import as_radians
from ompl_slip.models.risk import RiskModel
from ompl_slip.motion.rover import Rover, arc_displacement, body_velocity, slip_body_velocity, wrap_angle
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.tolerances import TOL
from ompl_slip.validation import check_positive

MOTION_MODELS = ("ideal", "slip")
#: The most samples one re-simulation holds (:func:`simulate`; each sample carries about 40 numbers
#: through :func:`evaluate`, so 10 million take some 3 GiB): 139 hours of driving at the default
#: dt of 0.05 s. A longer path (a plan file's durations, a campaign's) is refused with one line
#: naming the count, and a coarser ``dt`` verifies it.
MAX_SAMPLES = 10_000_000
#: A sample is "on a slope" (the paper's ramp) when the slope under it exceeds this, rad (1 deg; the
#: shipped terrains are either level or >= 12 deg): the Section 4.3 statistics and the benchmark's
#: ``slope top speed``.
RAMP_SLOPE = math.radians(1.0)


@dataclass(frozen=True)
class Trajectory:
    """A plan sampled in time. Every attribute is an (n,) array.

    Attributes
    ----------
    t : s
    x, y, z : m
        Position; z from :meth:`Terrain.height` (NaN off the terrain).
    yaw : rad
        Body heading, wrapped to [-pi, pi).
    omega_l, omega_r : rad/s
        The wheel speed commands in force.
    v : m/s
        Commanded forward speed ``r (omega_l + omega_r) / 2``.
    ground_speed : m/s
        Speed over the ground predicted by the motion model (``|v|`` when ideal).
    omega : rad/s
        Wheel angular speed entering the slip model, ``|v| / r``.
    gamma, psi : rad
        Signed slope and heading relative to the fall line for the direction of travel.
    s : 1
        Slip ratio (Eq. 3); NaN where the slope is outside the model's domain or off terrain.
    beta : rad
        Slip angle (Eq. 4); NaN likewise.
    rho_s, rho_beta : 1
        CVaR risks (Eq. 13); inf where the slope is outside the model's domain or off terrain.
    segment : int
        Index of the control segment each sample belongs to. A segment's first sample sits at
        the pose where its control starts, so each boundary appears once per control.
    broken : bool, optional
        True at the samples the ground is not continuous up to from the previous one (a wall or
        a step crossed: :meth:`Terrain.source_continuous`); their risks are inf. Not a column
        (None: not evaluated).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    yaw: np.ndarray
    omega_l: np.ndarray
    omega_r: np.ndarray
    v: np.ndarray
    ground_speed: np.ndarray
    omega: np.ndarray
    gamma: np.ndarray
    psi: np.ndarray
    s: np.ndarray
    beta: np.ndarray
    rho_s: np.ndarray
    rho_beta: np.ndarray
    segment: np.ndarray
    broken: np.ndarray | None = field(default=None, compare=False, metadata={"column": False})

    @classmethod
    def columns(cls) -> tuple[str, ...]:
        """Names of the arrays, in CSV column order."""
        return tuple(f.name for f in fields(cls) if f.metadata.get("column", True))

    def as_dict(self) -> dict[str, np.ndarray]:
        """The arrays by name."""
        return {name: getattr(self, name) for name in self.columns()}

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass(frozen=True)
class Verification:
    """Outcome of :meth:`PlanResult.verify`.

    Attributes
    ----------
    passed : bool
        Every sample is on the terrain, inside the model's domain, and both risks are < 1.
    max_rho_s, max_rho_beta : float
        Largest risks along the whole re-simulated path.
    min_margin : float
        ``1 - max(max_rho_s, max_rho_beta)``.
    off_domain_samples : int
        Samples off the terrain or on slopes outside the slip model's domain.
    max_state_error : float, m
        Largest distance between the re-simulated end of each control segment and the
        planner's state there (integration consistency; ~1e-12 for exact arcs).
    goal_distance : float, m
        Distance from the re-simulated end position to the goal.
    dt : float, s
        Sampling step used.
    samples : int
    unsafe_fraction : float
        Fraction of the samples that fail (off the terrain or the domain, or a risk >= 1).
    unsafe_segments : tuple of int
        Indices of the control segments (path segments) with a failing sample.
    first_unsafe : (t, x, y) or None
        Time (s) and position (m) of the first failing sample.
    surface : str
        The ground the risks were evaluated on (:meth:`ompl_slip.ground.Ground.describe`).
    reason : str
        Why a path failed without being simulated (a control the rover cannot drive), or where
        it crosses a wall or a step; empty otherwise.
    ground_breaks : int
        Samples the ground is not continuous up to from the previous one (a wall or a step
        crossed, :meth:`Terrain.source_continuous`); each is also unsafe.
    first_break : (t, x, y) or None
        Time (s) and position (m) of the first of them.
    """

    passed: bool
    max_rho_s: float
    max_rho_beta: float
    min_margin: float
    off_domain_samples: int
    max_state_error: float
    goal_distance: float
    dt: float
    samples: int
    unsafe_fraction: float = 0.0
    unsafe_segments: tuple[int, ...] = ()
    first_unsafe: tuple[float, float, float] | None = None
    surface: str = ""
    reason: str = ""
    ground_breaks: int = 0
    first_break: tuple[float, float, float] | None = None


def judge(traj: "Trajectory", ends: np.ndarray, states: np.ndarray, goal, dt: float,
          surface: str = "") -> Verification:
    """Judge a re-simulated, evaluated path (:func:`simulate`, then :func:`evaluate`).

    Parameters
    ----------
    traj : Trajectory
    ends : (k, 3) array
        Re-simulated pose at the end of each segment.
    states : (n, 3) array
        The path's own states; ``states[i + 1]`` is compared with ``ends[i]``.
    goal : (x, y) or None, m
        For ``goal_distance`` (NaN without a goal).
    dt : float, s
        The sampling step used.
    surface : str
        What the risks were evaluated on, for the report.
    """
    finite = np.isfinite(traj.rho_s) & np.isfinite(traj.rho_beta)
    unsafe = ~finite | (traj.rho_s >= 1.0) | (traj.rho_beta >= 1.0)
    max_s = float(np.max(traj.rho_s)) if len(traj) else math.inf
    max_b = float(np.max(traj.rho_beta)) if len(traj) else math.inf
    n = min(len(ends), len(states) - 1)
    err = np.hypot(ends[:n, 0] - states[1:n + 1, 0], ends[:n, 1] - states[1:n + 1, 1]) if n > 0 else np.zeros(1)
    end = ends[-1]
    goal_distance = math.nan if goal is None else float(math.hypot(end[0] - goal[0], end[1] - goal[1]))
    first = int(np.argmax(unsafe)) if unsafe.any() else None
    broken = traj.broken if traj.broken is not None else np.zeros(len(traj), dtype=bool)
    k = int(np.argmax(broken)) if broken.any() else None
    where = None if k is None else (float(traj.t[k]), float(traj.x[k]), float(traj.y[k]))
    return Verification(
        passed=bool(len(traj) > 0 and not unsafe.any()),
        max_rho_s=max_s, max_rho_beta=max_b, min_margin=1.0 - max(max_s, max_b),
        off_domain_samples=int((~finite).sum()), max_state_error=float(err.max()),
        goal_distance=goal_distance, dt=float(dt), samples=len(traj),
        unsafe_fraction=float(unsafe.mean()) if len(traj) else 1.0,
        unsafe_segments=tuple(int(k) for k in np.unique(traj.segment[unsafe])),
        first_unsafe=None if first is None else (float(traj.t[first]), float(traj.x[first]), float(traj.y[first])),
        surface=surface,
        reason="" if where is None else (f"the ground is not continuous at x, y = {where[1]:.3f}, {where[2]:.3f} m, "
                                         f"t = {where[0]:.3f} s (a wall or a step: docs/ground.md)"),
        ground_breaks=int(broken.sum()), first_break=where,
    )


def _sample_times(duration: float, dt: float) -> np.ndarray:
    n = max(1, math.ceil(duration / dt - 1e-9))
    return np.linspace(0.0, duration, n + 1)


def _check_sample_count(durations: np.ndarray, dt: float, step_size: float | None) -> None:
    """Refuse, before any work, a re-simulation of more than :data:`MAX_SAMPLES` samples."""
    with np.errstate(all="ignore"):
        d = np.abs(durations)
        n = float(np.sum(np.ceil(d / dt)) + d.size)
        if step_size is not None:
            n += float(np.sum(np.ceil(d / step_size)))
    if not np.isfinite(n):
        raise ParameterError("durations must be finite real numbers of seconds")
    if n > MAX_SAMPLES:
        raise ParameterError(f"durations: the path's {float(np.sum(d)):.4g} s would take {n:.3g} samples at "
                             f"dt={dt:g} s, more than the {MAX_SAMPLES:.0e} one re-simulation holds; "
                             f"re-simulate with a larger dt (verify(..., dt=...))")


def simulate(start, controls, durations, rover: Rover, *, dt: float, motion: str = "ideal",
             terrain: Terrain | None = None, slip_model: SlipModel | None = None,
             step_size: float | None = None):
    """Integrate controls from a start pose and sample the motion every ``dt`` or finer.

    Parameters
    ----------
    start : (3,) array_like
        ``(x, y, yaw)`` in m, m, rad (a :class:`~ompl_slip.pose.Pose` in its own unit).
    controls : (k, 2) array_like, rad/s
        Wheel speeds ``(omega_l, omega_r)`` per segment.
    durations : (k,) array_like, s
    rover : Rover
    dt : float, s
        Largest spacing between samples; each segment is sampled at both ends.
    motion : {"ideal", "slip"}
        ``"slip"`` holds the slip at each propagation step's start, as the planner's slip-aware
        propagator does, and needs ``terrain``, ``slip_model`` and ``step_size``.
    terrain, slip_model, step_size
        For ``motion="slip"``.

    Returns
    -------
    t, x, y, yaw, segment, vx, vy : (n,) arrays
        Time, pose, segment index, and the body-frame velocity in force at each sample.
    ends : (k, 3) array
        The pose at the end of each segment.
    """
    dt = check_positive("dt", dt, "s")
    if motion not in MOTION_MODELS:
        raise ParameterError(f"motion must be one of {', '.join(MOTION_MODELS)}, got {motion!r}")
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    durations = np.asarray(durations, dtype=float).reshape(-1)
    if controls.shape[0] != durations.shape[0]:
        raise ParameterError(f"controls ({controls.shape[0]}) and durations ({durations.shape[0]}) differ in length")
    if motion == "slip" and (terrain is None or slip_model is None or step_size is None):
        raise ParameterError("motion='slip' needs terrain, slip_model and step_size")
    _check_sample_count(durations, dt, step_size if motion == "slip" else None)
    x, y, yaw = (float(v) for v in as_radians(start))   # a Pose in degrees (a scenario's) converted
    out = {k: [] for k in ("t", "x", "y", "yaw", "segment", "vx", "vy")}
    ends = np.empty((controls.shape[0], 3))
    t0 = 0.0

    def emit(seg, tau, t_off, x0, y0, th0, vx, vy, w):
        dx, dy = arc_displacement(np.full_like(tau, th0), vx, vy, w, tau)
        out["t"].append(t_off + tau)
        out["x"].append(x0 + dx)
        out["y"].append(y0 + dy)
        out["yaw"].append(wrap_angle(th0 + w * tau))
        out["segment"].append(np.full(tau.size, seg))
        out["vx"].append(np.full(tau.size, vx))
        out["vy"].append(np.full(tau.size, vy))
        return float(x0 + dx[-1]), float(y0 + dy[-1]), float(wrap_angle(th0 + w * float(tau[-1])))

    for k, ((wl, wr), T) in enumerate(zip(controls, durations)):
        v, w = body_velocity(float(wl), float(wr), rover.wheel_radius, rover.track)
        T = float(T)
        if motion == "ideal":
            x, y, yaw = emit(k, _sample_times(T, dt), t0, x, y, yaw, v, 0.0, w)
        else:
            n_steps = max(1, round(T / step_size))
            h = T / n_steps
            for j in range(n_steps):
                s, beta, side = _slip_at(terrain, slip_model, rover, x, y, yaw, v)
                vx, vy = slip_body_velocity(v, s, beta, side)
                tau = _sample_times(h, dt)
                if j > 0:
                    tau = tau[1:]  # the step's start is the previous step's last sample
                x, y, yaw = emit(k, tau, t0 + j * h, x, y, yaw, vx, vy, w)
        ends[k] = (x, y, yaw)
        t0 += T
    arrays = {k: (np.concatenate(v) if v else np.empty(0)) for k, v in out.items()}
    arrays["segment"] = arrays["segment"].astype(int)
    return arrays, ends


def _slip_at(terrain: Terrain, model: SlipModel, rover: Rover, x: float, y: float, yaw: float,
             v: float) -> tuple[float, float, float]:
    """Slip ratio, slip angle and downhill side at one pose (for the slip-aware motion)."""
    travel = yaw if v >= 0.0 else yaw + math.pi
    gamma, psi = terrain.slope_and_heading(x, y, travel)
    if not (math.isfinite(gamma) and model.in_domain(gamma)):
        return 0.0, 0.0, 0.0  # off the terrain or domain: the risk check rejects this pose
    s, beta = model.slip(gamma, psi, abs(v) / rover.wheel_radius, rover.mass)
    _, az = terrain.slope(x, y)
    side = math.sin(yaw - az)
    return float(s), float(beta), (1.0 if side > TOL.zero else (-1.0 if side < -TOL.zero else 0.0))


def evaluate(terrain: Terrain, rover: Rover, slip_model: SlipModel, risk: RiskModel, samples: dict,
             controls, uncertainty=None) -> Trajectory:
    """Slip and risk at every sample of :func:`simulate`, on the terrain's source surface
    (:meth:`Terrain.source_slope`; under an overhang the risks are the worst of the top face's
    and those of the faces under it, the slips the top face's). With declared input errors (an
    :class:`~ompl_slip.safety.uncertainty.InputUncertainty`) the risks are the box's on the source plane
    under each sample (:func:`ompl_slip.safety.riskmap.point_risks`); the slips stay nominal."""
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    seg = samples["segment"]
    wl = controls[seg, 0] if seg.size else np.empty(0)
    wr = controls[seg, 1] if seg.size else np.empty(0)
    v, _ = body_velocity(wl, wr, rover.wheel_radius, rover.track)
    x, y, yaw = samples["x"], samples["y"], samples["yaw"]
    travel = np.where(v >= 0.0, yaw, yaw + math.pi)
    gm, az = terrain.source_slope(x, y)
    omega = np.abs(v) / rover.wheel_radius
    gamma, psi, s, beta, rho_s, rho_b = _on_planes(terrain, rover, slip_model, risk, uncertainty, x, y, gm, az,
                                                   travel, omega)
    k, lgm, laz = _lower_layers(terrain, x, y)
    if k.size:       # an overhang: the rover may be on a face under the top one (the floor under a deck)
        *_, ls, lb = _on_planes(terrain, rover, slip_model, risk, uncertainty, x[k], y[k], lgm, laz, travel[k],
                                omega[k])
        np.maximum.at(rho_s, k, ls)
        np.maximum.at(rho_b, k, lb)
    broken = ground_breaks(terrain, x, y, yaw, slip_model.max_slope)
    rho_s[broken] = np.inf
    rho_b[broken] = np.inf
    z = np.asarray(terrain.height(x, y), dtype=float)
    return Trajectory(
        t=samples["t"], x=x, y=y, z=z, yaw=yaw, omega_l=wl, omega_r=wr, v=v,
        ground_speed=np.hypot(samples["vx"], samples["vy"]), omega=omega, gamma=gamma, psi=psi,
        s=s, beta=beta, rho_s=rho_s, rho_beta=rho_b, segment=seg, broken=broken,
    )


def _on_planes(terrain, rover, slip_model, risk, uncertainty, x, y, gm, az, travel, omega):
    """gamma, psi, s, beta, rho_s, rho_beta of samples on planes of slope ``gm`` and uphill
    azimuth ``az`` (rad), as :func:`evaluate` defines them."""
    gamma, psi = raster.slope_and_heading(gm, az, travel)
    gamma, psi = np.asarray(gamma, dtype=float), np.asarray(psi, dtype=float)
    ok = np.isfinite(gamma) & np.asarray(slip_model.in_domain(np.where(np.isfinite(gamma), gamma, 0.0)))
    s = np.full(x.shape, np.nan)
    beta = np.full(x.shape, np.nan)
    if ok.any():
        s_ok, b_ok = slip_model.slip(gamma[ok], psi[ok], omega[ok], np.full(int(ok.sum()), rover.mass))
        s[ok] = s_ok
        beta[ok] = b_ok
    rho_s = np.full(x.shape, np.inf)
    rho_b = np.full(x.shape, np.inf)
    if ok.any() and uncertainty is None:
        rho_s[ok] = risk.slip_ratio_risk(s[ok])
        rho_b[ok] = risk.slip_angle_risk(beta[ok])
    elif ok.any():
        from ompl_slip.safety.riskmap import point_risks

        sigma = None
        if np.ndim(uncertainty.slope):   # the raster's value in the cell under each sample
            i, j = terrain.cell_index(x[ok], y[ok])
            sigma = uncertainty.slope_at(i, j)
        rho_s[ok], rho_b[ok] = point_risks(slip_model, risk, uncertainty, gm[ok], travel[ok] - az[ok], omega[ok],
                                           rover.mass, slope_sigma=sigma)
    return gamma, psi, s, beta, rho_s, rho_b


def _lower_layers(terrain: Terrain, x, y):
    """(k, slope, azimuth): the faces under the top one at samples ``k`` (an overhang's floor;
    :meth:`ompl_slip.ground.Ground.lower_gradients_at`); none with a footprint (its plane is fitted
    to the top surface)."""
    if terrain.footprint is not None:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0)
    k, gx, gy = terrain.ground.lower_gradients_at(x, y)
    n = raster.normals_from_gradient(np.stack([gx, gy], axis=-1))
    return k, raster.slope_from_normals(n), raster.azimuth_from_normals(n)


def ground_breaks(terrain: Terrain, x, y, yaw, max_slope: float) -> np.ndarray:
    """Samples the ground is not continuous up to from the previous one (the first sample: at
    its own point), on the terrain's source (:meth:`Terrain.source_continuous`).

    Consecutive samples are joined by the arc the rover drives (constant body velocity and yaw
    rate: a circle through both with the yaw change ``dth`` between them), so the chord is
    checked with a pad of the arc's sagitta ``c tan(|dth| / 4) / 2`` (chord ``c``), and the
    height change against the arc's length ``c (dth / 2) / sin(dth / 2)`` at the slope
    ``max_slope`` (rad, the slip model's domain: steeper ground is refused anyway).

    Returns
    -------
    (n,) bool array
    """
    x, y, yaw = (np.asarray(v, dtype=float).reshape(-1) for v in (x, y, yaw))
    if x.size == 0:
        return np.zeros(0, dtype=bool)
    x0, y0 = np.append(x[:1], x[:-1]), np.append(y[:1], y[:-1])
    dth = np.abs(wrap_angle(yaw - np.append(yaw[:1], yaw[:-1])))
    chord = np.hypot(x - x0, y - y0)
    sagitta = 0.5 * chord * np.tan(0.25 * np.minimum(dth, math.pi))
    half = 0.5 * np.minimum(dth, math.pi)
    with np.errstate(invalid="ignore", divide="ignore"):
        length = np.where(half > TOL.straight_arc, chord * half / np.sin(half), chord)
    return ~terrain.source_continuous(x0, y0, x, y, pad=sagitta, length=length, max_slope=max_slope)
