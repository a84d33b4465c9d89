r"""Joint reactions of the Pinocchio closed-loop model (``docs/joint_reactions.md``), for N
samples at once.

A tree joint's reaction is its wrench ``data.f[i]`` of ``rnea(q, v, a, fext)`` with the closure
forces (and any process wrench) in ``fext`` (:class:`~.dynamics.PathForces`' ``wrench_local``:
``data.f`` of ``rnea(q, v, a)``, :mod:`.joint_loads`, plus those loads): the spatial force that joint i's parent applies on the subtree it
carries, about joint i's origin in joint i's frame, which for a URDF joint is its child link's
frame (the actuator force included: ``S_i^T data.f[i] = tau_i - armature_i a_i``). A cut S
joint's and a weld's reaction is its closure force lambda (the limb side, frame1, on the
platform side, frame2; at frame2's origin).

Indeterminacy: lambda is the minimum-norm solution where the closures are redundant. Along a
unit self-equilibrated closure load ``n`` (a null-space vector of ``[S J^T]``) a closure's
reaction changes by its own rows of ``n`` and a tree joint's by the closure loads its subtree
receives: ``-n_c`` for each closure whose frame2 body is in the subtree, ``+n_c`` for each whose
frame1 body is. A reaction that changes is flagged as depending on the modelling choice.
"""
from __future__ import annotations

import numpy as np

from ..description.reaction_joints import ReactionJoint, reaction_joints
from .dynamics import PathForces, closure_signs, closure_wrenches_O, cross
from .joint_loads import TreeLoads
from .model import ClosedLoopModel

#: A unit null-space closure load (orthonormal basis) that changes a reaction by more than this
#: [N, N m per unit] marks it indeterminate: a genuine dependence is O(1) times lever arms of
#: order 0.1-1 m; round-off gives ~1e-15.
INDETERMINATE_TOL = 1e-6


class Reactions:
    """Every real joint's reaction from the dynamics of N samples."""

    def __init__(self, clm: ClosedLoopModel) -> None:
        self.clm = clm
        self.joints: tuple[ReactionJoint, ...] = reaction_joints(clm.description)
        closure_index = {spec.name: k for k, spec in enumerate(clm.closures)}
        entries = [("closure", closure_index[rj.name]) if rj.is_closure else ("tree", clm.joint_ids[rj.name])
                   for rj in self.joints]
        self.tree_rows = np.array([j for j, (kind, _) in enumerate(entries) if kind == "tree"], dtype=int)
        self.tree_jids = np.array([index for kind, index in entries if kind == "tree"], dtype=int)
        self.closure_rows = np.array([j for j, (kind, _) in enumerate(entries) if kind == "closure"], dtype=int)
        self.closure_indices = np.array([index for kind, index in entries if kind == "closure"], dtype=int)
        self.signs = closure_signs(clm)

    def solve(self, loads: TreeLoads, forces: PathForces) -> tuple[np.ndarray, ...]:
        """(wrench_K (N, J, 6), wrench_child (N, J, 6), origin_K (N, J, 3), R_K_child (N, J, 3, 3),
        sensitivity (J,)) [N, N m, m, -, N or N m per unit]; the sensitivity is the largest change
        of a reaction over the samples per unit null-space closure load (zero when determinate)."""
        clm, frames = self.clm, forces.frames
        n, count = forces.lambda_.shape[0], len(self.joints)
        wrench_K, wrench_child = np.zeros((n, count, 6)), np.zeros((n, count, 6))
        origin, R_child = np.zeros((n, count, 3)), np.zeros((n, count, 3, 3))
        # tree joints: data.f in the joint (= child link) frame, rotated into K
        rows, jids = self.tree_rows, self.tree_jids
        local = forces.wrench_local[:, jids]
        R = loads.rotation[:, jids]
        wrench_child[:, rows] = local
        wrench_K[:, rows, :3] = np.einsum("njik,njk->nji", R, local[..., :3])
        wrench_K[:, rows, 3:] = np.einsum("njik,njk->nji", R, local[..., 3:])
        origin[:, rows] = loads.origin[:, jids]
        R_child[:, rows] = R
        # closures: lambda, the limb side on the platform side, in frame1 axes, about frame2's origin
        # (a weld's about frame1's, coincident with it at a closed pose: moved to frame2's exactly)
        lam = forces.lambda_
        for j, index in zip(self.closure_rows, self.closure_indices):
            spec = clm.closures[index]
            R1, R2, o = frames.R1[:, index], frames.R2[:, index], frames.p2[:, index]
            values = lam[:, spec.rows]
            force = np.einsum("nij,nj->ni", R1, values[:, :3])
            moment = np.zeros_like(force) if spec.type == "point" else \
                np.einsum("nij,nj->ni", R1, values[:, 3:]) + cross(frames.p1[:, index] - o, force)
            wrench_K[:, j, :3], wrench_K[:, j, 3:] = force, moment
            wrench_child[:, j, :3] = np.einsum("nji,nj->ni", R2, force)
            wrench_child[:, j, 3:] = np.einsum("nji,nj->ni", R2, moment)
            origin[:, j], R_child[:, j] = o, R2
        sensitivity = np.zeros(count)
        null = forces.nullspace_lambda
        for k in range(null.shape[2]):  # only where the closures are redundant
            loads_O = closure_wrenches_O(clm, frames, null[:, :, k])  # (N, closures, 6) about O
            change = np.zeros((n, count, 6))
            change[:, rows] = np.einsum("jc,ncx->njx", self.signs[jids], loads_O)
            change[:, self.closure_rows] = loads_O[:, self.closure_indices]
            moved = np.concatenate([change[..., :3], change[..., 3:] - cross(origin, change[..., :3])], axis=-1)
            if n:
                sensitivity = np.maximum(sensitivity, np.abs(moved).max(axis=(0, 2)))
        return wrench_K, wrench_child, origin, R_child, sensitivity


__all__ = ["INDETERMINATE_TOL", "Reactions"]
