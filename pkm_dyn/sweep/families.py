r"""Trajectory families of a study: the same motion from every start point of a grid.

A rest-to-rest progress law s(tau), 0 <= tau = t/T <= 1, drives a path of length L [m]:

- ``move``: the straight line ``x(t) = p + d s(t/T)`` from the grid point p by the displacement
  d (f task coordinates [m]), L = |d|;
- ``circle``: the full circle of radius r about the grid point c in the grid's two task
  coordinates (a, b), ``x_a = c_a + r cos(2 pi s)``, ``x_b = c_b + r sin(2 pi s)``, starting at
  c + r e_a, L = 2 pi r (the paper's Eq. (11) is the cycloidal circle).

Laws (``s``, ``ds/dtau``, ``d2s/dtau2``): cycloidal ``s = tau - sin(2 pi tau)/(2 pi)`` (peaks
s' = 2, s'' = 2 pi) and quintic ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` (peaks 15/8, 10/sqrt 3).

Duration: the shortest T keeping the path speed ``L s'/T`` within ``speed_m_s`` and the path
(tangential) acceleration ``L s''/T^2`` within ``acceleration_m_s2``:
``T = max(L s'_max / v, sqrt(L s''_max / a))``. On a circle the centripetal part, at most
``v^2 / r``, comes on top of the tangential limit.

Units: task coordinates [m] (point coordinates); time [s].
"""
from __future__ import annotations

import math

import numpy as np

from pkm_dyn.trajectory import TaskSamples

from .study import Motion

#: (peak ds/dtau, peak d2s/dtau2) of each law
LAW_PEAKS = {"cycloidal": (2.0, 2.0 * math.pi), "quintic": (15.0 / 8.0, 10.0 / math.sqrt(3.0))}


def progress(law: str, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, ds/dtau, d2s/dtau2 of ``law`` at ``tau`` in [0, 1] (dimensionless)."""
    u = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    if law == "cycloidal":
        w = 2.0 * math.pi
        return u - np.sin(w * u) / w, 1.0 - np.cos(w * u), w * np.sin(w * u)
    if law == "quintic":
        return u**3 * (10.0 - 15.0 * u + 6.0 * u**2), 30.0 * u**2 * (1.0 - u) ** 2, 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    raise ValueError(f"unknown law {law!r}")


def path_length_m(motion: Motion) -> float:
    """L [m]: |d| of a move, 2 pi r of a circle."""
    if motion.type == "move":
        return float(np.linalg.norm(motion.displacement_m))
    return 2.0 * math.pi * float(motion.radius_m)


def duration_s(motion: Motion) -> float:
    """The shortest duration [s] within the speed and path-acceleration limits (module docstring)."""
    peak_v, peak_a = LAW_PEAKS[motion.law]
    L = path_length_m(motion)
    return max(L * peak_v / motion.speed_m_s, math.sqrt(L * peak_a / motion.acceleration_m_s2))


def family_samples(motion: Motion, start: tuple[float, ...], axes: tuple[int, int], samples: int) -> TaskSamples:
    """The motion from grid point ``start`` (f task coordinates [m]) at ``samples`` evenly spaced times."""
    T = duration_s(motion)
    t = np.linspace(0.0, T, int(samples))
    s, ds, dds = progress(motion.law, t / T)
    s_t, v_t, a_t = s, ds / T, dds / T**2  # progress and its time derivatives [1, 1/s, 1/s^2]
    p = np.asarray(start, dtype=float)
    n, f = t.shape[0], p.shape[0]
    if motion.type == "move":
        d = np.asarray(motion.displacement_m, dtype=float)
        position = p + np.outer(s_t, d)
        velocity = np.outer(v_t, d)
        acceleration = np.outer(a_t, d)
        what = f"straight {motion.law} move by {_fmt(d)} m from {_fmt(p)} m"
    else:
        r = float(motion.radius_m)
        a, b = axes
        theta, dtheta, ddtheta = 2.0 * math.pi * s_t, 2.0 * math.pi * v_t, 2.0 * math.pi * a_t
        position = np.tile(p, (n, 1))
        velocity = np.zeros((n, f))
        acceleration = np.zeros((n, f))
        c, sn = np.cos(theta), np.sin(theta)
        position[:, a] += r * c
        position[:, b] += r * sn
        velocity[:, a] = -r * sn * dtheta
        velocity[:, b] = r * c * dtheta
        acceleration[:, a] = -r * (sn * ddtheta + c * dtheta**2)
        acceleration[:, b] = r * (c * ddtheta - sn * dtheta**2)
        what = f"{motion.law} circle of radius {r:g} m about {_fmt(p)} m in task coordinates {a} and {b}"
    return TaskSamples(time_s=t, position=position, velocity=velocity, acceleration=acceleration,
                       description=f"{what} over {T:.6g} s (speed <= {motion.speed_m_s:g} m/s, path acceleration "
                                   f"<= {motion.acceleration_m_s2:g} m/s^2)")


def _fmt(values: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in values) + ")"
