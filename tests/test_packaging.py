"""What the README says of the package's extras holds in pyproject.toml."""

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _names(reqs):
    return {re.split(r"[\[<>=!~ ]", r, maxsplit=1)[0].lower() for r in reqs}


def test_test_extra_includes_the_dem_and_campaign_extras():
    """README: "the test extra includes both" (the dem and campaign extras); bokeh was missing,
    so a campaign in a test install warned "no dashboard"."""
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    missing = (_names(extras["dem"]) | _names(extras["campaign"])) - _names(extras["test"])
    assert not missing, f"the test extra lacks {sorted(missing)}"
    assert "the test extra includes both" in (ROOT / "README.md").read_text()
