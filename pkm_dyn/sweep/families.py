r"""Trajectory families of a study: the same motion from every start point of a grid.

A rest-to-rest progress law s(tau), 0 <= tau = t/T <= 1, drives a path of length L [m]:

- ``move``: the straight line ``x(t) = p + d s(t/T)`` from the grid point p by the displacement
  d (f task coordinates [m]), L = |d|;
- ``circle``: the full circle of radius r about the grid point c in the grid's two task
  coordinates (a, b), ``x_a = c_a + r cos(2 pi s)``, ``x_b = c_b + r sin(2 pi s)``, starting at
  c + r e_a, L = 2 pi r (the paper's Eq. (11) is the cycloidal circle).

Laws: the rest-to-rest laws of :mod:`pkm_dyn.trajectory.laws` (``cycloidal``, ``quintic``,
``trapezoidal``, ``s_curve``), through :meth:`~pkm_dyn.trajectory.laws.MotionLaw.within_limits`.

Duration: the shortest T keeping the path speed ``L s'/T`` within ``speed_m_s``, the path
(tangential) acceleration ``L s''/T^2`` within ``acceleration_m_s2`` and, for ``s_curve``, the
path jerk within ``jerk_m_s3``: the progress limits are these divided by L. For cycloidal and
quintic, ``T = max(L s'_max / v, sqrt(L s''_max / a))``. On a circle the centripetal part, at
most ``v^2 / r``, comes on top of the tangential limit.

Units: task coordinates [m] (point coordinates); time [s].
"""
from __future__ import annotations

import math

import numpy as np

from pkm_dyn.trajectory import TaskSamples
from pkm_dyn.trajectory.laws import MotionLaw

from .study import Motion


def path_length_m(motion: Motion) -> float:
    """L [m]: |d| of a move, 2 pi r of a circle."""
    if motion.type == "move":
        return float(np.linalg.norm(motion.displacement_m))
    return 2.0 * math.pi * float(motion.radius_m)


def motion_law(motion: Motion) -> MotionLaw:
    """The progress law of ``motion`` with the shortest duration within its limits (module docstring)."""
    L = path_length_m(motion)
    jerk = None if motion.jerk_m_s3 is None else motion.jerk_m_s3 / L
    return MotionLaw.within_limits(motion.law, velocity=motion.speed_m_s / L,
                                   acceleration=motion.acceleration_m_s2 / L, jerk=jerk)


def duration_s(motion: Motion) -> float:
    """The shortest duration [s] within the speed, path-acceleration (and jerk) limits."""
    return motion_law(motion).duration_s


def family_samples(motion: Motion, start: tuple[float, ...], axes: tuple[int, int], samples: int) -> TaskSamples:
    """The motion from grid point ``start`` (f task coordinates [m]) at ``samples`` evenly spaced times."""
    law = motion_law(motion)
    T = law.duration_s
    t = np.linspace(0.0, T, int(samples))
    p_t = law.progress(t)
    s_t, v_t, a_t = p_t.position, p_t.velocity, p_t.acceleration  # progress and its time derivatives [1, 1/s, 1/s^2]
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
