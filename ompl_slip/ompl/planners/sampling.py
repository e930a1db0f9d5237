"""Random draws of the Python planners, from their own seeded generator (never OMPL's samplers).

OMPL's generator can be seeded only once per process, so each Python planner draws from a
``numpy.random.Generator`` of its own and is reproducible in-process: the same seed, problem and
iteration budget give the same path.

* :class:`UniformStream`: buffered U[0, 1) draws handed out as Python floats;
* :class:`Sampler`: uniform SE2 states within the position bounds, controls within the control
  bounds, and durations in control steps, all from one stream.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["Sampler", "UniformStream"]

TWO_PI = 2.0 * math.pi


class UniformStream:
    """Buffered U[0, 1) draws from a ``numpy.random.Generator``.

    Drawing numpy scalars one at a time costs about a microsecond each; drawing blocks and
    handing out Python floats costs a tenth of that. The sequence depends only on the generator's
    seed, so two planners built with the same seed consume identical streams.
    """

    __slots__ = ("_rng", "_block", "_buf", "_i")

    def __init__(self, rng: np.random.Generator, block: int = 8192) -> None:
        self._rng = rng
        self._block = int(block)
        self._buf: list[float] = []
        self._i = 0

    def __call__(self) -> float:
        """One draw from U[0, 1)."""
        i = self._i
        if i >= len(self._buf):
            self._buf = self._rng.random(self._block).tolist()
            i = 0
        self._i = i + 1
        return self._buf[i]


class Sampler:
    """A planner's draws: SE2 states, controls and control durations, from one seeded stream.

    Parameters
    ----------
    seed : int or None
        Seed of the generator (None: fresh entropy).

    Attributes
    ----------
    rng : numpy.random.Generator
        The generator (for block draws; :attr:`uniform` buffers from the same one).
    uniform : UniformStream
        The stream every draw comes from (planners call it for their own choices too).
    """

    def __init__(self, seed: int | None) -> None:
        self.reseed(seed)
        self._low = self._high = (0.0, 0.0)
        self._ctrl_low: list[float] = []
        self._ctrl_span: list[float] = []
        self._min_steps = self._max_steps = 1

    def reseed(self, seed: int | None) -> None:
        """Restart the generator from ``seed``."""
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.uniform = UniformStream(self.rng)

    def configure(self, low: Sequence[float], high: Sequence[float], ctrl_low: Sequence[float],
                  ctrl_span: Sequence[float], min_steps: int, max_steps: int) -> None:
        """Set the bounds: position ``low``..``high`` (m), control values ``ctrl_low`` +
        [0, ``ctrl_span``], durations ``min_steps``..``max_steps`` (validated by the caller)."""
        self._low, self._high = tuple(low), tuple(high)
        self._ctrl_low, self._ctrl_span = list(ctrl_low), list(ctrl_span)
        self._min_steps, self._max_steps = int(min_steps), int(max_steps)

    def se2(self) -> tuple[float, float, float]:
        """A uniform (x, y, yaw) within the position bounds, yaw in [-pi, pi)."""
        u = self.uniform
        lo, hi = self._low, self._high
        return (lo[0] + (hi[0] - lo[0]) * u(), lo[1] + (hi[1] - lo[1]) * u(), TWO_PI * u() - math.pi)

    def control(self, control) -> list[float]:
        """A uniform control within the bounds, written into ``control``; returns the values."""
        u = self.uniform
        values = [lo + span * u() for lo, span in zip(self._ctrl_low, self._ctrl_span)]
        for i, v in enumerate(values):
            control[i] = v
        return values

    def steps(self) -> int:
        """A uniform integer duration in [min, max] control steps."""
        lo, hi = self._min_steps, self._max_steps
        return min(hi, lo + int((hi - lo + 1) * self.uniform()))
