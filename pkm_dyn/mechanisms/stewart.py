r"""A 6-UPS Gough-Stewart platform (f = 6) as data: geometry, inertias, and the generator of
``urdf/stewart/*`` (parameters and their sources in ``urdf/stewart/README.md``).

Frame K: origin at the base centre, z up (gravity -z). Six UPS legs in the usual semi-regular
hexagon layout: base joints in three pairs at 120j +- 12 deg on the base circle, platform joints in
three pairs at 120j + 60 +- 12 deg, each leg joining a base joint to the nearer platform joint of
the neighbouring pair. Every leg has six joints (U, P, S), so there are no virtual joints and F_c
is empty: the mechanism is the f = 6 end of the method.

Leg 1 carries the platform in the tree (its S joint as three revolutes); legs 2-6 are closed by
point closures (their S joints cut).

Task coordinates: the position of the platform centre A, and for the orientation the y of a point
Px and the z of points Px, Py, 0.3 m along the platform's x and y axes (for small angles
``y_Px - y_A ~ d yaw``, ``z_Px - z_A ~ -d pitch``, ``z_Py - z_A ~ d roll``). The variant
``stewart_pose.yaml`` (same URDF) uses the pose itself: the position of A and the three components
of the rotation vector of the platform's orientation (``rotation`` task coordinates about K's x,
y, z: the exponential coordinates), along a trajectory that rotates the platform.
"""
from __future__ import annotations

import math

import numpy as np

from ..description.schema import SCHEMA_MODELINE
from .urdf_writer import (
    home_yaml, notes_yaml, generator_main, BodyInertia, ClosureSpec, OrientationSpec, Part, TaskSpec, rot_axis, UrdfWriter, add_gimbal, add_rod, add_u_joint, assemble, box_inertia,
    combine, make_body, start_of_trajectory, trajectory_yaml, tube_inertia, unit, yaml_list,
)

MODULE = "pkm_dyn.mechanisms.stewart"
FOLDER = "urdf/stewart"
STEM = "stewart"

# ---- geometry [m] (README: documented, plausible values) -----------------------------------------
BASE_RADIUS_M = 0.60
PLATFORM_RADIUS_M = 0.40
HALF_SPACING_DEG = 12.0  # half the angle between the two joints of a pair
REFERENCE_A_M = (0.0, 0.0, 0.75)
TASK_POINT_OFFSET_M = 0.30
ROD_COM_TO_S_M = 0.30
GRAVITY_M_S2 = (0.0, 0.0, -9.81)
STROKE_LIMITS_M = (0.65, 1.05)
LEGS = (1, 2, 3, 4, 5, 6)

TRAJECTORY = {
    "type": "lissajous",
    "center": [0.0, 0.0, 0.75, 0.0, 0.75, 0.75],
    "amplitude": [0.05, 0.05, 0.04, 0.08, 0.045, 0.045],
    "multiplier": [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
    "phase_rad": [math.pi, math.pi / 2.0, 0.0, math.pi / 2.0, math.pi / 3.0, -math.pi / 3.0],
    "duration_s": 2.0,
    "samples": 1001,
}

#: the pose variant (``stewart_pose.yaml``): x_A, y_A, z_A [m], then the rotation vector [rad]
POSE_TRAJECTORY = {
    "type": "lissajous",
    "center": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0],
    "amplitude": [0.05, 0.05, 0.04, 0.12, 0.12, 0.15],
    "multiplier": [1.0, 1.0, 1.0, 1.0, 1.0, 2.0],
    "phase_rad": [math.pi, math.pi / 2.0, 0.0, math.pi / 2.0, math.pi / 3.0, -math.pi / 3.0],
    "duration_s": 2.0,
    "samples": 1001,
}


def _leg_angles() -> dict[int, tuple[float, float]]:
    """(base angle, platform angle) of each leg [rad]."""
    out = {}
    h = HALF_SPACING_DEG
    for j in range(3):
        out[2 * j + 1] = (math.radians(120 * j + h), math.radians(120 * j + 60 - h))
        out[2 * j + 2] = (math.radians(120 * j + 120 - h), math.radians(120 * j + 60 + h))
    return out


def base_points() -> dict[int, np.ndarray]:
    return {k: BASE_RADIUS_M * np.array([math.cos(b), math.sin(b), 0.0]) for k, (b, _) in _leg_angles().items()}


def platform_points() -> dict[int, np.ndarray]:
    """S centres in platform axes relative to the platform centre A [m]."""
    return {k: PLATFORM_RADIUS_M * np.array([math.cos(p), math.sin(p), 0.0]) for k, (_, p) in _leg_angles().items()}


def first_u_axes() -> dict[int, np.ndarray]:
    """First U axis: horizontal, normal to the leg's horizontal projection at the reference pose."""
    A_ref = np.array(REFERENCE_A_M)
    return {k: unit(np.cross((0.0, 0.0, 1.0), A_ref + platform_points()[k] - B)) for k, B in base_points().items()}


