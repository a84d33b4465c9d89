"""Frozen records of a mechanism description: the URDF spanning tree plus the sidecar.

Both solvers read these records and nothing else of the input files. Conventions
(``docs/method.md``): SI units; a link's frame is the URDF link frame; a joint's axis is
expressed in its child link's frame; homogeneous transforms are 4x4 ``numpy`` arrays named
``T_<to>_<from>`` or ``placement`` (pose of a child frame in its parent frame).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .arrays import frozen_array
from .loads import NO_LOADS, ExternalLoads, Transmission

JointType = Literal["revolute", "continuous", "prismatic", "fixed"]
ClosureType = Literal["point", "weld"]
VirtualJointType = Literal["revolute", "prismatic"]


@dataclass(frozen=True)
class Inertial:
    """Mass properties of one link, in that link's frame.

    Attributes:
        mass_kg: mass [kg].
        com_m: centre of mass in the link frame [m], shape (3,).
        inertia_com_kg_m2: inertia tensor about the centre of mass, in link-frame axes
            [kg m^2], shape (3, 3) (the URDF ``<inertial>`` rotation already applied).
    """

    mass_kg: float
    com_m: np.ndarray
    inertia_com_kg_m2: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "com_m", frozen_array(self.com_m, (3,)))
        object.__setattr__(self, "inertia_com_kg_m2", frozen_array(self.inertia_com_kg_m2, (3, 3)))

    @property
    def is_massless(self) -> bool:
        return self.mass_kg == 0.0 and not np.any(self.inertia_com_kg_m2)


@dataclass(frozen=True)
class Link:
    """A URDF link. ``inertial`` is None for a link without ``<inertial>`` (massless)."""

    name: str
    inertial: Inertial | None


@dataclass(frozen=True)
class Joint:
    """A URDF joint.

    Attributes:
        origin: pose of the joint frame (= child link frame at zero joint value) in the parent
            link frame, 4x4.
        axis: unit axis in the joint (child) frame; zeros for a fixed joint.
        lower, upper: position limits [rad or m], None when the URDF gives none.
        effort: the URDF ``<limit effort>``, the largest actuator force or torque the joint
            may exert [N or N m]; None when the URDF gives no ``<limit>``.
        velocity: the URDF ``<limit velocity>``, the largest joint speed [m/s or rad/s];
            None when the URDF gives no ``<limit>``.
    """

    name: str
    type: JointType
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", frozen_array(self.origin, (4, 4)))
        object.__setattr__(self, "axis", frozen_array(self.axis, (3,)))

    @property
    def is_moving(self) -> bool:
        return self.type != "fixed"


@dataclass(frozen=True)
class Closure:
    """A loop closure between two frames (links) of the tree.

    ``point``: the origins of the two frames coincide (a spherical joint cut open: 3 rows).
    ``weld``: the two frames coincide (6 rows; the cut joint is kept in the tree).
    ``frame1`` is on the limb side, ``frame2`` on the platform side.
    """

    name: str
    type: ClosureType
    frame1: str
    frame2: str

    @property
    def rows(self) -> int:
        return 3 if self.type == "point" else 6


@dataclass(frozen=True)
class VirtualJoint:
    """A massless, locked 1-DOF joint appended distally to a limb (docs/method.md, Eqs. 1-2).

    Attributes:
        link: link whose frame carries the axis and point (the axis moves with that link).
        axis: unit axis in ``link``'s frame.
        point_m: a point of the axis in ``link``'s frame [m] (ignored for prismatic joints).
    """

    name: str
    type: VirtualJointType
    link: str
    axis: np.ndarray
    point_m: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "axis", frozen_array(self.axis, (3,)))
        object.__setattr__(self, "point_m", frozen_array(self.point_m, (3,)))

    @property
    def unit(self) -> str:
        """Unit of the constraint intensity this joint's lock carries."""
        return "N m" if self.type == "revolute" else "N"


@dataclass(frozen=True)
class Limb:
    """One limb: a serial chain from the base to the platform (docs/method.md, Kinematics).

    Attributes:
        tree_joints: the moving URDF joints on the tree path from the base to ``tip_link``,
            base first.
        tip_link: last link of the tree path (the platform for the limb that carries it in the
            tree, else the link holding the closure's ``frame1``).
        closure: the closure that joins this limb to the platform, None if the tree path reaches
            the platform itself.
        cut_joint_count: joints the cut closure contributes (3 for a point closure, else 0).
        virtual_joints: appended after all real joints, in order.
        bodies: massive links whose inertia this limb carries (each body is owned by one limb).
    """

    name: str
    tree_joints: tuple[str, ...]
    tip_link: str
    closure: str | None
    cut_joint_count: int
    virtual_joints: tuple[VirtualJoint, ...]
    bodies: tuple[str, ...]

    @property
    def joint_count(self) -> int:
        """Real (tree + cut) plus virtual joints; six for every limb of a valid description."""
        return len(self.tree_joints) + self.cut_joint_count + len(self.virtual_joints)


