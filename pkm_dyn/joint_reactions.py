"""The joint-reaction record both solvers return (``docs/joint_reactions.md``).

Only a container: the wrench that the parent side of each real joint applies on its child
side through the joint (actuator force included), force [N] and moment [N m] about the joint's
origin, with components in K and in the child link's frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .description.reaction_joints import ReactionJoint


@dataclass(frozen=True)
class JointReactions:
    """Joint reactions along a trajectory (N samples, J joints).

    Attributes:
        solver: ``screw`` or ``pinocchio``.
        time_s: sample times (N,) [s].
        joints: the joints, as :func:`~pkm_dyn.description.reaction_joints.reaction_joints` lists them.
        wrench_K: (f; m) about the joint origin, components in K, (N, J, 6) [N, N m].
        wrench_child: the same wrench, components in the child link frame, (N, J, 6) [N, N m].
        origin_K: the joint origins in K (N, J, 3) [m].
        R_K_child: rotation K <- child link frame (N, J, 3, 3).
        indeterminate: names of the joints whose reaction depends on the modelling choice of a
            redundant (statically indeterminate) closure; empty when every reaction is unique.
        indeterminate_constraints: F_c components that depend on that choice (as found by this
            solver).
    """

    solver: str
    time_s: np.ndarray
    joints: tuple[ReactionJoint, ...]
    wrench_K: np.ndarray
    wrench_child: np.ndarray
    origin_K: np.ndarray
    R_K_child: np.ndarray
    indeterminate: tuple[str, ...] = ()
    indeterminate_constraints: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n, j = self.time_s.shape[0], len(self.joints)
        for name, shape in (("wrench_K", (n, j, 6)), ("wrench_child", (n, j, 6)), ("origin_K", (n, j, 3)),
                            ("R_K_child", (n, j, 3, 3))):
            if getattr(self, name).shape != shape:
                raise ValueError(f"JointReactions.{name} has shape {getattr(self, name).shape}, expected {shape}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(joint.name for joint in self.joints)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def columns(self) -> dict[str, np.ndarray]:
        """CSV columns (units in the names): every joint's six components in K, then in its child frame."""
        cols: dict[str, np.ndarray] = {}
        labels = ("fx [N]", "fy [N]", "fz [N]", "mx [N m]", "my [N m]", "mz [N m]")
        for frame, values in (("K", self.wrench_K), ("child", self.wrench_child)):
            for j, joint in enumerate(self.joints):
                for k, label in enumerate(labels):
                    cols[f"{self.solver} {joint.name} {frame} {label}"] = values[:, j, k]
        return cols

    def npz_arrays(self) -> dict[str, np.ndarray]:
        """The loads for an NPZ record (what :meth:`columns` holds), keys prefixed by the solver
        (``pinocchio_wrench_K`` ...): the wrenches in K and in the child frames (N, J, 6)
        [N, N m], the joints' names, kinds, parent and child links, and the indeterminate joints
        and F_c components. The joint origins and rotations, kinematics rather than loads, are
        left out: they would double the file."""
        p = f"{self.solver}_"
        return {
            f"{p}wrench_K": self.wrench_K, f"{p}wrench_child": self.wrench_child,
            f"{p}joint_names": np.array(self.names, dtype=str),
            f"{p}joint_kinds": np.array([j.kind for j in self.joints], dtype=str),
            f"{p}parent_links": np.array([j.parent_link for j in self.joints], dtype=str),
            f"{p}child_links": np.array([j.child_link for j in self.joints], dtype=str),
            f"{p}indeterminate": np.array(self.indeterminate, dtype=str),
            f"{p}indeterminate_constraints": np.array(self.indeterminate_constraints, dtype=str),
        }


__all__ = ["JointReactions"]
