"""Hostile fixtures of round three (issue 34): a seeded plan file to corrupt, FIFOs, devices.

The FIFO of ``fifo`` has no writer: a reader that opens it blocks forever, so a test that
reaches the open hangs (pytest's own timeout is not installed; the refusal must come first).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def aware_plan(tmp_path_factory) -> Path:
    """A plan file of slope15 (seed 3) with a declared slope error of 2 deg and mass error of 10 kg."""
    from ompl_slip.cli import main

    path = tmp_path_factory.mktemp("hostile") / "aware.json"
    assert main(["plan", "--scenario", "slope15", "--seed", "3", "--slope-sigma", "2", "--mass-sigma", "10",
                 "-o", str(path)]) == 0
    return path


@pytest.fixture
def corrupt_plan(aware_plan, tmp_path):
    """``corrupt_plan(edit) -> path``: a copy of the aware plan with ``edit(doc)`` applied."""

    def make(edit):
        doc = json.loads(aware_plan.read_text())
        edit(doc)
        path = tmp_path / "bad.json"
        path.write_text(json.dumps(doc))
        return path

    return make


@pytest.fixture
def fifo(tmp_path) -> Path:
    """A named pipe nobody writes to (Linux/macOS)."""
    path = tmp_path / "pipe.json"
    os.mkfifo(path)
    return path
