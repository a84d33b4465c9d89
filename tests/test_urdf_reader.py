"""The URDF reader: checks that fit real files (round-off passes, real violations fail naming the
link), one-line refusals of what pkm-dyn cannot model, and values read back against Pinocchio's
own URDF parser."""
from __future__ import annotations

import inspect
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.description.transforms import rpy_to_matrix
from pkm_dyn.description.urdf_reader import MAX_TREE_DEPTH, check_inertia, read_urdf
from pkm_dyn.errors import DescriptionError
from pkm_dyn.pinocchio_model import build_closed_loop_model

from .conftest import edit

LIMIT = '<limit lower="-1" upper="1" effort="3" velocity="4"/>'


def _inertial(mass: float, inertia: np.ndarray, xyz: str = "0 0 0", rpy: str = "0 0 0") -> str:
    keys = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2), "izz": (2, 2)}
    attrs = " ".join(f'{key}="{float(inertia[i, j])!r}"' for key, (i, j) in keys.items())
    return f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass!r}"/><inertia {attrs}/></inertial>'


def _urdf(tmp_path: Path, body_inertial: str = "", root_inertial: str = "", joint_extra: str = LIMIT,
          joint_type: str = "revolute", joint_origin: str = "") -> Path:
    """A two-link URDF: root 'ground', one moving link 'body' on joint 'j'."""
    path = tmp_path / "probe.urdf"
    path.write_text(
        f'<robot name="probe"><link name="ground">{root_inertial}</link><link name="body">{body_inertial}</link>'
        f'<joint name="j" type="{joint_type}"><parent link="ground"/><child link="body"/>{joint_origin}{joint_extra}</joint></robot>'
    )
    return path


def _rotated(principal: tuple[float, float, float], rpy: tuple[float, float, float] = (0.3, -0.7, 1.1)) -> np.ndarray:
    R = rpy_to_matrix(np.array(rpy))
    return R @ np.diag(principal) @ R.T


# ---- inertia checks: round-off passes, real violations fail naming the link -------------------
def test_round_off_below_zero_passes() -> None:
    # a thin rod (one zero principal moment) given in rotated axes: round-off leaves that moment
    # at about -1e-22 of 1e-6 kg m^2 moments
    inertia = _rotated((-2e-22, 1e-6, 1e-6))
    assert np.linalg.eigvalsh(inertia)[0] < 0.0
    check_inertia("probe.urdf", "rod", 0.5, inertia)


def test_round_off_through_the_reader(tmp_path: Path) -> None:
    inertia = _rotated((0.0, 3e-6, 3e-6))
    _, links, _ = read_urdf(_urdf(tmp_path, body_inertial=_inertial(0.2, inertia)))
    np.testing.assert_allclose(links["body"].inertial.inertia_com_kg_m2, inertia, rtol=0, atol=1e-20)


def test_a_point_mass_is_a_point_mass(tmp_path: Path) -> None:
    _, links, _ = read_urdf(_urdf(tmp_path, body_inertial=_inertial(0.1, np.zeros((3, 3)))))
    assert links["body"].inertial.mass_kg == 0.1
    assert not np.any(links["body"].inertial.inertia_com_kg_m2)
    # a point mass whose zero inertia carries printed round-off (iCub's ankle: 1e-20 kg m^2 on 0.75 kg)
    check_inertia("probe.urdf", "ankle", 0.746, np.array([[2.7e-20, -1.7e-21, 1.4e-20], [-1.7e-21, 5.4e-20, 3.4e-21],
                                                          [1.4e-20, 3.4e-21, 1.4e-20]]))


def test_triangle_inequality_missed_by_round_off_passes() -> None:
    check_inertia("probe.urdf", "disc", 2.0, np.diag([0.5, 0.5, 1.0 + 1e-6]))  # 1e-6 of ~1 kg m^2


