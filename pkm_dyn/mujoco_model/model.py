r"""The MuJoCo model of a description: MuJoCo's own URDF parser plus ``MjSpec`` closures.

The description's URDF is read by MuJoCo's URDF parser (not by pkm-dyn's loader), from a copy
held in memory of the text the loader read (a xacro file's compiled output): the user's file is
never edited. The copy differs from the file in three ways:

* a ``<mujoco><compiler .../></mujoco>`` block is put first inside ``<robot>`` (any ``<mujoco>``
  block the file has is dropped from the copy): ``fusestatic="false"`` (every URDF link stays a
  body, fixed links included), ``inertiafromgeom="false"`` and ``balanceinertia="false"`` (the
  ``<inertial>`` elements are the mass properties, unchanged), ``discardvisual="true"``,
  ``strippath="false"``, ``angle="radian"``;
* ``<visual>`` and ``<collision>`` elements are removed: geometry has no part in the rigid-body
  dynamics (inertia does not come from it, contacts are disabled), and mesh files it names
  need not be found;
* nothing else: origins, axes, limits and inertials reach MuJoCo as written.

Then, through ``MjSpec`` (MuJoCo's model-editing API):

* **mass floor**: MuJoCo refuses a moving body (a body with a joint) whose mass or inertia is
  below ``mjMINVAL`` (1e-15); the description has such links (U-joint crosses, massless limb
  bases). Those bodies get :data:`MASS_FLOOR_KG` at their frame origin with the isotropic
  :data:`INERTIA_FLOOR_KG_M2`. Fixed (jointless) massless links keep zero mass (MuJoCo accepts
  them). The floor's effect on F_a and F_c is linear in it; measured on the shipped
  descriptions it is largest on the spherical 3-RRR (light links, forces of ~0.04-4 N, eight
  floored bodies): 1.1e-11 of the F_a peak and 5.1e-11 of an F_c peak, two decades inside the
  exact level's 1e-8 (the 3-RPS: 1.7e-12; the TriMule: below 1e-12). tests/test_mujoco_model.py solves every description with the floor and with
  half of it;
* a site at the origin of every frame the sidecar names (closure frames, task frames, the
  reference frame A, virtual-joint links, the platform), ``pkm_<link>``: the sites carry the
  closure anchors and the Jacobians, whatever MuJoCo does with the bodies of fixed links;
* every closure becomes an equality constraint between two sites: ``connect`` for a ``point``
  closure, ``weld`` for a ``weld`` closure; site 1 is on the platform side (frame2), site 2 on
  the limb side (frame1), so that MuJoCo's constraint force is the force the limb applies on the
  platform (MuJoCo applies ``+efc_force`` on object 1);
* a sidecar **payload** becomes a jointless child body ``pkm_payload`` of its frame's body, with
  the payload's mass, centre of mass and inertia (MuJoCo's own inertial machinery carries it);
  the **process wrench** is applied by :mod:`.dynamics` at a site on its tool frame;
* every actuated joint gets a ``motor`` actuator (gear 1, unlimited control): ``ctrl`` is F_a
  [N or N m];
* options: gravity from the sidecar; contacts, joint-limit and friction-loss constraints
  disabled (no limit or contact rows appear; the trajectory's joint limits are checked by the
  other two engines); dense constraint Jacobians; armature from the sidecar on the actuated
  joints.

What MuJoCo's URDF parser does differently from a plain reading of the URDF (and how it is
undone here, so that all three engines see the same mechanism):

* the parser can give a root link with nonzero mass a free joint (a floating robot; its source
  does so unless the URDF is read as a static body, which ``MjSpec.from_string`` of mujoco 4.0.1
  does): the base of a description is fixed to the ground, so any free joint is deleted;
* ``<dynamics damping friction>`` become joint damping and friction loss, and ``<limit
  effort>`` a joint actuator-force clamp (``actfrcrange``): the description (and the other two
  engines) ignore them, so they are zeroed / unclamped here;
* a full ``<inertia>`` tensor is diagonalised (principal moments ``body_inertia`` in the
  rotated frame ``body_iquat``); :func:`inertia_mismatches` checks that the rotated tensor is
  the description's to round-off;
* an ``<inertial>`` whose six inertia entries are all zero is "undefined" inertia, and a link
  without ``<inertial>`` is massless; both get the floor above when they move;
* ``mimic`` joints and ``<transmission>`` are ignored (they are no part of a description);
  ``continuous`` joints become unlimited hinges (one ``qpos``, not Pinocchio's (cos, sin)).

Conventions: MuJoCo's world frame is the base frame K (the root link sits at the world origin);
SI units; ``qpos``/``qvel`` of a hinge [rad, rad/s], of a slide [m, m/s].
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from ..description import Description
from ..errors import DescriptionError

#: Mass given to a massless moving link [kg] (MuJoCo needs > 1e-15, its inertia floor 1e-14 kg
#: m^2 too). 1e-12 kg: its inertial force, ~1e-12 kg x (9.81 + ~10 m/s^2) ~ 2e-11 N, is ~5e-11
#: of the smallest shipped constraint-force peak (0.04 N, the spherical 3-RRR; 1e-10 kg put that
#: channel at 3e-8, past the exact level's 1e-8), measured at most 5.1e-11 of a channel's peak.
#: Large enough that MuJoCo's mass matrix stays positive definite.
MASS_FLOOR_KG = 1e-12
#: Radius of gyration of the floor [m]: its principal moments are ``mass x (0.1 m)^2``.
FLOOR_RADIUS_M = 0.1
#: Principal moments given to a massless moving link [kg m^2] (1e-14 for the shipped floor).
INERTIA_FLOOR_KG_M2 = MASS_FLOOR_KG * FLOOR_RADIUS_M**2

#: The compiler block injected into the in-memory copy of the URDF.
COMPILER_ATTRIBUTES = {
    "fusestatic": "false", "inertiafromgeom": "false", "balanceinertia": "false",
    "discardvisual": "true", "strippath": "false", "angle": "radian",
}

#: Default soft-constraint parameters of the equality constraints (MuJoCo's own defaults):
#: ``solref = (timeconst [s], dampratio [-])``, ``solimp = (dmin, dmax, width [m], midpoint,
#: power)``. They matter only to MuJoCo's native (soft) answer and to its forward replay; the
#: exact inverse dynamics ignores them.
SOLREF = (0.02, 1.0)
SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)

SITE_PREFIX = "pkm_"
PAYLOAD_BODY = "pkm_payload"


@dataclass(frozen=True, eq=False)
class MujocoClosure:
    """One closure as MuJoCo sees it.

    Attributes:
        name: the sidecar's closure name (also the equality constraint's name).
        type: ``point`` (connect, 3 rows) or ``weld`` (6 rows).
        site_platform, site_limb: MuJoCo site ids of frame2 (platform side) and frame1 (limb).
        body_platform, body_limb: their bodies.
        rows: the closure's rows in the stacked closure Jacobian / lambda (force [N] on the
            platform in K axes; for a weld then the moment [N m] in K axes).
    """

    name: str
    type: str
    site_platform: int
    site_limb: int
    body_platform: int
    body_limb: int
    rows: slice


@dataclass(frozen=True, eq=False)
class MujocoVirtualJoint:
    """One virtual joint (one F_c entry): axis and point in the frame of a site's link."""

    name: str
    type: str
    site: int
    axis: np.ndarray
    point_m: np.ndarray
    closure_index: int | None  # None: its limb reaches the platform through the tree


