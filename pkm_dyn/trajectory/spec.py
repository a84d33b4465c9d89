"""Trajectories from a sidecar ``trajectory:`` mapping, a trajectory file, arrays or waypoints.

Sidecar types (every one takes ``samples``, the default sample count):

- ``circle``: ``center`` (f), ``radius_m``, ``axes`` (two task coordinate indices, default
  [0, 1]), ``duration_s`` (default 2 s), ``law`` (``cycloidal``, default, or ``quintic``);
- ``lissajous``: ``center``, ``amplitude``, ``multiplier``, ``phase_rad`` (f each),
  ``duration_s``, ``law`` (:mod:`.lissajous`);
- ``waypoints``: ``points``, ``law``, ``segment_duration_s`` or ``limits``, ``dwell_s``
  (:mod:`.waypoints`);
- ``file``: ``path`` (a CSV or NPZ file, relative to the sidecar), ``position_noise``
  (:mod:`.from_file`); without ``samples`` the file's rows are the samples, with it the data
  are resampled evenly.

Every function here returns :class:`~.samples.TaskSamples` whose ``description`` states the
trajectory actually sampled (for the report's assumptions).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TrajectoryError
from .from_file import FileTrajectory, read_trajectory_file, trajectory_from_arrays
from .lissajous import CycloidalLissajous, circle
from .samples import DEFAULT_SAMPLES, TaskSamples, TaskTrajectory, sample_trajectory
from .waypoints import WAYPOINT_KEYS, Waypoints, waypoints, waypoints_from_spec

TRAJECTORY_KEYS = {
    "circle": {"type", "center", "radius_m", "axes", "duration_s", "law", "samples"},
    "lissajous": {"type", "center", "amplitude", "multiplier", "phase_rad", "duration_s", "law", "samples"},
    "waypoints": WAYPOINT_KEYS,
    "file": {"type", "path", "position_noise", "samples"},
}
#: Types whose duration follows from their own data (a ``duration_s`` override is refused).
FIXED_DURATION_TYPES = ("waypoints", "file")


def _number(value: Any, key: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError) as err:
        raise TrajectoryError(f"'{key}' must be a number, got {value!r}") from err
    if not np.isfinite(number):
        raise TrajectoryError(f"'{key}' must be finite, got {value!r}")
    return number


def trajectory_from_spec(spec: Mapping[str, Any], dimension: int, duration_s: float | None = None, *,
                         base_dir: str | Path | None = None, names: Sequence[str] | None = None) -> TaskTrajectory:
    """Build a trajectory from a sidecar ``trajectory`` mapping (types: module docstring).

    ``duration_s`` given here overrides a circle's or Lissajous path's; a waypoints or file
    trajectory refuses it. ``base_dir``: where a ``file`` path is relative to (the sidecar's
    folder; default the working directory). ``names``: the task coordinate names (CSV columns).
    """
    kind = spec.get("type")
    if kind not in TRAJECTORY_KEYS:
        raise TrajectoryError(f"unknown trajectory type {kind!r} (use one of {sorted(TRAJECTORY_KEYS)})")
    unknown = sorted(set(spec) - TRAJECTORY_KEYS[kind])
    if unknown:
        raise TrajectoryError(f"unknown key(s) {unknown} for a {kind} trajectory")
    if kind in FIXED_DURATION_TYPES:
        if duration_s is not None:
            raise TrajectoryError(f"--duration / duration_s cannot change a {kind} trajectory: its times come from "
                                  f"{'the file' if kind == 'file' else 'its moves and dwells'} (use --samples to resample)")
        if kind == "waypoints":
            return waypoints_from_spec(spec, dimension)
        return _file_from_spec(spec, dimension, base_dir, names)
    T = _number(duration_s if duration_s is not None else spec.get("duration_s", 2.0), "duration_s")
    law = spec.get("law", "cycloidal")
    try:
        center = np.array(spec["center"], dtype=float)
    except (KeyError, TypeError, ValueError) as err:
        raise TrajectoryError("'center' must be a list of numbers") from err
    if center.shape != (dimension,):
        raise TrajectoryError(f"'center' has {center.size} values for {dimension} task coordinates")
    if kind == "circle":
        raw_axes = spec.get("axes", (0, 1))
        if not isinstance(raw_axes, (list, tuple)) or len(raw_axes) != 2 or not all(
                isinstance(a, (int, float)) and not isinstance(a, bool) and float(a).is_integer() for a in raw_axes):
            raise TrajectoryError(f"'axes' must be two task coordinate indices, got {raw_axes!r}")
        return circle(center, _number(spec.get("radius_m", 0.0), "radius_m"), T, axes=(int(raw_axes[0]), int(raw_axes[1])), law=law)
    values = {}
    for key, default in (("amplitude", None), ("multiplier", 1.0), ("phase_rad", 0.0)):
        raw = spec.get(key, None if default is None else [default] * dimension)
        if raw is None:
            raise TrajectoryError(f"a lissajous trajectory needs '{key}'")
        try:
            values[key] = np.array(raw, dtype=float)
        except (TypeError, ValueError) as err:
            raise TrajectoryError(f"'{key}' must be a list of numbers") from err
        if values[key].shape != (dimension,):
            raise TrajectoryError(f"'{key}' has {values[key].size} values for {dimension} task coordinates")
    return CycloidalLissajous(center=center, duration_s=T, law=law, **values)


def _file_from_spec(spec: Mapping[str, Any], dimension: int, base_dir: str | Path | None,
                    names: Sequence[str] | None) -> FileTrajectory:
    raw = spec.get("path")
    if not isinstance(raw, str) or not raw:
        raise TrajectoryError(f"a file trajectory needs 'path' (a .csv or .npz file, relative to the sidecar), got {raw!r}")
    path = Path(raw)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    noise = spec.get("position_noise", 0.0)
    if isinstance(noise, bool) or not isinstance(noise, (int, float, list, tuple)):
        raise TrajectoryError(f"'position_noise' must be a number or {dimension} numbers, got {noise!r}")
    return read_trajectory_file(path, names=names, dimension=dimension, position_noise=noise)


def _sample_count(samples: Any, where: str) -> int:
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise TrajectoryError(f"{where}: need at least 2 samples (a whole number), got {samples!r}")
    return int(samples)


def sample(trajectory: TaskTrajectory, samples: int | None = None) -> TaskSamples:
    """Sample any trajectory: ``samples`` evenly spaced times; a file trajectory without
    ``samples`` gives its own rows, any other :data:`DEFAULT_SAMPLES`."""
    if samples is None:
        if isinstance(trajectory, FileTrajectory):
            return trajectory.file_samples()
        samples = DEFAULT_SAMPLES
    count = _sample_count(samples, "trajectory")
    if isinstance(trajectory, FileTrajectory):
        return trajectory.resample(count)
    return sample_trajectory(trajectory, count)


def samples_from_spec(spec: Mapping[str, Any], dimension: int, *, duration_s: float | None = None,
                      samples: int | None = None, base_dir: str | Path | None = None,
                      names: Sequence[str] | None = None) -> TaskSamples:
    """Sample a ``trajectory`` mapping (a sidecar's, or a waypoint spec from code):
    ``samples`` overrides the mapping's own ``samples``."""
    trajectory = trajectory_from_spec(spec, dimension, duration_s, base_dir=base_dir, names=names)
    return sample(trajectory, samples if samples is not None else spec.get("samples"))


def description_trajectory(description: Any, duration_s: float | None = None) -> TaskTrajectory:
    """The task trajectory a description's sidecar defines (``trajectory`` key)."""
    if not description.trajectory:
        raise TrajectoryError(f"{description.sidecar_path}: the description defines no trajectory")
    return trajectory_from_spec(description.trajectory, description.dof, duration_s=duration_s,
                                base_dir=Path(description.sidecar_path).parent,
                                names=[t.name for t in description.task_coordinates])


def description_samples(description: Any, duration_s: float | None = None, samples: int | None = None) -> TaskSamples:
    """Sample a description's own trajectory; ``duration_s`` and ``samples`` override the sidecar."""
    trajectory = description_trajectory(description, duration_s)
    return sample(trajectory, samples if samples is not None else description.trajectory.get("samples"))


def read_trajectory(path: str | Path, description: Any = None, *, samples: int | None = None,
                    position_noise: float | Sequence[float] = 0.0) -> TaskSamples:
    """Task samples from a file: CSV or NPZ (:mod:`.from_file`), or a YAML file holding one
    ``trajectory`` mapping (any sidecar type; a ``file`` path is relative to the YAML file).

    ``description``: gives the task coordinate names (CSV columns) and their number f.
    ``samples``: resample evenly (default: the file's rows; a YAML mapping's own ``samples``).
    ``position_noise``: for a CSV/NPZ of positions only (:func:`.from_file.trajectory_from_arrays`).
    """
    path = Path(path)
    names = None if description is None else [t.name for t in description.task_coordinates]
    dimension = None if description is None else description.dof
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        if not path.is_file():
            raise TrajectoryError(f"{path}: trajectory file not found")
        try:
            spec = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as err:
            raise TrajectoryError(f"{path}: not a readable YAML trajectory mapping ({str(err).splitlines()[0]})") from err
        if not isinstance(spec, Mapping) or "type" not in spec:
            raise TrajectoryError(f"{path}: a YAML trajectory file holds one mapping with a 'type' ({sorted(TRAJECTORY_KEYS)})")
        if dimension is None:
            raise TrajectoryError(f"{path}: a YAML trajectory needs a description (its number of task coordinates)")
        try:
            return samples_from_spec(spec, dimension, samples=samples, base_dir=path.parent, names=names)
        except TrajectoryError as err:
            raise TrajectoryError(f"{path}: {err}") from err
    trajectory = read_trajectory_file(path, names=names, dimension=dimension, position_noise=position_noise)
    return sample(trajectory, samples)


def samples_from_arrays(time_s: Any, position: Any, velocity: Any = None, acceleration: Any = None, *,
                        names: Sequence[str] | None = None, samples: int | None = None,
                        position_noise: float | Sequence[float] = 0.0) -> TaskSamples:
    """Task samples from arrays (``time_s`` (N,) [s], ``position`` (N, f), optional ``velocity``
    and ``acceleration``), derivatives from a quintic spline where only positions are given."""
    trajectory = trajectory_from_arrays(time_s, position, velocity, acceleration, names=names, position_noise=position_noise)
    return sample(trajectory, samples)


def waypoint_samples(points: Any, *, law: str | Sequence[str] = "quintic",
                     segment_duration_s: float | Sequence[float | None] | None = None,
                     limits: Mapping[str, Any] | None = None, dwell_s: float | Sequence[float] = 0.0,
                     samples: int = DEFAULT_SAMPLES) -> TaskSamples:
    """Task samples of rest-to-rest moves through ``points`` (arguments: :func:`.waypoints.waypoints`)."""
    trajectory: Waypoints = waypoints(points, law=law, segment_duration_s=segment_duration_s, limits=limits, dwell_s=dwell_s)
    return sample(trajectory, samples)
