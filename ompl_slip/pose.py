"""A pose that carries the unit of its yaw.

The Python API takes angles in radians: a plain ``(x, y, yaw)`` given to :func:`ompl_slip.plan`,
:class:`~ompl_slip.planning.problem.Problem`, :func:`~ompl_slip.adaptation.drive.drive`, :func:`~ompl_slip.campaign.sweep.run_sweep`
or :func:`~ompl_slip.ompl.benchmark.run.run_benchmark` has its yaw in radians. Files and the
command line give the yaw in degrees (``scenarios.json``, a campaign file's ``start``, ``--start X Y
YAW_DEG``), and what is read from them is a :class:`Pose` that says so: ``load_scenario("slope15").start``
is ``Pose(10, 3, 90, unit="deg")``, whose ``[2]`` is still 90 (code that converts it with
``math.radians(sc.start[2])`` keeps working) and which every entry point above converts, so a
scenario's start is passed as it is::

    sc = load_scenario("slope15")
    plan(sc.terrain(), sc.start, sc.goal)          # yaw 90 deg, read from the pose's unit

:func:`as_radians` is the one conversion; every entry point that takes a pose calls it.
"""

from __future__ import annotations

import math
from typing import Any

from ompl_slip.errors import ParameterError

__all__ = ["Pose", "UNITS", "as_radians"]

#: The units a :class:`Pose`'s yaw may carry.
UNITS = ("rad", "deg")


class Pose(tuple):
    """``(x, y, yaw)`` with the yaw's unit: a tuple of three floats (x, y in m, the yaw in ``unit``).

    Parameters
    ----------
    x, y : float, m
    yaw : float, ``unit``
        Direction of travel, counter-clockwise from +x.
    unit : {"rad", "deg"}
        Unit of ``yaw`` (default radians, the Python API's unit).

    Examples
    --------
    >>> p = Pose.degrees(10, 3, 90)
    >>> p[2], round(p.yaw_rad, 4)
    (90.0, 1.5708)
    >>> as_radians(p) == (10.0, 3.0, math.pi / 2)
    True
    """

    unit: str

    def __new__(cls, x: float, y: float, yaw: float, *, unit: str = "rad") -> "Pose":
        if unit not in UNITS:
            raise ParameterError(f"unit must be one of {', '.join(UNITS)}, got {unit!r}")
        self = super().__new__(cls, (float(x), float(y), float(yaw)))
        self.unit = unit
        return self

    @classmethod
    def degrees(cls, x: float, y: float, yaw_deg: float) -> "Pose":
        """A pose whose yaw is given in degrees."""
        return cls(x, y, yaw_deg, unit="deg")

    def __getnewargs_ex__(self):
        return (self[0], self[1], self[2]), {"unit": self.unit}

    def __repr__(self) -> str:
        return f"Pose({self[0]:g}, {self[1]:g}, {self[2]:g}, unit={self.unit!r})"

    @property
    def x(self) -> float:
        """m."""
        return self[0]

    @property
    def y(self) -> float:
        """m."""
        return self[1]

    @property
    def yaw_rad(self) -> float:
        """The yaw, rad."""
        return math.radians(self[2]) if self.unit == "deg" else self[2]

    @property
    def yaw_deg(self) -> float:
        """The yaw, deg."""
        return self[2] if self.unit == "deg" else math.degrees(self[2])

    def radians(self) -> tuple[float, float, float]:
        """``(x, y, yaw)`` with the yaw in radians (a plain tuple)."""
        return (self[0], self[1], self.yaw_rad)


def as_radians(value: Any) -> Any:
    """A pose for the Python API: a :class:`Pose` becomes its plain ``(x, y, yaw_rad)``; anything
    else is returned as it is (a plain sequence's yaw is radians already; the callers check it)."""
    return value.radians() if isinstance(value, Pose) else value
