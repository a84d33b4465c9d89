r"""Inverse dynamics of the closed-loop samples: actuator forces F_a, closure forces lambda and
constraint intensities F_c, for N samples at once (numpy over the per-sample Pinocchio results
of :mod:`.joint_loads`).

1. ``tau = rnea(q, v, a)`` (gravity and armature from the description), minus the generalized
   force of the process wrench (the description's loads: an external force on the tool frame's
   joint, Eq. 8's external virtual work; ``tau_i -= S_i . w`` for each joint carrying the tool,
   what ``rnea`` with it in ``fext`` gives); a payload is in the model's inertias.
2. ``[S  J^T] [F_a; lambda] = tau`` with ``D = [S J^T]`` (nv x (f + m)). D has full row rank nv
   away from singular poses; when square (every shipped mechanism but the shared-frame TriMule)
   it is solved by LU, its singular values giving the condition number. Otherwise its null space
   (dimension f + m - nv, from the full SVD) holds the self-equilibrated closure forces: F_a has
   no component in it (the actuators determine the motion); lambda is the minimum-norm solution
   (Euclidean norm of the lambda vector, N and N m entries alike), and the closure rows the null
   space touches are *indeterminate*.
3. The closure forces as world wrenches about O: lambda on frame2's body at frame2's origin
   (a weld's: frame1's wrench), minus it on frame1's body. Each joint's wrench ``data.f`` then
   changes by the closure and process loads its subtree receives (:mod:`.joint_loads`); the
   platform's parent joint wrench is the wrench the tree limb applies on the platform. Its
   generalized forces ``tau - S . (loads)`` must equal ``S F_a`` (the ``fext`` residual: it checks
   the lambda convention against the constraint Jacobian J of the KKT system).
4. ``F_c,k = wrench_A_K . twist_A_K(k)``: the wrench that virtual joint k's limb applies on the
   platform (tree limb: the platform joint's wrench; closure limb: its closure force), about A
   in K axes, dotted with the virtual joint's unit twist at A in K, ``((r - A) x s; s)``
   (revolute) or ``(s; 0)`` (prismatic), axis and point taken from the named link at q.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import SingularityError
from .joint_loads import TreeLoads, frame_placements
from .kinematics import singular_values
from .model import ClosedLoopModel

#: F_a must have no component in the null space of [S J^T] [-]: the basis is orthonormal, so a
#: genuine component is O(1) while round-off gives ~1e-15. Above 1e-6 the actuators do not
#: determine the motion.
ACTUATOR_NULLSPACE_TOL = 1e-6


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (broadcasting), without np.cross's overhead."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def cross_matrix(r: np.ndarray) -> np.ndarray:
    """[r]x (..., 3, 3) of vectors r (..., 3): ``cross_matrix(r) @ b`` is r x b."""
    out = np.zeros(r.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -r[..., 2], r[..., 1]
    out[..., 1, 0], out[..., 1, 2] = r[..., 2], -r[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -r[..., 1], r[..., 0]
    return out


@dataclass(frozen=True, eq=False)
class ClosureFrames:
    """Each closure's frames along N samples, in K: rotations (N, closures, 3, 3) and origins
    (N, closures, 3) [m] of frame1 (limb side) and frame2 (platform side)."""

    R1: np.ndarray
    p1: np.ndarray
    R2: np.ndarray
    p2: np.ndarray


def closure_frame_ids(clm: ClosedLoopModel) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """Pinocchio frame ids of each closure's frame1 and frame2."""
    model, closures = clm.model, clm.description.closures
    frame1 = tuple(int(model.getFrameId(closures[spec.name].frame1, pin.FrameType.BODY)) for spec in clm.closures)
    frame2 = tuple(int(model.getFrameId(closures[spec.name].frame2, pin.FrameType.BODY)) for spec in clm.closures)
    return frame1, frame2