TaskKind = Literal["position", "rotation", "euler"]

#: The Euler / Tait-Bryan sequences of an ``euler`` task coordinate (intrinsic: rotating axes).
TAIT_BRYAN_SEQUENCES = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
PROPER_EULER_SEQUENCES = ("XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ")
EULER_SEQUENCES = TAIT_BRYAN_SEQUENCES + PROPER_EULER_SEQUENCES

#: Smallest accepted ``|cos(angle 1)|`` (Tait-Bryan) or ``|sin(angle 1)|`` (proper Euler) of an
#: ``euler`` task coordinate's sequence at a solved pose. The map from the angle rates to the
#: angular velocity has determinant exactly that value, so the rates (and the task rows of both
#: solvers) grow as its inverse: at 1e-2 (0.57 deg from gimbal lock) a unit angular velocity
#: already needs angle rates of ~100 rad/s, and the two outer angles are nearly one. Both solvers
#: refuse poses closer to the singularity with a ``SingularityError`` naming the sample.
EULER_SINGULARITY_MARGIN = 1e-2

#: Largest accepted rotation angle ``|phi|`` [rad] at a solved pose of a description with a
#: ``rotation`` task coordinate: the rotation vector is a chart of SO(3) up to pi, where it jumps
#: to the antipodal vector; 3.0 rad (172 deg) keeps Newton's iterates clear of the jump.
ROTATION_MAX_ANGLE_RAD = 3.0


@dataclass(frozen=True)
class TaskCoordinate:
    """One task coordinate of the platform frame ``frame`` (docs: README, "Task coordinates").

    Kinds (``kind``), with ``R`` = rotation K <- frame and ``p`` = the frame's origin in K:

    * ``position`` [m]: ``axis_K . p`` (``axis_K`` a unit axis fixed in the base frame K). Its rate
      is ``axis_K . v_p``.
    * ``rotation`` [rad]: ``axis_K . phi``, with ``phi = log(R)`` the rotation vector (axis times
      angle, ``|phi| < pi``) of the frame's orientation relative to K's axes. Because ``R phi =
      phi``, the components of ``phi`` are the same in K and in the frame's own axes: an axis
      "fixed in the base" and one "fixed in the platform" with the same components define the
      same coordinate. The rate is ``axis . J_l(phi)^-1 omega`` (``J_l`` the left Jacobian of
      SO(3), ``omega`` the angular velocity in K), which is exactly ``axis . omega`` whenever
      ``phi`` is parallel to ``axis`` (at the zero orientation and along any rotation about
      ``axis``): no function of R has the rate ``axis . omega`` for every motion, because the
      angular velocity is not the derivative of any coordinates of SO(3). Three of them (axes
      x, y, z) are the exponential coordinates, valid up to ``ROTATION_MAX_ANGLE_RAD``.
    * ``euler`` [rad]: angle ``index`` (0, 1 or 2) of the intrinsic sequence ``sequence`` (e.g.
      ``ZYX``: ``R = Rz(a0) Ry(a1) Rx(a2)``, the URDF's yaw, pitch, roll), with a0, a2 in
      (-pi, pi] and a1 in [-pi/2, pi/2] (Tait-Bryan) or [0, pi] (proper Euler, e.g. ``ZXZ``).
      Singular where ``cos a1 = 0`` (Tait-Bryan) or ``sin a1 = 0`` (proper Euler): poses within
      ``EULER_SINGULARITY_MARGIN`` are refused. ``axis_K`` is unused (zero).
    """

    name: str
    frame: str
    axis_K: np.ndarray
    kind: TaskKind = "position"
    sequence: str = ""
    index: int = -1

    def __post_init__(self) -> None:
        object.__setattr__(self, "axis_K", frozen_array(self.axis_K, (3,)))
        if self.kind == "euler" and (self.sequence not in EULER_SEQUENCES or self.index not in (0, 1, 2)):
            raise ValueError(f"euler task coordinate needs a sequence in {EULER_SEQUENCES} and index 0-2")

    @property
    def unit(self) -> str:
        """Unit of the coordinate: ``m`` for a position, ``rad`` for an angle."""
        return "m" if self.kind == "position" else "rad"

    @property
    def periodic(self) -> bool:
        """The coordinate is an angle defined modulo 2 pi (the outer angles of an Euler sequence):
        residuals of it are wrapped into (-pi, pi]."""
        return self.kind == "euler" and self.index != 1


