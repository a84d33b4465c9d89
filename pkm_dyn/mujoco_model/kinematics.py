r"""Closed-loop kinematics of one sample on MuJoCo's side, with MuJoCo's kinematics only.

Unknowns: ``qpos`` (one per joint; hinge [rad], slide [m]), ``qvel``, ``qacc``. Equations, with
the sites of :mod:`.model` (site 1 on the platform, frame2; site 2 on the limb, frame1) and
MuJoCo's site Jacobians (``mj_jacSite``, world = K axes) and their time derivatives
(``mj_jacDot``):

* closure rows ``c(q)``: ``p_1 - p_2`` [m] (point and weld), and for a weld the rotation
  vector of ``R_2^T R_1`` in K axes, ``R_2 log(R_2^T R_1)`` [rad]; Jacobian ``J = [Jp_1 - Jp_2;
  Jr_1 - Jr_2]`` (exact for the velocity and acceleration rows; for the weld's rotation rows the
  derivative of the rotation vector at a closed pose, which is what Newton needs there);
* task rows ``t(q) - x`` [m, rad] (periodic angles wrapped into (-pi, pi]), of the three kinds
  of :mod:`.task`: ``axis_K . p_frame`` with Jacobian ``axis_K . Jp_frame``, or an angle of the
  site's orientation ``site_xmat`` with Jacobian ``grad(omega) . Jr_frame`` and drift from
  ``omega = Jr v`` and ``omegadot = Jrdot v``.

Positions by Newton with least-squares steps ``dq = -K^+ (c; t - x)`` (``K = [J; J_t]``), a
trust region and continuation (the step from the previous sample split in 2, 4, ... when
Newton does not converge quickly; the task step wrapped for periodic angles), as the other two
engines do on their own. Velocities
``K v = (0; xdot)``; accelerations ``K a = (-Jdot v; xddot - Jdot_t v)``.

This module shares nothing with the screw or Pinocchio kinematics: MuJoCo computes every
position, orientation and Jacobian (``mj_kinematics``, ``mj_comPos``, ``mj_comVel``).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..description.transforms import rotation_log
from ..errors import SingularityError, WorkspaceError
from .model import MujocoModel
from .task import MujocoTaskRows

#: Newton stopping tolerance on max |closure and task residual| [m, rad]: that of the Pinocchio
#: side (ten times below the 1e-12 closure floor, above round-off of ~1 m coordinates).
NEWTON_TOLERANCE = 1e-13
#: Iterations before giving up (quadratic convergence from a second-order prediction takes 1-3).
NEWTON_MAX_ITERATIONS = 30
#: Largest Newton step on any coordinate [rad, m]: a trust region that keeps Newton on the
#: assembly branch it starts from.
NEWTON_MAX_STEP = 0.2
#: A converged Newton within this many iterations counts as on the tracked branch.
QUICK_ITERATIONS = 6
#: Continuation depth: up to 2**MAX_BISECTIONS task sub-steps from the previous sample.
MAX_BISECTIONS = 6
#: A Newton residual this large [m, rad] means the iteration left the mechanism: stop.
NEWTON_DIVERGENCE = 1e3
#: Condition number of K past which a pose is singular (the bound of the other two engines).
CONDITION_NUMBER_BOUND = 1e8
#: Residual floors every sample must meet (as on the Pinocchio side): closure and task position
#: [m, rad]; velocity [m/s, rad/s] and acceleration [m/s^2, rad/s^2] rows, scaled by
#: max(1, |v|) and max(1, |a|, |v|^2) because their round-off grows with the motion.
POSITION_FLOOR = 1e-12
VELOCITY_FLOOR = 1e-10
ACCELERATION_FLOOR = 1e-8


@dataclass(frozen=True)
class MujocoKinematics:
    """Closed-loop kinematics of one sample (MuJoCo's side).

    Attributes:
        qpos, qvel, qacc: joint positions, rates and accelerations [rad, m; /s; /s^2].
        J: closure Jacobian at qpos, shape (m, nv) (rows: force rows then, for welds, moment rows;
            K axes).
        iterations: Newton iterations used.
        position_residual, velocity_residual, acceleration_residual: max |row| of c, J v and
            J a + Jdot v (closures) and of the task rows.
        condition_number: condition number of K.
    """

    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    J: np.ndarray
    iterations: int
    position_residual: float
    velocity_residual: float
    acceleration_residual: float
    condition_number: float


def _max_abs(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else 0.0


class MujocoKinematicsWorkspace:
    """Mutable MuJoCo data for the kinematics of one model (one per solve)."""

    def __init__(self, mm: MujocoModel) -> None:
        self.mm = mm
        self.model = mm.model
        self.data = mujoco.MjData(mm.model)
        self.m = mm.closure_rows
        self.f = mm.dof
        self.nv = mm.nv
        self.K = np.zeros((self.m + self.f, self.nv))
        self._jp = np.zeros((3, self.nv))
        self._jr = np.zeros((3, self.nv))
        self.task = MujocoTaskRows(mm.description.task_coordinates)

    # ---- MuJoCo evaluations ----------------------------------------------------------------
    def set_state(self, qpos: np.ndarray, qvel: np.ndarray | None = None) -> None:
        """Positions (and velocities) into MuJoCo: ``mj_kinematics``, ``mj_comPos``
        (+ ``mj_comVel`` for ``mj_jacDot``)."""
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = 0.0 if qvel is None else qvel
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        if qvel is not None:
            mujoco.mj_comVel(self.model, d)

    def site_jacobian(self, site: int) -> tuple[np.ndarray, np.ndarray]:
        """(Jp, Jr) of a site, each (3, nv), K axes (``mj_jacSite``)."""
        jp, jr = np.zeros((3, self.nv)), np.zeros((3, self.nv))
        mujoco.mj_jacSite(self.model, self.data, jp, jr, site)
        return jp, jr

    def site_jacobian_dot(self, site: int) -> tuple[np.ndarray, np.ndarray]:
        """Time derivatives of (Jp, Jr) of a site at the current qvel (``mj_jacDot``)."""
        jp, jr = np.zeros((3, self.nv)), np.zeros((3, self.nv))
        mujoco.mj_jacDot(self.model, self.data, jp, jr, self.data.site_xpos[site], int(self.model.site_bodyid[site]))
        return jp, jr

    def closure_residual(self) -> np.ndarray:
        """c(q), shape (m,) [m, rad] at the current kinematics."""
        d = self.data
        rows = []
        for c in self.mm.closures:
            p1, p2 = d.site_xpos[c.site_platform], d.site_xpos[c.site_limb]
            rows.append(p1 - p2)
            if c.type == "weld":
                R1 = d.site_xmat[c.site_platform].reshape(3, 3)
                R2 = d.site_xmat[c.site_limb].reshape(3, 3)
                rows.append(R2 @ rotation_log(R2.T @ R1))
        return np.concatenate(rows) if rows else np.zeros(0)

    def task_rotations(self) -> np.ndarray:
        """Orientations (f, 3, 3) of the task sites (K <- frame, ``site_xmat``)."""
        return self.data.site_xmat[list(self.mm.task_sites)].reshape(-1, 3, 3)

    def task_values(self) -> np.ndarray:
        """Task coordinates (f,) [m, rad] at the current kinematics (:mod:`.task`)."""
        return self.task.values(self.data.site_xpos[list(self.mm.task_sites)], self.task_rotations())

    def fill_K(self) -> np.ndarray:
        K = self.K
        for c in self.mm.closures:
            jp1, jr1 = self.site_jacobian(c.site_platform)
            jp2, jr2 = self.site_jacobian(c.site_limb)
            start = c.rows.start
            K[start:start + 3] = jp1 - jp2
            if c.type == "weld":
                K[start + 3:start + 6] = jr1 - jr2
        rotations = self.task_rotations()
        for row, site in enumerate(self.mm.task_sites):
            K[self.m + row] = self.task.jacobian_row(row, rotations[row], *self.site_jacobian(site))
        return K

    def drift(self) -> np.ndarray:
        """(Jdot v) of the closure rows then the task rows, at the current qpos, qvel."""
        v = self.data.qvel
        out = np.zeros(self.m + self.f)
        for c in self.mm.closures:
            jp1, jr1 = self.site_jacobian_dot(c.site_platform)
            jp2, jr2 = self.site_jacobian_dot(c.site_limb)
            start = c.rows.start
            out[start:start + 3] = (jp1 - jp2) @ v
            if c.type == "weld":
                out[start + 3:start + 6] = (jr1 - jr2) @ v
        rotations = self.task_rotations()
        for row, site in enumerate(self.mm.task_sites):
            jpd, jrd = self.site_jacobian_dot(site)
            omega = self.site_jacobian(site)[1] @ v
            out[self.m + row] = self.task.acceleration(row, rotations[row], jpd @ v, omega, jrd @ v)
        return out

    def velocity_residual(self, xd: np.ndarray) -> float:
        """max |closure and task velocity row| [m/s, rad/s] at the current qpos, qvel from MuJoCo's
        recursive body velocities (``mj_objectVelocity`` of the sites), not from K."""
        res6 = np.zeros(6)

        def velocity(site: int) -> np.ndarray:
            mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, site, res6, 0)
            return np.concatenate([res6[3:], res6[:3]])  # (linear; angular), K axes

        rows = []
        for c in self.mm.closures:
            diff = velocity(c.site_platform) - velocity(c.site_limb)
            rows.append(diff if c.type == "weld" else diff[:3])
        rotations = self.task_rotations()
        task = np.array([self.task.rate(row, rotations[row], *np.split(velocity(site), 2))
                         for row, site in enumerate(self.mm.task_sites)])
        rows.append(task - xd)
        return _max_abs(np.concatenate(rows))

    # ---- positions -------------------------------------------------------------------------
    def _lsq(self, rhs: np.ndarray) -> np.ndarray:
        U, s, Vt = np.linalg.svd(self.K, full_matrices=False)
        keep = s > s[0] / CONDITION_NUMBER_BOUND
        return Vt[keep].T @ ((U[:, keep].T @ rhs) / s[keep])

    def newton(self, q: np.ndarray, x: np.ndarray | None) -> tuple[np.ndarray, int, float]:
        """Newton on closure (and, when ``x`` is given, task) rows from ``q``. Returns (q,
        iterations, residual); leaves the kinematics and K at the last iterate."""
        q = np.array(q, dtype=float)
        residual = np.inf
        for iteration in range(NEWTON_MAX_ITERATIONS + 1):
            self.set_state(q)
            phi = self.closure_residual()
            if x is not None:
                phi = np.concatenate([phi, self.task.wrap(self.task_values() - x)])
            residual = _max_abs(phi)
            self.fill_K()
            if residual < NEWTON_TOLERANCE or not residual < NEWTON_DIVERGENCE or iteration == NEWTON_MAX_ITERATIONS:
                return q, iteration, residual
            if x is None:
                U, s, Vt = np.linalg.svd(self.K[: self.m], full_matrices=False)
                keep = s > s[0] / CONDITION_NUMBER_BOUND
                step = Vt[keep].T @ ((U[:, keep].T @ phi) / s[keep])
            else:
                step = self._lsq(phi)
            largest = float(np.max(np.abs(step)))
            if largest > NEWTON_MAX_STEP:
                step *= NEWTON_MAX_STEP / largest
            q = q - step
        return q, NEWTON_MAX_ITERATIONS, residual

    def solve_positions(self, q_guess: np.ndarray, x: np.ndarray, sample: int, time_s: float, *,
                        q_from: np.ndarray, x_from: np.ndarray) -> tuple[np.ndarray, int]:
        """qpos at task coordinates ``x`` on the branch of ``q_from`` (at ``x_from``)."""
        q, iterations, residual = self.newton(q_guess, x)
        if residual < NEWTON_TOLERANCE and iterations <= QUICK_ITERATIONS:
            return q, iterations
        total = iterations
        dx = self.task.wrap(x - x_from)  # the short way round for a periodic angle
        for level in range(1, MAX_BISECTIONS + 1):
            q_k, _, residual = self.newton(q_from, x_from)
            ok = residual < NEWTON_TOLERANCE
            steps = 2**level
            for j in range(1, steps + 1):
                if not ok:
                    break
                guess = q_k + self._lsq(np.concatenate([np.zeros(self.m), dx / steps]))
                q_k, iterations, residual = self.newton(guess, x_from + dx * (j / steps))
                total += iterations
                ok = residual < NEWTON_TOLERANCE and iterations <= QUICK_ITERATIONS
            if ok:
                return q_k, total
        raise WorkspaceError(sample, time_s, f"MuJoCo-side position Newton did not converge: residual {residual:.3e} "
                                             "(m, rad); the trajectory leaves the workspace")

    def solve(self, q_guess: np.ndarray, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray, sample: int, time_s: float,
              *, q_from: np.ndarray, x_from: np.ndarray) -> MujocoKinematics:
        """Positions, rates and accelerations of one sample, with residuals checked against the
        floors (a failure raises :class:`~pkm_dyn.errors.WorkspaceError`)."""
        q, iterations = self.solve_positions(q_guess, x, sample, time_s, q_from=q_from, x_from=x_from)
        m = self.m
        position_residual = max(_max_abs(self.closure_residual()), _max_abs(self.task.wrap(self.task_values() - x)))
        self.task.check_pose(self.task_rotations(), sample, time_s)
        U, s, Vt = np.linalg.svd(self.K, full_matrices=False)
        cond = float(s[0] / s[-1]) if s[-1] > 0.0 else float("inf")
        if not cond <= CONDITION_NUMBER_BOUND:
            raise SingularityError(sample, time_s, f"singular pose on MuJoCo's side: K has condition number {cond:.3e}")
        K = self.K.copy()

        def lsq(rhs: np.ndarray) -> np.ndarray:
            return Vt.T @ ((U.T @ rhs) / s)

        v = lsq(np.concatenate([np.zeros(m), xd]))
        self.set_state(q, v)
        drift = self.drift()
        a = lsq(np.concatenate([-drift[:m], xdd - drift[m:]]))
        velocity_residual = self.velocity_residual(xd)
        acceleration_residual = _max_abs(K @ a + drift - np.concatenate([np.zeros(m), xdd]))
        v_scale, a_scale = _max_abs(v), _max_abs(a)
        for what, value, floor in (
            ("position", position_residual, POSITION_FLOOR),
            ("velocity", velocity_residual, VELOCITY_FLOOR * max(1.0, v_scale)),
            ("acceleration", acceleration_residual, ACCELERATION_FLOOR * max(1.0, a_scale, v_scale**2)),
        ):
            if not value < floor:
                raise WorkspaceError(sample, time_s, f"MuJoCo-side {what} residual {value:.3e} is not below its floor {floor:.3e}")
        return MujocoKinematics(qpos=q, qvel=v, qacc=a, J=K[:m].copy(), iterations=iterations,
                                position_residual=position_residual, velocity_residual=velocity_residual,
                                acceleration_residual=acceleration_residual, condition_number=cond)


__all__ = ["MujocoKinematics", "MujocoKinematicsWorkspace", "NEWTON_TOLERANCE", "CONDITION_NUMBER_BOUND"]
