"""Checks of a JointReactions record that need no second solver (docs/joint_reactions.md):
each reaction projected on its joint's motion axis is the joint's generalised force, and the
reactions on each rigid body balance the body's own applied wrench (inertial + gravity +
external). Each solver's tests supply that applied wrench from their own solver."""
from __future__ import annotations

import numpy as np

from pkm_dyn.description import Description
from pkm_dyn.joint_reactions import JointReactions


def axis_projection_errors(description: Description, reactions: JointReactions,
                           actuator_generalized_force: np.ndarray) -> dict[str, np.ndarray]:
    """Per joint, (N,) error of the projection on the motion axis [N or N m]: ``m . s``
    (revolute), ``f . s`` (prismatic) in the child frame, minus the expected generalised force
    (``actuator_generalized_force`` (N, f) for the actuated joints in F_a order, zero for the
    passive ones); for an S joint the largest |moment| about its centre; welds carry no axis."""
    out = {}
    for j, rj in enumerate(reactions.joints):
        wrench = reactions.wrench_child[:, j]
        if rj.kind == "spherical":
            out[rj.name] = np.abs(wrench[:, 3:]).max(axis=1)
            continue
        if rj.kind == "weld":
            continue
        part = wrench[:, 3:] if rj.kind == "revolute" else wrench[:, :3]
        projected = part @ rj.axis_child
        expected = (actuator_generalized_force[:, description.actuated_joints.index(rj.name)]
                    if rj.actuated else np.zeros_like(projected))
        out[rj.name] = projected - expected
    return out


def _about_O(wrench_K: np.ndarray, point_K: np.ndarray) -> np.ndarray:
    f = wrench_K[..., :3]
    return np.concatenate([f, wrench_K[..., 3:] + np.cross(point_K, f)], axis=-1)


def body_balance_residuals(description: Description, reactions: JointReactions,
                           applied_O_K: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per rigid body (named by its moving link, ``Description.body_of``), the (N, 6) sum about
    O in K of: the reactions of the joints whose child side it is, minus those whose parent side
    it is, plus ``applied_O_K[body]`` (inertial + gravity + external wrench about O in K) [N, N m].
    Zero for a body in balance. Bodies with no applied wrench (massless) are included."""
    n = reactions.time_s.shape[0]
    totals: dict[str, np.ndarray] = {}
    for j, rj in enumerate(reactions.joints):
        wrench_O = _about_O(reactions.wrench_K[:, j], reactions.origin_K[:, j])
        child, parent = description.body_of(rj.child_link), description.body_of(rj.parent_link)
        totals[child] = totals.get(child, np.zeros((n, 6))) + wrench_O
        totals[parent] = totals.get(parent, np.zeros((n, 6))) - wrench_O
    totals.pop(description.base_link, None)
    for body, wrench in applied_O_K.items():
        assert body in totals, f"body {body!r} has no joint"
        totals[body] = totals[body] + wrench
    return totals


def scale(reactions: JointReactions) -> float:
    """The largest reaction force magnitude [N] (the round-off scale of the checks)."""
    return float(np.linalg.norm(reactions.wrench_K[..., :3], axis=-1).max())