@pytest.mark.parametrize("inertia, fragment", [
    (np.diag([0.5, 0.5, 1.01]), "break the triangle inequality by 0.0099 of the largest"),
    (np.diag([-0.01, 1.0, 1.0]), "not positive semi-definite"),
    (np.diag([0.0, 0.0, 3e-6]), "break the triangle inequality by 1 of the largest"),  # a 'dummy' inertia
])
def test_a_real_violation_fails_naming_the_link(tmp_path: Path, inertia: np.ndarray, fragment: str) -> None:
    path = _urdf(tmp_path, body_inertial=_inertial(1.0, inertia))
    with pytest.raises(DescriptionError) as info:
        read_urdf(path)
    assert str(info.value).startswith(f"{path}: link 'body': ") and fragment in str(info.value)


def test_the_ground_may_carry_a_dummy_inertia(tmp_path: Path) -> None:
    # floating-base URDFs (ANYmal, Go1, HyQ) give their root mass 1e-6 kg and every inertia entry
    # 1e-6 kg m^2: no body has it, but the ground enters neither solver
    dummy = _inertial(1e-6, np.full((3, 3), 1e-6))
    _, links, _ = read_urdf(_urdf(tmp_path, root_inertial=dummy, body_inertial=_inertial(1.0, np.eye(3))))
    assert links["ground"].inertial.mass_kg == 1e-6
    with pytest.raises(DescriptionError, match="link 'body': principal moments"):
        read_urdf(_urdf(tmp_path, body_inertial=dummy))  # on a moving body it is refused


# ---- read back against Pinocchio's parser ---------------------------------------------------------
def test_rotated_inertial_frame_against_pinocchio(tmp_path: Path) -> None:
    inertia_C = np.array([[0.30, 0.02, -0.01], [0.02, 0.25, 0.03], [-0.01, 0.03, 0.40]])
    path = _urdf(tmp_path, body_inertial=_inertial(2.5, inertia_C, xyz="0.1 -0.2 0.3", rpy="0.4 -0.9 1.3"),
                 joint_origin='<origin xyz="0.5 0 0" rpy="0.2 0.1 -0.3"/><axis xyz="0 0 1"/>')
    _, links, _ = read_urdf(path)
    ours = links["body"].inertial
    theirs = pin.buildModelFromUrdf(str(path)).inertias[1]  # about the body (= joint) frame's axes
    assert ours.mass_kg == theirs.mass
    np.testing.assert_allclose(ours.com_m, theirs.lever, rtol=0, atol=1e-15)
    # both are R I_C R^T of the same numbers: equal to round-off of entries ~0.4 kg m^2
    np.testing.assert_allclose(ours.inertia_com_kg_m2, theirs.inertia, rtol=0, atol=1e-15)
    R = rpy_to_matrix(np.array([0.4, -0.9, 1.3]))
    assert np.abs(R @ inertia_C @ R.T - inertia_C).max() > 0.05  # the rotation matters here


def test_joint_without_axis_gets_the_urdf_default(tmp_path: Path) -> None:
    path = _urdf(tmp_path, body_inertial=_inertial(1.0, np.eye(3)))
    _, _, joints = read_urdf(path)
    np.testing.assert_array_equal(joints["j"].axis, [1.0, 0.0, 0.0])
    assert pin.buildModelFromUrdf(str(path)).joints[1].shortname() == "JointModelRX"


def test_effort_and_velocity_limits(tmp_path: Path) -> None:
    path = _urdf(tmp_path, joint_extra='<axis xyz="0 1 0"/><limit lower="-0.5" upper="2" effort="12.5" velocity="3.25"/>')
    _, _, joints = read_urdf(path)
    j = joints["j"]
    model = pin.buildModelFromUrdf(str(path))
    assert (j.lower, j.upper, j.effort, j.velocity) == (-0.5, 2.0, 12.5, 3.25)
    assert (model.lowerPositionLimit[0], model.upperPositionLimit[0], model.effortLimit[0], model.velocityLimit[0]) == (
        -0.5, 2.0, 12.5, 3.25)
    _, _, joints = read_urdf(_urdf(tmp_path, joint_type="continuous", joint_extra=""))
    assert (joints["j"].lower, joints["j"].upper, joints["j"].effort, joints["j"].velocity) == (None, None, None, None)


