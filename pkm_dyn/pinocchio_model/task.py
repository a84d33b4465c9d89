r"""Task coordinates on the Pinocchio model: values, Jacobian rows, rates and accelerations of the
three kinds of :class:`~pkm_dyn.description.TaskCoordinate`, from Pinocchio's frame placements,
velocities and classical accelerations (``LOCAL_WORLD_ALIGNED``: linear parts of the frame
origin, angular parts ``omega``, ``omegadot`` in K).

Independent of the screw solver's :mod:`pkm_dyn.screw.task` (which maps the angular velocity
through the SO(3) Jacobians): every angle here is a function ``F(R)`` of the frame's rotation
matrix, and its derivatives come by the chain rule through the matrix entries along
``Rdot = [omega x] R`` and ``Rddot = ([omegadot x] + [omega x]^2) R``. A rate is linear in
``omega``, so the Jacobian row of an angle is ``(rate(e_x), rate(e_y), rate(e_z))`` applied to
the frame's angular Jacobian rows.

* ``rotation``: the value is ``axis . pin.log3(R)``. With ``c = (tr R - 1)/2 = cos theta`` and
  ``w = vee(R - R^T)/2 = sin(theta) n``, ``phi = g(c) w``, ``g(c) = arccos(c) / sqrt(1 - c^2)``
  (``theta / sin theta``, a power series in ``1 - c`` near the identity), so ``phidot = g' cdot w +
  g wdot`` and ``phiddot = g'' cdot^2 w + g' cddot w + 2 g' cdot wdot + g wddot``.
* ``euler``: the sequence's axes are permuted onto the canonical XYZ (Tait-Bryan) or XYX (proper
  Euler) sequence, ``R' = P^T R P``; each angle is then ``atan2(y, x)``, ``asin(z)`` or
  ``acos(z)`` of entries of ``R'``, differentiated in closed form.

Units: positions [m], angles [rad]; rates per second, accelerations per second squared.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..description.model import EULER_SINGULARITY_MARGIN, PROPER_EULER_SEQUENCES, ROTATION_MAX_ANGLE_RAD, TaskCoordinate
from ..errors import SingularityError

#: Below this ``1 - cos(theta)`` the power series of ``g`` is used (the closed forms of its
#: derivatives cancel near the identity); the first omitted term there is ~1e-17.
SERIES_LIMIT = 0.1
#: ``theta / sin(theta) = sum_n G_n (1 - cos theta)^n``.
_G_SERIES = (1.0, 1 / 3, 2 / 15, 2 / 35, 8 / 315, 8 / 693, 16 / 3003, 16 / 6435, 128 / 109395, 128 / 230945,
             256 / 969969, 256 / 2028117, 1024 / 16900975, 1024 / 35102025, 2048 / 145422675, 2048 / 300540195)


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]x, shape (..., 3, 3), of vectors v (..., 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


#: ``[e_m x]`` for the three base axes: ``Rdot = [e_m x] R`` per unit angular velocity about e_m
_BASIS_SKEW = np.array([_skew(e) for e in np.eye(3)])


def _vee_antisym(M: np.ndarray) -> np.ndarray:
    """``vee(M - M^T) / 2`` over the last two axes."""
    return 0.5 * np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], axis=-1)


def _g(c: float | np.ndarray) -> tuple:
    """``g(c) = theta / sin theta`` and its first two derivatives with respect to ``c`` (a
    number, or an array of them: elementwise)."""
    if np.ndim(c) == 0:
        u = 1.0 - c
        if u < SERIES_LIMIT:
            g = sum(G * u**n for n, G in enumerate(_G_SERIES))
            dg = -sum(n * G * u ** (n - 1) for n, G in enumerate(_G_SERIES) if n >= 1)
            ddg = sum(n * (n - 1) * G * u ** (n - 2) for n, G in enumerate(_G_SERIES) if n >= 2)
            return g, dg, ddg
        s2 = 1.0 - c * c
        g = float(np.arccos(np.clip(c, -1.0, 1.0)) / np.sqrt(s2))
        dg = (c * g - 1.0) / s2
        return g, dg, (g + 3.0 * c * dg) / s2
    c = np.asarray(c, dtype=float)
    u = 1.0 - c
    near = u < SERIES_LIMIT
    g, dg, ddg = np.empty_like(c), np.empty_like(c), np.empty_like(c)
    un = u[near]
    g[near] = sum(G * un**n for n, G in enumerate(_G_SERIES))
    dg[near] = -sum(n * G * un ** (n - 1) for n, G in enumerate(_G_SERIES) if n >= 1)
    ddg[near] = sum(n * (n - 1) * G * un ** (n - 2) for n, G in enumerate(_G_SERIES) if n >= 2)
    cf = c[~near]
    s2 = 1.0 - cf * cf
    gf = np.arccos(np.clip(cf, -1.0, 1.0)) / np.sqrt(s2)
    dgf = (cf * gf - 1.0) / s2
    g[~near], dg[~near], ddg[~near] = gf, dgf, (gf + 3.0 * cf * dgf) / s2
    return g, dg, ddg


def _atan2_derivatives(y: float, x: float, yd: float, xd: float, ydd: float, xdd: float) -> tuple[float, float]:
    rho = x * x + y * y
    num = x * yd - y * xd
    return num / rho, (x * ydd - y * xdd) / rho - num * 2.0 * (x * xd + y * yd) / rho**2


class TaskFunctions:
    """The task coordinates of a description, evaluated on frame placements (``pin.SE3``)."""

    def __init__(self, tasks: Sequence[TaskCoordinate]) -> None:
        self.tasks = tuple(tasks)
        self.periodic = np.array([t.periodic for t in self.tasks], dtype=bool)
        self.permutation: list[np.ndarray | None] = []
        self.sign: list[float] = []
        for t in self.tasks:
            if t.kind != "euler":
                self.permutation.append(None)
                self.sign.append(1.0)
                continue
            i, j = ("XYZ".index(a) for a in t.sequence[:2])
            k = 3 - i - j
            sign = 1.0 if (j - i) % 3 == 1 else -1.0
            P = np.zeros((3, 3))
            P[i, 0], P[j, 1], P[k, 2] = 1.0, 1.0, sign  # columns e_i, e_j, sign e_k: det +1
            self.permutation.append(P)
            self.sign.append(sign)

    # ---- one angle and its derivatives -----------------------------------------------------
    # R, Rd, Rdd may carry leading axes (several poses and motions at once; they broadcast);
    # the results then do too.
    def _euler(self, k: int, R: np.ndarray, Rd: np.ndarray, Rdd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t, P, sign = self.tasks[k], self.permutation[k], self.sign[k]
        assert P is not None
        A, Ad, Add = P.T @ R @ P, P.T @ Rd @ P, P.T @ Rdd @ P
        proper = t.sequence in PROPER_EULER_SEQUENCES
        index = t.index
        if proper:  # canonical R' = Rx(a0) Ry(a1) Rx(a2)
            if index == 1:
                value = np.arctan2(np.hypot(A[..., 0, 1], A[..., 0, 2]), A[..., 0, 0])
                s = np.sin(value)
                rate = -Ad[..., 0, 0] / s
                return value, rate, -(Add[..., 0, 0] + rate * rate * np.cos(value)) / s
            (yi, yj), (xi, xj), xs = (((1, 0), (2, 0), -1.0) if index == 0 else ((0, 1), (0, 2), 1.0))
        else:  # canonical R' = Rx(a0) Ry(a1) Rz(sign a2)
            if index == 1:
                value = np.arctan2(A[..., 0, 2], np.hypot(A[..., 0, 0], A[..., 0, 1]))
                c = np.cos(value)
                rate = Ad[..., 0, 2] / c
                return value, rate, (Add[..., 0, 2] + rate * rate * np.sin(value)) / c
            (yi, yj), (xi, xj), xs = (((1, 2), (2, 2), 1.0) if index == 0 else ((0, 1), (0, 0), 1.0))
        ys = -1.0 if not proper else 1.0
        y, yd, ydd = ys * A[..., yi, yj], ys * Ad[..., yi, yj], ys * Add[..., yi, yj]
        x, xd, xdd = xs * A[..., xi, xj], xs * Ad[..., xi, xj], xs * Add[..., xi, xj]
        rate, acc = _atan2_derivatives(y, x, yd, xd, ydd, xdd)
        value = np.arctan2(y, x)
        if index == 2 and not proper:  # the canonical third angle is sign * a2
            return sign * value, sign * rate, sign * acc
        return value, rate, acc

    def _rotation(self, k: int, R: np.ndarray, Rd: np.ndarray, Rdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration of rotation coordinate k (its value is ``axis . log3(R)``)."""
        axis = self.tasks[k].axis_K
        c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
        cd, cdd = 0.5 * np.trace(Rd, axis1=-2, axis2=-1)[..., None], 0.5 * np.trace(Rdd, axis1=-2, axis2=-1)[..., None]
        w, wd, wdd = _vee_antisym(R), _vee_antisym(Rd), _vee_antisym(Rdd)
        g, dg, ddg = _g(c)
        if np.ndim(c):
            g, dg, ddg = g[..., None], dg[..., None], ddg[..., None]
        phid = dg * cd * w + g * wd
        phidd = ddg * cd * cd * w + dg * cdd * w + 2.0 * dg * cd * wd + g * wdd
        return phid @ axis, phidd @ axis

    def _derivatives(self, k: int, R: np.ndarray, Rd: np.ndarray, Rdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration of angle k along ``Rd``, ``Rdd``."""
        if self.tasks[k].kind == "rotation":
            return self._rotation(k, R, Rd, Rdd)
        return self._euler(k, R, Rd, Rdd)[1:]

    def _value(self, k: int, R: np.ndarray) -> float:
        t = self.tasks[k]
        if t.kind == "rotation":
            return float(t.axis_K @ pin.log3(R))
        zero = np.zeros((3, 3))
        return float(self._euler(k, R, zero, zero)[0])

    def _angle(self, k: int, R: np.ndarray, omega: np.ndarray, omegadot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration of angle k along ``Rdot = [omega x] R``, ``Rddot = ([omegadot x]
        + [omega x]^2) R``; ``R`` (..., 3, 3), ``omega`` and ``omegadot`` (..., 3)."""
        W = _skew(omega)
        Rd = W @ R
        Rdd = (_skew(omegadot) + W @ W) @ R
        return self._derivatives(k, R, Rd, Rdd)

    def _gradient(self, k: int, R: np.ndarray) -> np.ndarray:
        """d(rate)/d(omega) (3,) of angle k: its rate for unit angular velocities about x, y, z."""
        Rd = _BASIS_SKEW @ R
        return self._derivatives(k, R, Rd, np.zeros_like(Rd))[0]

    # ---- the coordinates -------------------------------------------------------------------
    def values(self, placements: Sequence[pin.SE3]) -> np.ndarray:
        """Task coordinates (f,) [m, rad] at each task's frame placement."""
        out = np.empty(len(self.tasks))
        for k, (t, M) in enumerate(zip(self.tasks, placements)):
            out[k] = t.axis_K @ M.translation if t.kind == "position" else self._value(k, M.rotation)
        return out

    def residuals(self, placements: Sequence[pin.SE3], target: np.ndarray) -> np.ndarray:
        """``values - target`` (f,) [m, rad], periodic angles wrapped into (-pi, pi]."""
        diff = self.values(placements) - target
        return np.where(self.periodic, np.pi - np.mod(np.pi - diff, 2.0 * np.pi), diff)

    def jacobian_rows(self, placements: Sequence[pin.SE3], jacobians: Sequence[np.ndarray]) -> np.ndarray:
        """Rows (f, nv): the task rates per unit tree velocity, from each frame's
        ``LOCAL_WORLD_ALIGNED`` Jacobian (6, nv)."""
        rows = np.empty((len(self.tasks), jacobians[0].shape[1]))
        for k, (t, M, J) in enumerate(zip(self.tasks, placements, jacobians)):
            if t.kind == "position":
                rows[k] = t.axis_K @ J[:3]
            else:
                rows[k] = self._gradient(k, M.rotation) @ J[3:]
        return rows

    def rates(self, placements: Sequence[pin.SE3], velocities: Sequence[pin.Motion]) -> np.ndarray:
        """Task rates (f,) [m/s, rad/s] from each frame's ``LOCAL_WORLD_ALIGNED`` velocity."""
        zero = np.zeros(3)
        return np.array([
            t.axis_K @ V.linear if t.kind == "position" else float(self._angle(k, M.rotation, V.angular, zero)[0])
            for k, (t, M, V) in enumerate(zip(self.tasks, placements, velocities))
        ])

    def accelerations(self, placements: Sequence[pin.SE3], velocities: Sequence[pin.Motion],
                      classical: Sequence[pin.Motion]) -> np.ndarray:
        """Task accelerations (f,) [m/s^2, rad/s^2] from each frame's velocity and classical
        acceleration (``LOCAL_WORLD_ALIGNED``); with the tree acceleration zero it is the drift."""
        return np.array([
            t.axis_K @ A.linear if t.kind == "position" else float(self._angle(k, M.rotation, V.angular, A.angular)[1])
            for k, (t, M, V, A) in enumerate(zip(self.tasks, placements, velocities, classical))
        ])

    def rates_and_drifts(self, rotation: np.ndarray | None, velocity: np.ndarray,
                         classical: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task rates (N, f) [m/s, rad/s] and task accelerations (N, f) [m/s^2, rad/s^2] of N
        samples at once (:meth:`rates` and :meth:`accelerations`, batched).

        ``rotation``: each task's frame rotation (N, f, 3, 3) in K (None when every coordinate
        is a position); ``velocity``, ``classical``: each task's frame velocity and classical
        acceleration (N, f, 6) ``LOCAL_WORLD_ALIGNED`` (linear; angular). With the tree
        acceleration zero the accelerations are the task drift.
        """
        count = velocity.shape[0]
        rates, accelerations = np.empty((count, len(self.tasks))), np.empty((count, len(self.tasks)))
        for k, t in enumerate(self.tasks):
            if t.kind == "position":
                rates[:, k] = velocity[:, k, :3] @ t.axis_K
                accelerations[:, k] = classical[:, k, :3] @ t.axis_K
            else:
                assert rotation is not None
                rates[:, k], accelerations[:, k] = self._angle(k, rotation[:, k], velocity[:, k, 3:], classical[:, k, 3:])
        return rates, accelerations

    def check_pose(self, placements: Sequence[pin.SE3], sample: int, time_s: float) -> None:
        """Raise :class:`~pkm_dyn.errors.SingularityError` when an Euler coordinate is within
        ``EULER_SINGULARITY_MARGIN`` of its sequence's singularity or a rotation coordinate's
        angle exceeds ``ROTATION_MAX_ANGLE_RAD``."""
        rotation = np.array([M.rotation for M in placements]).reshape(1, -1, 3, 3)
        error = self.first_singular_pose(rotation, np.array([time_s]), first_sample=sample)
        if error is not None:
            raise error

    def first_singular_pose(self, rotation: np.ndarray, time_s: np.ndarray, *,
                            first_sample: int = 0) -> SingularityError | None:
        """The :class:`~pkm_dyn.errors.SingularityError` of the first of N poses (each task's
        frame rotation, (N, f, 3, 3)) where an Euler coordinate is within
        ``EULER_SINGULARITY_MARGIN`` of its sequence's singularity or a rotation coordinate's
        angle exceeds ``ROTATION_MAX_ANGLE_RAD`` (the first such coordinate of that pose), or
        None. ``first_sample``: the trajectory index of pose 0."""
        checks: list[tuple[np.ndarray, int, np.ndarray]] = []  # (failing, coordinate, measure)
        for k, t in enumerate(self.tasks):
            if t.kind == "rotation":
                R = rotation[:, k]
                # |log3(R)| = atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2), accurate up to pi
                angle = np.arctan2(np.linalg.norm(_vee_antisym(R), axis=-1), 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0))
                checks.append((~(angle <= ROTATION_MAX_ANGLE_RAD), k, angle))
            elif t.kind == "euler":
                A = self.permutation[k].T @ rotation[:, k] @ self.permutation[k]
                proper = t.sequence in PROPER_EULER_SEQUENCES
                # |cos a1| (Tait-Bryan) or |sin a1| (proper Euler): the determinant of the rate map
                measure = np.hypot(A[:, 0, 0], A[:, 0, 1]) if not proper else np.hypot(A[:, 0, 1], A[:, 0, 2])
                checks.append((~(measure >= EULER_SINGULARITY_MARGIN), k, measure))
        if not checks:
            return None
        failing = np.array([c[0] for c in checks])  # (coordinates, N)
        bad = np.flatnonzero(failing.any(axis=0))
        if bad.size == 0:
            return None
        j = int(bad[0])
        _, k, measure = checks[int(np.flatnonzero(failing[:, j])[0])]
        t, value = self.tasks[k], float(measure[j])
        sample, time_j = first_sample + j, float(time_s[j])
        if t.kind == "rotation":
            return SingularityError(
                sample, time_j,
                f"task coordinate {t.name!r}: the rotation vector nears its jump at pi (rotation angle |phi| [rad] "
                f"{value:.4f} > {ROTATION_MAX_ANGLE_RAD:g}); the task coordinates do not determine the pose here")
        what = "|sin|" if t.sequence in PROPER_EULER_SEQUENCES else "|cos|"
        return SingularityError(
            sample, time_j,
            f"task coordinate {t.name!r}: {t.sequence} angles are at gimbal lock ({what} of the middle angle "
            f"{value:.3e} < {EULER_SINGULARITY_MARGIN:g}); the task coordinates do not determine the pose here")


__all__ = ["TaskFunctions", "SERIES_LIMIT"]
