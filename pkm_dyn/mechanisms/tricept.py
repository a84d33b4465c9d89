r"""A Tricept-like 3-UPS + UP parallel mechanism (1T2R) as data: geometry, inertias, and the
generator of ``urdf/tricept/*`` (parameters and their sources in ``urdf/tricept/README.md``).

Frame K: origin O at the centre of the passive limb's universal joint on the base; z from the base
toward the platform (the machine hangs from its base: gravity +z); x, y in the base plane.
The passive limb (limb 4) is U-P: the U at O (first axis x fixed on the base, second axis a2 on
the U cross), then a passive prismatic joint along the tube, which is rigid with the platform. So
the platform's orientation is the U's, and the constraints on the platform come from limb 4 only:
a couple about c = a1 x a2 and two forces through O normal to the tube. The three UPS limbs are
actuated (their P joints).

Nothing here is used by either solver; they read the generated URDF + sidecar.
"""
from __future__ import annotations

import math

import numpy as np

from ..description.schema import SCHEMA_MODELINE
from .urdf_writer import (
    home_yaml, notes_yaml, generator_main, BodyInertia, ClosureSpec, Part, TaskSpec, UrdfWriter, add_rod, add_u_joint, assemble, box_inertia, combine,
    make_body, start_of_trajectory, trajectory_yaml, tube_inertia, unit, yaml_list,
)

MODULE = "pkm_dyn.mechanisms.tricept"
FOLDER = "urdf/tricept"
STEM = "tricept"

# ---- geometry [m] (README: plausible values of the T805 size class) ------------------------------
BASE_RADIUS_M = 0.55  # U centres of the actuated limbs, on a circle around O in the base plane
PLATFORM_RADIUS_M = 0.22  # S centres on the platform, in the platform plane z_p = 0 through A
LIMB_ANGLES_DEG = (90.0, 210.0, 330.0)
REFERENCE_A_M = (0.0, 0.0, 1.05)  # A at the URDF's zero configuration (platform level, centred)
ROD_COM_TO_S_M = 0.45
GRAVITY_M_S2 = (0.0, 0.0, 9.81)
STROKE_LIMITS_M = (0.70, 1.60)
PASSIVE_STROKE_LIMITS_M = (0.60, 1.40)

# ---- trajectory: a saddle circle of A, inside the workspace ------------------------------------
TRAJECTORY = {
    "type": "lissajous",
    "center": [0.0, 0.0, 1.05],
    "amplitude": [0.15, 0.15, 0.05],
    "multiplier": [1.0, 1.0, 2.0],
    "phase_rad": [math.pi, math.pi / 2.0, 0.0],
    "duration_s": 3.0,
    "samples": 1001,
}


def _angles() -> list[float]:
    return [math.radians(a) for a in LIMB_ANGLES_DEG]


def base_points() -> dict[int, np.ndarray]:
    return {i + 1: BASE_RADIUS_M * np.array([math.cos(a), math.sin(a), 0.0]) for i, a in enumerate(_angles())}


def platform_points() -> dict[int, np.ndarray]:
    """S centres in the platform frame (origin A) [m]."""
    return {i + 1: PLATFORM_RADIUS_M * np.array([math.cos(a), math.sin(a), 0.0]) for i, a in enumerate(_angles())}


def first_u_axes() -> dict[int, np.ndarray]:
    """First U axis of each actuated limb: tangent to the base circle (the limb swings in its radial plane)."""
    return {i + 1: np.array([-math.sin(a), math.cos(a), 0.0]) for i, a in enumerate(_angles())}


