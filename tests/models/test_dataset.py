"""ompl_slip.models.dataset: reading slip datasets written by other tools."""

from __future__ import annotations

import numpy as np

from ompl_slip.models.dataset import read_dataset, synthetic_dataset, write_dataset


def test_a_utf8_bom_is_not_part_of_the_first_column_name(tmp_path):
    """Spreadsheet programs start UTF-8 CSV files with a byte-order mark (issue 13.8)."""
    plain = tmp_path / "plain.csv"
    write_dataset(synthetic_dataset(noise_sigma=0.0, seed=1), plain)
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    a, b = read_dataset(plain), read_dataset(bom)
    assert len(a) == len(b) > 0
    np.testing.assert_array_equal(a.slope, b.slope)
    np.testing.assert_array_equal(a.slip_angle, b.slip_angle)
