"""Read a URDF file into :class:`Link` and :class:`Joint` records, with checks that name the
element at fault. Plain XML (``xml.etree``) so that every error can cite the file, link and joint;
no kinematics happens here and ``pinocchio`` is never imported.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import DescriptionError
from .model import Inertial, Joint, Link
from .transforms import rpy_to_matrix, transform

SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")


def _floats(source: str, text: str | None, count: int, what: str, default: str | None = None) -> np.ndarray:
    if text is None:
        if default is None:
            raise DescriptionError(source, f"{what}: missing")
        text = default
    try:
        values = np.array([float(token) for token in text.split()], dtype=float)
    except ValueError as err:
        raise DescriptionError(source, f"{what}: {text!r} is not {count} numbers") from err
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise DescriptionError(source, f"{what}: {text!r} is not {count} finite numbers")
    return values


def _origin(source: str, element: ET.Element | None, what: str) -> np.ndarray:
    if element is None:
        return np.eye(4)
    xyz = _floats(source, element.get("xyz"), 3, f"{what} <origin xyz>", default="0 0 0")
    rpy = _floats(source, element.get("rpy"), 3, f"{what} <origin rpy>", default="0 0 0")
    return transform(rpy_to_matrix(rpy), xyz)


def check_inertia(source: str, link: str, mass_kg: float, inertia: np.ndarray) -> None:
    """Physical validity of a link's mass properties (mass >= 0, inertia symmetric positive
    (semi-)definite with principal moments obeying the triangle inequality)."""
    if not np.isfinite(mass_kg) or mass_kg < 0.0:
        raise DescriptionError(source, f"link {link!r}: mass {mass_kg} kg is negative or not finite")
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(inertia).max())):
        raise DescriptionError(source, f"link {link!r}: inertia tensor is not symmetric")
    if mass_kg == 0.0 and not np.any(inertia):
        return
    principal = np.linalg.eigvalsh(inertia)
    scale = max(abs(principal).max(), 1e-300)
    tol = 1e-9 * scale
    if mass_kg > 0.0 and principal.min() <= 0.0:
        raise DescriptionError(
            source,
            f"link {link!r}: inertia tensor is not positive definite (principal moments "
            f"{np.array2string(principal, precision=6)} kg m^2)",
        )
    if principal.min() < -tol:
        raise DescriptionError(source, f"link {link!r}: inertia tensor has a negative principal moment")
    a, b, c = principal
    if a + b < c - tol or a + c < b - tol or b + c < a - tol:
        raise DescriptionError(
            source,
            f"link {link!r}: principal moments {np.array2string(principal, precision=6)} kg m^2 "
            "break the triangle inequality (no rigid body has them)",
        )


def _inertial(source: str, link_name: str, element: ET.Element) -> Inertial:
    what = f"link {link_name!r} <inertial>"
    T_L_C = _origin(source, element.find("origin"), what)
    mass_el = element.find("mass")
    if mass_el is None:
        raise DescriptionError(source, f"{what}: no <mass>")
    mass = _floats(source, mass_el.get("value"), 1, f"{what} <mass value>")[0]
    inertia_el = element.find("inertia")
    if inertia_el is None:
        raise DescriptionError(source, f"{what}: no <inertia>")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    values = {}
    for key in keys:
        raw = inertia_el.get(key, "0")
        values[key] = _floats(source, raw, 1, f"{what} <inertia {key}>")[0]
    inertia_C = np.array(
        [
            [values["ixx"], values["ixy"], values["ixz"]],
            [values["ixy"], values["iyy"], values["iyz"]],
            [values["ixz"], values["iyz"], values["izz"]],
        ]
    )
    R = T_L_C[:3, :3]
    inertia_L = R @ inertia_C @ R.T
    check_inertia(source, link_name, float(mass), inertia_L)
    return Inertial(mass_kg=float(mass), com_m=T_L_C[:3, 3], inertia_com_kg_m2=inertia_L)


def read_urdf(path: str | Path) -> tuple[str, dict[str, Link], dict[str, Joint]]:
    """Parse ``path``; return (robot name, links, joints). Raises :class:`DescriptionError`."""
    source = str(path)
    try:
        root = ET.parse(source).getroot()
    except FileNotFoundError as err:
        raise DescriptionError(source, "URDF file not found") from err
    except ET.ParseError as err:
        raise DescriptionError(source, f"malformed XML: {err}") from err
    if root.tag != "robot":
        raise DescriptionError(source, f"root element is <{root.tag}>, not <robot>")
    links: dict[str, Link] = {}
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise DescriptionError(source, "a <link> has no name")
        if name in links:
            raise DescriptionError(source, f"link {name!r} is defined twice")
        inertial_el = element.find("inertial")
        inertial = None if inertial_el is None else _inertial(source, name, inertial_el)
        links[name] = Link(name=name, inertial=inertial)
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
        parent_el, child_el = element.find("parent"), element.find("child")
        if parent_el is None or child_el is None:
            raise DescriptionError(source, f"joint {name!r}: needs <parent link=...> and <child link=...>")
        parent, child = parent_el.get("link"), child_el.get("link")
        for role, link in (("parent", parent), ("child", child)):
            if link not in links:
                raise DescriptionError(source, f"joint {name!r}: {role} link {link!r} is not defined")
        origin = _origin(source, element.find("origin"), f"joint {name!r}")
        if jtype == "fixed":
            axis = np.zeros(3)
        else:
            axis_el = element.find("axis")
            axis = _floats(source, None if axis_el is None else axis_el.get("xyz"), 3, f"joint {name!r} <axis xyz>", default="1 0 0")
            norm = float(np.linalg.norm(axis))
            if norm < 1e-12:
                raise DescriptionError(source, f"joint {name!r}: axis has zero length")
            axis = axis / norm
        lower = upper = effort = velocity = None
        limit_el = element.find("limit")
        if limit_el is not None and jtype in ("revolute", "prismatic", "continuous"):
            if limit_el.get("effort") is not None:
                effort = float(_floats(source, limit_el.get("effort"), 1, f"joint {name!r} <limit effort>")[0])
            if limit_el.get("velocity") is not None:
                velocity = float(_floats(source, limit_el.get("velocity"), 1, f"joint {name!r} <limit velocity>")[0])
        if limit_el is not None and jtype in ("revolute", "prismatic"):
            if limit_el.get("lower") is not None:
                lower = float(_floats(source, limit_el.get("lower"), 1, f"joint {name!r} <limit lower>")[0])
            if limit_el.get("upper") is not None:
                upper = float(_floats(source, limit_el.get("upper"), 1, f"joint {name!r} <limit upper>")[0])
        joints[name] = Joint(
            name=name, type=jtype, parent=parent, child=child, origin=origin, axis=axis, lower=lower, upper=upper,
            effort=effort, velocity=velocity,
        )
    children = [j.child for j in joints.values()]
    for child in set(children):
        if children.count(child) > 1:
            raise DescriptionError(source, f"link {child!r} is the child of several joints (a URDF is a tree)")
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise DescriptionError(source, f"the URDF must have exactly one root link, found {roots}")
    reached = {roots[0]}
    frontier = [roots[0]]
    by_parent: dict[str, list[str]] = {}
    for joint in joints.values():
        by_parent.setdefault(joint.parent, []).append(joint.child)
    while frontier:
        for child in by_parent.get(frontier.pop(), []):
            if child not in reached:
                reached.add(child)
                frontier.append(child)
    unreachable = sorted(set(links) - reached)
    if unreachable:
        raise DescriptionError(source, f"link(s) {unreachable} are not reached from the root {roots[0]!r}: the joints form a cycle (a URDF is a tree)")
    return root.get("name", ""), links, joints
