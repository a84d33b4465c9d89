r"""Task trajectories from data: a CSV or NPZ file, or arrays.

**CSV** (UTF-8, comma-separated; blank lines and lines starting with ``#`` are skipped):

- the first other line is the header; one column is the time [s], named ``t``, ``time``,
  ``time_s`` or ``time [s]`` (case and spaces ignored);
- the other columns are the f task coordinates, named after the description's task coordinates
  (``x_A``; a trailing unit in brackets is ignored: ``x_A [m]``), with optional velocity columns
  ``<name>_dot`` and acceleration columns ``<name>_ddot`` (all coordinates or none of each);
- or, when no column is named after a task coordinate, positionally: f position columns in the
  task coordinates' order, then optionally f velocity and f acceleration columns;
- every row holds a number in every column; times strictly increase (need not be evenly spaced).

**NPZ**: arrays ``time_s`` (N,), ``position`` (N, f), optional ``velocity`` and ``acceleration``
(N, f); no other arrays.

Units: the task coordinates' own ([m] or [rad]), per s and per s^2 for the derivatives.

**Derivatives.** Given velocities and accelerations are used as they are (a resampling with
``samples`` interpolates position, velocity and acceleration together by a quintic Hermite
polynomial per interval, ``scipy.interpolate.BPoly.from_derivatives``). Where only positions are
given, each coordinate gets a quintic (k = 5) spline, ``scipy.interpolate.make_splrep``: a
quintic spline's acceleration converges as O(h^4) in the row spacing h (a cubic spline's as
O(h^2): on the TriMule circle at 201 rows, 2e-5 against 9e-3 m/s^2), and its smoothing criterion
(sum of squared residuals <= N sigma^2, FITPACK's) takes measured or rounded positions when the
noise level sigma (``position_noise``) is given; with sigma = 0 (default) it interpolates.

**Error estimate.** The same spline fitted to every second row (the last row kept) changes the
derivatives by ``d`` (max over the rows, per coordinate and derivative). For an error O(h^p) the
change is (2^p - 1) times the all-row spline's error: p = 4 (acceleration) and 5 (velocity) for
smooth data, so d is 15 and 31 times the error; p = 1 where the acceleration has a kink (a move
starting from a dwell: the jerk jumps), and d equals the error. ``2 d`` is reported as the
derivative error estimate: an upper estimate in both regimes. Where it exceeds :data:`COARSE_ACCELERATION_REL` of the
coordinate's peak acceleration, the sampling is too coarse for the accelerations: a warning (in
:attr:`TaskSamples.warnings`, printed by the CLI, listed in the report) names the coordinate,
the time of the worst estimate, and the row spacing that would bring it under the bound.
"""
from __future__ import annotations

import csv
import io
import math
import re
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TrajectoryError
from .samples import TaskSamples, sample_times

#: Names the CSV time column may have (compared ignoring case and spaces: ``Time[s]`` too).
TIME_COLUMN_NAMES = ("t", "time", "time_s", "time [s]")
#: Quintic spline: the order whose acceleration error is O(h^4).
SPLINE_DEGREE = 5
#: Positions-only data need this many rows: a quintic spline needs 6, the every-second-row spline
#: of the error estimate too, so 11 (12 with an even count) rows at least.
MIN_ROWS_SPLINE = 12
#: Warn when the acceleration error estimate exceeds this fraction of the coordinate's peak
#: acceleration. F_a is linear in the accelerations (its inertial part), so 1 % there is a 1 %
#: error of the inertial forces: as large as the modelling effects the paper-level comparison
#: resolves, at which point the trajectory data, not the model, decide the result.
COARSE_ACCELERATION_REL = 1e-2
#: Below this many ulps of the largest |x| over h^2 an acceleration estimate is round-off, not a
#: sampling error: a quintic interpolating spline turns a perturbation delta of its data into an
#: acceleration of up to ~100 delta / h^2 (measured worst case, alternating signs, 50-1000 rows),
#: the error estimate differences two such splines (rows h and 2h apart), and data written with
#: repr() carry a few ulps of round-off: 1000 ulps covers that product with margin.
ROUNDOFF_ULPS = 1e3
NPZ_ARRAYS = ("time_s", "position", "velocity", "acceleration")
FILE_SUFFIXES = (".csv", ".npz")


