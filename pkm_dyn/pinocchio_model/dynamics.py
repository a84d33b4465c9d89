r"""Inverse dynamics of one closed-loop sample: actuator forces F_a, closure forces lambda and
constraint intensities F_c.

1. ``tau = rnea(q, v, a)`` (gravity and armature from the description): the generalized force
   the tree needs [N, N m].
2. ``[S  J^T] [F_a; lambda] = tau``, solved through the SVD of ``D = [S J^T]`` (nv x (f + m)).
   D has full row rank nv away from singular poses; its null space (dimension f + m - nv) holds
   the self-equilibrated closure forces. F_a has no component in it (the actuators determine
   the motion); lambda is the minimum-norm solution (Euclidean norm of the lambda vector, N and
   N m entries alike), and the closure rows the null space touches are *indeterminate*.
   A process wrench (the description's loads) is an external force on the tool frame's joint in
   both rnea calls (Eq. 8's external virtual work); a payload is in the model's inertias.
3. The closure forces go into ``fext`` (lambda on frame2's body at frame2's origin, minus lambda
   on frame1's body), and ``rnea(q, v, a, fext)`` gives ``data.f``; the platform's parent joint
   wrench is then the wrench the tree limb applies on the platform. Its ``tau`` must equal
   ``S F_a`` (recorded as the ``fext`` residual: it checks the lambda convention).
4. ``F_c,k = wrench_A_K . twist_A_K(k)``: the wrench that virtual joint k's limb applies on the
   platform (tree limb: ``data.f`` of the platform joint; closure limb: its closure force), about
   A in K axes, dotted with the virtual joint's unit twist at A in K, ``((r - A) x s; s)``
   (revolute) or ``(s; 0)`` (prismatic), axis and point taken from the named link at q.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import SingularityError
from .kinematics import CONDITION_NUMBER_BOUND
from .model import ClosedLoopModel

#: F_a must have no component in the null space of [S J^T] [-]: the basis is orthonormal, so a
#: genuine component is O(1) while round-off gives ~1e-15. Above 1e-6 the actuators do not
#: determine the motion.
ACTUATOR_NULLSPACE_TOL = 1e-6


@dataclass(frozen=True)
class SampleForces:
    """Forces of one sample.

    Attributes:
        F_a: actuator forces, shape (f,) [N or N m], positive along each joint's positive direction.
        lambda_: closure forces, shape (m,) [N, N m], limb on platform, frame1 axes.
        F_c: constraint intensities, shape (6 - f,) [N or N m].
        wrench_tree_A_K: wrench the tree limb applies on the platform, (f; m) about A in K [N, N m].
        nullspace_lambda: orthonormal basis of the indeterminate closure forces, shape (m, k).
        F_c_sensitivity: change of F_c along that basis, shape (6 - f, k) [N or N m per unit].
        condition_number: condition number of [S J^T].
        kkt_residual: max |[S J^T][F_a; lambda] - tau| [N, N m].
        fext_residual: max |rnea(q, v, a, fext) - S F_a| [N, N m].
    """

    F_a: np.ndarray
    lambda_: np.ndarray
    F_c: np.ndarray
    wrench_tree_A_K: np.ndarray
    nullspace_lambda: np.ndarray
    F_c_sensitivity: np.ndarray
    condition_number: float
    kkt_residual: float
    fext_residual: float


def _cross_matrix(r: np.ndarray) -> np.ndarray:
    """[r]x, shape (3, 3): ``_cross_matrix(r) @ b`` is r x b for a vector b, or for each column
    of a (3, n) matrix b (one helper for every cross product here: ~2 us a product against
    ~17 us for np.cross on 3-vectors, which matters at ~0.4 ms a sample)."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class DynamicsWorkspace:
    """Mutable Pinocchio data for the inverse dynamics of one model (one per solve)."""

    def __init__(self, clm: ClosedLoopModel, data: pin.Data, cds: list, *,
                 condition_number_bound: float = CONDITION_NUMBER_BOUND) -> None:
        self.clm = clm
        self.bound = float(condition_number_bound)
        self.model = clm.model
        self.data = data
        self.cds = cds
        self.f = clm.dof
        self.m = clm.closure_rows
        self.nv = clm.nv
        self.fext = pin.StdVec_Force()
        for _ in range(self.model.njoints):
            self.fext.append(pin.Force.Zero())
        self.touched = sorted({c.joint1_id for c in clm.closures} | {c.joint2_id for c in clm.closures})
        self.D = np.zeros((self.nv, self.f + self.m))
        self.D[:, : self.f] = clm.selection
        vj = clm.virtual_joints
        self.vj_frames = tuple(dict.fromkeys(spec.frame_id for spec in vj))
        self.vj_slot = np.array([self.vj_frames.index(spec.frame_id) for spec in vj], dtype=int)
        self.vj_axis = np.array([spec.axis for spec in vj], dtype=float).reshape(-1, 3)
        self.vj_point = np.array([spec.point_m for spec in vj], dtype=float).reshape(-1, 3)
        self.vj_revolute = np.array([spec.type == "revolute" for spec in vj], dtype=bool)
        self.vj_tree = np.array([spec.source == "tree" for spec in vj], dtype=bool)

    def _closure_map_A_K(self, A_point_K: np.ndarray) -> np.ndarray:
        """G, shape (6, m): lambda -> the wrench the closures apply on the platform, about A in K
        (force [N]; moment [N m] about ``A_point_K``, the position of A in K [m]).

        Columns of a point closure: force ``R_c1 e_j`` at frame2's origin; of a weld: the unit
        wrench of frame1 (axes and origin, coincident with frame2 at a closed pose).
        """
        G = np.zeros((6, self.m))
        for spec, cd in zip(self.clm.closures, self.cds):
            R = cd.oMc1.rotation
            if spec.type == "point":
                lever = cd.oMc2.translation - A_point_K
                G[:3, spec.rows] = R
                G[3:, spec.rows] = _cross_matrix(lever) @ R
            else:
                lever = cd.oMc1.translation - A_point_K
                block = np.zeros((6, 6))
                block[:3, :3] = R
                block[3:, :3] = _cross_matrix(lever) @ R
                block[3:, 3:] = R
                G[:, spec.rows] = block
        return G

    def _unit_twists_A_K(self, A_point_K: np.ndarray) -> np.ndarray:
        """T, shape (6, 6 - f): each virtual joint's unit twist (v; w) at A in K (``A_point_K``,
        the position of A in K [m]), at the current frame placements: ``((r - A) x s; s)`` [m; -]
        for a revolute, ``(s; 0)`` [-] for a prismatic."""
        model, data = self.model, self.data
        placements = [pin.updateFramePlacement(model, data, fid) for fid in self.vj_frames]
        R = np.array([placements[k].rotation for k in self.vj_slot]).reshape(-1, 3, 3)
        p = np.array([placements[k].translation for k in self.vj_slot]).reshape(-1, 3)
        s = np.einsum("kij,kj->ki", R, self.vj_axis)
        r = np.einsum("kij,kj->ki", R, self.vj_point) + p
        T = np.zeros((6, s.shape[0]))
        T[3:] = np.where(self.vj_revolute[:, None], s, 0.0).T
        # (r - A) x s: the linear part of a revolute's unit twist at A [m]
        linear = np.array([_cross_matrix(arm) @ axis for arm, axis in zip(r - A_point_K, s)]).reshape(-1, 3)
        T[:3] = np.where(self.vj_revolute[:, None], linear, s).T
        return T

    def _process_fext(self, wrench: np.ndarray | None) -> dict[int, np.ndarray]:
        """The process wrench (f; m) as given by the description (K or tool axes, about the tool
        origin) as a world wrench about the origin O of K, keyed by the tool frame's joint id."""
        process = self.clm.description.loads.process_wrench
        if process is None or wrench is None:
            return {}
        frame_id = self.model.getFrameId(process.frame, pin.FrameType.BODY)
        oMf = pin.updateFramePlacement(self.model, self.data, frame_id)
        force, moment = np.asarray(wrench[:3], dtype=float), np.asarray(wrench[3:], dtype=float)
        if process.expressed_in == "tool":
            force, moment = oMf.rotation @ force, oMf.rotation @ moment
        world = np.concatenate([force, moment + _cross_matrix(oMf.translation) @ force])
        return {int(self.model.frames[frame_id].parentJoint): world}

    def solve(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, J: np.ndarray, sample: int, time_s: float,
              process_wrench: np.ndarray | None = None) -> SampleForces:
        """Inverse dynamics at (q, v, a); needs ``data`` at ``forwardKinematics(q, v, a)`` with the
        closures' ``calc`` done (as :meth:`KinematicsWorkspace.solve` leaves it).
        ``process_wrench``: the description's process wrench at this sample, (f; m) [N, N m] in
        its ``expressed_in`` axes about the tool frame's origin (applied on the platform)."""
        model, data, f, m, nv = self.model, self.data, self.f, self.m, self.nv
        process = self._process_fext(process_wrench)
        # the reference point A in K [m] (Pinocchio's world frame is the base frame K)
        A_point_K = pin.updateFramePlacement(model, data, self.clm.reference_frame_id).translation.copy()
        G = self._closure_map_A_K(A_point_K)
        T = self._unit_twists_A_K(A_point_K)
        # closure frames in K, read before rnea (which need not leave them current)
        closure_world = []
        for spec, cd in zip(self.clm.closures, self.cds):
            closure_world.append((spec, cd.oMc1.copy(), cd.oMc2.translation.copy()))

        for jid in range(model.njoints):
            self.fext[jid] = pin.Force.Zero()
        for jid, world in process.items():
            self.fext[jid] = data.oMi[jid].actInv(pin.Force(world))
        tau = pin.rnea(model, data, q, v, a, self.fext).copy()
        D = self.D
        D[:, f:] = J.T
        U, s, Vt = np.linalg.svd(D, full_matrices=True)
        cond = float(s[0] / s[nv - 1]) if s[nv - 1] > 0.0 else float("inf")
        if not cond <= self.bound:
            raise SingularityError(
                sample, time_s,
                f"singular pose: [S J^T] has condition number {cond:.3e} > {self.bound:.0e}; "
                "the actuators do not determine the motion here (actuation singularity)",
            )
        x = Vt[:nv].T @ ((U.T @ tau) / s)
        null = Vt[nv:].T
        if null.size and float(np.max(np.abs(null[:f]))) > ACTUATOR_NULLSPACE_TOL:
            raise SingularityError(sample, time_s, "the actuator forces are not determined by the dynamics "
                                                   f"(null space of [S J^T] reaches F_a by {np.max(np.abs(null[:f])):.3e})")
        F_a, lam = x[:f], x[f:]
        kkt_residual = float(np.max(np.abs(D @ x - tau)))

        # closure forces as external forces: +lambda on frame2's body, -lambda on frame1's body
        sums = {jid: np.zeros(6) for jid in set(self.touched) | set(process)}
        for jid, world in process.items():
            sums[jid] += world
        for spec, oMc1, p2 in closure_world:
            lam_c = lam[spec.rows]
            if spec.type == "point":
                force = oMc1.rotation @ lam_c
                world = np.concatenate([force, _cross_matrix(p2) @ force])
            else:
                world = oMc1.act(pin.Force(lam_c)).vector
            sums[spec.joint2_id] += world
            sums[spec.joint1_id] -= world
        for jid, world in sums.items():
            self.fext[jid] = data.oMi[jid].actInv(pin.Force(world))
        tau_ext = pin.rnea(model, data, q, v, a, self.fext)
        fext_residual = float(np.max(np.abs(tau_ext - self.clm.selection @ F_a)))
        wrench_O = data.oMi[self.clm.platform_joint_id].act(data.f[self.clm.platform_joint_id]).vector
        wrench_tree = np.concatenate([wrench_O[:3], wrench_O[3:] - _cross_matrix(A_point_K) @ wrench_O[:3]])

        # F_c and its sensitivity to the indeterminate closure forces
        F_c = np.empty(T.shape[1])
        sensitivity = np.zeros((T.shape[1], null.shape[1]))
        for k, spec in enumerate(self.clm.virtual_joints):
            if spec.source == "tree":
                F_c[k] = wrench_tree @ T[:, k]
                if null.size:
                    sensitivity[k] = -(T[:, k] @ G) @ null[f:]
            else:
                rows = self.clm.closures[spec.closure_index].rows
                F_c[k] = (G[:, rows] @ lam[rows]) @ T[:, k]
                if null.size:
                    sensitivity[k] = (T[:, k] @ G[:, rows]) @ null[f:][rows]
        return SampleForces(F_a=F_a, lambda_=lam, F_c=F_c, wrench_tree_A_K=wrench_tree, nullspace_lambda=null[f:],
                            F_c_sensitivity=sensitivity, condition_number=cond, kkt_residual=kkt_residual,
                            fext_residual=fext_residual)


__all__ = ["ACTUATOR_NULLSPACE_TOL", "SampleForces", "DynamicsWorkspace"]