def closure_frames(clm: ClosedLoopModel, loads: TreeLoads) -> ClosureFrames:
    frame1, frame2 = closure_frame_ids(clm)
    R1, p1 = frame_placements(clm.model, loads, frame1)
    R2, p2 = frame_placements(clm.model, loads, frame2)
    return ClosureFrames(R1=R1, p1=p1, R2=R2, p2=p2)


def closure_wrenches_O(clm: ClosedLoopModel, frames: ClosureFrames, lam: np.ndarray) -> np.ndarray:
    """Each closure's load on its platform side (frame2's body) as a world wrench about O,
    (N, closures, 6) [N, N m], from closure-force rows ``lam`` (N, m) (lambda, or a null-space
    vector): a point's force ``R1 lambda_c`` at frame2's origin, a weld's wrench of frame1."""
    out = np.empty(lam.shape[:1] + (len(clm.closures), 6))
    for c, spec in enumerate(clm.closures):
        values = lam[:, spec.rows]
        R1 = frames.R1[:, c]
        force = np.einsum("nij,nj->ni", R1, values[:, :3])
        out[:, c, :3] = force
        if spec.type == "point":
            out[:, c, 3:] = cross(frames.p2[:, c], force)
        else:
            out[:, c, 3:] = np.einsum("nij,nj->ni", R1, values[:, 3:]) + cross(frames.p1[:, c], force)
    return out


def closure_map_A_K(clm: ClosedLoopModel, frames: ClosureFrames, A_point_K: np.ndarray) -> np.ndarray:
    """G (N, 6, m): lambda -> the wrench the closures apply on the platform, about A in K (force
    [N]; moment [N m] about ``A_point_K`` (N, 3), the position of A in K [m]).

    Columns of a point closure: force ``R_c1 e_j`` at frame2's origin; of a weld: the unit
    wrench of frame1 (axes and origin, coincident with frame2 at a closed pose).
    """
    G = np.zeros((A_point_K.shape[0], 6, clm.closure_rows))
    for c, spec in enumerate(clm.closures):
        R1 = frames.R1[:, c]
        lever = (frames.p2[:, c] if spec.type == "point" else frames.p1[:, c]) - A_point_K
        rows = np.arange(spec.rows.start, spec.rows.start + 3)
        G[:, :3, rows] = R1
        G[:, 3:, rows] = cross_matrix(lever) @ R1
        if spec.type != "point":
            G[:, 3:, rows + 3] = R1
    return G


def unit_twists_A_K(clm: ClosedLoopModel, loads: TreeLoads, A_point_K: np.ndarray) -> np.ndarray:
    """T (N, 6, 6 - f): each virtual joint's unit twist (v; w) at A in K (``A_point_K`` (N, 3),
    the position of A in K [m]): ``((r - A) x s; s)`` [m; -] for a revolute, ``(s; 0)`` [-] for a
    prismatic, axis s and point r of the named link's frame at q."""
    vj = clm.virtual_joints
    R, p = frame_placements(clm.model, loads, tuple(spec.frame_id for spec in vj))
    T = np.zeros((A_point_K.shape[0], 6, len(vj)))
    for k, spec in enumerate(vj):
        s = R[:, k] @ spec.axis
        if spec.type == "revolute":
            r = R[:, k] @ spec.point_m + p[:, k]
            T[:, :3, k] = cross(r - A_point_K, s)
            T[:, 3:, k] = s
        else:
            T[:, :3, k] = s
    return T


