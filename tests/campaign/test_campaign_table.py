"""ompl_slip.campaign.table: exact round trips, the journal survives a crash, medians."""

from __future__ import annotations

import csv
import math
import os

import pytest

from ompl_slip import ParameterError
from ompl_slip.campaign.table import (COLUMNS, TableWriter, case_medians, case_stats, journal_path,
                                      read_rows, write_table)


def _row(i: int, **kw) -> dict:
    r = {"run_id": f"r{i}", "case": "c", "seed": i, "status": "Exact solution", "solved": True,
         "solve_time_s": 0.1 * i, "duration_s": 10.0 + i, "ramp_top_speed_mps": math.nan,
         "message": "a, \"quoted\" message", "verified": True}
    r.update(kw)
    return r


def test_csv_round_trip_is_exact(tmp_path):
    rows = [_row(1), _row(2, solved=False, status="Timeout", duration_s=None, solve_time_s=1 / 3)]
    write_table(tmp_path / "t.csv", rows, parquet=False)
    with open(tmp_path / "t.csv", newline="") as fh:
        assert next(csv.reader(fh)) == list(COLUMNS)
    back = read_rows(tmp_path / "t.csv")
    assert [r["run_id"] for r in back] == ["r1", "r2"]
    assert back[1]["solve_time_s"] == 1 / 3 and back[1]["duration_s"] is None   # repr round trip
    assert math.isnan(back[0]["ramp_top_speed_mps"]) and back[0]["message"] == rows[0]["message"]
    assert back[0]["seed"] == 1 and back[0]["solved"] is True and back[1]["solved"] is False


def test_a_table_from_before_the_sigma_columns_still_reads(tmp_path):
    """A table written before the input-error columns existed: its rows read back with those
    columns empty (exact inputs), so such a campaign resumes."""
    sigma = ("slope_sigma_deg", "heading_sigma_deg", "mass_sigma_kg", "speed_sigma")
    write_table(tmp_path / "t.csv", [_row(1, mass_sigma_kg=10.0)], parquet=False)
    with open(tmp_path / "t.csv", newline="") as fh:
        records = list(csv.DictReader(fh))
    old = [name for name in COLUMNS if name not in sigma]
    with open(tmp_path / "old.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=old, extrasaction="ignore")
        w.writeheader()
        w.writerows(records)
    (back,) = read_rows(tmp_path / "old.csv")
    assert back["run_id"] == "r1" and all(back[name] is None for name in sigma) and back["solved"] is True
    assert read_rows(tmp_path / "t.csv")[0]["mass_sigma_kg"] == 10.0


def test_parquet_copy_has_the_same_rows(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    paths = write_table(tmp_path / "t.csv", [_row(1), _row(2)], parquet=True)
    assert [p.name for p in paths] == ["t.csv", "t.parquet"]
    table = pq.read_table(tmp_path / "t.parquet")
    assert table.column_names == list(COLUMNS) and table.num_rows == 2
    assert table.column("seed").to_pylist() == [1, 2] and table.column("solved").to_pylist() == [True, True]


def test_journal_keeps_rows_a_crash_left_behind(tmp_path):
    """Two rows journaled, then the process 'dies' mid-write of a third: no table was written
    (flush_every is long), yet both rows are recovered and the torn line is ignored."""
    out = tmp_path / "runs.csv"
    w = TableWriter(out, flush_every=1e9, parquet=False)
    w.add(_row(1))
    w.add(_row(2))
    os.close(w._fd)                                   # a crash: no close(), no table
    with open(journal_path(out), "ab") as fh:
        fh.write(b'{"run_id": "r3", "sta')
    assert not out.exists()
    assert [r["run_id"] for r in read_rows(out)] == ["r1", "r2"]
    # a resumed writer rewrites the journal with the rows it keeps, then the table at close
    w2 = TableWriter(out, read_rows(out), parquet=False, order=["r2", "r1", "r3"])
    w2.add(_row(3))
    w2.close()
    assert not journal_path(out).exists()
    assert [r["run_id"] for r in read_rows(out)] == ["r2", "r1", "r3"]


def test_any_number_of_crash_resume_cycles_keeps_every_run_once(tmp_path):
    """Issue 19.1: a torn journal line, resume, crash again, resume: the new records never follow
    the fragment, every cycle reads back every run exactly once, the journal stays one record
    per run."""
    out = tmp_path / "runs.csv"
    rows = []
    for cycle in range(5):
        w = TableWriter(out, rows, flush_every=1e9, parquet=False)
        w.add(_row(cycle))
        os.close(w._fd)                               # crash: no close(), and a torn write
        with open(journal_path(out), "ab") as fh:
            fh.write(b'{"run')
        rows = read_rows(out)
        assert sorted(r["run_id"] for r in rows) == [f"r{i}" for i in range(cycle + 1)]
    lines = journal_path(out).read_bytes().split(b"\n")
    assert len(lines) == 5 + 1 and lines[-1] == b'{"run'     # 4 kept rows + the 5th, then the fragment
    w = TableWriter(out, rows, parquet=False)
    w.close()
    assert [r["run_id"] for r in read_rows(out)] == [f"r{i}" for i in range(5)]


@pytest.mark.parametrize("record, match", [
    ('{"run_id": ["x"]}', r"line 2: not a journal record \(no run_id\)"),
    ('{"run_id": "r9", "seed": "abc"}', r"line 2: column seed must be a int, got 'abc'"),
    ('{"run_id": "r9", "seed": 1e300}', r"line 2: column seed must be a int, got 1e\+300"),
    ('{"run_id": "r9", "seed": 99999999999999999999}', r"line 2: column seed must be a int"),
    ('{"run_id": "r9", "solved": 1}', r"line 2: column solved must be a bool, got 1"),
    ('{"run_id": "r9", "duration_s": "fast"}', r"line 2: column duration_s must be a float, got 'fast'"),
])
def test_journal_records_with_wrong_types_are_named(tmp_path, record, match):
    out = tmp_path / "runs.csv"
    journal_path(out).write_text('{"run_id": "r1"}\n' + record + '\n{"run_id": "r2"}\n')
    with pytest.raises(ParameterError, match=match):
        read_rows(out)


def test_a_full_disk_while_journaling_is_an_output_error(tmp_path, monkeypatch):
    from ompl_slip.errors import OutputError

    out = tmp_path / "runs.csv"
    w = TableWriter(out, flush_every=1e9, parquet=False)
    w.add(_row(1))

    def full(fd, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(OutputError, match=r"\.runs\.csv\.journal: cannot write the campaign journal: No space left"):
        w.add(_row(2))
    monkeypatch.undo()
    assert [r["run_id"] for r in read_rows(out)] == ["r1"]


def test_not_a_campaign_table(tmp_path):
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ParameterError, match=r"x.csv: not a campaign table \(no run_id column\)"):
        read_rows(tmp_path / "x.csv")


def test_medians_by_hand():
    """solve time over every run that ran: median(0.1, 0.2, 5.0) = 0.2 (the failed run has none);
    duration over the solved runs: median(11, 12) = 11.5."""
    rows = [_row(1), _row(2), _row(3, status="Timeout", solved=False, solve_time_s=5.0, duration_s=None),
            _row(4, status="failed", solved=False, solve_time_s=None, duration_s=None)]
    m = case_medians(rows)
    assert m["solve_time_s"] == pytest.approx(0.2) and m["duration_s"] == 11.5
    (s,) = case_stats(rows)
    assert (s.n_runs, s.n_solved, s.n_failed, s.n_error) == (4, 2, 1, 0)
    assert list(s.durations) == [11.0, 12.0] and len(s.solve_times) == 3
