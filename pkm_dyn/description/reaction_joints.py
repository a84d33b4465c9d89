"""The real joints whose reactions both solvers report (``docs/joint_reactions.md``).

Naming only, no kinematics: for each limb in the sidecar's order, its moving tree joints (a
joint on several limbs' chains is listed once, with every limb that passes through it), then
its closure (a cut S joint for a ``point`` closure, the weld for a ``weld`` closure). The
*parent side* of a tree joint is its URDF parent link, the *child side* its URDF child link (the
child link frame sits at the joint's origin); for a closure the parent side is ``frame1`` (the
limb) and the child side ``frame2`` (the platform), whose origin is the joint's origin.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .model import Description

ReactionKind = Literal["revolute", "prismatic", "spherical", "weld"]


@dataclass(frozen=True)
class ReactionJoint:
    """One real joint of the mechanism.

    Attributes:
        name: URDF joint name, or the closure's name.
        kind: ``revolute`` (URDF revolute or continuous), ``prismatic``, ``spherical`` (a cut S
            joint: a point closure) or ``weld``.
        parent_link, child_link: the two sides (``child_link``'s frame is the "child frame").
        limbs: the limbs whose chains pass through the joint.
        actuated: the joint is actuated (its generalised force is an F_a entry).
        axis_child: unit motion axis in the child frame (zeros for spherical and weld joints).
    """

    name: str
    kind: ReactionKind
    parent_link: str
    child_link: str
    limbs: tuple[str, ...]
    actuated: bool
    axis_child: np.ndarray

    @property
    def is_closure(self) -> bool:
        return self.kind in ("spherical", "weld")


def reaction_joints(description: Description) -> tuple[ReactionJoint, ...]:
    """Every real joint of every limb, in the order described in the module docstring."""
    out: list[ReactionJoint] = []
    listed: set[str] = set()
    for limb in description.limbs:
        for name in limb.tree_joints:
            if name in listed:
                continue
            listed.add(name)
            joint = description.joints[name]
            limbs = tuple(other.name for other in description.limbs if name in other.tree_joints)
            kind: ReactionKind = "prismatic" if joint.type == "prismatic" else "revolute"
            out.append(ReactionJoint(name=name, kind=kind, parent_link=joint.parent, child_link=joint.child,
                                     limbs=limbs, actuated=name in description.actuated_joints,
                                     axis_child=np.array(joint.axis, dtype=float)))
        if limb.closure is not None:
            closure = description.closures[limb.closure]
            out.append(ReactionJoint(name=closure.name, kind="spherical" if closure.type == "point" else "weld",
                                     parent_link=closure.frame1, child_link=closure.frame2, limbs=(limb.name,),
                                     actuated=False, axis_child=np.zeros(3)))
    return tuple(out)


__all__ = ["ReactionJoint", "ReactionKind", "reaction_joints"]
