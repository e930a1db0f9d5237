"""The checker: the slip-risk StateValidityChecker and the rover's StatePropagator.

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
Each step is checked over everything it crosses (:mod:`ompl_slip.safety.step_check`): every raster
cell meeting the bounding box of its arc, with every travel heading it sweeps and its control,
which includes its first instant (the old pose with the new control) and its end state (the
paper's check). The propagator computes the step's bound when it writes the state, the checker
looks it up. The step must be at most ``step_size`` long (the propagator refuses longer steps)
so that the check stays O(1).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import control as oc

from ompl_slip.errors import ParameterError, PlanningError, UnrecordedStateError, unknown_name
from ompl_slip.models.risk import RiskModel
from ompl_slip.planning.problem import DEFAULT_STEP_SIZE
from ompl_slip.safety.risk_table import RiskTable, terrain_risk_table
from ompl_slip.safety.uncertainty import InputUncertainty, as_uncertainty
from ompl_slip.motion.rover import Rover
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.safety.step_check import Model, StepRecord, hot_path, kernels
from ompl_slip.safety.step_check.hot_path import _fast
from ompl_slip.terrain.terrain import Terrain
from ompl_slip.tolerances import TOL
from ompl_slip.motion.trajectory import MOTION_MODELS as PROPAGATORS
from ompl_slip.validation import check_finite, check_positive

DIRECTIONS = ("forward", "both")
#: What :meth:`SlipRiskValidityChecker.isValid` does with a state no recorded step produced.
UNRECORDED = ("error", "nominal")
#: Default number of step records the checker keeps (``record_capacity``): the newest steps,
#: oldest pushed out first. A state is checked with its record as long as fewer than this many
#: other steps were recorded since; OMPL's benchmark checks a whole interpolated path (one
#: record per 0.25 s step) after planning, so this covers paths of several hours.
RECORD_CAPACITY = 65_536
#: Default ``record_margin`` (m): a propagator the checker did not write (``record_step``) may
#: integrate the control differently from the arcs the rover drives (an explicit Euler step
#: drifts 2-4 cm over a 20 m path); each such step's bound covers the cells within this margin.
RECORD_MARGIN = 0.05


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

    A state is valid when the step that produced it stays inside the state space's bounds, on
    the terrain, on slopes in the slip model's domain, and rho(R_s) < 1 and rho(R_beta) < 1
    (Eqs. 11-13) with its control at every point of it (module docstring).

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
    direction : {"forward", "both"}
        Direction of travel assumed for such states. Default "forward"; "both" for
        Reeds-Shepp spaces.
    propagator : {"ideal", "slip"}
        Motion model of :attr:`propagate` (see :mod:`ompl_slip.motion.rover`).
    compiled : bool, optional
        Use the compiled hot path (:mod:`ompl_slip.safety.step_check`, same arithmetic). Default: when
        it was built at install time. ``True`` raises if it is not available; ``False`` forces
        the Python reference.
    unrecorded : {"error", "nominal"}, optional
        A state that no recorded step produced and that is not a registered start: ``"error"``
        raises :class:`~ompl_slip.errors.UnrecordedStateError` (naming ``checker.wrap`` and
        this option), ``"nominal"`` checks it at ``nominal_speed``. Default: ``"error"`` on an
        ``oc.SpaceInformation`` (a control setup, where the real control exists and must be
        recorded), ``"nominal"`` on a geometric one (no control: the nominal speed is the
        speed the path must be driven at).
    record_capacity : int, optional
        Step records kept, newest first (default :data:`RECORD_CAPACITY`); a state checked
        after more than this many later steps were recorded counts as unrecorded.
    record_margin : float, m, optional
        How far the rover may really be from the states a propagator the checker did not write
        plans (:meth:`record_step`; default :data:`RECORD_MARGIN`): each such step is checked
        over every cell within this distance of its arc and result. 0 for an exact integrator.
    uncertainty : InputUncertainty, optional
        Declared errors of the slope, heading, mass and wheel speed (:mod:`ompl_slip.safety.uncertainty`):
        each cell's ground set is widened by the box and the risk's CVaR covers them. Default:
        exact inputs (the paper's check).
    """

    def __init__(self, si: Any, terrain: Terrain, rover: Rover | None = None,
                 slip_model: SlipModel | None = None, risk: RiskModel | None = None, *,
                 step_size: float | None = None, nominal_speed: float | None = None,
                 direction: str | None = None, propagator: str = "ideal", compiled: bool | None = None,
                 unrecorded: str | None = None, record_capacity: int = RECORD_CAPACITY,
                 record_margin: float = RECORD_MARGIN, uncertainty: InputUncertainty | None = None) -> None:
        super().__init__(si)
        if not isinstance(terrain, Terrain):
            raise ParameterError(f"terrain must be an ompl_slip.Terrain, got {type(terrain).__name__}")
        self.terrain = terrain
        self.rover = rover if rover is not None else Rover()
        self.slip_model = slip_model if slip_model is not None else SlipModel()
        self.risk_model = risk if risk is not None else RiskModel()
        self.uncertainty = as_uncertainty(uncertainty)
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
        if not (isinstance(record_margin, (int, float)) and math.isfinite(record_margin) and record_margin >= 0.0):
            raise ParameterError(f"record_margin must be a finite distance >= 0 m, got {record_margin!r}")
        self.record_margin = float(record_margin)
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
            compiled = _fast is not None
        elif compiled and _fast is None:
            raise ParameterError("compiled=True: the compiled hot path ompl_slip.safety.step_check._fast was not built "
                                 "(reinstall with a C compiler available)")
        self.compiled = bool(compiled)
        self.model = self._model()
        self._hot = hot_path(cells=self.table.cells, model=self.model, capacity=record_capacity,
                             on_long_step=_too_long(self.step_size),
                             on_unrecorded=_unrecorded_error if unrecorded == "error" else None,
                             compiled=self.compiled)
        self._cells = memoryview(self.table.cells).cast("B").cast("d")
        self._propagate = self._hot.propagate
        self._target_samplers: list = []
        if isinstance(si, oc.SpaceInformation):
            si.setValidStateSamplerAllocator(_target_sampler_allocator(self._target_samplers))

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
        # under declared errors the box of ompl_slip.safety.uncertainty; the nominal planes stay for propagation
        return terrain_risk_table(self.terrain, self.rover, self.slip_model, self.risk_model, self.uncertainty)

    def _model(self) -> Model:
        r = self.rover
        return kernels.model_for(self.table, bounds=self.bounds, wheel_radius=r.wheel_radius, track=r.track,
                                 step_size=self.step_size, max_length=self.max_step_length(),
                                 slip_mode=self.propagator_mode == "slip", nominal_speed=self.nominal_speed,
                                 both=self.direction == "both", straight=TOL.straight_arc, zero=TOL.zero,
                                 record_margin=self.record_margin,
                                 omega_limits=(r.omega_min - TOL.control_bounds, r.omega_max + TOL.control_bounds))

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
        self._hot.set_on_unrecorded(_unrecorded_error if mode == "error" else None)

    # ------------------------------------------------------------------ OMPL's callbacks
    def isValid(self, state: Any) -> bool:  # noqa: N802 (OMPL's name)
        """True when the step that produced the state is safe (class docstring); a Python bool."""
        return self._hot.is_valid(state)

    @property
    def propagate(self):
        """The rover's StatePropagator: pass ``checker.propagate`` to ``setStatePropagator``.

        ``propagate(start, control, duration, result)`` integrates Eq. 14 exactly over the step
        (closed-form arc; slip-aware when the checker was built with ``propagator="slip"``),
        wraps the yaw to [-pi, pi) like OMPL's SO2, and records the step (its risk bound) for
        :meth:`isValid`. The hot path's own function (the same object at every access), so OMPL
        calls it without a Python layer.
        """
        return self._propagate

    # ------------------------------------------------------------------ records
    def record_step(self, start: Any, omega_l: float, omega_r: float, duration: float, result: Any) -> None:
        """Record the step from SE2 state ``start`` to SE2 state ``result``, exactly as
        :attr:`propagate` records its own, so that ``isValid(result)`` checks that step.

        For a propagator the checker did not write (``checker.wrap`` calls this after the
        user's propagator). The step is taken to be driven with the wheel speeds
        ``(omega_l, omega_r)`` (rad/s) for ``duration`` s (at most ``step_size``): the bound
        covers the arc of that control from ``start`` (the checker's own motion model) and
        ``result`` with the headings between, widened by ``record_margin`` (the rover driving
        the control may drift from the planned states of a propagator that integrates it a
        little differently, such as an Euler step). A ``result`` farther from
        ``start`` than one step can go raises :class:`~ompl_slip.errors.PlanningError`.
        """
        wl, wr, duration = float(omega_l), float(omega_r), float(duration)
        if not (math.isfinite(wl) and math.isfinite(wr) and math.isfinite(duration)):
            raise ParameterError(f"record_step: wheel speeds and duration must be finite, got "
                                 f"({wl!r}, {wr!r}) rad/s for {duration!r} s")
        reach = math.hypot(result.getX() - start.getX(), result.getY() - start.getY())
        if not reach <= self.model.max_length * (1.0 + 1e-6) + 1e-9:
            raise PlanningError(
                f"record_step: result is {reach:.4g} m from start, farther than one step of at most "
                f"{self.step_size:g} s can drive the rover ({self.model.max_length:.4g} m): check the "
                f"propagator's units and the control convention"
            )
        self._hot.record_step(start, wl, wr, duration, result)

    def register(self, x: float, y: float, yaw: float, omega_l: float = 0.0, omega_r: float = 0.0) -> None:
        """Record that the state (x, y, yaw) is reached with wheel speeds (omega_l, omega_r).

        :func:`ompl_slip.plan` registers its start state as standing still. The record is
        kept for the checker's lifetime. Every value must be a finite number (a NaN pose could
        never be looked up again).
        """
        x, y, yaw, omega_l, omega_r = (check_finite(name, v) for name, v in (
            ("x", x), ("y", y), ("yaw", yaw), ("omega_l", omega_l), ("omega_r", omega_r)))
        self._hot.pin(x, y, yaw, kernels.standing_record(self.model, self._cells, x, y, yaw,
                                                         float(omega_l), float(omega_r)))

    def record_of(self, x: float, y: float, yaw: float) -> StepRecord | None:
        """The :class:`~ompl_slip.safety.step_check.StepRecord` of the state (x, y, yaw), or None."""
        return self._hot.record(x, y, yaw)

    def step_risks(self, x: float, y: float, yaw: float, record: StepRecord | None = None) -> tuple:
        """Risks for the state (x, y, yaw): ``(bound_s, bound_beta, rho_s, rho_beta)``.

        With a step record (from the propagator, :meth:`record_step` or :meth:`register`) the
        record's values: ``rho_*`` the exact risks (Eq. 13) at the pose, ``bound_*`` their
        bound over the whole step. Without one the pose is evaluated at the nominal speed and
        the bounds equal the exact risks. inf off the terrain, outside the bounds or the slip
        model's domain.
        """
        if record is not None:
            return record.bound_s, record.bound_beta, record.rho_s, record.rho_beta
        rs, rb = kernels.nominal_risks(self.model, self._cells, x, y, yaw)
        return rs, rb, rs, rb

    def pose_risks(self, x: float, y: float, yaw: float, omega_l: float, omega_r: float) -> tuple[float, float]:
        """Exact (rho_s, rho_beta) at pose (x, y, yaw) driven with wheel speeds (rad/s)."""
        m = self.model
        ts, tb = kernels.speed_factors(m, omega_l, omega_r)
        sign = -1.0 if omega_l + omega_r < 0.0 else 1.0
        return kernels.pose_risks(m, self._cells, x, y, sign * math.cos(yaw), sign * math.sin(yaw), ts, tb)

    def clearance(self, state: Any) -> float:
        """Margin ``1 - max(bound_s, bound_beta)``: positive when valid, -inf off the terrain.

        A state without a record follows the ``unrecorded`` option, like :meth:`isValid`."""
        x, y, yaw = state.getX(), state.getY(), state.getYaw()
        rec = self.record_of(x, y, yaw)
        if rec is None and self.unrecorded == "error":
            _unrecorded_error(x, y, yaw)
        bs, bb, _, _ = self.step_risks(x, y, yaw, rec)
        return 1.0 - max(bs, bb)

    def wrap(self, propagate: Any, control: Any = "wheels", unreachable: str = "drop") -> Any:
        """Your ``propagate(start, control, duration, result)``, recording each step for this checker.

        ``ss.setStatePropagator(checker.wrap(propagate, control="unicycle"))``; ``control`` is
        ``"wheels"``, ``"unicycle"`` (v, omega) or a callable ``control -> (v, omega)``. A step the
        rover cannot make (a control outside its wheel limits, a result the control cannot
        reach) makes its result invalid and is counted in :attr:`wrap_stats`
        (``unreachable="error"``: raise instead). See :func:`ompl_slip.ompl.checker.embedding.wrap`.
        """
        from ompl_slip.ompl.checker.embedding import wrap

        return wrap(self, propagate, control, unreachable=unreachable)

    @property
    def wrap_stats(self) -> "Any":
        """What the propagators of :meth:`wrap` did so far: a
        :class:`~ompl_slip.ompl.checker.embedding.WrapStats` (steps, dropped, per reason, and a
        one-line :meth:`~ompl_slip.ompl.checker.embedding.WrapStats.summary`)."""
        from ompl_slip.ompl.checker.embedding import WrapStats

        return WrapStats.of(list(self._hot.wrap_counts()))

    def free_fraction(self, nx: int, ny: int) -> "np.ndarray":
        """Fraction of each cell of an ``nx`` x ``ny`` grid over the bounds that is traversable.

        A raster cell counts when it is traversable (ground, inside the slip model's domain);
        returned as an (nx, ny) array indexed [ix, iy], Syclop's free-volume estimate for its
        regions.
        """
        t = self.table
        ok = t.traversable_mask.astype(float)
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
