"""Smoke test of examples/embed_in_ompl.py: both setups find exact, safe paths."""

from __future__ import annotations

import importlib.util
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "embed_in_ompl.py"


def load_example():
    spec = importlib.util.spec_from_file_location("embed_in_ompl", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_runs_both_setups(capsys):
    ex = load_example()
    assert ex.main(["--time", "30"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2
    for line in out:
        assert "status = Exact solution" in line
        rho = [float(part.split("=")[1]) for part in line.split(", ") if part.startswith("max_rho")]
        assert len(rho) == 2 and max(rho) < 1.0
