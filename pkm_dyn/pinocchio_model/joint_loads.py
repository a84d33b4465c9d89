r"""Each tree joint's frame and wrench along N samples, read from Pinocchio's ``data`` after one
``computeJointJacobians`` and one ``rnea`` per sample.

Per sample, on the tree model: ``computeJointJacobians(q)`` gives every joint's placement
``data.oMi`` (rotation ``R_i`` and origin ``p_i`` [m] in K) and the world Jacobian ``data.J``
(each tree coordinate's unit twist ``S_i`` at the origin O of K); ``rnea(q, v, a)`` (no external
force) gives ``tau`` [N, N m] and ``data.f[i]``: the spatial force [N, N m] that joint i's parent
applies on the subtree it carries, about joint i's origin in joint i's (child link) frame.

They are read through numpy views of ``data``'s own arrays, made once (``data.f[i].vector``,
``data.oMi[i].rotation`` ...: Pinocchio writes these in place), and copied into (N, ...) arrays;
the views are checked against a fresh read at the first and last samples, and a binding that
returned copies instead would be caught there (the pass then reads afresh at every sample).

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


@dataclass(frozen=True, eq=False)
class TreeLoads:
    """What the tree model gives along N samples.

    Attributes:
        rotation: each joint's frame rotation in K (N, njoints, 3, 3) (the universe: identity).
        origin: each joint's origin in K (N, njoints, 3) [m].
        twist: the tree coordinates' unit twists at O in K (N, 6, nv) [m/s, rad/s per unit]
            (the world Jacobian ``data.J``).
        tau: ``rnea(q, v, a)`` of the tree (N, nv) [N, N m] (no external force).
        wrench_local: each joint's ``data.f`` (N, njoints, 6) [N, N m] (no external force; the
            universe's is zero).
    """

    rotation: np.ndarray
    origin: np.ndarray
    twist: np.ndarray
    tau: np.ndarray
    wrench_local: np.ndarray


class _Views:
    """numpy views of a ``pin.Data``'s joint placements, joint wrenches and world Jacobian."""

    def __init__(self, data: pin.Data, njoints: int) -> None:
        self.data, self.njoints = data, njoints
        self.rotation = [data.oMi[j].rotation for j in range(1, njoints)]
        self.origin = [data.oMi[j].translation for j in range(1, njoints)]
        self.wrench = [data.f[j].vector for j in range(1, njoints)]
        self.jacobian = data.J

    def placements(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rotations (njoints - 1, 3, 3), origins (njoints - 1, 3), data.J) as the views see them."""
        return np.concatenate(self.rotation), np.concatenate(self.origin), self.jacobian

    def wrenches(self) -> np.ndarray:
        return np.concatenate(self.wrench)

    def fresh_placements(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        data = self.data
        return (np.concatenate([data.oMi[j].rotation for j in range(1, self.njoints)]),
                np.concatenate([data.oMi[j].translation for j in range(1, self.njoints)]), data.J)

    def fresh_wrenches(self) -> np.ndarray:
        return np.concatenate([self.data.f[j].vector for j in range(1, self.njoints)])


def tree_loads(clm: ClosedLoopModel, q: np.ndarray, v: np.ndarray, a: np.ndarray, *,
               report: Callable[[float], None]) -> TreeLoads:
    """Per sample (rows of q, v, a): ``computeJointJacobians`` and ``rnea`` on the tree model,
    their placements, unit twists, ``tau`` and joint wrenches kept (:class:`TreeLoads`)."""
    model = clm.model
    data = model.createData()
    n, nv, njoints = q.shape[0], model.nv, model.njoints
    rotation = np.zeros((n, njoints, 3, 3))
    rotation[:, 0] = np.eye(3)
    origin, wrench = np.zeros((n, njoints, 3)), np.zeros((n, njoints, 6))
    twist, tau = np.empty((n, 6, nv)), np.empty((n, nv))
    views = _Views(data, njoints)
    moving = njoints - 1
    placements, wrenches = views.placements, views.wrenches
    jacobians, rnea = pin.computeJointJacobians, pin.rnea
    step = max(1, n // 25)
    for k in range(n):
        if k == 1 and not _views_agree(views):  # a binding that copies: read afresh from here on
            placements, wrenches = views.fresh_placements, views.fresh_wrenches
        jacobians(model, data, q[k])
        R, p, twist[k] = placements()
        rotation[k, 1:], origin[k, 1:] = R.reshape(moving, 3, 3), p.reshape(moving, 3)
        tau[k] = rnea(model, data, q[k], v[k], a[k])
        wrench[k, 1:] = wrenches().reshape(moving, 6)
        if (k + 1) % step == 0:
            report((k + 1) / n)
    if n > 1 and placements == views.placements and not _views_agree(views):
        raise RuntimeError("pinocchio_model.joint_loads: the views of pin.Data stopped following it; "
                           "the joint wrenches and placements cannot be trusted")
    return TreeLoads(rotation=rotation, origin=origin, twist=twist, tau=tau, wrench_local=wrench)


def _views_agree(views: _Views) -> bool:
    """Whether the views hold what a fresh read of ``data`` gives (after its last update)."""
    return all(np.array_equal(seen, fresh) for seen, fresh in zip(views.placements(), views.fresh_placements())) and \
        np.array_equal(views.wrenches(), views.fresh_wrenches())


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


__all__ = ["TreeLoads", "tree_loads", "frame_placements"]
