r"""Position analysis of the screw solver: forward kinematics of the spanning tree and the
generic numeric inverse position problem.

Unknowns: the positions of every moving tree joint (``Description.joint_order``). Equations:
every closure's residual (``point``: position of ``frame1`` minus position of ``frame2`` in K
[m]; ``weld``: that plus the rotation vector of ``R_1^T R_2`` [rad]) and every task residual
``value - x`` of :mod:`.task` (``axis_K . p_frame`` [m] for a position, an angle [rad] for a
rotation or Euler coordinate, periodic angles wrapped into (-pi, pi]). Newton (least-squares steps, so redundant closure rows, as in the
shared-frame TriMule, are fine) is tracked along the trajectory from the description's home: a
sequential pass with a tangent predictor on a coarse subset of the samples, then a batched
Newton refinement of every other sample from cubic Hermite guesses. Every accepted step passes
a branch check against its prediction; a step that fails Newton or the check is subdivided (by
the samples in between, or by continuation along the cubic Hermite task path between adjacent
samples). Every sample must close to ``RESIDUAL_TOL`` and respect the URDF joint limits; a sample
that does not raises :class:`~pkm_dyn.errors.WorkspaceError` naming the sample and time.

Frames: positions in K [m], rotations K <- link; joint positions [rad or m].
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import WorkspaceError
from ..trajectory import TaskSamples
from .chains import ScrewModel
from .task import check_task_poses, task_rate_rows, task_residuals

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


def link_placements(model: ScrewModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``R_K_link`` (N, L, 3, 3) and origin ``p_link`` in K (N, L, 3) [m] of every link
    for tree joint positions ``q`` (N, n) in ``joint_order`` [rad, m]."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = q.shape[0]
    n_links = len(model.link_names)
    R = np.empty((n, n_links, 3, 3))
    p = np.empty((n, n_links, 3))
    R[:, 0] = np.eye(3)
    p[:, 0] = 0.0
    for k in range(1, n_links):
        parent = model.link_parent[k]
        Rp = R[:, parent]
        p[:, k] = p[:, parent] + Rp @ model.origin_p[k]
        j = model.link_joint[k]
        if j < 0:
            R[:, k] = Rp @ model.origin_R[k]
        elif model.joint_is_prismatic[j]:
            R[:, k] = Rp @ model.origin_R[k]
            p[:, k] += (R[:, k] @ model.axis_local[k]) * q[:, j, None]
        else:
            angle = q[:, j]
            local = (model.origin_R[k] + np.sin(angle)[:, None, None] * model.axis_cross[k]
                     + (1.0 - np.cos(angle))[:, None, None] * model.axis_cross2[k])
            R[:, k] = Rp @ local
    return R, p


def joint_axes(model: ScrewModel, R: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis in K (N, n, 3) and a point of it in K (N, n, 3) [m] of every moving tree joint."""
    n_joints = len(model.joint_names)
    child = np.empty(n_joints, dtype=int)
    for k, j in enumerate(model.link_joint):
        if j >= 0:
            child[j] = k
    axes = np.einsum("nkij,kj->nki", R[:, child], model.axis_local[child])
    return axes, p[:, child]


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
    rows = []
    for ctype, i1, i2, _ in model.closures:
        rows.append(p[:, i1] - p[:, i2])
        if ctype == "weld":
            rows.append(rotation_vectors(np.swapaxes(R[:, i1], -1, -2) @ R[:, i2]))
    rows.append(task_residuals(model.tasks, R, p, task_m))
    return np.concatenate(rows, axis=1)


