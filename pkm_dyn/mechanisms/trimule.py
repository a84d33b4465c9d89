r"""The TriMule R(2RPS-RP)-UPS parallel mechanism as data: Table 1, Table 2, the body frames of
method.md, its closed-form inverse kinematics, and the generator of ``urdf/trimule/*``.

Nothing here is used by either solver: the solvers read the generated URDF + sidecar. The closed
form is a reference for tests (docs/method.md, "The TriMule R(2RPS-RP)-UPS example").

Frame K: origin O where the base revolute axis (x) meets the passive limb's revolute axis; z
from the base toward the platform (gravity +z: the robot hangs from its base).
Platform orientation ``R = Rx(alpha) Ry(beta)``; ``s = R z`` points from O to A, ``|OA|`` is the
stroke of the passive limb's P joint.
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..description.schema import SCHEMA_MODELINE
from ..description.transforms import matrix_to_rpy

# ---- Table 1 (m) and docs/method.md layout ----------------------------------------------------------
AA_I_M = 0.135  # |A A_i|, i = 1, 2, 3
BB_1_M = 0.555  # |B B_1|
BB_23_M = 0.32  # |B B_2| = |B B_3|
B_POINTS_M = {1: np.array([0.0, -BB_1_M, 0.0]), 2: np.array([BB_23_M, 0.0, 0.0]), 3: np.array([-BB_23_M, 0.0, 0.0])}
A_OFFSETS_M = {1: np.array([0.0, -AA_I_M, 0.0]), 2: np.array([AA_I_M, 0.0, 0.0]), 3: np.array([-AA_I_M, 0.0, 0.0])}
#: docs/method.md assumption: the rod's centre of mass lies on the limb axis 0.40 m from the S centre.
ROD_COM_TO_S_M = 0.40
GRAVITY_M_S2 = (0.0, 0.0, 9.81)

# ---- Table 2: mass [kg], inertia at the centre of mass in the body frame [kg m^2], r_C [m] ------
@dataclass(frozen=True)
class BodyData:
    mass_kg: float
    inertia_diag_kg_m2: tuple[float, float, float]
    com_m: tuple[float, float, float]
    #: products of inertia (ixy, ixz, iyz) [kg m^2]; zero in Table 2, set in the "full" variant
    products_kg_m2: tuple[float, float, float] = (0.0, 0.0, 0.0)


U_CROSS = BodyData(14.449, (0.059, 0.123, 0.168), (0.0, 0.0, 0.0))
CYLINDER = BodyData(31.071, (4.541, 4.538, 0.062), (0.0, 0.0, -0.178))
ROD = BodyData(11.449, (0.865, 0.865, 0.007), (0.0, 0.0, 0.0))
ROTARY_FRAME = BodyData(115.870, (1.172, 8.106, 8.628), (0.0, 0.0, 0.0))
SLEEVE = BodyData(14.329, (0.126, 0.086, 0.115), (0.0, 0.0, 0.0))
PLATFORM = BodyData(80.077, (16.066, 16.043, 0.638), (0.0, 0.0, -0.453))

# ---- what the "full" (commercial-style) variant puts back; documented in urdf/trimule/README.md -
#: products of inertia (ixy, ixz, iyz) of the active-limb bodies [kg m^2]: an off-axis motor on the
#: cylinder, an off-centre clevis on the U cross, a keyed nut on the rod.
FULL_PRODUCTS = {"ucross": (0.004, -0.003, 0.002), "cylinder": (0.012, 0.035, -0.020), "rod": (0.002, 0.006, 0.004)}
#: the S joints as three revolutes (x, y, z of a gimbal frame) with internal bodies; the last one
#: (socket) is welded to the platform.
S_BODIES = (
    ("a", BodyData(0.9, (4.0e-4, 4.0e-4, 3.0e-4), (0.0, 0.0, 0.0))),
    ("b", BodyData(0.6, (2.5e-4, 2.0e-4, 2.0e-4), (0.0, 0.0, 0.0))),
    ("c", BodyData(0.8, (6.0e-4, 6.0e-4, 5.0e-4), (0.0, 0.0, 0.01))),
)
#: lead-screw drive of each active limb: lead [m/rev], rotor and screw inertia [kg m^2].
SCREW_LEAD_M = 0.025
ROTOR_INERTIA_KG_M2 = 5.0e-5
SCREW_INERTIA_KG_M2 = 7.0e-5
#: reflected inertia on the prismatic actuator: J (2 pi / lead)^2 [kg]
REFLECTED_INERTIA_KG = (ROTOR_INERTIA_KG_M2 + SCREW_INERTIA_KG_M2) * (2.0 * math.pi / SCREW_LEAD_M) ** 2


@dataclass(frozen=True)
class FullParameters:
    """What the ``full`` variant puts back, as parameters (the paper-level sensitivity study,
    :mod:`pkm_dyn.harness.study`, generates variants from them). The defaults are the shipped
    ``trimule_full`` files.

    Attributes:
        s_joint_mass_kg: mass of one S joint's three internal bodies together [kg] (> 0).
        socket_share: the part of that mass in the socket (body c), the body welded to the
            platform (0 < share < 1); the rest is split between bodies a and b as 0.9 : 0.6.
        screw_lead_m: lead of each active limb's screw [m/rev] (> 0).
        rotor_inertia_kg_m2, screw_inertia_kg_m2: rotor and screw inertia about the screw axis
            [kg m^2] (>= 0); reflected on the prismatic actuator as J (2 pi / lead)^2 [kg].
        gravity_m_s2: gravity along +z of K [m/s^2].
    Each body's inertia scales with its mass (same shape).
    """

    s_joint_mass_kg: float = sum(body.mass_kg for _, body in S_BODIES)
    socket_share: float = S_BODIES[2][1].mass_kg / sum(body.mass_kg for _, body in S_BODIES)
    screw_lead_m: float = SCREW_LEAD_M
    rotor_inertia_kg_m2: float = ROTOR_INERTIA_KG_M2
    screw_inertia_kg_m2: float = SCREW_INERTIA_KG_M2
    gravity_m_s2: float = GRAVITY_M_S2[2]

    def __post_init__(self) -> None:
        checks = (("s_joint_mass_kg", self.s_joint_mass_kg > 0.0), ("socket_share", 0.0 < self.socket_share < 1.0),
                  ("screw_lead_m", self.screw_lead_m > 0.0), ("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2 >= 0.0),
                  ("screw_inertia_kg_m2", self.screw_inertia_kg_m2 >= 0.0), ("gravity_m_s2", True))
        for name, ok in checks:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                bound = {"s_joint_mass_kg": "> 0", "socket_share": "strictly between 0 and 1", "screw_lead_m": "> 0",
                         "rotor_inertia_kg_m2": ">= 0", "screw_inertia_kg_m2": ">= 0", "gravity_m_s2": "finite"}[name]
                raise ValueError(f"TriMule full variant: {name} must be {bound}, got {value!r}")

    @property
    def reflected_inertia_kg(self) -> float:
        """(rotor + screw inertia) (2 pi / lead)^2 [kg] on each prismatic actuator."""
        return (self.rotor_inertia_kg_m2 + self.screw_inertia_kg_m2) * (2.0 * math.pi / self.screw_lead_m) ** 2

    @property
    def mass_ratio(self) -> float:
        """The three S joints' bodies over the platform's mass [-]."""
        return 3.0 * self.s_joint_mass_kg / PLATFORM.mass_kg

    @property
    def socket_mass_kg(self) -> float:
        """The three sockets (welded to the platform) together [kg]."""
        return 3.0 * self.s_joint_mass_kg * self.socket_share

    def s_bodies(self) -> tuple[tuple[str, BodyData], ...]:
        """The S joint's internal bodies (a, b, c = socket) for these parameters."""
        if (self.s_joint_mass_kg, self.socket_share) == (FullParameters.s_joint_mass_kg, FullParameters.socket_share):
            return S_BODIES  # the shipped numbers, bit for bit
        socket = self.s_joint_mass_kg * self.socket_share
        rest = self.s_joint_mass_kg - socket
        a_b = S_BODIES[0][1].mass_kg + S_BODIES[1][1].mass_kg
        masses = (rest * S_BODIES[0][1].mass_kg / a_b, rest * S_BODIES[1][1].mass_kg / a_b, socket)
        return tuple((tag, BodyData(m, tuple(i * m / body.mass_kg for i in body.inertia_diag_kg_m2), body.com_m))
                     for (tag, body), m in zip(S_BODIES, masses))

    def note(self) -> str:
        return (f"S joints in the tree with internal bodies, welded to the platform; products of inertia on active-limb bodies; "
                f"lead {self.screw_lead_m} m, rotor {self.rotor_inertia_kg_m2} kg m^2, screw {self.screw_inertia_kg_m2} kg m^2")