def process_wrench_O(clm: ClosedLoopModel, loads: TreeLoads, wrench: np.ndarray) -> tuple[int, np.ndarray]:
    """The process wrench samples (N, 6) (f; m) as given by the description (K or tool axes,
    about the tool origin) as world wrenches about the origin O of K (N, 6), with the tool
    frame's joint id."""
    process = clm.description.loads.process_wrench
    assert process is not None
    frame_id = int(clm.model.getFrameId(process.frame, pin.FrameType.BODY))
    R, p = frame_placements(clm.model, loads, (frame_id,))
    force, moment = np.asarray(wrench[:, :3], dtype=float), np.asarray(wrench[:, 3:], dtype=float)
    if process.expressed_in == "tool":
        force, moment = np.einsum("nij,nj->ni", R[:, 0], force), np.einsum("nij,nj->ni", R[:, 0], moment)
    return int(clm.model.frames[frame_id].parentJoint), np.concatenate([force, moment + cross(p[:, 0], force)], axis=1)


def carried_by(model: pin.Model) -> np.ndarray:
    """C (njoints, njoints) boolean: ``C[i, b]`` when joint i carries joint b's body (i supports b)."""
    out = np.zeros((model.njoints, model.njoints), dtype=bool)
    for b in range(model.njoints):
        for i in model.supports[b]:
            out[int(i), b] = True
    out[0] = False  # the universe is not a joint with a reaction
    return out


def closure_signs(clm: ClosedLoopModel) -> np.ndarray:
    """(njoints, closures): the sign with which closure c's platform-side load (a world wrench)
    adds to the subtree of tree joint i: -1 when frame2's body is in it (the subtree receives
    the load), +1 when frame1's body is (it gives it), 0 otherwise (both or neither)."""
    carried = carried_by(clm.model)
    signs = np.zeros((clm.model.njoints, len(clm.closures)))
    for c, spec in enumerate(clm.closures):
        signs[:, c] = carried[:, spec.joint1_id].astype(float) - carried[:, spec.joint2_id].astype(float)
    return signs


@dataclass(frozen=True, eq=False)
class PathForces:
    """Forces of N samples.

    Attributes:
        F_a: actuator forces (N, f) [N or N m], positive along each joint's positive direction.
        lambda_: closure forces (N, m) [N, N m], limb on platform, frame1 axes.
        F_c: constraint intensities (N, 6 - f) [N or N m].
        wrench_tree_A_K: wrench the tree limb applies on the platform, (f; m) about A in K (N, 6) [N, N m].
        wrench_local: each joint's wrench ``data.f`` with the closure and process loads (N, njoints, 6).
        frames: the closures' frames at each sample.
        nullspace_lambda: orthonormal bases of the indeterminate closure forces (N, m, k) (k = 0
            when [S J^T] is square).
        F_c_sensitivity: change of F_c along them (N, 6 - f, k) [N or N m per unit].
        condition_number: condition number of [S J^T] (N,).
        kkt_residual: max |[S J^T][F_a; lambda] - tau| (N,) [N, N m].
        fext_residual: max |rnea(q, v, a, fext) - S F_a| (N,) [N, N m].
        tau: ``rnea(q, v, a)`` without external forces (N, nv) [N, N m].
    """

    F_a: np.ndarray
    lambda_: np.ndarray
    F_c: np.ndarray
    wrench_tree_A_K: np.ndarray
    wrench_local: np.ndarray
    frames: ClosureFrames
    nullspace_lambda: np.ndarray
    F_c_sensitivity: np.ndarray
    condition_number: np.ndarray
    kkt_residual: np.ndarray
    fext_residual: np.ndarray
    tau: np.ndarray


