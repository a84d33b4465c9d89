r"""Position analysis of the screw solver: forward kinematics of the spanning tree and the
generic numeric inverse position problem.

Unknowns: the positions of every moving tree joint (``Description.joint_order``). Equations:
every closure's residual (``point``: position of ``frame1`` minus position of ``frame2`` in K
[m]; ``weld``: that plus the rotation vector of ``R_1^T R_2`` [rad]) and every task residual
``value - x`` of :mod:`.task` (``axis_K . p_frame`` [m] for a position, an angle [rad] for a
rotation or Euler coordinate, periodic angles wrapped into (-pi, pi]). Newton (least-squares
steps, so redundant closure rows, as in the shared-frame TriMule, are fine) is tracked along the
trajectory from the description's home: a sequential pass on a coarse subset of the samples
(predictor: the tangent, then the cubic Hermite through the last two accepted samples), then a
batched Newton refinement of every other sample from cubic Hermite guesses, in two rounds
(denser anchors with their rates first). Every accepted step passes
a branch check against its prediction; a step that fails Newton or the check is subdivided (by
the samples in between, or by continuation along the cubic Hermite task path between adjacent
samples). Every sample must close to ``RESIDUAL_TOL`` and respect the URDF joint limits; a sample
that does not raises :class:`~pkm_dyn.errors.WorkspaceError` naming the sample and time.

Frames: positions in K [m], rotations K <- link; joint positions [rad or m].
"""
from __future__ import annotations

import math
from collections.abc import Callable
from itertools import chain
from dataclasses import dataclass

import numpy as np

from ..errors import WorkspaceError
from ..trajectory import TaskSamples
from .algebra import cross, skew
from .chains import STEP_PLAIN, STEP_REVOLUTE, ScrewModel
from .task import POSITION, check_task_poses, task_rate_rows, task_residuals

#: Residual below which a Newton iterate is an assembly, and the floor every solved sample must
#: meet [m, rad]: the Pinocchio side's position floor (1e-12 m), so that the two solvers are
#: compared on equally closed loops. Round-off of a few dozen composed transforms of metre-sized
#: links is ~1e-15 m, so mechanisms up to ~100 m meet it; the quadratic Newton step after a
#: ``STEP_TOL`` step leaves ~1e-16.
RESIDUAL_TOL = 1e-12
#: Newton stops after a step smaller than this [m, rad]; convergence is quadratic, so the
#: iterate after such a step is exact to round-off (error ~ step^2).
STEP_TOL = 1e-8
#: Most Newton iterations per attempt; quadratic convergence from a tangent prediction needs
#: 3-5, so a sample still unsolved after 25 is not near a solution.
MAX_ITERATIONS = 25
#: Largest joint change of one Newton step [rad, m]: keeps a poor initial guess from leaping to
#: another assembly branch; no correction along a tracked trajectory comes near it.
MAX_STEP = 0.5
#: Number of coarse samples solved sequentially before the batched refinement: dense enough for
#: a tangent prediction to start inside Newton's basin on smooth trajectories (failing steps are
#: halved anyway), sparse enough that the sequential pass costs little.
COARSE_SAMPLES = 64
#: The batched refinement first solves samples about ``REFINE_FACTOR`` times denser than the
#: coarse ones (with their rates), then the others from Hermite guesses between those: the
#: cubic Hermite error falls as the fourth power of the spacing, so the second round's guesses
#: are ~4000 times closer and most samples need one Newton step instead of two.
REFINE_FACTOR = 8
#: Branch check: the converged step must match the trapezoid (or Hermite) prediction to this
#: fraction of its length; a jump to another assembly branch breaks it by far more.
BRANCH_FRACTION = 0.1
#: Absolute slack of the branch check [m, rad] (steps of round-off size).
BRANCH_SLACK = 1e-9
#: Continuation depth: a step that fails Newton or the branch check is halved, down to
#: ``2**-MAX_BISECTIONS`` of the task step, before the target is reported unreachable. 1024
#: sub-steps of even a full-turn sample step are < 1 degree of the path, well inside Newton's
#: basin on any smooth trajectory; a pose beyond the workspace fails at every depth anyway.
MAX_BISECTIONS = 10
#: Slack on URDF joint position limits [m, rad]: the Pinocchio side's value
#: (``pinocchio_model.kinematics.JOINT_LIMIT_TOLERANCE``), so that a trajectory touching a limit
#: exactly is not rejected for round-off, and both solvers reject the same samples.
JOINT_LIMIT_TOLERANCE = 1e-9


