"""ompl_slip.outputs: atomic writes (a full disk stands in as a writer that fails after N bytes,
and as the kernel's file-size limit in a child process) and output validation before any work."""

from __future__ import annotations

import errno
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ompl_slip.errors import OutputError, ParameterError
from ompl_slip.outputs import atomic_path, atomic_write, check_outputs


class FullDisk:
    """A file wrapper that accepts ``capacity`` bytes, then fails as a full disk does (ENOSPC)."""

    def __init__(self, fh, capacity: int) -> None:
        self.fh, self.left = fh, capacity

    def write(self, data) -> int:
        if len(data) > self.left:
            self.fh.write(data[: self.left])
            self.left = 0
            raise OSError(errno.ENOSPC, "No space left on device")
        self.left -= len(data)
        return self.fh.write(data)


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.fixture
def old(tmp_path: Path) -> Path:
    p = tmp_path / "plan.json"
    p.write_text('{"old": true}\n')
    os.chmod(p, 0o640)
    return p


# -- atomic_write -------------------------------------------------------------------------------

def test_complete_write_replaces_the_file_and_keeps_its_mode(old: Path) -> None:
    with atomic_write(old) as fh:
        fh.write('{"new": true}\n')
        assert old.read_text() == '{"old": true}\n'    # not visible before the block ends
    assert old.read_text() == '{"new": true}\n'
    assert stat.S_IMODE(old.stat().st_mode) == 0o640
    assert _leftovers(old.parent) == []


def test_new_file_gets_the_umask_mode_not_mkstemps_0600(tmp_path: Path) -> None:
    old_mask = os.umask(0o027)
    try:
        with atomic_write(tmp_path / "new.txt") as fh:
            fh.write("x")
    finally:
        os.umask(old_mask)
    assert stat.S_IMODE((tmp_path / "new.txt").stat().st_mode) == 0o666 & ~0o027   # 0o640


@pytest.mark.parametrize("capacity", [0, 5, 4096])
def test_full_disk_leaves_the_old_file_and_no_temporary(old: Path, capacity: int) -> None:
    with pytest.raises(OutputError, match=r"plan\.json: cannot write the file: No space left on device; "
                                          "an existing file was left untouched"):
        with atomic_write(old, "wb") as fh:
            FullDisk(fh, capacity).write(b"x" * 10_000)
    assert old.read_text() == '{"old": true}\n'
    assert _leftovers(old.parent) == []


def test_any_exception_in_the_block_leaves_the_old_file(old: Path) -> None:
    with pytest.raises(KeyboardInterrupt):
        with atomic_write(old) as fh:
            fh.write("half")
            raise KeyboardInterrupt
    assert old.read_text() == '{"old": true}\n'
    assert _leftovers(old.parent) == []


def test_a_symlinked_target_is_written_through_and_stays_a_link(old: Path) -> None:
    link = old.parent / "link.json"
    link.symlink_to(old)
    with atomic_write(link) as fh:
        fh.write("through")
    assert link.is_symlink() and old.read_text() == "through"


def test_missing_folder_is_an_output_error(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="nowhere"):
        with atomic_write(tmp_path / "nowhere" / "f.txt") as fh:
            fh.write("x")


