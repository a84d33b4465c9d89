"""Read a URDF file into :class:`Link` and :class:`Joint` records, with checks that name the
element at fault. Plain XML (``xml.etree``) so that every error can cite the file, link and joint;
no kinematics happens here and ``pinocchio`` is never imported.

What is refused, each with one line naming the file and the element: a number that is not a
finite decimal or lies beyond the bounds below; a ``<mimic>`` joint; a second ``<inertial>``; a
revolute or prismatic joint without ``<limit>``, a ``<limit>`` without ``effort`` or ``velocity``
(urdfdom, the parser Pinocchio uses, refuses both too), lower > upper; mass properties no rigid
body has (beyond round-off, see :func:`check_inertia`); a graph that is not a tree; a tree deeper
than :data:`MAX_TREE_DEPTH`. ``<visual>``, ``<collision>`` (meshes, ``package://`` URIs),
``<transmission>``, ``<gazebo>`` and other elements are not read: they carry no dynamics.

The reader is iterative throughout (no recursion on the tree), so a deep tree cannot exhaust
Python's stack before it is refused.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

import numpy as np

from ..errors import DescriptionError
from .model import Inertial, Joint, Link
from .transforms import rpy_to_matrix, transform

SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")

#: Largest |coordinate| of an ``<origin xyz>`` [m]. A machine link longer than a kilometre is a
#: unit error (a metre-size machine typed in millimetres exceeds it), and beyond it the round-off
#: of a position (|x| x 2.2e-16 = 2e-13 m) nears the 1e-12 m closure floor the solvers check.
MAX_LENGTH_M = 1e3
#: Largest |angle| of an ``<origin rpy>`` [rad]: no orientation needs more than pi; the bound is
#: the same round-off argument as :data:`MAX_LENGTH_M` (|angle| x 2.2e-16 = 2e-13 rad).
MAX_ANGLE_RAD = 1e3
#: Largest link mass [kg]: a thousand tonnes is beyond any machine's link.
MAX_MASS_KG = 1e6
#: Largest |inertia entry| [kg m^2]: the inertia of the heaviest body (MAX_MASS_KG) at the
#: largest distance (MAX_LENGTH_M), m r^2.
MAX_INERTIA_KG_M2 = MAX_MASS_KG * MAX_LENGTH_M**2
#: An ``<axis xyz>`` is a direction and is normalised; its norm must lie in
#: [MIN_AXIS_NORM, MAX_AXIS_NORM] (below: a zero axis; above: not a direction anyone typed, and
#: near 1e154 the norm itself overflows).
MIN_AXIS_NORM = 1e-12
MAX_AXIS_NORM = 1e6
#: Largest |value| of a ``<limit>`` attribute (lower, upper [m or rad], effort [N or N m],
#: velocity [m/s or rad/s]). 1e16 is the "unlimited" value that sdformat / Gazebo exporters
#: write (example-robot-data's iris uses it); limits are only compared, never multiplied, so any
#: value up to it is harmless, and a larger one is no limit but a corrupted number.
MAX_LIMIT = 1e16
#: Deepest tree accepted (links on the longest path from the root, root excluded). A parallel
#: mechanism's limb has a dozen links or so, and the deepest tree example-robot-data ships (Tiago)
#: 21. Pinocchio 4.1's URDF parser recurses once per link and overflows an 8 MB stack somewhere
#: between 3,000 and 5,000 links deep (a segmentation fault, not an exception): 500 keeps a
#: factor of six below that.
MAX_TREE_DEPTH = 500
#: Round-off tolerance of the inertia checks, relative to the body's inertia scale (see
#: :func:`check_inertia`). URDF exporters print six significant digits or more, so each printed
#: entry is off by up to 5e-7 of the largest; a principal moment combines up to six entries and
#: the triangle inequality three moments, which stays within a few 1e-6; 1e-5 covers that with
#: margin. The smallest genuine violation among the URDFs example-robot-data ships is 1.8e-3 of
#: the body's largest moment (romeo_laas_small's LShoulderYaw_link), and round-off there is
#: below 1e-14, so the tolerance separates the two by decades both ways.
INERTIA_RTOL = 1e-5
#: Length giving the floor of a body's inertia scale, mass x (1 mm)^2 [m]: a principal moment
#: below 1e-5 of that (1e-11 kg m^2 for 1 kg) is round-off of a point mass's zero inertia, not a
#: shape (iCub's head prints moments of +-2e-35 kg m^2 for 1.3 kg).
INERTIA_LENGTH_FLOOR_M = 1e-3

#: A URDF number: a decimal with optional exponent, as urdfdom parses it (no nan, inf, hex or
#: Python's digit underscores).
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def _floats(source: str, text: str | None, count: int, what: str, default: str | None = None,
            bound: float | None = None, unit: str = "") -> np.ndarray:
    """``count`` finite numbers from an attribute, each |value| <= ``bound`` when given."""
    if text is None:
        if default is None:
            raise DescriptionError(source, f"{what}: missing")
        text = default
    tokens = text.split()
    if len(tokens) != count:
        raise DescriptionError(source, f"{what}: {text[:80]!r} is not {count} number{'s' if count > 1 else ''}")
    for token in tokens:
        if not _NUMBER.fullmatch(token):
            raise DescriptionError(source, f"{what}: {token[:40]!r} is not a finite decimal number")
    values = np.array([float(token) for token in tokens], dtype=float)
    if not np.all(np.isfinite(values)):
        raise DescriptionError(source, f"{what}: {text[:80]!r} overflows a double")
    if bound is not None and np.any(np.abs(values) > bound):
        raise DescriptionError(
            source, f"{what}: {text[:80]!r} exceeds the bound |value| <= {bound:g}{' ' + unit if unit else ''}")
    return values


def _one(source: str, element: ET.Element, attribute: str, what: str, bound: float, unit: str) -> float:
    return float(_floats(source, element.get(attribute), 1, f"{what} {attribute}", bound=bound, unit=unit)[0])


def _origin(source: str, element: ET.Element | None, what: str) -> np.ndarray:
    if element is None:
        return np.eye(4)
    xyz = _floats(source, element.get("xyz"), 3, f"{what} <origin xyz>", default="0 0 0", bound=MAX_LENGTH_M, unit="m")
    rpy = _floats(source, element.get("rpy"), 3, f"{what} <origin rpy>", default="0 0 0", bound=MAX_ANGLE_RAD, unit="rad")
    return transform(rpy_to_matrix(rpy), xyz)


def _moments(principal: np.ndarray) -> str:
    return np.array2string(principal, precision=6)


def check_inertia(source: str, link: str, mass_kg: float, inertia: np.ndarray) -> None:
    """Physical validity of a link's mass properties: 0 <= mass <= MAX_MASS_KG, the inertia
    tensor about the centre of mass [kg m^2] symmetric positive semi-definite with principal
    moments obeying the triangle inequality (a + b >= c), both up to round-off.

    Round-off is judged against the body's own inertia scale, the larger of its largest principal
    moment and mass x (1 mm)^2 (:data:`INERTIA_LENGTH_FLOOR_M`), times :data:`INERTIA_RTOL`. A
    point mass (zero inertia) and a thin rod (one zero moment) pass; positive semi-definite,
    not definite, as Pinocchio accepts.
    """
    if not np.isfinite(mass_kg) or mass_kg < 0.0:
        raise DescriptionError(source, f"link {link!r}: mass {mass_kg} kg is negative or not finite")
    if mass_kg > MAX_MASS_KG:
        raise DescriptionError(source, f"link {link!r}: mass {mass_kg:g} kg exceeds the bound {MAX_MASS_KG:g} kg")
    if not np.all(np.isfinite(inertia)):
        raise DescriptionError(source, f"link {link!r}: inertia tensor is not finite")
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(inertia).max())):
        raise DescriptionError(source, f"link {link!r}: inertia tensor is not symmetric")
    if not np.any(inertia):
        return  # a point mass (or a massless frame)
    principal = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    scale = max(float(np.abs(principal).max()), mass_kg * INERTIA_LENGTH_FLOOR_M**2)
    tol = INERTIA_RTOL * scale
    if principal[0] < -tol:
        raise DescriptionError(
            source,
            f"link {link!r}: inertia tensor is not positive semi-definite: principal moments {_moments(principal)} "
            f"kg m^2, the smallest below zero by {-principal[0] / scale:.3g} of the body's inertia scale "
            f"(round-off tolerance {INERTIA_RTOL:g}); no rigid body has it",
        )
    a, b, c = principal  # ascending: the binding inequality is a + b >= c
    if a + b < c - tol:
        raise DescriptionError(
            source,
            f"link {link!r}: principal moments {_moments(principal)} kg m^2 break the triangle inequality "
            f"by {(c - a - b) / scale:.3g} of the largest (round-off tolerance {INERTIA_RTOL:g}); no rigid body has them",
        )


def _inertial_values(source: str, link_name: str, element: ET.Element) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass [kg], centre of mass in the link frame [m], inertia about it in link axes [kg m^2])."""
    what = f"link {link_name!r} <inertial>"
    T_L_C = _origin(source, element.find("origin"), what)
    mass_el = element.find("mass")
    if mass_el is None:
        raise DescriptionError(source, f"{what}: no <mass>")
    mass = _one(source, mass_el, "value", f"{what} <mass", MAX_MASS_KG, "kg")
    inertia_el = element.find("inertia")
    if inertia_el is None:
        raise DescriptionError(source, f"{what}: no <inertia>")
    values = {}
    for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        if key not in inertia_el.attrib:
            raise DescriptionError(
                source, f"{what} <inertia>: no {key} attribute (URDF requires all six; urdfdom, and Pinocchio with it, "
                "would silently drop the whole tensor)")
        values[key] = _one(source, inertia_el, key, f"{what} <inertia", MAX_INERTIA_KG_M2, "kg m^2")
    inertia_C = np.array(
        [
            [values["ixx"], values["ixy"], values["ixz"]],
            [values["ixy"], values["iyy"], values["iyz"]],
            [values["ixz"], values["iyz"], values["izz"]],
        ]
    )
    R_L_C = T_L_C[:3, :3]
    return mass, T_L_C[:3, 3], R_L_C @ inertia_C @ R_L_C.T