_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def link_placements(model: ScrewModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``R_K_link`` (N, L, 3, 3) and origin ``p_link`` in K (N, L, 3) [m] of every link
    for tree joint positions ``q`` (N, n) in ``joint_order`` [rad, m].

    Batched by tree depth (``ScrewModel.levels``): the links at one depth are placed together,
    ``R = R_parent R_origin R_axis(q)`` with Rodrigues' ``R_origin R_axis = R_origin + sin q
    R_origin [s x] + (1 - cos q) R_origin [s x]^2`` for a revolute joint, and ``p = p_parent +
    R_parent p_origin (+ R s q`` for a prismatic joint).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = q.shape[0]
    n_links = len(model.link_names)
    R = np.empty((n, n_links, 3, 3))
    p = np.empty((n, n_links, 3))
    R[:, 0] = _EYE3
    p[:, 0] = 0.0
    rev = model.revolutes
    if rev.joints.size:  # every revolute link's R_origin R_axis(q), at once
        angle = q.take(rev.joints, axis=1)[..., None, None]
        local_all = rev.origin_R + np.sin(angle) * rev.axis_cross + (1.0 - np.cos(angle)) * rev.axis_cross2
    for level in model.levels:
        Rp = R.take(level.parents, axis=1)
        if level.revolute.size:
            local = local_all[:, level.revolute_slice]
        if level.plain.size == len(level.links):
            Rk = Rp
        elif level.revolute.size == len(level.links):
            Rk = Rp @ local
        else:
            Rk = np.empty_like(Rp)
            if level.revolute.size:
                Rk[:, level.revolute] = Rp[:, level.revolute] @ local
            if level.rotated.size:
                Rk[:, level.rotated] = Rp[:, level.rotated] @ level.origin_R[level.rotated]
            if level.plain.size:
                Rk[:, level.plain] = Rp[:, level.plain]
        pk = p.take(level.parents, axis=1)
        o = level.origin_p
        for c in level.offset_components:
            pk += Rp[..., c] * o[:, c, None]
        if level.prismatic.size:
            Rs, s = Rk[:, level.prismatic], level.prismatic_axis
            axis = Rs[..., 0] * s[:, 0, None] + Rs[..., 1] * s[:, 1, None] + Rs[..., 2] * s[:, 2, None]
            pk[:, level.prismatic] += axis * q[:, level.prismatic_joints, None]
        R[:, level.links] = Rk
        p[:, level.links] = pk
    return R, p


def link_placements_one(model: ScrewModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`link_placements` of one sample, ``q`` (n,) -> ``R`` (1, L, 3, 3), ``p`` (1, L, 3):
    the same products in the same order on Python floats (``ScrewModel.steps``), link by link,
    for the sequential pass, where the batched version's many small numpy calls cost several
    times the arithmetic."""
    return _placement_arrays(*_placement_lists(model, q))


def _placement_arrays(R: list, p: list) -> tuple[np.ndarray, np.ndarray]:
    """The arrays (1, L, 3, 3) and (1, L, 3) of :func:`_placement_lists`' rows."""
    n_links = len(R)
    return (np.fromiter(chain.from_iterable(R), float, 9 * n_links).reshape(1, n_links, 3, 3),
            np.fromiter(chain.from_iterable(p), float, 3 * n_links).reshape(1, n_links, 3))


def _placement_lists(model: ScrewModel, q: np.ndarray) -> tuple[list, list]:
    """:func:`link_placements_one` as Python rows: per link its rotation (9 floats, row-major)
    and origin (3 floats)."""
    angles = np.asarray(q, dtype=float).reshape(-1).tolist()
    n_links = len(model.link_names)
    R: list = [None] * n_links
    p: list = [None] * n_links
    R[0], p[0] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    sin, cos = math.sin, math.cos
    for link, parent, (o0, o1, o2), kind, joint, origin, ax, ax2, slide, (s0, s1, s2) in model.steps:
        a0, a1, a2, a3, a4, a5, a6, a7, a8 = Rp = R[parent]
        x, y, z = p[parent]
        x, y, z = x + a0 * o0 + a1 * o1 + a2 * o2, y + a3 * o0 + a4 * o1 + a5 * o2, z + a6 * o0 + a7 * o1 + a8 * o2
        if kind == STEP_PLAIN:
            Rk = Rp
        else:
            if kind == STEP_REVOLUTE:  # Rodrigues: R_origin + sin q R_origin [s x] + (1 - cos q) R_origin [s x]^2
                sq, cq = sin(angles[joint]), 1.0 - cos(angles[joint])
                b0, b1, b2, b3, b4, b5, b6, b7, b8 = origin
                k0, k1, k2, k3, k4, k5, k6, k7, k8 = ax
                m0, m1, m2, m3, m4, m5, m6, m7, m8 = ax2
                b0, b1, b2 = b0 + sq * k0 + cq * m0, b1 + sq * k1 + cq * m1, b2 + sq * k2 + cq * m2
                b3, b4, b5 = b3 + sq * k3 + cq * m3, b4 + sq * k4 + cq * m4, b5 + sq * k5 + cq * m5
                b6, b7, b8 = b6 + sq * k6 + cq * m6, b7 + sq * k7 + cq * m7, b8 + sq * k8 + cq * m8
            else:
                b0, b1, b2, b3, b4, b5, b6, b7, b8 = origin
            Rk = (a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
                  a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
                  a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8)
        if slide >= 0:
            d = angles[slide]
            x += (Rk[0] * s0 + Rk[1] * s1 + Rk[2] * s2) * d
            y += (Rk[3] * s0 + Rk[4] * s1 + Rk[5] * s2) * d
            z += (Rk[6] * s0 + Rk[7] * s1 + Rk[8] * s2) * d
        R[link], p[link] = Rk, (x, y, z)
    return R, p


def joint_axes(model: ScrewModel, R: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis in K (N, n, 3) and a point of it in K (N, n, 3) [m] of every moving tree joint."""
    rows = model.rows
    Rc, s = R.take(rows.joint_child, axis=1), rows.joint_axis
    axes = Rc[..., 0] * s[:, 0, None] + Rc[..., 1] * s[:, 1, None] + Rc[..., 2] * s[:, 2, None]
    return axes, p.take(rows.joint_child, axis=1)


def rotation_vectors(R: np.ndarray) -> np.ndarray:
    r"""Rotation vector (axis * angle, angle in [0, pi]) of rotations (..., 3, 3) [rad], exact to
    round-off at every angle, 0 and pi included (batched :func:`~pkm_dyn.description.transforms.rotation_log`).

    With ``w = vee(R - R^T) / 2 = sin(angle) axis`` and ``cos(angle) = (tr R - 1) / 2``, the angle
    is ``atan2(|w|, cos)`` (accurate everywhere, unlike ``arccos`` near 0 and pi). For angles up
    to pi/2 the vector is ``angle / sin(angle) w`` (series near 0); beyond, where ``w`` is small
    and ``w / |w|`` would lose digits, the axis comes from the symmetric part,
    ``R + R^T - 2 cos I = 2 (1 - cos) axis axis^T`` (its largest column, ``1 - cos >= 1``), with
    the sign of ``w``.
    """
    w = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    cos_angle = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    sin_angle = np.linalg.norm(w, axis=-1)
    angle = np.arctan2(sin_angle, cos_angle)
    # angle / sin(angle) by its series where sin is tiny (1 + a^2/6 is exact to 1e-16 for a < 1e-4)
    small = angle < 1e-4
    factor = np.where(small, 1.0 + angle**2 / 6.0, angle / np.where(small, 1.0, sin_angle))
    out = factor[..., None] * w
    wide = cos_angle < 0.0  # angle > pi/2
    if np.any(wide):
        Rw, ww, cw = R[wide], w[wide], cos_angle[wide]
        outer = (Rw + np.swapaxes(Rw, -1, -2)) * 0.5 - cw[:, None, None] * np.eye(3)  # (1 - cos) a a^T
        column = np.argmax(np.diagonal(outer, axis1=-2, axis2=-1), axis=-1)
        axis = outer[np.arange(len(column)), :, column]
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        axis *= np.where(np.einsum("ni,ni->n", axis, ww) < 0.0, -1.0, 1.0)[:, None]
        out[wide] = angle[wide][:, None] * axis
    return out


def residuals(model: ScrewModel, R: np.ndarray, p: np.ndarray, task_m: np.ndarray) -> np.ndarray:
    """Closure rows then task rows (N, m) [m, rad] for target task coordinates (N, f) [m, rad]."""
    rows = model.rows
    out = np.empty((R.shape[0], rows.count))
    linked = p[:, rows.row_links]
    if rows.point_rows.size:
        out[:, rows.point_rows] = linked[:, rows.closure_a] - linked[:, rows.closure_b]
    if rows.weld.size:
        R_a = R[:, rows.row_links[rows.closure_a[rows.weld]]]
        R_b = R[:, rows.row_links[rows.closure_b[rows.weld]]]
        out[:, rows.weld_rows] = rotation_vectors(np.swapaxes(R_a, -1, -2) @ R_b)
    f = task_m.shape[1]
    out[:, rows.count - f:] = task_residuals(model.tasks, R, p, task_m)
    return out


def _pair_motion(model: ScrewModel, R: np.ndarray, p: np.ndarray, qdot: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """Per (row link, joint) pair of ``ScrewModel.rows`` (E pairs): the velocity of the link's
    origin in K (N, E, 3) per unit joint rate (scaled by the joint's rate ``qdot`` (N, n) when
    given), ``a x (p - r)`` for a revolute and ``a`` for a prismatic joint; and its angular
    velocity (N, E + 1, 3), entry E a zero block, when a weld or an angle task needs it (else
    None)."""
    rows = model.rows
    axes, points = joint_axes(model, R, p)
    a = axes.take(rows.pair_joint, axis=1)  # (N, E, 3)
    if qdot is not None:
        a = a * qdot.take(rows.pair_joint, axis=1)[..., None]
    lever = p.take(rows.pair_row_link, axis=1) - points.take(rows.pair_joint, axis=1)
    linear = cross(a, lever)
    if rows.any_prismatic:
        linear[:, rows.pair_prismatic] = a[:, rows.pair_prismatic]
    angular = None
    if rows.weld.size or rows.angular_tasks:
        E = rows.pair_link.size
        angular = np.zeros((R.shape[0], E + 1, 3))  # entry E: the zero block
        angular[:, :E] = a * ~rows.pair_prismatic[:, None]
    return linear, angular


def residual_jacobian(model: ScrewModel, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """d(residuals)/dq (N, m, n). Rotation rows use ``R_1^T (w_2 - w_1)``, exact at a closed weld
    (the Newton iterate converges to one).

    Only the (row link, joint) pairs where the joint moves the link are evaluated
    (``ScrewModel.rows``): a revolute joint (axis a through r) moves the link's origin p at
    ``a x (p - r)`` and turns it at ``a``, a prismatic joint moves it at ``a``; the closure point
    rows and position task rows are one product with the constant ``rows.linear_rows``.
    """
    rows = model.rows
    count = R.shape[0]
    n = len(model.joint_names)
    linear, angular = _pair_motion(model, R, p)
    out = (linear.reshape(count, -1) @ rows.linear_rows).reshape(count, rows.count, n)
    angular_tasks = rows.angular_tasks
    if rows.weld.size:
        R_a = R[:, rows.row_links[rows.closure_a[rows.weld]]]
        turn = np.swapaxes(angular[:, rows.weld_cells_b] - angular[:, rows.weld_cells_a], -1, -2)  # (N, w, 3, n)
        out[:, rows.weld_rows] = np.swapaxes(R_a, -1, -2) @ turn
    if angular_tasks:
        f = model.tasks.count
        lin, ang = task_rate_rows(model.tasks, R)
        angle = model.tasks.kinds != POSITION
        linear_ext = np.concatenate([linear, np.zeros((count, 1, 3))], axis=1)
        cells = rows.task_cells[angle]
        out[:, (rows.count - f) + np.flatnonzero(angle)] = (
            (linear_ext[:, cells] * lin[:, angle, None, :]).sum(axis=-1)
            + (angular[:, cells] * ang[:, angle, None, :]).sum(axis=-1))
    return out


def _scalar_rows(model: ScrewModel) -> bool:
    """Whether :func:`residuals_one` and :func:`residual_jacobian_one` take the Python-float
    route: every closure a point closure and every task coordinate a position (the weld
    rotation rows and the angles, the only wrapped coordinates, keep the batched functions)."""
    return not model.rows.weld.size and not model.rows.angular_tasks


def residuals_one(model: ScrewModel, R: np.ndarray, p: np.ndarray, task_m: np.ndarray) -> np.ndarray:
    """:func:`residuals` of one sample (``R`` (1, L, 3, 3), ``p`` (1, L, 3), ``task_m`` (1, f))
    -> (1, m), on Python floats for point closures and position tasks (``frame1 - frame2`` and
    ``axis . p - x`` row by row, as :func:`residuals` and :func:`.task.task_values`), else by
    :func:`residuals` itself."""
    if not _scalar_rows(model):
        return residuals(model, R, p, task_m)
    out = _residual_list(model, p[0].tolist(), task_m[0].tolist())
    return np.fromiter(out, float, len(out)).reshape(1, -1)


def _residual_list(model: ScrewModel, placed: list, target: list) -> list:
    """:func:`residuals_one` on Python rows: origins ``placed`` (L rows of 3 floats) and the
    target task coordinates (f floats)."""
    rows, tasks = model.rows, model.tasks
    links = rows.row_links.tolist()
    out = []
    for a, b in zip(rows.closure_a.tolist(), rows.closure_b.tolist()):  # point rows, closure by closure
        (xa, ya, za), (xb, yb, zb) = placed[links[a]], placed[links[b]]
        out += (xa - xb, ya - yb, za - zb)
    for link, (u0, u1, u2), x_k in zip(tasks.links.tolist(), tasks.axes.tolist(), target):
        x, y, z = placed[link]
        out.append((x * u0 + y * u1 + z * u2) - x_k)
    return out


def residual_jacobian_one(model: ScrewModel, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """:func:`residual_jacobian` of one sample (``R`` (1, L, 3, 3), ``p`` (1, L, 3)) -> (1, m, n):
    the (row link, joint) pairs' linear blocks on Python floats (``a x (p - r)`` for a revolute,
    ``a`` for a prismatic joint, the axis ``a = R_child s``), then the same product with
    ``rows.linear_rows``; by :func:`residual_jacobian` itself for weld closures or angle tasks."""
    if not _scalar_rows(model):
        return residual_jacobian(model, R, p)
    return _jacobian_of_lists(model, R[0].reshape(-1, 9).tolist(), p[0].tolist())


def _jacobian_of_lists(model: ScrewModel, rotations: list, placed: list) -> np.ndarray:
    """:func:`residual_jacobian_one` from Python rows (:func:`_placement_lists`)."""
    rows = model.rows
    children = rows.joint_child.tolist()
    axes = []
    for child, (s0, s1, s2) in zip(children, rows.joint_axis.tolist()):
        r = rotations[child]
        axes.append((r[0] * s0 + r[1] * s1 + r[2] * s2, r[3] * s0 + r[4] * s1 + r[5] * s2,
                     r[6] * s0 + r[7] * s1 + r[8] * s2))
    linear = []
    for link, joint, prismatic in zip(rows.pair_row_link.tolist(), rows.pair_joint.tolist(),
                                      rows.pair_prismatic.tolist()):
        a0, a1, a2 = axes[joint]
        if prismatic:
            linear += (a0, a1, a2)
            continue
        (x, y, z), (cx, cy, cz) = placed[link], placed[children[joint]]
        l0, l1, l2 = x - cx, y - cy, z - cz
        linear += (a1 * l2 - a2 * l1, a2 * l0 - a0 * l2, a0 * l1 - a1 * l0)
    return (np.fromiter(linear, float, len(linear)).reshape(1, -1) @ rows.linear_rows).reshape(1, rows.count, len(model.joint_names))


def residual_rates(model: ScrewModel, R: np.ndarray, p: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """``d(residuals)/dq qdot`` (N, m) [m/s, rad/s] for tree joint rates ``qdot`` (N, n): the
    product of :func:`residual_jacobian` with ``qdot`` without forming the Jacobian. Each
    (row link, joint) pair's axis is scaled by its joint's rate first, so the pairs' rates sum
    straight into the rows (the closure point and position task rows by one product with
    ``rows.linear_rows`` summed over the joints, each pair having one joint)."""
    rows = model.rows
    count = R.shape[0]
    n = len(model.joint_names)
    linear, angular = _pair_motion(model, R, p, qdot)
    per_row = rows.linear_rows.reshape(-1, rows.count, n).sum(axis=-1)  # (3E, m): one joint per pair
    out = linear.reshape(count, -1) @ per_row
    angular_tasks = rows.angular_tasks
    if rows.weld.size:
        R_a = R[:, rows.row_links[rows.closure_a[rows.weld]]]
        turn = (angular[:, rows.weld_cells_b] - angular[:, rows.weld_cells_a]).sum(axis=-2)  # (N, w, 3)
        out[:, rows.weld_rows] = (turn[..., None, :] @ R_a)[..., 0, :]  # R_a^T turn, as a row product
    if angular_tasks:
        f = model.tasks.count
        lin, ang = task_rate_rows(model.tasks, R)
        angle = model.tasks.kinds != POSITION
        linear_ext = np.concatenate([linear, np.zeros((count, 1, 3))], axis=1)
        cells = rows.task_cells[angle]
        out[:, (rows.count - f) + np.flatnonzero(angle)] = (
            (linear_ext[:, cells].sum(axis=-2) * lin[:, angle]).sum(axis=-1)
            + (angular[:, cells].sum(axis=-2) * ang[:, angle]).sum(axis=-1))
    return out


#: A solve whose solution exceeds this many times ``|r| / |J|`` (entries' largest magnitudes) has
#: met a condition number of that order: there LU and the pseudo-inverse (which drops singular
#: values below ~1e-15 of the largest) may part, so the sample takes the pseudo-inverse. Every
#: sample the solver accepts has condition numbers far below (``MAX_CONDITION_NUMBER`` = 1e8).
AMPLIFICATION_LIMIT = 1e10


def least_squares(J: np.ndarray, r: np.ndarray, limit: float = np.inf) -> np.ndarray:
    """``J^+ r`` (N, n) for Jacobians ``J`` (N, m, n) and right-hand sides ``r`` (N, m).

    A square ``J`` is solved by LU (``np.linalg.solve``), a tall one (redundant closure rows,
    full column rank) by its normal equations; both equal the pseudo-inverse's solution to
    round-off while ``J`` is far from singular. A sample whose solution is not finite, exceeds
    ``limit`` in any entry or ``AMPLIFICATION_LIMIT |r| / |J|`` (near a singular ``J``), a batch
    holding an exactly singular matrix, and a wide ``J`` use ``np.linalg.pinv`` instead, as before.
    """
    m, n = J.shape[-2:]
    x = None
    with np.errstate(all="ignore"):
        try:
            if m == n:
                x = np.linalg.solve(J, r[..., None])[..., 0]
            elif m > n:
                Jt = np.swapaxes(J, -1, -2)
                x = np.linalg.solve(Jt @ J, Jt @ r[..., None])[..., 0]
        except np.linalg.LinAlgError:
            x = None
        if x is None:
            return (np.linalg.pinv(J) @ r[..., None])[..., 0]
        size = np.abs(x).max(axis=-1, initial=0.0)
        amplified = size * np.abs(J).max(axis=(-1, -2), initial=0.0) > AMPLIFICATION_LIMIT * np.abs(r).max(
            axis=-1, initial=0.0)
        bad = (~(size <= limit) | amplified) & np.isfinite(J).all(axis=(-1, -2))
    if bad.any():
        x[bad] = (np.linalg.pinv(J[bad]) @ r[bad][..., None])[..., 0]
    return x


def least_squares_one(J: np.ndarray, r: np.ndarray, limit: float = np.inf) -> np.ndarray:
    """:func:`least_squares` of one sample, ``J`` (m, n) and ``r`` (m,) -> (n,), equal to it to
    the last bit: a square ``J`` by the same LU solve and the same pseudo-inverse fallbacks (a
    non-finite solution, one above ``limit`` or amplified past ``AMPLIFICATION_LIMIT``, an
    exactly singular ``J``), checked on Python floats instead of the batch's arrays (the
    sequential pass solves one sample at a time); any other shape by :func:`least_squares`."""
    m, n = J.shape
    if m != n:
        return least_squares(J[None], r[None], limit)[0]
    try:  # as stacks of one, so that the same (batched) LAPACK and matmul loops run
        x = np.linalg.solve(J[None], r[None, :, None])[0, :, 0]
    except np.linalg.LinAlgError:
        x = None
    if x is not None:
        size = float(np.abs(x).max(initial=0.0))
        # Python floats: an overflowing product is inf, never a warning
        amplified = size * float(np.abs(J).max(initial=0.0)) > AMPLIFICATION_LIMIT * float(np.abs(r).max(initial=0.0))
        if (size <= limit and not amplified) or not np.isfinite(J).all():
            return x
    return (np.linalg.pinv(J[None]) @ r[None, :, None])[0, :, 0]


#: Samples per block of the batched Newton: each sample's iteration is independent of the
#: others, and blocks of a few hundred keep the per-iteration arrays in cache (about twice as
#: fast per sample as one block of 10,000) while the per-call overhead stays small.
NEWTON_BLOCK = 512


def _newton(model: ScrewModel, q: np.ndarray, task_m: np.ndarray, *, placements: bool = False,
            into: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
    """Newton from ``q`` (N, n) toward ``task_m`` (N, f), batched (in blocks of
    ``NEWTON_BLOCK`` samples); returns (q, converged (N,), largest residual (N,)), and with
    ``placements`` also ``(R, p)`` of the converged samples (from the iteration that accepted
    them; other samples' entries are unset). ``into = (R_all, p_all, rows)``: write those
    placements into ``R_all[rows[k]], p_all[rows[k]]`` instead of returning them."""
    count = q.shape[0]
    if count == 1 and into is None:
        return _newton_one(model, q, task_m, placements=placements)
    if count <= NEWTON_BLOCK:
        return _newton_block(model, q, task_m, placements=placements, into=into)
    parts = [_newton_block(model, q[k:k + NEWTON_BLOCK], task_m[k:k + NEWTON_BLOCK], placements=placements,
                           into=None if into is None else (into[0], into[1], into[2][k:k + NEWTON_BLOCK]))
             for k in range(0, count, NEWTON_BLOCK)]
    out = tuple(np.concatenate([part[i] for part in parts]) for i in range(3))
    if placements:
        return out + (tuple(np.concatenate([part[3][i] for part in parts]) for i in range(2)),)
    return out


def _newton_one(model: ScrewModel, q: np.ndarray, task_m: np.ndarray, *, placements: bool = False
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
    """:func:`_newton_block` for one sample (the sequential pass), without the batch bookkeeping:
    the same iteration, step limit and stopping rule."""
    q = np.array(q, dtype=float)
    last_step, size, converged = np.inf, np.inf, False
    scalar = _scalar_rows(model)  # residuals and Jacobian from the Python rows, no arrays between
    target = task_m[0].tolist()
    for _ in range(MAX_ITERATIONS + 1):
        rows_R, rows_p = _placement_lists(model, q[0])
        if scalar:
            listed = _residual_list(model, rows_p, target)
            r = np.fromiter(listed, float, len(listed))
            # the largest |residual|, NaN if any is NaN (as the array's max)
            size = math.nan if any(map(math.isnan, listed)) else max(map(abs, listed))
        else:
            R, p = _placement_arrays(rows_R, rows_p)
            r = residuals(model, R, p, task_m)[0]
            size = float(np.abs(r).max())
        if last_step < STEP_TOL and size < RESIDUAL_TOL:
            converged = True
            break
        J = _jacobian_of_lists(model, rows_R, rows_p) if scalar else residual_jacobian(model, R, p)
        step = -least_squares_one(J[0], r, MAX_STEP)[None, :]
        largest = float(np.abs(step).max())
        if largest > MAX_STEP:
            step *= MAX_STEP / largest
        q += step
        last_step = float(np.abs(step).max())
    out = (q, np.array([converged]), np.array([size]))
    return out + (_placement_arrays(rows_R, rows_p),) if placements else out


def _newton_block(model: ScrewModel, q: np.ndarray, task_m: np.ndarray, *, placements: bool = False,
                  into: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
    """:func:`_newton` on one block of samples."""
    q = np.array(q, dtype=float)
    n = q.shape[0]
    converged = np.zeros(n, dtype=bool)
    residual_max = np.full(n, np.inf)
    last_step = np.full(n, np.inf)
    active = np.arange(n)
    if placements:
        R_out = np.empty((n, len(model.link_names), 3, 3))
        p_out = np.empty((n, len(model.link_names), 3))
    for _ in range(MAX_ITERATIONS + 1):
        R, p = link_placements(model, q[active])
        r = residuals(model, R, p, task_m[active])
        size = np.abs(r).max(axis=1)
        residual_max[active] = size
        done = (last_step[active] < STEP_TOL) & (size < RESIDUAL_TOL)
        if done.any():
            converged[active[done]] = True
            if placements:
                R_out[active[done]] = R[done]
                p_out[active[done]] = p[done]
            if into is not None:
                into[0][into[2][active[done]]] = R[done]
                into[1][into[2][active[done]]] = p[done]
            keep = ~done
            active, R, p, r = active[keep], R[keep], p[keep], r[keep]
        if active.size == 0:
            break
        J = residual_jacobian(model, R, p)
        step = -least_squares(J, r, MAX_STEP)
        size = np.abs(step).max(axis=1)
        step *= np.minimum(1.0, MAX_STEP / np.maximum(size, 1e-300))[:, None]
        q[active] += step
        last_step[active] = np.abs(step).max(axis=1)
    if placements:
        return q, converged, residual_max, (R_out, p_out)
    return q, converged, residual_max


def joint_rates_from_task(model: ScrewModel, q: np.ndarray, task_velocity: np.ndarray,
                          placements: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Tree joint rates (N, n) [rad/s, m/s] that keep the closures and move the task coordinates
    at ``task_velocity`` (N, f) [m/s, rad/s]: ``d(residual)/dq qdot = (0; xdot)`` (used as
    predictor); ``placements``: ``link_placements(model, q)`` when already known."""
    one = np.shape(q)[0] == 1  # the sequential pass: one sample, by the one-sample routes
    if placements is None:
        placements = link_placements_one(model, q[0]) if one else link_placements(model, q)
    J = residual_jacobian_one(model, *placements) if one else residual_jacobian(model, *placements)
    rhs = np.zeros(J.shape[:2])
    rhs[:, J.shape[1] - task_velocity.shape[1]:] = task_velocity
    return least_squares_one(J[0], rhs[0])[None, :] if one else least_squares(J, rhs)


def _hermite(s: float, h: float, x_a: np.ndarray, v_a: np.ndarray, x_b: np.ndarray,
             v_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite interpolant through ``(x_a, v_a)`` at ``s = 0`` and ``(x_b, v_b)`` at
    ``s = 1`` over a duration ``h`` [s]: position and its time derivative at ``s``."""
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    x = h00 * x_a + h10 * h * v_a + h01 * x_b + h11 * h * v_b
    v = (d00 * x_a + d01 * x_b) / h + d10 * v_a + d11 * v_b
    return x, v


def _on_branch(q_from: np.ndarray, qdot_from: np.ndarray, q_to: np.ndarray, qdot_to: np.ndarray, dt: float) -> bool:
    """Branch check of one accepted step: ``q_to`` must match the trapezoid prediction
    ``q_from + (qdot_from + qdot_to) dt / 2`` (error O(dt^3)) to ``BRANCH_FRACTION`` of the step."""
    trapezoid = q_from + 0.5 * (qdot_from + qdot_to) * dt
    jump = np.abs(q_to - trapezoid).max()
    return bool(jump <= BRANCH_FRACTION * np.abs(q_to - q_from).max() + BRANCH_SLACK)


def _continuation(model: ScrewModel, q_a: np.ndarray, qdot_a: np.ndarray, x_a: np.ndarray, v_a: np.ndarray,
                  x_b: np.ndarray, v_b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray] | None:
    r"""Track the assembly from ``(q_a, qdot_a)`` at task position ``x_a`` to ``x_b`` along the
    cubic Hermite task path through ``(x_a, v_a)`` and ``(x_b, v_b)`` over ``h`` [s]
    (continuation, as the Pinocchio side retries a failed sample in smaller task steps).

    Each sub-step is predicted by ``q + qdot dt``, corrected by Newton and accepted only if it
    passes :func:`_on_branch`; a failed sub-step is halved (down to ``2**-MAX_BISECTIONS`` of
    the path), an accepted one lets the next grow back. Returns ``(q_b, qdot_b)`` (the rates
    for ``v_b``), or None when the path cannot be followed.
    """
    s, ds = 0.0, 1.0
    q, qdot = q_a, qdot_a
    finest = 2.0 ** -MAX_BISECTIONS
    while s < 1.0:
        s_next = min(1.0, s + ds)
        x_next, v_next = _hermite(s_next, h, x_a, v_a, x_b, v_b)
        dt = (s_next - s) * h
        q_new, conv, _, placed = _newton(model, (q + qdot * dt)[None, :], x_next[None, :], placements=True)
        ok = bool(conv[0])
        if ok:
            qdot_new = joint_rates_from_task(model, q_new, v_next[None, :], placed)[0]
            ok = _on_branch(q, qdot, q_new[0], qdot_new, dt)
        if ok:
            s, q, qdot = s_next, q_new[0], qdot_new
            ds = min(2.0 * ds, 1.0)
        else:
            ds *= 0.5
            if ds < finest:
                return None
    return q, qdot


def check_joint_limits(model: ScrewModel, q: np.ndarray, time_s: np.ndarray) -> None:
    """Raise :class:`~pkm_dyn.errors.WorkspaceError` at the first sample whose tree joint
    positions ``q`` (N, n) [rad, m] leave a URDF position limit (``Joint.lower/upper``) by more
    than ``JOINT_LIMIT_TOLERANCE``; the message names the joint, its value and its limits."""
    joints = [model.description.joints[name] for name in model.joint_names]
    lower = np.array([-np.inf if j.lower is None else j.lower for j in joints])
    upper = np.array([np.inf if j.upper is None else j.upper for j in joints])
    low = q < lower - JOINT_LIMIT_TOLERANCE
    high = q > upper + JOINT_LIMIT_TOLERANCE
    bad = np.argwhere(low | high)
    if bad.size:
        k, j = (int(v) for v in bad[0])  # argwhere is row-major: first sample, then first joint
        side = "lower" if low[k, j] else "upper"
        raise WorkspaceError(
            k, float(time_s[k]),
            f"joint {model.joint_names[j]!r} at {q[k, j]:.6g} is beyond its {side} limit "
            f"(limits [{lower[j]:.6g}, {upper[j]:.6g}] {'m' if model.joint_is_prismatic[j] else 'rad'}); "
            "the trajectory leaves the workspace",
        )


def residual_maxima(model: ScrewModel, R: np.ndarray, p: np.ndarray, task_m: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Largest |closure residual| (N,) [m; rad for weld rotation rows] and largest |task
    residual| (N,) [m, rad] per sample at link placements ``R, p`` (:func:`link_placements`)
    for task positions ``task_m`` (N, f) [m, rad]."""
    r = np.abs(residuals(model, R, p, task_m))
    f = task_m.shape[1]
    closure = r[:, :r.shape[1] - f].max(axis=1, initial=0.0)
    return closure, r[:, r.shape[1] - f:].max(axis=1, initial=0.0)


def position_residuals(model: ScrewModel, q: np.ndarray, task_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest |closure residual| (N,) [m; rad for weld rotation rows] and largest |task
    residual| (N,) [m, rad] per sample at tree joint positions ``q`` (N, n) for task positions
    ``task_m`` (N, f) [m, rad]."""
    R, p = link_placements(model, q)
    return residual_maxima(model, R, p, task_m)


def velocity_residuals(model: ScrewModel, q: np.ndarray, qdot: np.ndarray, task_velocity: np.ndarray | None,
                       placements: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Twist-level consistency per sample: largest |closure velocity| (N,) [m/s; rad/s for weld
    rotation rows], ``d(closure)/dq qdot``, and largest |task velocity error| (N,) [m/s, rad/s],
    ``d(task)/dq qdot - xdot`` (NaN when ``task_velocity`` is None), for tree joint positions
    ``q`` and rates ``qdot`` (N, n); ``placements``: ``link_placements(model, q)`` when known."""
    R, p = link_placements(model, q) if placements is None else placements
    rows = residual_rates(model, R, p, np.asarray(qdot, dtype=float))  # (N, closure rows + f)
    m = rows.shape[1] - model.task_axes_K.shape[0]
    closure = np.abs(rows[:, :m]).max(axis=1, initial=0.0)
    if task_velocity is None:
        return closure, np.full(q.shape[0], np.nan)
    return closure, np.abs(rows[:, m:] - task_velocity).max(axis=1, initial=0.0)


def check_residuals(closure: np.ndarray, task: np.ndarray, time_s: np.ndarray) -> None:
    """Raise :class:`~pkm_dyn.errors.WorkspaceError` at the first sample whose closure or task
    residual (from :func:`position_residuals`) exceeds ``RESIDUAL_TOL``."""
    worst = np.maximum(closure, task)
    bad = np.flatnonzero(~(worst <= RESIDUAL_TOL))
    if bad.size:
        k = int(bad[0])
        raise WorkspaceError(
            k, float(time_s[k]),
            f"the position analysis did not close: closure residual {closure[k]:.3e} (m, rad), task residual "
            f"{task[k]:.3e} (m, rad), above {RESIDUAL_TOL:.0e}",
        )


@dataclass(frozen=True)
class PositionSolution:
    """The position analysis of N samples (:func:`position_analysis`).

    Attributes:
        q: tree joint positions (N, n) [rad, m].
        link_R, link_p: every link's rotation K <- link (N, L, 3, 3) and origin in K (N, L, 3) [m]
            at ``q`` (:func:`link_placements`, from the Newton iteration that accepted each sample).
        closure_residual, task_residual: largest |closure| [m, rad] and |task| [m, rad] residual
            per sample (N,), both <= ``RESIDUAL_TOL``.
    """

    q: np.ndarray
    link_R: np.ndarray
    link_p: np.ndarray
    closure_residual: np.ndarray
    task_residual: np.ndarray


def solve_positions(model: ScrewModel, samples: TaskSamples,
                    progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """Tree joint positions (N, n) [rad, m] of :func:`position_analysis`."""
    return position_analysis(model, samples, progress).q


def position_analysis(model: ScrewModel, samples: TaskSamples,
                      progress: Callable[[int, int], None] | None = None) -> PositionSolution:
    """Tree joint positions (N, n) [rad, m] reaching the task positions of ``samples`` with every
    closure closed to ``RESIDUAL_TOL``, tracked from the description's ``home`` on its assembly
    branch, within the URDF joint limits; with the link placements there.

    Every accepted step, between adjacent samples too, passes the branch check against its
    trapezoid (or Hermite) prediction; a step that fails it is subdivided (by intermediate
    samples where there are any, else by continuation along the cubic Hermite task path between
    the two samples) instead of being accepted.

    Raises:
        WorkspaceError: a sample no assembly reaches (near the previous sample's), a residual
            above ``RESIDUAL_TOL``, or a joint beyond its URDF limits.
        SingularityError: a pose at an Euler sequence's singularity or a rotation coordinate's
            jump (:func:`.task.check_task_poses`).
    """
    x, xdot, t = samples.position, samples.velocity, samples.time_s
    count = samples.count
    n = len(model.joint_names)
    q = np.zeros((count, n))
    qdot = np.zeros((count, n))
    solved = np.zeros(count, dtype=bool)
    link_R = np.empty((count, len(model.link_names), 3, 3))
    link_p = np.empty((count, len(model.link_names), 3))
    placed = np.zeros(count, dtype=bool)  # link_R, link_p hold the placements at q

    def fail(k: int, residual: float, how: str) -> WorkspaceError:
        return WorkspaceError(
            k, float(t[k]),
            f"no assembly reaches task position {np.array2string(x[k], precision=6, max_line_width=10**6)} m {how} "
            f"(closure/task residual {residual:.3e} after Newton, even with the step split in "
            f"{2**MAX_BISECTIONS}); the pose is probably outside the workspace",
        )

    # --- first sample: from home along the straight task-space path (pseudo-time 1 s) ----------
    home = model.description.home_vector()
    R0, p0 = link_placements(model, home[None, :])
    # the home's task coordinates, periodic angles taken within pi of the first sample's
    chord = -task_residuals(model.tasks, R0, p0, x[:1])[0]
    x_home = x[0] - chord
    # the loader accepts a home closed to HOME_CLOSURE_TOL (1e-6); close it to RESIDUAL_TOL at its
    # own task position first, or the branch check would take that gap for a jump off the branch
    closed, converged, _ = _newton(model, home[None, :], x_home[None, :])
    if converged[0]:
        home = closed[0]
    home_rate = joint_rates_from_task(model, home[None, :], chord[None, :])[0]
    reached = _continuation(model, home, home_rate, x_home, chord, x[0], chord, 1.0)
    if reached is None:
        _, _, res = _newton(model, home[None, :], x[0][None, :])
        raise fail(0, float(res[0]), "from the description's home configuration")
    q[0], solved[0] = reached[0], True
    qdot[0] = joint_rates_from_task(model, q[:1], xdot[:1])[0]

    # --- sequential pass over coarse samples, subdividing steps that fail ----------------------
    # the accepted sample before the current one in the sequential pass: (its successor, its
    # positions, rates and time), for the predictor
    previous: list = [None]

    def predict(a: int, dt: float) -> np.ndarray:
        """The cubic Hermite through the last two accepted samples' ``(q, qdot)``, extrapolated
        by ``dt`` (the tangent ``q + qdot dt`` when there is no previous sample): error O(dt^4)
        instead of O(dt^2), one Newton iteration fewer on most coarse steps."""
        if previous[0] is None or previous[0][0] != a:
            return q[a] + qdot[a] * dt
        _, q_before, qdot_before, t_before = previous[0]
        h = t[a] - t_before
        return _hermite(1.0 + dt / h, h, q_before, qdot_before, q[a], qdot[a])[0]

    def advance(a: int, b: int) -> None:
        stack = [b]
        while stack:
            target = stack[-1]
            dt = t[target] - t[a]
            if target - a == 1:  # adjacent samples: continuation between them (first try: one step)
                reached = _continuation(model, q[a], qdot[a], x[a], xdot[a], x[target], xdot[target], dt)
                if reached is None:
                    _, _, res = _newton(model, (q[a] + qdot[a] * dt)[None, :], x[target][None, :])
                    raise fail(target, float(res[0]), f"from sample {a}")
                q[target], qdot[target] = reached
                ok = True
            else:
                q_new, conv, _, at = _newton(model, predict(a, dt)[None, :], x[target][None, :], placements=True)
                ok = bool(conv[0])
                if ok:
                    qd_new = joint_rates_from_task(model, q_new, xdot[target][None, :], at)[0]
                    ok = _on_branch(q[a], qdot[a], q_new[0], qd_new, dt)
                if ok:
                    q[target], qdot[target] = q_new[0], qd_new
                    link_R[target], link_p[target], placed[target] = at[0][0], at[1][0], True
            if ok:
                solved[target] = True
                stack.pop()
                previous[0] = (target, q[a].copy(), qdot[a].copy(), t[a])
                a = target
                if progress is not None:
                    progress(a, count)
            else:
                stack.append((a + target) // 2)

    coarse = np.unique(np.linspace(0, count - 1, min(count, COARSE_SAMPLES)).round().astype(int))
    for a, b in zip(coarse[:-1], coarse[1:]):
        advance(int(a), int(b))

    # --- batched refinement of the other samples from cubic Hermite guesses, in two rounds:
    # first every stride-th sample (stride ~ coarse spacing / REFINE_FACTOR) with its rates, then
    # the rest from Hermite guesses between those (seed errors ~REFINE_FACTOR**4 smaller: most
    # need a single Newton step) -------------------------------------------------------------
    rated = solved.copy()  # the Hermite anchors: solved samples whose rates qdot are known
    stride = max(2, int(round(count / max(1, coarse.size - 1) / REFINE_FACTOR)))
    first = np.flatnonzero(~solved)
    for targets, anchors in ((first[first % stride == 0], True), (None, False)):
        rest = np.flatnonzero(~solved) if targets is None else targets
        if not rest.size:
            continue
        known = np.flatnonzero(rated)
        right = known[np.searchsorted(known, rest)]
        left = known[np.searchsorted(known, rest) - 1]
        h = (t[right] - t[left])[:, None]
        s = ((t[rest] - t[left]) / (t[right] - t[left]))[:, None]
        guess = ((2 * s**3 - 3 * s**2 + 1) * q[left] + (s**3 - 2 * s**2 + s) * h * qdot[left]
                 + (-2 * s**3 + 3 * s**2) * q[right] + (s**3 - s**2) * h * qdot[right])
        # converged samples' placements go straight into link_R, link_p (``placed`` only once accepted)
        q_new, conv, _ = _newton(model, guess, x[rest], into=(link_R, link_p, rest))
        span = np.abs(q[right] - q[left]).max(axis=1)
        conv &= np.abs(q_new - guess).max(axis=1) <= BRANCH_FRACTION * span + BRANCH_SLACK
        accepted = rest[conv]
        q[accepted] = q_new[conv]
        placed[accepted] = True
        solved[accepted] = True
        if anchors and accepted.size:
            qdot[accepted] = joint_rates_from_task(model, q[accepted], xdot[accepted],
                                                   (link_R[accepted], link_p[accepted]))
            rated[accepted] = True
    for k in np.flatnonzero(~solved):  # rare: track sequentially from the previous sample
        if not solved[k - 1] or not np.any(qdot[k - 1]):
            qdot[k - 1] = joint_rates_from_task(model, q[k - 1][None, :], xdot[k - 1][None, :])[0]
        advance(int(k - 1), int(k))

    missing = np.flatnonzero(~placed)  # the first sample, continuation targets: placed here
    if missing.size:
        link_R[missing], link_p[missing] = link_placements(model, q[missing])
    closure, task = residual_maxima(model, link_R, link_p, x)
    check_residuals(closure, task, t)
    check_joint_limits(model, q, t)
    check_task_poses(model.tasks, link_R, t)
    return PositionSolution(q=q, link_R=link_R, link_p=link_p, closure_residual=closure, task_residual=task)


__all__ = [
    "link_placements", "link_placements_one", "joint_axes", "cross", "residuals", "residuals_one", "residual_jacobian",
    "residual_jacobian_one", "residual_rates", "rotation_vectors", "least_squares",
    "least_squares_one",
    "joint_rates_from_task", "solve_positions", "position_analysis", "PositionSolution", "residual_maxima",
    "position_residuals", "velocity_residuals", "check_residuals", "check_joint_limits",
    "RESIDUAL_TOL", "STEP_TOL", "MAX_ITERATIONS", "MAX_STEP", "COARSE_SAMPLES", "REFINE_FACTOR", "MAX_BISECTIONS",
    "JOINT_LIMIT_TOLERANCE", "AMPLIFICATION_LIMIT", "NEWTON_BLOCK",
]
