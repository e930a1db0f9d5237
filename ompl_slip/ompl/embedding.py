"""The checker inside someone else's OMPL setup: their propagator, their controls, their paths.

:class:`~ompl_slip.ompl.glue.SlipRiskValidityChecker` checks each state with the control that
produced it. Its own ``propagate`` records that control; a propagator it did not write must
have its steps recorded, or the checker cannot know the speed a state is reached with (in a
control setup it then refuses the state: ``unrecorded="error"``). :func:`wrap` does that:

    ss.setStatePropagator(checker.wrap(propagate, control="unicycle"))

After the user's ``propagate(start, control, duration, result)`` the wrapper converts the
control to the rover's wheel speeds (:mod:`ompl_slip.controls`: ``"wheels"``, ``"unicycle"``
(v, omega) or a callable ``control -> (v, omega)``; a control the rover cannot drive raises),
checks that the result is a step that control can make in that time
(:func:`~ompl_slip.controls.check_step`), and records it with
:meth:`~ompl_slip.ompl.glue.SlipRiskValidityChecker.record_step`, so ``isValid(result)`` bounds
the risk over the step exactly as for the checker's own steps.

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
re-simulation (:mod:`ompl_slip.path_verification`).
"""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple

import numpy as np
from ompl import control as oc
from ompl import geometric as og

from ompl_slip.controls import check_step, wheel_converter
from ompl_slip.errors import ParameterError
from ompl_slip.path_verification import verify_geometric_path, verify_path
from ompl_slip.plan_result import DEFAULT_DT
from ompl_slip.rover import wrap_angle
from ompl_slip.trajectory import Verification

Propagator = Callable[[Any, Any, float, Any], None]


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


def wrap(checker: Any, propagate: Propagator, control: str | Callable[[Any], Any] = "wheels") -> Propagator:
    """A state propagator that runs ``propagate`` and records each step for ``checker``.

    Parameters
    ----------
    checker : SlipRiskValidityChecker
    propagate : callable
        The user's ``propagate(start, control, duration, result)`` on an SE2 state space, or
        ``checker.propagate`` to drive the package's own motion model with another control
        convention (module docstring).
    control : {"wheels", "unicycle"} or callable
        The control space's convention (:mod:`ompl_slip.controls`).

    Returns
    -------
    callable
        ``(start, control, duration, result)`` for ``ss.setStatePropagator``. It raises, out of
        the planner's ``solve``, for a control the rover cannot drive (ParameterError) or a
        step the control cannot make (PlanningError). A result yaw outside [-pi, pi) is
        wrapped there (OMPL's SO2 distance assumes it), which leaves the pose unchanged.
    """
    to_wheels = wheel_converter(control, checker.rover)
    own = checker.propagate
    if propagate is own:
        if control == "wheels":
            return own

        def propagate_own(start: Any, ctrl: Any, duration: float, result: Any) -> None:
            own(start, to_wheels(ctrl), duration, result)

        return propagate_own
    if not callable(propagate):
        raise ParameterError(f"propagate must be a function (start, control, duration, result), "
                             f"got {type(propagate).__name__}")
    record = checker.record_step
    rover = checker.rover
    reach = checker.max_step_length() / (rover.max_speed * checker.step_size)
    pi = math.pi

    def wrapped(start: Any, ctrl: Any, duration: float, result: Any) -> None:
        pose = _Pose(start.getX(), start.getY(), start.getYaw())
        wl, wr = to_wheels(ctrl)
        propagate(start, ctrl, duration, result)
        yaw = result.getYaw()
        if not -pi <= yaw < pi:
            yaw = wrap_angle(yaw)
            result.setYaw(yaw)
        check_step(pose, (result.getX(), result.getY(), yaw), wl, wr, duration, rover, reach)
        record(pose, wl, wr, duration, result)

    wrapped.__wrapped__ = propagate  # type: ignore[attr-defined]
    return wrapped


def _se2_states(states: Any) -> np.ndarray:
    return np.array([[s.getX(), s.getY(), s.getYaw()] for s in states], dtype=float).reshape(-1, 3)


def verify_ompl_path(path: Any, checker: Any, *, control: str | Callable[[Any], Any] = "wheels",
                     motion: str | None = None, goal: tuple[float, float] | None = None,
                     dt: float = DEFAULT_DT, spacing: float | None = None) -> Verification:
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
                           step_size=checker.step_size, dt=dt, **common)
    if isinstance(path, og.PathGeometric):
        step = 0.5 * checker.terrain.cell_size if spacing is None else spacing
        dense = og.PathGeometric(path)
        if dense.getStateCount() > 1:
            dense.interpolate(max(dense.getStateCount(), int(math.ceil(dense.length() / step)) + 1))
        return verify_geometric_path(checker.terrain, _se2_states(dense.getStates()), speed=checker.nominal_speed,
                                     direction=checker.direction, spacing=step, **common)
    raise ParameterError(f"path must be an ompl.control.PathControl or ompl.geometric.PathGeometric, "
                         f"got {type(path).__name__}")
