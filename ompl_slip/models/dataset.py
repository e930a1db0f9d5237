"""Slip datasets: the CSV schema, its reader and writer, and a synthetic generator.

CSV schema (one header row, then one row per measured case; extra columns are ignored)::

    slope_deg       signed slope [deg], positive when the direction of travel climbs, |.| < 90
    heading_deg     heading relative to the fall line [deg], in [0, 90]
    speed_mps       linear velocity command v [m/s] >= 0, converted to omega = v / wheel_radius
      or
    omega_radps     wheel angular speed omega [rad/s] >= 0      (exactly one of the two)
    mass_kg         total mass [kg] > 0
    slip_ratio      measured slip ratio s [-]
    slip_angle_rad  measured slip angle beta [rad]

Every cell of these columns must be a finite number. At least :data:`MIN_ROWS` data rows.

:func:`synthetic_dataset` evaluates a :class:`~ompl_slip.models.slip_model.SlipModel` on the paper's
Table 1 grid (6 slopes x 7 headings x 4 speeds x 5 masses = 840 cases) plus Gaussian noise drawn
from an explicitly seeded numpy Generator.
"""

from __future__ import annotations

import csv
import itertools
import logging
import math
import os
from dataclasses import dataclass
from typing import Any, Sequence, Union

import numpy as np

from ompl_slip.errors import DatasetError, ParameterError
from ompl_slip.inputs import check_input_file
from ompl_slip.outputs import atomic_write
from ompl_slip.models.slip_model import SlipModel
from ompl_slip.tolerances import TOL
from ompl_slip.validation import check_finite, check_positive

__all__ = [
    "DEFAULT_WHEEL_RADIUS",
    "INPUT_COLUMNS",
    "MIN_ROWS",
    "OUTPUT_COLUMNS",
    "SPEED_COLUMNS",
    "SlipDataset",
    "TABLE1_HEADINGS_DEG",
    "TABLE1_MASSES_KG",
    "TABLE1_SLOPES_DEG",
    "TABLE1_SPEEDS_MPS",
    "read_dataset",
    "synthetic_dataset",
    "write_dataset",
]

logger = logging.getLogger(__name__)

#: Wheel radius r [m] of the paper's rover (Section 4.3), used to turn speed_mps into omega.
DEFAULT_WHEEL_RADIUS: float = 0.168

#: Table 1 grid: slopes [deg], headings [deg], linear velocities [m/s], total masses [kg].
TABLE1_SLOPES_DEG: tuple[float, ...] = (-15.0, -10.0, -5.0, 0.0, 5.0, 10.0)
TABLE1_HEADINGS_DEG: tuple[float, ...] = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)
TABLE1_SPEEDS_MPS: tuple[float, ...] = (0.05, 0.10, 0.15, 0.20)
TABLE1_MASSES_KG: tuple[float, ...] = (20.0, 40.0, 60.0, 80.0, 100.0)

#: Required input columns besides the speed column.
INPUT_COLUMNS: tuple[str, ...] = ("slope_deg", "heading_deg", "mass_kg")
#: Exactly one of these gives the wheel speed.
SPEED_COLUMNS: tuple[str, ...] = ("speed_mps", "omega_radps")
#: Required output columns.
OUTPUT_COLUMNS: tuple[str, ...] = ("slip_ratio", "slip_angle_rad")
#: Fewest data rows accepted: twice the 5 hyperparameters of each model, so that a fit leaves
#: residual degrees of freedom (with 5 rows it would interpolate and report RMSE 0).
MIN_ROWS: int = 10
#: Largest dataset file read (bytes): 1 GiB, about 13 million rows. Reading holds the parsed rows
#: as Python strings, about 7 times the file's size (a 78 MB file of 10^6 rows: ~0.5 GB), so a
#: larger file is refused before it is read, with its size and this limit
#: (``read_dataset(max_bytes=)`` sets another).
MAX_DATASET_BYTES: int = 1 << 30
#: Memory of the parsed rows per byte of file (measured: 10^6 rows, 78 MB, ~0.5 GB).
_ROW_MEMORY_FACTOR = 7

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True, eq=False)
class SlipDataset:
    """Measured (or simulated) slip cases, in SI units, one entry per case.

    Parameters
    ----------
    slope : (n,) array, rad
        Signed slope, positive when the direction of travel climbs.
    heading : (n,) array, rad
        Heading relative to the fall line, in [0, π/2].
    omega : (n,) array, rad/s
        Wheel angular speed, >= 0.
    mass : (n,) array, kg
        Total mass, > 0.
    slip_ratio : (n,) array, 1
        Slip ratio s.
    slip_angle : (n,) array, rad
        Slip angle β.
    source : str, optional
        Where the data came from (the CSV path), for messages and fit metadata.
    """

    slope: np.ndarray
    heading: np.ndarray
    omega: np.ndarray
    mass: np.ndarray
    slip_ratio: np.ndarray
    slip_angle: np.ndarray
    source: "str | None" = None

    _FIELDS = ("slope", "heading", "omega", "mass", "slip_ratio", "slip_angle")

    def __post_init__(self) -> None:
        arrays = {}
        for name in self._FIELDS:
            arr = np.array(getattr(self, name), dtype=float).reshape(-1)
            arr.setflags(write=False)
            arrays[name] = arr
        n = arrays["slope"].size
        for name, arr in arrays.items():
            if arr.size != n:
                raise DatasetError(f"{self._where()}: {name} has {arr.size} values, slope has {n}")
            bad = ~np.isfinite(arr)
            if bad.any():
                raise DatasetError(f"{self._where()}: {name}[{int(np.argmax(bad))}] is not finite")
            object.__setattr__(self, name, arr)
        checks = (
            ("slope", np.abs(arrays["slope"]) >= 0.5 * math.pi, "|slope| < pi/2 rad"),
            ("heading", (arrays["heading"] < -TOL.heading_slack)
             | (arrays["heading"] > 0.5 * math.pi + TOL.heading_slack), "heading in [0, pi/2] rad"),
            ("omega", arrays["omega"] < 0.0, "omega >= 0 rad/s"),
            ("mass", arrays["mass"] <= 0.0, "mass > 0 kg"),
        )
        for name, bad, expected in checks:
            if bad.any():
                i = int(np.argmax(bad))
                raise DatasetError(f"{self._where()}: {name}[{i}] = {arrays[name][i]!r}, "
                                   f"expected {expected}")

    def _where(self) -> str:
        return self.source if self.source else "dataset"

    def __len__(self) -> int:
        return int(self.slope.size)

    @property
    def n_samples(self) -> int:
        """Number of cases."""
        return len(self)


