"""The checker's step check as a plain function, for code that proposes motions outside a planner.

:func:`step_check` turns a :class:`~ompl_slip.ompl.checker.validity.SlipRiskValidityChecker` into
``step(x, y, yaw, omega_l, omega_r, duration) -> end pose or None``: it propagates one step with
the checker's own propagator (which records the step) and asks the checker's ``isValid`` about
the state it reached, so the step is judged exactly as a control planner's step is, over the
whole step and its first instant. The path optimiser (:mod:`ompl_slip.planning.optimize`) and the
geometric planners' motion validator (:mod:`ompl_slip.ompl.planners.optimal`) use it; the steering
(:mod:`ompl_slip.planning.steering`) only proposes.
"""

from __future__ import annotations

from typing import Any

from ompl_slip.planning.steering import StepCheck


def step_check(si: Any, checker: Any) -> StepCheck:
    """The step check of ``checker`` over the state space of ``si`` (module docstring).

    Parameters
    ----------
    si : ompl.control.SpaceInformation or ompl.base.SpaceInformation
        Its state space allocates the two scratch states.
    checker : SlipRiskValidityChecker

    Returns
    -------
    callable
        ``step(x, y, yaw, omega_l, omega_r, duration)`` (m, m, rad, rad/s, rad/s, s) returning
        the end pose ``(x, y, yaw)`` when the step is valid, else None. ``duration`` must not
        exceed the checker's ``step_size`` (the propagator raises otherwise).
    """
    space = si.getStateSpace()
    a = space.allocState()
    b = space.allocState()
    propagate = checker.propagate
    is_valid = checker.isValid
    control = [0.0, 0.0]

    def step(x: float, y: float, yaw: float, omega_l: float, omega_r: float, duration: float):
        a.setXY(x, y)
        a.setYaw(yaw)
        control[0] = omega_l
        control[1] = omega_r
        propagate(a, control, duration, b)
        if is_valid(b):
            return (b.getX(), b.getY(), b.getYaw())
        return None

    return step