@dataclass(frozen=True)
class Description:
    """A complete mechanism description: URDF tree plus sidecar.

    Attributes:
        name: human-readable mechanism name.
        urdf_path, sidecar_path: the files it came from (``urdf_path`` may be a xacro file).
        urdf_text: the URDF XML that was read (a xacro file's compiled output): both solvers'
            models are built from this text, never by re-reading ``urdf_path``.
        base_link: root link of the URDF tree (fixed to the ground, frame K).
        links, joints: every URDF link and joint by name; ``joint_order`` lists the moving joints
            depth-first from the base (the order of ``home`` vectors; not Pinocchio's order,
            look everything up by name).
        platform_link: the moving platform; ``reference_frame`` is the frame whose origin is A.
        actuated_joints: the f actuated tree joints, in the order of F_a.
        armature: reflected rotor / lead-screw inertia per actuated joint [kg or kg m^2].
        closures: loop closures by name.
        limbs: the limbs, in the order of the sidecar.
        task_coordinates: the f task coordinates.
        gravity_m_s2: gravity acceleration in K [m/s^2].
        home: an assembled configuration, joint name -> position [rad or m].
        s_joint_bodies: links that model S-joint internals (neglected under the paper's
            simplifications).
        trajectory: the sidecar's ``trajectory`` mapping (see :mod:`pkm_dyn.trajectory`).
        notes: free-text assumptions the description states.
        loads: external loads (payload, process wrench; :mod:`.loads`), taken by both solvers.
        transmission: actuated joint -> its lead screw or gear and rotor (the loads report).
        labels: actuated or virtual joint name -> a readable name for figures and tables (the
            sidecar's optional ``label:``, e.g. "limb 1 actuator"); see :meth:`label`.
    """

    name: str
    urdf_path: str
    sidecar_path: str
    base_link: str
    links: dict[str, Link]
    joints: dict[str, Joint]
    joint_order: tuple[str, ...]
    platform_link: str
    reference_frame: str
    actuated_joints: tuple[str, ...]
    armature: dict[str, float]
    closures: dict[str, Closure]
    limbs: tuple[Limb, ...]
    task_coordinates: tuple[TaskCoordinate, ...]
    gravity_m_s2: np.ndarray
    home: dict[str, float]
    s_joint_bodies: tuple[str, ...] = ()
    trajectory: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    loads: ExternalLoads = NO_LOADS
    transmission: dict[str, Transmission] = field(default_factory=dict)
    urdf_text: str = field(default="", repr=False)
    labels: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "gravity_m_s2", frozen_array(self.gravity_m_s2, (3,)))

    def label(self, joint: str) -> str:
        """The readable name of an actuated or virtual joint: its sidecar ``label``, else its name."""
        return self.labels.get(joint, joint)

    # ---- derived, cheap queries -------------------------------------------------------------
    @property
    def dof(self) -> int:
        """f: the number of actuated joints (= task coordinates)."""
        return len(self.actuated_joints)

    @property
    def virtual_joints(self) -> tuple[tuple[str, VirtualJoint], ...]:
        """(limb name, virtual joint) for every virtual joint, in the order of F_c."""
        return tuple((limb.name, vj) for limb in self.limbs for vj in limb.virtual_joints)

    @property
    def actuator_units(self) -> tuple[str, ...]:
        """Unit of each F_a entry: N for a prismatic actuator, N m for a revolute one."""
        return tuple("N" if self.joints[j].type == "prismatic" else "N m" for j in self.actuated_joints)

    @property
    def constraint_units(self) -> tuple[str, ...]:
        return tuple(vj.unit for _, vj in self.virtual_joints)

    def parent_joint_of(self, link: str) -> Joint | None:
        """The joint whose child is ``link`` (None for the base)."""
        for joint in self.joints.values():
            if joint.child == link:
                return joint
        return None

    def limb_of_joint(self, joint: str) -> Limb:
        """The unique limb whose chain contains ``joint`` (actuated joints have exactly one)."""
        owners = [limb for limb in self.limbs if joint in limb.tree_joints]
        if len(owners) != 1:
            raise KeyError(f"joint {joint!r} is on {len(owners)} limbs' chains, not exactly one")
        return owners[0]

    def home_vector(self) -> np.ndarray:
        """Home positions in ``joint_order``."""
        return np.array([self.home[j] for j in self.joint_order], dtype=float)

    def massive_links(self) -> tuple[str, ...]:
        return tuple(
            name for name, link in self.links.items() if link.inertial is not None and not link.inertial.is_massless
        )

    def total_moving_mass_kg(self) -> float:
        return float(
            sum(
                link.inertial.mass_kg
                for name, link in self.links.items()
                if link.inertial is not None and self.body_of(name) != self.base_link
            )
        )

    def body_of(self, link: str) -> str:
        """The nearest ancestor of ``link`` (itself included) attached by a moving joint, or the
        base link: the rigid body that ``link`` is a frame of (Pinocchio merges fixed links)."""
        current = link
        while current != self.base_link:
            joint = self.parent_joint_of(current)
            assert joint is not None
            if joint.is_moving:
                return current
            current = joint.parent
        return self.base_link
