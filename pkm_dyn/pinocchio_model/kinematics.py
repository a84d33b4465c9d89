r"""Closed-loop kinematics of one trajectory sample on the Pinocchio model.

Unknowns: the tree configuration q (velocity v, acceleration a). Equations, stacked as the
kinematic matrix ``K = [J; J_t]`` ((m + f) x nv):

* positions: the closure errors ``c(q) = 0`` (m rows) and the task residuals
  ``value(q) - x = 0`` (f rows; a position ``axis_K . p_frame`` [m] or an angle of the frame
  [rad], :mod:`.task`), solved by Newton with least-squares steps
  ``dq = -K^+ (c; t - x)``, ``q <- integrate(q, dq)``;
* velocities: ``J v = 0`` and ``J_t v = xdot``;
* accelerations: ``J a + gamma = 0`` and ``J_t a + drift_t = xddot``, with ``gamma`` and the task
  drift (the task accelerations at ``a = 0``, from the frames' classical accelerations) from
  ``forwardKinematics(q, v, 0)``.

With redundant closure rows (the shared-frame TriMule) K has more rows than columns but full
column rank; the systems are consistent and the least-squares solution is exact. K losing
column rank is a singular pose: the task coordinates no longer fix the mechanism.

Units: q and v per joint type [rad, m], [rad/s, m/s]; residuals in the units of their rows
(closure rows [m] for points, [m, rad] for welds; task rows [m] or [rad]).

Every sample's residuals are checked against floors (:data:`POSITION_FLOOR`,
:data:`VELOCITY_FLOOR`, :data:`ACCELERATION_FLOOR`); the rate floors scale with the motion (see
:func:`rate_floors`). A failed floor at a pose that passed the conditioning check raises
:class:`~pkm_dyn.errors.KinematicsError` ("residual floor failed"), not a singularity.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import KinematicsError, SingularityError, WorkspaceError
from .model import ClosedLoopModel, closure_errors, extracted
from .task import TaskFunctions

#: Bound on the condition number of K and of the force matrix [S J^T] [-]. A solve with
#: condition number kappa keeps about 16 - log10(kappa) significant digits of the double
#: precision inputs (worst-case relative error ~ kappa * 2.2e-16): at the bound about 8 remain,
#: enough for the 1e-6-relative physics checks of the tests and the paper level (5e-2), but only
#: level with the exact-level cross-check (validation: max|res|/peak < 1e-8), which near the
#: bound could fail on round-off alone. Measured along the shipped descriptions' own
#: trajectories (the seven under urdf/, 1001 samples each): K stays within 4.9-31 (Stewart the
#: largest) and [S J^T] within 9-25 (the TriMule paper model: K 5.6-6.2, [S J^T] 14.7-17.4),
#: i.e. worst-case errors under 7e-15, six to seven decades inside the bound, which thus trips
#: only near a genuine singular pose, where the condition number grows without bound. Poses past
#: it are treated as singular: their rates and forces would be dominated by round-off.
CONDITION_NUMBER_BOUND = 1e8

#: Newton stopping tolerance on max |closure and task residual| [m, rad]: ten times below the
#: closure position floor and well above the round-off of coordinates of order 1 m (~1e-16).
NEWTON_TOLERANCE = 1e-13
#: Newton iterations before giving up. Warm-started by a second-order prediction from the
#: previous sample, Newton converges quadratically in 1-3 iterations inside the workspace.
NEWTON_MAX_ITERATIONS = 30
#: Largest Newton step on any coordinate [rad, m]: a trust region that keeps Newton on the
#: assembly branch it starts on (a full step from a poor guess can land on another branch, or
#: on the same pose shifted by 2 pi).
NEWTON_MAX_STEP = 0.2
#: Newton iterations within which a solve counts as converged on the tracked branch: from a
#: guess inside the basin of quadratic convergence, 1e-2 -> 1e-13 takes about four.
QUICK_ITERATIONS = 6
#: Continuation depth: a failed sample is retried by marching from the previous solution in up
#: to 2**MAX_BISECTIONS equal task steps before it is reported as outside the workspace.
MAX_BISECTIONS = 6
#: A Newton residual this large [m, rad] means the iteration has left the mechanism's
#: neighbourhood (diverged): stop and report instead of iterating on.
NEWTON_DIVERGENCE = 1e3

#: Residual floors the issue requires of every sample (checked, not assumed), for unit-scale
#: motion: closure and task position [m, rad], ``|J v|`` [m/s, rad/s], ``|J a + gamma|``
#: [m/s^2, rad/s^2]. The position floor is absolute (the geometry, of order 1 m, does not change
#: with the speed of the motion); the rate floors are multiplied by the scale of the motion,
#: see :func:`rate_floors`.
POSITION_FLOOR = 1e-12
VELOCITY_FLOOR = 1e-10
ACCELERATION_FLOOR = 1e-8

#: Slack on joint position limits [m, rad]: the Newton tolerance scale, so that a trajectory
#: that touches a limit exactly is not rejected for round-off.
JOINT_LIMIT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class SampleKinematics:
    """Closed-loop kinematics of one sample.

    Attributes:
        q, v, a: configuration, velocity, acceleration of the tree [rad, m; /s; /s^2].
        J: closure Jacobian at q, shape (m, nv).
        iterations: Newton iterations used.
        position_residual, velocity_residual, acceleration_residual: max |closure row| of
            ``c(q)``, ``J v`` and ``J a + gamma`` (re-evaluated by Pinocchio after the solve).
        task_position_residual, task_velocity_residual, task_acceleration_residual: max |task
            row| errors [m or rad, /s, /s^2].
        condition_number: condition number of K at q.
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    J: np.ndarray
    iterations: int
    position_residual: float
    velocity_residual: float
    acceleration_residual: float
    task_position_residual: float
    task_velocity_residual: float
    task_acceleration_residual: float
    condition_number: float


