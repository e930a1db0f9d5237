"""The code blocks of README.md and docs/*.md run, and their sample outputs are what the code
prints today (docs/make_samples.py; regenerate them with ``python docs/make_samples.py``).

Each doc's blocks run in a fresh process (``make_samples.py --suite --check FILE``): the docs
seed OMPL's generator, which a process can do once."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("make_samples", ROOT / "docs" / "make_samples.py")
samples = importlib.util.module_from_spec(_spec)
sys.modules["make_samples"] = samples            # its dataclasses look their module up
_spec.loader.exec_module(samples)

ALL = [b for f in samples.FILES for b in samples.blocks(f)]
RUN = sorted({b.file for b in ALL if b.marker is None})


def test_every_block_runs_or_says_why_not():
    for b in ALL:
        if b.marker is not None:
            assert len(b.reason) > 10, f"{b.where}: a marker needs its reason"
        else:
            assert b.lang in ("python", "console", "json"), f"{b.where}: {b.lang!r} block without a marker"
    assert sum(b.marker is None for b in ALL) >= 14          # half of the docs' 31 blocks run here


def test_normalised_samples_keep_words_not_numbers():
    assert samples.normalise(["solve time        : 0.429 s", "path: 79 states, 7.8e-13 m"]) == \
        ["solve time : # s", "path: # states, # m"]


def test_console_blocks_split_into_commands_and_samples():
    b = samples.Block("x.md", 1, "console", "$ ompl-slip model --slope 10 \\\n    --heading 30\nout 1\nout 2\n"
                      "$ ompl-slip model --help   # a comment\n", 0, 0)
    first, second = b.commands()
    assert first.argv == ["ompl-slip", "model", "--slope", "10", "--heading", "30"]
    assert first.sample == ["out 1", "out 2"] and second.argv == ["ompl-slip", "model", "--help"]


@pytest.mark.parametrize("file", RUN)
def test_blocks_run_and_samples_match(file):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(ROOT / "docs" / "make_samples.py"), "--suite", "--check", file],
                          capture_output=True, text=True, env=env, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-4000:]