# ---- trajectory (Eq. 11) -------------------------------------------------------------------------
CIRCLE_RADIUS_M = 0.45
CIRCLE_CENTER_M = (0.0, -0.145, 0.75)
DURATION_S = 2.0

# ---- the CSV variant: a pick-and-place cycle given as positions in a file ----------------------------
#: ``trimule_csv.yaml`` is the paper model (it reuses trimule.urdf) on a trajectory read from
#: ``trimule_csv.csv``: positions only, written from these quintic waypoint moves, so the CSV
#: path (spline derivatives) is checked against the analytic moves that made it.
CSV_STEM = "trimule_csv"
#: waypoints of A [m]: from the home (the circle's start) out and back, inside the workspace
CSV_WAYPOINTS_M = ((0.0, 0.305, 0.75), (0.25, 0.0, 0.85), (-0.25, -0.3, 0.70), (0.0, 0.305, 0.75))
CSV_MOVE_DURATIONS_S = (0.8, 1.0, 0.8)
CSV_DWELL_S = 0.2  # at each interior waypoint
#: rows per second: 250 Hz keeps the spline's acceleration error estimate (kinks where a move
#: leaves a dwell) under 1 % of the peak acceleration
CSV_RATE_HZ = 250


def rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


#: rotary frame (x along R1, z along s2, y = z x x) relative to K at alpha = 0
R_ROTARY_0 = rot_x(-math.pi / 2.0)
#: U cross of limb 1 (x along the first U axis, z along the second axis w) at zero angle
R_UCROSS_0 = rot_x(math.pi / 2.0)
#: cylinder (x along the carrying revolute's axis, z along the limb) in its parent frame at zero
#: angle, for the U cross (limb 1) and for the s2-aligned frame (limbs 2, 3)
R_CYL_IN_UCROSS = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
R_CYL_IN_ROTARY = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class TriMulePose:
    """Closed-form inverse kinematics of one platform position (docs/method.md)."""

    A_m: np.ndarray  # reference point A in K [m]
    alpha_rad: float  # R1 angle
    beta_rad: float  # R2 angle
    stroke_m: float  # |OA|
    R_platform: np.ndarray  # Rx(alpha) Ry(beta)
    joints: dict[str, float]  # every tree joint of the paper-model URDF [rad, m]
    limb_lengths_m: dict[int, float]  # |B_i A_i|
    limb_dirs: dict[int, np.ndarray]  # u_i