def test_kernel_file_size_limit_stands_in_for_a_full_disk(old: Path) -> None:
    """A real failing write(2): RLIMIT_FSIZE = 4096 bytes in a child (EFBIG, like ENOSPC)."""
    code = textwrap.dedent(f"""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, resource.RLIM_INFINITY))
        from ompl_slip.errors import OutputError
        from ompl_slip.outputs import atomic_write
        try:
            with atomic_write({str(old)!r}) as fh:
                fh.write("y" * 100_000)
        except OutputError as exc:
            print(exc)
            sys.exit(3)
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 3, proc.stderr
    assert "File too large" in proc.stdout
    assert old.read_text() == '{"old": true}\n'
    assert _leftovers(old.parent) == []


# -- atomic_path (writers that need a path) ----------------------------------------------------

def test_numpy_savez_writes_the_temporary_with_the_target_suffix(tmp_path: Path) -> None:
    target = tmp_path / "risk.npz"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.endswith(".npz")
        np.savez_compressed(tmp, a=np.arange(3))        # would append .npz to another suffix
    with np.load(target) as z:
        assert z["a"].tolist() == [0, 1, 2]
    assert _leftovers(tmp_path) == []


def test_verify_refuses_what_was_written(old: Path) -> None:
    def verify(p: Path) -> None:
        if p.stat().st_size < 100:
            raise ParameterError(f"{p}: truncated")

    with pytest.raises(ParameterError, match="truncated"):
        with atomic_path(old, verify=verify) as tmp:
            tmp.write_text("short")
    assert old.read_text() == '{"old": true}\n'
    assert _leftovers(old.parent) == []


def test_matplotlib_savefig_picks_the_format_from_the_temporary_name(tmp_path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure()
    try:
        with atomic_path(tmp_path / "f.svg") as tmp:
            fig.savefig(tmp)
    finally:
        plt.close(fig)
    assert (tmp_path / "f.svg").read_text().lstrip().startswith("<?xml")


# -- check_outputs ------------------------------------------------------------------------------

def test_valid_outputs_are_returned_by_argument(tmp_path: Path) -> None:
    got = check_outputs({"--output": (tmp_path / "a.JSON", (".json",)), "--plot": (None, (".png",))})
    assert got == {"--output": tmp_path / "a.JSON"}
    assert list(tmp_path.iterdir()) == []               # the probe file is gone


def test_unknown_extension_names_the_argument(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"^--plot .*f\.xyz: unknown extension '\.xyz'; "
                                             r"expected one of \.png, \.svg$"):
        check_outputs({"--output": (tmp_path / "m.json", (".json",)),
                       "--plot": (tmp_path / "f.xyz", (".png", ".svg"))})


def test_a_bare_extension_is_not_a_name(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="unknown extension"):
        check_outputs({"--output": (tmp_path / ".json", (".json",))})


def test_missing_folder(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"^--db .*: no such directory"):
        check_outputs({"--db": (tmp_path / "no" / "b.db", (".db",))})


def test_folder_and_special_files_are_refused(tmp_path: Path) -> None:
    (tmp_path / "d.json").mkdir()
    with pytest.raises(ParameterError, match=r"^--output .*d\.json: a directory"):
        check_outputs({"--output": (tmp_path / "d.json", (".json",))})
    with pytest.raises(ParameterError, match=r"^--output /dev/null: not a regular file"):
        check_outputs({"--output": ("/dev/null", None)})


def test_unwritable_folder_is_found_before_the_work(tmp_path: Path) -> None:
    """/proc/self is a folder no one (root included) can create files in."""
    if not Path("/proc/self").is_dir():
        pytest.skip("no /proc")
    with pytest.raises(ParameterError, match=r"^--output /proc/self/x\.json: cannot write in directory"):
        check_outputs({"--output": ("/proc/self/x.json", (".json",))})


def test_symlink_loop_is_named_as_such(tmp_path: Path) -> None:
    loop = tmp_path / "loop.json"
    loop.symlink_to(loop)
    with pytest.raises(ParameterError, match="Too many levels of symbolic links"):
        check_outputs({"--output": (loop, (".json",))})


def test_output_equal_to_an_input_after_links(tmp_path: Path) -> None:
    data = tmp_path / "d.csv"
    data.write_text("slope_deg\n")
    link = tmp_path / "alias.csv"
    link.symlink_to(data)
    with pytest.raises(ParameterError, match=r"^--output .*alias\.csv: the same file as the input "
                                             r"DATASET .*d\.csv; writing it would destroy the input"):
        check_outputs({"--output": (link, (".csv",))}, inputs={"DATASET": data})
    assert data.read_text() == "slope_deg\n"


def test_output_equal_to_an_input_by_hard_link(tmp_path: Path) -> None:
    mesh = tmp_path / "t.ply"
    mesh.write_bytes(b"ply\n")
    hard = tmp_path / "h.npz"
    os.link(mesh, hard)
    with pytest.raises(ParameterError, match="the same file as the input --terrain"):
        check_outputs({"--output": (hard, (".npz",))}, inputs={"--terrain": mesh})


def test_two_outputs_that_are_one_file(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"^--db .*x\.db: the same file as --output"):
        check_outputs({"--output": (tmp_path / "x.db", None), "--db": (tmp_path / "sub" / ".." / "x.db", None)})
