"""Issue 34, classes 4, 8 and 10: huge numbers, the contracts of the outputs, drive budgets."""

from __future__ import annotations

import errno
import json
import warnings

import pytest

from ompl_slip.errors import OutputError
from ompl_slip.outputs import atomic_write


@pytest.mark.parametrize("argv, message", [
    (["plan", "--scenario", "slope15", "--mass-sigma", "1e308"], "--mass-sigma must be at most 1e+06 kg"),
    (["plan", "--scenario", "slope15", "--speed-sigma", "1e308"], "--speed-sigma must be at most 10"),
    (["plan", "--scenario", "slope15", "--slope-sigma", "1e308"], "--slope-sigma must be at most 90 deg"),
    (["drive", "--scenario", "slope15", "--truth-looser", "1.4", "--prior-sd", "1e300"],
     "--prior-sd must be at most 10"),
    (["drive", "--scenario", "slope15", "--truth-looser", "1e308"], "--truth-looser must be at most 100"),
    (["drive", "--scenario", "slope15", "--truth-looser", "1.4", "--replan-budget", "1e-9"],
     "--replan-budget must be at least 0.05 s"),
    (["drive", "--scenario", "slope15", "--truth-looser", "1.4", "--time", "1e-9"], "--time must be at least 0.05 s"),
])
def test_huge_and_tiny_numbers_are_blamed_on_the_flag(argv, message, cli, usage_error):
    code, out, err = cli(argv)
    usage_error(code, err, message)
    assert out == ""


def test_a_campaign_with_a_huge_sigma_is_one_error(tmp_path, cli, usage_error):
    spec = tmp_path / "c.json"
    spec.write_text(json.dumps({"terrains": [{"scenario": "slope15"}], "seeds": 1, "time_limit": 1}))
    code, _, err = cli(["campaign", str(spec), "--output", str(tmp_path / "t.csv"), "--slope-sigma", "1e308",
                        "--no-progress"])
    usage_error(code, err, "--slope-sigma must be at most 90 deg")
    assert not (tmp_path / "t.csv").exists()


def test_plan_json_prints_one_object_when_no_safe_path_exists(cli):
    """8 deg of slope error leaves no safe path on slope15 (test_cli_robustness): exit 1, one JSON
    object on stdout all the same, the reason on stderr."""
    code, out, err = cli(["plan", "--scenario", "slope15", "--slope-sigma", "8", "--json"])
    assert code == 1 and "no safe path" in err
    doc = json.loads(out)
    assert out.count("\n") == 1 and doc["solved"] is False and doc["status"] == "Goal unreachable"
    assert doc["duration_lower_bound_s"] is None        # inf in strict JSON
    assert doc["uncertainty"]["slope_deg"] == 8.0


def test_a_tiny_sigma_raises_no_numpy_warning(cli):
    """--slope-sigma 1e-300: amplitudes of 1e-310 divide to inf (the limit omega_max), silently."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        code, out, err = cli(["plan", "--scenario", "slope15", "--slope-sigma", "1e-300", "--seed", "1", "--json"])
    assert code in (0, 1) and "Warning" not in err
    json.loads(out)


def test_a_full_disk_is_said_once(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")
    with pytest.raises(OutputError) as info:
        with atomic_write(target, what="the plan") as fh:
            fh.write("new")
            raise OSError(errno.ENOSPC, "No space left on device")
    text = str(info.value)
    assert text.count("No space left on device") == 1 and text.count("cannot write") == 1, text
    assert target.read_text() == "old"


@pytest.mark.parametrize("control", [[float("inf"), 1.0], [1e308, 1e308], [float("nan"), 0.0]])
def test_infinite_controls_are_one_error_without_numpy_warnings(control, slope15):
    import math

    import numpy as np

    from ompl_slip import Problem
    from ompl_slip.errors import ParameterError

    problem = Problem(slope15, (10.0, 3.0, math.pi / 2), (10.0, 17.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(ParameterError, match="controls must be finite real numbers of magnitude at most 1e"):
            problem.verify(np.array([[10.0, 3.0, math.pi / 2], [10.0, 3.1, math.pi / 2]]), np.array([control]),
                           np.array([0.25]))