def bodies() -> dict[str, BodyInertia]:
    out: dict[str, BodyInertia] = {}
    cross = make_body(4.0, (0.0, 0.0, 0.0), box_inertia(4.0, 0.10, 0.10, 0.07))
    m, c, I = combine([
        Part(8.0, (0.0, 0.0, 0.22), tube_inertia(8.0, 0.05, 0.04, 0.55)),
        Part(4.0, (0.0, 0.0, -0.10), tube_inertia(4.0, 0.045, 0.0, 0.18)),
    ])
    cylinder = make_body(m, c, I)
    rod = make_body(4.0, (0.0, 0.0, 0.0), tube_inertia(4.0, 0.03, 0.022, 0.60))
    for k in LEGS:
        out[f"L{k}_ucross"] = cross
        out[f"L{k}_cylinder"] = cylinder
        out[f"L{k}_rod"] = rod
    p1 = platform_points()[1]
    m, c, I = combine([
        Part(30.0, tuple(-p1), tube_inertia(30.0, 0.45, 0.0, 0.05)),
        Part(20.0, tuple(-p1 + np.array([0.0, 0.0, 0.15])), box_inertia(20.0, 0.40, 0.30, 0.25)),
    ])
    out["platform"] = make_body(m, c, I)
    return out


def build_urdf() -> str:
    b = bodies()
    u = UrdfWriter("gough_stewart_6UPS", MODULE, FOLDER)
    u.link("base", comment="frame K: origin at the base centre, z up")
    A_ref = np.array(REFERENCE_A_M)
    p1 = platform_points()[1]
    a1s = first_u_axes()
    for k, B in base_points().items():
        d = unit(A_ref + platform_points()[k] - B)
        R_cyl = add_u_joint(u, f"L{k}", B, a1s[k], d, b[f"L{k}_ucross"], b[f"L{k}_cylinder"])
        tip = add_rod(u, f"L{k}", b[f"L{k}_rod"], ROD_COM_TO_S_M, STROKE_LIMITS_M, tip_name=f"L{k}_S_rod")
        if k == 1:
            add_gimbal(u, "L1", tip, (0.0, 0.0, 0.0), R_cyl, np.eye(3), "platform", b["platform"],
                       "platform; origin at the S1 centre, axes of the platform (parallel to K at the zero configuration)")
            u.link("A", comment="reference point A: platform centre (massless frame)")
            u.joint("A_frame", "fixed", "platform", "A", xyz=-p1)
            for name, p in (("Px", (TASK_POINT_OFFSET_M, 0.0, 0.0)), ("Py", (0.0, TASK_POINT_OFFSET_M, 0.0))):
                u.link(name, comment=f"task point {name} = A + R {p} (massless frame)")
                u.joint(f"{name}_frame", "fixed", "platform", name, xyz=np.array(p) - p1)
            for j in LEGS[1:]:
                u.link(f"platform_S{j}", comment=f"S{j} centre on the platform (massless frame)")
                u.joint(f"platform_S{j}_frame", "fixed", "platform", f"platform_S{j}", xyz=platform_points()[j] - p1)
    return u.text()


def closures() -> list[ClosureSpec]:
    return [ClosureSpec("point", f"L{k}_S_rod", f"platform_S{k}") for k in LEGS[1:]]


def tasks() -> list[TaskSpec]:
    x, y, z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    return [TaskSpec("A", x), TaskSpec("A", y), TaskSpec("A", z), TaskSpec("Px", y), TaskSpec("Px", z), TaskSpec("Py", z)]


def reference_joints() -> dict[str, float]:
    A_ref = np.array(REFERENCE_A_M)
    return {f"L{k}_P": float(np.linalg.norm(A_ref + platform_points()[k] - B)) for k, B in base_points().items()}


def home_joints(urdf: str | None = None) -> dict[str, float]:
    return assemble(urdf or build_urdf(), "base", closures(), tasks(), start_of_trajectory(TRAJECTORY, 6), reference_joints())


