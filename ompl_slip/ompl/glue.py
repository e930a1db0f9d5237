"""OMPL glue: the slip-risk StateValidityChecker and the rover's StatePropagator.

Only the :mod:`ompl_slip.ompl` subpackage imports :mod:`ompl`; the models, terrain and risk
tables it wraps know nothing of OMPL.

State representation: plain SE2, with the control recorded beside it
--------------------------------------------------------------------
Algorithm 1 checks each new state *with the control that produced it* (risk depends on the
wheel speed). The state space is OMPL's own ``SE2StateSpace`` and the control that produced a
state travels beside it: the propagator records, keyed by the exact ``(x, y, yaw)`` it wrote,
the step's control and its motion summary; the checker looks its state up by the same key.
The key is a pure function of the state's values, so the lookup is exact whatever order the
planner propagates and checks in (nothing like a global "last control"), and copies of a state
carry the same key. We chose this over a compound ``SE2 x R^2`` state because:

- every control planner works unchanged on plain SE2: nearest neighbours use exactly SE2's
  distance, KPIECE1 and EST get SE2's default (x, y) projection, Syclop decomposes (x, y), and
  nothing has to be weighted to zero;
- a compound state costs ~0.4 us per component access through the Python bindings (measured:
  a trivial checker and propagator inside RRT ran at 172,000 checks/s on ``SE2 x R^2`` against
  290,000 on SE2), which would have consumed most of the time budget of a check.

A propagator the checker did not write records its steps through
:meth:`SlipRiskValidityChecker.record_step` (``checker.wrap`` does it for a user's propagator),
and start states are registered (:meth:`~SlipRiskValidityChecker.register`; :func:`ompl_slip.plan`
registers its start as standing still). A state that none of these produced is handled by the
``unrecorded`` option: in a control setup (``oc.SpaceInformation``) the default ``"error"``
raises :class:`~ompl_slip.errors.UnrecordedStateError` (the checker cannot know the speed the
state is reached with, and guessing it can accept unsafe motions); with ``"nominal"`` (the
default for a geometric ``SpaceInformation``, where no control exists) the state is checked at
``nominal_speed`` moving forward (``direction="both"``: the worse of forward and backward, for
Reeds-Shepp). A geometric path is then safe only if it is driven at that speed.

The step size is read from the control ``SpaceInformation`` when the checker is built, so set
``si.setPropagationStepSize`` first (or pass ``step_size=``); a step size of 0 (not set yet)
is refused with a message saying so.

Soundness over a whole step
---------------------------
A propagation step is accepted only if the risk bound of
:func:`ompl_slip.risk_table.step_bound` is below 1: it covers every point of the step, the
cells it crosses, the headings it sweeps and its first instant (the old pose with the new
control), not only its end state. The propagation step must therefore be short enough that one
step cannot leave the end cell's neighbourhood: the checker is built for a step size and the
propagator refuses longer steps.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import control as oc

from ompl_slip.errors import ParameterError, PlanningError, UnrecordedStateError, unknown_name
from ompl_slip.risk import RiskModel
from ompl_slip.problem import DEFAULT_STEP_SIZE
from ompl_slip.risk_table import RiskTable, build_risk_table, neighbourhood_radius
from ompl_slip.rover import Rover
from ompl_slip.slip_model import SlipModel
from ompl_slip.terrain import Terrain
from ompl_slip.tolerances import TOL
from ompl_slip.trajectory import MOTION_MODELS as PROPAGATORS
from ompl_slip.validation import check_positive

try:  # the optional compiled hot path (built at install time when a C compiler is present)
    from ompl_slip import _fastcheck
except ImportError:  # pragma: no cover - exercised on machines without a compiler
    _fastcheck = None


DIRECTIONS = ("forward", "both")
#: What :meth:`SlipRiskValidityChecker.isValid` does with a state no recorded step produced.
UNRECORDED = ("error", "nominal")

_TWO_PI = 2.0 * math.pi
_PI = math.pi
#: Default number of step records the checker keeps (``record_capacity``): the newest steps,
#: oldest pushed out first. A state is checked with its record as long as fewer than this many
#: other steps were recorded since; OMPL's benchmark checks a whole interpolated path (one
#: record per 0.25 s step) after planning, so this covers paths of several hours.
RECORD_CAPACITY = 65_536
_OFF = (math.inf, math.inf, math.inf, math.inf)


def _se2_bounds(space: Any) -> tuple[float, float, float, float]:
    if not isinstance(space, ob.SE2StateSpace):
        raise ParameterError(
            f"SlipRiskValidityChecker needs an SE2-based state space (SE2StateSpace, DubinsStateSpace, "
            f"ReedsSheppStateSpace), got {type(space).__name__}"
        )
    b = space.getBounds()
    return b.low[0], b.low[1], b.high[0], b.high[1]


class SlipRiskValidityChecker(ob.StateValidityChecker):
    """OMPL state validity checker for the slip-risk constraint of the paper (Algorithm 1).

    A state is valid when it is inside the state space's bounds, on the terrain, on a slope in
    the slip model's domain, and rho(R_s) < 1 and rho(R_beta) < 1 (Eqs. 11-13) for the
    control that produced it, over the whole propagation step that led to it (module
    docstring).

    Parameters
    ----------
    si : ompl.control.SpaceInformation or ompl.base.SpaceInformation
        On an SE2-based state space (SE2, Dubins, Reeds-Shepp).
    terrain : Terrain
    rover : Rover, optional
        Default: the paper's rover, 50 kg.
    slip_model : SlipModel, optional
        Default: Table 2.
    risk : RiskModel, optional
        Default: Table 3 with alpha = 0.7.
    step_size : float, s, optional
        Longest propagation step the checker must cover. Default: the control space
        information's propagation step size (set it with ``si.setPropagationStepSize`` before
        building the checker), or :data:`DEFAULT_STEP_SIZE` for a geometric one.
    nominal_speed : float, m/s, optional
        Speed at which states without a recorded control are checked (``unrecorded="nominal"``).
        Default: the rover's top speed (conservative).
    unrecorded : {"error", "nominal"}, optional
        A state that no recorded step produced and that is not a registered start: ``"error"``
        raises :class:`~ompl_slip.errors.UnrecordedStateError` (naming ``checker.wrap`` and
        this option), ``"nominal"`` checks it at ``nominal_speed``. Default: ``"error"`` on an
        ``oc.SpaceInformation`` (a control setup, where the real control exists and must be
        recorded), ``"nominal"`` on a geometric one (no control: the nominal speed is the
        speed the path must be driven at).
    direction : {"forward", "both"}
        Direction of travel assumed for such states. Default "forward"; "both" for
        Reeds-Shepp spaces.
    propagator : {"ideal", "slip"}
        Motion model of :meth:`propagate` (see :mod:`ompl_slip.rover`).
    record_capacity : int, optional
        Step records kept, newest first (default :data:`RECORD_CAPACITY`); a state checked
        after more than this many later steps were recorded counts as unrecorded.
    compiled : bool, optional
        Use the compiled hot path (:mod:`ompl_slip._fastcheck`, same arithmetic) for
        :meth:`isValid` and :meth:`propagate`. Default: when it was built at install time.
        ``True`` raises if it is not available; ``False`` forces the pure-Python closures.
    """

    def __init__(self, si: Any, terrain: Terrain, rover: Rover | None = None,
                 slip_model: SlipModel | None = None, risk: RiskModel | None = None, *,
                 step_size: float | None = None, nominal_speed: float | None = None,
                 direction: str | None = None, propagator: str = "ideal", compiled: bool | None = None,
                 unrecorded: str | None = None, record_capacity: int = RECORD_CAPACITY) -> None:
        super().__init__(si)
        if not isinstance(terrain, Terrain):
            raise ParameterError(f"terrain must be an ompl_slip.Terrain, got {type(terrain).__name__}")
        self.terrain = terrain
        self.rover = rover if rover is not None else Rover()
        self.slip_model = slip_model if slip_model is not None else SlipModel()
        self.risk_model = risk if risk is not None else RiskModel()
        space = si.getStateSpace()
        self.bounds = _se2_bounds(space)
        if direction is None:
            direction = "both" if isinstance(space, ob.ReedsSheppStateSpace) else "forward"
        if direction not in DIRECTIONS:
            raise unknown_name("direction", direction, DIRECTIONS)
        self.direction = direction
        if propagator not in PROPAGATORS:
            raise unknown_name("propagator", propagator, PROPAGATORS)
        self.propagator_mode = propagator
        if unrecorded is None:
            unrecorded = "error" if isinstance(si, oc.SpaceInformation) else "nominal"
        if unrecorded not in UNRECORDED:
            raise unknown_name("unrecorded", unrecorded, UNRECORDED)
        self._unrecorded = unrecorded
        if isinstance(record_capacity, bool) or not isinstance(record_capacity, int) or not 1 <= record_capacity <= 2**28:
            raise ParameterError(f"record_capacity must be an integer in [1, 2**28], got {record_capacity!r}")
        self.record_capacity = record_capacity
        if step_size is None:
            get = getattr(si, "getPropagationStepSize", None)
            step_size = get() if get is not None else DEFAULT_STEP_SIZE
            if not step_size > 0.0:
                raise ParameterError(
                    f"step_size: the SpaceInformation's propagation step size is {step_size:g} s (not set "
                    f"yet); call si.setPropagationStepSize(...) before building SlipRiskValidityChecker, "
                    f"or pass step_size="
                )
        self.step_size = check_positive("step_size", step_size, "s")
        self.nominal_speed = (self.rover.max_speed if nominal_speed is None
                              else check_positive("nominal_speed", nominal_speed, "m/s"))
        if self.rover.max_yaw_rate * self.step_size >= math.pi:
            raise ParameterError(
                f"step_size {self.step_size:g} s lets the rover turn half a circle in one step "
                f"(max yaw rate {self.rover.max_yaw_rate:.3g} rad/s); use a shorter step"
            )
        self.table = self._build_table()
        if compiled is None:
            compiled = _fastcheck is not None
        elif compiled and _fastcheck is None:
            raise ParameterError("compiled=True: the compiled hot path ompl_slip._fastcheck was not built "
                                 "(reinstall with a C compiler available)")
        self.compiled = bool(compiled)
        hot = _compiled_callbacks(self) if self.compiled else _callbacks(self)
        self.isValid, self.propagate, self.step_risks, self.record_of, self._pin, self._push, self._refuse = hot
        self._record_step = _record_step(self, self._push)
        self._target_samplers: list = []
        if isinstance(si, oc.SpaceInformation):
            si.setValidStateSamplerAllocator(_target_sampler_allocator(self._target_samplers))

    @property
    def unrecorded(self) -> str:
        """``"error"`` or ``"nominal"``: what isValid does with a state no recorded step produced.

        Settable: OMPL's benchmark prints the space's properties (the probability of a valid
        state, from uniform samples without a control) before planning starts; it may run with
        ``"nominal"`` and switch to ``"error"`` before the first planner runs.
        """
        return self._unrecorded

    @unrecorded.setter
    def unrecorded(self, mode: str) -> None:
        if mode not in UNRECORDED:
            raise unknown_name("unrecorded", mode, UNRECORDED)
        self._unrecorded = mode
        self._refuse(_unrecorded_error if mode == "error" else None)

    # ------------------------------------------------------------------ construction
    def max_step_length(self) -> float:
        """Longest distance (m) one propagation step can move the rover.

        Ideal propagation: top speed x step. Slip-aware: a step from a safe pose has
        |s| < s_th_low and |beta| < beta_th, so its speed is at most v (1 + s_th_low) /
        cos(beta_th) (a step from an unsafe pose is rejected whatever it reaches).
        """
        length = self.rover.max_speed * self.step_size
        if self.propagator_mode == "slip":
            r = self.risk_model
            length *= (1.0 + r.s_th_low) / math.cos(min(r.beta_th, 0.5 * math.pi - 1e-6))
        return length

    def _build_table(self) -> RiskTable:
        t, m, r = self.terrain, self.slip_model, self.risk_model
        radius = neighbourhood_radius(self.max_step_length(), t.cell_size)
        return build_risk_table(
            t.slope_magnitude, t.uphill_azimuth, t.mask, t.origin, t.cell_size,
            a=m.a, b=m.b, k_m=self.rover.mass / m.reference_mass, max_slope=m.max_slope,
            s_th_up=r.s_th_up, s_th_low=r.s_th_low, beta_th=r.beta_th,
            bias_s=r.slip_ratio_bias, bias_beta=r.slip_angle_bias, radius=radius,
        )

    # ------------------------------------------------------------------ records
    def register(self, x: float, y: float, yaw: float, omega_l: float = 0.0, omega_r: float = 0.0) -> None:
        """Record that the state (x, y, yaw) is reached with wheel speeds (omega_l, omega_r).

        :func:`ompl_slip.plan` registers its start state as standing still. The record is
        kept for the checker's lifetime.
        """
        r = self.rover
        v = 0.5 * r.wheel_radius * (omega_l + omega_r)
        ts, tb = self.table.speed_factors(r.slip_omega(omega_l, omega_r))
        sign = 1.0 if v >= 0.0 else -1.0
        c, s = sign * math.cos(yaw), sign * math.sin(yaw)
        self._pin(x, y, yaw, (omega_l, omega_r, ts, tb, c, s, 0.0, 0.0, -math.inf, -math.inf))

    def record_step(self, start: Any, omega_l: float, omega_r: float, duration: float, result: Any) -> None:
        """Record the step from SE2 state ``start`` to SE2 state ``result``, exactly as
        :meth:`propagate` records its own, so that ``isValid(result)`` checks that step.

        For a propagator the checker did not write (``checker.wrap`` calls this after the
        user's propagator). The step is taken to be driven with the wheel speeds
        ``(omega_l, omega_r)`` (rad/s) for ``duration`` s (at most ``step_size``), so the risk
        bound covers the start pose with the new control, the heading swept by that control
        and the cells around ``result``.
        """
        self._record_step(start, omega_l, omega_r, duration, result)

    def free_fraction(self, nx: int, ny: int) -> "np.ndarray":
        """Fraction of each cell of an ``nx`` x ``ny`` grid over the bounds that is traversable.

        A raster cell counts when its table entry exists (ground, and a neighbourhood inside
        the slip model's domain); returned as an (nx, ny) array indexed [ix, iy], Syclop's
        free-volume estimate for its regions.
        """
        t = self.table
        ok = np.array([e is not None for e in t.entries], dtype=float).reshape(t.ny, t.nx)
        xmin, ymin, xmax, ymax = self.bounds
        cx = t.x0 + (np.arange(t.nx) + 0.5) / t.inv_cell
        cy = t.y0 + (np.arange(t.ny) + 0.5) / t.inv_cell
        ix = np.floor((cx - xmin) / (xmax - xmin) * nx).astype(int)
        iy = np.floor((cy - ymin) / (ymax - ymin) * ny).astype(int)
        inside_x = (ix >= 0) & (ix < nx)
        inside_y = (iy >= 0) & (iy < ny)
        total = np.zeros((nx, ny))
        count = np.zeros((nx, ny))
        jj, ii = np.meshgrid(np.flatnonzero(inside_x), np.flatnonzero(inside_y))
        np.add.at(total, (ix[jj], iy[ii]), ok[ii, jj])
        np.add.at(count, (ix[jj], iy[ii]), 1.0)
        return np.divide(total, count, out=np.zeros_like(total), where=count > 0)

    # ------------------------------------------------------------------ callbacks
    # isValid, propagate and step_risks are closures made by _callbacks() and bound per
    # instance in __init__ (the OMPL trampoline finds instance attributes first): they read
    # their constants from closure cells instead of attribute lookups, which halves the cost
    # of a check. The methods below document them and serve before __init__ has run.

    def isValid(self, state: Any) -> bool:  # noqa: N802 (OMPL's name)
        """True when the state is safe (see the class docstring). Returns a Python bool."""
        raise NotImplementedError  # replaced per instance in __init__

    def propagate(self, start: Any, control: Any, duration: float, result: Any) -> None:
        """The rover's StatePropagator: pass ``checker.propagate`` to ``setStatePropagator``.

        Integrates Eq. 14 exactly over the step (closed-form arc; slip-aware when the checker
        was built with ``propagator="slip"``), wraps the yaw to [-pi, pi) like OMPL's SO2, and
        records the step for :meth:`isValid`.
        """
        raise NotImplementedError  # replaced per instance in __init__

    def record_of(self, x: float, y: float, yaw: float) -> tuple | None:
        """The step record of the state (x, y, yaw) without consuming it, or None.

        ``(omega_l, omega_r, tanh(a3 w), tanh(b3 w), cos, sin of the travel heading at the end,
        1 - cos(h), h, rho_s and rho_beta at the step's start)`` with h half the swept heading;
        the start risks are -inf for a registered pose.
        """
        raise NotImplementedError  # replaced per instance in __init__

    def step_risks(self, x: float, y: float, yaw: float, record: tuple | None = None) -> tuple:
        """Risks for the state (x, y, yaw): ``(bound_s, bound_beta, rho_s, rho_beta)``.

        ``rho_*`` are the exact risks (Eq. 13) at the pose; ``bound_*`` bound them over the
        whole step that reached it when a step record (from the propagator or
        :meth:`register`) is given. Without a record the pose is evaluated at the nominal
        speed and the bounds equal the exact risks. All four are inf off the terrain, outside
        the bounds or the slip model's domain.
        """
        raise NotImplementedError  # replaced per instance in __init__

    def clearance(self, state: Any) -> float:
        """Margin ``1 - max(bound_s, bound_beta)``: positive when valid, -inf off the terrain.

        A state without a record follows the ``unrecorded`` option, like :meth:`isValid`."""
        x, y, yaw = state.getX(), state.getY(), state.getYaw()
        rec = self.record_of(x, y, yaw)
        if rec is None and self.unrecorded == "error":
            _unrecorded_error(x, y, yaw)
        bs, bb, _, _ = self.step_risks(x, y, yaw, rec)
        return 1.0 - max(bs, bb)

    def wrap(self, propagate: Any, control: Any = "wheels") -> Any:
        """Your ``propagate(start, control, duration, result)``, recording each step for this checker.

        ``ss.setStatePropagator(checker.wrap(propagate, control="unicycle"))``; ``control`` is
        ``"wheels"``, ``"unicycle"`` (v, omega) or a callable ``control -> (v, omega)``. See
        :func:`ompl_slip.ompl.embedding.wrap`.
        """
        from ompl_slip.ompl.embedding import wrap

        return wrap(self, propagate, control)


def _callbacks(chk: SlipRiskValidityChecker):
    """Build the per-instance hot paths of ``chk``: (is_valid, propagate, step_risks)."""
    t = chk.table
    kern = t.kernels
    slip, risk, bound = kern.slip, kern.risk, kern.bound
    entries, x0, y0, inv_cell, nx, ny = t.entries, t.x0, t.y0, t.inv_cell, t.nx, t.ny
    xmin, ymin, xmax, ymax = chk.bounds
    floor, cos, sin, tanh, tan, fmod = math.floor, math.cos, math.sin, math.tanh, math.tan, math.fmod
    inf = math.inf
    a3, b3 = t.a3, t.b3
    ts_nom, tb_nom = t.speed_factors(chk.nominal_speed / chk.rover.wheel_radius)
    both = chk.direction == "both"
    half_r = 0.5 * chk.rover.wheel_radius
    r_over_d = chk.rover.wheel_radius / chk.rover.track
    max_step = chk.step_size * (1.0 + 1e-9)
    slip_mode = chk.propagator_mode == "slip"
    straight = TOL.straight_arc
    zero = TOL.zero
    too_long = _too_long(chk.step_size)
    refuse = _unrecorded_error if chk.unrecorded == "error" else None
    pending: OrderedDict = OrderedDict()
    capacity = chk.record_capacity
    pinned: dict = {}
    memo = [None]  # exact risks at the last validated pose, with the control that reached it
    last_control = [None]

    def cell(x, y):
        if not (xmin <= x <= xmax and ymin <= y <= ymax):
            return None
        j = floor((x - x0) * inv_cell)
        i = floor((y - y0) * inv_cell)
        if 0 <= i < ny and 0 <= j < nx:
            return entries[i * nx + j]
        return None

    def step_risks(x, y, yaw, rec=None):
        e = cell(x, y)
        if e is None:
            return _OFF
        if rec is None:
            c = cos(yaw)
            s = sin(yaw)
            rs, rb, _ = risk(e, c, s, ts_nom, tb_nom)
            if both:
                rs2, rb2, _ = risk(e, -c, -s, ts_nom, tb_nom)
                rs = rs if rs > rs2 else rs2
                rb = rb if rb > rb2 else rb2
            return rs, rb, rs, rb
        ts = rec[2]
        tb = rec[3]
        rs, rb, cd = risk(e, rec[4], rec[5], ts, tb)
        if rec[8] == -inf:
            return rs, rb, rs, rb  # a registered pose: no step led to it
        bs, bb = bound(e, cd, rs, rb, rec[8], rec[9], ts, tb, rec[6], rec[7])
        return bs, bb, rs, rb

    a5, b5 = t.a5, t.b5
    inv_up, inv_low, inv_b, inv_s = t.inv_s_up, t.inv_s_low, t.inv_beta, t.inv_s_max
    bias_s, bias_b = t.bias_s, t.bias_beta
    sign_jump = 2.0 * abs(b5) * inv_b
    beta_floor = abs(b5) * inv_b + bias_b
    nxf, nyf = float(nx), float(ny)

    def is_valid(state):
        # the hot path: step_risks() and the kernels inlined (same arithmetic; tests compare)
        x = state.getX()
        y = state.getY()
        yaw = state.getYaw()
        key = (x, y, yaw)
        rec = pending.get(key)
        if rec is None:
            rec = pinned.get(key)
            if rec is None:
                if refuse:
                    refuse(x, y, yaw)
                bs, bb, _, _ = step_risks(x, y, yaw, None)
                return bs < 1.0 and bb < 1.0
        u = (x - x0) * inv_cell
        v = (y - y0) * inv_cell
        if not (0.0 <= u < nxf and 0.0 <= v < nyf and xmin <= x <= xmax and ymin <= y <= ymax):
            return False
        e = entries[int(v) * nx + int(u)]
        if e is None:
            return False
        wl, wr, ts, tb, c, s, curv, half, rs0, rb0 = rec
        A, B, ca, sa, dev_p, dev_q, sin_spread, flat_b = e
        cd = c * ca + s * sa
        sd = s * ca - c * sa
        if sd < 0.0:
            sd = -sd
        sv = A * cd * ts + a5
        bv = (B * sd if cd >= 0.0 else -B * sd) * tb + b5
        rs = (sv * inv_up if sv >= 0.0 else -sv * inv_low) + bias_s
        rb = (bv * inv_b if bv >= 0.0 else -bv * inv_b) + bias_b
        if rs0 != -inf:
            ds = ts * dev_p * inv_s
            db = tb * dev_q * inv_b
            if (cd if cd >= 0.0 else -cd) <= sin_spread + 2.0 * half:
                db += sign_jump
            rs0 += ds
            rb0 += db
            if (rs if rs > rs0 else rs0) + ds + ts * (A if A >= 0.0 else -A) * curv * inv_s >= 1.0:
                return False
            if (rb if rb > rb0 else rb0) + db + tb * (B if B >= 0.0 else -B) * curv * inv_b >= 1.0:
                return False
            if beta_floor + tb * flat_b * inv_b >= 1.0:
                return False
        elif rs >= 1.0 or rb >= 1.0:
            return False
        memo[0] = (x, y, yaw, wl, wr, rs, rb)
        return True

    def propagate(start, control, duration, result):
        xs = start.getX()
        ys = start.getY()
        th0 = start.getYaw()
        wl = control[0]
        wr = control[1]
        if duration > max_step or duration < -max_step:
            too_long(duration)
        lc = last_control[0]
        if lc is not None and lc[0] == wl and lc[1] == wr:
            v, w, ts, tb = lc[2], lc[3], lc[4], lc[5]
        else:
            v = half_r * (wl + wr)
            w = r_over_d * (wr - wl)
            om = 0.5 * (wl + wr)
            if om < 0.0:
                om = -om
            ts = tanh(a3 * om)
            tb = tanh(b3 * om)
            last_control[0] = (wl, wr, v, w, ts, tb)
        c0 = cos(th0)
        s0 = sin(th0)
        if v < 0.0:
            tc, tsn = -c0, -s0
        else:
            tc, tsn = c0, s0
        m = memo[0]
        if m is not None and m[0] == xs and m[1] == ys and m[2] == th0 and m[3] == wl and m[4] == wr:
            rs0 = m[5]
            rb0 = m[6]
            e0 = cell(xs, ys) if slip_mode else None
        else:
            e0 = cell(xs, ys)
            if e0 is None:
                rs0 = rb0 = inf
            else:
                rs0, rb0, _ = risk(e0, tc, tsn, ts, tb)
        vx = v
        vy = 0.0
        if slip_mode and e0 is not None:
            s_ratio, beta, _ = slip(e0, tc, tsn, ts, tb)
            side = s0 * e0[2] - c0 * e0[3]  # sin(body yaw - uphill azimuth): downhill is left if > 0
            vx = v * (1.0 - s_ratio)
            vy = vx * tan(beta)
            if vy < 0.0:
                vy = -vy
            if side < -zero:
                vy = -vy
            elif side <= zero:
                vy = 0.0
        dth = w * duration
        th1 = th0 + dth
        c1 = cos(th1)
        s1 = sin(th1)
        if -straight < dth < straight:
            c = c0 - 0.5 * dth * s0
            s = s0 + 0.5 * dth * c0
            x1 = xs + (vx * c - vy * s) * duration
            y1 = ys + (vx * s + vy * c) * duration
        else:
            k = 1.0 / w
            x1 = xs + (vx * (s1 - s0) + vy * (c1 - c0)) * k
            y1 = ys + (vx * (c0 - c1) + vy * (s1 - s0)) * k
        th1 = fmod(th1, _TWO_PI)
        if th1 < -_PI:
            th1 += _TWO_PI
        elif th1 >= _PI:
            th1 -= _TWO_PI
        result.setXY(x1, y1)
        result.setYaw(th1)
        half = 0.5 * dth if dth >= 0.0 else -0.5 * dth
        if v < 0.0:
            c1, s1 = -c1, -s1
        pending[(x1, y1, th1)] = (wl, wr, ts, tb, c1, s1, 1.0 - cos(half), half, rs0, rb0)
        if len(pending) > capacity:
            pending.popitem(last=False)

    def record_of(x, y, yaw):
        key = (x, y, yaw)
        rec = pending.get(key)
        return rec if rec is not None else pinned.get(key)

    def pin(x, y, yaw, rec):
        pinned[(x, y, yaw)] = rec

    def push(x, y, yaw, rec):
        pending[(x, y, yaw)] = rec
        if len(pending) > capacity:
            pending.popitem(last=False)

    def set_refuse(fn):
        nonlocal refuse
        refuse = fn

    return is_valid, propagate, step_risks, record_of, pin, push, set_refuse


class TargetSampler(ob.ValidStateSampler):
    """Uniform samples with no validity check, as the "valid" state sampler of a control setup.

    Control planners draw "valid" samples only as targets to steer towards (OMPL's control EST
    draws its target near a tree node with ``sampleUniformNear``); the tree holds only
    propagated states, each checked with its step. The checker cannot check a sample (no control
    reached it), so with ``unrecorded="error"`` it installs this sampler on the
    ``oc.SpaceInformation``: targets are drawn as they are, and isValid sees only states that
    recorded steps produced.
    """

    def __init__(self, si: Any) -> None:
        super().__init__(si)
        self._sampler = si.allocStateSampler()

    def sample(self, state: Any) -> bool:
        self._sampler.sampleUniform(state)
        return True

    def sampleNear(self, state: Any, near: Any, distance: float) -> bool:  # noqa: N802 (OMPL's name)
        self._sampler.sampleUniformNear(state, near, distance)
        return True


def _target_sampler_allocator(keep: list):
    def allocate(si: Any) -> TargetSampler:
        sampler = TargetSampler(si)
        keep.append(sampler)  # alive as long as the checker
        return sampler

    return allocate


def _unrecorded_error(x: float, y: float, yaw: float) -> None:
    raise UnrecordedStateError(
        f"SlipRiskValidityChecker.isValid: state ({x:.6g}, {y:.6g}, yaw {yaw:.6g}) was produced by no recorded "
        f"step, so the speed to check it at is unknown: wrap your propagator with checker.wrap(propagate, "
        f"control=...) (or call checker.record_step), register start states with checker.register(x, y, yaw), "
        f"or build the checker with unrecorded=\"nominal\" to check such states at nominal_speed"
    )


def _record_step(chk: SlipRiskValidityChecker, push):
    """``record_step(start, omega_l, omega_r, duration, result)``: the step record that
    :meth:`~SlipRiskValidityChecker.propagate` writes, for a step someone else propagated."""
    t, r = chk.table, chk.rover
    risk = t.kernels.risk
    half_r, r_over_d = 0.5 * r.wheel_radius, r.wheel_radius / r.track
    max_step = chk.step_size * (1.0 + 1e-9)
    too_long = _too_long(chk.step_size)
    xmin, ymin, xmax, ymax = chk.bounds

    def record_step(start, omega_l, omega_r, duration, result):
        wl, wr, duration = float(omega_l), float(omega_r), float(duration)
        if not (math.isfinite(wl) and math.isfinite(wr) and math.isfinite(duration)):
            raise ParameterError(f"record_step: wheel speeds and duration must be finite, got "
                                 f"({wl!r}, {wr!r}) rad/s for {duration!r} s")
        if duration > max_step or duration < -max_step:
            too_long(duration)
        xs, ys, th0 = start.getX(), start.getY(), start.getYaw()
        x1, y1, th1 = result.getX(), result.getY(), result.getYaw()
        v = half_r * (wl + wr)
        dth = r_over_d * (wr - wl) * duration
        ts, tb = t.speed_factors(abs(0.5 * (wl + wr)))
        sign = -1.0 if v < 0.0 else 1.0
        e0 = t.entry(xs, ys) if (xmin <= xs <= xmax and ymin <= ys <= ymax) else None
        if e0 is None:
            rs0 = rb0 = math.inf
        else:
            rs0, rb0, _ = risk(e0, sign * math.cos(th0), sign * math.sin(th0), ts, tb)
        half = abs(0.5 * dth)
        push(x1, y1, th1, (wl, wr, ts, tb, sign * math.cos(th1), sign * math.sin(th1), 1.0 - math.cos(half),
                           half, rs0, rb0))

    return record_step


def _too_long(step_size: float):
    """The error for a propagation step longer than the checker covers (holds no reference to
    the checker, so the compiled hot path holding it forms no reference cycle)."""
    def raise_error(duration: float) -> None:
        raise PlanningError(
            f"propagation step {duration:g} s is longer than the checker's step_size "
            f"{step_size:g} s; build SlipRiskValidityChecker with step_size >= the "
            f"SpaceInformation's propagation step"
        )

    return raise_error


def _compiled_callbacks(chk: SlipRiskValidityChecker):
    """The same hot paths from :mod:`ompl_slip._fastcheck` (the Python step_risks stays)."""
    t = chk.table
    py_step_risks = _callbacks(chk)[2]
    nvals = 8
    tab = np.zeros((t.ny * t.nx, nvals))
    ok = np.zeros(t.ny * t.nx, dtype=np.uint8)
    for k, e in enumerate(t.entries):
        if e is not None:
            tab[k] = e
            ok[k] = 1
    r = chk.rover
    ts_nom, tb_nom = t.speed_factors(chk.nominal_speed / r.wheel_radius)
    fast = _fastcheck.Fast(
        tab.tobytes(), ok.tobytes(), t.nx, t.ny,
        (t.x0, t.y0, t.inv_cell, *chk.bounds),
        (t.a3, t.a5, t.b3, t.b5, t.inv_s_up, t.inv_s_low, t.inv_beta, t.inv_s_max, t.bias_s, t.bias_beta),
        (ts_nom, tb_nom, chk.direction == "both", chk.propagator_mode == "slip", 0.5 * r.wheel_radius,
         r.wheel_radius / r.track, chk.step_size * (1.0 + 1e-9), TOL.straight_arc, TOL.zero),
        _too_long(chk.step_size), _unrecorded_error if chk.unrecorded == "error" else None, chk.record_capacity,
    )
    return (fast.is_valid, fast.propagate, py_step_risks, fast.record,
            lambda x, y, yaw, rec: fast.pin(x, y, yaw, rec), lambda x, y, yaw, rec: fast.push(x, y, yaw, rec),
            fast.set_on_unrecorded)