def _limits(source: str, name: str, jtype: str, element: ET.Element) -> tuple[float | None, float | None, float | None, float | None]:
    """(lower, upper, effort, velocity) of a joint; lower/upper only for revolute and prismatic."""
    limit_el = element.find("limit")
    if limit_el is None:
        if jtype in ("revolute", "prismatic"):
            raise DescriptionError(
                source, f"joint {name!r}: a {jtype} joint needs <limit lower=... upper=... effort=... velocity=...> "
                "(URDF requires it; urdfdom, and Pinocchio with it, refuses the file otherwise)")
        return None, None, None, None
    what = f"joint {name!r} <limit"
    unit = "m" if jtype == "prismatic" else "rad"
    bounds = {}
    for key in ("lower", "upper"):
        bounds[key] = _one(source, limit_el, key, what, MAX_LIMIT, unit) if limit_el.get(key) is not None else None
    rates = {}
    for key, rate_unit in (("effort", "N" if jtype == "prismatic" else "N m"), ("velocity", f"{unit}/s")):
        if limit_el.get(key) is None:
            raise DescriptionError(
                source, f"joint {name!r} <limit>: no {key} attribute (URDF requires effort and velocity in every <limit>; "
                "urdfdom, and Pinocchio with it, refuses the file otherwise)")
        rates[key] = _one(source, limit_el, key, what, MAX_LIMIT, rate_unit)
        if rates[key] < 0.0:
            raise DescriptionError(source, f"{what} {key}>: {rates[key]:g} {rate_unit} is negative (a limit is a magnitude)")
    lower, upper = bounds["lower"], bounds["upper"]
    if jtype == "fixed":
        return None, None, None, None  # checked, but a fixed joint neither moves nor acts
    if jtype not in ("revolute", "prismatic"):
        lower = upper = None  # a continuous joint has no position limits
    elif lower is not None and upper is not None and lower > upper:
        raise DescriptionError(source, f"joint {name!r} <limit>: lower {lower:g} {unit} > upper {upper:g} {unit}")
    return lower, upper, rates["effort"], rates["velocity"]


