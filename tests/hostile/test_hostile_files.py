"""Issue 34, classes 3, 5 and 6: special files, numeric types and unknown keys in the inputs.

Every file input refuses a FIFO and a device before opening it (a FIFO without a writer blocks
its reader forever, /dev/zero never ends): one line naming the file, exit 2.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ompl_slip.errors import ModelFileError, ParameterError
from ompl_slip.inputs import check_input_file, special_kind
from ompl_slip.models.slip_model import SlipModel, read_model_file
from ompl_slip.safety.uncertainty import InputUncertainty


def test_special_kind(fifo, tmp_path):
    regular = tmp_path / "f.json"
    regular.write_text("{}")
    assert special_kind(fifo) == "a FIFO (named pipe)"
    assert special_kind("/dev/zero") == "a character device"
    assert special_kind(regular) is None and special_kind(tmp_path) is None and special_kind(tmp_path / "no") is None
    with pytest.raises(ParameterError, match=r"pipe.json: is a FIFO \(named pipe\), not a regular file: not a plan"):
        check_input_file(fifo, "plan")


@pytest.mark.parametrize("special", ["fifo", "/dev/zero"])
@pytest.mark.parametrize("argv", [
    lambda f: ["robustness", f, "--scenario", "slope15", "--slope-sigma", "2"],
    lambda f: ["fit", f, "--output", "{tmp}/m.json"],
    lambda f: ["model", "--slope", "5", "--heading", "0", "--omega", "1", "--mass", "50", "--slip-model", f],
    lambda f: ["riskmap", "--terrain", f],
    lambda f: ["campaign", f, "--output", "{tmp}/t.csv"],
    lambda f: ["plan", "--scenario", "slope15", "--slope-sigma-raster", f],
    lambda f: ["drive", "--scenario", "slope15", "--truth-model", f],
    lambda f: ["fleet", f, "--output", "{tmp}/f.json"],
], ids=["robustness", "fit", "slip-model", "terrain", "campaign", "sigma-raster", "truth-model", "fleet"])
def test_every_file_input_refuses_special_files(special, argv, fifo, tmp_path, cli, usage_error):
    path = str(fifo) if special == "fifo" else special
    if special == "fifo" and argv(path)[0] in ("campaign", "fleet"):   # a spec file's name says its format
        fifo.rename(tmp_path / "pipe.yaml")
        path = str(tmp_path / "pipe.yaml")
    code, _, err = cli([a.replace("{tmp}", str(tmp_path)) for a in argv(path)])
    usage_error(code, err, "not a regular file")
    assert path in err


def test_complex_boolean_and_ragged_sigma_rasters():
    with pytest.raises(ParameterError, match="must hold real numbers.*complex128"):
        InputUncertainty(slope=np.ones((3, 3)) * (1 + 1j))
    with pytest.raises(ParameterError, match="must hold real numbers.*bool"):
        InputUncertainty(slope=np.ones((3, 3), dtype=bool))
    with pytest.raises(ParameterError, match="ragged"):
        InputUncertainty(slope=[[1.0, 2.0], [3.0]])
    with pytest.raises(ParameterError, match=r"values <= 90 deg \(ompl_slip.safety.uncertainty.MAX_SIGMA\), got 1e\+308"):
        InputUncertainty(slope=np.full((2, 2), 1e308))
    with pytest.raises(ParameterError, match="heading sigma .* at most 360 deg"):
        InputUncertainty(heading=1e308)


@pytest.mark.parametrize("dtype", ["complex128", "bool"])
def test_cli_refuses_non_real_sigma_rasters(dtype, tmp_path, cli, usage_error):
    raster = tmp_path / "sigma.npy"
    np.save(raster, np.ones((200, 200), dtype=dtype))
    code, _, err = cli(["plan", "--scenario", "slope15", "--slope-sigma-raster", str(raster)])
    usage_error(code, err, f"--slope-sigma-raster {raster}: slope sigma raster must hold real numbers")


def test_unknown_model_file_keys_are_refused(tmp_path, cli, usage_error):
    doc = SlipModel().to_dict()
    doc["refrence_mass_kg"] = 20
    path = tmp_path / "m.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match=r"unknown key\(s\) 'refrence_mass_kg'; valid: format, version, a, b, "
                                             r"reference_mass_kg"):
        read_model_file(path)
    for argv in (["model", "--slope", "5", "--heading", "0", "--omega", "1", "--mass", "50", "--slip-model", str(path)],
                 ["drive", "--scenario", "slope15", "--truth-model", str(path)]):
        code, _, err = cli(argv)
        usage_error(code, err, "unknown key(s) 'refrence_mass_kg'")


def test_csv_rows_with_more_cells_than_the_header(tmp_path, cli, usage_error):
    from ompl_slip.models.dataset import read_dataset, synthetic_dataset, write_dataset
    from ompl_slip.errors import DatasetError

    path = tmp_path / "d.csv"
    write_dataset(synthetic_dataset(), path)
    lines = path.read_text().splitlines()
    lines[5] += ",0.3"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=r"d.csv: row 5 \(line 6\): 7 cells, the header has 6"):
        read_dataset(path)


def test_a_dataset_beyond_the_size_cap_is_refused_unread(tmp_path):
    from ompl_slip.models.dataset import read_dataset, synthetic_dataset, write_dataset
    from ompl_slip.errors import DatasetError

    path = tmp_path / "d.csv"
    write_dataset(synthetic_dataset(), path)          # 840 rows, ~60 kB
    with pytest.raises(DatasetError, match=r"d.csv: 0.0[0-9]+ MiB, larger than the limit 0.000954 MiB \(ompl_slip.models.dataset."
                                           r"MAX_DATASET_BYTES"):
        read_dataset(path, max_bytes=1000)
    assert len(read_dataset(path)) == 840


def test_a_campaign_site_file_that_is_a_fifo(fifo, tmp_path, cli, usage_error):
    """The site's terrain is hashed (the campaign's identity) and loaded: neither may block."""
    spec = tmp_path / "c.json"
    spec.write_text(json.dumps({"terrains": [{"name": "pipe", "file": str(fifo), "start": [1, 1, 0],
                                              "goal": [2, 2]}], "seeds": 1, "time_limit": 1}))
    code, _, err = cli(["campaign", str(spec), "--output", str(tmp_path / "t.csv"), "--no-progress"])
    usage_error(code, err, "is a FIFO (named pipe), not a regular file: not a terrain file")
