r"""A spherical 3-RRR parallel manipulator in the style of the Agile Eye (f = 3, pure rotation)
as data: geometry, inertias, and the generator of ``urdf/spherical_3rrr/*`` (parameters, the
deviation from the real mechanism and what F_c means in ``urdf/spherical_3rrr/README.md``).

Every revolute axis passes through the centre O. Limb i: the actuated base revolute about
``u_i``, the proximal arc to the intermediate revolute about ``w_i``, the distal arc to the
platform revolute about ``v_i``. As in the Agile Eye both arcs span 90 deg and, at the reference
pose (every joint at zero), ``u_i``, ``w_i``, ``v_i`` are the axes ``e_i``, ``e_{i+1}``,
``e_{i+2}`` of an "eye frame" E whose diagonal (1, 1, 1) points down along -z of K: the three
actuator axes are mutually orthogonal, and so are the platform axes (an isotropic pose).

Frame K: origin at O, z up (gravity -z). The platform frame has its origin at O and, at the
reference pose, K's axes; its task coordinates are the ZYX (yaw, pitch, roll) angles of the
platform relative to K.

Limb 1 carries the platform in the tree (R-R-R) and is completed by three virtual prismatic joints
along K's x, y, z: its constraint wrenches are the forces through O that hold the centre, F_c.
The real mechanism is overconstrained (each limb holds the centre: nine forces of rank three);
in this description limbs 2 and 3 end in an idle translational float (three prismatic joints,
zero along every motion of the real mechanism) and are welded to the platform, so that they hold
nothing but their actuation couple and the loads are statically determinate.
"""
from __future__ import annotations

import math

import numpy as np

from ..description.schema import SCHEMA_MODELINE
from .urdf_writer import (
    BodyInertia, ClosureSpec, OrientationSpec, Part, UrdfWriter, assemble, box_inertia, combine, generator_main,
    home_yaml, make_body, notes_yaml, start_of_trajectory, trajectory_yaml, tube_inertia, yaml_list,
)

MODULE = "pkm_dyn.mechanisms.spherical_3rrr"
FOLDER = "urdf/spherical_3rrr"
STEM = "spherical_3rrr"
LIMBS = (1, 2, 3)

# ---- geometry and masses (README: assumptions of the Agile Eye size class) --------------------------
PROXIMAL_RADIUS_M = 0.12  # radius of the proximal arcs' centre line about O
DISTAL_RADIUS_M = 0.09  # distal arcs run inside the proximal ones
TUBE_RADIUS_M = 0.012  # outer radius of the arcs' tubular section
PROXIMAL_MASS_KG = 0.30  # arc 0.20 kg + bearing housing of the intermediate joint 0.10 kg
DISTAL_MASS_KG = 0.22  # arc 0.14 kg + bearing housing of the platform joint 0.08 kg
PLATFORM_MASS_KG = 0.45  # camera and mount
PLATFORM_BOX_M = (0.07, 0.06, 0.05)
PLATFORM_COM_M = (0.0, 0.0, 0.015)  # the camera's centre of mass a little above O
FLOAT_LIMIT_M = 0.01  # travel of the idle translational floats of limbs 2, 3
GRAVITY_M_S2 = (0.0, 0.0, -9.81)
ARC_SEGMENTS = 24

TRAJECTORY = {
    "type": "lissajous",
    "center": [0.0, 0.0, 0.0],
    "amplitude": [0.45, 0.35, 0.35],
    "multiplier": [1.0, 1.0, 2.0],
    "phase_rad": [0.0, math.pi / 2.0, 0.0],
    "duration_s": 1.5,
    "samples": 1001,
}


def eye_frame() -> np.ndarray:
    """Rotation K <- E: the columns are the actuator axes u_1, u_2, u_3 in K (orthonormal,
    right-handed, each 54.7 deg from -z, 120 deg apart in azimuth)."""
    c, s = 1.0 / math.sqrt(3.0), math.sqrt(2.0 / 3.0)
    columns = [np.array([s * math.cos(g), s * math.sin(g), -c]) for g in (math.radians(90 + 120 * k) for k in range(3))]
    R = np.column_stack(columns)
    if np.linalg.det(R) < 0.0:
        R = R[:, [0, 2, 1]]
    return R


