r"""An Exechon-like parallel mechanism (1T2R) as data: geometry, inertias, and the generator of
``urdf/exechon/*`` (parameters, sources and the deviation from the real machine in
``urdf/exechon/README.md``).

The real Exechon is 2-UPR + SPR: limbs 1 and 2 (UPR) share the first axis of their U joints and
move in one plane, whose normal the platform's R axes of both limbs keep; limb 3 (SPR) lies in the
perpendicular plane. Each UPR limb exerts two constraint wrenches (a force through its U centre
along the R axis and a couple normal to both U axes), the SPR limb one (a force through its S
centre along its R axis): five wrenches of rank three, so the real machine is overconstrained
and the method (each limb completed to six joints, f + virtual joints = 6) does not apply.

This variant adds one passive joint to each UPR limb: a roll bearing about the limb axis between
the rod and the clevis of the platform-side R joint (U-P-R_roll-R). The roll releases the couple,
so each such limb exerts only the force along its R axis, and the three limb wrenches are
independent. On every motion of the real machine the two variants coincide: the rolls stay at
zero and the two U planes stay common (checked along the trajectory by the tests), so the
platform moves exactly as the real Exechon's, with statically determinate loads.

Frame K: origin at the midpoint of the U centres of limbs 1, 2; x along their common first U axis;
z from the base toward the platform along the spindle (horizontal, as on a horizontal machining
centre); y = z x x is up, so gravity is -y.

Limb 3 (SPR) carries the platform in the tree: its S joint as three revolutes at the base, P,
then its R joint into the platform. Limbs 1, 2 keep their R joints in the tree and are closed by
6D welds of the R joint's outer link to the platform.
"""
from __future__ import annotations

import math

import numpy as np

from ..description.schema import SCHEMA_MODELINE
from .urdf_writer import (
    home_yaml, notes_yaml, generator_main, BodyInertia, ClosureSpec, Part, TaskSpec, UrdfWriter, add_gimbal, add_rod, add_u_joint, assemble, box_inertia,
    combine, frame_zx, make_body, start_of_trajectory, trajectory_yaml, tube_inertia, unit, yaml_list,
)

MODULE = "pkm_dyn.mechanisms.exechon"
FOLDER = "urdf/exechon"
STEM = "exechon"

# ---- geometry [m] (README: documented, plausible values of the X700 size class) -----------------
BASE_POINTS_M = {1: (0.35, 0.0, 0.0), 2: (-0.35, 0.0, 0.0), 3: (0.0, 0.50, 0.0)}
#: joint centres on the platform, platform axes, relative to the platform centre A
PLATFORM_POINTS_M = {1: (0.15, 0.0, 0.0), 2: (-0.15, 0.0, 0.0), 3: (0.0, 0.18, 0.0)}
REFERENCE_A_M = (0.0, 0.0, 0.85)
TOOL_OFFSET_M = 0.25  # TCP = A + R (0, 0, d): the spindle nose
ROD_COM_TO_TIP_M = 0.50
GRAVITY_M_S2 = (0.0, -9.81, 0.0)
STROKE_LIMITS_M = (0.60, 1.30)

TRAJECTORY = {
    "type": "circle",
    "center": [0.0, 0.0, 1.10],
    "radius_m": 0.12,
    "axes": [0, 1],
    "duration_s": 2.5,
    "samples": 1001,
}


def base_points() -> dict[int, np.ndarray]:
    return {i: np.array(p) for i, p in BASE_POINTS_M.items()}


def platform_points() -> dict[int, np.ndarray]:
    return {i: np.array(p) for i, p in PLATFORM_POINTS_M.items()}


