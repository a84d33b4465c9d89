r"""Shared helpers of the mechanism generators (``tricept``, ``three_rps``, ``stewart``,
``exechon``): rigid-body inertias from simple solids, a URDF writer, sidecar formatting, and a
tight Newton that assembles a description's home configuration on the URDF as written.

Nothing here is used by either solver. The generators produce plain data (URDF + YAML sidecar);
the solvers read only that data.

Conventions: SI units; a rotation ``R`` maps child-frame coordinates to parent-frame coordinates;
inertias are about the centre of mass, in the link frame's axes [kg m^2].
"""
from __future__ import annotations

import argparse
import json

import math
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..description.model import Joint
from ..description.transforms import matrix_to_rpy, rotation_log
from ..description.tree import depth_first_joints, link_placements
from ..description.urdf_reader import read_urdf


# ---- rigid-body inertia ------------------------------------------------------------------------
@dataclass(frozen=True)
class BodyInertia:
    """Mass properties of one link, in that link's frame.

    Attributes:
        mass_kg: mass [kg].
        com_m: centre of mass in the link frame [m], shape (3,).
        inertia_kg_m2: inertia tensor about the centre of mass, link-frame axes [kg m^2], (3, 3).
    """

    mass_kg: float
    com_m: tuple[float, float, float]
    inertia_kg_m2: tuple[tuple[float, float, float], ...]

    @property
    def inertia(self) -> np.ndarray:
        return np.array(self.inertia_kg_m2, dtype=float)

    def check(self, name: str) -> None:
        """Raise ValueError unless the body is physically valid (mass > 0, symmetric positive
        definite inertia whose principal moments obey the triangle inequality)."""
        I = self.inertia
        if not self.mass_kg > 0.0:
            raise ValueError(f"{name}: mass {self.mass_kg} kg must be positive")
        if not np.allclose(I, I.T, rtol=0.0, atol=1e-14):
            raise ValueError(f"{name}: inertia is not symmetric")
        a, b, c = np.linalg.eigvalsh(I)
        if a <= 0.0 or a + b < c * (1.0 - 1e-12):
            raise ValueError(f"{name}: principal moments {a, b, c} are not those of a rigid body")


def _round(value: float) -> float:
    """Round to 6 significant digits so that the URDF shows readable numbers."""
    return float(f"{value:.6g}")


def make_body(mass_kg: float, com_m: Sequence[float], inertia_kg_m2: np.ndarray) -> BodyInertia:
    """A :class:`BodyInertia` with readable (6-digit) numbers, symmetric by construction."""
    I = np.asarray(inertia_kg_m2, dtype=float)
    I = 0.5 * (I + I.T)
    rows = tuple(tuple(_round(I[i, j]) if abs(I[i, j]) > 1e-12 * abs(I).max() else 0.0 for j in range(3)) for i in range(3))
    return BodyInertia(_round(mass_kg), tuple(_round(c) if abs(c) > 1e-12 else 0.0 for c in com_m), rows)  # type: ignore[arg-type]


def tube_inertia(mass_kg: float, r_out_m: float, r_in_m: float, length_m: float) -> np.ndarray:
    """Hollow circular cylinder along z, about its centre [kg m^2] (r_in = 0: solid)."""
    r2 = r_out_m**2 + r_in_m**2
    axial = 0.5 * mass_kg * r2
    transverse = mass_kg * (3.0 * r2 + length_m**2) / 12.0
    return np.diag([transverse, transverse, axial])


def box_inertia(mass_kg: float, a_m: float, b_m: float, c_m: float) -> np.ndarray:
    """Solid box with edges a, b, c along x, y, z, about its centre [kg m^2]."""
    return mass_kg / 12.0 * np.diag([b_m**2 + c_m**2, a_m**2 + c_m**2, a_m**2 + b_m**2])


@dataclass(frozen=True)
class Part:
    """A solid part of a body: its mass, centre in the body frame [m], inertia about its centre in
    its own axes, and the rotation of its axes in the body frame."""

    mass_kg: float
    center_m: tuple[float, float, float]
    inertia_kg_m2: np.ndarray
    R: np.ndarray | None = None