# --------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------


def read_dataset(path: PathLike, wheel_radius: float = DEFAULT_WHEEL_RADIUS, *,
                 max_bytes: int = MAX_DATASET_BYTES) -> SlipDataset:
    """Read a slip dataset CSV (schema in the module docstring and the README).

    Parameters
    ----------
    path : str or path-like
        The CSV file.
    wheel_radius : float, m
        Converts a ``speed_mps`` column to omega = v / wheel_radius (ignored for ``omega_radps``).
        Default 0.168 m, the paper's.
    max_bytes : int
        Largest file read (default :data:`MAX_DATASET_BYTES`); a larger one is refused unread.

    Returns
    -------
    SlipDataset

    Raises
    ------
    DatasetError
        One line naming the file and, for a bad cell, its data row (line in the file) and column:
        missing file, empty file, missing columns, both or neither speed column, non-numeric or
        NaN/inf cell, a value out of range, fewer than :data:`MIN_ROWS` rows.
    """
    radius = check_positive("wheel_radius", wheel_radius, "m")
    name = os.fspath(path)
    check_input_file(path, "dataset file", DatasetError)
    try:
        size = os.stat(path).st_size
    except OSError:
        size = 0                        # open() says what is wrong
    if size > max_bytes:
        raise DatasetError(f"{name}: {size / 2**20:.3g} MiB, larger than the limit {max_bytes / 2**20:.3g} MiB "
                           f"(ompl_slip.models.dataset.MAX_DATASET_BYTES; reading would need about "
                           f"{_ROW_MEMORY_FACTOR * size / 2**30:.1f} GiB): fit a subsample")
    try:
        fh = open(path, newline="", encoding="utf-8-sig")  # a BOM (Excel) is not part of the header
    except FileNotFoundError:
        raise DatasetError(f"{name}: no such dataset file") from None
    except OSError as exc:
        raise DatasetError(f"{name}: cannot read dataset file: {exc.strerror or exc}") from None
    with fh:
        try:
            rows = list(csv.reader(fh))
        except (csv.Error, UnicodeDecodeError) as exc:
            raise DatasetError(f"{name}: not a readable CSV file ({exc})") from None
    # Blank lines carry no data; keep the file's line numbers for messages.
    numbered = [(i + 1, row) for i, row in enumerate(rows) if any(cell.strip() for cell in row)]
    if not numbered:
        raise DatasetError(f"{name}: empty file; expected a header row with columns "
                           f"{', '.join(INPUT_COLUMNS + ('speed_mps or omega_radps',) + OUTPUT_COLUMNS)}")
    header_line, header = numbered[0]
    header = [h.strip() for h in header]
    seen: set[str] = set()
    for h in header:
        if h in seen and h in INPUT_COLUMNS + SPEED_COLUMNS + OUTPUT_COLUMNS:
            raise DatasetError(f"{name}: line {header_line}: duplicate column {h!r}")
        seen.add(h)
    missing = [c for c in INPUT_COLUMNS + OUTPUT_COLUMNS if c not in header]
    speed_cols = [c for c in SPEED_COLUMNS if c in header]
    if len(speed_cols) == 0:
        missing.insert(2, "speed_mps or omega_radps")
    if missing:
        raise DatasetError(f"{name}: missing column(s) {', '.join(missing)} "
                           f"(header: {', '.join(header) if header else 'empty'})")
    if len(speed_cols) == 2:
        raise DatasetError(f"{name}: both speed_mps and omega_radps are present; give exactly one")
    speed_col = speed_cols[0]
    columns = INPUT_COLUMNS + (speed_col,) + OUTPUT_COLUMNS
    index = {c: header.index(c) for c in columns}
    values = _parse_fast(numbered[1:], columns, index, len(header), speed_col)
    if values is None:                  # a bad cell somewhere: the row-by-row reading names it
        values = _parse_rows(name, numbered[1:], columns, index, len(header), speed_col)
    n = len(numbered) - 1
    if n < MIN_ROWS:
        raise DatasetError(f"{name}: {n} data row(s); need at least {MIN_ROWS} to fit the 5 "
                           "hyperparameters of each of the slip-ratio and slip-angle models")
    omega = values[speed_col] / radius if speed_col == "speed_mps" else values[speed_col]
    logger.info("read %d slip cases from %s (%s)", n, name, speed_col)
    return SlipDataset(slope=np.radians(values["slope_deg"]), heading=np.radians(values["heading_deg"]),
                       omega=omega, mass=values["mass_kg"], slip_ratio=values["slip_ratio"],
                       slip_angle=values["slip_angle_rad"], source=name)


