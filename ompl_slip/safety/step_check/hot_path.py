"""The hot path's one interface, with its Python implementation (the compiled one is ``_fast.c``).

Both implementations are built by :func:`hot_path` with the same named arguments and offer the
same methods; the OMPL checker holds one of them:

``propagate(start, control, duration, result)``
    One step (:func:`~ompl_slip.safety.step_check.kernels.step`) from an SE2 state into ``result``;
    records it under ``result``'s exact (x, y, yaw).
``record_step(start, omega_l, omega_r, duration, result)``
    Records a step someone else propagated (the box and headings also cover ``result``).
``is_valid(state) -> bool``
    The recorded step's bounds below 1; a registered pose's exact risks; otherwise
    ``on_unrecorded(x, y, yaw)`` (which raises) or, without it, the nominal-speed check.
``record(x, y, yaw) -> StepRecord | None``, ``pin(x, y, yaw, record)``, ``set_on_unrecorded(fn)``.

The record store is the same design in both: the newest ``capacity`` step records keyed by the
exact (x, y, yaw), oldest pushed out first, a repeated key updated in place, checks never
consume a record (an ``OrderedDict`` here; a FIFO with a hash index in C). Registered poses
(:meth:`pin`) are kept apart for the checker's lifetime; a step record of the same pose wins.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any, Callable

import numpy as np

from ompl_slip.motion.controls import control_pair
from ompl_slip.motion.rover import wrap_angle

from ompl_slip.safety.step_check.kernels import (INF, WRAP_OK, WRAP_REASONS, Model, StepRecord, nominal_risks, step, wheels_of,
                                         wrap_check)

try:  # the optional compiled hot path (built at install time when a C compiler is present)
    from ompl_slip.safety.step_check import _fast
except ImportError:  # pragma: no cover - exercised on machines without a compiler
    _fast = None


class PyHotPath:
    """The hot path in Python on :mod:`ompl_slip.safety.step_check.kernels` (see the module docstring)."""

    def __init__(self, *, cells: np.ndarray, model: Model, capacity: int,
                 on_long_step: Callable[[float], None], on_unrecorded: Callable | None) -> None:
        self._cells = memoryview(np.ascontiguousarray(cells, dtype=np.float64)).cast("B").cast("d")
        self._model = model
        self._capacity = int(capacity)
        self._on_long_step = on_long_step
        self._on_unrecorded = on_unrecorded
        self._records: OrderedDict = OrderedDict()
        self._pinned: dict = {}
        self._wrap_counts = [0] * len(WRAP_REASONS)

    def _store(self, key: tuple, rec: StepRecord) -> None:
        records = self._records
        records[key] = rec
        if len(records) > self._capacity:
            records.popitem(last=False)

    def propagate(self, start: Any, control: Any, duration: float, result: Any) -> None:
        m = self._model
        if duration > m.max_step or duration < -m.max_step:
            self._on_long_step(duration)
        x1, y1, th1, rec = step(m, self._cells, start.getX(), start.getY(), start.getYaw(),
                                control[0], control[1], duration)
        result.setXY(x1, y1)
        result.setYaw(th1)
        self._store((x1, y1, th1), rec)

    def record_step(self, start: Any, omega_l: float, omega_r: float, duration: float, result: Any) -> None:
        m = self._model
        if duration > m.max_step or duration < -m.max_step:
            self._on_long_step(duration)
        end = (result.getX(), result.getY(), result.getYaw())
        x1, y1, th1, rec = step(m, self._cells, start.getX(), start.getY(), start.getYaw(),
                                omega_l, omega_r, duration, end)
        self._store(end, rec)

    def wrapped_step(self, propagate: Callable, mode: int, user: Callable | None, reach: float,
                     on_drop: Callable | None, start: Any, control: Any, duration: float, result: Any) -> None:
        """One step of a user's ``propagate`` (``checker.wrap``; the leading arguments are bound
        once with ``functools.partial``, so OMPL calls this directly): the control's wheel
        speeds (``mode`` 0 wheels, 1 unicycle, 2 ``user(control) -> (v, omega)``), the user's
        step, the result's yaw wrapped to [-pi, pi), then
        :func:`~ompl_slip.safety.step_check.kernels.wrap_check`: a step the control can make is recorded
        like :meth:`record_step`'s; any other gets an infinite bound (its result is invalid) and
        ``on_drop(code, x, y, yaw)`` of the start pose is called. Each outcome is counted
        (:meth:`wrap_counts`). A callable's output that is not two real numbers calls
        ``on_drop(-1, output, 0, 0)`` (which raises), else TypeError."""
        m = self._model
        if duration > m.max_step or duration < -m.max_step:
            self._on_long_step(duration)
        xs, ys, th0 = start.getX(), start.getY(), start.getYaw()
        if mode == 2:
            out = user(control)
            try:
                a, b = control_pair(out)
            except TypeError:
                if on_drop is not None:
                    on_drop(-1, out, 0.0, 0.0)
                raise
        else:
            a, b = float(control[0]), float(control[1])
        wl, wr = wheels_of(m, mode, a, b)
        propagate(start, control, duration, result)
        x1, y1, th1 = result.getX(), result.getY(), result.getYaw()
        if not -math.pi <= th1 < math.pi:
            result.setYaw(float(wrap_angle(th1)))
            th1 = result.getYaw()
        code = wrap_check(m, xs, ys, th0, wl, wr, duration, x1, y1, th1, reach)
        self._wrap_counts[code] += 1
        if code != WRAP_OK:
            # never over the start's own record; a NaN key could never be found again
            if (x1, y1, th1) != (xs, ys, th0) and math.isfinite(x1 + y1 + th1):
                self._store((x1, y1, th1), StepRecord(wl, wr, INF, INF, INF, INF))
            if on_drop is not None:
                on_drop(code, xs, ys, th0)
            return
        *_, rec = step(m, self._cells, xs, ys, th0, wl, wr, duration, (x1, y1, th1))
        self._store((x1, y1, th1), rec)

    def wrap_counts(self) -> tuple[int, ...]:
        """Wrapped steps so far per ``WRAP_*`` code."""
        return tuple(self._wrap_counts)

    def count_wrapped(self, code: int) -> None:
        """Count a step wrapped elsewhere (the checker's own motion in another convention)."""
        self._wrap_counts[code] += 1

    def reject(self, x: float, y: float, yaw: float) -> None:
        """Make the state (x, y, yaw) invalid: a step record with infinite bounds."""
        self._store((x, y, yaw), StepRecord(math.nan, math.nan, INF, INF, INF, INF))

    def is_valid(self, state: Any) -> bool:
        key = (state.getX(), state.getY(), state.getYaw())
        if not math.isfinite(key[0] + key[1] + key[2]):      # a NaN pose is nowhere: invalid, never unrecorded
            return False
        rec = self._records.get(key)
        if rec is None:
            rec = self._pinned.get(key)
            if rec is None:
                if self._on_unrecorded is not None:
                    self._on_unrecorded(*key)
                rs, rb = nominal_risks(self._model, self._cells, *key)
                return rs < 1.0 and rb < 1.0
        return rec[2] < 1.0 and rec[3] < 1.0

    def record(self, x: float, y: float, yaw: float) -> StepRecord | None:
        key = (x, y, yaw)
        rec = self._records.get(key)
        return rec if rec is not None else self._pinned.get(key)

    def pin(self, x: float, y: float, yaw: float, record: StepRecord) -> None:
        self._pinned[(x, y, yaw)] = StepRecord(*record)

    def set_on_unrecorded(self, fn: Callable | None) -> None:
        self._on_unrecorded = fn


def hot_path(*, cells: np.ndarray, model: Model, capacity: int, on_long_step: Callable[[float], None],
             on_unrecorded: Callable | None, compiled: bool) -> Any:
    """The compiled hot path (``compiled=True``) or :class:`PyHotPath`, from the same arguments.

    ``cells``: (n, STRIDE) float64 array of :data:`~ompl_slip.safety.risk_table.CELL_FIELDS` per cell and part (``A`` NaN where not
    traversable), read in place by the compiled path.
    """
    if compiled:
        if _fast is None:
            raise RuntimeError("ompl_slip.safety.step_check._fast was not built")
        return _fast.Fast(cells=np.ascontiguousarray(cells, dtype=np.float64), capacity=int(capacity),
                          on_long_step=on_long_step, on_unrecorded=on_unrecorded, record_type=StepRecord,
                          **model._asdict())
    return PyHotPath(cells=cells, model=model, capacity=capacity, on_long_step=on_long_step,
                     on_unrecorded=on_unrecorded)