def inverse_kinematics(A_m: np.ndarray) -> TriMulePose:
    """Joint positions of the paper-model TriMule for reference point ``A_m`` [m] in K."""
    A = np.asarray(A_m, dtype=float)
    stroke = float(np.linalg.norm(A))
    s = A / stroke
    beta = math.asin(float(np.clip(s[0], -1.0, 1.0)))
    alpha = math.atan2(-s[1], s[2])
    R = rot_x(alpha) @ rot_y(beta)
    joints = {"R1": alpha, "R2": beta, "P4": stroke}
    lengths, dirs = {}, {}
    for i in (1, 2, 3):
        Ai = A + R @ A_OFFSETS_M[i]
        d = Ai - B_POINTS_M[i]
        lengths[i] = float(np.linalg.norm(d))
        u = d / lengths[i]
        dirs[i] = u
        joints[f"L{i}_P"] = lengths[i]
    # limb 1: U about x then about w = (x * u)/|x * u|
    u1 = dirs[1]
    phi1 = math.atan2(-u1[1], u1[2])
    R_uc = rot_x(phi1) @ R_UCROSS_0
    u1_c = R_uc.T @ u1
    joints["L1_U1"] = phi1
    joints["L1_U2"] = math.atan2(-u1_c[0], u1_c[1])
    # limbs 2, 3: own revolute coaxial with R1 (= alpha), then R about s2
    R_rot = rot_x(alpha) @ R_ROTARY_0
    for i in (2, 3):
        ui = R_rot.T @ dirs[i]  # in the s2-aligned frame: z = s2, limb in its x-y plane
        joints[f"L{i}_R1"] = alpha
        # cylinder z at angle phi, in the s2-aligned frame: R_CYL_IN_ROTARY Rx(phi) e_z = (sin phi, -cos phi, 0)
        joints[f"L{i}_R"] = math.atan2(ui[0], -ui[1])
    return TriMulePose(A_m=A, alpha_rad=alpha, beta_rad=beta, stroke_m=stroke, R_platform=R, joints=joints,
                       limb_lengths_m=lengths, limb_dirs=dirs)


