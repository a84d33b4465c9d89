"""Every URDF (and xacro file) that example-robot-data ships goes through the URDF reader: it is
read, with masses and inertias equal to Pinocchio's, or refused in one line for a reason that is
not round-off; and `pkm-dyn describe` on it alone says in one line what it is."""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pkm_dyn.cli import main
from pkm_dyn.description.model import Joint, Link
from pkm_dyn.description.transforms import rpy_to_matrix
from pkm_dyn.description.urdf_reader import INERTIA_RTOL, read_urdf
from pkm_dyn.description.xacro import urdf_text
from pkm_dyn.errors import DescriptionError

robots_loader = pytest.importorskip("example_robot_data.robots_loader")
ROBOTS = Path(robots_loader.getModelPath("/ur_description/urdf/ur5_robot.urdf")).resolve()
FILES = sorted(ROBOTS.rglob("*.urdf")) + sorted(ROBOTS.rglob("*.xacro"))

#: The reasons a shipped file may be refused; each is about the file, none about round-off.
#: (inertia violations are checked below to be far beyond round-off)
REASONS = {
    "mimic": "mimic joints are not supported",
    "triangle": "break the triangle inequality",
    "negative moment": "not positive semi-definite",
    "undefined link": "is not defined",  # falcon.urdf: Pinocchio refuses it too
    "no name": "<robot> has no name attribute",  # an empty ur3.urdf, a macro-only xacro
    "xacro": "xacro cannot compile this file",
}
#: Files the old checks refused although their only fault was round-off or a point mass; each
#: must now read (ANYmal/Go1/B1: a dummy ground inertia with moments of -2e-22; Baxter, Talos,
#: so101: point masses; finger_edu: a rod with a zero moment; iCub: 1e-20 kg m^2 round-off
#: inertias on point masses; Tiago: dummy inertias welded to the ground).
MUST_READ = ("anymal_b_simple_description/robots/anymal.urdf", "go1_description/urdf/go1.urdf", "b1_description/urdf/b1.urdf",
             "finger_edu_description/robots/finger_edu.urdf", "so_arm_description/urdf/so101.urdf",
             "icub_description/robots/icub.urdf", "tiago_description/robots/tiago.urdf", "quadruped_description/urdf/quadruped.urdf",
             "ur_description/urdf/ur5_robot.urdf", "iris_description/robots/iris.urdf")


def test_the_files_are_found() -> None:
    assert len(FILES) >= 77
    for name in MUST_READ:
        assert ROBOTS / name in FILES


def _independent_violation(path: Path, link: str) -> float:
    """The named link's inertia violation (negative moment or triangle gap) relative to its
    largest principal moment, recomputed from the XML here, not by the reader."""
    element = next(e for e in ET.parse(path).getroot().iter("link") if e.get("name") == link)
    inertial = element.find("inertial")
    values = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
    I_C = np.array([[values.get("ixx", 0.0), values.get("ixy", 0.0), values.get("ixz", 0.0)],
                    [values.get("ixy", 0.0), values.get("iyy", 0.0), values.get("iyz", 0.0)],
                    [values.get("ixz", 0.0), values.get("iyz", 0.0), values.get("izz", 0.0)]])
    origin = inertial.find("origin")
    rpy = np.array([float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()])
    R = rpy_to_matrix(rpy)
    a, b, c = np.linalg.eigvalsh(R @ I_C @ R.T)
    return max(-a, c - a - b) / max(abs(a), abs(c))