@dataclass(frozen=True)
class FileTrajectory:
    """A trajectory given as samples, with derivatives from the data or a spline.

    Attributes:
        time_s: the data's times (N,) [s].
        position, velocity, acceleration: at those times (N, f); velocity and acceleration from
            the spline where the data gave positions only (positions too, if smoothed).
        names: the task coordinate names (columns), for messages.
        source: the file (or ``arrays``).
        method: how the derivatives were obtained, in words.
        derivative_error: (2, f) estimates of max |error| of velocity and acceleration per
            coordinate [unit/s, unit/s^2], or None where the data gave them.
        warnings: see the module docstring.
    """

    time_s: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    names: tuple[str, ...]
    source: str
    method: str
    derivative_error: np.ndarray | None
    warnings: tuple[str, ...] = ()
    _interpolants: tuple = field(default=(), repr=False, compare=False)

    @property
    def start_s(self) -> float:
        return float(self.time_s[0])

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def rows(self) -> int:
        return int(self.time_s.shape[0])

    def describe(self) -> str:
        origin = "arrays" if self.source == "arrays" else f"file {self.source}"
        text = f"{origin} ({self.rows} rows over {self.start_s:g} to {self.time_s[-1]:g} s); {self.method}"
        if self.derivative_error is not None:
            errors = ", ".join(f"{name} {self.derivative_error[0, k]:.2g} /s and {self.derivative_error[1, k]:.2g} /s^2"
                               for k, name in enumerate(self.names))
            text += (f"; derivative error estimate (twice the change when every second row is dropped, an upper "
                     f"estimate): {errors}")
        return text

    def file_samples(self) -> TaskSamples:
        """The data's own rows as samples."""
        return TaskSamples(time_s=self.time_s, position=self.position, velocity=self.velocity,
                           acceleration=self.acceleration, description=f"{self.describe()}; the data's rows as samples",
                           warnings=self.warnings)

    def evaluate(self, time_s: np.ndarray) -> TaskSamples:
        """Resample at ``time_s`` (inside the data's time span) through the spline / Hermite interpolant."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        span = self.duration_s
        if np.any(t < self.start_s - 1e-12 * span) or np.any(t > self.time_s[-1] + 1e-12 * span):
            raise TrajectoryError(f"{self.source}: times must lie in the data's span [{self.start_s:g}, {self.time_s[-1]:g}] s")
        t = np.clip(t, self.start_s, self.time_s[-1])
        columns = [[interp(t, nu) for interp in self._interpolants] for nu in (0, 1, 2)]
        position, velocity, acceleration = (np.column_stack(c) for c in columns)
        return TaskSamples(time_s=t, position=position, velocity=velocity, acceleration=acceleration,
                           description=f"{self.describe()}; resampled at evenly spaced times", warnings=self.warnings)

    def resample(self, samples: int) -> TaskSamples:
        return self.evaluate(sample_times(self.duration_s, samples, self.start_s))


def _check_arrays(source: str, time_s: np.ndarray, arrays: dict[str, np.ndarray | None], names: Sequence[str] | None,
                  what: str = "array") -> tuple[str, ...]:
    n = time_s.shape[0]
    if time_s.ndim != 1:
        raise TrajectoryError(f"{source}: time_s must be one-dimensional, got shape {time_s.shape}")
    f = arrays["position"].shape[1] if arrays["position"].ndim == 2 else -1
    for key, value in arrays.items():
        if value is None:
            continue
        if value.ndim != 2 or value.shape[0] != n or value.shape[1] != f:
            raise TrajectoryError(f"{source}: {what} '{key}' has shape {value.shape}, expected ({n}, f) like 'position'")
    for key, value in {"time_s": time_s[:, None], **arrays}.items():
        if value is not None and not np.all(np.isfinite(value)):
            row, col = (int(i) for i in np.argwhere(~np.isfinite(value))[0])
            raise TrajectoryError(f"{source}: {what} '{key}' row {row}, column {col} is {float(value[row, col])!r}, not a finite number")
    steps = np.diff(time_s)
    if np.any(steps <= 0.0):
        i = int(np.argmax(steps <= 0.0)) + 1
        raise TrajectoryError(f"{source}: time_s[{i}] = {float(time_s[i])!r} s is not after time_s[{i - 1}] = "
                              f"{float(time_s[i - 1])!r} s (times must increase)")
    if names is None:
        names = tuple(f"x{k + 1}" for k in range(f))
    if len(names) != f:
        raise TrajectoryError(f"{source}: {f} task coordinates in the data, {len(names)} in the description")
    return tuple(names)


def _noise(position_noise: float | Sequence[float], f: int, source: str) -> np.ndarray:
    sigma = np.array(position_noise, dtype=float)
    if sigma.ndim == 0:
        sigma = np.full(f, float(sigma))
    if sigma.shape != (f,) or not np.all(np.isfinite(sigma)) or np.any(sigma < 0.0):
        raise TrajectoryError(f"{source}: position_noise must be one non-negative number or {f}, got {position_noise!r}")
    return sigma


def _every_second_row(n: int) -> np.ndarray:
    rows = np.arange(0, n, 2)
    return rows if rows[-1] == n - 1 else np.append(rows, n - 1)


def trajectory_from_arrays(time_s: Any, position: Any, velocity: Any = None, acceleration: Any = None, *,
                           names: Sequence[str] | None = None, position_noise: float | Sequence[float] = 0.0,
                           source: str = "arrays", what: str = "array") -> FileTrajectory:
    """A :class:`FileTrajectory` from arrays: ``time_s`` (N,) [s], ``position`` (N, f), and either
    both ``velocity`` and ``acceleration`` (N, f) or neither (then from a quintic spline; see the
    module docstring). ``position_noise``: the positions' noise standard deviation (one number, or
    one per coordinate, in their units); 0 interpolates."""
    from scipy.interpolate import BPoly, make_splrep

    t = np.asarray(time_s, dtype=float)
    x = np.asarray(position, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    v = None if velocity is None else np.asarray(velocity, dtype=float)
    a = None if acceleration is None else np.asarray(acceleration, dtype=float)
    if (v is None) != (a is None):
        given = "velocity" if v is not None else "acceleration"
        raise TrajectoryError(f"{source}: '{given}' given without '{'acceleration' if v is not None else 'velocity'}': "
                              "give both, or positions only (derivatives then come from a spline)")
    names = _check_arrays(source, t, {"position": x, "velocity": v, "acceleration": a}, names, what)
    n, f = x.shape
    if v is not None:
        if n < 2:
            raise TrajectoryError(f"{source}: {n} rows; a trajectory needs at least 2")
        interpolants = tuple(
            (lambda tt, nu, p=BPoly.from_derivatives(t, np.column_stack([x[:, k], v[:, k], a[:, k]])): p(tt, nu))
            for k in range(f))
        return FileTrajectory(t, x, v, a, names, source,
                              "positions, velocities and accelerations from the data (resampling: quintic Hermite "
                              "interpolation, scipy.interpolate.BPoly.from_derivatives)", None, (), interpolants)
    if n < MIN_ROWS_SPLINE:
        raise TrajectoryError(f"{source}: {n} rows of positions only; a quintic spline and its error estimate need at least "
                              f"{MIN_ROWS_SPLINE} (or give velocities and accelerations)")
    sigma = _noise(position_noise, f, source)
    half = _every_second_row(n)
    splines, estimate, warnings = [], np.zeros((2, f)), []
    position, velocity, acceleration = np.empty((n, f)), np.empty((n, f)), np.empty((n, f))
    for k in range(f):
        spline = make_splrep(t, x[:, k], k=SPLINE_DEGREE, s=n * sigma[k] ** 2)
        coarse = make_splrep(t[half], x[half, k], k=SPLINE_DEGREE, s=half.size * sigma[k] ** 2)
        splines.append(spline)
        position[:, k], velocity[:, k], acceleration[:, k] = spline(t), spline(t, 1), spline(t, 2)
        dv = np.abs(coarse(t, 1) - velocity[:, k])
        da = np.abs(coarse(t, 2) - acceleration[:, k])
        estimate[:, k] = 2.0 * dv.max(), 2.0 * da.max()  # the module docstring: an upper estimate
        peak = float(np.abs(acceleration[:, k]).max())
        spacing = float(np.max(np.diff(t)))
        roundoff = ROUNDOFF_ULPS * np.finfo(float).eps * float(np.abs(x[:, k]).max()) / float(np.min(np.diff(t))) ** 2
        if estimate[1, k] > COARSE_ACCELERATION_REL * peak and estimate[1, k] > roundoff:
            worst = int(np.argmax(da))
            # the spacing that brings it under the bound if the error is only O(h) (a kink; smooth
            # data, O(h^4), need less)
            needed = spacing * COARSE_ACCELERATION_REL * peak / estimate[1, k]
            warnings.append(
                f"{source}: sampling too coarse for the accelerations of {names[k]}: derivative error estimate "
                f"{estimate[1, k]:.3g} /s^2 near t = {t[worst]:.6g} s, {estimate[1, k] / peak if peak > 0 else math.inf:.1%} of "
                f"its peak {peak:.3g} /s^2 (bound {COARSE_ACCELERATION_REL:.0%}); rows up to {spacing:.3g} s apart, "
                f"sample at {needed:.3g} s or finer (for measured or rounded positions, give position_noise)")
    how = ("interpolating (s = 0)" if not np.any(sigma) else
           f"smoothing, sum of squared residuals <= N sigma^2 with sigma = {[float(f'{s:.3g}') for s in sigma]}")
    method = (f"positions from the data; velocities and accelerations from a quintic spline per coordinate "
              f"(scipy.interpolate.make_splrep, k = 5, {how})")
    interpolants = tuple((lambda tt, nu, s=s: s(tt, nu)) for s in splines)
    return FileTrajectory(t, position, velocity, acceleration, names, source, method, estimate, tuple(warnings), interpolants)


def _decode(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as err:
        raise TrajectoryError(f"{path}: cannot read the trajectory file ({err.strerror or err})") from err
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        raise TrajectoryError(f"{path}: line {line} is not UTF-8 text (byte 0x{data[err.start]:02x}); save the file as UTF-8") from err


_UNIT = re.compile(r"\s*\[[^\]]*\]\s*$")


def _base_name(header: str) -> str:
    return _UNIT.sub("", header.strip())


def read_csv(path: str | Path, names: Sequence[str] | None = None, dimension: int | None = None,
             position_noise: float | Sequence[float] = 0.0) -> FileTrajectory:
    """Read a CSV trajectory (format: module docstring). ``names``: the task coordinate names
    (columns named after them); ``dimension``: f, for positional columns."""
    path = Path(path)
    text = _decode(path)
    lines = [(number, line) for number, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise TrajectoryError(f"{path}: empty CSV file (a header row, then one row per time)")
    header_line, header_text = lines[0]
    header = [cell.strip() for cell in next(csv.reader(io.StringIO(header_text)))]
    time_columns = [i for i, h in enumerate(header) if h.lower().replace(" ", "") in {n.replace(" ", "") for n in TIME_COLUMN_NAMES}]
    if len(time_columns) != 1:
        raise TrajectoryError(f"{path}: line {header_line} (header): {'no' if not time_columns else 'more than one'} time column "
                              f"(name exactly one {' / '.join(repr(n) for n in TIME_COLUMN_NAMES)})")
    time_column = time_columns[0]
    others = [i for i in range(len(header)) if i != time_column]
    f = len(names) if names is not None else dimension
    layout = _column_layout(path, header_line, header, others, names, f)
    table = np.empty((len(lines) - 1, len(header)))
    for row, (number, line) in enumerate(lines[1:]):
        cells = next(csv.reader(io.StringIO(line)))
        if len(cells) != len(header):
            raise TrajectoryError(f"{path}: line {number} has {len(cells)} values, the header (line {header_line}) has {len(header)} columns")
        for col, cell in enumerate(cells):
            try:
                value = float(cell)
            except ValueError:
                raise TrajectoryError(f"{path}: line {number}, column {header[col]!r}: {cell.strip()!r} is not a number") from None
            if not math.isfinite(value):
                raise TrajectoryError(f"{path}: line {number}, column {header[col]!r}: {cell.strip()!r} is not a finite number")
            table[row, col] = value
    numbers = [number for number, _ in lines[1:]]
    steps = np.diff(table[:, time_column])
    if np.any(steps <= 0.0):
        i = int(np.argmax(steps <= 0.0)) + 1
        raise TrajectoryError(f"{path}: line {numbers[i]}: time {table[i, time_column]:g} s is not after the previous row's "
                              f"{table[i - 1, time_column]:g} s (times must increase)")
    columns = {kind: None if cols is None else table[:, cols] for kind, cols in layout.items()}
    coordinate_names = tuple(names) if names is not None else tuple(_base_name(header[i]) for i in layout["position"])
    return trajectory_from_arrays(table[:, time_column], columns["position"], columns["velocity"], columns["acceleration"],
                                  names=coordinate_names, position_noise=position_noise, source=str(path), what="column")


def _column_layout(path: Path, line: int, header: list[str], others: list[int], names: Sequence[str] | None,
                   f: int | None) -> dict[str, list[int] | None]:
    """Which header columns hold positions, velocities, accelerations (named or positional)."""
    where = f"{path}: line {line} (header)"
    kinds = {"": "position", "_dot": "velocity", "_ddot": "acceleration"}
    found: dict[tuple[str, str], int] = {}
    if names is None:
        # no description: the coordinates are the columns that are not '_dot' / '_ddot' of another
        bases = [_base_name(header[i]) for i in others]
        plain = [b for b in bases if not any(b.endswith(x) and b[: -len(x)] in bases for x in ("_dot", "_ddot"))]
        if len(plain) < len(bases):
            names = plain
    if names is not None:
        for i in others:
            base = _base_name(header[i])
            for suffix, kind in sorted(kinds.items(), key=lambda item: -len(item[0])):
                if base.endswith(suffix) and base[: len(base) - len(suffix)] in names:
                    key = (kind, base[: len(base) - len(suffix)])
                    if key in found:
                        raise TrajectoryError(f"{where}: column {header[i]!r} repeats column {header[found[key]]!r}")
                    found[key] = i
                    break
    if found:
        unknown = [header[i] for i in others if i not in found.values()]
        if unknown:
            raise TrajectoryError(f"{where}: column {unknown[0]!r} is neither a task coordinate {list(names)} nor "
                                  "its '_dot' / '_ddot' derivative")
        layout: dict[str, list[int] | None] = {}
        for kind in ("position", "velocity", "acceleration"):
            have = [name for name in names if (kind, name) in found]
            if kind == "position" and len(have) != len(names):
                missing = [n for n in names if (kind, n) not in found]
                raise TrajectoryError(f"{where}: no column for task coordinate(s) {missing}")
            if have and len(have) != len(names):
                missing = [n + ("_dot" if kind == "velocity" else "_ddot") for n in names if (kind, n) not in found]
                raise TrajectoryError(f"{where}: {kind} columns for some task coordinates only (missing {missing}); give all or none")
            layout[kind] = [found[(kind, name)] for name in names] if have else None
        return layout
    count = len(others)
    if f is None:
        f = count
    if count not in (f, 3 * f) or f == 0:
        named = f" and no column is named after one of {list(names)}" if names else ""
        raise TrajectoryError(f"{where}: {count} columns besides the time for {f} task coordinates{named}: give f positions, "
                              "or f positions, f velocities and f accelerations")
    return {"position": others[:f], "velocity": others[f:2 * f] or None, "acceleration": others[2 * f:] or None}


def read_npz(path: str | Path, names: Sequence[str] | None = None, position_noise: float | Sequence[float] = 0.0) -> FileTrajectory:
    """Read an NPZ trajectory: arrays ``time_s``, ``position``, optional ``velocity``, ``acceleration``."""
    path = Path(path)
    try:
        archive = np.load(path, allow_pickle=False)
    except FileNotFoundError as err:
        raise TrajectoryError(f"{path}: trajectory file not found") from err
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise TrajectoryError(f"{path}: not an NPZ archive of arrays ({err})") from err
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise TrajectoryError(f"{path}: holds a single array, not an NPZ archive with {list(NPZ_ARRAYS[:2])}")
    with archive:
        unknown = sorted(set(archive.files) - set(NPZ_ARRAYS))
        if unknown:
            raise TrajectoryError(f"{path}: unknown array(s) {unknown} (use {list(NPZ_ARRAYS)})")
        missing = [k for k in NPZ_ARRAYS[:2] if k not in archive.files]
        if missing:
            raise TrajectoryError(f"{path}: no array {missing[0]!r} (an NPZ trajectory holds {list(NPZ_ARRAYS)})")
        try:
            arrays = {k: (np.asarray(archive[k], dtype=float) if k in archive.files else None) for k in NPZ_ARRAYS}
        except (TypeError, ValueError) as err:
            raise TrajectoryError(f"{path}: an array is not numeric ({err})") from err
    return trajectory_from_arrays(arrays["time_s"], arrays["position"], arrays["velocity"], arrays["acceleration"],
                                  names=names, position_noise=position_noise, source=str(path))


def read_trajectory_file(path: str | Path, names: Sequence[str] | None = None, dimension: int | None = None,
                         position_noise: float | Sequence[float] = 0.0) -> FileTrajectory:
    """A CSV or NPZ trajectory file, by its suffix."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FILE_SUFFIXES:
        raise TrajectoryError(f"{path}: unknown trajectory file type {path.suffix!r} (use .csv or .npz)")
    if not path.is_file():
        raise TrajectoryError(f"{path}: trajectory file not found")
    if suffix == ".csv":
        return read_csv(path, names=names, dimension=dimension, position_noise=position_noise)
    trajectory = read_npz(path, names=names, position_noise=position_noise)
    if dimension is not None and trajectory.position.shape[1] != dimension:
        raise TrajectoryError(f"{path}: {trajectory.position.shape[1]} task coordinates in 'position', the description has {dimension}")
    return trajectory
