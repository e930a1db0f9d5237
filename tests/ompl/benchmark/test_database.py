"""ompl_slip.ompl.benchmark.database: the slip quantities in OMPL's log and Planner Arena's database.

One small benchmark (RRT, 2 runs on the 8 deg plane of test_run.py, about 0.2 s) writes a log;
the database is made from it by OMPL's own reader and queried with sqlite3 directly.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import math
import sqlite3

import numpy as np
import pytest

from ompl_slip import Terrain
from ompl_slip.errors import ParameterError
from ompl_slip.ompl.benchmark.database import RUN_PROPERTIES, _prop_text, write_database
from ompl_slip.ompl.benchmark.run import RunRecord, run_benchmark

START, GOAL = (4.0, 1.0, math.pi / 2), (4.0, 7.0)
RUNS = 2


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    """(result, log path) of RRT's two runs on z = tan(8 deg) y over [0, 8]^2 at 0.1 m cells."""
    y = (np.arange(80) + 0.5) * 0.1
    terrain = Terrain.from_heightmap(np.tile((math.tan(math.radians(8.0)) * y)[:, None], (1, 80)), 0.1,
                                     source="plane8")
    log_path = tmp_path_factory.mktemp("db") / "run.log"
    result = run_benchmark(terrain, START, GOAL, ["RRT"], runs=RUNS, time_limit=1.0, seed=4,
                           log_path=log_path, name="plane8_db")
    gc.collect()
    return result, log_path


def query(db, sql):
    with contextlib.closing(sqlite3.connect(db)) as con:
        return con.execute(sql).fetchall()


def test_each_slip_column_holds_its_record_field(bench, tmp_path):
    # RUN_PROPERTIES' SQLite columns are named as RunRecord's fields: the database and the
    # Python result say the same about every run
    result, log_path = bench
    fields = {f.name for f in dataclasses.fields(RunRecord)}
    assert set(RUN_PROPERTIES.values()) <= fields
    db = write_database([log_path], tmp_path / "arena.db")
    columns = list(RUN_PROPERTIES.values())
    rows = query(db, f"SELECT {', '.join(columns)} FROM runs ORDER BY id")
    assert len(rows) == len(result.records) == RUNS
    assert any(r.solved for r in result.records), "the 8 deg plane is easy: a run must solve"
    for rec, row in zip(result.records, rows):
        for column, value in zip(columns, row):
            expected = getattr(rec, column)
            if column == "verify_passed":
                assert (None if value is None else bool(value)) == expected, column
            elif isinstance(expected, float) and math.isnan(expected):
                assert value is None, column                 # NULL: no path, or never on a slope
            else:
                assert value == pytest.approx(expected, rel=1e-12), column


def test_a_property_is_written_as_ompl_reads_it():
    # booleans as 0/1 (OMPL's BOOLEAN columns); floats in full precision: repr round-trips
    assert (_prop_text(True), _prop_text(False)) == ("1", "0")
    third = 1.0 / 3.0
    assert float(_prop_text(third)) == third and _prop_text(2) == "2.0"


def test_write_database_replaces_or_appends(bench, tmp_path):
    _, log_path = bench
    db = tmp_path / "x.db"
    write_database([log_path], db)
    write_database([log_path], db)
    assert query(db, "SELECT COUNT(*) FROM experiments") == [(1,)]
    write_database([log_path], db, append=True)
    assert query(db, "SELECT COUNT(*) FROM experiments") == [(2,)]
    assert query(db, "SELECT COUNT(*) FROM runs") == [(2 * RUNS,)]
    with pytest.raises(ParameterError, match="no such file"):
        write_database([tmp_path / "missing.log"], db)
