"""A control space for OMPL's own control planners whose speed follows the safe limit.

OMPL's native control planners (RRT, KPIECE1, EST) sample controls uniformly in the control
space's bounds, and the wheel's ``ControlSampler`` cannot be subclassed. With the paper's wheel
speed controls the forward speed r (ω_l + ω_r) / 2 averages half the rover's top speed, whatever
the ground allows: on a ramp most samples are too fast for their heading (the step is refused)
and on flat ground half are needlessly slow.

The ``"safe_speed"`` control mode changes what the sampled numbers mean, not the sampler:

- ``u[0] = f`` in [``fraction_low``, 1]: the forward speed is f times the top safe speed for the
  current heading in the cell the step starts in (:func:`ompl_slip.planning.steering.heading_speed_cap`);
- ``u[1] = c`` in [-1, 1]: the yaw rate is c times the largest yaw rate the wheel limits leave
  at that speed, (2 r / d) min(ω_max - v / r, v / r - ω_min).

Each propagation step converts (f, c) into wheel speeds at its own start and propagates them
with the checker's propagator (which records the step for the checker), so the speed keeps
following the limit as the rover moves and turns within one control. The planner's solution path
is converted back step by step (:func:`wheel_path`): every output holds wheel speeds in rad/s,
one segment per run of equal wheel speeds, re-simulated and verified like any other plan.
The paper's Algorithm 1 is the default ``"wheels"`` mode, unchanged.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
from ompl import base as ob
from ompl import control as oc

from ompl_slip.errors import PlanningError
from ompl_slip.planning.problem import CONTROL_MODES
from ompl_slip.motion.rover import Rover, wheel_speeds

__all__ = ["CONTROL_MODES", "SpeedControl", "speed_control_space"]



class SpeedControl:
    """The ``"safe_speed"`` control mode of one planning problem (module docstring).

    Parameters
    ----------
    rover : Rover
    cap : callable
        ``cap(x, y, heading) -> m/s``, the top safe speed for a direction of travel.
    wheel_propagate : callable
        The checker's propagator, ``(start, (omega_l, omega_r), duration, result)``.
    fraction_low : float
        Lower bound of the speed fraction f (in [0, 1)).
    """

    def __init__(self, rover: Rover, cap: Callable[[float, float, float], float],
                 wheel_propagate: Callable[..., None], fraction_low: float = 0.0) -> None:
        self.rover = rover
        self.fraction_low = float(fraction_low)
        self._cap = cap
        self._wheel_propagate = wheel_propagate
        r, d = rover.wheel_radius, rover.track
        lo, hi = rover.omega_min, rover.omega_max
        turn = 2.0 * r / d

        def wheels(x: float, y: float, yaw: float, f: float, c: float) -> tuple[float, float]:
            v = f * cap(x, y, yaw)
            w = v / r
            room = hi - w if hi - w < w - lo else w - lo
            wl, wr = wheel_speeds(v, c * turn * (room if room > 0.0 else 0.0), r, d)
            # rounding can leave a wheel a hair outside its bounds
            return (lo if wl < lo else hi if wl > hi else wl), (lo if wr < lo else hi if wr > hi else wr)

        self.wheels = wheels

        def propagate(start: Any, control: Any, duration: float, result: Any) -> None:
            w = wheels(start.getX(), start.getY(), start.getYaw(), control[0], control[1])
            wheel_propagate(start, w, duration, result)

        self.propagate = propagate


    def wheel_path(self, space: Any, states: np.ndarray, controls: np.ndarray, durations: np.ndarray,
                   step_size: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The planner's (f, c) path as wheel speeds: each control re-propagated step by step
        from its start state with the same arithmetic, runs of equal wheel speeds merged.

        Returns
        -------
        states (m, 3), controls (m - 1, 2) rad/s, durations (m - 1,) s

        Raises
        ------
        PlanningError
            A re-propagated control does not end at the planner's next state (it must, bit for
            bit: the same functions on the same numbers).
        """
        if len(states) == 0:
            return states, controls.reshape(-1, 2), durations
        a, b = space.allocState(), space.allocState()
        out_states = [tuple(states[0])]
        out_controls: list[tuple[float, float]] = []
        out_durations: list[float] = []
        for k, ((f, c), T) in enumerate(zip(controls, durations)):
            a.setXY(float(states[k, 0]), float(states[k, 1]))
            a.setYaw(float(states[k, 2]))
            n = max(1, round(float(T) / step_size))
            h = step_size if abs(n * step_size - float(T)) <= 1e-9 * float(T) else float(T) / n
            for _ in range(n):
                w = self.wheels(a.getX(), a.getY(), a.getYaw(), float(f), float(c))
                self._wheel_propagate(a, w, h, b)
                if out_controls and out_controls[-1] == w:
                    out_durations[-1] += h
                    out_states[-1] = (b.getX(), b.getY(), b.getYaw())
                else:
                    out_controls.append(w)
                    out_durations.append(h)
                    out_states.append((b.getX(), b.getY(), b.getYaw()))
                a, b = b, a
            end = states[k + 1]
            if (a.getX(), a.getY(), a.getYaw()) != (end[0], end[1], end[2]):
                gap = math.hypot(a.getX() - end[0], a.getY() - end[1])
                raise PlanningError(f"safe_speed control {k} re-propagated to a different state "
                                    f"({gap:.3g} m away): cannot report its wheel speeds")
        del a, b
        return (np.array(out_states, dtype=float).reshape(-1, 3),
                np.array(out_controls, dtype=float).reshape(-1, 2),
                np.array(out_durations, dtype=float))


def speed_control_space(space: Any, fraction_low: float = 0.0) -> Any:
    """The 2-D control space (f, c) of the ``"safe_speed"`` mode over an SE2 state space:
    f in [fraction_low, 1], c in [-1, 1]."""
    cspace = oc.RealVectorControlSpace(space, 2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, float(fraction_low))
    bounds.setHigh(0, 1.0)
    bounds.setLow(1, -1.0)
    bounds.setHigh(1, 1.0)
    cspace.setBounds(bounds)
    return cspace