def test_trimule_limits_are_read() -> None:
    d = load_description(Path(__file__).resolve().parent.parent / "urdf" / "trimule" / "trimule.yaml")
    assert (d.joints["P4"].lower, d.joints["P4"].upper, d.joints["P4"].effort, d.joints["P4"].velocity) == (0.3, 1.6, 1e5, 10.0)


# ---- one-line refusals --------------------------------------------------------------------------
REFUSED = {
    "mimic": ('<limit lower="-3.141592653589793" upper="3.141592653589793" effort="1e5" velocity="10"/>\n  </joint>\n  <!-- Table 2 v',
              '<limit lower="-3.141592653589793" upper="3.141592653589793" effort="1e5" velocity="10"/>\n'
              '    <mimic joint="L1_U1" multiplier="2"/>\n  </joint>\n  <!-- Table 2 v',
              "joint 'R1' <mimic joint='L1_U1'>: mimic joints are not supported"),
    "second inertial": ('<mass value="14.329"/>\n      <inertia ixx="0.126" ixy="0.0" ixz="0.0" iyy="0.086" iyz="0.0" izz="0.115"/>\n    </inertial>',
                        '<mass value="14.329"/>\n      <inertia ixx="0.126" ixy="0.0" ixz="0.0" iyy="0.086" iyz="0.0" izz="0.115"/>\n    </inertial>'
                        '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial>',
                        "link 'sleeve': 2 <inertial> elements; a link has at most one"),
    "lower > upper": ('<limit lower="0.3" upper="1.6"', '<limit lower="1.7" upper="1.6"', "joint 'P4' <limit>: lower 1.7 m > upper 1.6 m"),
    "no limit": ('<axis xyz="0.0 0.0 1.0"/>\n    <limit lower="0.3" upper="1.6" effort="1e5" velocity="10"/>',
                 '<axis xyz="0.0 0.0 1.0"/>', "joint 'P4': a prismatic joint needs <limit"),
    "limit without effort": ('<limit lower="0.3" upper="1.6" effort="1e5"', '<limit lower="0.3" upper="1.6"',
                             "joint 'P4' <limit>: no effort attribute"),
    "negative effort": ('<limit lower="0.3" upper="1.6" effort="1e5"', '<limit lower="0.3" upper="1.6" effort="-1"',
                        "joint 'P4' <limit effort>: -1 N is negative"),
    "velocity not a number": ('upper="1.6" effort="1e5" velocity="10"', 'upper="1.6" effort="1e5" velocity="nan"',
                              "joint 'P4' <limit velocity: 'nan' is not a finite decimal number"),
    "absurd limit": ('<limit lower="0.3" upper="1.6"', '<limit lower="-1e17" upper="1.6"',
                     "joint 'P4' <limit lower: '-1e17' exceeds the bound |value| <= 1e+16 m"),
    "robot without name": ('<robot name="trimule_paper">', "<robot>", "<robot> has no name attribute"),
    "origin not finite": ('<origin xyz="0.0 0.0 -0.453"', '<origin xyz="0.0 inf -0.453"',
                          "link 'platform' <inertial> <origin xyz>: 'inf' is not a finite decimal number"),
    "origin absurd": ('<origin xyz="0.0 0.0 -0.453"', '<origin xyz="0.0 0.0 -4530"',
                      "link 'platform' <inertial> <origin xyz>: '0.0 0.0 -4530' exceeds the bound |value| <= 1000 m"),
    "rpy absurd": ('rpy="-1.5707963267948966 -0.0 0.0"/>\n    <axis xyz="1.0 0.0 0.0"/>', 'rpy="-1.5707963267948966 -0.0 1e5"/>\n    <axis xyz="1.0 0.0 0.0"/>',
                   "joint 'R1' <origin rpy>: '-1.5707963267948966 -0.0 1e5' exceeds the bound |value| <= 1000 rad"),
    "axis overflowing": ('<axis xyz="1.0 0.0 0.0"/>', '<axis xyz="1e300 1e300 0.0"/>', "joint 'R1' <axis xyz>: '1e300 1e300 0.0' exceeds the bound"),
    "axis not a number": ('<axis xyz="1.0 0.0 0.0"/>', '<axis xyz="1.0 0x1 0.0"/>', "joint 'R1' <axis xyz>: '0x1' is not a finite decimal number"),
    "mass absurd": ('<mass value="14.329"/>', '<mass value="1.4e7"/>', "link 'sleeve' <inertial> <mass value: '1.4e7' exceeds the bound |value| <= 1e+06 kg"),
    "mass overflowing": ('<mass value="14.329"/>', '<mass value="1e999"/>', "link 'sleeve' <inertial> <mass value: '1e999' overflows a double"),
    "mass with digit separators": ('<mass value="14.329"/>', '<mass value="14_329"/>', "'14_329' is not a finite decimal number"),
    "inertia entry missing": ('ixx="0.126" ixy="0.0" ixz="0.0"', 'ixx="0.126" ixz="0.0"', "link 'sleeve' <inertial> <inertia>: no ixy attribute"),
    "inertia absurd": ('ixx="0.126"', 'ixx="1e13"', "link 'sleeve' <inertial> <inertia ixx: '1e13' exceeds the bound |value| <= 1e+12 kg m^2"),
}


