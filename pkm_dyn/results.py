"""The record both solvers return and the harness compares: forces along a trajectory.

Only a container (no kinematics or dynamics): ``F_a`` are actuator forces [N or N m] positive
along each actuated joint's positive direction; ``F_c`` are constraint intensities, the
generalized forces dual to the virtual joint rates (docs/method.md, Dynamics) [N or N m].
"""
from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: progress callback: (samples done, samples in all)
Progress = Callable[[int, int], None]


def _column(name: str, unit: str) -> str:
    return f"{name} [{unit}]"


@dataclass(frozen=True)
class ForceSeries:
    """Actuation and constraint forces at every sample.

    Attributes:
        solver: which method produced them ("screw" or "pinocchio").
        mechanism: the description's name.
        time_s: sample times, shape (N,) [s].
        F_a: actuator forces, shape (N, f) [N for prismatic, N m for revolute actuators].
        F_c: constraint intensities, shape (N, 6 - f) [N or N m by virtual joint type].
        actuator_names, actuator_units, constraint_names, constraint_units: one per column.
    """

    solver: str
    mechanism: str
    time_s: np.ndarray
    F_a: np.ndarray
    F_c: np.ndarray
    actuator_names: tuple[str, ...]
    actuator_units: tuple[str, ...]
    constraint_names: tuple[str, ...]
    constraint_units: tuple[str, ...]

    def __post_init__(self) -> None:
        n = self.time_s.shape[0]
        if self.F_a.shape != (n, len(self.actuator_names)):
            raise ValueError(f"F_a has shape {self.F_a.shape}, expected ({n}, {len(self.actuator_names)})")
        if self.F_c.shape != (n, len(self.constraint_names)):
            raise ValueError(f"F_c has shape {self.F_c.shape}, expected ({n}, {len(self.constraint_names)})")

    def columns(self) -> dict[str, np.ndarray]:
        """Column name with unit -> values, time first."""
        cols = {"time [s]": self.time_s}
        for k, (name, unit) in enumerate(zip(self.actuator_names, self.actuator_units)):
            cols[_column(f"F_a{k + 1} {name}", unit)] = self.F_a[:, k]
        for k, (name, unit) in enumerate(zip(self.constraint_names, self.constraint_units)):
            cols[_column(f"F_c{k + 1} {name}", unit)] = self.F_c[:, k]
        return cols


def write_csv(path: str | Path, columns: dict[str, np.ndarray]) -> Path:
    """Write equal-length columns (names carry their units) as CSV, one row per sample.

    Every value is written as ``repr(float(value))``, the shortest text that reads back to the
    same double (``nan``, ``inf`` as such), so the CSV round-trips bit for bit. The header goes
    through :mod:`csv` (names with commas or quotes are quoted); the numbers, which never need
    quoting, are joined directly: about three times faster than a ``csv.writer`` row by row, with
    the same bytes (``\\r\\n`` line ends, as ``csv.writer`` writes them).
    """
    path = Path(path)
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    with path.open("w", newline="") as handle:
        csv.writer(handle).writerow(names)
        handle.write("".join(",".join(map(repr, row)) + "\r\n" for row in data.tolist()))
    return path