def bodies() -> dict[str, BodyInertia]:
    out: dict[str, BodyInertia] = {}
    m, c, I = combine([
        Part(40.0, (0.0, 0.0, 0.35), tube_inertia(40.0, 0.09, 0.075, 1.00)),
        Part(12.0, (0.0, 0.14, 0.10), tube_inertia(12.0, 0.07, 0.0, 0.30)),  # servo motor beside the cylinder (parallel drive)
    ])
    cylinder = make_body(m, c, I)
    rod = make_body(18.0, (0.0, 0.0, 0.0), tube_inertia(18.0, 0.06, 0.045, 1.00))
    for i in (1, 2):
        out[f"L{i}_ucross"] = make_body(15.0, (0.0, 0.0, 0.0), box_inertia(15.0, 0.25, 0.20, 0.20))
        out[f"L{i}_fork"] = make_body(3.0, (0.0, 0.0, 0.0), box_inertia(3.0, 0.12, 0.12, 0.10))
    for i in (1, 2, 3):
        out[f"L{i}_cylinder"] = cylinder
        out[f"L{i}_rod"] = rod
    # platform link frame: origin at limb 3's R joint centre A3, platform axes; A is at -a3
    a3 = platform_points()[3]
    m, c, I = combine([
        Part(30.0, tuple(-a3), box_inertia(30.0, 0.50, 0.45, 0.06)),
        Part(90.0, tuple(-a3 + np.array([0.0, 0.0, 0.05])), box_inertia(90.0, 0.35, 0.35, 0.50)),
    ])
    out["platform"] = make_body(m, c, I)
    return out


def build_urdf() -> str:
    b = bodies()
    u = UrdfWriter("exechon_like_2UPRR_SPR", MODULE, FOLDER)
    u.link("base", comment="frame K: origin between the U centres of limbs 1, 2; x along their common first U axis; z toward the platform; y up")
    A_ref = np.array(REFERENCE_A_M)
    a3 = platform_points()[3]
    # limb 3 (SPR) carries the platform: S at B3 (three revolutes), P, R about the platform's x
    B3 = base_points()[3]
    d3 = unit(A_ref + a3 - B3)
    R_cyl3 = frame_zx(d3, (1.0, 0.0, 0.0))
    add_gimbal(u, "L3", "base", B3, np.eye(3), R_cyl3, "L3_cylinder", b["L3_cylinder"],
               "limb 3: cylinder; origin at the S centre B3, x along the platform R axis (platform x), z along the limb")
    tip = add_rod(u, "L3", b["L3_rod"], ROD_COM_TO_TIP_M, STROKE_LIMITS_M, tip_name="L3_R_rod")
    u.link("platform", b["platform"], comment="platform with spindle; origin at limb 3's R joint centre A3, platform axes (parallel to K at the zero configuration)")
    u.joint("L3_R", "revolute", tip, "platform", R=R_cyl3.T, axis=(1.0, 0.0, 0.0))
    u.link("A", comment="reference point A: platform centre (massless frame)")
    u.joint("A_frame", "fixed", "platform", "A", xyz=-a3)
    u.link("TCP", comment=f"tool centre point: A + R (0, 0, {TOOL_OFFSET_M}) (massless frame)")
    u.joint("TCP_frame", "fixed", "platform", "TCP", xyz=np.array([0.0, 0.0, TOOL_OFFSET_M]) - a3)
    for i in (1, 2):
        u.link(f"platform_R{i}", comment=f"weld frame of limb {i} on the platform: R{i} centre, platform axes (massless frame)")
        u.joint(f"platform_R{i}_frame", "fixed", "platform", f"platform_R{i}", xyz=platform_points()[i] - a3)
    # limbs 1, 2: U (first axis x, common to both), P, roll about the limb axis, R about the platform's y
    for i in (1, 2):
        B = base_points()[i]
        d = unit(A_ref + platform_points()[i] - B)
        R_cyl = add_u_joint(u, f"L{i}", B, (1.0, 0.0, 0.0), d, b[f"L{i}_ucross"], b[f"L{i}_cylinder"])
        tip = add_rod(u, f"L{i}", b[f"L{i}_rod"], ROD_COM_TO_TIP_M, STROKE_LIMITS_M, tip_name=f"L{i}_R_rod")
        u.link(f"L{i}_fork", b[f"L{i}_fork"], comment=f"limb {i}: clevis of the R joint; turns about the limb axis on the roll bearing (same axes as the rod at zero)")
        u.joint(f"L{i}_roll", "revolute", tip, f"L{i}_fork", axis=(0.0, 0.0, 1.0))
        u.link(f"L{i}_R_out", comment=f"limb {i}: outer link of the R joint, welded to platform_R{i} (massless frame, platform axes at zero)")
        u.joint(f"L{i}_R", "revolute", f"L{i}_fork", f"L{i}_R_out", R=R_cyl.T, axis=(0.0, 1.0, 0.0))
    return u.text()