def _axis(source: str, name: str, element: ET.Element) -> np.ndarray:
    axis_el = element.find("axis")
    axis = _floats(source, None if axis_el is None else axis_el.get("xyz"), 3, f"joint {name!r} <axis xyz>",
                   default="1 0 0", bound=MAX_AXIS_NORM)
    norm = float(np.linalg.norm(axis))
    if norm < MIN_AXIS_NORM:
        raise DescriptionError(source, f"joint {name!r}: axis has zero length")
    if norm > MAX_AXIS_NORM:
        raise DescriptionError(source, f"joint {name!r}: axis norm {norm:g} exceeds the bound {MAX_AXIS_NORM:g} (an axis is a direction)")
    return axis / norm


def _parse(source: str, text: str | None) -> ET.Element:
    try:
        return ET.parse(source).getroot() if text is None else ET.fromstring(text)
    except FileNotFoundError as err:
        raise DescriptionError(source, "URDF file not found") from err
    except IsADirectoryError as err:
        raise DescriptionError(source, "is a folder, not a URDF file") from err
    except OSError as err:
        raise DescriptionError(source, f"cannot read the URDF: {err.strerror}") from err
    except ET.ParseError as err:
        raise DescriptionError(source, f"malformed XML: {err}") from err


def read_urdf(path: str | Path, text: str | None = None) -> tuple[str, dict[str, Link], dict[str, Joint]]:
    """Parse a URDF; return (robot name, links, joints). Raises :class:`DescriptionError`.

    ``text`` is the URDF XML when it does not come from ``path`` itself (a compiled xacro file);
    ``path`` then only names the source in messages.
    """
    source = str(path)
    root = _parse(source, text)
    if root.tag != "robot":
        raise DescriptionError(source, f"root element is <{root.tag}>, not <robot>")
    robot_name = root.get("name")
    if not robot_name:
        raise DescriptionError(source, "<robot> has no name attribute (URDF requires one; urdfdom, and Pinocchio with it, refuses the file)")
    links: dict[str, Link] = {}
    inertial_values: dict[str, tuple[float, np.ndarray, np.ndarray]] = {}
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise DescriptionError(source, "a <link> has no name")
        if name in links:
            raise DescriptionError(source, f"link {name!r} is defined twice")
        inertial_els = element.findall("inertial")
        if len(inertial_els) > 1:
            raise DescriptionError(
                source, f"link {name!r}: {len(inertial_els)} <inertial> elements; a link has at most one "
                "(urdfdom, and Pinocchio with it, would silently use the first)")
        if inertial_els:
            inertial_values[name] = _inertial_values(source, name, inertial_els[0])
        links[name] = Link(name=name, inertial=None)
    if not links:
        raise DescriptionError(source, "the URDF has no <link>")
    joints: dict[str, Joint] = {}
    for element in root.findall("joint"):
        name = element.get("name")
        if not name:
            raise DescriptionError(source, "a <joint> has no name")
        if name in joints:
            raise DescriptionError(source, f"joint {name!r} is defined twice")
        jtype = element.get("type")
        if jtype not in SUPPORTED_JOINTS:
            raise DescriptionError(
                source, f"joint {name!r}: type {jtype!r} is not supported (use one of {', '.join(SUPPORTED_JOINTS)})"
            )
        mimic_el = element.find("mimic")
        if mimic_el is not None:
            raise DescriptionError(
                source, f"joint {name!r} <mimic joint={mimic_el.get('joint')!r}>: mimic joints are not supported: both "
                f"solvers would move {name!r} independently instead of as a multiple of {mimic_el.get('joint')!r} "
                "(make it fixed, or remove the coupled part)")
        parent_el, child_el = element.find("parent"), element.find("child")
        if parent_el is None or child_el is None:
            raise DescriptionError(source, f"joint {name!r}: needs <parent link=...> and <child link=...>")
        parent, child = parent_el.get("link"), child_el.get("link")
        for role, link in (("parent", parent), ("child", child)):
            if link not in links:
                raise DescriptionError(source, f"joint {name!r}: {role} link {link!r} is not defined")
        assert parent is not None and child is not None
        origin = _origin(source, element.find("origin"), f"joint {name!r}")
        axis = np.zeros(3) if jtype == "fixed" else _axis(source, name, element)
        lower, upper, effort, velocity = _limits(source, name, jtype, element)
        joints[name] = Joint(
            name=name, type=jtype, parent=parent, child=child, origin=origin, axis=axis,  # type: ignore[arg-type]
            lower=lower, upper=upper, effort=effort, velocity=velocity,
        )
    base = _check_tree(source, links, joints)
    ground = _welded_to(base, joints)
    for name, (mass, com, inertia) in inertial_values.items():
        if name in ground:
            # Fixed to the ground: its mass properties enter neither solver (Pinocchio's
            # universe body, the screw solver's frame K), so only the number bounds apply.
            # Floating-base URDFs often give their root a dummy inertia that no body has.
            if mass < 0.0:
                raise DescriptionError(source, f"link {name!r}: mass {mass} kg is negative")
        else:
            check_inertia(source, name, mass, inertia)
        links[name] = Link(name=name, inertial=Inertial(mass_kg=mass, com_m=com, inertia_com_kg_m2=inertia))
    return robot_name, links, joints


