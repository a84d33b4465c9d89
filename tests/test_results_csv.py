"""The CSV writer of every report table (pkm_dyn/results.py): exact round-trip and the same
bytes a ``csv.writer`` writes row by row."""
from __future__ import annotations

import csv
import io

import numpy as np

from pkm_dyn.results import write_csv


def _reference_bytes(columns: dict[str, np.ndarray]) -> bytes:
    """What ``csv.writer`` writes for the same table, value by value (the obvious route)."""
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(list(columns))
    data = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
    for row in data:
        writer.writerow([repr(float(v)) for v in row])
    return buffer.getvalue().encode()


def _table() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    values = rng.standard_normal((50, 4)) * np.array([1e-300, 1.0, 1e3, 1e300])
    values[3, 0], values[4, 1], values[5, 2], values[6, 3] = np.nan, np.inf, -np.inf, -0.0
    values[7, 1] = np.nextafter(1.0, 2.0)  # needs all 17 digits
    return {"time [s]": np.arange(50) * 0.1, 'a, with comma [N]': values[:, 0], 'quote "q" [N m]': values[:, 1],
            "plain [m]": values[:, 2], "big [-]": values[:, 3]}


def test_same_bytes_as_csv_writer(tmp_path):
    table = _table()
    path = write_csv(tmp_path / "t.csv", table)
    assert path.read_bytes() == _reference_bytes(table)


def test_round_trip_bit_for_bit(tmp_path):
    table = _table()
    path = write_csv(tmp_path / "t.csv", table)
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == list(table)  # the quoted header reads back as the names
    back = np.array([[float(v) for v in row] for row in rows[1:]])
    expected = np.column_stack(list(table.values()))
    nan = np.isnan(expected)
    assert np.array_equal(np.isnan(back), nan)
    # bit for bit elsewhere: the same doubles, the sign of -0.0 kept
    assert np.array_equal(back[~nan].view(np.int64), expected[~nan].view(np.int64))
    assert np.signbit(back[6, 4])


def test_no_rows(tmp_path):
    path = write_csv(tmp_path / "t.csv", {"time [s]": np.zeros(0), "x [m]": np.zeros(0)})
    assert path.read_bytes() == b"time [s],x [m]\r\n"