# ---- inertias: built from simple solids (README) --------------------------------------------------
def bodies() -> dict[str, BodyInertia]:
    """Mass properties of every massive link, in its link frame."""
    out: dict[str, BodyInertia] = {}
    # passive limb: U cross = gimbal ring (axis along c = a1 x a2 = its z), housing of the tube bearing
    out["L4_ucross"] = make_body(28.0, (0.0, 0.0, 0.0), tube_inertia(28.0, 0.20, 0.15, 0.08))
    out["L4_housing"] = make_body(35.0, (0.0, 0.0, 0.0), tube_inertia(35.0, 0.14, 0.10, 0.35))
    # platform: plate + wrist stub below A + the passive tube rigid with it, reaching up past O
    m, c, I = combine([
        Part(60.0, (0.0, 0.0, 0.0), tube_inertia(60.0, 0.30, 0.0, 0.08)),
        Part(30.0, (0.0, 0.0, 0.15), box_inertia(30.0, 0.20, 0.20, 0.25)),
        Part(35.0, (0.0, 0.0, -0.75), tube_inertia(35.0, 0.09, 0.075, 1.50)),
    ])
    out["platform"] = make_body(m, c, I)
    # actuated limbs: U cross, cylinder (tube + motor behind the pivot), rod
    m, c, I = combine([
        Part(22.0, (0.0, 0.0, 0.25), tube_inertia(22.0, 0.07, 0.055, 0.75)),
        Part(8.0, (0.12, 0.0, 0.05), tube_inertia(8.0, 0.06, 0.0, 0.25)),  # servo motor beside the cylinder (parallel drive)
    ])
    cylinder = make_body(m, c, I)
    rod = make_body(9.0, (0.0, 0.0, 0.0), tube_inertia(9.0, 0.04, 0.03, 0.90))
    cross = make_body(6.0, (0.0, 0.0, 0.0), box_inertia(6.0, 0.12, 0.12, 0.08))
    for i in (1, 2, 3):
        out[f"L{i}_ucross"] = cross
        out[f"L{i}_cylinder"] = cylinder
        out[f"L{i}_rod"] = rod
    return out


def build_urdf() -> str:
    b = bodies()
    u = UrdfWriter("tricept_like_3UPS_UP", MODULE, FOLDER)
    u.link("base", comment="frame K: origin O at the passive limb's U centre, z from the base toward the platform")
    # passive limb 4: U at O (x, then a2), P along the tube; the platform is rigid with the tube
    u.link("L4_ucross", b["L4_ucross"], comment="limb 4: U cross (gimbal ring); origin O, x along a1 (base x), y along a2, z along c = a1 x a2")
    u.joint("L4_U1", "revolute", "base", "L4_ucross", axis=(1.0, 0.0, 0.0))
    u.link("L4_housing", b["L4_housing"], comment="limb 4: tube bearing housing; origin O, z along the tube s (toward A), y along a2")
    u.joint("L4_U2", "revolute", "L4_ucross", "L4_housing", axis=(0.0, 1.0, 0.0))
    u.link("platform", b["platform"], comment="platform with its passive tube; origin A, z along s, axes parallel to K at the zero configuration")
    u.joint("L4_P", "prismatic", "L4_housing", "platform", axis=(0.0, 0.0, 1.0), limits=PASSIVE_STROKE_LIMITS_M)
    u.link("A", comment="reference point A: platform centre (massless frame)")
    u.joint("A_frame", "fixed", "platform", "A")
    for i, a in platform_points().items():
        u.link(f"platform_S{i}", comment=f"S{i} centre on the platform (massless frame)")
        u.joint(f"platform_S{i}_frame", "fixed", "platform", f"platform_S{i}", xyz=a)
    A_ref = np.array(REFERENCE_A_M)
    a1s = first_u_axes()
    for i, B in base_points().items():
        d = unit(A_ref + platform_points()[i] - B)
        add_u_joint(u, f"L{i}", B, a1s[i], d, b[f"L{i}_ucross"], b[f"L{i}_cylinder"])
        add_rod(u, f"L{i}", b[f"L{i}_rod"], ROD_COM_TO_S_M, STROKE_LIMITS_M, tip_name=f"L{i}_S_rod")
    return u.text()


def closures() -> list[ClosureSpec]:
    return [ClosureSpec("point", f"L{i}_S_rod", f"platform_S{i}") for i in (1, 2, 3)]