def _max_abs(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else 0.0


def rate_floors(v: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    r"""Floors on the velocity and acceleration residuals of a sample with tree velocity ``v``
    [rad/s, m/s] and acceleration ``a`` [rad/s^2, m/s^2]: (floor_v [m/s, rad/s], floor_a
    [m/s^2, rad/s^2]).

    ``floor_v = VELOCITY_FLOOR * max(1, |v|)``, ``floor_a = ACCELERATION_FLOOR * max(1, |a|,
    |v|^2)`` (max norms). Why relative: the residuals ``J v`` and ``J a + gamma`` are sums of
    terms of size ``|J| |v|`` and ``|J| |a| + |gamma|`` (``gamma`` is quadratic in v), so their
    round-off is about ``eps * kappa(K)`` times those, with ``|J|`` of order 1 (lever arms of order
    1 m). Running the same path 1000 times faster multiplies v by 1e3 and a by 1e6 and so the
    round-off: absolute floors then fail on round-off alone at a well-conditioned pose (the
    TriMule circle in 1 ms gives ``|J a + gamma|`` = 1.2e-8 at ``|a|`` = 2.5e7, i.e. 5e-16 of its
    scale). The ``max(1, ...)`` keeps the absolute floors for motion up to unit scale,
    where they are met with five decades or more to spare; above it the floors stay five to six
    decades above the round-off of ``eps * kappa ~ 1e-15`` relative.
    """
    v_scale = _max_abs(v)
    return (VELOCITY_FLOOR * max(1.0, v_scale),
            ACCELERATION_FLOOR * max(1.0, _max_abs(a), v_scale * v_scale))


class KinematicsWorkspace:
    """Mutable Pinocchio data for solving samples of one model (one per solve; not shared)."""

    def __init__(self, clm: ClosedLoopModel, *, condition_number_bound: float = CONDITION_NUMBER_BOUND,
                 check_joint_limits: bool = True) -> None:
        self.clm = clm
        self.bound = float(condition_number_bound)
        self.check_joint_limits = check_joint_limits
        self.model = clm.model
        self.data, self.cdatas = clm.create_data()
        # aliases into the StdVecs (kept alive by self); never append to them afterwards
        self.cms = extracted(clm.constraint_models)
        self.cds = extracted(self.cdatas)
        self.m = clm.closure_rows
        self.nv = clm.nv
        self.frames = tuple(dict.fromkeys(clm.task_frame_ids))
        self.task_frame_slot = np.array([self.frames.index(fid) for fid in clm.task_frame_ids], dtype=int)
        self.axes = clm.task_axes_K
        self.task_functions = TaskFunctions(clm.description.task_coordinates)
        self.K = np.zeros((self.m + clm.dof, self.nv))
        self.LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    # ---- positions -------------------------------------------------------------------------
    def _task_placements(self) -> list[pin.SE3]:
        """Each task coordinate's frame placement at the current ``data.oMi``."""
        placements = [pin.updateFramePlacement(self.model, self.data, fid) for fid in self.frames]
        return [placements[slot] for slot in self.task_frame_slot]

    def _task_positions(self) -> np.ndarray:
        """Task coordinates [m, rad] at the current ``data.oMi``."""
        return self.task_functions.values(self._task_placements())

    def _task_residuals(self, x: np.ndarray) -> np.ndarray:
        """Task coordinates minus ``x`` [m, rad] (periodic angles wrapped) at ``data.oMi``."""
        return self.task_functions.residuals(self._task_placements(), x)

    def _fill_K(self) -> np.ndarray:
        """K = [J; J_t] at the configuration of the last ``computeJointJacobians`` + ``calc``."""
        K = self.K
        K[: self.m] = pin.getConstraintsJacobian(self.model, self.data, self.clm.constraint_models, self.cdatas)
        jac = [pin.getFrameJacobian(self.model, self.data, fid, self.LWA) for fid in self.frames]
        K[self.m:] = self.task_functions.jacobian_rows(self._task_placements(), [jac[s] for s in self.task_frame_slot])
        return K

    def _factor(self, sample: int, time_s: float, stage: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """SVD of K, with the singular-pose check."""
        U, s, Vt = np.linalg.svd(self.K, full_matrices=False)
        cond = float(s[0] / s[-1]) if s[-1] > 0.0 else float("inf")
        if not cond <= self.bound:
            raise SingularityError(
                sample, time_s,
                f"singular pose ({stage}): the closure + task Jacobian K has condition number {cond:.3e} "
                f"> {self.bound:.0e}; the task coordinates do not determine the mechanism here",
            )
        return U, s, Vt, cond

    def task_values(self, q: np.ndarray, near: np.ndarray | None = None) -> np.ndarray:
        """Task coordinates at ``q`` [m, rad]; with ``near``, periodic angles are taken within pi
        of ``near``'s (the value a continuation toward ``near`` starts from)."""
        pin.forwardKinematics(self.model, self.data, q)
        if near is None:
            return self._task_positions()
        return near + self._task_residuals(near)

    def _newton(self, q: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, int, float]:
        """Damped Newton on closure and task residuals from ``q``. Returns (q, iterations,
        residual); converged when residual < NEWTON_TOLERANCE, which leaves ``data`` at the
        solution (``computeJointJacobians`` + ``calc`` done, K filled)."""
        model, data = self.model, self.data
        residual = np.inf
        for iteration in range(NEWTON_MAX_ITERATIONS + 1):
            pin.computeJointJacobians(model, data, q)
            phi = np.concatenate([closure_errors(model, data, self.cms, self.cds), self._task_residuals(x)])
            residual = _max_abs(phi)
            self._fill_K()
            if residual < NEWTON_TOLERANCE or not residual < NEWTON_DIVERGENCE or iteration == NEWTON_MAX_ITERATIONS:
                return q, iteration, residual
            # least-squares step, singular values below the conditioning bound dropped
            U, s, Vt = np.linalg.svd(self.K, full_matrices=False)
            keep = s > s[0] / self.bound
            step = Vt[keep].T @ ((U[:, keep].T @ phi) / s[keep])
            largest = float(np.max(np.abs(step)))
            if largest > NEWTON_MAX_STEP:  # trust region: stay on the branch being tracked
                step *= NEWTON_MAX_STEP / largest
            q = pin.integrate(model, q, -step)
        return q, NEWTON_MAX_ITERATIONS, residual

    def _tangent_guess(self, q: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """First-order prediction ``q + K^+ (0; dx)`` with K at q (as the last Newton left it)."""
        U, s, Vt = np.linalg.svd(self.K, full_matrices=False)
        keep = s > s[0] / self.bound
        rhs = np.concatenate([np.zeros(self.m), dx])
        return pin.integrate(self.model, q, Vt[keep].T @ ((U[:, keep].T @ rhs) / s[keep]))

    def solve_positions(self, q_guess: np.ndarray, x: np.ndarray, sample: int, time_s: float, *,
                        q_from: np.ndarray, x_from: np.ndarray) -> tuple[np.ndarray, int]:
        """Closed-loop configuration at task coordinates ``x`` [m], on the branch of ``q_from``.

        Newton starts at ``q_guess`` and is accepted when it converges within QUICK_ITERATIONS
        (the guess was in the basin of quadratic convergence of the tracked solution). Otherwise
        the task path from the previous solution (``q_from`` at ``x_from``) is marched in 2, 4,
        ... 2**MAX_BISECTIONS equal steps with tangent predictions (continuation), so that a
        coarse sampling neither fails nor jumps to another assembly branch. Leaves ``data`` at
        the solution (``computeJointJacobians`` + ``calc`` done, K filled).
        """
        q, iterations, residual = self._newton(q_guess, x)
        if residual < NEWTON_TOLERANCE and iterations <= QUICK_ITERATIONS:
            return q, iterations
        total = iterations
        for level in range(1, MAX_BISECTIONS + 1):
            q_k, _, residual = self._newton(q_from, x_from)  # fills K at q_from
            ok = residual < NEWTON_TOLERANCE
            steps = 2**level
            for j in range(1, steps + 1):
                if not ok:
                    break
                guess = self._tangent_guess(q_k, (x - x_from) / steps)
                q_k, iterations, residual = self._newton(guess, x_from + (x - x_from) * (j / steps))
                total += iterations
                ok = residual < NEWTON_TOLERANCE and iterations <= QUICK_ITERATIONS
            if ok:
                return q_k, total
        raise WorkspaceError(
            sample, time_s,
            f"closed-loop position Newton did not converge: residual {residual:.3e} (m, rad) for task coordinates "
            f"{np.array2string(x, precision=6, max_line_width=10**6)}, even with the step from the previous sample split in "
            f"{2**MAX_BISECTIONS}; the trajectory leaves the workspace",
        )

    def check_limits(self, q: np.ndarray, sample: int, time_s: float) -> None:
        """Raise :class:`WorkspaceError` when q violates a URDF position limit."""
        clm = self.clm
        if not self.check_joint_limits or clm.limit_q_indices.size == 0:
            return
        values = q[clm.limit_q_indices]
        low = values < clm.limit_lower - JOINT_LIMIT_TOLERANCE
        high = values > clm.limit_upper + JOINT_LIMIT_TOLERANCE
        if np.any(low | high):
            k = int(np.flatnonzero(low | high)[0])
            bound = clm.limit_lower[k] if low[k] else clm.limit_upper[k]
            raise WorkspaceError(
                sample, time_s,
                f"joint {clm.limit_names[k]!r} at {values[k]:.6g} is beyond its limit {bound:.6g} "
                f"({'lower' if low[k] else 'upper'}); the trajectory leaves the workspace",
            )

    # ---- the whole sample ------------------------------------------------------------------
    def solve(self, q_guess: np.ndarray, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray,
              sample: int, time_s: float, *, q_from: np.ndarray, x_from: np.ndarray) -> SampleKinematics:
        """Positions, velocities and accelerations of one sample, with their residuals.

        Leaves ``data`` at ``forwardKinematics(q, v, a)`` with the closures' ``calc`` done.
        """
        model, data, m = self.model, self.data, self.m
        q, iterations = self.solve_positions(q_guess, x, sample, time_s, q_from=q_from, x_from=x_from)
        self.check_limits(q, sample, time_s)
        placements = self._task_placements()
        self.task_functions.check_pose(placements, sample, time_s)
        position_residual = _max_abs(np.concatenate([cd.constraint_position_error for cd in self.cds])) if m else 0.0
        task_position_residual = _max_abs(self.task_functions.residuals(placements, x))
        J = self.K[:m].copy()
        U, s, Vt, cond = self._factor(sample, time_s, "at the solution")

        def lsq(rhs: np.ndarray) -> np.ndarray:
            return Vt.T @ ((U.T @ rhs) / s)

        v = lsq(np.concatenate([np.zeros(m), xd]))
        zero = np.zeros(self.nv)
        pin.forwardKinematics(model, data, q, v, zero)
        for cm, cd in zip(self.cms, self.cds):
            cm.calc(model, data, cd)
        velocity_error = np.concatenate([cd.constraint_velocity_error for cd in self.cds]) if m else np.zeros(0)
        gamma = np.concatenate([cd.constraint_acceleration_error for cd in self.cds]) if m else np.zeros(0)
        slot = self.task_frame_slot
        tf = self.task_functions
        task_v = [pin.getFrameVelocity(model, data, fid, self.LWA) for fid in self.frames]
        task_v = [task_v[s] for s in slot]
        drift = [pin.getFrameClassicalAcceleration(model, data, fid, self.LWA) for fid in self.frames]
        task_velocity_residual = _max_abs(tf.rates(placements, task_v) - xd)
        drift_t = tf.accelerations(placements, task_v, [drift[s] for s in slot])

        a = lsq(np.concatenate([-gamma, xdd - drift_t]))
        pin.forwardKinematics(model, data, q, v, a)
        for cm, cd in zip(self.cms, self.cds):
            cm.calc(model, data, cd)
        acceleration_error = np.concatenate([cd.constraint_acceleration_error for cd in self.cds]) if m else np.zeros(0)
        task_acc = [pin.getFrameClassicalAcceleration(model, data, fid, self.LWA) for fid in self.frames]
        task_acceleration_residual = _max_abs(tf.accelerations(placements, task_v, [task_acc[s] for s in slot]) - xdd)
        result = SampleKinematics(
            q=q, v=v, a=a, J=J, iterations=iterations,
            position_residual=position_residual, velocity_residual=_max_abs(velocity_error),
            acceleration_residual=_max_abs(acceleration_error), task_position_residual=task_position_residual,
            task_velocity_residual=task_velocity_residual, task_acceleration_residual=task_acceleration_residual,
            condition_number=cond,
        )
        self._check_floors(result, sample, time_s)
        return result

    def _check_floors(self, k: SampleKinematics, sample: int, time_s: float) -> None:
        """Raise :class:`KinematicsError` when a residual of ``k`` is not below its floor.

        ``_factor`` has already accepted the pose (condition number of K within the bound), so a
        failed floor is not a singular pose: the solve lost accuracy it should have had.
        """
        floor_v, floor_a = rate_floors(k.v, k.a)
        checks = (
            ("closure position", k.position_residual, POSITION_FLOOR, "m, rad"),
            ("task position", k.task_position_residual, POSITION_FLOOR, "m, rad"),
            ("closure velocity |J v|", k.velocity_residual, floor_v, "m/s, rad/s"),
            ("task velocity", k.task_velocity_residual, floor_v, "m/s, rad/s"),
            ("closure acceleration |J a + gamma|", k.acceleration_residual, floor_a, "m/s^2, rad/s^2"),
            ("task acceleration", k.task_acceleration_residual, floor_a, "m/s^2, rad/s^2"),
        )
        for what, value, floor, unit in checks:
            if not value < floor:
                raise KinematicsError(
                    sample, time_s,
                    f"residual floor failed: {what} residual {value:.3e} ({unit}) is not below its floor {floor:.3e} "
                    f"(max |v| {_max_abs(k.v):.3e}, max |a| {_max_abs(k.a):.3e}), at a well-conditioned pose "
                    f"(condition number of K {k.condition_number:.3e} <= {self.bound:.0e})",
                )

__all__ = [
    "CONDITION_NUMBER_BOUND", "NEWTON_TOLERANCE", "NEWTON_MAX_ITERATIONS", "NEWTON_MAX_STEP", "MAX_BISECTIONS", "POSITION_FLOOR", "VELOCITY_FLOOR",
    "ACCELERATION_FLOOR", "JOINT_LIMIT_TOLERANCE", "SampleKinematics", "KinematicsWorkspace", "rate_floors",
]