def home_position() -> np.ndarray:
    """A at the start of the Eq. (11) circle (psi = 0): (x0, y0 + r, z0)."""
    x0, y0, z0 = CIRCLE_CENTER_M
    return np.array([x0, y0 + CIRCLE_RADIUS_M, z0])


# ---- URDF writer ---------------------------------------------------------------------------------
def _fmt(values: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(repr(float(v)) for v in values)


def _inertial_xml(body: BodyData, products: bool) -> str:
    ixx, iyy, izz = body.inertia_diag_kg_m2
    ixy, ixz, iyz = body.products_kg_m2 if products else (0.0, 0.0, 0.0)
    return (
        f'    <inertial>\n      <origin xyz="{_fmt(body.com_m)}" rpy="0 0 0"/>\n'
        f'      <mass value="{body.mass_kg!r}"/>\n'
        f'      <inertia ixx="{ixx!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyy="{iyy!r}" iyz="{iyz!r}" izz="{izz!r}"/>\n'
        "    </inertial>\n"
    )


class _Urdf:
    def __init__(self, name: str) -> None:
        self.parts = [f'<?xml version="1.0"?>\n<!-- GENERATED by pkm_dyn.mechanisms.trimule: edit the generator, not this file, or regenerate with\n     python -m pkm_dyn.mechanisms.trimule urdf/trimule -->\n<robot name={quoteattr(name)}>\n']

    def link(self, name: str, body: BodyData | None = None, products: bool = False, comment: str = "") -> None:
        if comment:
            self.parts.append(f"  <!-- {comment} -->\n")
        if body is None:
            self.parts.append(f'  <link name="{name}"/>\n')
        else:
            self.parts.append(f'  <link name="{name}">\n{_inertial_xml(body, products)}  </link>\n')

    def joint(self, name: str, jtype: str, parent: str, child: str, xyz=(0.0, 0.0, 0.0), R: np.ndarray | None = None,
              axis=(1.0, 0.0, 0.0), limits: tuple[float, float] | None = None) -> None:
        rpy = matrix_to_rpy(np.eye(3) if R is None else R)
        text = (f'  <joint name="{name}" type="{jtype}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
                f'    <origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>\n')
        if jtype != "fixed":
            text += f'    <axis xyz="{_fmt(axis)}"/>\n'
            lo, hi = limits if limits is not None else ((-math.pi, math.pi) if jtype == "revolute" else (0.0, 2.0))
            text += f'    <limit lower="{lo!r}" upper="{hi!r}" effort="1e5" velocity="10"/>\n'
        self.parts.append(text + "  </joint>\n")

    def text(self) -> str:
        return "".join(self.parts) + "</robot>\n"


VARIANTS = ("paper", "shared_frame", "full")
FILE_STEMS = {"paper": "trimule", "shared_frame": "trimule_shared_frame", "full": "trimule_full"}


def _with_products(body: BodyData, key: str) -> BodyData:
    return BodyData(body.mass_kg, body.inertia_diag_kg_m2, body.com_m, FULL_PRODUCTS[key])


def build_urdf(variant: str = "paper", parameters: FullParameters | None = None) -> str:
    """URDF text of a TriMule variant: ``paper`` (independent chains, the paper's model),
    ``shared_frame`` (limbs 2, 3 hang from the rotary frame: the physical topology), ``full``
    (paper topology with S-joint bodies in the tree, products of inertia; ``parameters`` set
    what it puts back, default :class:`FullParameters` ()."""
    if parameters is not None and variant != "full":
        raise ValueError("parameters apply to the full variant only")
    parameters = parameters if parameters is not None else FullParameters()
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}")
    full = variant == "full"
    home = inverse_kinematics(home_position())
    u = _Urdf(f"trimule_{variant}")
    u.link("base", comment="frame K: origin O, x along R1, z from the base toward the platform")
    # passive limb 4
    u.link("rotary_frame", ROTARY_FRAME, comment="Table 2 iv: body 1 of limb 4; x along R1, z along s2")
    u.joint("R1", "revolute", "base", "rotary_frame", R=R_ROTARY_0, axis=(1.0, 0.0, 0.0))
    u.link("sleeve", SLEEVE, comment="Table 2 v: body 2 of limb 4; orientation Rx(alpha) Ry(beta), y along s2, z along s")
    u.joint("R2", "revolute", "rotary_frame", "sleeve", R=R_ROTARY_0.T, axis=(0.0, 1.0, 0.0))
    u.link("platform", PLATFORM, comment="Table 2 vi: platform, rigid with the slider; origin A")
    u.joint("P4", "prismatic", "sleeve", "platform", axis=(0.0, 0.0, 1.0), limits=(0.3, 1.6))
    u.link("A", comment="reference point A (massless frame)")
    u.joint("A_frame", "fixed", "platform", "A")
    for i in (1, 2, 3):
        u.link(f"platform_S{i}", comment=f"S{i} centre on the platform (massless frame)")
        u.joint(f"platform_S{i}_frame", "fixed", "platform", f"platform_S{i}", xyz=A_OFFSETS_M[i])
    # active limbs
    cyl = _with_products(CYLINDER, "cylinder") if full else CYLINDER
    rod = _with_products(ROD, "rod") if full else ROD
    for i in (1, 2, 3):
        if i == 1:
            u.link("L1_ucross", _with_products(U_CROSS, "ucross") if full else U_CROSS,
                   products=full, comment="Table 2 i: U cross of limb 1; x along base x, z along w")
            u.joint("L1_U1", "revolute", "base", "L1_ucross", xyz=B_POINTS_M[1], R=R_UCROSS_0, axis=(1.0, 0.0, 0.0))
            u.link("L1_cylinder", cyl, products=full, comment="Table 2 ii: cylinder; origin B1, x along w, z along u1")
            u.joint("L1_U2", "revolute", "L1_ucross", "L1_cylinder", R=R_CYL_IN_UCROSS, axis=(1.0, 0.0, 0.0))
        else:
            if variant == "shared_frame":
                parent = "rotary_frame"
            else:
                parent = f"L{i}_base"
                u.link(parent, comment=f"massless: limb {i}'s own revolute coaxial with R1 (paper model)")
                u.joint(f"L{i}_R1", "revolute", "base", parent, xyz=B_POINTS_M[i], R=R_ROTARY_0, axis=(1.0, 0.0, 0.0))
            u.link(f"L{i}_cylinder", cyl, products=full, comment=f"Table 2 ii: cylinder of limb {i}; x along s2, z along u{i}")
            xyz = B_POINTS_M[i] if variant == "shared_frame" else (0.0, 0.0, 0.0)
            # B_i in the rotary frame: the rotary frame's x is the base x, so B_i keeps its coordinates
            u.joint(f"L{i}_R", "revolute", parent, f"L{i}_cylinder", xyz=xyz, R=R_CYL_IN_ROTARY, axis=(1.0, 0.0, 0.0))
        u.link(f"L{i}_rod", rod, products=full, comment=f"Table 2 iii: rod of limb {i}; origin at its centre of mass")
        u.joint(f"L{i}_P", "prismatic", f"L{i}_cylinder", f"L{i}_rod", xyz=(0.0, 0.0, -ROD_COM_TO_S_M), axis=(0.0, 0.0, 1.0),
                limits=(0.4, 1.8))
        u.link(f"L{i}_S_rod", comment=f"S{i} centre on the rod (massless frame)")
        u.joint(f"L{i}_S_rod_frame", "fixed", f"L{i}_rod", f"L{i}_S_rod", xyz=(0.0, 0.0, ROD_COM_TO_S_M))
        if full:
            # S joint kept in the tree: three revolutes of a gimbal whose zero is the home pose of
            # the platform relative to the rod, so the last body is welded to the platform.
            R_rod = _rod_rotation(home, i)
            R_rel = R_rod.T @ home.R_platform
            parent = f"L{i}_S_rod"
            for k, ((tag, body), axis) in enumerate(zip(parameters.s_bodies(), ((1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0)))):
                child = f"L{i}_S{tag}"
                u.link(child, body, comment=f"S{i} internal body {tag} (mass the paper neglects)")
                u.joint(f"L{i}_S{tag}_joint", "revolute", parent, child, R=R_rel if k == 0 else None, axis=axis)
                parent = child
    return u.text()


