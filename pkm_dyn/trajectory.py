r"""Task trajectories: task coordinates x(t) with analytic velocity and acceleration.

The paper's Eq. (11) moves the reference point A on a circle, ``x = -r sin psi + x0``,
``y = r cos psi + y0``, ``z = z0``, with a motion rule psi(t) from a reference we lack; docs/method.md
fixes it as the rest-to-rest cycloidal full turn

    psi(t) = 2 pi (t/T - sin(2 pi t/T) / (2 pi)),  0 <= t <= T.

Generalised here to any number of task coordinates as a *cycloidal Lissajous* path:

    x_k(t) = c_k + a_k sin(m_k psi(t) + phi_k)

(Eq. 11 is a_x = a_y = r, m = 1, phi_x = pi, phi_y = pi/2, a_z = 0). Every trajectory starts
and ends at rest. Another mechanism can supply its own trajectory by implementing
:class:`TaskTrajectory` (a ``duration_s`` and an ``evaluate(time_s)`` method).

Units: task coordinates are point coordinates [m]; time [s].
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import TrajectoryError

#: Default sample count when neither the description nor the caller gives one.
DEFAULT_SAMPLES = 1001


@dataclass(frozen=True)
class TaskSamples:
    """Task trajectory sampled at ``time_s`` [s], shape (N,); ``position``, ``velocity`` and
    ``acceleration`` of the f task coordinates, shape (N, f) [m, m/s, m/s^2 for point
    coordinates]. Build one from your own arrays for any motion; the solvers and
    :func:`pkm_dyn.validate` take it as it is.

    ``description`` says in a few words what the samples are and where they come from (a
    report's assumptions quote it as the trajectory run).
    """

    time_s: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    description: str = "user-supplied samples"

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

    @property
    def count(self) -> int:
        return int(self.time_s.shape[0])

    def __len__(self) -> int:
        return self.count


@runtime_checkable
class TaskTrajectory(Protocol):
    """What a solver needs of a trajectory."""

    duration_s: float

    def evaluate(self, time_s: np.ndarray) -> TaskSamples:
        """Task position, velocity and acceleration at the given times [s]."""
        ...


def cycloidal_phase(time_s: np.ndarray, duration_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """psi, dpsi/dt, d2psi/dt2 of the rest-to-rest cycloidal full turn [rad, rad/s, rad/s^2]."""
    omega = 2.0 * np.pi / duration_s
    tau = np.clip(np.asarray(time_s, dtype=float), 0.0, duration_s)
    psi = omega * tau - np.sin(omega * tau)
    dpsi = omega * (1.0 - np.cos(omega * tau))
    ddpsi = omega**2 * np.sin(omega * tau)
    return psi, dpsi, ddpsi


@dataclass(frozen=True)
class CycloidalLissajous:
    """x_k(t) = center_k + amplitude_k sin(multiplier_k psi(t) + phase_k), psi cycloidal.

    Attributes:
        center: c_k, shape (f,) [m].
        amplitude: a_k, shape (f,) [m].
        multiplier: m_k, shape (f,) (integers keep the path closed).
        phase_rad: phi_k, shape (f,) [rad].
        duration_s: T [s].
        label: what the path is, for reports (default: the Lissajous parameters).
    """

    center: np.ndarray
    amplitude: np.ndarray
    multiplier: np.ndarray
    phase_rad: np.ndarray
    duration_s: float
    label: str = ""

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("center", "amplitude", "multiplier", "phase_rad"):
            value = np.array(getattr(self, name), dtype=float)
            if value.ndim != 1 or not np.all(np.isfinite(value)):
                raise TrajectoryError(f"{name} must be a list of finite numbers, got {getattr(self, name)!r}")
            value.setflags(write=False)
            arrays[name] = value
            object.__setattr__(self, name, value)
        sizes = {v.shape[0] for v in arrays.values()}
        if len(sizes) != 1:
            raise TrajectoryError(f"center, amplitude, multiplier and phase_rad differ in length: {sorted(sizes)}")
        if not (np.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise TrajectoryError(f"duration_s must be positive, got {self.duration_s!r}")

    @property
    def dimension(self) -> int:
        return int(self.center.shape[0])

    def evaluate(self, time_s: np.ndarray) -> TaskSamples:
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        if np.any(t < -1e-12) or np.any(t > self.duration_s * (1.0 + 1e-12)):
            raise TrajectoryError(f"times must lie in [0, {self.duration_s}] s")
        psi, dpsi, ddpsi = cycloidal_phase(t, self.duration_s)
        angle = np.outer(psi, self.multiplier) + self.phase_rad
        s, c = np.sin(angle), np.cos(angle)
        am = self.amplitude * self.multiplier
        position = self.center + self.amplitude * s
        velocity = am * c * dpsi[:, None]
        acceleration = am * (c * ddpsi[:, None] - self.multiplier * s * dpsi[:, None] ** 2)
        return TaskSamples(time_s=t, position=position, velocity=velocity, acceleration=acceleration,
                           description=self.describe())

    def describe(self) -> str:
        """One line for reports: the path, its duration and the cycloidal motion rule."""
        if self.label:
            return f"{self.label} over {self.duration_s:g} s (cycloidal rest-to-rest psi(t))"
        return (f"cycloidal Lissajous path over {self.duration_s:g} s: centre {_fmt(self.center)}, amplitude "
                f"{_fmt(self.amplitude)}, multiplier {_fmt(self.multiplier)}, phase {_fmt(self.phase_rad)} rad")


def _fmt(values: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in values) + ")"


def circle(center: np.ndarray, radius_m: float, duration_s: float, axes: tuple[int, int] = (0, 1)) -> CycloidalLissajous:
    """The paper's Eq. (11) over task coordinates ``axes``: ``x_a = c_a - r sin psi``,
    ``x_b = c_b + r cos psi``, others constant."""
    center = np.array(center, dtype=float)
    f = center.shape[0]
    a, b = axes
    if not (0 <= a < f and 0 <= b < f and a != b):
        raise TrajectoryError(f"circle axes {axes} must be two different task coordinate indices below {f}")
    if not radius_m >= 0.0:
        raise TrajectoryError(f"radius_m must be non-negative, got {radius_m!r}")
    amplitude = np.zeros(f)
    phase = np.zeros(f)
    amplitude[a] = amplitude[b] = radius_m
    phase[a], phase[b] = np.pi, np.pi / 2.0
    label = f"circle (Eq. 11) of radius {radius_m:g} m in task coordinates {a} and {b} about {_fmt(center)}"
    return CycloidalLissajous(center=center, amplitude=amplitude, multiplier=np.ones(f), phase_rad=phase,
                              duration_s=duration_s, label=label)


TRAJECTORY_KEYS = {
    "circle": {"type", "center", "radius_m", "axes", "duration_s", "samples"},
    "lissajous": {"type", "center", "amplitude", "multiplier", "phase_rad", "duration_s", "samples"},
}


def _number(value: Any, key: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError) as err:
        raise TrajectoryError(f"'{key}' must be a number, got {value!r}") from err
    if not np.isfinite(number):
        raise TrajectoryError(f"'{key}' must be finite, got {value!r}")
    return number


def trajectory_from_spec(spec: Mapping[str, Any], dimension: int, duration_s: float | None = None) -> CycloidalLissajous:
    """Build a trajectory from a sidecar ``trajectory`` mapping.

    ``type: circle`` takes ``center`` (f values), ``radius_m`` and optional ``axes`` (two task
    coordinate indices, default [0, 1]); ``type: lissajous`` takes ``center``, ``amplitude``,
    ``multiplier`` and ``phase_rad`` (f values each). Both take ``duration_s`` (default 2 s) and
    ``samples``. ``duration_s`` given here overrides the spec's.
    """
    kind = spec.get("type")
    if kind not in TRAJECTORY_KEYS:
        raise TrajectoryError(f"unknown trajectory type {kind!r} (use one of {sorted(TRAJECTORY_KEYS)})")
    unknown = sorted(set(spec) - TRAJECTORY_KEYS[kind])
    if unknown:
        raise TrajectoryError(f"unknown key(s) {unknown} for a {kind} trajectory")
    T = _number(duration_s if duration_s is not None else spec.get("duration_s", 2.0), "duration_s")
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
        return circle(center, _number(spec.get("radius_m", 0.0), "radius_m"), T, axes=(int(raw_axes[0]), int(raw_axes[1])))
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
    return CycloidalLissajous(center=center, duration_s=T, **values)


def sample_times(duration_s: float, samples: int) -> np.ndarray:
    """``samples`` evenly spaced times over [0, duration_s] [s], both ends included."""
    if int(samples) < 2:
        raise TrajectoryError(f"need at least 2 samples, got {samples}")
    return np.linspace(0.0, duration_s, int(samples))


def sample_trajectory(trajectory: TaskTrajectory, samples: int) -> TaskSamples:
    """Evaluate ``trajectory`` at ``samples`` evenly spaced times."""
    return trajectory.evaluate(sample_times(trajectory.duration_s, samples))


def description_trajectory(description: Any, duration_s: float | None = None) -> CycloidalLissajous:
    """The task trajectory a description's sidecar defines (``trajectory`` key)."""
    if not description.trajectory:
        raise TrajectoryError(f"{description.sidecar_path}: the description defines no trajectory")
    return trajectory_from_spec(description.trajectory, description.dof, duration_s=duration_s)


def description_samples(description: Any, duration_s: float | None = None, samples: int | None = None) -> TaskSamples:
    """Sample a description's own trajectory; ``duration_s`` and ``samples`` override the sidecar."""
    trajectory = description_trajectory(description, duration_s)
    count = samples if samples is not None else description.trajectory.get("samples", DEFAULT_SAMPLES)
    return sample_trajectory(trajectory, count)