def _parse_fast(numbered: list, columns: tuple, index: dict, n_header: int,
                speed_col: str) -> "dict[str, np.ndarray] | None":
    """The columns parsed by numpy at once (10^6 rows in a second or two), or None when any cell
    or row would be refused (then :func:`_parse_rows` finds and names it)."""
    rows = [row for _, row in numbered]
    if rows and max(map(len, rows)) > n_header:
        return None
    try:
        values = {c: np.array([row[index[c]] for row in rows], dtype=float) for c in columns}
    except (IndexError, ValueError, TypeError):
        return None
    if not all(np.isfinite(v).all() for v in values.values()):
        return None
    v = values
    ok = ((v["heading_deg"] >= 0.0) & (v["heading_deg"] <= 90.0) & (np.abs(v["slope_deg"]) < 90.0)
          & (v[speed_col] >= 0.0) & (v["mass_kg"] > 0.0))
    return values if ok.all() else None


def _parse_rows(name: str, numbered: list, columns: tuple, index: dict, n_header: int,
                speed_col: str) -> dict[str, np.ndarray]:
    """The columns parsed cell by cell; raises DatasetError naming the row, line and column."""
    header = range(n_header)
    values = {c: np.empty(len(numbered)) for c in columns}
    for k, (line, row) in enumerate(numbered):
        where = f"{name}: row {k + 1} (line {line})"
        if len(row) > len(header) and any(cell.strip() for cell in row[len(header):]):
            raise DatasetError(f"{where}: {len(row)} cells, the header has {len(header)} (a stray comma or a "
                               "value without a column)")
        parsed: dict[str, float] = {}
        for c in columns:
            j = index[c]
            if j >= len(row) or not row[j].strip():
                raise DatasetError(f"{where}, column {c}: empty cell")
            cell = row[j].strip()
            try:
                v = float(cell)
            except ValueError:
                raise DatasetError(f"{where}, column {c}: not a number: {cell!r}") from None
            if not math.isfinite(v):
                raise DatasetError(f"{where}, column {c}: {cell!r} is not a finite number")
            values[c][k] = parsed[c] = v
        _check_row(where, parsed, speed_col)
    return values


def _check_row(where: str, row: dict[str, float], speed_col: str) -> None:
    """Range checks of one parsed row; raises DatasetError naming row and column."""
    if not 0.0 <= row["heading_deg"] <= 90.0:
        raise DatasetError(f"{where}, column heading_deg: {row['heading_deg']!r} is outside [0, 90] "
                           "(heading relative to the fall line)")
    if not abs(row["slope_deg"]) < 90.0:
        raise DatasetError(f"{where}, column slope_deg: {row['slope_deg']!r} is outside (-90, 90)")
    if row[speed_col] < 0.0:
        raise DatasetError(f"{where}, column {speed_col}: {row[speed_col]!r} is negative; expected "
                           ">= 0 (sign the slope by the direction of travel instead)")
    if row["mass_kg"] <= 0.0:
        raise DatasetError(f"{where}, column mass_kg: {row['mass_kg']!r} is not > 0")


