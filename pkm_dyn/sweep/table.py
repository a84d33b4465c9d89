"""The sweep's results table: one row per case, units in the column names.

Always ``sweep.csv`` (full float precision, ``repr``); also ``sweep.parquet`` where pyarrow is
installed. Columns: ``case``; each varied parameter (the study's value: a factor for ``scale``)
and, for ``scale``, ``<name> (set)`` (the value written into the description); ``start <task
coordinate> [m]``; ``grid_i``, ``grid_j``; ``status`` (``ok`` or ``failed``), ``passed`` (the
cross-check, ok cases only), ``duration [s]`` of the motion; the peaks and RMS of
:func:`pkm_dyn.sweep.case.force_columns`; ``error`` (failed cases); ``case wall time [s]``.
"""
from __future__ import annotations

import csv
import importlib.util
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def write_table(rows: Sequence[dict[str, Any]], columns: Sequence[str], folder: Path) -> list[Path]:
    """Write ``sweep.csv`` (and ``sweep.parquet`` with pyarrow) into ``folder``; returns the paths."""
    folder = Path(folder)
    csv_path = folder / "sweep.csv"
    with csv_path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_cell(row.get(c, "")) for c in columns])
    written = [csv_path]
    if importlib.util.find_spec("pyarrow") is not None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        data = {c: [row.get(c) if not (isinstance(row.get(c), float) and math.isnan(row.get(c))) else None for row in rows]
                for c in columns}
        pq.write_table(pa.table({c: [None if v == "" else v for v in values] for c, values in data.items()}),
                       folder / "sweep.parquet")
        written.append(folder / "sweep.parquet")
    return written


def read_table(path: Path) -> list[dict[str, Any]]:
    """Rows of a ``sweep.csv``: numbers as float, ``true``/``false`` as bool, empty as ''."""
    rows = []
    with Path(path).open(newline="") as handle:
        for raw in csv.DictReader(handle):
            row: dict[str, Any] = {}
            for key, text in raw.items():
                if text in ("true", "false"):
                    row[key] = text == "true"
                else:
                    try:
                        row[key] = float(text)
                    except ValueError:
                        row[key] = text
            rows.append(row)
    return rows
