r"""Inverse dynamics of one closed-loop sample by MuJoCo's rigid-body engine.

1. ``tau = M a + c - J_tool^T w`` [N, N m]: ``M`` from ``mj_fullM`` (the joint-space inertia
   ``qM``, armature and payload included), ``c = qfrc_bias`` from ``mj_rne`` without
   acceleration (Coriolis, centrifugal and gravity terms of the tree), and the process wrench w
   the environment applies on the platform at the tool frame, mapped by ``mj_applyFT``.
2. ``[S  J^T] [F_a; lambda] = tau`` with the closure Jacobian J of :mod:`.kinematics`, solved
   through the SVD of ``D = [S J^T]`` (minimum-norm lambda where the closures are redundant, as
   on the Pinocchio side). ``lambda_c`` is the force [N] (weld: then the moment [N m]) the limb
   applies on the platform at the closure point, in K axes.
3. The tree limb's wrench on the platform, by Newton-Euler of the platform assembly (the
   subtree of the body attached by the platform's moving joint): ``mj_rnePostConstraint`` with
   ``qacc = a`` and no applied or constraint forces gives ``cfrc_int`` of that body, the wrench
   its parent would have to apply for the subtree's motion against gravity alone; the closures
   and the process wrench apply part of it, so the tree limb applies
   ``cfrc_int - sum_c (closure wrench) - (process wrench)``.
4. ``F_c,k = wrench_A . twist_A(k)``: the wrench the virtual joint's limb applies on the
   platform (tree limb: step 3; closure limb: its closure force) about A in K, dotted with the
   virtual joint's unit twist ``((r - A) x s; s)`` (revolute) or ``(s; 0)`` (prismatic), the
   axis and point read off the link's site at q.

Checks recorded per sample: the KKT residual; ``fext``: ``tau - S F_a`` against the closure
forces mapped to joint space by ``mj_applyFT`` (MuJoCo's own Jacobian-transpose at the body
points, not J); ``acceleration``: the classical acceleration of the closure sites from
``mj_objectAcceleration`` (MuJoCo's recursive accelerations, not ``mj_jacDot``) must agree
across every closure.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import SingularityError
from .kinematics import CONDITION_NUMBER_BOUND
from .model import MujocoModel

#: F_a must have no component in the null space of [S J^T] (orthonormal basis: a genuine one is
#: O(1), round-off ~1e-15).
ACTUATOR_NULLSPACE_TOL = 1e-6


@dataclass(frozen=True)
class MujocoForces:
    """Forces of one sample.

    Attributes:
        F_a: actuator forces (f,) [N or N m]; lambda_: closure forces (m,) [N, N m], K axes.
        F_c: constraint intensities (6 - f,) [N or N m].
        wrench_tree_A_K: the tree limb's wrench on the platform, (force; moment about A) [N; N m].
        condition_number: of [S J^T]; kkt_residual, fext_residual [N, N m];
        closure_acceleration_residual: max |a_1 - a_2| of the closure sites from
            ``mj_objectAcceleration`` [m/s^2].
    """

    F_a: np.ndarray
    lambda_: np.ndarray
    F_c: np.ndarray
    wrench_tree_A_K: np.ndarray
    condition_number: float
    kkt_residual: float
    fext_residual: float
    closure_acceleration_residual: float


def _cross(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def closure_wrenches_A_K(mm: MujocoModel, data: mujoco.MjData, lam: np.ndarray, A_K: np.ndarray) -> np.ndarray:
    """Wrench (force [N]; moment about A [N m], K axes) each closure applies on the platform,
    shape (closures, 6), for closure forces ``lam`` at the current kinematics."""
    out = np.zeros((len(mm.closures), 6))
    for k, c in enumerate(mm.closures):
        force = lam[c.rows][:3]
        point = data.site_xpos[c.site_platform]
        out[k, :3] = force
        out[k, 3:] = _cross(point - A_K) @ force
        if c.type == "weld":
            out[k, 3:] += lam[c.rows][3:]
    return out


class MujocoDynamicsWorkspace:
    """Mutable MuJoCo data for the inverse dynamics of one model (one per solve)."""

    def __init__(self, mm: MujocoModel) -> None:
        self.mm = mm
        self.model = mm.model
        self.data = mujoco.MjData(mm.model)  # never runs mj_makeConstraint: ne stays 0
        self.nv, self.f, self.m = mm.nv, mm.dof, mm.closure_rows
        self.D = np.zeros((self.nv, self.f + self.m))
        self.D[:, : self.f] = mm.selection
        self.M = np.zeros((self.nv, self.nv))

    def _unit_twists_A_K(self, A_K: np.ndarray) -> np.ndarray:
        d = self.data
        T = np.zeros((6, len(self.mm.virtual_joints)))
        for k, vj in enumerate(self.mm.virtual_joints):
            R = d.site_xmat[vj.site].reshape(3, 3)
            s = R @ vj.axis
            if vj.type == "revolute":
                r = d.site_xpos[vj.site] + R @ vj.point_m
                T[:3, k] = _cross(r - A_K) @ s
                T[3:, k] = s
            else:
                T[:3, k] = s
        return T

    def process_wrench_K(self, wrench: np.ndarray | None) -> tuple[np.ndarray, np.ndarray] | None:
        """(wrench (force; moment) in K axes about the tool origin [N, N m], tool origin in K [m])
        at the current kinematics, or None without a process wrench."""
        process = self.mm.description.loads.process_wrench
        if process is None or wrench is None or self.mm.process_site is None:
            return None
        force, moment = np.array(wrench[:3], dtype=float), np.array(wrench[3:], dtype=float)
        if process.expressed_in == "tool":
            R = self.data.site_xmat[self.mm.process_site].reshape(3, 3)
            force, moment = R @ force, R @ moment
        return np.concatenate([force, moment]), np.array(self.data.site_xpos[self.mm.process_site])

    def process_qfrc(self, wrench_K: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
        """Generalized force [N, N m] of the process wrench on the platform (``mj_applyFT``)."""
        qfrc = np.zeros(self.nv)
        if wrench_K is not None:
            w, point = wrench_K
            body = int(self.model.site_bodyid[self.mm.process_site])
            mujoco.mj_applyFT(self.model, self.data, w[:3].copy(), w[3:].copy(), point, body, qfrc)
        return qfrc

    def solve(self, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray, J: np.ndarray, sample: int,
              time_s: float, process_wrench: np.ndarray | None = None) -> MujocoForces:
        """Forces at (qpos, qvel, qacc) with closure Jacobian J; ``process_wrench``: the
        description's process wrench at this sample, (f; m) in its ``expressed_in`` axes about the
        tool origin [N, N m]."""
        model, d, f, nv = self.model, self.data, self.f, self.nv
        d.qpos[:], d.qvel[:], d.qacc[:] = qpos, qvel, qacc
        d.xfrc_applied[:] = 0.0
        mujoco.mj_kinematics(model, d)
        mujoco.mj_comPos(model, d)
        mujoco.mj_makeM(model, d)  # qM (armature included)
        mujoco.mj_comVel(model, d)
        mujoco.mj_fullM(model, d, self.M)
        bias = np.zeros(nv)
        mujoco.mj_rne(model, d, 0, bias)
        process = self.process_wrench_K(process_wrench)
        tau = self.M @ qacc + bias - self.process_qfrc(process)

        D = self.D
        D[:, f:] = J.T
        U, s, Vt = np.linalg.svd(D, full_matrices=True)
        cond = float(s[0] / s[nv - 1]) if s[nv - 1] > 0.0 else float("inf")
        if not cond <= CONDITION_NUMBER_BOUND:
            raise SingularityError(sample, time_s, f"singular pose on MuJoCo's side: [S J^T] has condition number {cond:.3e}")
        x = Vt[:nv].T @ ((U.T @ tau) / s)
        null = Vt[nv:].T
        if null.size and float(np.max(np.abs(null[:f]))) > ACTUATOR_NULLSPACE_TOL:
            raise SingularityError(sample, time_s, "MuJoCo side: the actuator forces are not determined by the dynamics")
        F_a, lam = x[:f], x[f:]
        kkt = float(np.max(np.abs(D @ x - tau)))

        # the closure forces through MuJoCo's own Jacobian transpose at the body points
        qfrc = np.zeros(nv)
        for c in self.mm.closures:
            force = np.array(lam[c.rows][:3])
            torque = np.array(lam[c.rows][3:]) if c.type == "weld" else np.zeros(3)
            point = np.array(d.site_xpos[c.site_platform])
            mujoco.mj_applyFT(model, d, force, torque, point, c.body_platform, qfrc)
            mujoco.mj_applyFT(model, d, -force, -torque, point, c.body_limb, qfrc)
        fext = float(np.max(np.abs(tau - qfrc - self.mm.selection @ F_a)))

        # Newton-Euler of the platform assembly: cfrc_int (about the subtree com of its root, K
        # axes, [moment; force]) with no external or constraint force applied (ne == 0)
        mujoco.mj_rnePostConstraint(model, d)
        A_K = np.array(d.site_xpos[self.mm.reference_site])
        pb = self.mm.platform_body
        c_K = d.subtree_com[model.body_rootid[pb]]
        moment_c, force = d.cfrc_int[pb][:3], d.cfrc_int[pb][3:]
        inertial = np.concatenate([force, moment_c + _cross(c_K - A_K) @ force])
        closure_w = closure_wrenches_A_K(self.mm, d, lam, A_K)
        wrench_tree = inertial - closure_w.sum(axis=0)
        if process is not None:
            w, point = process
            wrench_tree -= np.concatenate([w[:3], w[3:] + _cross(point - A_K) @ w[:3]])

        # classical accelerations of the closure sites from MuJoCo's recursive accelerations
        # (cacc starts at -gravity: add gravity back)
        acc_res = 0.0
        res6 = np.zeros(6)
        for c in self.mm.closures:
            acc = []
            for site in (c.site_platform, c.site_limb):
                mujoco.mj_objectAcceleration(model, d, mujoco.mjtObj.mjOBJ_SITE, site, res6, 0)
                acc.append(np.concatenate([res6[3:] + model.opt.gravity, res6[:3]]))
            diff = acc[0] - acc[1]
            acc_res = max(acc_res, float(np.max(np.abs(diff if c.type == "weld" else diff[:3]))))

        T = self._unit_twists_A_K(A_K)
        F_c = np.empty(T.shape[1])
        for k, vj in enumerate(self.mm.virtual_joints):
            wrench = wrench_tree if vj.closure_index is None else closure_w[vj.closure_index]
            F_c[k] = wrench @ T[:, k]
        return MujocoForces(F_a=F_a, lambda_=lam, F_c=F_c, wrench_tree_A_K=wrench_tree, condition_number=cond,
                            kkt_residual=kkt, fext_residual=fext, closure_acceleration_residual=acc_res)


__all__ = ["MujocoForces", "MujocoDynamicsWorkspace", "closure_wrenches_A_K", "ACTUATOR_NULLSPACE_TOL"]