def limb_axes(i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u_i, w_i, v_i) in K at the reference pose."""
    E = eye_frame()
    k = i - 1
    return E[:, k], E[:, (k + 1) % 3], E[:, (k + 2) % 3]


def _arc(mass_kg: float, radius_m: float, start: np.ndarray, end: np.ndarray, R_link: np.ndarray) -> list[Part]:
    """A 90-deg arc of tube about O from direction ``start`` to ``end`` (K, reference pose), as
    ``ARC_SEGMENTS`` straight tube pieces, in the link frame whose rotation in K is ``R_link``."""
    parts = []
    piece = mass_kg / ARC_SEGMENTS
    length = radius_m * (math.pi / 2.0) / ARC_SEGMENTS
    for n in range(ARC_SEGMENTS):
        angle = (n + 0.5) * (math.pi / 2.0) / ARC_SEGMENTS
        point = radius_m * (math.cos(angle) * start + math.sin(angle) * end)
        tangent = -math.sin(angle) * start + math.cos(angle) * end
        z = R_link.T @ tangent
        x = R_link.T @ (point / np.linalg.norm(point))
        parts.append(Part(piece, tuple(R_link.T @ point), tube_inertia(piece, TUBE_RADIUS_M, 0.6 * TUBE_RADIUS_M, length),
                          np.column_stack([x, np.cross(z, x), z])))
    return parts


def link_frames(i: int) -> dict[str, np.ndarray]:
    """Rotations in K at the reference pose of limb i's link frames (origins at O): the proximal
    link (x = u_i, y = w_i), the distal link (x = w_i, y = v_i), and for limbs 2, 3 the outer
    link of the platform revolute (x = v_i, y = u_i)."""
    u, w, v = limb_axes(i)
    return {
        "proximal": np.column_stack([u, w, np.cross(u, w)]),
        "distal": np.column_stack([w, v, np.cross(w, v)]),
        "outer": np.column_stack([v, u, np.cross(v, u)]),
    }


def bodies() -> dict[str, BodyInertia]:
    out: dict[str, BodyInertia] = {}
    housing = 1.0 / 3.0  # the housing's share of each link's mass, at the far end of its arc
    for i in LIMBS:
        u, w, v = limb_axes(i)
        frames = link_frames(i)
        for name, mass, radius, start, end in (("proximal", PROXIMAL_MASS_KG, PROXIMAL_RADIUS_M, u, w),
                                               ("distal", DISTAL_MASS_KG, DISTAL_RADIUS_M, w, v)):
            R = frames[name]
            arc = _arc((1.0 - housing) * mass, radius, start, end, R)
            hub_mass = housing * mass
            hub = Part(hub_mass, tuple(R.T @ (radius * end)), tube_inertia(hub_mass, 0.02, 0.01, 0.03),
                       np.column_stack([R.T @ np.cross(end, start), R.T @ start, R.T @ end]))
            m, c, inertia = combine(arc + [hub])
            out[f"L{i}_{name}"] = make_body(m, c, inertia)
    out["platform"] = make_body(PLATFORM_MASS_KG, PLATFORM_COM_M, box_inertia(PLATFORM_MASS_KG, *PLATFORM_BOX_M))
    return out


def build_urdf() -> str:
    b = bodies()
    u_ = UrdfWriter("spherical_3rrr_agile_eye_style", MODULE, FOLDER)
    u_.link("base", comment="frame K: origin at the centre O of every revolute axis, z up")
    for i in LIMBS:
        f = link_frames(i)
        u_.link(f"L{i}_proximal", b[f"L{i}_proximal"],
                comment=f"limb {i}: proximal arc; origin at O, x along the actuator axis u{i}, y along w{i} at the reference pose")
        u_.joint(f"L{i}_R1", "revolute", "base", f"L{i}_proximal", R=f["proximal"])
        u_.link(f"L{i}_distal", b[f"L{i}_distal"],
                comment=f"limb {i}: distal arc; origin at O, x along the intermediate axis w{i}, y along v{i} at the reference pose")
        u_.joint(f"L{i}_R2", "revolute", f"L{i}_proximal", f"L{i}_distal", R=f["proximal"].T @ f["distal"])
        if i == 1:
            u_.link("platform", b["platform"], comment="platform (camera); origin at O, K's axes at the reference pose")
            u_.joint("L1_R3", "revolute", "L1_distal", "platform", R=f["distal"].T, axis=tuple(limb_axes(1)[2]))
            continue
        u_.link(f"L{i}_outer", comment=f"limb {i}: outer link of the platform revolute (massless); x along v{i}")
        u_.joint(f"L{i}_R3", "revolute", f"L{i}_distal", f"L{i}_outer", R=f["distal"].T @ f["outer"])
        parent, R_parent = f"L{i}_outer", f["outer"]
        for axis_name, axis in zip("xyz", np.eye(3)):
            child = f"L{i}_float_{axis_name}" if axis_name != "z" else f"L{i}_tip"
            u_.link(child, comment=f"limb {i}: idle translational float along K's {axis_name} at the reference pose (massless)"
                    + ("; welded to the platform" if axis_name == "z" else ""))
            u_.joint(f"L{i}_T{axis_name}", "prismatic", parent, child, R=R_parent.T, axis=tuple(axis),
                     limits=(-FLOAT_LIMIT_M, FLOAT_LIMIT_M))
            parent, R_parent = child, np.eye(3)
    return u_.text()


def closures() -> list[ClosureSpec]:
    return [ClosureSpec("weld", f"L{i}_tip", "platform") for i in LIMBS[1:]]


def zyx_matrix(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cy, sy, cp, sp, cr, sr = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return Rz @ Ry @ Rx


def home_joints(urdf: str | None = None) -> dict[str, float]:
    start = zyx_matrix(*start_of_trajectory(TRAJECTORY, 3))
    target = OrientationSpec("platform", tuple(tuple(float(v) for v in row) for row in start))
    return assemble(urdf or build_urdf(), "base", closures(), [target], [], {})


def build_sidecar(urdf: str | None = None) -> str:
    x0 = start_of_trajectory(TRAJECTORY, 3)
    lines = [
        SCHEMA_MODELINE,
        f"# GENERATED by {MODULE}; see README.md in this folder.",
        "name: Spherical 3-RRR, Agile Eye style (f = 3, pure rotation)",
        f"urdf: {STEM}.urdf",
        "base_link: base",
        "platform: {link: platform, reference_frame: platform}  # A = the centre O",
        f"gravity_m_s2: {yaml_list(GRAVITY_M_S2)}  # z up",
        "actuated_joints: [L1_R1, L2_R1, L3_R1]  # the base revolutes",
        "closures:  # limbs 2, 3: the outer link of the platform revolute, through the idle float, welded to the platform",
    ]
    lines += [f"  - {{name: W{i}, type: weld, frame1: L{i}_tip, frame2: platform}}" for i in LIMBS[1:]]
    lines += [
        "limbs:",
        "  - name: limb1  # R-R-R, carries the platform in the tree; the virtual prismatics give F_c = the force holding O [N]",
        "    virtual_joints:",
    ]
    for axis_name, axis in zip("xyz", np.eye(3)):
        lines.append(f"      - {{name: F{axis_name}, type: prismatic, link: base, axis: {yaml_list(axis)}}}")
    lines += [f"  - {{name: limb{i}, closure: W{i}}}  # R-R-R + idle float T-T-T: six joints" for i in LIMBS[1:]]
    lines += [
        "task_coordinates:  # ZYX angles of the platform relative to K [rad]: yaw about z, pitch, roll",
        "  - {name: yaw, type: euler, frame: platform, sequence: ZYX, index: 0}",
        "  - {name: pitch, type: euler, frame: platform, sequence: ZYX, index: 1}",
        "  - {name: roll, type: euler, frame: platform, sequence: ZYX, index: 2}",
    ]
    lines += trajectory_yaml(TRAJECTORY, "yaw +-0.45 rad, pitch and roll +-0.35 rad (roll twice as fast), rest to rest")
    lines += home_yaml("the start of the trajectory, ZYX " + yaml_list(np.round(x0, 6)) + " rad; tight Newton on this URDF",
                       home_joints(urdf))
    lines += notes_yaml([
        "geometry and inertias are assumptions of the Agile Eye size class (README.md), not a manufacturer's data",
        "not the overconstrained 3-RRR itself: limbs 2 and 3 end in an idle translational float (README.md); on the real mechanism's motions the floats stay at zero and the actuator torques are the same",
        "F_c is the force that holds the centre O (limb 1's constraint, in K's axes): on the real mechanism the three limbs share it in a statically indeterminate way",
        "gravity (0, 0, -9.81) m/s^2 in K, z up; joint friction and the motors' rotor inertia are neglected",
    ])
    return "\n".join(lines) + "\n"


def files() -> dict[str, str]:
    urdf = build_urdf()
    return {f"{STEM}.urdf": urdf, f"{STEM}.yaml": build_sidecar(urdf)}


def main(argv: list[str] | None = None) -> int:
    return generator_main(argv, "spherical 3-RRR", FOLDER, files)


if __name__ == "__main__":
    raise SystemExit(main())
