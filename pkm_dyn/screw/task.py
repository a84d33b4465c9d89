r"""Task coordinates of the screw solver: values, rate rows and acceleration offsets of the
three kinds of :class:`~pkm_dyn.description.TaskCoordinate` (position, rotation, euler), batched
over samples, from this solver's own forward kinematics (:mod:`.position`).

Every task rate is linear in the twist of the task frame: ``xdot_k = lin_k . v_k + ang_k .
omega``, with ``v_k`` the velocity of the frame's origin and ``omega`` the platform's angular
velocity, both in K [m/s, rad/s]. ``lin = axis`` and ``ang = 0`` for a position; ``lin = 0`` for
an angle. The second derivative is ``xddot_k = lin_k . a_k + ang_k . omegadot + drift_k`` with
``drift_k`` quadratic in the angular velocity (:func:`angular_drift`): written on the platform
accelerator ``Acc = (a_A - w x v_A; wdot)``, a task row is ``(lin; r x lin + ang) . Acc`` with
``r`` the lever from A to the frame's origin.

Angles (definitions in :class:`~pkm_dyn.description.TaskCoordinate`):

* ``rotation``: ``theta = u . phi``, ``phi = log(R)``; ``phidot = J_l(phi)^-1 omega`` with
  ``J_l^-1 = I - [phi x]/2 + c(theta) [phi x]^2``, ``c = (1 - (theta/2) cot(theta/2)) / theta^2``
  (series near 0), so ``ang = J_l^-T u`` and ``drift = u . (d/dt J_l^-1) omega``.
* ``euler`` (intrinsic ``R = R_i(a0) R_j(a1) R_k(a2)``): ``omega = E adot`` with the columns of
  ``E`` the current axes of the three rotations ``c0 = e_i``, ``c1 = R_i(a0) e_j``, ``c2 = R e_k``;
  ``adot = E^-1 omega``, ``addot = E^-1 (omegadot - Edot adot)`` with ``Edot adot = a1' a0' c0 x c1
  + a2' (a0' c0 + a1' c1) x c2``; ``det E = cos a1`` (Tait-Bryan) or ``sin a1`` (proper Euler).

Units: positions [m], angles [rad]; rates per second, accelerations per second squared.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description import Description
from ..description.model import EULER_SINGULARITY_MARGIN, PROPER_EULER_SEQUENCES, ROTATION_MAX_ANGLE_RAD
from ..errors import SingularityError
from .algebra import cross

POSITION, ROTATION, EULER = 0, 1, 2
_KIND_CODE = {"position": POSITION, "rotation": ROTATION, "euler": EULER}
_AXIS = {"X": 0, "Y": 1, "Z": 2}
#: Below this rotation angle [rad] ``c(theta)`` and ``c'(theta)/theta`` come from their Taylor
#: series (the closed forms cancel catastrophically near 0); the first omitted term there is
#: ~ (0.3 / 2 pi)^16 relative, far below round-off.
SERIES_ANGLE = 0.3
#: Taylor coefficients of ``c(theta) = sum_n C_n theta^(2n)`` (from ``(x/2) cot(x/2)``'s
#: Bernoulli series).
_C_SERIES = (1 / 12, 1 / 720, 1 / 30240, 1 / 1209600, 1 / 47900160, 691 / 1307674368000, 1 / 74724249600)


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class TaskRows:
    """The description's task coordinates, compiled: per coordinate its kind code (``POSITION``,
    ``ROTATION``, ``EULER``), link index, axis (position and rotation), Euler sequence axes
    (f, 3) as 0/1/2 for x/y/z, angle index, proper-Euler flag and periodic flag."""

    kinds: np.ndarray
    links: np.ndarray
    axes: np.ndarray
    sequences: np.ndarray
    index: np.ndarray
    proper: np.ndarray
    periodic: np.ndarray
    names: tuple[str, ...]

    @property
    def count(self) -> int:
        return int(self.kinds.shape[0])


def compile_tasks(description: Description, link_index: dict[str, int]) -> TaskRows:
    tasks = description.task_coordinates
    sequences = np.array([[_AXIS[a] for a in t.sequence] if t.kind == "euler" else [0, 1, 2] for t in tasks],
                         dtype=int).reshape(-1, 3)
    return TaskRows(
        kinds=_frozen(np.array([_KIND_CODE[t.kind] for t in tasks], dtype=int)),
        links=_frozen(np.array([link_index[t.frame] for t in tasks], dtype=int)),
        axes=_frozen(np.array([t.axis_K for t in tasks], dtype=float).reshape(-1, 3)),
        sequences=_frozen(sequences),
        index=_frozen(np.array([t.index for t in tasks], dtype=int)),
        proper=_frozen(np.array([t.kind == "euler" and t.sequence in PROPER_EULER_SEQUENCES for t in tasks], dtype=bool)),
        periodic=_frozen(np.array([t.periodic for t in tasks], dtype=bool)),
        names=tuple(t.name for t in tasks),
    )


# ---- rotation vector ------------------------------------------------------------------------------
def rotation_vector(R: np.ndarray) -> np.ndarray:
    """``log(R)`` (N, 3) [rad] (the position analysis's exact batched log)."""
    from .position import rotation_vectors

    return rotation_vectors(R)


def _c_and_derivative(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``c(theta)`` and ``c'(theta) / theta`` of ``J_l^-1`` (see the module docstring)."""
    t2 = theta * theta
    small = theta < SERIES_ANGLE
    c_series = sum(C * t2**n for n, C in enumerate(_C_SERIES))
    dc_series = sum(2 * n * C * t2 ** (n - 1) for n, C in enumerate(_C_SERIES) if n > 0)
    safe = np.where(small, 1.0, theta)
    half = 0.5 * safe
    h = half / np.tan(half)
    dh = 0.5 / np.tan(half) - half / (2.0 * np.sin(half) ** 2)  # dh/dtheta
    c_direct = (1.0 - h) / safe**2
    dc_direct = (-dh / safe**2 - 2.0 * (1.0 - h) / safe**3) / safe
    return np.where(small, c_series, c_direct), np.where(small, dc_series, dc_direct)


# ---- Euler / Tait-Bryan angles ------------------------------------------------------------------
def _elementary(axis: int, angle: np.ndarray) -> np.ndarray:
    """Rotations (N, 3, 3) by ``angle`` (N,) about base axis ``axis`` (0, 1, 2)."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    a, b = (axis + 1) % 3, (axis + 2) % 3
    out[..., axis, axis] = 1.0
    out[..., a, a], out[..., b, b] = c, c
    out[..., b, a], out[..., a, b] = s, -s
    return out


def euler_angles(R: np.ndarray, sequence: np.ndarray, proper: bool) -> np.ndarray:
    """Angles (N, 3) [rad] of the intrinsic sequence ``sequence`` (axis indices) with
    ``R = R_i(a0) R_j(a1) R_k(a2)``; a0, a2 in (-pi, pi], a1 in [-pi/2, pi/2] (Tait-Bryan) or
    [0, pi] (proper Euler)."""
    i, j = int(sequence[0]), int(sequence[1])
    k = 3 - i - j
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # +1 for a cyclic (i, j, k)
    if proper:
        a0 = np.arctan2(R[:, j, i], -sign * R[:, k, i])
        a1 = np.arctan2(np.hypot(R[:, i, j], R[:, i, k]), R[:, i, i])
        a2 = np.arctan2(R[:, i, j], sign * R[:, i, k])
    else:
        a0 = np.arctan2(-sign * R[:, j, k], R[:, k, k])
        a1 = np.arctan2(sign * R[:, i, k], np.hypot(R[:, i, i], R[:, i, j]))
        a2 = np.arctan2(-sign * R[:, i, j], R[:, i, i])
    return np.stack([a0, a1, a2], axis=-1)


def euler_axes(R: np.ndarray, sequence: np.ndarray, proper: bool) -> tuple[np.ndarray, np.ndarray]:
    """Angles (N, 3) and the current rotation axes ``(c0, c1, c2)`` as columns of ``E``
    (N, 3, 3), so that ``omega = E adot``."""
    angles = euler_angles(R, sequence, proper)
    i, j, last = (int(a) for a in sequence)
    n = R.shape[0]
    c0 = np.zeros((n, 3))
    c0[:, i] = 1.0
    c1 = _elementary(i, angles[:, 0])[:, :, j]
    c2 = R[:, :, last]
    return angles, np.stack([c0, c1, c2], axis=-1)


def _inverse_rows(E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of ``E^-1`` (N, 3, 3) by cross products, and ``det E`` (N,) (exact zero guarded)."""
    c0, c1, c2 = E[..., 0], E[..., 1], E[..., 2]
    det = np.einsum("ni,ni->n", c0, cross(c1, c2))
    safe = np.where(np.abs(det) < 1e-300, 1e-300, det)
    return np.stack([cross(c1, c2), cross(c2, c0), cross(c0, c1)], axis=1) / safe[:, None, None], det


# ---- the task coordinates -------------------------------------------------------------------------
def _rotation_vectors_of(R: np.ndarray, link: int, memo: dict[int, np.ndarray]) -> np.ndarray:
    """``log(R[:, link])`` (N, 3), computed once per link and call (several rotation coordinates
    of one frame share it)."""
    if link not in memo:
        memo[link] = rotation_vector(R[:, link])
    return memo[link]


def task_values(tasks: TaskRows, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Task coordinates (N, f) [m, rad] at link rotations R (N, L, 3, 3) and origins p (N, L, 3)."""
    out = np.empty((R.shape[0], tasks.count))
    memo: dict[int, np.ndarray] = {}
    for k in range(tasks.count):
        link, kind = int(tasks.links[k]), int(tasks.kinds[k])
        if kind == POSITION:
            out[:, k] = p[:, link] @ tasks.axes[k]
        elif kind == ROTATION:
            out[:, k] = _rotation_vectors_of(R, link, memo) @ tasks.axes[k]
        else:
            out[:, k] = euler_angles(R[:, link], tasks.sequences[k], bool(tasks.proper[k]))[:, tasks.index[k]]
    return out


def task_residuals(tasks: TaskRows, R: np.ndarray, p: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``value - target`` (N, f) [m, rad]; periodic angles wrapped into (-pi, pi]."""
    diff = task_values(tasks, R, p) - target
    wrapped = np.pi - np.mod(np.pi - diff, 2.0 * np.pi)
    return np.where(tasks.periodic[None, :], wrapped, diff)


def task_rate_rows(tasks: TaskRows, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(lin, ang)`` (N, f, 3) each: ``xdot_k = lin_k . v_k + ang_k . omega`` (module docstring)."""
    n = R.shape[0]
    lin, ang = np.zeros((n, tasks.count, 3)), np.zeros((n, tasks.count, 3))
    memo: dict[int, np.ndarray] = {}
    for k in range(tasks.count):
        link, kind = int(tasks.links[k]), int(tasks.kinds[k])
        if kind == POSITION:
            lin[:, k] = tasks.axes[k]
        elif kind == ROTATION:
            phi = _rotation_vectors_of(R, link, memo)
            c, _ = _c_and_derivative(np.linalg.norm(phi, axis=-1))
            u = np.broadcast_to(tasks.axes[k], phi.shape)
            ang[:, k] = u + 0.5 * cross(phi, u) + c[:, None] * cross(phi, cross(phi, u))
        else:
            _, E = euler_axes(R[:, link], tasks.sequences[k], bool(tasks.proper[k]))
            rows, _ = _inverse_rows(E)
            ang[:, k] = rows[:, tasks.index[k]]
    return lin, ang


def angular_drift(tasks: TaskRows, R: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``drift`` (N, f) [rad/s^2]: ``xddot_k - ang_k . omegadot`` of each angle at angular velocity
    ``omega`` (N, 3) [rad/s] in K; zero for positions (their offset is the classical acceleration)."""
    out = np.zeros((R.shape[0], tasks.count))
    memo: dict[int, np.ndarray] = {}
    for k in range(tasks.count):
        link, kind = int(tasks.links[k]), int(tasks.kinds[k])
        if kind == ROTATION:
            phi = _rotation_vectors_of(R, link, memo)
            theta = np.linalg.norm(phi, axis=-1)
            c, dc_over_theta = _c_and_derivative(theta)
            phi_x_w = cross(phi, omega)
            phidot = omega - 0.5 * phi_x_w + c[:, None] * cross(phi, phi_x_w)
            cdot = dc_over_theta * np.einsum("ni,ni->n", phi, phidot)
            Jdot_w = (-0.5 * cross(phidot, omega) + cdot[:, None] * cross(phi, phi_x_w)
                      + c[:, None] * (cross(phidot, phi_x_w) + cross(phi, cross(phidot, omega))))
            out[:, k] = Jdot_w @ tasks.axes[k]
        elif kind == EULER:
            _, E = euler_axes(R[:, link], tasks.sequences[k], bool(tasks.proper[k]))
            rows, _ = _inverse_rows(E)
            rate = np.einsum("nij,nj->ni", rows, omega)
            c0, c1, c2 = E[..., 0], E[..., 1], E[..., 2]
            Edot_rate = (rate[:, 1:2] * rate[:, 0:1] * cross(c0, c1)
                         + rate[:, 2:3] * cross(rate[:, 0:1] * c0 + rate[:, 1:2] * c1, c2))
            out[:, k] = -np.einsum("ni,ni->n", rows[:, tasks.index[k]], Edot_rate)
    return out


def check_task_poses(tasks: TaskRows, R: np.ndarray, time_s: np.ndarray) -> None:
    """Raise :class:`~pkm_dyn.errors.SingularityError` at the first sample whose pose is within
    ``EULER_SINGULARITY_MARGIN`` of an Euler sequence's singularity, or whose rotation angle
    exceeds ``ROTATION_MAX_ANGLE_RAD`` for a rotation coordinate (their task rows are undefined)."""
    for k in range(tasks.count):
        link, kind = int(tasks.links[k]), int(tasks.kinds[k])
        if kind == EULER:
            _, E = euler_axes(R[:, link], tasks.sequences[k], bool(tasks.proper[k]))
            _, det = _inverse_rows(E)
            bad = np.flatnonzero(~(np.abs(det) >= EULER_SINGULARITY_MARGIN))
            what = ("|cos|" if not tasks.proper[k] else "|sin|") + " of the middle angle"
            limit = EULER_SINGULARITY_MARGIN
        elif kind == ROTATION:
            angle = np.linalg.norm(rotation_vector(R[:, link]), axis=-1)
            bad = np.flatnonzero(~(angle <= ROTATION_MAX_ANGLE_RAD))
            det, what, limit = angle, "rotation angle |phi| [rad]", ROTATION_MAX_ANGLE_RAD
        else:
            continue
        if bad.size:
            s = int(bad[0])
            seq = "".join("XYZ"[a] for a in tasks.sequences[k])
            detail = (f"{seq} angles are at gimbal lock ({what} {abs(det[s]):.3e} < {limit:g})" if kind == EULER
                      else f"the rotation vector nears its jump at pi ({what} {det[s]:.4f} > {limit:g})")
            raise SingularityError(
                s, float(time_s[s]),
                f"task coordinate {tasks.names[k]!r}: {detail}; the task coordinates do not determine the pose here",
            )


__all__ = [
    "POSITION", "ROTATION", "EULER", "TaskRows", "compile_tasks", "euler_angles", "euler_axes", "task_values",
    "task_residuals", "task_rate_rows", "angular_drift", "check_task_poses", "SERIES_ANGLE",
]