def build_sidecar(urdf: str | None = None) -> str:
    x0 = start_of_trajectory(TRAJECTORY, 6)
    lines = [
        SCHEMA_MODELINE,
        f"# GENERATED by {MODULE}; see README.md in this folder.",
        "name: Gough-Stewart 6-UPS (f = 6)",
        f"urdf: {STEM}.urdf",
        "base_link: base",
        "platform: {link: platform, reference_frame: A}",
        f"gravity_m_s2: {yaml_list(GRAVITY_M_S2)}  # z up",
        "actuated_joints: [" + ", ".join(f"L{k}_P" for k in LEGS) + "]",
        "closures:  # legs 2-6: their S joints, cut (leg 1 keeps its S joint in the tree)",
    ]
    lines += [f"  - {{name: S{k}, type: point, frame1: L{k}_S_rod, frame2: platform_S{k}}}" for k in LEGS[1:]]
    lines += ["limbs:  # six joints each (U, P, S): no virtual joints, F_c is empty",
              "  - {name: leg1}  # reaches the platform through the tree"]
    lines += [f"  - {{name: leg{k}, closure: S{k}}}" for k in LEGS[1:]]
    lines += [
        f"task_coordinates:  # position of A, then y of Px and z of Px, Py ({TASK_POINT_OFFSET_M} m along the platform's x, y) [m]",
        "  - {name: x_A, frame: A, axis: [1.0, 0.0, 0.0]}",
        "  - {name: y_A, frame: A, axis: [0.0, 1.0, 0.0]}",
        "  - {name: z_A, frame: A, axis: [0.0, 0.0, 1.0]}",
        "  - {name: y_Px, frame: Px, axis: [0.0, 1.0, 0.0]}",
        "  - {name: z_Px, frame: Px, axis: [0.0, 0.0, 1.0]}",
        "  - {name: z_Py, frame: Py, axis: [0.0, 0.0, 1.0]}",
    ]
    lines += trajectory_yaml(TRAJECTORY, "A on a 0.05 m circle with +-0.04 m heave; yaw about 0.1 rad, pitch and roll about 0.14 rad")
    lines += home_yaml("the start of the trajectory, task " + yaml_list(np.round(x0, 6)) + " m; tight Newton on this URDF", home_joints(urdf))
    lines += notes_yaml([
        "geometry and inertias are documented, plausible values (README.md), not a manufacturer's data",
        "f = 6: every leg has six joints, there are no virtual joints and no constraint intensities F_c",
        "the S and U internals beyond the U cross are massless; gravity (0, 0, -9.81) m/s^2 in K, z up",
    ])
    return "\n".join(lines) + "\n"


def pose_home_joints(urdf: str | None = None) -> dict[str, float]:
    x0 = start_of_trajectory(POSE_TRAJECTORY, 6)
    angle = float(np.linalg.norm(x0[3:]))
    R0 = rot_axis(x0[3:] / angle, angle) if angle > 0.0 else np.eye(3)
    x, y, z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    tasks = [TaskSpec("A", x), TaskSpec("A", y), TaskSpec("A", z), OrientationSpec("A", tuple(map(tuple, R0)))]
    return assemble(urdf or build_urdf(), "base", closures(), tasks, x0[:3], reference_joints())


def build_pose_sidecar(urdf: str | None = None) -> str:
    """``stewart_pose.yaml``: the same URDF, task coordinates = the position of A and the rotation
    vector of the platform (``rotation`` task coordinates)."""
    x0 = start_of_trajectory(POSE_TRAJECTORY, 6)
    lines = build_sidecar(urdf).splitlines()
    head = lines[: lines.index(next(line for line in lines if line.startswith("task_coordinates:")))]
    head[head.index("name: Gough-Stewart 6-UPS (f = 6)")] = "name: Gough-Stewart 6-UPS, pose task coordinates (f = 6)"
    lines = head + [
        "task_coordinates:  # position of A [m], then the rotation vector of the platform's orientation (axis x angle) [rad]",
        "  - {name: x_A, frame: A, axis: [1.0, 0.0, 0.0]}",
        "  - {name: y_A, frame: A, axis: [0.0, 1.0, 0.0]}",
        "  - {name: z_A, frame: A, axis: [0.0, 0.0, 1.0]}",
        "  - {name: rx, type: rotation, frame: A, axis: [1.0, 0.0, 0.0]}",
        "  - {name: ry, type: rotation, frame: A, axis: [0.0, 1.0, 0.0]}",
        "  - {name: rz, type: rotation, frame: A, axis: [0.0, 0.0, 1.0]}",
    ]
    lines += trajectory_yaml(POSE_TRAJECTORY, "A on a 0.05 m circle with +-0.04 m heave; the platform turns +-0.12 rad about x, y and +-0.15 rad about z")
    lines += home_yaml("the start of the trajectory, task " + yaml_list(np.round(x0, 6)) + " (m, rad); tight Newton on this URDF",
                       pose_home_joints(urdf))
    lines += notes_yaml([
        "the Gough-Stewart of stewart.yaml with the platform pose as task coordinates: the position of A and the rotation vector (README.md)",
        "geometry and inertias are documented, plausible values (README.md), not a manufacturer's data",
        "f = 6: every leg has six joints, there are no virtual joints and no constraint intensities F_c",
        "the S and U internals beyond the U cross are massless; gravity (0, 0, -9.81) m/s^2 in K, z up",
    ])
    return "\n".join(lines) + "\n"


def files() -> dict[str, str]:
    urdf = build_urdf()
    return {f"{STEM}.urdf": urdf, f"{STEM}.yaml": build_sidecar(urdf), f"{STEM}_pose.yaml": build_pose_sidecar(urdf)}


def main(argv: list[str] | None = None) -> int:
    return generator_main(argv, "Gough-Stewart", FOLDER, files)


if __name__ == "__main__":
    raise SystemExit(main())
