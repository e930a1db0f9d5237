"""OMPL's random number generator: the one place that seeds it.

OMPL draws every planner's and sampler's seed from one process-wide generator, and
``ompl.util.RNG.setSeed`` works only before its first draw: afterwards it prints an error and
changes nothing. A seeded run of a native planner is therefore reproducible only in a process
whose OMPL generator is still fresh. :func:`ompl_slip.plan` uses :func:`seed_ompl` when it can
and otherwise runs the seeded plan in a fresh worker process (``isolate``).

This package's Python planners draw from their own ``numpy.random.Generator`` and are
reproducible in any process.
"""

from __future__ import annotations

import logging

from ompl import util as ou

from ompl_slip.validation import check_seed

log = logging.getLogger(__name__)

_state = {"seeded": None, "used": False}


def ompl_seed(seed: int) -> int:
    """The seed given to OMPL for a user seed (OMPL refuses 0): ``seed + 1``.

    Raises ParameterError unless ``seed`` is an integer in [0, ``validation.MAX_SEED``].
    """
    return check_seed("seed", seed) + 1


def fresh() -> bool:
    """True if this package has not let OMPL draw random numbers in this process yet.

    OMPL objects a user created outside this package are invisible here; call
    :func:`seed_ompl` before creating them if you need reproducible native planners.
    """
    return not _state["used"]


def seed_ompl(seed: int) -> bool:
    """Seed OMPL's generator if it is still fresh; True on success.

    Returns False (and changes nothing) when OMPL has already drawn numbers in this process
    with another seed, or unseeded.
    """
    value = ompl_seed(seed)
    if _state["seeded"] == value and not _state["used"]:
        return True
    if _state["used"]:
        return False
    ou.RNG.setSeed(value)
    _state["seeded"] = value
    return True


def mark_used() -> None:
    """Record that OMPL objects with RNGs have been created (call before building planners)."""
    _state["used"] = True
