"""The checker inside someone else's OMPL setup: their propagator, their controls, their paths.

:class:`~ompl_slip.ompl.checker.validity.SlipRiskValidityChecker` checks each state with the control that
produced it. Its own ``propagate`` records that control; a propagator it did not write must
have its steps recorded, or the checker cannot know the speed a state is reached with (in a
control setup it then refuses the state: ``unrecorded="error"``). :func:`wrap` does that:

    ss.setStatePropagator(checker.wrap(propagate, control="unicycle"))

The wrapper converts the control to the rover's wheel speeds (:mod:`ompl_slip.motion.controls`:
``"wheels"``, ``"unicycle"`` (v, omega) or a callable ``control -> (v, omega)`` returning two
real numbers), runs the user's ``propagate(start, control, duration, result)``, checks that the
result is a step that control can make in that time and records it as
:meth:`~ompl_slip.ompl.checker.validity.SlipRiskValidityChecker.record_step` does, so ``isValid(result)``
bounds the risk over the step exactly as for the checker's own steps. All of that after the
user's function runs in the compiled hot path (``wrapped_step``; the Python reference
:meth:`~ompl_slip.safety.step_check.hot_path.PyHotPath.wrapped_step` is the definition).

Controls the rover cannot drive
-------------------------------
OMPL's control spaces are boxes; a differential drive's reachable set is a diamond: with wheel
limits ``[omega_min, omega_max]``, ``(v - omega d / 2) / r`` and ``(v + omega d / 2) / r`` both
within them, i.e. ``|omega| d / 2 <= r omega_max - v`` (and ``>= ...`` for the lower limit). A box
that covers the diamond holds unreachable corners; a box inside it gives up speed. OMPL's
convention for a motion the system cannot make is an invalid motion that the planner discards,
as for a collision: by default (``unreachable="drop"``) such a step's result is invalid
(``isValid`` false, so ``propagateWhileValid`` stops there), and so is a result the control
cannot reach (farther than ``|v| duration``, another heading than ``yaw + omega duration``, or
more than ``record_margin`` from where the control's arc ends: another direction, the other side
of the arc; with ``propagator="slip"`` plus the drift any safe slip adds). The checker counts
them (:class:`WrapStats`, ``checker.wrap_stats``) and logs one warning the first time.
``unreachable="error"`` raises instead (ParameterError for the control, PlanningError for the
step), out of the planner's ``solve``.

What moves the state, and what the check covers
-----------------------------------------------
- ``checker.wrap(propagate, ...)`` with the user's function: the user's motion model moves the
  state. The checker bounds the risk of the *commanded* motion: the control's wheel speed, the
  cells within ``|v| duration`` of the result and the headings from ``yaw`` to
  ``yaw + omega duration``. That covers an exact arc, an explicit Euler step (a chord at the
  start heading, then the turn) or any integrator that moves no farther and turns by the
  commanded amount; a result outside that (faster than the control, another heading) is
  refused, as is a duration longer than the checker's ``step_size``. A checker built with
  ``propagator="slip"`` covers steps up to the slip-aware reach (faster downhill, drift): use
  it when your own model includes slip.
- ``checker.wrap(checker.propagate, control=...)``: the package's own motion model (ideal, or
  slip-aware with ``propagator="slip"``) moves the state, driven by a control space in another
  convention; the checker records its steps itself.

:func:`verify_ompl_path` re-checks a finished ``oc.PathControl`` (in a control convention) or
``og.PathGeometric`` (at the checker's ``nominal_speed``) with the package's independent
re-simulation (:mod:`ompl_slip.motion.path_verification`).
"""

from __future__ import annotations

import functools
import logging
import math
from typing import Any, Callable, NamedTuple

import numpy as np
from ompl import control as oc
from ompl import geometric as og

from ompl_slip.motion.controls import wheel_converter
from ompl_slip.errors import ParameterError, PlanningError, unknown_name
from ompl_slip.motion.path_verification import verify_geometric_path, verify_path
from ompl_slip.planning.plan_result import DEFAULT_DT
from ompl_slip.safety.step_check.kernels import WRAP_CONTROL, WRAP_OK, WRAP_REASONS
from ompl_slip.motion.trajectory import Verification

Propagator = Callable[[Any, Any, float, Any], None]
log = logging.getLogger(__name__)


