"""One error hierarchy for the whole package.

Every error the package raises on bad input derives from :class:`OmplSlipError`, and the
value-like ones also from :class:`ValueError`, so ``except ValueError`` keeps working for
users who do not know this package. Messages are one line and name the argument or file.
"""

from __future__ import annotations


class OmplSlipError(Exception):
    """Base class of every error raised by ompl_slip."""


class ParameterError(OmplSlipError, ValueError):
    """A parameter value is outside its valid range (names the parameter, expected, got)."""


class ModelDomainError(OmplSlipError, ValueError):
    """A slip-model input lies outside the model's domain (for example |slope| > max_slope)."""


class DatasetError(OmplSlipError, ValueError):
    """A slip dataset file is malformed (names the file, row and column)."""


class ModelFileError(OmplSlipError, ValueError):
    """A slip-model file cannot be read or written (names the file and the problem)."""


class TerrainError(OmplSlipError, ValueError):
    """A terrain source cannot be turned into a terrain (names the file and the problem)."""


class PlanningError(OmplSlipError, ValueError):
    """A planning request is invalid (start off the terrain, unsafe start, bad time limit...)."""


class OutputError(OmplSlipError, OSError):
    """An output file could not be written (full disk, vanished folder); the old file is intact."""


class UnrecordedStateError(PlanningError):
    """The validity checker was asked about a state no recorded step produced (see
    ``SlipRiskValidityChecker(unrecorded=...)``): it cannot know the speed to check."""


class UnknownNameError(OmplSlipError, ValueError):
    """An unknown name was given where one of a fixed set is expected; lists the valid ones."""


def unknown_name(kind: str, name: object, valid: "list[str] | tuple[str, ...]") -> UnknownNameError:
    """Build the error for an unknown ``name`` of ``kind``, listing the ``valid`` names and, when
    one is close (``difflib``, ignoring case), suggesting it."""
    import difflib

    message = f"unknown {kind} {name!r}; valid: {', '.join(valid)}"
    if isinstance(name, str):
        folded = {v.lower(): v for v in map(str, valid)}
        close = difflib.get_close_matches(name.lower(), list(folded), n=1, cutoff=0.6)
        if close:
            message += f"; did you mean {folded[close[0]]!r}?"
    return UnknownNameError(message)
