"""`pkm-dyn init ROBOT.urdf` writes a commented sidecar skeleton: valid YAML, the URDF's joints
and frames listed, a placeholder wherever a person must choose, refused in one line until they do."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
import yaml

from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.description.skeleton import PLACEHOLDER_PREFIX, SCHEMA_PATH, find_placeholder

from .conftest import TRIMULE_DIR, TRIMULE_SPEC


@pytest.fixture
def lone_urdf(tmp_path: Path) -> Path:
    """The TriMule's URDF alone in a folder (no sidecar)."""
    target = tmp_path / "robot" / "trimule.urdf"
    target.parent.mkdir()
    shutil.copy(TRIMULE_DIR / "trimule.urdf", target)
    return target


def test_the_skeleton_parses_and_is_refused_only_for_its_placeholders(lone_urdf: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["init", str(lone_urdf)]) == 0
    sidecar = lone_urdf.with_suffix(".yaml")
    assert f"wrote the sidecar skeleton {sidecar}" in capsys.readouterr().out
    text = sidecar.read_text()
    assert text.splitlines()[0] == f"# yaml-language-server: $schema={SCHEMA_PATH.resolve().as_uri()}"
    data = yaml.safe_load(text)
    shipped = yaml.safe_load(TRIMULE_SPEC.read_text())
    assert tuple(data["home"]) == load_description(TRIMULE_SPEC).joint_order  # every moving joint, depth-first
    assert data["home"]["P4"] == pytest.approx(0.95) and data["home"]["R1"] == 0.0  # mid-limit
    for name in shipped["home"]:
        assert f"#   {name} " in text  # listed in the comments
    for frame in ("A", "platform_S1", "L1_S_rod", "L3_S_rod"):
        assert frame in text.split("\nname:")[0]  # candidate frames, in the comments
    assert find_placeholder(data) == ("platform.link", f"{PLACEHOLDER_PREFIX}: the platform link, one of the candidates above>")
    for argv in (["describe", str(sidecar)], ["describe", str(lone_urdf)], ["assemble", str(sidecar)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err == (f"pkm-dyn: error: {sidecar}: platform.link: placeholder '<FILL: the platform link, one of the "
                       "candidates above>' from `pkm-dyn init` is still there; replace it (the comments above it say with what)\n")


def test_every_placeholder_is_found(lone_urdf: Path) -> None:
    assert main(["init", str(lone_urdf)]) == 0
    data = yaml.safe_load(lone_urdf.with_suffix(".yaml").read_text())
    paths = []
    while (found := find_placeholder(data)) is not None:
        paths.append(found[0])
        keys = [int(index) if index else name for name, index in re.findall(r"([^.\[\]]+)|\[(\d+)\]", found[0])]
        holder = data
        for key in keys[:-1]:
            holder = holder[key]
        holder[keys[-1]] = "filled"
    assert paths == ["platform.link", "platform.reference_frame", "actuated_joints[0]",
                     *[f"closures[{i}].frame{k}" for i in range(3) for k in (1, 2)],
                     "limbs[3].virtual_joints[0].name", "limbs[3].virtual_joints[0].link",
                     *[f"task_coordinates[{i}].frame" for i in range(3)]]


def test_the_skeleton_filled_in_is_the_shipped_description(lone_urdf: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # fill the placeholders (and the free choices: gravity, name, notes, an assembled home) with the
    # shipped TriMule's values: what the skeleton decided itself (urdf, base, closures, limbs, task
    # axes) must then give the same description
    out = lone_urdf.parent / "sub" / "mine.yaml"
    out.parent.mkdir()
    assert main(["init", str(lone_urdf), "--out", str(out)]) == 0
    data = yaml.safe_load(out.read_text())
    shipped = yaml.safe_load(TRIMULE_SPEC.read_text())
    assert data["urdf"] == "../trimule.urdf"
    for key in ("name", "platform", "actuated_joints", "gravity_m_s2", "home", "notes"):
        data[key] = shipped[key]
    for mine, theirs in zip(data["closures"], shipped["closures"], strict=True):
        mine["frame1"], mine["frame2"] = theirs["frame1"], theirs["frame2"]
    data["limbs"][3]["virtual_joints"] = shipped["limbs"][3]["virtual_joints"]
    for task in data["task_coordinates"]:
        task["frame"] = "A"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    capsys.readouterr()
    assert main(["describe", str(out)]) == 0
    mine = capsys.readouterr().out.splitlines()
    assert main(["describe", str(TRIMULE_SPEC)]) == 0
    theirs = capsys.readouterr().out.splitlines()
    assert mine[3:] == theirs[3:] and len(theirs) > 40  # all but the URDF and sidecar paths
    load_description(out)


def test_init_never_overwrites(lone_urdf: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sidecar = lone_urdf.with_suffix(".yaml")
    sidecar.write_text("# mine\n")
    assert main(["init", str(lone_urdf)]) == 2
    assert capsys.readouterr().err == f"pkm-dyn: error: {sidecar}: already exists; pkm-dyn init never overwrites a file (give --out)\n"
    assert sidecar.read_text() == "# mine\n"
    assert main(["init", str(lone_urdf), "--out", str(lone_urdf.parent / "no_such_folder" / "x.yaml")]) == 2
    assert "--out: folder" in capsys.readouterr().err


def test_init_on_a_serial_arm(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robots = pytest.importorskip("example_robot_data.robots_loader")
    source = Path(robots.UR5Loader().df_path).resolve()
    urdf = tmp_path / source.name
    shutil.copy(source, urdf)
    assert main(["describe", str(urdf)]) == 2
    assert ("which is a serial arm with 6 moving joints; pkm-dyn describes parallel mechanisms" in capsys.readouterr().err)
    out = tmp_path / "ur5.yaml"
    assert main(["init", str(urdf), "--out", str(out)]) == 0
    text = out.read_text()
    assert "it is a serial arm with 6 moving joints" in text
    assert len(yaml.safe_load(text)["home"]) == 6


def test_names_with_line_breaks_stay_in_their_comments(tmp_path: Path) -> None:
    urdf = tmp_path / "odd.urdf"
    urdf.write_text('<robot name="odd"><link name="base"/><link name="arm&#10;home: {}"/>'
                    '<joint name="j&#10;x: 1" type="continuous"><parent link="base"/><child link="arm&#10;home: {}"/></joint></robot>')
    assert main(["init", str(urdf)]) == 0
    data = yaml.safe_load(urdf.with_suffix(".yaml").read_text())
    assert list(data["home"]) == ["j\nx: 1"] and "x" not in data
