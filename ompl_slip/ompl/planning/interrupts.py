"""Ctrl-C during an OMPL solve: stop the planner from its termination condition, then raise.

Python raises ``KeyboardInterrupt`` wherever the main thread runs Python next; during a solve
that is inside a callback OMPL's C++ code called (the propagator, the checker, a Python
planner), so the exception has to unwind C++ frames (nanobind turns it into a C++ exception)
before Python sees it again. That works as long as no frame on the way is ``noexcept`` or a
destructor, which this package cannot promise for every planner. :func:`solve` avoids the
question: while OMPL solves, the first SIGINT only sets a flag that the planner's termination
condition reads (OMPL checks it every iteration), so the planner returns normally, its objects
are freed in order, and ``KeyboardInterrupt`` is raised afterwards from plain Python. The
handler is restored at the first SIGINT, so a second Ctrl-C interrupts the usual way (for a
planner that would not look at its termination condition).

Only the main thread can handle signals; elsewhere :func:`solve` is ``ss.solve(time_limit)``.
"""

from __future__ import annotations

import signal
import threading
from typing import Any

from ompl import base as ob

__all__ = ["solve"]


def solve(ss: Any, time_limit: float) -> Any:
    """``ss.solve(time_limit)``, stopped cleanly by Ctrl-C (then ``KeyboardInterrupt`` is raised).

    Parameters
    ----------
    ss : ompl.control.SimpleSetup or ompl.geometric.SimpleSetup
        Set up, with its planner.
    time_limit : float, s

    Returns
    -------
    ompl.base.PlannerStatus
    """
    if threading.current_thread() is not threading.main_thread():
        return ss.solve(time_limit)
    requested = [False]
    previous = signal.getsignal(signal.SIGINT)
    if previous is None:                # installed from C: not ours to wrap
        return ss.solve(time_limit)

    def on_sigint(_signum: int, _frame: Any) -> None:
        requested[0] = True
        signal.signal(signal.SIGINT, previous)

    def stop() -> bool:
        return requested[0]

    signal.signal(signal.SIGINT, on_sigint)
    try:
        ptc = ob.plannerOrTerminationCondition(ob.timedPlannerTerminationCondition(float(time_limit)),
                                               ob.PlannerTerminationCondition(stop))
        status = ss.solve(ptc)
        del ptc
    finally:
        if signal.getsignal(signal.SIGINT) is on_sigint:
            signal.signal(signal.SIGINT, previous)
    if requested[0]:
        raise KeyboardInterrupt
    return status