def _rod_rotation(pose: TriMulePose, i: int) -> np.ndarray:
    """Orientation of limb i's cylinder/rod frame in K at ``pose``."""
    q = pose.joints
    if i == 1:
        return rot_x(q["L1_U1"]) @ R_UCROSS_0 @ R_CYL_IN_UCROSS @ rot_x(q["L1_U2"])
    return rot_x(q[f"L{i}_R1"]) @ R_ROTARY_0 @ R_CYL_IN_ROTARY @ rot_x(q[f"L{i}_R"])


def home_joints(variant: str) -> dict[str, float]:
    joints = dict(inverse_kinematics(home_position()).joints)
    if variant == "shared_frame":
        for i in (2, 3):
            joints.pop(f"L{i}_R1")
    if variant == "full":
        for i in (1, 2, 3):
            for tag, _ in S_BODIES:
                joints[f"L{i}_S{tag}_joint"] = 0.0
    return joints


def csv_waypoints():
    """The analytic trajectory the CSV variant's file samples (a :class:`pkm_dyn.trajectory.Waypoints`)."""
    from ..trajectory import waypoints

    return waypoints(CSV_WAYPOINTS_M, law="quintic", segment_duration_s=CSV_MOVE_DURATIONS_S, dwell_s=CSV_DWELL_S)