def _body_inertias(links: dict[str, Link], joints: dict[str, Joint]) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """Per moving joint: (mass, centre of mass, inertia about it) of its child body with every
    link welded to it by fixed joints, in the joint (child link) frame, as Pinocchio lumps them."""
    by_child = {j.child: j for j in joints.values()}
    parts: dict[str, list[tuple[float, np.ndarray, np.ndarray]]] = {}
    for name, link in links.items():
        if link.inertial is None:
            continue
        T = np.eye(4)
        current = name
        while current in by_child and not by_child[current].is_moving:
            T = by_child[current].origin @ T
            current = by_child[current].parent
        if current not in by_child:
            continue  # welded to the ground
        R, p = T[:3, :3], T[:3, 3]
        parts.setdefault(by_child[current].name, []).append(
            (link.inertial.mass_kg, R @ link.inertial.com_m + p, R @ link.inertial.inertia_com_kg_m2 @ R.T))
    bodies = {}
    for joint, items in parts.items():
        mass = sum(m for m, _, _ in items)
        com = sum(m * c for m, c, _ in items) / mass if mass > 0.0 else np.zeros(3)
        inertia = sum(I + m * (np.dot(c - com, c - com) * np.eye(3) - np.outer(c - com, c - com)) for m, c, I in items)
        bodies[joint] = (mass, com, inertia)
    return bodies


@pytest.mark.parametrize("path", FILES, ids=[p.relative_to(ROBOTS).as_posix() for p in FILES])
def test_every_shipped_urdf(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    name = path.relative_to(ROBOTS).as_posix()
    try:
        text = urdf_text(path)
        _, links, joints = read_urdf(path, text)
    except DescriptionError as err:
        message = str(err)
        assert "\n" not in message and message.startswith(f"{path}: "), message
        assert name not in MUST_READ, message
        reason = [key for key, fragment in REASONS.items() if fragment in message]
        assert reason, f"refused for an unexpected reason: {message}"
        if reason[0] in ("triangle", "negative moment"):
            link = re.search(r"link '([^']+)'", message).group(1)
            # far beyond round-off: a hundred times the tolerance at the least
            assert _independent_violation(path, link) > 100 * INERTIA_RTOL, message
        if reason[0] in ("undefined link", "no name"):
            with pytest.raises(ValueError):  # not a URDF Pinocchio reads either
                pin.buildModelFromXML(urdf_text(path))
        return
    capsys.readouterr()
    assert main(["describe", str(path)]) == 2  # alone, without a sidecar: one line on what it is
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(r"which is (a serial arm with \d+ moving joints?|a tree with \d+ moving joints in \d+ branches|a rigid "
                                              r"assembly with no moving joint); "
                                              "pkm-dyn describes parallel mechanisms", err), err

    # Pinocchio reads the file itself (the compiled text only for xacro files)
    model = pin.buildModelFromUrdf(str(path)) if path.suffix == ".urdf" else pin.buildModelFromXML(text)
    moving = [j.name for j in joints.values() if j.is_moving]
    assert sorted(str(n) for n in model.names[1:]) == sorted(moving)
    bodies = _body_inertias(links, joints)
    for joint_name in moving:
        jid = model.getJointId(joint_name)
        theirs = model.inertias[jid]
        mass, com, inertia = bodies.get(joint_name, (0.0, np.zeros(3), np.zeros((3, 3))))
        # the same doubles summed in another order: round-off of ~1e-16 of the body's scale
        # (mass, m |c|^2, inertia); 1e-10 of it leaves margin, while a dropped link or an
        # unrotated inertial frame changes values by percent
        scale = max(abs(mass), float(np.abs(inertia).max()) + mass * float(com @ com), 1e-300)
        assert abs(theirs.mass - mass) <= 1e-10 * scale, (name, joint_name)
        if mass > 0.0:
            np.testing.assert_allclose(theirs.lever, com, rtol=0, atol=1e-10 * max(1.0, np.abs(com).max()), err_msg=f"{name} {joint_name}")
        np.testing.assert_allclose(theirs.inertia, inertia, rtol=0, atol=1e-10 * scale, err_msg=f"{name} {joint_name}")
        joint = joints[joint_name]
        iv = model.idx_vs[jid]
        if joint.effort is not None:
            assert (model.effortLimit[iv], model.velocityLimit[iv]) == (joint.effort, joint.velocity), (name, joint_name)
        if joint.lower is not None and joint.upper is not None:
            iq = model.idx_qs[jid]
            assert (model.lowerPositionLimit[iq], model.upperPositionLimit[iq]) == (joint.lower, joint.upper), (name, joint_name)
