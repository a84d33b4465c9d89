r"""A 3-RPS parallel mechanism (1T2R with parasitic motion) as data: geometry, inertias, and the
generator of ``urdf/three_rps/*`` (parameters and their sources in ``urdf/three_rps/README.md``).

Frame K: origin at the centre of the base triangle, z up (gravity -z). Limb i: a revolute at
``B_i`` on the base circle with its axis ``a_i`` tangent to the circle, an actuated prismatic
joint along the limb, a spherical joint at ``A_i`` on the platform. Each limb has five joints
and exerts one constraint wrench on the platform: a force through ``A_i`` along ``a_i``; its
virtual joint is a prismatic joint along ``a_i`` (so ``A = I``).

No limb is passive, so one limb (limb 1) reaches the platform through the tree, its S joint kept
as three revolutes; the other two are closed by point closures (their S joints cut).

Task coordinates: the heights (z in K) of three platform points, the centre A and the points Qx,
Qy at 0.2 m along the platform's x and y axes. The other three coordinates of the platform (x and
y of A, rotation about the platform normal) are the parasitic motion, fixed by the constraints.
"""
from __future__ import annotations

import math

import numpy as np

from ..description.schema import SCHEMA_MODELINE
from .urdf_writer import (
    home_yaml, notes_yaml, generator_main, BodyInertia, ClosureSpec, Part, TaskSpec, UrdfWriter, add_gimbal, add_rod, assemble, box_inertia, combine,
    frame_zx, make_body, start_of_trajectory, trajectory_yaml, tube_inertia, unit, yaml_list,
)

MODULE = "pkm_dyn.mechanisms.three_rps"
FOLDER = "urdf/three_rps"
STEM = "three_rps"

# ---- geometry [m] (README: documented, plausible values) -----------------------------------------
BASE_RADIUS_M = 0.40
PLATFORM_RADIUS_M = 0.20
LIMB_ANGLES_DEG = (90.0, 210.0, 330.0)
REFERENCE_A_M = (0.0, 0.0, 0.60)  # platform level and centred at the URDF's zero configuration
TASK_POINT_OFFSET_M = 0.20  # Qx = A + R (d, 0, 0), Qy = A + R (0, d, 0)
ROD_COM_TO_S_M = 0.25
GRAVITY_M_S2 = (0.0, 0.0, -9.81)
STROKE_LIMITS_M = (0.45, 0.85)

# ---- trajectory: heave twice a turn while the platform wobbles once --------------------------------
TRAJECTORY = {
    "type": "lissajous",
    "center": [0.6, 0.6, 0.6],
    "amplitude": [0.02, 0.02, 0.02],
    "multiplier": [2.0, 1.0, 1.0],
    "phase_rad": [0.0, math.pi, math.pi / 2.0],
    "duration_s": 2.0,
    "samples": 1001,
}


def _angles() -> list[float]:
    return [math.radians(a) for a in LIMB_ANGLES_DEG]


def base_points() -> dict[int, np.ndarray]:
    return {i + 1: BASE_RADIUS_M * np.array([math.cos(a), math.sin(a), 0.0]) for i, a in enumerate(_angles())}


def revolute_axes() -> dict[int, np.ndarray]:
    """Axis of each base revolute, tangent to the base circle."""
    return {i + 1: np.array([-math.sin(a), math.cos(a), 0.0]) for i, a in enumerate(_angles())}


def platform_points() -> dict[int, np.ndarray]:
    """S centres in platform axes, relative to the platform centre A [m]."""
    return {i + 1: PLATFORM_RADIUS_M * np.array([math.cos(a), math.sin(a), 0.0]) for i, a in enumerate(_angles())}


def bodies() -> dict[str, BodyInertia]:
    """Mass properties of every massive link, in its link frame."""
    out: dict[str, BodyInertia] = {}
    m, c, I = combine([
        Part(6.0, (0.0, 0.0, 0.18), tube_inertia(6.0, 0.045, 0.035, 0.45)),
        Part(3.0, (0.0, 0.0, -0.08), tube_inertia(3.0, 0.04, 0.0, 0.15)),
    ])
    cylinder = make_body(m, c, I)
    rod = make_body(2.5, (0.0, 0.0, 0.0), tube_inertia(2.5, 0.025, 0.018, 0.50))
    for i in (1, 2, 3):
        out[f"L{i}_cylinder"] = cylinder
        out[f"L{i}_rod"] = rod
    # platform link frame: origin at the S1 centre, axes of the platform; A is at -a_1
    a1 = platform_points()[1]
    m, c, I = combine([
        Part(14.0, tuple(-a1), tube_inertia(14.0, 0.25, 0.0, 0.04)),
        Part(6.0, tuple(-a1 + np.array([0.0, 0.0, 0.10])), box_inertia(6.0, 0.15, 0.15, 0.15)),
    ])
    out["platform"] = make_body(m, c, I)
    return out