def build_csv_trajectory() -> str:
    """``trimule_csv.csv``: time and the position of A at CSV_RATE_HZ (12 significant digits:
    rounding 1e-12 of the values, far below the spline's derivative error)."""
    from ..trajectory import sample

    moves = csv_waypoints()
    rows = int(round(moves.duration_s * CSV_RATE_HZ)) + 1
    samples = sample(moves, rows)
    lines = ["# GENERATED by pkm_dyn.mechanisms.trimule: the position of A [m] on quintic moves through "
             + " -> ".join(f"({', '.join(f'{v:g}' for v in p)})" for p in CSV_WAYPOINTS_M)
             + f", {CSV_DWELL_S:g} s dwells; positions only (pkm-dyn derives velocities and accelerations)",
             "time [s],x_A [m],y_A [m],z_A [m]"]
    lines += [",".join(f"{v:.12g}" for v in (t, *x)) for t, x in zip(samples.time_s, samples.position)]
    return "\n".join(lines) + "\n"


def build_sidecar(variant: str = "paper", csv: bool = False, parameters: FullParameters | None = None) -> str:
    """YAML sidecar text for a TriMule variant; ``csv``: the CSV variant (the paper model on
    ``trimule_csv.csv``); ``parameters``: the full variant's, as :func:`build_urdf`."""
    if parameters is not None and variant != "full":
        raise ValueError("parameters apply to the full variant only")
    parameters = parameters if parameters is not None else FullParameters()
    stem = FILE_STEMS[variant]
    full = variant == "full"
    if csv and variant != "paper":
        raise ValueError("the CSV variant is the paper model")
    name = "paper model" if variant == "paper" else variant.replace("_", " ")
    lines = [
        SCHEMA_MODELINE,
        f"# GENERATED by pkm_dyn.mechanisms.trimule (variant {variant!r}{', CSV trajectory' if csv else ''}); see README.md in this folder.",
        f"name: TriMule R(2RPS-RP)-UPS ({name}{', pick-and-place cycle from a CSV file' if csv else ''})",
        f"urdf: {stem}.urdf",
        "base_link: base",
        "platform: {link: platform, reference_frame: A}",
        f"gravity_m_s2: [{', '.join(repr(g) for g in (0.0, 0.0, parameters.gravity_m_s2))}]  # docs/method.md: z points down, the robot hangs from its base",
        "actuated_joints:  # the lead-screw limbs; label: the name figures and tables show",
        "  - {joint: L1_P, label: limb 1 actuator}",
        "  - {joint: L2_P, label: limb 2 actuator}",
        "  - {joint: L3_P, label: limb 3 actuator}",
    ]
    if full:
        lines.append(f"armature:  # reflected lead-screw + rotor inertia J (2 pi / lead)^2 [kg]")
        for i in (1, 2, 3):
            lines.append(f"  L{i}_P: {parameters.reflected_inertia_kg!r}")
    lines.append("closures:")
    for i in (1, 2, 3):
        if full:
            lines.append(f"  - {{name: S{i}, type: weld, frame1: L{i}_Sc, frame2: platform_S{i}}}")
        else:
            lines.append(f"  - {{name: S{i}, type: point, frame1: L{i}_S_rod, frame2: platform_S{i}}}")
    lines += [
        "limbs:",
        "  - {name: limb1, closure: S1}",
        "  - {name: limb2, closure: S2}",
        "  - {name: limb3, closure: S3}",
        "  - name: limb4",
        "    virtual_joints:  # docs/method.md: R about c = (x * s2)/|x * s2| through O, P along s2, P along n = s2 * s",
        "      - {name: Mc, type: revolute, link: rotary_frame, axis: [0.0, -1.0, 0.0], point_m: [0.0, 0.0, 0.0],",
        "         label: constraint couple about c}",
        "      - {name: Fs2, type: prismatic, link: rotary_frame, axis: [0.0, 0.0, 1.0], label: constraint force along s2}",
        "      - {name: Fn, type: prismatic, link: sleeve, axis: [1.0, 0.0, 0.0], label: constraint force along n}",
    ]
    if variant == "shared_frame":
        lines.append("body_owners: {rotary_frame: limb4}  # on the chains of limbs 2, 3 and 4; the paper moves it with limb 4")
    if full:
        lines.append("s_joint_bodies: [" + ", ".join(f"L{i}_S{tag}" for i in (1, 2, 3) for tag, _ in S_BODIES) + "]")
    lines += [
        "task_coordinates:  # the position of A in K [m]",
        "  - {name: x_A, frame: A, axis: [1.0, 0.0, 0.0]}",
        "  - {name: y_A, frame: A, axis: [0.0, 1.0, 0.0]}",
        "  - {name: z_A, frame: A, axis: [0.0, 0.0, 1.0]}",
    ]
    if csv:
        lines += [
            "trajectory:  # positions of A from a CSV file (derivatives: quintic spline); the file's rows are the samples",
            "  type: file",
            f"  path: {CSV_STEM}.csv",
        ]
    else:
        lines += [
            "trajectory:  # Eq. (11): x = -r sin(psi) + x0, y = r cos(psi) + y0, z = z0; psi cycloidal (docs/method.md)",
            "  type: circle",
            f"  center: [{', '.join(repr(c) for c in CIRCLE_CENTER_M)}]",
            f"  radius_m: {CIRCLE_RADIUS_M!r}",
            f"  duration_s: {DURATION_S!r}",
            "  samples: 1001",
        ]
    lines += [
        "home:  # A at the start of the circle, (0, 0.305, 0.75) m; closed-form inverse kinematics",
    ]
    for name, value in home_joints(variant).items():
        lines.append(f"  {name}: {value!r}")
    notes = [
        "rod centre of mass on the limb axis 0.40 m from the S centre toward the base (docs/method.md assumption)",
        "gravity (0, 0, +9.81) m/s^2 in K, z pointing down (docs/method.md assumption)",
    ]
    if csv:
        notes.append(f"trajectory: {CSV_STEM}.csv, quintic moves of A through {len(CSV_WAYPOINTS_M)} waypoints with "
                     f"{CSV_DWELL_S:g} s dwells, {CSV_RATE_HZ} rows per second, positions only")
    else:
        notes.append("motion rule psi(t) = 2 pi (t/T - sin(2 pi t/T)/(2 pi)), T = 2 s unless --duration says otherwise "
                     "(docs/method.md assumption)")
    if variant == "paper":
        notes.append("limbs 2 and 3 start with their own massless revolute coaxial with R1; the rotary frame's inertia sits on limb 4 (paper model)")
    if variant == "shared_frame":
        notes.append("limbs 2 and 3 hang from the rotary frame, so each RPS point closure has one statically indeterminate row "
                     "(its force along s2); F_a is unchanged, F_c components Mc and Fs2 are indeterminate")
    if full:
        notes.append(parameters.note())
        if parameters != FullParameters():
            notes.append(f"generated for the sensitivity study: S-joint bodies {parameters.s_joint_mass_kg!r} kg per joint "
                         f"(mass ratio {parameters.mass_ratio:.4g} of the platform), socket share {parameters.socket_share:.4g}, "
                         f"gravity {parameters.gravity_m_s2!r} m/s^2 along +z")
    lines.append("notes:")
    lines += [f"  - {json.dumps(note)}" for note in notes]  # JSON strings are YAML strings: no ': ' surprises
    return "\n".join(lines) + "\n"