class _Pose(NamedTuple):
    """The start pose read before the user's propagator runs: OMPL may pass the same state as
    ``start`` and ``result`` (``SpaceInformation::propagate`` steps in place)."""

    x: float
    y: float
    yaw: float

    def getX(self) -> float:  # noqa: N802 (the SE2 state's names, for record_step)
        return self.x

    def getY(self) -> float:  # noqa: N802
        return self.y

    def getYaw(self) -> float:  # noqa: N802
        return self.yaw


UNREACHABLE = ("drop", "error")


class WrapStats(NamedTuple):
    """What a checker's wrapped propagators did: ``steps`` in all, ``dropped`` of them (their
    results made invalid), and ``reasons``: count per reason (:data:`kernels.WRAP_REASONS`)."""

    steps: int
    dropped: int
    reasons: dict

    @classmethod
    def of(cls, counts: list) -> "WrapStats":
        return cls(int(sum(counts)), int(sum(counts[1:])),
                   {WRAP_REASONS[k]: int(n) for k, n in enumerate(counts) if k and n})

    def summary(self) -> str:
        """One line: how many steps were dropped, their share, and why."""
        if not self.dropped:
            return f"checker.wrap: {self.steps} steps, none dropped"
        why = "; ".join(f"{n} {reason}" for reason, n in self.reasons.items())
        return (f"checker.wrap: dropped {self.dropped} of {self.steps} steps "
                f"({100.0 * self.dropped / self.steps:.1f} %): {why}")


def wrap(checker: Any, propagate: Propagator, control: str | Callable[[Any], Any] = "wheels",
         unreachable: str = "drop") -> Propagator:
    """A state propagator that runs ``propagate`` and records each step for ``checker``.

    Parameters
    ----------
    checker : SlipRiskValidityChecker
    propagate : callable
        The user's ``propagate(start, control, duration, result)`` on an SE2 state space, or
        ``checker.propagate`` to drive the package's own motion model with another control
        convention (module docstring).
    control : {"wheels", "unicycle"} or callable
        The control space's convention (:mod:`ompl_slip.motion.controls`).
    unreachable : {"drop", "error"}
        A step the rover cannot make: its result made invalid and counted (``"drop"``, module
        docstring), or an error raised out of the planner's ``solve``.

    Returns
    -------
    callable
        ``(start, control, duration, result)`` for ``ss.setStatePropagator``. A result yaw
        outside [-pi, pi) is wrapped there (OMPL's SO2 distance assumes it), which leaves the
        pose unchanged. A control callable that does not return two real numbers raises
        ParameterError.
    """
    if unreachable not in UNREACHABLE:
        raise unknown_name("unreachable", unreachable, UNREACHABLE)
    to_wheels = wheel_converter(control, checker.rover)
    strict = unreachable == "error"
    own = checker.propagate
    if propagate is own:
        if control == "wheels":
            return own
        return _own_motion(checker, wheel_converter(control, checker.rover, check_limits=False), to_wheels,
                           strict)
    if not callable(propagate):
        raise ParameterError(f"propagate must be a function (start, control, duration, result), "
                             f"got {type(propagate).__name__}")
    rover = checker.rover
    reach = checker.max_step_length() / (rover.max_speed * checker.step_size)
    mode, user = (2, control) if callable(control) else ((0, None) if control == "wheels" else (1, None))
    hot = checker._hot

    def on_drop(code: int, a: Any, b: float, c: float) -> None:
        """Called by the hot path for a dropped step (code > 0, a, b, c the start pose) or a
        control callable's bad output (code -1, a the output)."""
        if code < 0:
            raise ParameterError(f"the control callable must return (v, omega) as two real numbers in m/s "
                                 f"and rad/s, got {a!r}")
        if strict:
            _raise_unreachable(code, _Pose(a, b, c), rover, reach)
        _warn_once(hot, code)

    wrapped = functools.partial(hot.wrapped_step, propagate, mode, user, reach, on_drop)
    wrapped.__wrapped__ = propagate  # type: ignore[attr-defined]
    return wrapped


def _warn_once(hot: Any, code: int) -> None:
    if sum(hot.wrap_counts()[1:]) == 1:
        log.warning("checker.wrap: dropping steps the rover cannot make (the first: %s); "
                    "checker.wrap_stats counts them", WRAP_REASONS[code])