@dataclass(frozen=True, eq=False)
class MujocoModel:
    """A description compiled by MuJoCo.

    Attributes:
        description: the description it was built from.
        spec: the ``MjSpec`` (URDF parsed, closures, sites and actuators added).
        model: the compiled ``MjModel``.
        joint_qpos, joint_dof: description joint name -> qpos / dof index.
        actuated_dof: dof indices of the actuated joints, in F_a order.
        selection: S, shape (nv, f).
        closures: one :class:`MujocoClosure` per sidecar closure; ``closure_rows`` = m.
        task_sites, task_axes_K: site of each task coordinate and its axis in K, shape (f, 3).
        reference_site: the site at A; ``platform_body``: the body attached by the platform's
            moving joint (its subtree is the platform assembly, the payload included).
        process_site: the site at the process wrench's tool frame (None without one).
        virtual_joints: one :class:`MujocoVirtualJoint` per F_c entry.
        floored_bodies: links that received the mass floor.
        use_armature: whether the sidecar's armature was applied.
    """

    description: Description
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    joint_qpos: dict[str, int]
    joint_dof: dict[str, int]
    actuated_dof: np.ndarray
    selection: np.ndarray
    closures: tuple[MujocoClosure, ...]
    closure_rows: int
    task_sites: tuple[int, ...]
    task_axes_K: np.ndarray
    reference_site: int
    platform_body: int
    process_site: int | None
    virtual_joints: tuple[MujocoVirtualJoint, ...]
    floored_bodies: tuple[str, ...]
    use_armature: bool
    mass_floor_kg: float

    @property
    def nv(self) -> int:
        return int(self.model.nv)

    @property
    def dof(self) -> int:
        return int(self.actuated_dof.shape[0])

    def qpos_from_positions(self, positions: dict[str, float]) -> np.ndarray:
        """qpos from joint name -> position [rad or m] (every moving joint)."""
        q = np.array(self.model.qpos0, dtype=float)
        for name, index in self.joint_qpos.items():
            q[index] = float(positions[name])
        return q

    def site_name(self, site: int) -> str:
        return str(mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_SITE, site))


