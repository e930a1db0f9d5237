"""Smoke test of examples/adaptive_traverse.py on slope15: both drives reported, the figure written
(with RRT's first solutions, ``--first-solution``: fast; the anytime drive is tested in
tests/ompl/planning/test_drive.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "adaptive_traverse.py"


def test_example_drives_both_modes_and_draws(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("adaptive_traverse_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--terrain", "slope15", "--seed", "1", "--first-solution", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    adaptive = next(ln for ln in out.splitlines() if "adaptive" in ln and "slope15" in ln)
    fixed = next(ln for ln in out.splitlines() if "fixed model" in ln)
    assert "arrived" in adaptive and "(safe)" in adaptive          # seed 1: measured 0.927
    assert "(UNSAFE)" in fixed                                      # seed 1: measured 1.474
    png = tmp_path / "adaptive_slope15.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