def _check_tree(source: str, links: dict[str, Link], joints: dict[str, Joint]) -> str:
    """The joints form one tree over the links, at most MAX_TREE_DEPTH deep; returns its root."""
    counts = Counter(j.child for j in joints.values())
    for child, count in counts.items():
        if count > 1:
            raise DescriptionError(source, f"link {child!r} is the child of {count} joints (a URDF is a tree)")
    roots = [name for name in links if name not in counts]
    if len(roots) != 1:
        if not roots:
            raise DescriptionError(source, "every link is the child of a joint: the joints form a cycle (a URDF is a tree)")
        shown = roots if len(roots) <= 6 else roots[:6] + ["..."]
        raise DescriptionError(source, f"the URDF must have exactly one root link, found {len(roots)}: {shown}")
    by_parent: dict[str, list[str]] = {}
    for joint in joints.values():
        by_parent.setdefault(joint.parent, []).append(joint.child)
    depth = {roots[0]: 0}
    frontier = [roots[0]]
    while frontier:
        parent = frontier.pop()
        for child in by_parent.get(parent, []):
            if child not in depth:
                depth[child] = depth[parent] + 1
                if depth[child] > MAX_TREE_DEPTH:
                    raise DescriptionError(
                        source, f"the tree is deeper than {MAX_TREE_DEPTH} links (link {child!r} and below); pkm-dyn "
                        f"reads trees up to {MAX_TREE_DEPTH} deep (Pinocchio's recursive URDF parser crashes a few thousand deep)")
                frontier.append(child)
    unreachable = sorted(set(links) - set(depth))
    if unreachable:
        shown = unreachable if len(unreachable) <= 6 else unreachable[:6] + ["..."]
        raise DescriptionError(source, f"link(s) {shown} are not reached from the root {roots[0]!r}: the joints form a cycle (a URDF is a tree)")
    return roots[0]


def _welded_to(root: str, joints: dict[str, Joint]) -> set[str]:
    """The links rigidly attached to ``root`` (through fixed joints only), ``root`` included."""
    fixed_children: dict[str, list[str]] = {}
    for joint in joints.values():
        if joint.type == "fixed":
            fixed_children.setdefault(joint.parent, []).append(joint.child)
    welded = {root}
    frontier = [root]
    while frontier:
        for child in fixed_children.get(frontier.pop(), []):
            welded.add(child)
            frontier.append(child)
    return welded
