"""Sampled task trajectories (:class:`TaskSamples`) and what a solver needs of a trajectory.

Units: a task coordinate is a point coordinate [m] or an angle [rad]; velocities and
accelerations are per s and per s^2 of that unit; time [s].
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import TrajectoryError

#: Default sample count when neither the description nor the caller gives one.
DEFAULT_SAMPLES = 1001


@dataclass(frozen=True)
class TaskSamples:
    """Task trajectory sampled at ``time_s`` [s], shape (N,); ``position``, ``velocity`` and
    ``acceleration`` of the f task coordinates, shape (N, f) [m, m/s, m/s^2 for point
    coordinates; rad, rad/s, rad/s^2 for angles]. Build one from your own arrays for any motion;
    the solvers and :func:`pkm_dyn.validate` take it as it is.

    ``description`` says in a few words what the samples are and where they come from (type,
    source, law, duration, derivative method; a report's assumptions quote it as the trajectory
    run). ``warnings``: what a person must read before trusting results computed on these
    samples (e.g. sampling too coarse for the accelerations); the CLI prints them on stderr and
    the report lists them.
    """

    time_s: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    description: str = "user-supplied samples"
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("time_s", "position", "velocity", "acceleration"):
            try:
                value = np.asarray(getattr(self, name), dtype=float)
            except (TypeError, ValueError) as err:
                raise TrajectoryError(f"TaskSamples.{name} is not an array of numbers") from err
            object.__setattr__(self, name, value)
        if self.time_s.ndim != 1:
            raise TrajectoryError(f"TaskSamples.time_s has shape {self.time_s.shape}, expected (N,)")
        n = self.time_s.shape[0]
        f = self.position.shape[1] if self.position.ndim == 2 else -1
        for name in ("position", "velocity", "acceleration"):
            value = getattr(self, name)
            if value.ndim != 2 or value.shape != (n, f):
                raise TrajectoryError(f"TaskSamples.{name} has shape {value.shape}, expected ({n}, f) like position")
        for name in ("time_s", "position", "velocity", "acceleration"):
            bad = np.flatnonzero(~np.all(np.isfinite(getattr(self, name)).reshape(n, -1), axis=1))
            if bad.size:
                raise TrajectoryError(f"TaskSamples.{name}: sample {bad[0]} is not finite")
        if n > 1 and not np.all(np.diff(self.time_s) > 0.0):
            k = int(np.flatnonzero(np.diff(self.time_s) <= 0.0)[0]) + 1
            raise TrajectoryError(f"TaskSamples.time_s must increase: sample {k} (t = {self.time_s[k]:g} s) does not")
        object.__setattr__(self, "warnings", tuple(str(w) for w in self.warnings))

    @property
    def count(self) -> int:
        return int(self.time_s.shape[0])

    def __len__(self) -> int:
        return self.count


@runtime_checkable
class TaskTrajectory(Protocol):
    """What a solver needs of a trajectory: a duration and task values at any time in it."""

    duration_s: float

    def evaluate(self, time_s: np.ndarray) -> TaskSamples:
        """Task position, velocity and acceleration at the given times [s]."""
        ...


def sample_times(duration_s: float, samples: int, start_s: float = 0.0) -> np.ndarray:
    """``samples`` evenly spaced times over [start_s, start_s + duration_s] [s], both ends included."""
    if int(samples) < 2:
        raise TrajectoryError(f"need at least 2 samples, got {samples}")
    return np.linspace(start_s, start_s + duration_s, int(samples))


def sample_trajectory(trajectory: TaskTrajectory, samples: int) -> TaskSamples:
    """Evaluate ``trajectory`` at ``samples`` evenly spaced times (from its ``start_s``, default 0)."""
    return trajectory.evaluate(sample_times(trajectory.duration_s, samples, float(getattr(trajectory, "start_s", 0.0))))
