"""What the command line prints reads right for a newcomer (issue 32.6): no option prefixes,
scenario names forgiving of case, UTM coordinates in fixed point, risks that do not read as
their threshold, declared errors in the header, nodata not blamed on the slope, an honest ETA."""

import numpy as np
import pytest

from ompl_slip.errors import PlanningError, UnknownNameError
from ompl_slip.terrain.scenarios import load_scenario

UTM_X, UTM_Y = 500000.0, 4200000.0   # a UTM-like north-west corner, m


def test_option_prefixes_are_refused(cli, usage_error):
    code, out, err = cli(["model", "--slope", "10", "--head", "30", "--speed", "0.2", "--mass", "60"])
    assert code == 2 and "--head" in err and "Traceback" not in err   # --head was --heading before
    assert cli(["model", "--slope", "10", "--heading", "30", "--speed", "0.2", "--mass", "60"])[0] == 0


def test_scenario_names_ignore_case_and_suggest():
    assert load_scenario("Slope15").name == "slope15"
    with pytest.raises(UnknownNameError, match=r"unknown scenario 'slop15'; valid: .*; did you mean 'slope15'\?"):
        load_scenario("slop15")
    with pytest.raises(UnknownNameError, match=r"unknown scenario 'moon'; valid: [a-z0-9_, ]+$"):
        load_scenario("moon")                       # nothing close: no suggestion


@pytest.fixture(scope="module")
def utm_tif(tmp_path_factory):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import from_origin

    path = tmp_path_factory.mktemp("utm") / "dem.tif"
    z = np.full((24, 16), 100.0)                   # level ground, 8 m x 12 m of 0.5 m pixels
    with rasterio.open(path, "w", driver="GTiff", height=24, width=16, count=1, dtype="float64",
                       crs="EPSG:32633", transform=from_origin(UTM_X, UTM_Y, 0.5, 0.5)) as f:
        f.write(z, 1)
    return path


def test_utm_header_and_declared_errors(cli, utm_tif):
    x, y0, y1 = UTM_X + 4.0, UTM_Y - 10.0, UTM_Y - 4.0
    code, out, err = cli(["plan", "--terrain", str(utm_tif), "--start", str(x), str(y0), "90",
                          "--goal", str(x), str(y1), "--time", "2", "--seed", "1",
                          "--slope-sigma", "1", "--mass-sigma", "5"])
    assert code == 0, err
    assert "start (500004, 4199990, 90 deg), goal (500004, 4199996)" in out, out   # was 4.2e+06
    assert "e+06" not in out
    assert "input errors      : sigma slope 1 deg, mass 5 kg" in out
    risks = next(line for line in out.splitlines() if line.startswith("max risks"))
    assert risks.endswith("(safe below 1)") and "threshold" not in risks


def test_utm_errors_in_fixed_point(utm_tif):
    from ompl_slip import Problem, Terrain

    t = Terrain.load(utm_tif)
    # the cells span the posts (pixel centres): half a 0.5 m pixel inside the file's 8 m x 12 m
    with pytest.raises(PlanningError, match=r"start \(500004, 4199000\) is outside the terrain's bounds "
                                            r"x in \[500000\.25, 500007\.75\), y in \[4199988\.25, 4199999\.75\)"):
        Problem(t, (UTM_X + 4.0, UTM_Y - 1000.0, 0.0), (UTM_X + 4.0, UTM_Y - 4.0))


def test_riskmap_says_nodata_not_steep(cli, tmp_path):
    z = np.full((40, 40), 1.0)
    z[18:22, 18:22] = np.nan                       # a nodata hole in level ground
    np.save(tmp_path / "hole.npy", z)
    code, out, err = cli(["riskmap", "--terrain", str(tmp_path / "hole.npy"), "--cell-size", "0.25"])
    assert code == 0, err
    line = next(s for s in out.splitlines() if s.startswith("traversable"))
    # level ground: nothing is steep; the DEM's cells are the patches between its posts, so the 5 x 5
    # patches that meet the 4 x 4 missing posts are no ground (not ground with an unbounded set)
    assert "0.0 % steeper than the model's 20 deg domain" in line and "beside nodata" not in line, line
    assert "39 x 39 cells of 0.25 m, 1496 with ground" in out      # 39 x 39 - 25 = 1496


def test_benchmark_eta_counts_the_planners_still_to_run():
    """RRT's five 0.2 s runs, then SST's five runs of the whole 10 s limit: after RRT the mean
    over the runs so far said "~1 s left"; SST has not run, so count its runs at the limit."""
    import io

    from ompl_slip.cli.benchmark import _ProgressBar
    from ompl_slip.ompl.benchmark.run import BenchmarkProgress

    bar = _ProgressBar(stream=io.StringIO(), time_limit=10.0)
    p = None
    for k in range(5):
        bar(BenchmarkProgress(done=k, total=10, planner="RRT", run=k, runs_per_planner=5,
                              elapsed=0.2 * k, finished=False))
        p = BenchmarkProgress(done=k + 1, total=10, planner="RRT", run=k, runs_per_planner=5,
                              elapsed=0.2 * (k + 1), finished=True)
        bar(p)
    assert bar.eta(p) == pytest.approx(5 * 10.0)           # SST: 5 runs x 10 s; RRT: none left
    assert "~50 s left" in bar.stream.getvalue()


@pytest.mark.parametrize("argv, message", [
    (["plan", "--json", "--start", "1", "1", "0"], "one of the arguments --terrain --scenario is required"),
    (["plan", "--scenario", "slope15", "--alpha", "2", "--json"], "--alpha must lie in the open interval (0, 1)"),
    (["model", "--slope", "10", "--heading", "0", "--speed", "0.2", "--mass", "-5", "--json"], "--mass"),
])
def test_json_errors_are_one_document_on_stdout(cli, argv, message):
    """A script reading ``--json`` output gets one JSON object for a usage or input error too
    (exit 2 and the one-line message on stderr as without --json)."""
    import json

    code, out, err = cli(argv)
    assert code == 2 and message in err and "Traceback" not in err
    lines = out.strip().splitlines()
    assert len(lines) == 1, out
    doc = json.loads(lines[0])
    assert doc["status"] == "error" and doc["exit_code"] == 2 and message in doc["error"]
    argv.remove("--json")
    code, out, err = cli(argv)
    assert code == 2 and out == "" and message in err