def _own_motion(checker: Any, raw: Callable, to_wheels: Callable, strict: bool) -> Propagator:
    """The checker's own motion model driven in another control convention: the control's
    wheel speeds (``raw``: not limited) drive and record the step exactly; one the rover cannot
    drive makes the result invalid (``hot.reject``), or raises when ``strict``."""
    own = checker.propagate
    hot = checker._hot
    m = checker.model

    def propagate_own(start: Any, ctrl: Any, duration: float, result: Any) -> None:
        wl, wr = raw(ctrl)
        drivable = m.omega_lo <= wl <= m.omega_hi and m.omega_lo <= wr <= m.omega_hi
        if strict and not drivable:
            to_wheels(ctrl)   # raises, naming the control
        pose = (start.getX(), start.getY(), start.getYaw())
        own(start, (wl, wr), duration, result)
        hot.count_wrapped(WRAP_OK if drivable else WRAP_CONTROL)
        if drivable:
            return
        end = (result.getX(), result.getY(), result.getYaw())
        if end != pose:
            hot.reject(*end)
        _warn_once(hot, WRAP_CONTROL)

    return propagate_own


def _raise_unreachable(code: int, pose: "_Pose", rover: Any, reach: float) -> None:
    """The error of ``unreachable="error"`` for a dropped step (``kernels.WRAP_*`` code)."""
    if code == WRAP_CONTROL:
        raise ParameterError(f"checker.wrap: {WRAP_REASONS[code]}: bound the control space to what the rover can "
                             f"drive (r = {rover.wheel_radius:g} m, d = {rover.track:g} m, wheels in "
                             f"[{rover.omega_min:.4g}, {rover.omega_max:.4g}] rad/s), or give its real limits with "
                             f"Rover(omega_min=, omega_max=)")
    raise PlanningError(f"checker.wrap: your propagator from ({pose.x:.6g}, {pose.y:.6g}, yaw {pose.yaw:.6g}) gave "
                        f"{WRAP_REASONS[code]} (reach {reach:.4g} x |v| duration): the risk bound covers only what "
                        f"the control can reach, so this step is refused")


def _se2_states(states: Any) -> np.ndarray:
    return np.array([[s.getX(), s.getY(), s.getYaw()] for s in states], dtype=float).reshape(-1, 3)


def verify_ompl_path(path: Any, checker: Any, *, control: str | Callable[[Any], Any] = "wheels",
                     motion: str | None = None, goal: tuple[float, float] | None = None,
                     dt: float = DEFAULT_DT, spacing: float | None = None,
                     unreachable: str = "fail") -> Verification:
    """Re-check an OMPL solution path with the checker's terrain, rover and models.

    Parameters
    ----------
    path : oc.PathControl or og.PathGeometric
        On an SE2-based state space.
    checker : SlipRiskValidityChecker
        Supplies the terrain, rover, slip and risk models, and for geometric paths the speed
        (``nominal_speed``) and ``direction``.
    control : {"wheels", "unicycle"} or callable
        The convention of a control path's controls.
    motion : {"ideal", "slip"}, optional
        Re-simulation model of a control path. Default: the checker's ``propagator``.
    goal : (x, y), m, optional
    dt : float, s
        Sample spacing of a control path's re-simulation.
    spacing : float, m, optional
        Sample spacing along a geometric path (default half a terrain cell); the path is first
        interpolated by its own state space (Dubins and Reeds-Shepp arcs) at that spacing,
        on a copy.
    unreachable : {"fail", "error"}
        A control the rover cannot drive in a control path: a failed verification with the
        reason, or a ParameterError.

    Returns
    -------
    Verification
    """
    common = dict(rover=checker.rover, slip_model=checker.slip_model, risk=checker.risk_model, goal=goal)
    if isinstance(path, oc.PathControl):
        states = _se2_states(path.getStates())
        controls = list(path.getControls())  # as OMPL gives them: a callable convention sees its own controls
        durations = np.array(list(path.getControlDurations()), dtype=float)
        return verify_path(checker.terrain, states, controls, durations, control=control,
                           motion=checker.propagator_mode if motion is None else motion,
                           step_size=checker.step_size, dt=dt, unreachable=unreachable, **common)
    if isinstance(path, og.PathGeometric):
        step = 0.5 * checker.terrain.cell_size if spacing is None else spacing
        dense = og.PathGeometric(path)
        if dense.getStateCount() > 1:
            dense.interpolate(max(dense.getStateCount(), int(math.ceil(dense.length() / step)) + 1))
        return verify_geometric_path(checker.terrain, _se2_states(dense.getStates()), speed=checker.nominal_speed,
                                     direction=checker.direction, spacing=step, **common)
    raise ParameterError(f"path must be an ompl.control.PathControl or ompl.geometric.PathGeometric, "
                         f"got {type(path).__name__}")
