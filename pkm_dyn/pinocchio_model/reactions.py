r"""Joint reactions of the Pinocchio closed-loop model (``docs/joint_reactions.md``).

After :meth:`~.dynamics.DynamicsWorkspace.solve`, ``data.f`` holds the last
``rnea(q, v, a, fext)`` with the closure forces (and any process wrench) in ``fext``:
``data.f[i]`` is the spatial force that joint i's parent applies on the subtree it carries,
about joint i's origin in joint i's frame, which for a URDF joint is its child link's frame
(the actuator force included: ``S_i^T data.f[i] = tau_i - armature_i a_i``). A cut S joint's and
a weld's reaction is its closure force lambda (the limb side, frame1, on the platform side,
frame2; at frame2's origin).

Indeterminacy: lambda is the minimum-norm solution where the closures are redundant. Along a
unit self-equilibrated closure load ``n`` (a null-space vector of ``[S J^T]``) a closure's
reaction changes by its own rows of ``n`` and a tree joint's by the closure loads its subtree
receives: ``-n_c`` for each closure whose frame2 body is in the subtree, ``+n_c`` for each whose
frame1 body is. A reaction that changes is flagged as depending on the modelling choice.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..description.reaction_joints import ReactionJoint, reaction_joints
from .model import ClosedLoopModel

#: A unit null-space closure load (orthonormal basis) that changes a reaction by more than this
#: [N, N m per unit] marks it indeterminate: a genuine dependence is O(1) times lever arms of
#: order 0.1-1 m; round-off gives ~1e-15.
INDETERMINATE_TOL = 1e-6


def _cross(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class ReactionWorkspace:
    """Reads every real joint's reaction from a Pinocchio ``data`` after the dynamics solve."""

    def __init__(self, clm: ClosedLoopModel) -> None:
        self.clm = clm
        self.model = clm.model
        self.joints: tuple[ReactionJoint, ...] = reaction_joints(clm.description)
        closure_index = {spec.name: k for k, spec in enumerate(clm.closures)}
        self.entries: list[tuple[str, int]] = []  # ("tree", joint id) or ("closure", closure index)
        for rj in self.joints:
            if rj.is_closure:
                self.entries.append(("closure", closure_index[rj.name]))
            else:
                self.entries.append(("tree", clm.joint_ids[rj.name]))
        desc = clm.description
        self.frame1 = [self.model.getFrameId(desc.closures[s.name].frame1, pin.FrameType.BODY) for s in clm.closures]
        self.frame2 = [self.model.getFrameId(desc.closures[s.name].frame2, pin.FrameType.BODY) for s in clm.closures]
        self.tree_rows = [j for j, (kind, _) in enumerate(self.entries) if kind == "tree"]
        self.tree_jids = [index for kind, index in self.entries if kind == "tree"]
        self.closure_rows = [j for j, (kind, _) in enumerate(self.entries) if kind == "closure"]
        self.closure_indices = [index for kind, index in self.entries if kind == "closure"]
        self.closure_frames = tuple(dict.fromkeys(self.frame1 + self.frame2))
        supports = [set(int(j) for j in self.model.supports[jid]) for jid in range(self.model.njoints)]
        # sign of closure c's load on the subtree of tree joint jid: -1 (frame2 in it), +1 (frame1 in it)
        self.subtree_sign = np.zeros((self.model.njoints, len(clm.closures)))
        for c, spec in enumerate(clm.closures):
            for jid in range(1, self.model.njoints):
                if jid in supports[spec.joint2_id]:
                    self.subtree_sign[jid, c] -= 1.0
                if jid in supports[spec.joint1_id]:
                    self.subtree_sign[jid, c] += 1.0

    def _closure_world(self, data: pin.Data, lam: np.ndarray) -> list[np.ndarray]:
        """Each closure's load on the platform side as a world wrench about O, from ``lam``
        (rows of lambda, or of a null-space vector)."""
        out = []
        for c, spec in enumerate(self.clm.closures):
            oMc1 = data.oMf[self.frame1[c]]
            values = lam[spec.rows]
            if spec.type == "point":
                force = oMc1.rotation @ values
                out.append(np.concatenate([force, _cross(data.oMf[self.frame2[c]].translation) @ force]))
            else:
                out.append(oMc1.act(pin.Force(values)).vector)
        return out

    def sample(self, data: pin.Data, lam: np.ndarray, null_lambda: np.ndarray) -> tuple[np.ndarray, ...]:
        """One sample: (wrench_K (J, 6), wrench_child (J, 6), origin_K (J, 3), R_K_child (J, 3, 3),
        sensitivity (J,)) [N, N m, m, -, N or N m per unit]. ``data`` as the last rnea left it."""
        model = self.model
        for fid in self.closure_frames:
            pin.updateFramePlacement(model, data, fid)
        count = len(self.joints)
        wrench_K, wrench_child = np.zeros((count, 6)), np.zeros((count, 6))
        origin, R_child, sensitivity = np.zeros((count, 3)), np.zeros((count, 3, 3)), np.zeros(count)
        # tree joints, all at once: data.f in the joint (= child link) frame, rotated into K
        rows, jids = self.tree_rows, self.tree_jids
        local = np.array([data.f[jid].vector for jid in jids]).reshape(-1, 6)
        H = np.array([data.oMi[jid].homogeneous for jid in jids]).reshape(-1, 4, 4)
        R = H[:, :3, :3]
        wrench_child[rows] = local
        wrench_K[rows, :3] = (R @ local[:, :3, None])[..., 0]
        wrench_K[rows, 3:] = (R @ local[:, 3:, None])[..., 0]
        origin[rows] = H[:, :3, 3]
        R_child[rows] = R
        # closures: lambda, the limb side on the platform side, in frame1 axes, about frame2's origin
        # (a weld's about frame1's, coincident with it at a closed pose: moved to frame2's exactly)
        for j, index in zip(self.closure_rows, self.closure_indices):
            spec = self.clm.closures[index]
            oMc1, oMf2 = data.oMf[self.frame1[index]], data.oMf[self.frame2[index]]
            R1, R2, o = oMc1.rotation, oMf2.rotation, oMf2.translation
            values = lam[spec.rows]
            force = R1 @ values[:3]
            moment = np.zeros(3) if spec.type == "point" else \
                R1 @ values[3:] + _cross(oMc1.translation - o) @ force
            wrench_K[j, :3], wrench_K[j, 3:] = force, moment
            wrench_child[j, :3], wrench_child[j, 3:] = R2.T @ force, R2.T @ moment
            origin[j], R_child[j] = o, R2
        for k in range(null_lambda.shape[1]):  # only where the closures are redundant
            loads = np.array(self._closure_world(data, null_lambda[:, k]))  # (closures, 6) about O
            change = np.zeros((count, 6))
            change[rows] = self.subtree_sign[jids] @ loads
            change[self.closure_rows] = loads[self.closure_indices]
            moved = np.concatenate([change[:, :3], change[:, 3:] - np.cross(origin, change[:, :3])], axis=1)
            sensitivity = np.maximum(sensitivity, np.abs(moved).max(axis=1))
        return wrench_K, wrench_child, origin, R_child, sensitivity


__all__ = ["INDETERMINATE_TOL", "ReactionWorkspace"]