@pytest.mark.parametrize("case", REFUSED)
def test_refused_in_one_line(case: str, trimule_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    old, new, fragment = REFUSED[case]
    urdf = trimule_copy / "trimule.urdf"
    edit(urdf, old, new)
    assert main(["describe", str(trimule_copy / "trimule.yaml")]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert captured.err.startswith(f"pkm-dyn: error: {urdf}: "), captured.err
    assert fragment in captured.err, captured.err


# ---- deep trees ---------------------------------------------------------------------------------
def _chain(tmp_path: Path, depth: int, joint_type: str = "fixed") -> Path:
    parts = ['<robot name="chain">', '<link name="l0"/>']
    extra = '<axis xyz="0 0 1"/>' + LIMIT if joint_type != "fixed" else ""
    for i in range(1, depth + 1):
        parts.append(f'<link name="l{i}"/><joint name="j{i}" type="{joint_type}"><parent link="l{i - 1}"/>'
                     f'<child link="l{i}"/><origin xyz="0 0 0.01"/>{extra}</joint>')
    parts.append("</robot>")
    path = tmp_path / "chain.urdf"
    path.write_text("\n".join(parts))
    return path


def test_a_5000_deep_chain_is_refused_before_pinocchio(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # Pinocchio 4.1's parser segfaults on this file; the reader must refuse it first, in one line
    urdf = _chain(tmp_path, 5000)
    (tmp_path / "chain.yaml").write_text(
        "platform: {link: l1}\nactuated_joints: [j1, j2]\nclosures: []\nlimbs: [{name: a}]\n"
        "task_coordinates: [{axis: [1, 0, 0]}, {axis: [0, 1, 0]}]\nhome: {}\n")  # schema-valid: the URDF is at fault
    for argv in (["describe", str(urdf)], ["describe", str(tmp_path / "chain.yaml")], ["init", str(urdf), "--out", str(tmp_path / "s.yaml")]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"pkm-dyn: error: {urdf}: the tree is deeper than {MAX_TREE_DEPTH} links"), err
    assert not (tmp_path / "s.yaml").exists()


def test_the_reader_is_not_recursive(tmp_path: Path) -> None:
    urdf = _chain(tmp_path, MAX_TREE_DEPTH, joint_type="revolute")  # as deep as accepted
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(len(inspect.stack()) + 60)  # far fewer frames than the tree is deep
    try:
        _, links, joints = read_urdf(urdf)
        from pkm_dyn.description.skeleton import outline

        tree = outline("chain", links, joints)
    finally:
        sys.setrecursionlimit(limit)
    assert len(tree.moving) == MAX_TREE_DEPTH and tree.what_it_is() == f"a serial arm with {MAX_TREE_DEPTH} moving joints"


def test_the_depth_bound_is_below_where_pinocchio_fails(tmp_path: Path) -> None:
    # Pinocchio reads a tree as deep as the bound: the bound refuses nothing Pinocchio can load for
    # that reason (the crash is thousands deeper; it is not run here, a segfault kills pytest)
    model = pin.buildModelFromUrdf(str(_chain(tmp_path, MAX_TREE_DEPTH, joint_type="revolute")))
    assert model.njoints == MAX_TREE_DEPTH + 1


# ---- geometry is not read -------------------------------------------------------------------------
def test_meshes_and_package_uris_are_ignored(trimule_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["describe", str(trimule_copy / "trimule.yaml")]) == 0
    plain = capsys.readouterr().out
    geometry = ('<visual><origin xyz="0 0 0.1"/><geometry><mesh filename="package://no_such_package/meshes/sleeve.dae" '
                'scale="0.001 0.001 0.001"/></geometry><material name="grey"><color rgba="0.5 0.5 0.5 1"/></material></visual>'
                '<collision><geometry><mesh filename="file:///no/such/file.stl"/></geometry></collision>'
                '<collision><geometry><mesh filename="meshes/relative_missing.stl"/></geometry></collision>'
                '<visual><geometry><box size="0.1 0.2 0.3"/></geometry></visual>')
    edit(trimule_copy / "trimule.urdf", '<link name="sleeve">', '<link name="sleeve">' + geometry)
    edit(trimule_copy / "trimule.urdf", "</robot>", '<gazebo reference="sleeve"><material>Gazebo/Grey</material></gazebo>'
         '<transmission name="t"><type>transmission_interface/SimpleTransmission</type></transmission></robot>')
    assert main(["describe", str(trimule_copy / "trimule.yaml")]) == 0  # builds the Pinocchio model too
    assert capsys.readouterr().out == plain



# ---- text encodings ---------------------------------------------------------------------------------
def test_a_declared_encoding_is_honoured_on_both_sides(trimule_copy: Path) -> None:
    urdf = trimule_copy / "trimule.urdf"
    text = urdf.read_text().replace('<?xml version="1.0"?>', '<?xml version="1.0" encoding="ISO-8859-1"?>', 1)
    text = text.replace("<!-- reference point A (massless frame) -->", "<!-- point A, r\u00e9f\u00e9rence (massless frame) -->")
    urdf.write_bytes(text.encode("latin-1"))
    d = load_description(trimule_copy / "trimule.yaml")
    assert "r\u00e9f\u00e9rence" in d.urdf_text
    model = build_closed_loop_model(d)  # Pinocchio reads the decoded text
    assert model.model.njoints == len(d.joint_order) + 1


def test_undeclared_bytes_that_are_not_utf8(trimule_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    urdf = trimule_copy / "trimule.urdf"
    urdf.write_bytes(urdf.read_bytes().replace(b"reference point A", b"r\xe9f\xe9rence point A"))
    assert main(["describe", str(trimule_copy / "trimule.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"pkm-dyn: error: {urdf}: the URDF is not UTF-8 text (byte "), err


def test_the_ground_is_the_urdf_root(trimule_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    edit(trimule_copy / "trimule.yaml", "base_link: base", "base_link: sleeve")
    assert main(["describe", str(trimule_copy / "trimule.yaml")]) == 2
    assert capsys.readouterr().err == (f"pkm-dyn: error: {trimule_copy / 'trimule.yaml'}: base_link 'sleeve' is not the root of "
                                       "trimule.urdf's tree ('base'); the ground must be the root\n")