def combine(parts: Sequence[Part]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it (body axes) of rigidly joined parts
    (parallel-axis theorem)."""
    mass = sum(p.mass_kg for p in parts)
    com = sum(p.mass_kg * np.asarray(p.center_m, dtype=float) for p in parts) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        R = np.eye(3) if p.R is None else p.R
        d = np.asarray(p.center_m, dtype=float) - com
        inertia += R @ p.inertia_kg_m2 @ R.T + p.mass_kg * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


# ---- rotations ---------------------------------------------------------------------------------
def unit(v: Sequence[float]) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def frame_zx(z: Sequence[float], x: Sequence[float]) -> np.ndarray:
    """Rotation whose z column is along ``z`` and x column along the part of ``x`` normal to z."""
    zu = unit(z)
    xv = np.asarray(x, dtype=float)
    xu = unit(xv - (xv @ zu) * zu)
    return np.column_stack([xu, np.cross(zu, xu), zu])


def rot_axis(axis: Sequence[float], angle_rad: float) -> np.ndarray:
    """Rotation about the unit ``axis`` by ``angle_rad`` (Rodrigues)."""
    x, y, z = unit(axis)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle_rad) * K + (1.0 - math.cos(angle_rad)) * (K @ K)


# ---- URDF text ---------------------------------------------------------------------------------
def fmt(values: Sequence[float]) -> str:
    """Numbers for URDF attributes, exact (``repr``) and with -0.0 written as 0.0."""
    return " ".join(repr(float(v) + 0.0) for v in values)


def yaml_list(values: Sequence[float]) -> str:
    return "[" + ", ".join(repr(float(v) + 0.0) for v in values) + "]"


class UrdfWriter:
    """Accumulate links and joints; ``text()`` returns the URDF.

    Joint origins are given as a position ``xyz`` [m] and a rotation matrix ``R`` (written as
    URDF roll-pitch-yaw)."""

    def __init__(self, robot: str, module: str, folder: str) -> None:
        self.parts = [
            '<?xml version="1.0"?>\n'
            f"<!-- GENERATED by {module}: edit the generator, not this file, or regenerate with\n"
            f"     python -m {module} {folder} -->\n"
            f"<robot name={quoteattr(robot)}>\n"
        ]

    def comment(self, text: str) -> None:
        self.parts.append(f"  <!-- {text} -->\n")

    def link(self, name: str, body: BodyInertia | None = None, comment: str = "") -> None:
        if comment:
            self.comment(comment)
        if body is None:
            self.parts.append(f'  <link name="{name}"/>\n')
            return
        I = body.inertia_kg_m2
        self.parts.append(
            f'  <link name="{name}">\n    <inertial>\n'
            f'      <origin xyz="{fmt(body.com_m)}" rpy="0 0 0"/>\n'
            f'      <mass value="{body.mass_kg!r}"/>\n'
            f'      <inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" '
            f'iyy="{I[1][1]!r}" iyz="{I[1][2]!r}" izz="{I[2][2]!r}"/>\n'
            "    </inertial>\n  </link>\n"
        )

    def joint(self, name: str, jtype: str, parent: str, child: str, xyz: Sequence[float] = (0.0, 0.0, 0.0),
              R: np.ndarray | None = None, axis: Sequence[float] = (1.0, 0.0, 0.0),
              limits: tuple[float, float] | None = None) -> None:
        rpy = matrix_to_rpy(np.eye(3) if R is None else np.asarray(R, dtype=float))
        text = (f'  <joint name="{name}" type="{jtype}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
                f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n')
        if jtype != "fixed":
            text += f'    <axis xyz="{fmt(axis)}"/>\n'
            lo, hi = limits if limits is not None else (-math.pi, math.pi)
            text += f'    <limit lower="{lo!r}" upper="{hi!r}" effort="1e5" velocity="10"/>\n'
        self.parts.append(text + "  </joint>\n")

    def text(self) -> str:
        return "".join(self.parts) + "</robot>\n"


# ---- limb building blocks (frames documented in each mechanism's README) ------------------------
def add_u_joint(u: UrdfWriter, prefix: str, B: np.ndarray, a1: np.ndarray, direction: np.ndarray,
                cross: BodyInertia | None, cylinder: BodyInertia | None, parent: str = "base",
                R_parent: np.ndarray | None = None, B_in_parent: np.ndarray | None = None) -> np.ndarray:
    """A universal joint at ``B`` (first axis ``a1`` fixed in the parent, second axis
    ``a2 = unit(a1 x direction)``) carrying a cylinder whose z is along ``direction``.

    Links ``{prefix}_ucross`` (origin B, x along a1, z along a2) and ``{prefix}_cylinder``
    (origin B, x along a2, z along the limb); joints ``{prefix}_U1`` (about a1), ``{prefix}_U2``
    (about a2). Returns the cylinder's orientation in K at zero joint angles.
    """
    a1 = unit(a1)
    a2 = unit(np.cross(a1, direction))
    R_cross = np.column_stack([a1, np.cross(a2, a1), a2])
    R_cyl = frame_zx(direction, a2)
    Rp = np.eye(3) if R_parent is None else R_parent
    u.link(f"{prefix}_ucross", cross, comment=f"{prefix}: U cross; origin at the U centre, x along the first U axis, z along the second")
    u.joint(f"{prefix}_U1", "revolute", parent, f"{prefix}_ucross", xyz=B if B_in_parent is None else B_in_parent,
            R=Rp.T @ R_cross, axis=(1.0, 0.0, 0.0))
    u.link(f"{prefix}_cylinder", cylinder, comment=f"{prefix}: cylinder; origin at the U centre, x along the second U axis, z along the limb")
    u.joint(f"{prefix}_U2", "revolute", f"{prefix}_ucross", f"{prefix}_cylinder", R=R_cross.T @ R_cyl, axis=(1.0, 0.0, 0.0))
    return R_cyl


def add_rod(u: UrdfWriter, prefix: str, rod: BodyInertia | None, rod_com_to_tip_m: float,
            stroke_limits_m: tuple[float, float], tip_name: str | None = None) -> str:
    """The actuated prismatic joint ``{prefix}_P`` (along the cylinder's z) and the rod
    ``{prefix}_rod`` (origin at its centre of mass on the limb axis, ``rod_com_to_tip_m`` from the
    distal joint centre toward the base; same axes as the cylinder). The joint value is the
    distance from the proximal joint centre to the distal one [m]. Adds the massless frame
    ``tip_name`` (default ``{prefix}_tip``) at the distal joint centre and returns its name."""
    u.link(f"{prefix}_rod", rod, comment=f"{prefix}: rod; origin at its centre of mass, {rod_com_to_tip_m} m from the distal joint centre")
    u.joint(f"{prefix}_P", "prismatic", f"{prefix}_cylinder", f"{prefix}_rod", xyz=(0.0, 0.0, -rod_com_to_tip_m),
            axis=(0.0, 0.0, 1.0), limits=stroke_limits_m)
    tip = tip_name or f"{prefix}_tip"
    u.link(tip, comment=f"{prefix}: distal joint centre on the rod (massless frame)")
    u.joint(f"{tip}_frame", "fixed", f"{prefix}_rod", tip, xyz=(0.0, 0.0, rod_com_to_tip_m))
    return tip


def add_gimbal(u: UrdfWriter, prefix: str, parent: str, xyz_in_parent: Sequence[float], R_parent: np.ndarray,
               R_gimbal: np.ndarray, child: str, child_body: BodyInertia | None, child_comment: str) -> None:
    """A spherical joint kept in the tree: revolutes ``{prefix}_Sa``, ``{prefix}_Sb``,
    ``{prefix}_Sc`` about the x, y, z axes of the frame ``R_gimbal`` (orientation in K at zero),
    through one centre, with massless intermediate links ``{prefix}_Sa_link``, ``{prefix}_Sb_link``.
    The last joint's child ``child`` has its origin at the centre and orientation ``R_gimbal`` at
    zero. Singular only when the Sb angle reaches +-90 deg."""
    u.link(f"{prefix}_Sa_link", comment=f"{prefix}: S joint, first gimbal link (massless)")
    u.joint(f"{prefix}_Sa", "revolute", parent, f"{prefix}_Sa_link", xyz=xyz_in_parent, R=R_parent.T @ R_gimbal, axis=(1.0, 0.0, 0.0))
    u.link(f"{prefix}_Sb_link", comment=f"{prefix}: S joint, second gimbal link (massless)")
    u.joint(f"{prefix}_Sb", "revolute", f"{prefix}_Sa_link", f"{prefix}_Sb_link", axis=(0.0, 1.0, 0.0))
    u.link(child, child_body, comment=child_comment)
    u.joint(f"{prefix}_Sc", "revolute", f"{prefix}_Sb_link", child, axis=(0.0, 0.0, 1.0))


# ---- assembly: a tight Newton on the URDF as written ------------------------------------------
def parse_urdf_text(text: str) -> tuple[dict, dict[str, Joint]]:
    """Links and joints of a URDF given as text (through the package's own reader)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.urdf"
        path.write_text(text)
        _, links, joints = read_urdf(path)
    return links, joints


@dataclass(frozen=True)
class ClosureSpec:
    """``point``: the origins of frame1 and frame2 coincide; ``weld``: the frames coincide."""

    type: str
    frame1: str
    frame2: str


@dataclass(frozen=True)
class TaskSpec:
    """value = axis . (origin of ``frame`` in K) [m]."""

    frame: str
    axis: tuple[float, float, float]


@dataclass(frozen=True)
class OrientationSpec:
    """The orientation of ``frame`` in K equals ``R_K`` (3 equations: the rotation vector of
    ``R_K^T R_frame`` [rad] is zero); used to assemble a home at a given platform orientation."""

    frame: str
    R_K: tuple[tuple[float, float, float], ...]


def _residual(base: str, joints: Mapping[str, Joint], names: Sequence[str], x: np.ndarray,
              closures: Sequence[ClosureSpec], tasks: Sequence[TaskSpec | OrientationSpec],
              targets: np.ndarray) -> np.ndarray:
    placements = link_placements(base, joints, dict(zip(names, x)))
    rows = []
    for c in closures:
        T1, T2 = placements[c.frame1], placements[c.frame2]
        rows.append(T2[:3, 3] - T1[:3, 3])
        if c.type == "weld":
            rows.append(T1[:3, :3] @ rotation_log(T1[:3, :3].T @ T2[:3, :3]))
    positions = [t for t in tasks if isinstance(t, TaskSpec)]
    task_values = np.array([np.asarray(t.axis) @ placements[t.frame][:3, 3] for t in positions])
    rows.append(task_values - targets)
    for t in tasks:
        if isinstance(t, OrientationSpec):
            rows.append(rotation_log(np.asarray(t.R_K).T @ placements[t.frame][:3, :3]))
    return np.concatenate(rows)


def assemble(urdf_text: str, base: str, closures: Sequence[ClosureSpec], tasks: Sequence[TaskSpec | OrientationSpec],
             targets: Sequence[float], start: Mapping[str, float], tol: float = 1e-14,
             max_iter: int = 50) -> dict[str, float]:
    """Joint positions (every moving joint, by name) that close every closure and put the task
    coordinates at ``targets`` (one per :class:`TaskSpec`, in order) and each
    :class:`OrientationSpec` frame at its orientation, by Newton from ``start`` on the URDF as written.

    The Jacobian is a central difference (step 1e-7), so each step gains about nine digits;
    iteration stops when the residual is below ``tol`` [m, rad]. Raises RuntimeError if the
    system is not square or does not converge.
    """
    _, joints = parse_urdf_text(urdf_text)
    names = [j.name for j in depth_first_joints(base, joints) if j.is_moving]
    n_rows = sum(3 if c.type == "point" else 6 for c in closures) + sum(3 if isinstance(t, OrientationSpec) else 1 for t in tasks)
    if n_rows != len(names):
        raise RuntimeError(f"{n_rows} closure + task equations for {len(names)} joints: not a square system")
    x = np.array([float(start.get(n, 0.0)) for n in names])
    goal = np.asarray(targets, dtype=float)
    h = 1e-7
    for _ in range(max_iter):
        r = _residual(base, joints, names, x, closures, tasks, goal)
        if np.abs(r).max() < tol:
            # values below 1e-15 are round-off of an exact zero; writing them as 0 moves no frame by more than 1e-14 m
            return dict(zip(names, (0.0 if abs(v) < 1e-15 else float(v) for v in x)))
        J = np.empty((len(r), len(x)))
        for k in range(len(x)):
            dx = np.zeros_like(x)
            dx[k] = h
            J[:, k] = (_residual(base, joints, names, x + dx, closures, tasks, goal)
                       - _residual(base, joints, names, x - dx, closures, tasks, goal)) / (2.0 * h)
        x = x - np.linalg.solve(J, r)
    raise RuntimeError(f"assembly Newton did not converge: residual {np.abs(r).max():.3e}")


def closure_errors(urdf_text: str, base: str, closures: Sequence[ClosureSpec], q: Mapping[str, float]) -> float:
    """Largest closure error [m, rad] at ``q`` (numpy forward kinematics of the URDF as written)."""
    _, joints = parse_urdf_text(urdf_text)
    placements = link_placements(base, joints, q)
    worst = 0.0
    for c in closures:
        T1, T2 = placements[c.frame1], placements[c.frame2]
        worst = max(worst, float(np.linalg.norm(T2[:3, 3] - T1[:3, 3])))
        if c.type == "weld":
            worst = max(worst, float(np.linalg.norm(rotation_log(T1[:3, :3].T @ T2[:3, :3]))))
    return worst


__all__ = [
    "BodyInertia", "Part", "UrdfWriter", "ClosureSpec", "TaskSpec", "OrientationSpec", "add_gimbal", "add_rod", "add_u_joint",
    "assemble", "box_inertia", "closure_errors",
    "combine", "fmt", "frame_zx", "make_body", "parse_urdf_text", "rot_axis", "tube_inertia", "unit", "yaml_list",
]


def start_of_trajectory(spec: Mapping, dimension: int) -> np.ndarray:
    """Task coordinates at t = 0 of a sidecar ``trajectory`` mapping (where ``home`` must be)."""
    from ..trajectory import trajectory_from_spec

    return trajectory_from_spec(spec, dimension).evaluate(np.array([0.0])).position[0]


def trajectory_yaml(spec: Mapping, comment: str) -> list[str]:
    """Sidecar lines of a ``trajectory`` mapping (lists written exactly)."""
    lines = [f"trajectory:  # {comment}"]
    for key, value in spec.items():
        if isinstance(value, (list, tuple)):
            lines.append(f"  {key}: {yaml_list(value)}")
        elif isinstance(value, float):
            lines.append(f"  {key}: {value!r}")
        else:
            lines.append(f"  {key}: {value}")
    return lines


def write_files(folder: Path, files: Mapping[str, str]) -> list[Path]:
    """Write ``{file name: text}`` into ``folder``; return the paths."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in files.items():
        path = folder / name
        path.write_text(text)
        written.append(path)
    return written


def generator_main(argv: list[str] | None, label: str, folder: str, files: Callable[[], Mapping[str, str]]) -> int:
    """Command line of a description generator: write ``files()`` into a folder (default ``folder``)."""
    parser = argparse.ArgumentParser(description=f"Regenerate the {label} URDF and sidecar")
    parser.add_argument("folder", nargs="?", default=folder)
    args = parser.parse_args(argv)
    for path in write_files(Path(args.folder), files()):
        print(path)
    return 0


def notes_yaml(notes: Sequence[str]) -> list[str]:
    """The sidecar's ``notes`` block, each note a JSON (hence YAML) string: a note containing
    ': ' would otherwise read back as a mapping."""
    return ["notes:"] + [f"  - {json.dumps(note)}" for note in notes]


def home_yaml(comment: str, home: Mapping[str, float]) -> list[str]:
    """The sidecar's ``home`` block: every joint position at full precision [rad, m]."""
    return [f"home:  # {comment}"] + [f"  {name}: {value!r}" for name, value in home.items()]