def urdf_for_mujoco(description: Description) -> str:
    """The in-memory URDF text MuJoCo parses: the file's, with the compiler block first and no
    ``<visual>``/``<collision>``/``<mujoco>`` elements (see the module docstring)."""
    try:
        # the text the description's reader parsed (a xacro file's compiled output), as the
        # Pinocchio model does: never a file re-read after loading
        if description.urdf_text:
            root = ET.fromstring(description.urdf_text)
        else:
            root = ET.parse(description.urdf_path).getroot()
    except (OSError, ET.ParseError, ValueError) as err:
        raise DescriptionError(description.urdf_path, f"MuJoCo's copy of the URDF cannot be read: {err}") from err
    for old in root.findall("mujoco"):
        root.remove(old)
    for link in root.findall("link"):
        for child in [c for c in link if c.tag in ("visual", "collision")]:
            link.remove(child)
    block = ET.Element("mujoco")
    ET.SubElement(block, "compiler", COMPILER_ATTRIBUTES)
    root.insert(0, block)
    return ET.tostring(root, encoding="unicode")


def build_mujoco_model(description: Description, *, use_armature: bool = True,
                       mass_floor_kg: float = MASS_FLOOR_KG, solref: tuple[float, float] = SOLREF,
                       solimp: tuple[float, ...] = SOLIMP) -> MujocoModel:
    """Compile ``description`` with MuJoCo (see the module docstring for every setting).

    ``mass_floor_kg``: the mass given to massless moving links (principal moments
    ``mass_floor_kg * FLOOR_RADIUS_M**2``).

    Raises :class:`DescriptionError` when MuJoCo cannot parse or compile the URDF, when its
    bodies and joints differ from the description's links and moving joints, or when the masses,
    centres of mass or inertias it read differ from the description's
    (:func:`inertia_mismatches`).
    """
    text = urdf_for_mujoco(description)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as err:
        raise DescriptionError(description.urdf_path, f"MuJoCo's URDF parser rejects this URDF: {err}") from err
    src = description.urdf_path
    # the parser's floating base (a root link with mass) is not the description's fixed base
    for joint in list(spec.joints):
        if joint.type == mujoco.mjtJoint.mjJNT_FREE:
            spec.delete(joint)
    moving = set(description.joint_order)
    names = {joint.name for joint in spec.joints}
    if names != moving:
        raise DescriptionError(src, f"MuJoCo's joints {sorted(names)} differ from the description's moving joints {sorted(moving)}")
    for joint in spec.joints:
        if joint.type not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise DescriptionError(src, f"joint {joint.name!r} is not a 1-DOF joint in MuJoCo")
        joint.damping = np.zeros_like(np.asarray(joint.damping, dtype=float))  # (polynomial) damping
        joint.frictionloss = 0.0
        joint.stiffness = np.zeros_like(np.asarray(joint.stiffness, dtype=float))
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.armature = float(description.armature.get(joint.name, 0.0)) if use_armature else 0.0
    bodies = {body.name: body for body in spec.bodies}
    missing = sorted(set(description.links) - set(bodies))
    if missing:
        raise DescriptionError(src, f"MuJoCo's model has no body for link(s) {missing}")
    # mass floor on massless moving links
    floored = []
    inertia_floor = mass_floor_kg * FLOOR_RADIUS_M**2
    for name, link in description.links.items():
        body = bodies[name]
        has_joint = any(j.child == name and j.is_moving for j in description.joints.values())
        if has_joint and (link.inertial is None or link.inertial.is_massless):
            body.explicitinertial = True
            body.mass = mass_floor_kg
            body.ipos = np.zeros(3)
            body.iquat = np.array([1.0, 0.0, 0.0, 0.0])
            body.inertia = np.full(3, inertia_floor)
            body.fullinertia = np.full(6, np.nan)  # the diagonal inertia above is the one used
            floored.append(name)
    # sites at the frames the sidecar names
    frames = {description.platform_link, description.reference_frame}
    frames |= {c.frame1 for c in description.closures.values()} | {c.frame2 for c in description.closures.values()}
    frames |= {t.frame for t in description.task_coordinates}
    frames |= {vj.link for _, vj in description.virtual_joints}
    loads = description.loads
    if loads.process_wrench is not None:
        frames.add(loads.process_wrench.frame)
    if loads.payload is not None:
        payload = loads.payload
        body = bodies[payload.frame].add_body(name=PAYLOAD_BODY, pos=np.zeros(3), quat=np.array([1.0, 0.0, 0.0, 0.0]))
        I = np.asarray(payload.inertia_com_kg_m2, dtype=float)
        body.explicitinertial = True
        body.mass = float(payload.mass_kg)
        body.ipos = np.array(payload.com_m, dtype=float)
        body.fullinertia = np.array([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
    for frame in sorted(frames):
        bodies[frame].add_site(name=SITE_PREFIX + frame, pos=np.zeros(3), quat=np.array([1.0, 0.0, 0.0, 0.0]))
    for closure in description.closures.values():
        eq = spec.add_equality()
        eq.name = closure.name
        eq.type = mujoco.mjtEq.mjEQ_CONNECT if closure.type == "point" else mujoco.mjtEq.mjEQ_WELD
        eq.objtype = mujoco.mjtObj.mjOBJ_SITE
        eq.name1 = SITE_PREFIX + closure.frame2
        eq.name2 = SITE_PREFIX + closure.frame1
        eq.solref = np.array(solref, dtype=float)
        eq.solimp = np.array(solimp, dtype=float)
        if closure.type == "weld":
            data = np.array(eq.data, dtype=float)
            data[:] = 0.0
            data[10] = 1.0  # torquescale: moment rows weigh like force rows
            eq.data = data
    for name in description.actuated_joints:
        actuator = spec.add_actuator()
        actuator.name = name
        actuator.target = name
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.set_to_motor()
        actuator.gear = np.array([1.0, 0, 0, 0, 0, 0])
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    spec.option.gravity = np.array(description.gravity_m_s2, dtype=float)
    spec.option.disableflags = int(spec.option.disableflags | mujoco.mjtDisableBit.mjDSBL_CONTACT
                                   | mujoco.mjtDisableBit.mjDSBL_LIMIT | mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS)
    spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    try:
        model = spec.compile()
    except ValueError as err:
        raise DescriptionError(src, f"MuJoCo cannot compile this description: {err}") from err

    def site(link: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, SITE_PREFIX + link))

    def body(link: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link))

    joint_qpos, joint_dof = {}, {}
    for name in description.joint_order:
        jid = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name))
        joint_qpos[name] = int(model.jnt_qposadr[jid])
        joint_dof[name] = int(model.jnt_dofadr[jid])
    actuated = np.array([joint_dof[name] for name in description.actuated_joints], dtype=int)
    selection = np.zeros((model.nv, actuated.shape[0]))
    selection[actuated, np.arange(actuated.shape[0])] = 1.0
    closures, row = [], 0
    for closure in description.closures.values():
        rows = 3 if closure.type == "point" else 6
        closures.append(MujocoClosure(
            name=closure.name, type=closure.type, site_platform=site(closure.frame2), site_limb=site(closure.frame1),
            body_platform=body(closure.frame2), body_limb=body(closure.frame1), rows=slice(row, row + rows)))
        row += rows
    closure_index = {c.name: k for k, c in enumerate(closures)}
    virtual = tuple(
        MujocoVirtualJoint(name=vj.name, type=vj.type, site=site(vj.link), axis=np.array(vj.axis, dtype=float),
                           point_m=np.array(vj.point_m, dtype=float),
                           closure_index=None if limb.closure is None else closure_index[limb.closure])
        for limb in description.limbs for vj in limb.virtual_joints)
    mm = MujocoModel(
        description=description, spec=spec, model=model, joint_qpos=joint_qpos, joint_dof=joint_dof,
        actuated_dof=actuated, selection=selection, closures=tuple(closures), closure_rows=row,
        task_sites=tuple(site(t.frame) for t in description.task_coordinates),
        task_axes_K=np.array([t.axis_K for t in description.task_coordinates], dtype=float).reshape(-1, 3),
        reference_site=site(description.reference_frame),
        platform_body=body(description.body_of(description.platform_link)),
        process_site=None if loads.process_wrench is None else site(loads.process_wrench.frame),
        virtual_joints=virtual, floored_bodies=tuple(floored), use_armature=use_armature,
        mass_floor_kg=float(mass_floor_kg),
    )
    mismatches = inertia_mismatches(mm)
    if mismatches:
        raise DescriptionError(src, f"MuJoCo reads mass properties different from the description's: {mismatches[0]}"
                               + (f" (and {len(mismatches) - 1} more)" if len(mismatches) > 1 else ""))
    return mm


