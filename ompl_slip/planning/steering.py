"""Steering for the differential-drive rover: from one SE2 pose to another, driven as fast as is safe.

Pure math on floats and numpy arrays; nothing here imports OMPL. Two parts:

**Geometry** (:func:`steer`). Between two poses the rover follows a Dubins path (Dubins 1957;
Shkel & Lumelsky 2001): arc-line-arc (LSL, RSR, LSR, RSL) or arc-arc-arc (RLR, LRL) at the
rover's smallest turning radius. The wheel bounds set that radius: with the wheels at
``omega_min`` and ``omega_max`` the body turns about a point ``(d / 2) (omega_max + omega_min) /
(omega_max - omega_min)`` from its centre (Eq. 14), d/2 = 0.25 m for the paper's rover
(omega_min = 0: one wheel stopped). A rover that can spin its wheels backwards (omega_min < 0)
turns on the spot, and the path is turn-drive-turn. The tightest turn is also the quickest for a
heading change: at radius R and the outer wheel at omega_max a turn by phi takes
``phi (R + d / 2) / (r omega_max)`` seconds, increasing in R.

A path is a list of **pieces** ``(u_l, u_r, tau)``: the wheel-speed direction (rad/s divided by
``omega_max``; the larger magnitude is 1, so the ratio fixes the curvature) and ``tau``, the
seconds the piece takes at full scale (wheels at ``omega_max (u_l, u_r)``). Driving the piece at
scale k in (0, 1] takes ``tau / k`` seconds along the same arc.

**Timing** (:func:`drive`). Pieces become wheel-speed controls in propagation-step-sized
sub-steps, each at the largest scale the step check accepts: the first guess is the safe speed
of the cell and direction of travel from the risk model's exact safe-heading bands
(:func:`heading_speed_cap`, built on :func:`ompl_slip.safety.riskmap.safe_psi_intervals`; or the risk
map's top safe speed over all headings, :func:`speed_cap_lookup`), capped by the wheel bounds;
a refused step is bisected down. The step check itself is a callable the caller passes (the OMPL
glue's checker, see :mod:`ompl_slip.ompl.checker.stepper`): this module proposes, the checker decides,
and :meth:`ompl_slip.PlanResult.verify` re-checks the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

import numpy as np

from ompl_slip.errors import ParameterError
from ompl_slip.pose import as_radians
from ompl_slip.models.risk import RiskModel
from ompl_slip.safety.risk_table import slip_amplitudes
from ompl_slip.safety.riskmap import risk_limits, safe_psi_intervals
from ompl_slip.motion.rover import Rover, arc_displacement, wrap_angle
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.validation import check_int_at_least, check_positive

__all__ = [
    "DriveSettings",
    "Driven",
    "connect",
    "dubins_words",
    "drive",
    "estimate_duration",
    "heading_speed_cap",
    "min_turning_radius",
    "pieces_end",
    "speed_cap_lookup",
    "steer",
]

_TWO_PI = 2.0 * math.pi
#: A step check: ``step(x, y, yaw, omega_l, omega_r, duration) -> (x, y, yaw) or None``.
StepCheck = Callable[[float, float, float, float, float, float], "tuple[float, float, float] | None"]
#: A speed cap: ``cap(x, y, heading) -> m/s``, about the largest safe forward speed at (x, y) when
#: travelling towards ``heading`` (rad); a first guess (the step check decides).
SpeedCap = Callable[[float, float, float], float]


_EPS = 1e-9   # rounding slack of the Dubins formulas (exact zeros come out as +-1e-16)


def _mod2pi(a: float) -> float:
    """``a`` in [0, 2 pi), with values within rounding of 2 pi taken as 0."""
    v = a - _TWO_PI * math.floor(a / _TWO_PI)
    return 0.0 if v > _TWO_PI - _EPS else v


def min_turning_radius(rover: Rover) -> float:
    """Smallest turning radius of the rover's body centre, m (module docstring).

    0 when a wheel can turn backwards (``omega_min < 0``: turning on the spot), else
    ``(d / 2) (omega_max + omega_min) / (omega_max - omega_min)`` (0.25 m for the paper's rover).
    """
    if rover.omega_min < 0.0:
        return 0.0
    return 0.5 * rover.track * (rover.omega_max + rover.omega_min) / (rover.omega_max - rover.omega_min)


# --------------------------------------------------------------------------------------------
# Dubins words
# --------------------------------------------------------------------------------------------


def _words(d: float, a: float, b: float) -> list[tuple[str, float, float, float]]:
    """The six Dubins words for normalised distance ``d`` and headings ``a``, ``b`` relative to
    the line joining the poses; each (word, t, p, q) in units of the radius (angles for turns)."""
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    out = []
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
    if p2 >= -_EPS:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out.append(("LSL", _mod2pi(-a + tmp), math.sqrt(max(p2, 0.0)), _mod2pi(b - tmp)))
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
    if p2 >= -_EPS:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out.append(("RSR", _mod2pi(a - tmp), math.sqrt(max(p2, 0.0)), _mod2pi(-b + tmp)))
    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if p2 >= -_EPS:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", _mod2pi(-a + tmp), p, _mod2pi(-b + tmp)))
    p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
    if p2 >= -_EPS:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", _mod2pi(a - tmp), p, _mod2pi(b - tmp)))
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(c) <= 1.0 + _EPS:
        p = _mod2pi(_TWO_PI - math.acos(max(-1.0, min(1.0, c))))
        t = _mod2pi(a - math.atan2(ca - cb, d - sa + sb) + 0.5 * p)
        out.append(("RLR", t, p, _mod2pi(a - b - t + p)))
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(c) <= 1.0 + _EPS:
        p = _mod2pi(_TWO_PI - math.acos(max(-1.0, min(1.0, c))))
        t = _mod2pi(-a - math.atan2(ca - cb, d + sa - sb) + 0.5 * p)
        out.append(("LRL", t, p, _mod2pi(b - a - t + p)))
    return out


def dubins_words(q0: Sequence[float], q1: Sequence[float], radius: float) -> list[list[tuple[str, float]]]:
    """Dubins paths from pose ``q0`` to pose ``q1`` with turning radius ``radius``, shortest first.

    Parameters
    ----------
    q0, q1 : (x, y, yaw), m, m, rad
    radius : float, m
        > 0. (For 0, :func:`steer` builds turn-drive-turn instead.)

    Returns
    -------
    list of paths
        Each a list of ``(kind, length)``: kind "L" (left turn), "R" (right turn) with length
        the angle turned (rad, >= 0), or "S" (straight) with length in m. Only words whose end
        pose matches ``q1`` (to 1e-6 m and rad) are returned.
    """
    radius = check_positive("radius", radius, "m")
    dx, dy = q1[0] - q0[0], q1[1] - q0[1]
    theta = math.atan2(dy, dx)
    d = math.hypot(dx, dy) / radius
    a = _mod2pi(q0[2] - theta)
    b = _mod2pi(q1[2] - theta)
    paths = []
    for word, t, p, q in _words(d, a, b):
        segs = [(word[0], t), (word[1], p * radius if word[1] == "S" else p), (word[2], q)]
        segs = [(k, length) for k, length in segs if length > 1e-12]
        end = _segments_end(q0, segs, radius)
        if math.hypot(end[0] - q1[0], end[1] - q1[1]) < 1e-6 and abs(wrap_angle(end[2] - q1[2])) < 1e-6:
            paths.append(segs)
    paths.sort(key=lambda s: sum(length * (radius if k != "S" else 1.0) for k, length in s))
    return paths


def _segments_end(q0: Sequence[float], segs: list[tuple[str, float]], radius: float) -> tuple[float, float, float]:
    x, y, yaw = float(q0[0]), float(q0[1]), float(q0[2])
    for kind, length in segs:
        if kind == "S":
            x, y = x + length * math.cos(yaw), y + length * math.sin(yaw)
            continue
        sign = 1.0 if kind == "L" else -1.0
        dx, dy = arc_displacement(yaw, radius * length, 0.0, sign * length, 1.0)
        x, y, yaw = x + dx, y + dy, yaw + sign * length
    return x, y, float(wrap_angle(yaw))


# --------------------------------------------------------------------------------------------
# Pieces: wheel-speed directions and their full-speed durations
# --------------------------------------------------------------------------------------------


def _turn_piece(sign: float, angle: float, radius: float, rover: Rover) -> tuple[float, float, float]:
    """The piece turning by ``angle`` (rad) at ``radius`` to the left (sign +1) or right (-1)."""
    r, d, w = rover.wheel_radius, rover.track, rover.omega_max
    c = 0.5 * d / radius if radius > 0.0 else math.inf      # (w_o - w_i) / (w_o + w_i)
    inner = (1.0 - c) / (1.0 + c) if math.isfinite(c) else -1.0
    yaw_rate = r * w * (1.0 - inner) / d                      # outer wheel at omega_max
    tau = angle / yaw_rate
    return ((inner, 1.0, tau) if sign > 0.0 else (1.0, inner, tau))


def steer(q0: Sequence[float], q1: Sequence[float], rover: Rover,
          radius: float | None = None) -> list[list[tuple[float, float, float]]]:
    """Candidate paths from pose ``q0`` to pose ``q1`` as pieces, quickest on flat ground first.

    Parameters
    ----------
    q0, q1 : (x, y, yaw), m, m, rad
    rover : Rover
    radius : float, m, optional
        Turning radius, at least :func:`min_turning_radius` (the default). 0 (only when the rover
        can turn on the spot) gives turn-drive-turn.

    Returns
    -------
    list of lists of ``(u_l, u_r, tau)``
        The Dubins words (or the one turn-drive-turn path), each as pieces (module docstring),
        sorted by their duration at full wheel speed. Empty pieces are dropped; equal poses give
        one empty path.
    """
    r_min = min_turning_radius(rover)
    radius = r_min if radius is None else float(radius)
    if not radius >= r_min - 1e-12:
        raise ParameterError(f"radius must be >= the rover's smallest turning radius {r_min:g} m, got {radius!r}")
    v_full = rover.wheel_radius * rover.omega_max
    if radius <= 0.0:
        dx, dy = q1[0] - q0[0], q1[1] - q0[1]
        dist = math.hypot(dx, dy)
        bearing = math.atan2(dy, dx) if dist > 0.0 else float(q0[2])
        turns = (wrap_angle(bearing - q0[2]), wrap_angle(q1[2] - bearing))
        out = []
        for i, a in enumerate(turns):
            if abs(a) > 1e-12:
                out.append(_turn_piece(math.copysign(1.0, a), abs(a), 0.0, rover))
            if i == 0 and dist > 0.0:
                out.append((1.0, 1.0, dist / v_full))
        return [out]
    paths = []
    for segs in dubins_words(q0, q1, radius):
        pieces = [(1.0, 1.0, length / v_full) if kind == "S"
                  else _turn_piece(1.0 if kind == "L" else -1.0, length, radius, rover)
                  for kind, length in segs]
        paths.append(pieces)
    if not paths and math.hypot(q1[0] - q0[0], q1[1] - q0[1]) < 1e-12 and abs(wrap_angle(q1[2] - q0[2])) < 1e-12:
        return [[]]
    paths.sort(key=lambda p: sum(t for _, _, t in p))
    return paths


def pieces_end(q0: Sequence[float], pieces: Sequence[tuple[float, float, float]], rover: Rover) -> tuple[float, float, float]:
    """End pose of driving ``pieces`` from ``q0`` (ideal motion, Eq. 14), m, m, rad."""
    x, y, yaw = float(q0[0]), float(q0[1]), float(q0[2])
    w = rover.omega_max
    for ul, ur, tau in pieces:
        v, rate = rover.velocity(w * ul, w * ur)
        dx, dy = arc_displacement(yaw, float(v), 0.0, float(rate), float(tau))
        x, y, yaw = x + dx, y + dy, float(wrap_angle(yaw + rate * tau))
    return x, y, yaw


# --------------------------------------------------------------------------------------------
# Timing: pieces -> step-sized wheel-speed controls at the largest safe speed
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DriveSettings:
    """How :func:`drive` searches the speed of each step (numbers the paper leaves open).

    Attributes
    ----------
    bisections : int
        Halvings of the scale bracket after the first guess is refused: the chosen speed is
        within ``2**-bisections`` of the first guess below the largest accepted one (6: 1.6 %).
    min_scale : float
        Smallest wheel-speed scale (fraction of ``omega_max``) worth driving at; a step refused
        down to it makes the path infeasible (0.02: 6 mm/s for the paper's rover).
    growth : float
        The first guess of a sub-step is at most this times the previous sub-step's scale on
        the same piece (1.25: back to full speed from 0.02 in 19 steps).
    """

    bisections: int = 6
    min_scale: float = 0.02
    growth: float = 1.25

    def __post_init__(self) -> None:
        check_int_at_least("bisections", self.bisections, 0)
        if not (isinstance(self.growth, float | int) and self.growth > 1.0):
            raise ParameterError(f"growth must be a number > 1, got {self.growth!r}")
        check_positive("min_scale", self.min_scale)
        if self.min_scale > 1.0:
            raise ParameterError(f"min_scale must be <= 1, got {self.min_scale!r}")


class Driven(NamedTuple):
    """Controls from :func:`drive`: ``states`` (m + 1, 3), ``controls`` (m, 2) rad/s,
    ``durations`` (m,) s; ``duration`` their sum."""

    states: np.ndarray
    controls: np.ndarray
    durations: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.durations.sum())


def _scale_range(ul: float, ur: float, rover: Rover) -> tuple[float, float]:
    """Scales k with every wheel ``k omega_max u`` inside [omega_min, omega_max]."""
    lo, hi = 0.0, 1.0
    w, wmin = rover.omega_max, rover.omega_min
    for u in (ul, ur):
        if u > 0.0:
            hi = min(hi, w / (w * u))
            lo = max(lo, wmin / (w * u)) if wmin > 0.0 else lo
        elif u < 0.0:
            hi = min(hi, wmin / (w * u)) if wmin < 0.0 else 0.0
        elif wmin > 0.0:  # a stopped wheel is below the bounds
            hi = 0.0
    return lo, hi


def speed_cap_lookup(top_safe_speed: np.ndarray, origin: Sequence[float], cell_size: float) -> SpeedCap:
    """``cap(x, y, heading)``: the risk map's top safe speed in the cell under (x, y), m/s, whatever
    the heading (the best heading's: an upper bound for every other; 0 off the raster and where
    there is no ground), O(1) per call.

    Parameters
    ----------
    top_safe_speed : (ny, nx) array, m/s
        :attr:`ompl_slip.safety.riskmap.RiskMap.top_safe_speed` (NaN where there is no ground).
    origin : (x0, y0), m
        Lower-left corner of the raster.
    cell_size : float, m
    """
    top = np.nan_to_num(np.asarray(top_safe_speed, dtype=float), nan=0.0)
    ny, nx = top.shape
    flat = top.reshape(-1).tolist()
    x0, y0 = float(origin[0]), float(origin[1])
    inv = 1.0 / float(cell_size)
    nxf, nyf = float(nx), float(ny)

    def cap(x: float, y: float, heading: float = 0.0) -> float:
        u = (x - x0) * inv
        v = (y - y0) * inv
        if 0.0 <= u < nxf and 0.0 <= v < nyf:
            return flat[int(v) * nx + int(u)]
        return 0.0

    return cap


def drive(start: Sequence[float], pieces: Sequence[tuple[float, float, float]], *, rover: Rover,
          step_size: float, step: StepCheck, cap: SpeedCap,
          settings: DriveSettings = DriveSettings(), limit: float = math.inf) -> Driven | None:
    """Drive ``pieces`` from ``start`` at the largest speed the step check accepts, step by step.

    Each sub-step lasts ``step_size`` (the last of a piece less) at wheel speeds
    ``k omega_max (u_l, u_r)``: k starts at the largest scale the wheel bounds and ``cap`` allow
    (the cap bounds the forward speed ``k omega_max r |u_l + u_r| / 2``), or at most
    ``settings.growth`` times the previous sub-step's scale on the same piece (consecutive steps
    see nearly the same ground: this saves most refused guesses); if ``step`` refuses it, the
    bracket [0, k] is bisected ``settings.bisections`` times keeping the largest accepted scale.

    Parameters
    ----------
    start : (x, y, yaw), m, m, rad
    pieces : sequence of (u_l, u_r, tau)
        From :func:`steer` (or a control's direction and full-speed duration).
    rover : Rover
    step_size : float, s
        Longest sub-step (the checker's propagation step).
    step : callable
        ``step(x, y, yaw, omega_l, omega_r, duration) -> end pose or None`` (refused).
    cap : callable
        ``cap(x, y, heading) -> m/s`` (:func:`heading_speed_cap`, :func:`speed_cap_lookup`).
    settings : DriveSettings
    limit : float, s
        Give up (None) as soon as the duration exceeds this (a shortcut that cannot win).

    Returns
    -------
    Driven or None
        None when some sub-step is refused down to ``settings.min_scale``, or over ``limit``.
    """
    x, y, yaw = (float(v) for v in as_radians(start))   # a Pose in degrees (a scenario's) converted
    states = [(x, y, yaw)]
    controls: list[tuple[float, float]] = []
    durations: list[float] = []
    w = rover.omega_max
    v_unit = 0.5 * rover.wheel_radius * w
    min_scale = settings.min_scale
    n_bis = settings.bisections
    growth = settings.growth
    total = 0.0
    for ul, ur, tau in pieces:
        if tau <= 0.0:
            continue
        k_lo, k_hi = _scale_range(ul, ur, rover)
        if k_hi <= 0.0 or k_hi < k_lo:
            return None
        mean = abs(ul + ur) * v_unit                       # forward speed at scale 1, m/s
        back = math.pi if ul + ur < 0.0 else 0.0           # direction of travel vs the body's yaw
        left = tau                                          # full-scale seconds still to drive
        k_prev = math.inf
        while left > 1e-12:
            k = k_hi
            if mean > 0.0:
                k = min(k, cap(x, y, yaw + back) / mean)
            if k < k_lo or k < min_scale:
                return None
            k = min(k, growth * k_prev)
            h = min(step_size, left / k)
            end = step(x, y, yaw, k * w * ul, k * w * ur, h)
            if end is None:
                good, good_end, lo, hi = 0.0, None, 0.0, k
                for _ in range(n_bis):
                    mid = 0.5 * (lo + hi)
                    if mid < min_scale or mid < k_lo:
                        lo = mid
                        continue
                    hm = min(step_size, left / mid)
                    e = step(x, y, yaw, mid * w * ul, mid * w * ur, hm)
                    if e is None:
                        hi = mid
                    else:
                        lo, good, good_end = mid, mid, e
                if good_end is None:
                    return None
                k, end = good, good_end
                h = min(step_size, left / k)
            controls.append((k * w * ul, k * w * ur))
            durations.append(h)
            total += h
            if total > limit:
                return None
            k_prev = k
            left -= k * h
            x, y, yaw = end
            states.append(end)
    return Driven(np.array(states, dtype=float).reshape(-1, 3), np.array(controls, dtype=float).reshape(-1, 2),
                  np.array(durations, dtype=float))


def heading_speed_cap(terrain: Terrain, rover: Rover, slip_model: SlipModel, risk: RiskModel, *,
                      n_psi: int = 64, n_speeds: int = 64,
                      slope_resolution: float = math.radians(0.01)) -> SpeedCap:
    """``cap(x, y, heading)``: the safe speed in the cell under (x, y) for one direction of travel.

    For each cell's slope and the heading ψ from its fall line, the largest safe speed follows
    from the risk map's exact safe-heading bands (:func:`ompl_slip.safety.riskmap.safe_psi_intervals`)
    on a grid of ``n_speeds`` speeds in (0, max_speed]: the value is the first grid speed at which
    ψ is unsafe (so at most one grid step above the true limit, never below it), the larger of
    the two ends of each of ``n_psi`` bins of ψ in [0, π/2] per branch (climbing, descending).
    Slopes are rounded down to ``slope_resolution`` (a gentler slope allows more: the cap stays an
    upper bound) so the table has at most 20° / 0.01° = 2000 rows whatever the raster's size.
    O(1) per call; 0 off the raster, where there is no ground and outside the model's domain.

    Parameters
    ----------
    terrain : Terrain
    rover : Rover
    slip_model : SlipModel
    risk : RiskModel
    n_psi, n_speeds : int
        Grid sizes (>= 1).
    slope_resolution : float, rad

    Returns
    -------
    callable
        ``cap(x, y, heading)`` in m/s (x, y in m, heading the direction of travel in rad); its
        attribute ``cap.many(x, y, heading)`` is the same lookup over arrays (broadcast).
    """
    n_psi = check_int_at_least("n_psi", n_psi, 1)
    n_speeds = check_int_at_least("n_speeds", n_speeds, 1)
    slope_resolution = check_positive("slope_resolution", slope_resolution, "rad")
    limits = risk_limits(slip_model, risk)
    ground = terrain.mask
    gm = np.where(ground, terrain.slope_magnitude, np.inf)
    in_domain = ground & (gm <= slip_model.max_slope)
    q = np.floor(np.where(in_domain, gm, 0.0) / slope_resolution).astype(np.int64)
    levels, inverse = np.unique(q[in_domain], return_inverse=True)
    A, B = slip_amplitudes(levels * slope_resolution, slip_model.a, slip_model.b, rover.mass / slip_model.reference_mass)
    v_max = rover.max_speed
    r = rover.wheel_radius
    edges = np.linspace(0.0, 0.5 * math.pi, n_psi + 1)
    ceiling = np.full((levels.size, 2, n_psi + 1), v_max)
    found = np.zeros(ceiling.shape, dtype=bool)
    for k in range(1, n_speeds + 1):
        v = v_max * k / n_speeds
        band = safe_psi_intervals(A, B, v / r, limits)                  # (n, 2, 2), NaN: none
        with np.errstate(invalid="ignore"):
            safe = (edges >= band[..., 0:1]) & (edges <= band[..., 1:2])
        first = ~safe & ~found
        ceiling[first] = v
        found |= ~safe
    bins = np.maximum(ceiling[..., :-1], ceiling[..., 1:]).reshape(-1).tolist()
    index = np.full(terrain.shape, -1, dtype=np.int64)
    index[in_domain] = inverse
    idx = index.reshape(-1).tolist()
    az_arr = np.where(in_domain, terrain.uphill_azimuth, 0.0).reshape(-1)
    az = az_arr.tolist()
    ny, nx = terrain.shape
    x0, y0 = (float(v) for v in terrain.origin)
    inv = 1.0 / float(terrain.cell_size)
    nxf, nyf = float(nx), float(ny)
    half_pi, pi, two_pi = 0.5 * math.pi, math.pi, 2.0 * math.pi
    per_bin = n_psi / half_pi
    last = n_psi - 1
    row = 2 * n_psi

    def cap(x: float, y: float, heading: float = 0.0) -> float:
        u = (x - x0) * inv
        v = (y - y0) * inv
        if not (0.0 <= u < nxf and 0.0 <= v < nyf):
            return 0.0
        k = int(v) * nx + int(u)
        s = idx[k]
        if s < 0:
            return 0.0
        d = abs((heading - az[k] + pi) % two_pi - pi)
        if d <= half_pi:
            base = s * row
        else:
            base = s * row + n_psi
            d = pi - d
        b = int(d * per_bin)
        return bins[base + (b if b < last else last)]

    table = np.asarray(bins + [0.0])                     # the last entry: no ground, 0 m/s
    index_arr = np.append(index.reshape(-1), -1)

    def many(x, y, heading):
        u = (np.asarray(x, float) - x0) * inv
        v = (np.asarray(y, float) - y0) * inv
        on = (u >= 0.0) & (u < nxf) & (v >= 0.0) & (v < nyf)
        k = np.where(on, np.floor(np.where(on, v, 0.0)).astype(np.int64) * nx
                     + np.floor(np.where(on, u, 0.0)).astype(np.int64), nx * ny)
        s = index_arr[k]
        d = np.abs((np.asarray(heading, float) - az_arr[np.minimum(k, nx * ny - 1)] + pi) % two_pi - pi)
        down = d > half_pi
        d = np.where(down, pi - d, d)
        b = np.minimum((d * per_bin).astype(np.int64), last)
        return np.where(s >= 0, table[np.where(s >= 0, s * row + down * n_psi + b, -1)], 0.0)

    cap.many = many
    return cap


def connect(q0: Sequence[float], q1: Sequence[float], *, rover: Rover, step_size: float, step: StepCheck,
            cap: SpeedCap, settings: DriveSettings = DriveSettings(), candidates: int = 2,
            limit: float = math.inf, aims: int = 1, reach: float = 0.05) -> Driven | None:
    """The quickest of the first ``candidates`` paths of :func:`steer`, each driven by :func:`drive`.

    Parameters
    ----------
    q0, q1 : (x, y, yaw), m, m, rad
    rover, step_size, step, cap, settings, limit
        As :func:`drive` (``limit`` tightens to the best duration found so far).
    candidates : int
        How many steering candidates (quickest on flat ground first) to drive.
    aims : int
        Steering attempts towards ``q1`` (>= 1). With the ideal motion (Eq. 14) the driven path
        ends at ``q1`` and one is enough. With slip-aware propagation the step check's arcs
        shorten and drift with the slip, which grows with the speed the drive chooses, so the
        path ends short of ``q1``: each further aim moves the target (x, y) by what the last
        end missed by (the yaw is the wheels' alone, slip does not change it), and with
        ``aims > 1`` only paths ending within ``reach`` of ``q1`` count.
    reach : float, m
        How close a re-aimed path must end to ``q1`` (used when ``aims > 1``).

    Returns
    -------
    Driven or None
        None when no candidate is accepted within ``limit`` (and, re-aiming, within ``reach``).
    """
    best = None
    for word, pieces in enumerate(steer(q0, q1, rover)[:candidates]):
        d = drive(q0, pieces, rover=rover, step_size=step_size, step=step, cap=cap, settings=settings,
                  limit=limit if best is None else min(limit, best.duration))
        if d is not None and aims > 1:
            d = _reaim(q0, q1, d, word, rover=rover, step_size=step_size, step=step, cap=cap, settings=settings,
                       limit=limit if best is None else min(limit, best.duration), aims=aims, reach=reach)
        if d is not None and (best is None or d.duration < best.duration):
            best = d
    return best


def _reaim(q0: Sequence[float], q1: Sequence[float], first: Driven, word: int, *, rover: Rover, step_size: float,
           step: StepCheck, cap: SpeedCap, settings: DriveSettings, limit: float, aims: int,
           reach: float) -> Driven | None:
    """``first`` (driven towards ``q1``) or a re-aimed drive ending within ``reach`` of ``q1``
    (:func:`connect`'s ``aims``): the ``word``-th quickest path towards the moved target each time."""
    d, target = first, (float(q1[0]), float(q1[1]), float(q1[2]))
    for _ in range(aims - 1):
        ex, ey = q1[0] - d.states[-1, 0], q1[1] - d.states[-1, 1]
        if math.hypot(ex, ey) <= reach:
            return d
        target = (target[0] + float(ex), target[1] + float(ey), target[2])
        words = steer(q0, target, rover)
        if not words:
            return None
        d = drive(q0, words[min(word, len(words) - 1)], rover=rover, step_size=step_size, step=step, cap=cap,
                  settings=settings, limit=limit)
        if d is None:
            return None
    ok = math.hypot(q1[0] - d.states[-1, 0], q1[1] - d.states[-1, 1]) <= reach
    return d if ok else None


def estimate_duration(q0: Sequence[float], pieces: Sequence[tuple[float, float, float]], *, rover: Rover,
                      cap: SpeedCap, spacing: float = 0.1) -> float:
    """Seconds to drive ``pieces`` from ``q0`` at the speed cap, without the step check.

    Each piece is sampled every ``spacing`` m (or ``spacing`` / (d/2) rad when turning on the
    spot); between samples the rover goes at ``min(cap(x, y, heading), wheel limit)``, where the
    wheel limit is the piece's forward speed at full wheel scale. A cost for optimising planners:
    cheap, and close to :func:`drive`'s duration wherever the step check accepts the cap.

    Returns
    -------
    float, s
        inf when the cap is 0 somewhere on the way.
    """
    x, y, yaw = float(q0[0]), float(q0[1]), float(q0[2])
    w = rover.omega_max
    v_unit = 0.5 * rover.wheel_radius * w
    total = 0.0
    for ul, ur, tau in pieces:
        if tau <= 0.0:
            continue
        v1, rate = rover.velocity(w * ul, w * ur)
        mean = abs(ul + ur) * v_unit
        length = abs(v1) * tau if mean > 0.0 else abs(rate) * tau * 0.5 * rover.track
        n = max(1, math.ceil(length / spacing))
        h = tau / n
        back = math.pi if ul + ur < 0.0 else 0.0
        for i in range(n):
            dx, dy = arc_displacement(yaw, float(v1), 0.0, float(rate), 0.5 * h)    # the middle
            if mean > 0.0:
                c = cap(x + dx, y + dy, yaw + 0.5 * rate * h + back)
                if c <= 0.0:
                    return math.inf
                total += h * max(1.0, mean / c)
            else:
                total += h
            dx, dy = arc_displacement(yaw, float(v1), 0.0, float(rate), h)
            x, y, yaw = x + dx, y + dy, yaw + rate * h
    return total