def residual_jacobian(model: ScrewModel, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """d(residuals)/dq (N, m, n). Rotation rows use ``R_1^T (w_2 - w_1)``, exact at a closed weld
    (the Newton iterate converges to one)."""
    axes, points = joint_axes(model, R, p)
    prismatic = model.joint_is_prismatic

    def point_rows(link: int) -> np.ndarray:  # (N, 3, n): d p_link / dq
        lever = p[:, link, None, :] - points
        cols = np.where(prismatic[None, :, None], axes, np.cross(axes, lever))
        return np.swapaxes(cols * model.moved_by[link][None, :, None], 1, 2)

    def angular_rows(link: int) -> np.ndarray:  # (N, 3, n): angular velocity of link per joint rate
        cols = axes * (model.moved_by[link] & ~prismatic)[None, :, None]
        return np.swapaxes(cols, 1, 2)

    rows = []
    for ctype, i1, i2, _ in model.closures:
        rows.append(point_rows(i1) - point_rows(i2))
        if ctype == "weld":
            rows.append(np.swapaxes(R[:, i1], -1, -2) @ (angular_rows(i2) - angular_rows(i1)))
    lin, ang = task_rate_rows(model.tasks, R)
    for k, link in enumerate(model.task_links):
        rows.append((np.einsum("ni,nij->nj", lin[:, k], point_rows(int(link)))
                     + np.einsum("ni,nij->nj", ang[:, k], angular_rows(int(link))))[:, None, :])
    return np.concatenate(rows, axis=1)


def _newton(model: ScrewModel, q: np.ndarray, task_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newton from ``q`` (N, n) toward ``task_m`` (N, f), batched; returns (q, converged (N,),
    largest residual (N,))."""
    q = np.array(q, dtype=float)
    n = q.shape[0]
    converged = np.zeros(n, dtype=bool)
    residual_max = np.full(n, np.inf)
    last_step = np.full(n, np.inf)
    active = np.arange(n)
    for _ in range(MAX_ITERATIONS + 1):
        R, p = link_placements(model, q[active])
        r = residuals(model, R, p, task_m[active])
        residual_max[active] = np.abs(r).max(axis=1)
        done = (last_step[active] < STEP_TOL) & (residual_max[active] < RESIDUAL_TOL)
        converged[active[done]] = True
        keep = ~done
        active = active[keep]
        if active.size == 0:
            break
        J = residual_jacobian(model, R[keep], p[keep])
        step = -np.einsum("nij,nj->ni", np.linalg.pinv(J), r[keep])
        size = np.abs(step).max(axis=1)
        step *= np.minimum(1.0, MAX_STEP / np.maximum(size, 1e-300))[:, None]
        q[active] += step
        last_step[active] = np.abs(step).max(axis=1)
    return q, converged, residual_max


def joint_rates_from_task(model: ScrewModel, q: np.ndarray, task_velocity: np.ndarray) -> np.ndarray:
    """Tree joint rates (N, n) [rad/s, m/s] that keep the closures and move the task coordinates
    at ``task_velocity`` (N, f) [m/s, rad/s]: ``d(residual)/dq qdot = (0; xdot)`` (used as predictor)."""
    R, p = link_placements(model, q)
    J = residual_jacobian(model, R, p)
    rhs = np.zeros(J.shape[:2])
    rhs[:, J.shape[1] - task_velocity.shape[1]:] = task_velocity
    return np.einsum("nij,nj->ni", np.linalg.pinv(J), rhs)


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
        q_new, conv, _ = _newton(model, (q + qdot * dt)[None, :], x_next[None, :])
        ok = bool(conv[0])
        if ok:
            qdot_new = joint_rates_from_task(model, q_new, v_next[None, :])[0]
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


def position_residuals(model: ScrewModel, q: np.ndarray, task_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest |closure residual| (N,) [m; rad for weld rotation rows] and largest |task
    residual| (N,) [m, rad] per sample at tree joint positions ``q`` (N, n) for task positions
    ``task_m`` (N, f) [m, rad]."""
    R, p = link_placements(model, q)
    r = np.abs(residuals(model, R, p, task_m))
    f = task_m.shape[1]
    closure = r[:, :r.shape[1] - f].max(axis=1, initial=0.0)
    return closure, r[:, r.shape[1] - f:].max(axis=1, initial=0.0)


def velocity_residuals(model: ScrewModel, q: np.ndarray, qdot: np.ndarray,
                       task_velocity: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Twist-level consistency per sample: largest |closure velocity| (N,) [m/s; rad/s for weld
    rotation rows], ``d(closure)/dq qdot``, and largest |task velocity error| (N,) [m/s, rad/s],
    ``d(task)/dq qdot - xdot`` (NaN when ``task_velocity`` is None), for tree joint positions
    ``q`` and rates ``qdot`` (N, n)."""
    R, p = link_placements(model, q)
    rows = np.einsum("nij,nj->ni", residual_jacobian(model, R, p), qdot)  # (N, closure rows + f)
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


def solve_positions(model: ScrewModel, samples: TaskSamples,
                    progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """Tree joint positions (N, n) [rad, m] reaching the task positions of ``samples`` with every
    closure closed to ``RESIDUAL_TOL``, tracked from the description's ``home`` on its assembly
    branch, within the URDF joint limits.

    Every accepted step, between adjacent samples too, passes the branch check against its
    trapezoid (or Hermite) prediction; a step that fails it is subdivided (by intermediate
    samples where there are any, else by continuation along the cubic Hermite task path between
    the two samples) instead of being accepted.

    Raises:
        WorkspaceError: a sample no assembly reaches (near the previous sample's), a residual
            above ``RESIDUAL_TOL``, or a joint beyond its URDF limits.
    """
    x, xdot, t = samples.position, samples.velocity, samples.time_s
    count = samples.count
    n = len(model.joint_names)
    q = np.zeros((count, n))
    qdot = np.zeros((count, n))
    solved = np.zeros(count, dtype=bool)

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
                q_new, conv, _ = _newton(model, (q[a] + qdot[a] * dt)[None, :], x[target][None, :])
                ok = bool(conv[0])
                if ok:
                    qd_new = joint_rates_from_task(model, q_new, xdot[target][None, :])[0]
                    ok = _on_branch(q[a], qdot[a], q_new[0], qd_new, dt)
                if ok:
                    q[target], qdot[target] = q_new[0], qd_new
            if ok:
                solved[target] = True
                stack.pop()
                a = target
                if progress is not None:
                    progress(a, count)
            else:
                stack.append((a + target) // 2)

    coarse = np.unique(np.linspace(0, count - 1, min(count, COARSE_SAMPLES)).round().astype(int))
    for a, b in zip(coarse[:-1], coarse[1:]):
        advance(int(a), int(b))

    # --- batched refinement of the other samples from cubic Hermite guesses --------------------
    rest = np.flatnonzero(~solved)
    if rest.size:
        known = np.flatnonzero(solved)
        right = known[np.searchsorted(known, rest)]
        left = known[np.searchsorted(known, rest) - 1]
        h = (t[right] - t[left])[:, None]
        s = ((t[rest] - t[left]) / (t[right] - t[left]))[:, None]
        guess = ((2 * s**3 - 3 * s**2 + 1) * q[left] + (s**3 - 2 * s**2 + s) * h * qdot[left]
                 + (-2 * s**3 + 3 * s**2) * q[right] + (s**3 - s**2) * h * qdot[right])
        q_new, conv, _ = _newton(model, guess, x[rest])
        span = np.abs(q[right] - q[left]).max(axis=1)
        conv &= np.abs(q_new - guess).max(axis=1) <= BRANCH_FRACTION * span + BRANCH_SLACK
        q[rest[conv]] = q_new[conv]
        solved[rest[conv]] = True
        for k in rest[~conv]:  # rare: track sequentially from the previous sample
            if not solved[k - 1] or not np.any(qdot[k - 1]):
                qdot[k - 1] = joint_rates_from_task(model, q[k - 1][None, :], xdot[k - 1][None, :])[0]
            advance(int(k - 1), int(k))

    check_residuals(*position_residuals(model, q, x), t)
    check_joint_limits(model, q, t)
    check_task_poses(model.tasks, link_placements(model, q)[0], t)
    return q


__all__ = [
    "link_placements", "joint_axes", "residuals", "residual_jacobian", "rotation_vectors",
    "joint_rates_from_task", "solve_positions",
    "position_residuals", "velocity_residuals", "check_residuals", "check_joint_limits",
    "RESIDUAL_TOL", "STEP_TOL", "MAX_ITERATIONS", "MAX_STEP", "COARSE_SAMPLES", "MAX_BISECTIONS",
    "JOINT_LIMIT_TOLERANCE",
]