def tasks() -> list[TaskSpec]:
    return [TaskSpec("A", (1.0, 0.0, 0.0)), TaskSpec("A", (0.0, 1.0, 0.0)), TaskSpec("A", (0.0, 0.0, 1.0))]


def reference_joints() -> dict[str, float]:
    """The URDF's zero configuration, assembled: angles 0, strokes at their reference lengths."""
    A_ref = np.array(REFERENCE_A_M)
    q = {"L4_P": float(np.linalg.norm(A_ref))}
    for i, B in base_points().items():
        q[f"L{i}_P"] = float(np.linalg.norm(A_ref + platform_points()[i] - B))
    return q


def home_joints(urdf: str | None = None) -> dict[str, float]:
    """Every joint at the start of the trajectory, by a tight Newton on the URDF as written."""
    return assemble(urdf or build_urdf(), "base", closures(), tasks(), start_of_trajectory(TRAJECTORY, 3), reference_joints())


def build_sidecar(urdf: str | None = None) -> str:
    com_above_A = -bodies()["platform"].com_m[2]
    lines = [
        SCHEMA_MODELINE,
        f"# GENERATED by {MODULE}; see README.md in this folder.",
        "name: Tricept-like 3-UPS + UP (1T2R)",
        f"urdf: {STEM}.urdf",
        "base_link: base",
        "platform: {link: platform, reference_frame: A}",
        f"gravity_m_s2: {yaml_list(GRAVITY_M_S2)}  # z points down: the machine hangs from its base",
        "actuated_joints: [L1_P, L2_P, L3_P]",
        "closures:  # the S joints of the UPS limbs, cut",
    ]
    lines += [f"  - {{name: S{i}, type: point, frame1: L{i}_S_rod, frame2: platform_S{i}}}" for i in (1, 2, 3)]
    lines += [
        "limbs:",
        "  - {name: limb1, closure: S1}",
        "  - {name: limb2, closure: S2}",
        "  - {name: limb3, closure: S3}",
        "  - name: limb4  # the passive U-P limb: the platform's constraints come from it alone",
        "    virtual_joints:  # R about c = a1 x a2 through O, P along a2, P along n = a2 x s (A = I)",
        "      - {name: Mc, type: revolute, link: L4_ucross, axis: [0.0, 0.0, 1.0], point_m: [0.0, 0.0, 0.0]}",
        "      - {name: Fa2, type: prismatic, link: L4_ucross, axis: [0.0, 1.0, 0.0]}",
        "      - {name: Fn, type: prismatic, link: L4_housing, axis: [1.0, 0.0, 0.0]}",
        "task_coordinates:  # the position of A (platform centre) in K [m]",
        "  - {name: x_A, frame: A, axis: [1.0, 0.0, 0.0]}",
        "  - {name: y_A, frame: A, axis: [0.0, 1.0, 0.0]}",
        "  - {name: z_A, frame: A, axis: [0.0, 0.0, 1.0]}",
    ]
    lines += trajectory_yaml(TRAJECTORY, "A on a saddle circle: radius 0.15 m about (0, 0, 1.05) m, z +- 0.05 m twice a turn")
    lines += home_yaml("the start of the trajectory, A = (0, 0.15, 1.05) m; tight Newton on this URDF", home_joints(urdf))
    lines += notes_yaml([
        "geometry and inertias are documented, plausible values of the Tricept T805 size class, not a manufacturer's data (README.md)",
        f"the platform carries the passive tube rigidly; its centre of mass lies {com_above_A} m from A toward the base",
        "gravity (0, 0, +9.81) m/s^2 in K, z pointing down",
    ])
    return "\n".join(lines) + "\n"


def files() -> dict[str, str]:
    urdf = build_urdf()
    return {f"{STEM}.urdf": urdf, f"{STEM}.yaml": build_sidecar(urdf)}


def main(argv: list[str] | None = None) -> int:
    return generator_main(argv, "Tricept-like", FOLDER, files)


if __name__ == "__main__":
    raise SystemExit(main())