class Dynamics:
    """The constant parts of the inverse dynamics of one model (one per solve)."""

    def __init__(self, clm: ClosedLoopModel, *, condition_number_bound: float) -> None:
        self.clm = clm
        self.bound = float(condition_number_bound)
        self.f, self.m, self.nv = clm.dof, clm.closure_rows, clm.nv
        self.carried = carried_by(clm.model)
        self.signs = closure_signs(clm)
        # the joint of each velocity coordinate (every tree joint has nv = 1)
        model = clm.model
        self.v_joint = np.empty(self.nv, dtype=int)
        for jid in range(1, model.njoints):
            self.v_joint[model.idx_vs[jid]:model.idx_vs[jid] + model.nvs[jid]] = jid

    def _to_local(self, loads: TreeLoads, world: np.ndarray) -> np.ndarray:
        """World wrenches about O (N, njoints, 6) -> each joint's frame, about its origin."""
        R, p = loads.rotation, loads.origin
        force, moment = world[..., :3], world[..., 3:] - cross(p, world[..., :3])
        return np.concatenate([np.einsum("njik,nji->njk", R, force), np.einsum("njik,nji->njk", R, moment)], axis=-1)

    def solve(self, loads: TreeLoads, J: np.ndarray, time_s: np.ndarray,
              process_wrench: np.ndarray | None) -> tuple[PathForces, SingularityError | None]:
        """Inverse dynamics of N samples: J the closure Jacobians (N, m, nv) at their q;
        ``process_wrench`` the description's process wrench samples (N, 6) (f; m) [N, N m] in its
        ``expressed_in`` axes about the tool frame's origin, or None. Returns the forces and the
        :class:`SingularityError` of the first sample where [S J^T] is singular or does not
        determine F_a (forces past it are not meaningful), or None."""
        clm, f, m, nv = self.clm, self.f, self.m, self.nv
        n = J.shape[0]
        tau = loads.tau.copy()
        joint_loads = np.zeros((n, clm.model.njoints, 6))  # world wrenches about O entering each joint's subtree
        if process_wrench is not None and clm.description.loads.process_wrench is not None:
            tool_joint, w_process = process_wrench_O(clm, loads, process_wrench)
            carrying = self.carried[:, tool_joint]
            joint_loads[:, carrying] -= w_process[:, None, :]
            on_v = carrying[self.v_joint]
            tau[:, on_v] -= np.einsum("nxi,nx->ni", loads.twist[:, :, on_v], w_process)

        D = np.empty((n, nv, f + m))
        D[:, :, :f] = clm.selection
        D[:, :, f:] = np.swapaxes(J, 1, 2)
        if f + m == nv:
            s = singular_values(D)
            cond = _condition(s, nv)
            good = cond <= self.bound
            x = np.full((n, f + m), np.nan)
            if good.all():
                x = np.linalg.solve(D, tau[..., None])[..., 0]
            elif good.any():
                x[good] = np.linalg.solve(D[good], tau[good][..., None])[..., 0]
            null = np.zeros((n, f + m, 0))
        else:
            U, s, Vt = np.linalg.svd(D, full_matrices=True)
            cond = _condition(s, nv)
            x = np.einsum("nji,nj->ni", Vt[:, :nv], np.einsum("nji,nj->ni", U, tau) / s)
            null = np.swapaxes(Vt[:, nv:], 1, 2)
        error = None
        bad = np.flatnonzero(~(cond <= self.bound))
        if null.shape[2]:
            reach = np.abs(null[:, :f]).max(axis=(1, 2))
            bad_null = np.flatnonzero(~(reach <= ACTUATOR_NULLSPACE_TOL))
        else:
            reach, bad_null = np.zeros(n), np.zeros(0, dtype=int)
        first_cond = int(bad[0]) if bad.size else n
        first_null = int(bad_null[0]) if bad_null.size else n
        if first_cond <= first_null and first_cond < n:
            k = first_cond
            error = SingularityError(
                k, float(time_s[k]),
                f"singular pose: [S J^T] has condition number {cond[k]:.3e} > {self.bound:.0e}; "
                "the actuators do not determine the motion here (actuation singularity)")
        elif first_null < n:
            k = first_null
            error = SingularityError(k, float(time_s[k]), "the actuator forces are not determined by the dynamics "
                                                          f"(null space of [S J^T] reaches F_a by {reach[k]:.3e})")
        F_a, lam = x[:, :f], x[:, f:]
        kkt_residual = _row_max_abs(np.einsum("nij,nj->ni", D, x) - tau)

        # the closure forces as world wrenches about O, into every joint's subtree
        frames = closure_frames(clm, loads)
        closure_O = closure_wrenches_O(clm, frames, lam)
        joint_loads += np.einsum("jc,ncx->njx", self.signs, closure_O)
        wrench_local = loads.wrench_local + self._to_local(loads, joint_loads)
        wrench_local[:, 0] = 0.0
        # rnea(q, v, a, fext): tau_i - S_i . (the closure loads on the subtree of i's joint)
        closure_only = joint_loads if process_wrench is None else np.einsum("jc,ncx->njx", self.signs, closure_O)
        tau_ext = tau + np.einsum("nxi,nix->ni", loads.twist, closure_only[:, self.v_joint])
        fext_residual = _row_max_abs(tau_ext - F_a @ clm.selection.T)

        # the tree limb's wrench on the platform, about A in K
        platform = clm.platform_joint_id
        R, p = loads.rotation[:, platform], loads.origin[:, platform]
        force = np.einsum("nij,nj->ni", R, wrench_local[:, platform, :3])
        moment_O = np.einsum("nij,nj->ni", R, wrench_local[:, platform, 3:]) + cross(p, force)
        A_point_K = frame_placements(clm.model, loads, (clm.reference_frame_id,))[1][:, 0]
        wrench_tree = np.concatenate([force, moment_O - cross(A_point_K, force)], axis=1)

        # F_c and its sensitivity to the indeterminate closure forces
        G = closure_map_A_K(clm, frames, A_point_K)
        T = unit_twists_A_K(clm, loads, A_point_K)
        nvj, k_null = T.shape[2], null.shape[2]
        F_c = np.empty((n, nvj))
        sensitivity = np.zeros((n, nvj, k_null))
        null_lam = null[:, f:]
        for k, spec in enumerate(clm.virtual_joints):
            if spec.source == "tree":
                F_c[:, k] = np.einsum("ni,ni->n", wrench_tree, T[:, :, k])
                if k_null:
                    sensitivity[:, k] = -np.einsum("ni,nij,njk->nk", T[:, :, k], G, null_lam)
            else:
                rows = clm.closures[spec.closure_index].rows
                F_c[:, k] = np.einsum("ni,nij,nj->n", T[:, :, k], G[:, :, rows], lam[:, rows])
                if k_null:
                    sensitivity[:, k] = np.einsum("ni,nij,njk->nk", T[:, :, k], G[:, :, rows], null_lam[:, rows])
        forces = PathForces(F_a=F_a, lambda_=lam, F_c=F_c, wrench_tree_A_K=wrench_tree, wrench_local=wrench_local,
                            frames=frames, nullspace_lambda=null_lam, F_c_sensitivity=sensitivity, condition_number=cond,
                            kkt_residual=kkt_residual, fext_residual=fext_residual, tau=loads.tau)
        return forces, error


def _condition(s: np.ndarray, rank: int) -> np.ndarray:
    """``s[0] / s[rank - 1]`` per row (inf where that singular value is zero)."""
    if s.shape[0] == 0:
        return np.zeros(0)
    smallest = s[:, rank - 1]
    return np.where(smallest > 0.0, s[:, 0] / np.where(smallest > 0.0, smallest, 1.0), np.inf)


def _row_max_abs(values: np.ndarray) -> np.ndarray:
    flat = np.abs(values.reshape(values.shape[0], int(np.prod(values.shape[1:]))))
    return flat.max(axis=1) if flat.shape[1] else np.zeros(values.shape[0])


__all__ = ["ACTUATOR_NULLSPACE_TOL", "ClosureFrames", "Dynamics", "PathForces", "closure_frame_ids", "closure_frames",
           "closure_wrenches_O", "closure_map_A_K", "unit_twists_A_K", "closure_signs", "carried_by", "cross",
           "cross_matrix"]
