r"""The load-cell model: the spanning tree with a 6-DOF load cell after each moving joint, so that
one ``rnea`` and one ``computeJointJacobians`` per sample give every joint's frame and its full
joint wrench as plain arrays.

Each moving joint i of the tree model is followed by a free-flyer joint ("cell") with identity
placement, held at its neutral configuration (the identity) with zero velocity and acceleration,
which carries joint i's body inertia; joint i's children hang from the cell. At rest the cells
change nothing (the tree moves as before, and joint i's generalized force is the same, bitwise
on the shipped descriptions). What they add:

* ``rnea``'s generalized force of cell i is ``S_cell^T f_i = f_i``: the spatial force [N, N m]
  that joint i's parent applies on the subtree it carries, about joint i's origin in joint i's
  (child link) frame, i.e. ``data.f[i]`` of the tree model, with no ``fext``;
* the world Jacobian columns of cell i (``data.J`` after ``computeJointJacobians``, spatial
  velocities at the origin O of K) are ``(R_i e_k; 0)`` for its translations and
  ``(p_i x R_i e_k; R_i e_k)`` for its rotations: joint i's rotation ``R_i`` and origin ``p_i``
  [m] in K, from one array instead of a Python access per joint;
* the world Jacobian columns of joint i itself are the tree model's: its unit twist ``S_i``
  at O in K (what ``tau_i = S_i . f_i`` pairs a world wrench about O with).

Closure forces and a process wrench enter afterwards, linearly (:mod:`.dynamics`): a world
wrench w on body b adds ``-w`` to the wrench of every joint that carries b and ``-S_i . w`` to
its generalized force, exactly what ``rnea(q, v, a, fext)`` does with them in ``fext``.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .model import ClosedLoopModel

#: samples per chunk of the per-sample pass: the Jacobians of a chunk, (chunk, 6, nv + 6 joints)
#: floats, are turned into placements before the next chunk (about 4 MB for the TriMule)
CHUNK = 1024
#: velocity coordinates per tree joint in the load-cell model: the joint's own and its cell's six
STRIDE = 7


@dataclass(frozen=True, eq=False)
class LoadCellModel:
    """The tree model with a load cell after each moving joint (see the module docstring).

    Attributes:
        model: the ``pin.Model`` (gravity and armature as the tree model's).
        q_index, v_index: for each tree configuration / velocity coordinate, its index in the
            load-cell model's (nq,), (nv,).
        cell_v: first velocity index of each tree joint's cell (njoints,) (-1 for the universe).
        neutral: the load-cell configuration with every cell at rest and the tree at zero.
    """

    model: pin.Model
    q_index: np.ndarray
    v_index: np.ndarray
    cell_v: np.ndarray
    neutral: np.ndarray


def build_load_cell_model(clm: ClosedLoopModel) -> LoadCellModel:
    """The load-cell model of ``clm.model`` (every moving joint, its inertia moved to its cell)."""
    tree = clm.model
    model = pin.Model()
    model.gravity = pin.Motion(tree.gravity.vector.copy())
    carrier = {0: 0}  # tree joint id -> the load-cell joint its children hang from (its cell)
    real: dict[int, int] = {}
    q_index, v_index = np.empty(tree.nq, dtype=int), np.empty(tree.nv, dtype=int)
    cell_v = np.full(tree.njoints, -1, dtype=int)
    for jid in range(1, tree.njoints):
        joint = model.addJoint(carrier[int(tree.parents[jid])], tree.joints[jid], tree.jointPlacements[jid], tree.names[jid])
        cell = model.addJoint(joint, pin.JointModelFreeFlyer(), pin.SE3.Identity(), f"{tree.names[jid]}#cell")
        model.appendBodyToJoint(cell, tree.inertias[jid], pin.SE3.Identity())
        carrier[jid], real[jid] = cell, joint
    armature = np.zeros(model.nv)
    for jid, joint in real.items():
        iq, iv, nq, nv = tree.idx_qs[jid], tree.idx_vs[jid], tree.nqs[jid], tree.nvs[jid]
        q_index[iq:iq + nq] = model.idx_qs[joint] + np.arange(nq)
        v_index[iv:iv + nv] = model.idx_vs[joint] + np.arange(nv)
        armature[v_index[iv:iv + nv]] = tree.armature[iv:iv + nv]
        cell_v[jid] = model.idx_vs[carrier[jid]]
    model.armature = armature
    # every tree joint has one velocity coordinate (checked when the tree model is built), so the
    # load-cell coordinates are (joint, its cell) in the tree's order
    assert np.array_equal(v_index, STRIDE * np.arange(tree.nv)) and np.array_equal(cell_v[1:], v_index + 1)
    return LoadCellModel(model=model, q_index=q_index, v_index=v_index, cell_v=cell_v, neutral=pin.neutral(model))


@dataclass(frozen=True, eq=False)
class TreeLoads:
    """What the load-cell model gives along N samples.

    Attributes:
        rotation: each joint's frame rotation in K (N, njoints, 3, 3) (the universe: identity).
        origin: each joint's origin in K (N, njoints, 3) [m].
        twist: the tree coordinates' unit twists at O in K (N, 6, nv) [m/s, rad/s per unit]
            (the tree model's world Jacobian ``data.J``).
        tau: ``rnea(q, v, a)`` of the tree (N, nv) [N, N m] (no external force).
        wrench_local: each joint's ``data.f`` (N, njoints, 6) [N, N m] (no external force; the
            universe's is zero).
    """

    rotation: np.ndarray
    origin: np.ndarray
    twist: np.ndarray
    tau: np.ndarray
    wrench_local: np.ndarray


def tree_loads(cells: LoadCellModel, njoints: int, q: np.ndarray, v: np.ndarray, a: np.ndarray, *,
               report: Callable[[float], None]) -> TreeLoads:
    """Per sample (rows of q, v, a): ``computeJointJacobians`` and ``rnea`` on the load-cell model;
    then, in numpy, the joint placements, unit twists, ``tau`` and joint wrenches (:class:`TreeLoads`)."""
    model = cells.model
    data = model.createData()
    n, nv = q.shape[0], v.shape[1]
    rotation = np.zeros((n, njoints, 3, 3))
    rotation[:, 0] = np.eye(3)
    origin, wrench = np.zeros((n, njoints, 3)), np.zeros((n, njoints, 6))
    twist, tau = np.empty((n, 6, nv)), np.empty((n, nv))
    joints = njoints - 1
    chunk = min(CHUNK, max(n, 1))
    J, out = np.empty((chunk, 6, model.nv)), np.empty((chunk, model.nv))
    Q = np.empty((chunk, model.nq))
    V, A = np.zeros((chunk, model.nv)), np.zeros((chunk, model.nv))
    for begin in range(0, n, chunk):
        end = min(n, begin + chunk)
        size = end - begin
        Q[:] = cells.neutral
        Q[:size, cells.q_index] = q[begin:end]
        V[:size, cells.v_index] = v[begin:end]
        A[:size, cells.v_index] = a[begin:end]
        for i in range(size):
            pin.computeJointJacobians(model, data, Q[i])
            J[i] = data.J
            out[i] = pin.rnea(model, data, Q[i], V[i], A[i])
        # columns per tree joint: its own, then its cell's three translations and three rotations
        columns = J[:size].reshape(size, 6, joints, STRIDE)
        R = columns[:, :3, :, 1:4].transpose(0, 2, 1, 3)  # [., joint, row, k] = (R e_k)_row
        M = columns[:, :3, :, 4:7].transpose(0, 2, 1, 3) @ np.swapaxes(R, -1, -2)  # [p]x = (p x R e_k) R^T
        rotation[begin:end, 1:] = R
        origin[begin:end, 1:] = 0.5 * np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0],
                                                M[..., 1, 0] - M[..., 0, 1]], axis=-1)
        twist[begin:end] = columns[..., 0]
        generalized = out[:size].reshape(size, joints, STRIDE)
        tau[begin:end] = generalized[..., 0]
        wrench[begin:end, 1:] = generalized[..., 1:]
        report(end / n)
    return TreeLoads(rotation=rotation, origin=origin, twist=twist, tau=tau, wrench_local=wrench)


def frame_placements(model: pin.Model, loads: TreeLoads, frame_ids: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (N, frames, 3, 3) and origins (N, frames, 3) [m] in K of Pinocchio frames, from
    their parent joints' placements and their fixed placements in them (``oMf = oMi * iMf``)."""
    if not frame_ids:
        n = loads.rotation.shape[0]
        return np.zeros((n, 0, 3, 3)), np.zeros((n, 0, 3))
    parents = np.array([int(model.frames[fid].parentJoint) for fid in frame_ids])
    R_fixed = np.array([model.frames[fid].placement.rotation for fid in frame_ids])
    p_fixed = np.array([model.frames[fid].placement.translation for fid in frame_ids])
    R_joint, p_joint = loads.rotation[:, parents], loads.origin[:, parents]
    return R_joint @ R_fixed, np.einsum("nkij,kj->nki", R_joint, p_fixed) + p_joint


__all__ = ["CHUNK", "LoadCellModel", "TreeLoads", "build_load_cell_model", "tree_loads", "frame_placements"]
