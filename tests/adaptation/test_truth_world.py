"""ompl_slip.adaptation.truth_world: the true soil drives the rover, telemetry and faults (pure: no OMPL)."""

from __future__ import annotations

import math

import pytest

from ompl_slip import SlipModel
from ompl_slip.errors import ParameterError
from ompl_slip.adaptation.truth_world import TruthWorld, looser


def test_looser_scales_the_amplitudes_only():
    m = looser(SlipModel(), 1.4)
    assert m.a[0] == pytest.approx(0.3988 * 1.4) and m.b[0] == pytest.approx(0.4255 * 1.4)
    assert m.a[1:] == SlipModel().a[1:] and m.b[1:] == SlipModel().b[1:]
    with pytest.raises(ParameterError, match="factor"):
        looser(SlipModel(), 0.0)


def test_uphill_step_slips_as_the_true_model_says(slope15):
    """Straight up the 15 deg ramp at 1 rad/s for 0.25 s without noise: the rover advances
    v (1 - s) h with s the true model's slip ratio (here 1.4 x Table 2's amplitude)."""
    truth = looser(SlipModel(), 1.4)
    world = TruthWorld(slope15, truth, model_error=(0.0, 0.0), measurement_noise=(0.0, 0.0))
    (x, y, yaw), tel = world.step((10.0, 8.0, math.pi / 2), (1.0, 1.0), 0.25, 0.0)
    s, beta = truth.slip(math.radians(15.0), 0.0, 1.0, 50.0)
    assert tel.true_slip_ratio == pytest.approx(s) and tel.slip_ratio == pytest.approx(s)
    assert y - 8.0 == pytest.approx(0.168 * 1.0 * (1.0 - s) * 0.25, rel=1e-9)   # on the fall line: no drift
    assert tel.slope == pytest.approx(math.radians(15.0), abs=1e-9) and tel.omega == 1.0
    assert tel.true_rho_s == pytest.approx(s / 0.1 + 0.1 * 1.1588, rel=1e-3)   # Eq. 13 at alpha 0.7


def test_same_seed_same_noise_and_faults(slope15):
    world = TruthWorld(slope15, SlipModel(), seed=4, faults=[(0.5, 1.0, "stuck"), (1.0, 1.5, "nan")])
    a = [world.step((10.0, 8.0, math.pi / 2), (1.0, 1.0), 0.25, t)[1] for t in (0.0, 0.5, 1.0)]
    world = world.reset()
    b = [world.step((10.0, 8.0, math.pi / 2), (1.0, 1.0), 0.25, t)[1] for t in (0.0, 0.5, 1.0)]
    assert a == b or all((x.slip_ratio == y.slip_ratio) or (math.isnan(x.slip_ratio) and math.isnan(y.slip_ratio))
                         for x, y in zip(a, b))
    assert a[1].fault == "stuck" and a[1].slip_ratio == 1.0
    assert a[2].fault == "nan" and math.isnan(a[2].slip_ratio)


def test_bad_faults_and_noise_are_refused(slope15):
    with pytest.raises(ParameterError, match="faults"):
        TruthWorld(slope15, SlipModel(), faults=[(1.0, 0.0, "stuck")])
    with pytest.raises(ParameterError, match="faults"):
        TruthWorld(slope15, SlipModel(), faults=[(0.0, 1.0, "melted")])
    with pytest.raises(ParameterError, match="model_error"):
        TruthWorld(slope15, SlipModel(), model_error=(0.1,))