def closures() -> list[ClosureSpec]:
    return [ClosureSpec("weld", f"L{i}_R_out", f"platform_R{i}") for i in (1, 2)]


def tasks() -> list[TaskSpec]:
    return [TaskSpec("TCP", (1.0, 0.0, 0.0)), TaskSpec("TCP", (0.0, 1.0, 0.0)), TaskSpec("TCP", (0.0, 0.0, 1.0))]


def reference_joints() -> dict[str, float]:
    A_ref = np.array(REFERENCE_A_M)
    return {f"L{i}_P": float(np.linalg.norm(A_ref + platform_points()[i] - B)) for i, B in base_points().items()}


def home_joints(urdf: str | None = None) -> dict[str, float]:
    return assemble(urdf or build_urdf(), "base", closures(), tasks(), start_of_trajectory(TRAJECTORY, 3), reference_joints())


def build_sidecar(urdf: str | None = None) -> str:
    lines = [
        SCHEMA_MODELINE,
        f"# GENERATED by {MODULE}; see README.md in this folder.",
        "name: Exechon-like 2-UP(R)R + SPR (1T2R, non-overconstrained)",
        f"urdf: {STEM}.urdf",
        "base_link: base",
        "platform: {link: platform, reference_frame: A}",
        f"gravity_m_s2: {yaml_list(GRAVITY_M_S2)}  # y up: the spindle axis z is horizontal",
        "actuated_joints: [L1_P, L2_P, L3_P]",
        "closures:  # limbs 1, 2 closed at their R joints: 6D welds, the R joints kept in the tree",
        "  - {name: W1, type: weld, frame1: L1_R_out, frame2: platform_R1}",
        "  - {name: W2, type: weld, frame1: L2_R_out, frame2: platform_R2}",
        "limbs:  # each limb exerts one constraint: a force through its base joint centre along its R axis",
        "  - name: limb1  # U, P, roll, R: five joints",
        "    closure: W1",
        "    virtual_joints:",
        "      - {name: F1, type: prismatic, link: L1_R_out, axis: [0.0, 1.0, 0.0]}  # along the R axis (platform y)",
        "  - name: limb2",
        "    closure: W2",
        "    virtual_joints:",
        "      - {name: F2, type: prismatic, link: L2_R_out, axis: [0.0, 1.0, 0.0]}",
        "  - name: limb3  # S, P, R: reaches the platform through the tree",
        "    virtual_joints:",
        "      - {name: F3, type: prismatic, link: L3_rod, axis: [1.0, 0.0, 0.0]}  # along the R axis (platform x)",
        f"task_coordinates:  # position in K of the tool centre point TCP = A + R (0, 0, {TOOL_OFFSET_M}) [m]",
        "  - {name: x_TCP, frame: TCP, axis: [1.0, 0.0, 0.0]}",
        "  - {name: y_TCP, frame: TCP, axis: [0.0, 1.0, 0.0]}",
        "  - {name: z_TCP, frame: TCP, axis: [0.0, 0.0, 1.0]}",
    ]
    lines += trajectory_yaml(TRAJECTORY, "the TCP on a 0.12 m circle about (0, 0, 1.10) m, normal to the spindle axis (a circular milling path)")
    lines += home_yaml("the start of the trajectory, TCP = (0, 0.12, 1.10) m; tight Newton on this URDF", home_joints(urdf))
    lines += notes_yaml([
        "Exechon-like, not the Exechon: a roll bearing about each UPR limb's axis removes the two redundant constraints of the real 2-UPR + SPR (README.md); on the real machine's motions the rolls stay at zero",
        "geometry and inertias are documented, plausible values of the X700 size class, not a manufacturer's data",
        "gravity (0, -9.81, 0) m/s^2 in K: y up, the spindle axis z horizontal",
    ])
    return "\n".join(lines) + "\n"


def files() -> dict[str, str]:
    urdf = build_urdf()
    return {f"{STEM}.urdf": urdf, f"{STEM}.yaml": build_sidecar(urdf)}


def main(argv: list[str] | None = None) -> int:
    return generator_main(argv, "Exechon-like", FOLDER, files)


if __name__ == "__main__":
    raise SystemExit(main())
