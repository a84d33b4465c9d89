r"""Task coordinates on MuJoCo's side: values, Jacobian rows, rates and accelerations of the three
kinds of :class:`~pkm_dyn.description.TaskCoordinate` (README, "Task coordinates"), from a task
site's position ``data.site_xpos``, orientation ``data.site_xmat`` (R, K <- frame), MuJoCo's site
Jacobians ``mj_jacSite`` (Jp, Jr; K axes) and their derivatives ``mj_jacDot``.

Written here in pure numpy, independent of the other two engines' task code. With ``omega`` the
frame's angular velocity in K and ``omegadot`` its derivative:

* ``position`` [m]: ``axis_K . p``, rate ``axis_K . v_p``, acceleration ``axis_K . a_p``.
* ``rotation`` [rad]: ``axis . phi``, ``phi = log(R)`` (own SO(3) log); ``phidot = Jl^-1(phi)
  omega`` with the inverse left Jacobian ``Jl^-1(phi) = I - [phi x]/2 + beta(theta) [phi x]^2``,
  ``beta = (1 - (theta/2) cot(theta/2)) / theta^2``; ``phiddot = Jl^-1 omegadot + d(Jl^-1)/dt
  omega``, ``d(Jl^-1)/dt = -[phidot x]/2 + beta' thetadot [phi x]^2 + beta ([phidot x][phi x] +
  [phi x][phidot x])``. ``beta`` and ``beta'/theta`` by their Bernoulli series below
  ``SERIES_LIMIT_RAD``.
* ``euler`` [rad]: the angles ``a`` of the intrinsic sequence ``R = R_i(a0) R_j(a1) R_k(a2)``
  from the entries of R (after permuting the sequence onto XYZ or XYX), and their rates through
  the Euler-rate map ``omega = E(a) adot``, ``E = [u0 u1 u2]``, ``u0 = e_i``, ``u1 = R_i(a0) e_j``,
  ``u2 = R_i(a0) R_j(a1) e_k``: ``adot = E^-1 omega``, ``addot = E^-1 (omegadot - u1dot a1dot -
  u2dot a2dot)`` with ``u1dot = (a0dot u0) x u1``, ``u2dot = (a0dot u0 + a1dot u1) x u2``.
  ``det E = cos a1`` (Tait-Bryan) or ``sin a1`` (proper Euler), up to sign.

Singular poses are refused as in the description's docs: ``|cos a1|`` or ``|sin a1|`` below
``EULER_SINGULARITY_MARGIN``, rotation angle ``|phi|`` above ``ROTATION_MAX_ANGLE_RAD``.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..description.model import EULER_SINGULARITY_MARGIN, PROPER_EULER_SEQUENCES, ROTATION_MAX_ANGLE_RAD, TaskCoordinate
from ..errors import SingularityError

#: Below this rotation angle [rad] beta and beta'/theta come from their series (the closed forms
#: cancel near the identity: relative error ~1e-16/theta^4); the first omitted series term at
#: 0.5 rad is ~1e-17 relative.
SERIES_LIMIT_RAD = 0.5
#: Below this cos(theta) (theta > ~3.0 rad) the log takes the axis from the symmetric part of R
#: (theta / sin theta amplifies round-off near pi).
LOG_NEAR_PI_COS = -0.95

_BERNOULLI_2N = (1 / 6, 1 / 30, 1 / 42, 1 / 30, 5 / 66, 691 / 2730, 7 / 6, 3617 / 510)
#: beta(theta) = sum_{n>=1} |B_2n| theta^(2n-2) / (2n)!
_BETA_SERIES = tuple(b / float(np.prod(np.arange(1, 2 * n + 1))) for n, b in enumerate(_BERNOULLI_2N, start=1))


def skew(v: np.ndarray) -> np.ndarray:
    """``[v x]`` (3, 3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector ``phi`` (3,) [rad], ``|phi| <= pi``, with ``R = exp([phi x])``."""
    c = float(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0))
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin(theta) n
    s = float(np.linalg.norm(w))
    theta = float(np.arctan2(s, c))
    if c > LOG_NEAR_PI_COS:
        return w * (theta / s if s > 1e-300 else 1.0) if theta > 1e-8 else w * (1.0 + theta * theta / 6.0)
    # n n^T = ((R + R^T)/2 - c I) / (1 - c); the largest diagonal entry gives n, w its sign
    N = (0.5 * (R + R.T) - c * np.eye(3)) / (1.0 - c)
    i = int(np.argmax(np.diag(N)))
    n = N[:, i] / np.sqrt(N[i, i])
    if n @ w < 0.0:
        n = -n
    return theta * n


def _beta(theta: float) -> tuple[float, float]:
    """``beta(theta)`` and ``beta'(theta) / theta``."""
    if theta < SERIES_LIMIT_RAD:
        t2 = theta * theta
        beta = sum(c * t2 ** (n - 1) for n, c in enumerate(_BETA_SERIES, start=1))
        dbeta_over_theta = sum(c * (2 * n - 2) * t2 ** (n - 2) for n, c in enumerate(_BETA_SERIES, start=1) if n >= 2)
        return beta, dbeta_over_theta
    half = 0.5 * theta
    cot = np.cos(half) / np.sin(half)
    beta = 1.0 / theta**2 - cot / (2.0 * theta)
    dbeta = -2.0 / theta**3 + cot / (2.0 * theta**2) + 1.0 / (4.0 * theta * np.sin(half) ** 2)
    return float(beta), float(dbeta / theta)


def inverse_left_jacobian(phi: np.ndarray) -> np.ndarray:
    """``Jl^-1(phi)`` (3, 3): ``phidot = Jl^-1(phi) omega`` for ``Rdot = [omega x] R``."""
    P = skew(phi)
    return np.eye(3) - 0.5 * P + _beta(float(np.linalg.norm(phi)))[0] * (P @ P)


def rotation_derivatives(R: np.ndarray, omega: np.ndarray, omegadot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``phi``, ``phidot``, ``phiddot`` (3,) each [rad, rad/s, rad/s^2] along ``omega``, ``omegadot`` (K)."""
    phi = so3_log(R)
    theta = float(np.linalg.norm(phi))
    beta, dbeta_over_theta = _beta(theta)
    P = skew(phi)
    P2 = P @ P
    Jinv = np.eye(3) - 0.5 * P + beta * P2
    phid = Jinv @ omega
    Pd = skew(phid)
    # beta' thetadot = beta'/theta (phi . phidot)
    Jinv_dot = -0.5 * Pd + dbeta_over_theta * float(phi @ phid) * P2 + beta * (Pd @ P + P @ Pd)
    return phi, phid, Jinv @ omegadot + Jinv_dot @ omega


def _axis_rotation(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def euler_angles(R: np.ndarray, sequence: str) -> np.ndarray:
    """The three intrinsic angles (3,) [rad] of ``sequence``: a0, a2 in (-pi, pi], a1 in
    [-pi/2, pi/2] (Tait-Bryan) or [0, pi] (proper Euler)."""
    i, j = ("XYZ".index(a) for a in sequence[:2])
    k = 3 - i - j
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    P = np.zeros((3, 3))
    P[i, 0], P[j, 1], P[k, 2] = 1.0, 1.0, sign  # columns e_i, e_j, sign e_k (det +1)
    A = P.T @ R @ P
    if sequence in PROPER_EULER_SEQUENCES:  # A = Rx(a0) Ry(a1) Rx(a2)
        return np.array([np.arctan2(A[1, 0], -A[2, 0]), np.arctan2(np.hypot(A[0, 1], A[0, 2]), A[0, 0]),
                         np.arctan2(A[0, 1], A[0, 2])])
    # A = Rx(a0) Ry(a1) Rz(sign a2)
    return np.array([np.arctan2(-A[1, 2], A[2, 2]), np.arctan2(A[0, 2], np.hypot(A[0, 0], A[0, 1])),
                     sign * np.arctan2(-A[0, 1], A[0, 0])])


def euler_rate_map(angles: np.ndarray, sequence: str) -> np.ndarray:
    """``E`` (3, 3), columns u0, u1, u2 (K axes): ``omega = E adot``."""
    axes = ["XYZ".index(a) for a in sequence]
    R0 = _axis_rotation(axes[0], angles[0])
    R01 = R0 @ _axis_rotation(axes[1], angles[1])
    return np.column_stack([np.eye(3)[axes[0]], R0[:, axes[1]], R01[:, axes[2]]])


def euler_derivatives(R: np.ndarray, sequence: str, omega: np.ndarray, omegadot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angles, rates and accelerations (3,) each of ``sequence`` along ``omega``, ``omegadot`` (K)."""
    a = euler_angles(R, sequence)
    E = euler_rate_map(a, sequence)
    ad = np.linalg.solve(E, omega)
    u0, u1, u2 = E.T
    u1d = np.cross(ad[0] * u0, u1)
    u2d = np.cross(ad[0] * u0 + ad[1] * u1, u2)
    return a, ad, np.linalg.solve(E, omegadot - u1d * ad[1] - u2d * ad[2])


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped into (-pi, pi]."""
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


class MujocoTaskRows:
    """The task coordinates of a description on MuJoCo's task sites.

    Every method takes the sites' orientations ``R`` (f, 3, 3) (``data.site_xmat`` reshaped) and,
    where needed, positions, velocities or Jacobians, all in K axes.
    """

    def __init__(self, tasks: Sequence[TaskCoordinate]) -> None:
        self.tasks = tuple(tasks)
        self.periodic = np.array([t.periodic for t in self.tasks], dtype=bool)
        self.axes_K = np.array([t.axis_K for t in self.tasks], dtype=float).reshape(-1, 3)

    def _angle(self, k: int, R: np.ndarray, omega: np.ndarray, omegadot: np.ndarray) -> tuple[float, float, float]:
        t = self.tasks[k]
        if t.kind == "rotation":
            phi, phid, phidd = rotation_derivatives(R, omega, omegadot)
            return float(t.axis_K @ phi), float(t.axis_K @ phid), float(t.axis_K @ phidd)
        a, ad, add = euler_derivatives(R, t.sequence, omega, omegadot)
        return float(a[t.index]), float(ad[t.index]), float(add[t.index])

    def values(self, positions_K: np.ndarray, rotations: np.ndarray) -> np.ndarray:
        """Task coordinates (f,) [m, rad]."""
        out = np.empty(len(self.tasks))
        for k, t in enumerate(self.tasks):
            if t.kind == "position":
                out[k] = t.axis_K @ positions_K[k]
            elif t.kind == "rotation":
                out[k] = t.axis_K @ so3_log(rotations[k])
            else:
                out[k] = euler_angles(rotations[k], t.sequence)[t.index]
        return out

    def wrap(self, difference: np.ndarray) -> np.ndarray:
        """A difference of task coordinates (f,) with the periodic angles wrapped into (-pi, pi]."""
        return np.where(self.periodic, wrap_angle(difference), difference)

    def gradient(self, k: int, R: np.ndarray) -> np.ndarray:
        """d(rate of angle k)/d(omega) (3,)."""
        t = self.tasks[k]
        if t.kind == "rotation":
            return t.axis_K @ inverse_left_jacobian(so3_log(R))
        a = euler_angles(R, t.sequence)
        return np.linalg.inv(euler_rate_map(a, t.sequence))[t.index]

    def jacobian_row(self, k: int, R: np.ndarray, jp: np.ndarray, jr: np.ndarray) -> np.ndarray:
        """Row (nv,) of task k from its site's Jacobians (3, nv) each."""
        t = self.tasks[k]
        return t.axis_K @ jp if t.kind == "position" else self.gradient(k, R) @ jr

    def rate(self, k: int, R: np.ndarray, velocity_K: np.ndarray, omega_K: np.ndarray) -> float:
        """Rate of task k [m/s, rad/s] from its site's linear velocity and angular velocity (K)."""
        t = self.tasks[k]
        return float(t.axis_K @ velocity_K) if t.kind == "position" else self._angle(k, R, omega_K, np.zeros(3))[1]

    def acceleration(self, k: int, R: np.ndarray, acceleration_K: np.ndarray, omega_K: np.ndarray,
                     omegadot_K: np.ndarray) -> float:
        """Acceleration of task k [m/s^2, rad/s^2] from its site's linear acceleration, angular
        velocity and angular acceleration (K); with ``qacc = 0`` (``Jdot v`` terms) the drift."""
        t = self.tasks[k]
        if t.kind == "position":
            return float(t.axis_K @ acceleration_K)
        return self._angle(k, R, omega_K, omegadot_K)[2]

    def check_pose(self, rotations: np.ndarray, sample: int, time_s: float) -> None:
        """Raise :class:`~pkm_dyn.errors.SingularityError` at an Euler gimbal lock (within
        ``EULER_SINGULARITY_MARGIN``) or a rotation angle above ``ROTATION_MAX_ANGLE_RAD``."""
        for k, t in enumerate(self.tasks):
            if t.kind == "rotation":
                angle = float(np.linalg.norm(so3_log(rotations[k])))
                if not angle <= ROTATION_MAX_ANGLE_RAD:
                    raise SingularityError(
                        sample, time_s,
                        f"task coordinate {t.name!r} on MuJoCo's side: the rotation vector nears its jump at pi "
                        f"(rotation angle |phi| [rad] {angle:.4f} > {ROTATION_MAX_ANGLE_RAD:g}); the task coordinates "
                        "do not determine the pose here")
            elif t.kind == "euler":
                a1 = float(euler_angles(rotations[k], t.sequence)[1])
                proper = t.sequence in PROPER_EULER_SEQUENCES
                measure = abs(np.sin(a1)) if proper else abs(np.cos(a1))
                if not measure >= EULER_SINGULARITY_MARGIN:
                    what = "|sin|" if proper else "|cos|"
                    raise SingularityError(
                        sample, time_s,
                        f"task coordinate {t.name!r} on MuJoCo's side: {t.sequence} angles are at gimbal lock ({what} "
                        f"of the middle angle {measure:.3e} < {EULER_SINGULARITY_MARGIN:g}); the task coordinates do "
                        "not determine the pose here")


__all__ = ["MujocoTaskRows", "so3_log", "euler_angles", "euler_rate_map", "euler_derivatives", "rotation_derivatives",
           "inverse_left_jacobian", "wrap_angle", "SERIES_LIMIT_RAD"]