# ---- the loaded TriMule: the paper model with a tool payload and a drilling wrench ------------
#: Drilling estimate for the loaded description (documented in urdf/trimule/README.md): a 12 mm
#: twist drill (118 deg point, kappa_r = 59 deg) at feed f_n = 0.2 mm/rev in steel of specific
#: cutting force k_c = 2000 N/mm^2, with the usual drilling formulas: thrust
#: F_f = 0.5 k_c (D/2) f_n sin(kappa_r) and torque M_c = k_c f_n D^2 / 8000 [N m, D in mm].
DRILL_DIAMETER_MM = 12.0
DRILL_FEED_MM_PER_REV = 0.2
DRILL_KC_N_PER_MM2 = 2000.0
DRILL_KAPPA_RAD = math.radians(59.0)
DRILL_THRUST_N = 0.5 * DRILL_KC_N_PER_MM2 * (DRILL_DIAMETER_MM / 2.0) * DRILL_FEED_MM_PER_REV * math.sin(DRILL_KAPPA_RAD)
DRILL_TORQUE_N_M = DRILL_KC_N_PER_MM2 * DRILL_FEED_MM_PER_REV * DRILL_DIAMETER_MM ** 2 / 8000.0
#: Tool payload on frame A: a spindle attachment modelled as a solid cylinder (radius 0.06 m,
#: length 0.30 m, 25 kg) on the tool axis, its centre of mass 0.12 m beyond A along the tool z.
PAYLOAD_MASS_KG = 25.0
PAYLOAD_COM_M = (0.0, 0.0, 0.12)
PAYLOAD_RADIUS_M = 0.06
PAYLOAD_LENGTH_M = 0.30