def write_dataset(dataset: SlipDataset, path: PathLike, *, speed: bool = False,
                  wheel_radius: float = DEFAULT_WHEEL_RADIUS) -> None:
    """Write ``dataset`` as a CSV that :func:`read_dataset` reads back.

    Parameters
    ----------
    dataset : SlipDataset
    path : str or path-like
    speed : bool
        Write a ``speed_mps`` column (omega · wheel_radius) instead of ``omega_radps``.
    wheel_radius : float, m
        Used only with ``speed=True``.
    """
    radius = check_positive("wheel_radius", wheel_radius, "m")
    speed_col = "speed_mps" if speed else "omega_radps"
    speed_values = dataset.omega * radius if speed else dataset.omega
    cols = (np.degrees(dataset.slope), np.degrees(dataset.heading), speed_values, dataset.mass,
            dataset.slip_ratio, dataset.slip_angle)
    with atomic_write(path, newline="", what="dataset") as fh:
        writer = csv.writer(fh)
        writer.writerow(["slope_deg", "heading_deg", speed_col, "mass_kg", "slip_ratio",
                         "slip_angle_rad"])
        for row in zip(*cols):
            writer.writerow([f"{float(v):.15g}" for v in row])
    logger.info("wrote %d slip cases to %s", len(dataset), os.fspath(path))


# --------------------------------------------------------------------------------------------
# Synthetic data
# --------------------------------------------------------------------------------------------


def synthetic_dataset(model: "SlipModel | None" = None,
                      noise_sigma: "float | tuple[float, float]" = 0.0,
                      seed: "int | np.random.Generator | None" = None, *,
                      wheel_radius: float = DEFAULT_WHEEL_RADIUS,
                      slopes_deg: Sequence[float] = TABLE1_SLOPES_DEG,
                      headings_deg: Sequence[float] = TABLE1_HEADINGS_DEG,
                      speeds_mps: Sequence[float] = TABLE1_SPEEDS_MPS,
                      masses_kg: Sequence[float] = TABLE1_MASSES_KG) -> SlipDataset:
    """Slip cases generated by ``model`` on a full grid (default: the paper's Table 1, 840 cases).

    Parameters
    ----------
    model : SlipModel, optional
        The generating model (default: Table 2 hyperparameters, m0 = 60 kg).
    noise_sigma : float or (float, float)
        Standard deviation of the additive Gaussian noise on s [-] and on β [rad]; one value
        for both, or a pair. 0 gives exact model values.
    seed : int or numpy.random.Generator
        Required when noise_sigma > 0 (randomness is explicit; no global RNG).
    wheel_radius : float, m
        Converts the grid's linear velocities to omega = v / wheel_radius.
    slopes_deg, headings_deg, speeds_mps, masses_kg : sequences
        The grid axes; the product is taken in this order (slope varies slowest).

    Returns
    -------
    SlipDataset
    """
    model = SlipModel() if model is None else model
    radius = check_positive("wheel_radius", wheel_radius, "m")
    if isinstance(noise_sigma, (tuple, list)):
        if len(noise_sigma) != 2:
            raise ParameterError(f"noise_sigma must be a float or a (slip_ratio, slip_angle) pair, "
                                 f"got {noise_sigma!r}")
        sig_s, sig_b = (check_finite("noise_sigma", v) for v in noise_sigma)
    else:
        sig_s = sig_b = check_finite("noise_sigma", noise_sigma)
    if sig_s < 0.0 or sig_b < 0.0:
        raise ParameterError(f"noise_sigma must be >= 0, got {noise_sigma!r}")
    grid = np.array(list(itertools.product(slopes_deg, headings_deg, speeds_mps, masses_kg)),
                    dtype=float).reshape(-1, 4)
    slope, heading = np.radians(grid[:, 0]), np.radians(grid[:, 1])
    omega, mass = grid[:, 2] / radius, grid[:, 3]
    s, beta = model.slip(slope, heading, omega, mass)
    if sig_s > 0.0 or sig_b > 0.0:
        if seed is None:
            raise ParameterError("seed must be given (an int or a numpy Generator) when "
                                 "noise_sigma > 0; randomness is explicit")
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        s = s + rng.normal(0.0, sig_s, size=s.shape)
        beta = beta + rng.normal(0.0, sig_b, size=beta.shape)
    return SlipDataset(slope=slope, heading=heading, omega=omega, mass=mass, slip_ratio=s,
                       slip_angle=beta, source=None)


def _as_dataset(data: Any, wheel_radius: float) -> SlipDataset:
    """A SlipDataset from a dataset or a CSV path."""
    if isinstance(data, SlipDataset):
        return data
    if isinstance(data, (str, os.PathLike)):
        return read_dataset(data, wheel_radius=wheel_radius)
    raise ParameterError(f"data must be a SlipDataset or a path to a CSV file, got {type(data).__name__}")
