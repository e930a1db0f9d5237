"""Files users own: validated before the work, written whole or not at all.

Two pieces, used by everything that writes a user's file (the CLI, ``PlanResult.to_json``,
``SlipModel.save``, risk maps, benchmark logs and databases, plots):

* :func:`check_outputs` validates a set of named output paths *before any work*: a known
  extension per argument, an existing writable parent folder (probed by creating and removing a
  temporary file there, so read-only mounts and folders are found even for root), not an existing
  folder or special file, and not the same file as any input or as another output after resolving
  links (``os.path.realpath``, and ``os.path.samefile`` for hard links). It raises
  :class:`~ompl_slip.errors.ParameterError` naming the argument (``--output``, ``path``...).
* :func:`atomic_write` (an open file) and :func:`atomic_path` (a temporary path, for writers that
  open the file themselves: ``numpy.savez``, ``matplotlib``'s ``savefig``, OMPL's
  ``saveResultsToFile``) write to a temporary file in the target's folder (``tempfile.mkstemp``,
  so no other user can pre-create or swap it), flush and ``fsync`` it, and ``os.replace`` it onto
  the target only when the block finished without an exception (and, for :func:`atomic_path`,
  the optional ``verify`` callable accepted the temporary file). On any failure the temporary file
  is removed and an existing target is left exactly as it was; an ``OSError`` (a full disk, a
  vanished folder) becomes an :class:`~ompl_slip.errors.OutputError` naming the file.

Permissions: a replaced file keeps its mode; a new file gets ``0o666`` less the process umask,
what ``open(path, "w")`` would have given (``mkstemp`` alone would leave it ``0o600``). A target
that is a symbolic link is written through: the link stays and the file it points to is replaced.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Collection, Iterator, Mapping
from pathlib import Path
from typing import IO, Any, Callable

from ompl_slip.errors import OutputError, ParameterError

__all__ = ["atomic_write", "atomic_path", "check_outputs", "check_output"]


def _umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux /proc)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)           # portable fallback (briefly changes the process umask)
    os.umask(old)
    return old


def _target(path: "str | os.PathLike[str]") -> Path:
    """The file that will really be replaced: ``path`` with symbolic links resolved."""
    return Path(os.path.realpath(os.fspath(path)))


def _suffix(path: Path) -> str:
    """Every suffix of ``path`` (``.tar.gz``), so writers that look at the name see the same one."""
    return "".join(path.suffixes) if path.suffixes else ""


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (best effort: not every OS can open a folder)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _write_error(path: Path, exc: OSError, what: str) -> OutputError:
    reason = exc.strerror or str(exc)
    return OutputError(f"{path}: cannot write {what}: {reason}; an existing file was left untouched")


@contextlib.contextmanager
def atomic_path(path: "str | os.PathLike[str]", verify: "Callable[[Path], None] | None" = None, *,
                what: str = "the file") -> Iterator[Path]:
    """A temporary path next to ``path``; it replaces ``path`` when the block succeeds.

    For writers that open the file by name (``numpy.savez``, ``Figure.savefig``, OMPL's
    ``Benchmark.saveResultsToFile``). The temporary file already exists (empty, created by
    ``mkstemp``) and has the target's suffixes, so a writer that picks the format from the name,
    or appends a missing ``.npz``, writes exactly that file.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    verify : callable, optional
        Called with the temporary path after the block and before the rename; it raises (any
        exception) to refuse what was written, which then never reaches ``path``.
    what : str
        What the file is, for the error message (``"model file"``: "cannot write model file").

    Raises
    ------
    OutputError
        An ``OSError`` while writing, syncing or renaming (names ``path``). Other exceptions from
        the block or from ``verify`` propagate unchanged. In every case the temporary file is
        removed and an existing ``path`` is untouched.
    """
    target = _target(path)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=_suffix(target) or ".tmp",
                                        dir=target.parent)
    except OSError as exc:
        raise _write_error(target, exc, what) from None
    os.close(fd)
    tmp = Path(tmp_name)
    done = False
    try:
        try:
            yield tmp
            if verify is not None:
                verify(tmp)
            try:
                mode = stat.S_IMODE(os.stat(target).st_mode)
            except FileNotFoundError:
                mode = 0o666 & ~_umask()
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
            os.chmod(tmp, mode)
            os.replace(tmp, target)
            done = True
        except OutputError:             # already said (atomic_write's): an OSError too, not wrapped twice
            raise
        except OSError as exc:
            raise _write_error(target, exc, what) from None
        _fsync_dir(target.parent)
    finally:
        if not done:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


@contextlib.contextmanager
def atomic_write(path: "str | os.PathLike[str]", mode: str = "w", *, encoding: "str | None" = None,
                 newline: "str | None" = None, what: str = "the file") -> Iterator[IO[Any]]:
    """An open file whose content replaces ``path`` only when the block succeeds.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    mode : {"w", "wb"}
        Text (UTF-8 unless ``encoding`` says otherwise) or binary.
    encoding, newline : str, optional
        As for :func:`open` (text mode only).
    what : str
        What the file is, for the error message.

    Raises
    ------
    OutputError
        An ``OSError`` while writing (a full disk), syncing or renaming; names ``path``. The
        temporary file is removed and an existing ``path`` is untouched, whatever the exception.

    Examples
    --------
    >>> with atomic_write("plan.json") as fh:          # doctest: +SKIP
    ...     fh.write(text)
    """
    if mode not in ("w", "wb"):
        raise ParameterError(f"mode must be 'w' or 'wb', got {mode!r}")
    if mode == "w" and encoding is None:
        encoding = "utf-8"
    with atomic_path(path, what=what) as tmp:
        try:
            with open(tmp, mode, encoding=encoding, newline=newline) as fh:
                yield fh
                fh.flush()
        except OutputError:
            raise
        except OSError as exc:
            raise _write_error(_target(path), exc, what) from None


def _lower_name(path: Path) -> str:
    return path.name.lower()


def _same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` are one file: the same path after resolving links, or hard links."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:                     # one of them does not exist (yet)
        return False


def check_output(argument: str, path: "str | os.PathLike[str]",
                 extensions: "Collection[str] | None" = None) -> Path:
    """Validate one output path (see :func:`check_outputs`); return it as a ``Path``."""
    p = Path(os.fspath(path))
    name = _lower_name(p)
    if not name or name in (".", ".."):
        raise ParameterError(f"{argument} {p}: not a file name")
    if extensions:
        exts = tuple(e.lower() for e in extensions)
        if not any(name.endswith(e) and len(name) > len(e) for e in exts):
            got = "".join(p.suffixes) or "(none)"
            raise ParameterError(f"{argument} {p}: unknown extension {got!r}; expected one of "
                                 f"{', '.join(exts)}")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except OSError as exc:              # a symlink loop, a name too long, a permission problem
        raise ParameterError(f"{argument} {p}: {exc.strerror or exc}") from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ParameterError(f"{argument} {p}: {kind}; give a file name")
    folder = _target(p).parent
    if not folder.is_dir():
        raise ParameterError(f"{argument} {p}: no such directory {folder}")
    try:                                # the real test: can a file be created there?
        fd, probe = tempfile.mkstemp(prefix=".ompl-slip-probe.", dir=folder)
    except OSError as exc:
        raise ParameterError(f"{argument} {p}: cannot write in directory {folder}: "
                             f"{exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)
    return p


def check_outputs(outputs: "Mapping[str, tuple[str | os.PathLike[str] | None, Collection[str] | None]]",
                  inputs: "Mapping[str, str | os.PathLike[str] | None] | None" = None) -> dict[str, Path]:
    """Validate every output before any work; return ``{argument: Path}`` of those given.

    Parameters
    ----------
    outputs : mapping
        ``{argument: (path or None, extensions or None)}``, e.g.
        ``{"--output": (args.output, (".json",)), "--plot": (args.plot, (".png", ".svg"))}``.
        ``None`` paths are skipped; ``None`` extensions accept any name. Extensions are compared
        case-insensitively against the end of the file name (``".tar.gz"`` works).
    inputs : mapping, optional
        ``{argument: path or None}`` of the files the command reads; an output may not be any of
        them.

    Raises
    ------
    ParameterError
        Naming the argument: an unknown extension; a missing or unwritable parent folder; a path
        that is a folder or a special file (``/dev/null``); an output that is an input or another
        output (after resolving links, hard links included).
    """
    checked: dict[str, Path] = {}
    for argument, (path, extensions) in outputs.items():
        if path is None:
            continue
        p = check_output(argument, path, extensions)
        for other, q in checked.items():
            if _same_file(p, q):
                raise ParameterError(f"{argument} {p}: the same file as {other} {q}; give two "
                                     "different files")
        checked[argument] = p
    for in_arg, in_path in (inputs or {}).items():
        if in_path is None:
            continue
        for argument, p in checked.items():
            if _same_file(p, Path(os.fspath(in_path))):
                raise ParameterError(f"{argument} {p}: the same file as the input {in_arg} "
                                     f"{in_path}; writing it would destroy the input")
    return checked