def build_loaded_sidecar() -> str:
    """The sidecar ``trimule_loaded.yaml``: the paper model (``trimule.urdf``) with a tool payload
    on frame A, a constant drilling wrench at A in the tool frame (the workpiece pushes the drill
    back along -z and resists its rotation about +z), and lead-screw transmissions."""
    base = build_sidecar("paper")
    head, notes = base.split("notes:\n")
    head = head.replace("(variant 'paper')", "(loaded: the paper model with a payload and a drilling wrench)")
    head = head.replace("name: TriMule R(2RPS-RP)-UPS (paper model)", "name: TriMule R(2RPS-RP)-UPS (paper model, drilling)")
    m, r, length = PAYLOAD_MASS_KG, PAYLOAD_RADIUS_M, PAYLOAD_LENGTH_M
    ixx = m * (3.0 * r * r + length * length) / 12.0
    izz = m * r * r / 2.0
    lines = [
        "payload:  # spindle attachment: a solid cylinder on the tool axis (urdf/trimule/README.md)",
        "  frame: A",
        f"  mass_kg: {m!r}",
        f"  com_m: [{', '.join(repr(c) for c in PAYLOAD_COM_M)}]",
        f"  inertia_kg_m2: {{ixx: {ixx!r}, iyy: {ixx!r}, izz: {izz!r}}}",
        "process_wrench:  # drilling: thrust F_f = 0.5 k_c (D/2) f_n sin(kappa_r), torque M_c = k_c f_n D^2 / 8000",
        "  frame: A",
        "  expressed_in: tool",
        f"  force_N: [0.0, 0.0, {-DRILL_THRUST_N!r}]",
        f"  moment_N_m: [0.0, 0.0, {-DRILL_TORQUE_N_M!r}]",
        f"transmission:  # ball screws of lead {SCREW_LEAD_M} m/rev, rotor {ROTOR_INERTIA_KG_M2} kg m^2 (as trimule_full)",
    ]
    for i in (1, 2, 3):
        lines.append(f"  L{i}_P: {{lead_m_per_rev: {SCREW_LEAD_M!r}, rotor_inertia_kg_m2: {ROTOR_INERTIA_KG_M2!r}}}")
    extra = [
        f"tool payload {m} kg on frame A, centre of mass {PAYLOAD_COM_M} m, a solid cylinder r = {r} m, L = {length} m (assumption)",
        f"drilling wrench at A in the tool frame: thrust {DRILL_THRUST_N:.1f} N along -z, torque {DRILL_TORQUE_N_M:.2f} N m about -z: "
        f"D = {DRILL_DIAMETER_MM:g} mm, f_n = {DRILL_FEED_MM_PER_REV:g} mm/rev, k_c = {DRILL_KC_N_PER_MM2:g} N/mm^2, kappa_r = 59 deg (assumption)",
    ]
    return head + "\n".join(lines) + "\nnotes:\n" + notes + "".join(f"  - {json.dumps(note)}\n" for note in extra)


def write_all(folder: Path) -> list[Path]:
    """Write every variant's URDF and sidecar into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for variant in VARIANTS:
        stem = FILE_STEMS[variant]
        for suffix, text in ((".urdf", build_urdf(variant)), (".yaml", build_sidecar(variant))):
            path = folder / f"{stem}{suffix}"
            path.write_text(text)
            written.append(path)
    path = folder / "trimule_loaded.yaml"  # reuses trimule.urdf
    path.write_text(build_loaded_sidecar())
    written.append(path)
    for path, text in ((folder / f"{CSV_STEM}.yaml", build_sidecar("paper", csv=True)),
                       (folder / f"{CSV_STEM}.csv", build_csv_trajectory())):
        path.write_text(text)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Regenerate the TriMule URDFs and sidecars")
    parser.add_argument("folder", nargs="?", default="urdf/trimule")
    args = parser.parse_args(argv)
    for path in write_all(Path(args.folder)):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
