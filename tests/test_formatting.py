"""Numbers on the screen (ompl_slip.formatting): coordinates in fixed point, risks that never
round up to their threshold, declared errors in words."""

import pytest

from ompl_slip.formatting import coord, risk, sigmas
from ompl_slip.safety.uncertainty import InputUncertainty


@pytest.mark.parametrize("value, text", [
    (4212345.6789, "4212345.679"),   # a UTM northing: ':g' printed 4.21235e+06
    (500010.25, "500010.25"), (10.0, "10"), (4.9, "4.9"), (-0.0001, "0"), (-3.5, "-3.5")])
def test_coord_is_fixed_point(value, text):
    assert coord(value) == text


@pytest.mark.parametrize("value, text", [
    (0.5, "0.5000"), (0.99996, "0.99996"),            # ':.4f' printed 1.0000 for a safe 0.99996
    (0.9999999, "0.9999999"), (1.0 - 1e-14, "< 1"),   # below 1 at every place shown: "< 1"
    (1.2, "1.2000"), (1.0, "1.0000")])
def test_risk_below_one_never_reads_as_one(value, text):
    assert risk(value) == text


def test_sigmas_in_words():
    assert sigmas(InputUncertainty(slope=2.0, mass=10.0)) == "sigma slope 2 deg, mass 10 kg"
    assert sigmas(InputUncertainty(speed=0.05, heading=3)) == "sigma heading 3 deg, speed 5 %"
    assert sigmas(InputUncertainty()) == "none"