def build_urdf() -> str:
    b = bodies()
    u = UrdfWriter("three_rps", MODULE, FOLDER)
    u.link("base", comment="frame K: origin at the base centre, z up")
    A_ref = np.array(REFERENCE_A_M)
    a1 = platform_points()[1]
    for i, B in base_points().items():
        d = unit(A_ref + platform_points()[i] - B)
        R_cyl = frame_zx(d, revolute_axes()[i])
        u.link(f"L{i}_cylinder", b[f"L{i}_cylinder"], comment=f"limb {i}: cylinder; origin B{i}, x along the revolute axis a{i}, z along the limb")
        u.joint(f"L{i}_R", "revolute", "base", f"L{i}_cylinder", xyz=B, R=R_cyl, axis=(1.0, 0.0, 0.0))
        tip = add_rod(u, f"L{i}", b[f"L{i}_rod"], ROD_COM_TO_S_M, STROKE_LIMITS_M, tip_name=f"L{i}_S_rod")
        if i == 1:
            # limb 1 carries the platform in the tree: its S joint as three revolutes about the platform's axes
            add_gimbal(u, "L1", tip, (0.0, 0.0, 0.0), R_cyl, np.eye(3), "platform", b["platform"],
                       "platform; origin at the S1 centre, axes of the platform (parallel to K at the zero configuration)")
            u.link("A", comment="reference point A: platform centre (massless frame)")
            u.joint("A_frame", "fixed", "platform", "A", xyz=-a1)
            for name, p in (("Qx", (TASK_POINT_OFFSET_M, 0.0, 0.0)), ("Qy", (0.0, TASK_POINT_OFFSET_M, 0.0))):
                u.link(name, comment=f"task point {name} = A + R {p} (massless frame)")
                u.joint(f"{name}_frame", "fixed", "platform", name, xyz=np.array(p) - a1)
            for k in (2, 3):
                u.link(f"platform_S{k}", comment=f"S{k} centre on the platform (massless frame)")
                u.joint(f"platform_S{k}_frame", "fixed", "platform", f"platform_S{k}", xyz=platform_points()[k] - a1)
    return u.text()


def closures() -> list[ClosureSpec]:
    return [ClosureSpec("point", f"L{i}_S_rod", f"platform_S{i}") for i in (2, 3)]


def tasks() -> list[TaskSpec]:
    z = (0.0, 0.0, 1.0)
    return [TaskSpec("A", z), TaskSpec("Qx", z), TaskSpec("Qy", z)]


def reference_joints() -> dict[str, float]:
    A_ref = np.array(REFERENCE_A_M)
    return {f"L{i}_P": float(np.linalg.norm(A_ref + platform_points()[i] - B)) for i, B in base_points().items()}


def home_joints(urdf: str | None = None) -> dict[str, float]:
    return assemble(urdf or build_urdf(), "base", closures(), tasks(), start_of_trajectory(TRAJECTORY, 3), reference_joints())


def build_sidecar(urdf: str | None = None) -> str:
    lines = [
        SCHEMA_MODELINE,
        f"# GENERATED by {MODULE}; see README.md in this folder.",
        "name: 3-RPS (1T2R with parasitic motion)",
        f"urdf: {STEM}.urdf",
        "base_link: base",
        "platform: {link: platform, reference_frame: A}",
        f"gravity_m_s2: {yaml_list(GRAVITY_M_S2)}  # z up",
        "actuated_joints: [L1_P, L2_P, L3_P]",
        "closures:  # limbs 2 and 3: their S joints, cut (limb 1 keeps its S joint in the tree)",
        "  - {name: S2, type: point, frame1: L2_S_rod, frame2: platform_S2}",
        "  - {name: S3, type: point, frame1: L3_S_rod, frame2: platform_S3}",
        "limbs:  # each RPS limb: one constraint, a force through its S centre along its revolute axis",
        "  - name: limb1  # reaches the platform through the tree: R, P, S (3 revolutes)",
        "    virtual_joints:",
        "      - {name: F1, type: prismatic, link: L1_rod, axis: [1.0, 0.0, 0.0]}  # along a1",
        "  - name: limb2",
        "    closure: S2",
        "    virtual_joints:",
        "      - {name: F2, type: prismatic, link: L2_rod, axis: [1.0, 0.0, 0.0]}  # along a2",
        "  - name: limb3",
        "    closure: S3",
        "    virtual_joints:",
        "      - {name: F3, type: prismatic, link: L3_rod, axis: [1.0, 0.0, 0.0]}  # along a3",
        f"task_coordinates:  # heights in K [m] of the platform centre A and of Qx, Qy ({TASK_POINT_OFFSET_M} m along the platform's x, y)",
        "  - {name: z_A, frame: A, axis: [0.0, 0.0, 1.0]}",
        "  - {name: z_Qx, frame: Qx, axis: [0.0, 0.0, 1.0]}",
        "  - {name: z_Qy, frame: Qy, axis: [0.0, 0.0, 1.0]}",
    ]
    lines += trajectory_yaml(TRAJECTORY, "heave of A +- 0.02 m twice a turn; Qx, Qy +- 0.02 m once a turn (a wobble of up to 10 deg)")
    lines += home_yaml("the start of the trajectory (z_A, z_Qx, z_Qy) = (0.6, 0.6, 0.62) m; tight Newton on this URDF", home_joints(urdf))
    lines += notes_yaml([
        "geometry and inertias are documented, plausible values (README.md), not a manufacturer's data",
        "parasitic motion x_A, y_A and the rotation about the platform normal follow from the three constraint forces",
        "the S joint internals are massless; gravity (0, 0, -9.81) m/s^2 in K, z up",
    ])
    return "\n".join(lines) + "\n"


def files() -> dict[str, str]:
    urdf = build_urdf()
    return {f"{STEM}.urdf": urdf, f"{STEM}.yaml": build_sidecar(urdf)}


def main(argv: list[str] | None = None) -> int:
    return generator_main(argv, "3-RPS", FOLDER, files)


if __name__ == "__main__":
    raise SystemExit(main())
