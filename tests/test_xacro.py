"""A xacro description compiles with xacrodoc (no ROS) and is the same mechanism as its URDF, on
both solvers."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.errors import DescriptionError
from pkm_dyn.pinocchio_model import build_closed_loop_model

XACRO_NS = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'


def _trimule_xacro(folder: Path) -> Path:
    """trimule.urdf rewritten as trimule.urdf.xacro: the rods' 0.4 m offset a xacro property, the
    platform's three S frames from one macro, and a package:// mesh."""
    text = (folder / "trimule.urdf").read_text()
    header = '<robot name="trimule_paper">'
    assert header in text and text.count('xyz="0.0 0.0 -0.4"') == 3
    text = text.replace(header, f'<robot name="trimule_paper" {XACRO_NS}>\n  <xacro:property name="rod_offset_m" value="0.4"/>\n'
                        '  <xacro:macro name="massless" params="name"><link name="${name}"/></xacro:macro>')
    text = text.replace('xyz="0.0 0.0 -0.4"', 'xyz="0.0 0.0 ${-rod_offset_m}"')
    for frame in ("platform_S1", "platform_S2", "platform_S3"):
        old = f'<link name="{frame}"/>'
        assert old in text
        text = text.replace(old, f'<xacro:massless name="{frame}"/>')
    text = text.replace('<link name="sleeve">', '<link name="sleeve"><visual><geometry><mesh filename="package://trimule_description/meshes/sleeve.stl"/>'
                        '</geometry></visual>')
    path = folder / "trimule.urdf.xacro"
    path.write_text(text)
    return path


def _without_paths(text: str) -> str:
    return "\n".join(line for line in text.splitlines() if not line.lstrip().startswith(("URDF:", "sidecar:")))


def test_a_sidecar_naming_a_xacro_describes_the_same_mechanism(trimule_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    xacro = _trimule_xacro(trimule_copy)
    sidecar = trimule_copy / "trimule_xacro.yaml"
    sidecar.write_text((trimule_copy / "trimule.yaml").read_text().replace("urdf: trimule.urdf", "urdf: trimule.urdf.xacro"))
    assert main(["describe", str(trimule_copy / "trimule.yaml")]) == 0
    plain = capsys.readouterr().out
    assert main(["describe", str(sidecar)]) == 0
    compiled = capsys.readouterr().out
    assert f"URDF:    {xacro}" in compiled and "${" not in compiled
    assert _without_paths(compiled) == _without_paths(plain)
    assert len(_without_paths(plain).splitlines()) > 20  # the comparison covers the whole summary


def test_both_solvers_read_the_compiled_text(trimule_copy: Path) -> None:
    _trimule_xacro(trimule_copy)
    (trimule_copy / "trimule.urdf").unlink()  # nothing can fall back on the URDF
    (trimule_copy / "trimule.yaml").write_text(
        (trimule_copy / "trimule.yaml").read_text().replace("urdf: trimule.urdf", "urdf: trimule.urdf.xacro"))
    d = load_description(trimule_copy / "trimule.yaml")
    assert "rod_offset_m" not in d.urdf_text and '<link name="platform_S2"/>' in d.urdf_text
    np.testing.assert_array_equal(d.joints["L2_P"].origin[:3, 3], [0.0, 0.0, -0.4])
    closed = build_closed_loop_model(d)  # Pinocchio reads d.urdf_text: the xacro file is not a URDF
    reference = build_closed_loop_model(load_description(Path(__file__).resolve().parent.parent / "urdf" / "trimule" / "trimule.yaml"))
    assert closed.joint_names == reference.joint_names
    for jid in range(1, closed.model.njoints):
        np.testing.assert_array_equal(closed.model.jointPlacements[jid].homogeneous, reference.model.jointPlacements[jid].homogeneous)
        np.testing.assert_array_equal(closed.model.inertias[jid].matrix(), reference.model.inertias[jid].matrix())
    np.testing.assert_allclose(closed.q_home, reference.q_home, rtol=0, atol=1e-15)


def test_a_xacro_spec_finds_its_same_stem_sidecar(trimule_copy: Path) -> None:
    xacro = _trimule_xacro(trimule_copy)
    (trimule_copy / "trimule.yaml").write_text(
        (trimule_copy / "trimule.yaml").read_text().replace("urdf: trimule.urdf", "urdf: trimule.urdf.xacro"))
    d = load_description(xacro)  # robot.urdf.xacro -> robot.yaml, not read as a sidecar itself
    assert d.sidecar_path.endswith("trimule.yaml") and d.urdf_path == str(xacro)


def test_a_xacro_without_sidecar_says_what_it_is(trimule_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    xacro = _trimule_xacro(trimule_copy)
    (trimule_copy / "trimule.yaml").unlink()
    assert main(["describe", str(xacro)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"pkm-dyn: error: {xacro}: no sidecar trimule.yaml beside this URDF, "
                                                   "which is a tree with 12 moving joints in 4 branches"), err


@pytest.mark.parametrize("body, fragment", [
    ('<xacro:include filename="$(find no_such_package)/robot.xacro"/>', "Package not found: no_such_package"),
    ('<link name="${undefined_property}"/>', "name 'undefined_property' is not defined"),
    ('<xacro:no_such_macro/>', "unknown macro name: xacro:no_such_macro"),
    ('<link name="a"', "xacro cannot compile this file"),
])
def test_a_xacro_that_does_not_compile_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, fragment: str) -> None:
    path = tmp_path / "bad.urdf.xacro"
    path.write_text(f'<robot name="bad" {XACRO_NS}>{body}</robot>')
    assert main(["init", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"pkm-dyn: error: {path}: xacro cannot compile this file: ") and fragment in err, err
    assert not (tmp_path / "bad.yaml").exists()


def test_a_missing_xacro_file(tmp_path: Path) -> None:
    (tmp_path / "robot.yaml").write_text(
        "urdf: nothing.urdf.xacro\nplatform: {link: p}\nactuated_joints: [a, b]\nclosures: []\nlimbs: [{name: l}]\n"
        "task_coordinates: [{axis: [1, 0, 0]}, {axis: [0, 1, 0]}]\nhome: {}\n")  # schema-valid: the missing file is at fault
    with pytest.raises(DescriptionError, match="nothing.urdf.xacro: xacro file not found"):
        load_description(tmp_path / "robot.yaml")


def test_what_xacro_prints_becomes_one_warning_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "w.urdf.xacro"
    path.write_text(f'<robot name="w" {XACRO_NS}><xacro:property name="pi" value="3.14"/><link name="a"/><link name="b"/>'
                    '<joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint></robot>')
    assert main(["init", str(path)]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"pkm-dyn: warning: {path}: xacro: ") and "redefining global symbol: pi" in err, err
    assert (tmp_path / "w.yaml").exists()
