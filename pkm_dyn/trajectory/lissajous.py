r"""Closed task paths: the paper's Eq. (11) circle and its generalisation, the Lissajous path.

The paper's Eq. (11) moves the reference point A on a circle, ``x = -r sin psi + x0``,
``y = r cos psi + y0``, ``z = z0``, with a motion rule psi(t) from a reference we lack; docs/method.md
fixes it as the rest-to-rest cycloidal full turn

    psi(t) = 2 pi (t/T - sin(2 pi t/T) / (2 pi)),  0 <= t <= T.

Generalised here to any number of task coordinates as a *Lissajous* path:

    x_k(t) = c_k + a_k sin(m_k psi(t) + phi_k),   psi(t) = 2 pi s(t / T)

with s a rest-to-rest motion law of :mod:`.laws` (``cycloidal`` by default, which is the rule
above; ``quintic`` also takes a duration). Eq. 11 is a_x = a_y = r, m = 1, phi_x = pi,
phi_y = pi/2, a_z = 0. Every such trajectory starts and ends at rest.

Units: a task coordinate is [m] or [rad] (c_k and a_k in that unit); time [s].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import TrajectoryError
from .laws import DURATION_LAWS, MotionLaw
from .samples import TaskSamples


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
    """x_k(t) = center_k + amplitude_k sin(multiplier_k psi(t) + phase_k), psi = 2 pi s(t/T).

    Attributes:
        center: c_k, shape (f,) [m or rad].
        amplitude: a_k, shape (f,) [m or rad].
        multiplier: m_k, shape (f,) (integers keep the path closed).
        phase_rad: phi_k, shape (f,) [rad].
        duration_s: T [s].
        label: what the path is, for reports (default: the Lissajous parameters).
        law: the motion law of the phase, ``cycloidal`` (default; the class's name) or ``quintic``.
        kind: the sidecar type it came from (``lissajous`` or ``circle``), for messages.
    """

    center: np.ndarray
    amplitude: np.ndarray
    multiplier: np.ndarray
    phase_rad: np.ndarray
    duration_s: float
    label: str = ""
    law: str = "cycloidal"
    kind: str = "lissajous"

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
        if self.law not in DURATION_LAWS:
            raise TrajectoryError(f"a {self.kind} trajectory takes law {' or '.join(DURATION_LAWS)}, got {self.law!r} "
                                  "(trapezoidal and s_curve moves come from limits: use a waypoints trajectory)")

    @property
    def dimension(self) -> int:
        return int(self.center.shape[0])

    def describe(self) -> str:
        """One line for reports: the path, its duration and its motion law."""
        if self.label:
            return f"{self.label} over {self.duration_s:g} s ({self.law} rest-to-rest psi(t))"
        return (f"{self.law} Lissajous path over {self.duration_s:g} s: centre {_fmt(self.center)}, amplitude "
                f"{_fmt(self.amplitude)}, multiplier {_fmt(self.multiplier)}, phase {_fmt(self.phase_rad)} rad")

    def phase(self, time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """psi = 2 pi s(t/T), dpsi/dt, d2psi/dt2 [rad, rad/s, rad/s^2]."""
        if self.law == "cycloidal":  # the same formula as laws.cycloidal, kept bit for bit as before laws existed
            return cycloidal_phase(time_s, self.duration_s)
        p = MotionLaw.with_duration(self.law, self.duration_s).progress(time_s)
        return 2.0 * np.pi * p.position, 2.0 * np.pi * p.velocity, 2.0 * np.pi * p.acceleration

    def evaluate(self, time_s: np.ndarray) -> TaskSamples:
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        if np.any(t < -1e-12) or np.any(t > self.duration_s * (1.0 + 1e-12)):
            raise TrajectoryError(f"times must lie in [0, {self.duration_s}] s")
        psi, dpsi, ddpsi = self.phase(t)
        angle = np.outer(psi, self.multiplier) + self.phase_rad
        s, c = np.sin(angle), np.cos(angle)
        am = self.amplitude * self.multiplier
        position = self.center + self.amplitude * s
        velocity = am * c * dpsi[:, None]
        acceleration = am * (c * ddpsi[:, None] - self.multiplier * s * dpsi[:, None] ** 2)
        return TaskSamples(time_s=t, position=position, velocity=velocity, acceleration=acceleration,
                           description=self.describe())


def _fmt(values: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in values) + ")"


def circle(center: np.ndarray, radius_m: float, duration_s: float, axes: tuple[int, int] = (0, 1),
           law: str = "cycloidal") -> CycloidalLissajous:
    """The paper's Eq. (11) over task coordinates ``axes``: ``x_a = c_a - r sin psi``,
    ``x_b = c_b + r cos psi``, others constant; psi = 2 pi s(t/T) with motion law ``law``."""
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
                              duration_s=duration_s, label=label, law=law, kind="circle")
