"""Files users give the package: refuse what is not a regular file before reading it.

A FIFO blocks its reader until someone writes to it (forever, for a typo), ``/dev/zero`` and
``/dev/urandom`` never end, a socket cannot be opened at all: none of them is a plan, a dataset,
a model, a campaign or a terrain. Every reader of an input file calls :func:`check_input_file`
first, which looks at the file's kind without opening it (opening a FIFO for reading blocks);
a missing file and a folder are left to the reader, which says so in its own words.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

from ompl_slip.errors import ParameterError

__all__ = ["check_input_file", "read_spec_file", "special_kind"]


def special_kind(path: "str | os.PathLike[str]") -> "str | None":
    """What ``path`` is when it is neither a regular file nor a folder ("a FIFO", "a character
    device", ...), following symbolic links; None for a regular file, a folder or a missing path."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):       # missing, a link loop, a NUL in the name: the reader says so
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    for test, kind in ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "a special file"


def check_input_file(path: "str | os.PathLike[str]", what: str = "file", error: Any = ParameterError) -> None:
    """Raise ``error`` (one line naming the path) if ``path`` is a FIFO, a device or a socket.

    Parameters
    ----------
    path : str or path-like
        The input file.
    what : str
        What the file should be ("plan file", "dataset"), for the message.
    error : type
        The error class the reader raises for its files (``DatasetError``, ``TerrainError``...).
    """
    kind = special_kind(path)
    if kind is not None:
        raise error(f"{os.fspath(path)}: is {kind}, not a regular file: not a {what}")


def read_spec_file(path: "str | os.PathLike[str]", what: str) -> Any:
    """The document of a spec file: ``.json``, or ``.yaml`` / ``.yml`` (needs PyYAML, in the
    ``campaign`` extra). Campaign files and fleet specs are read by it.

    Raises
    ------
    ParameterError
        One line naming the file: not a regular file, unknown type, unreadable, not text, or
        malformed (``what`` names the kind of spec: "campaign file", "fleet spec").
    """
    p = Path(os.fspath(path))
    check_input_file(p, what)
    suffix = p.suffix.lower()
    if suffix not in (".json", ".yaml", ".yml"):
        raise ParameterError(f"{p}: unknown {what} type {p.suffix or '(none)'!r}; expected .json, .yaml or .yml")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ParameterError(f"{p}: not a text file") from None
    if suffix == ".json":
        try:
            return json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise ParameterError(f"{p}: malformed JSON ({str(exc).splitlines()[0] if str(exc) else 'too deep'})") from None
    try:
        import yaml
    except ImportError:
        raise ParameterError(f"{p}: reading YAML needs PyYAML (pip install 'ompl-slip[campaign]'), "
                             f"or write the {what} as JSON") from None
    try:
        return yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError) as exc:
        raise ParameterError(f"{p}: malformed YAML ({str(exc).splitlines()[0]})") from None
