"""Issue 34, class 9, by structure (the times are in benchmarks/bench_scale.py): a campaign's
first run is submitted before any lower bound, cases that pose the same bound share one task;
a large fit screens its starts on a subsample and refines the best on every row; a large CSV is
parsed by numpy with the same values and the same errors as row by row."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_slip.campaign import Campaign, Case, Site
from ompl_slip.campaign import engine
from ompl_slip.campaign.run import failed_outcome


def _quick(run, terrain, keep_path):
    """A run that comes back at once (a failure row, not retried)."""
    return failed_outcome(run, "not run")


class _Recording(engine.LocalExecutor):
    def __init__(self):
        super().__init__(1)
        self.order = []

    def submit(self, task, run, terrain, keep_path, attempt):
        self.order.append((task.__name__, run.case_index))
        return super().submit(task, run, terrain, keep_path, attempt)


def test_the_first_run_goes_before_any_bound_and_equal_bounds_are_shared(monkeypatch):
    monkeypatch.setattr(engine, "case_bound", lambda run, terrain, keep_path=False: 100.0)
    campaign = Campaign(sites=(Site("slope15", scenario="slope15"),), seeds=(0, 1), time_limit=1.0,
                        cases=(Case("a", mass=20.0), Case("b", mass=20.0, planner="KPIECE1"), Case("c", mass=30.0)))
    problems = campaign.load_sites()
    runs = campaign.runs(problems)
    ex = _Recording()
    with ex:
        out = engine.execute_runs(runs, {n: p.terrain for n, p in problems.items()}, ex, bounds=True, retries=0,
                                  task=_quick)
    assert ex.order[0] == ("_quick", 0)
    bounds = [case for name, case in ex.order if name != "_quick"]
    assert bounds == [0, 2]         # "b" differs from "a" by its planner only: the same bound problem
    assert len(out) == 6 and all(o.row["duration_lower_bound_s"] == 100.0 for o in out.values())


def test_a_large_fit_screens_its_starts_and_refines_on_every_row():
    from ompl_slip.models.dataset import synthetic_dataset
    from ompl_slip.models.fitting import fit_slip_model

    data = synthetic_dataset(noise_sigma=0.02, seed=1)          # Table 1's grid: 840 rows
    stages = []
    screened = fit_slip_model(data, screen_rows=200, progress=stages.append)
    full = fit_slip_model(data)
    assert "slip_ratio: start 1 of 16 (on 200 of 840 rows)" in stages
    assert "slip_angle: refining the best start on all 840 rows" in stages
    # the same minimum: the refinement starts in its valley
    assert screened.rmse_slip_ratio == pytest.approx(full.rmse_slip_ratio, rel=1e-6)
    assert screened.rmse_slip_angle == pytest.approx(full.rmse_slip_angle, rel=1e-6)
    np.testing.assert_allclose(screened.model.a, full.model.a, rtol=1e-3, atol=1e-6)


def test_the_numpy_csv_path_reads_what_the_row_path_reads(tmp_path):
    from ompl_slip.models import dataset
    from ompl_slip.errors import DatasetError

    path = tmp_path / "d.csv"
    dataset.write_dataset(dataset.synthetic_dataset(noise_sigma=0.01, seed=2), path)
    fast = dataset.read_dataset(path)
    lines = path.read_text().splitlines()
    lines[3] = lines[3] + ","                                   # a trailing empty cell: the row path
    path.write_text("\n".join(lines) + "\n")
    slow = dataset.read_dataset(path)
    for field in ("slope", "heading", "omega", "mass", "slip_ratio", "slip_angle"):
        np.testing.assert_array_equal(getattr(fast, field), getattr(slow, field))
    lines[7] = lines[7].replace(lines[7].split(",")[1], "95", 1)   # heading 95 deg
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=r"row 7 \(line 8\), column heading_deg: 95.0 is outside \[0, 90\]"):
        dataset.read_dataset(path)