def body_inertia_tensor(model: mujoco.MjModel, body: int) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass [kg], centre of mass in the body frame [m], inertia about it in body-frame axes
    [kg m^2]) of a MuJoCo body, rebuilt from ``body_inertia`` and ``body_iquat``."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, model.body_iquat[body])
    R = R.reshape(3, 3)
    return float(model.body_mass[body]), np.array(model.body_ipos[body]), R @ np.diag(model.body_inertia[body]) @ R.T


def inertia_mismatches(mm: MujocoModel, rtol: float = 1e-12) -> list[str]:
    """Links whose MuJoCo mass, centre of mass or inertia differs from the description's.

    A massive link must match to ``rtol`` relative (of its mass; of its largest principal moment
    for the inertia; of 1 m for the centre of mass): MuJoCo stores the principal moments and
    axes of the URDF tensor, so the rebuilt tensor carries the round-off of a 3x3 symmetric
    eigen-decomposition (~1e-15 relative). A massless link must have zero mass, or exactly the
    floor when it moves. Returns one line per mismatch (empty: all equal).
    """
    lines = []
    model = mm.model
    payload = mm.description.loads.payload
    if payload is not None:
        bid = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PAYLOAD_BODY))
        mass, com, inertia = body_inertia_tensor(model, bid)
        scale = max(float(np.max(np.abs(np.linalg.eigvalsh(payload.inertia_com_kg_m2)))), 1e-300)
        if (abs(mass - payload.mass_kg) > rtol * payload.mass_kg or np.max(np.abs(com - payload.com_m)) > rtol
                or np.max(np.abs(inertia - payload.inertia_com_kg_m2)) > rtol * scale):
            lines.append(f"payload on {payload.frame}: MuJoCo's mass properties differ from the sidecar's")
    for name, link in mm.description.links.items():
        bid = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))
        mass, com, inertia = body_inertia_tensor(model, bid)
        if link.inertial is None or link.inertial.is_massless:
            expected = mm.mass_floor_kg if name in mm.floored_bodies else 0.0
            if mass != expected:
                lines.append(f"{name}: MuJoCo mass {mass!r} kg, expected {expected!r} kg (massless link)")
            continue
        ref = link.inertial
        scale = max(float(np.max(np.abs(np.linalg.eigvalsh(ref.inertia_com_kg_m2)))), 1e-300)
        if abs(mass - ref.mass_kg) > rtol * ref.mass_kg:
            lines.append(f"{name}: MuJoCo mass {mass!r} kg, description {ref.mass_kg!r} kg")
        if np.max(np.abs(com - ref.com_m)) > rtol:
            lines.append(f"{name}: MuJoCo centre of mass {com}, description {ref.com_m} [m]")
        if np.max(np.abs(inertia - ref.inertia_com_kg_m2)) > rtol * scale:
            lines.append(f"{name}: MuJoCo inertia differs from the description's by "
                         f"{np.max(np.abs(inertia - ref.inertia_com_kg_m2)):.3e} kg m^2")
    return lines


__all__ = [
    "MASS_FLOOR_KG", "INERTIA_FLOOR_KG_M2", "COMPILER_ATTRIBUTES", "SOLREF", "SOLIMP", "MujocoModel", "MujocoClosure",
    "MujocoVirtualJoint", "build_mujoco_model", "urdf_for_mujoco", "body_inertia_tensor", "inertia_mismatches",
]
