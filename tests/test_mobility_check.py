"""Describe reports the mobility two ways; validate refuses a description whose
actuators do not match it."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.description.summary import grubler_kutzbach_mobility

REPO = Path(__file__).resolve().parent.parent
ROLL_JOINT = '''  <joint name="L{i}_roll" type="revolute">
    <parent link="L{i}_R_rod"/>
    <child link="L{i}_fork"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="{axis}"/>'''


@pytest.mark.parametrize("stem, expected", [("trimule/trimule", 3), ("trimule/trimule_shared_frame", 1),
                                            ("trimule/trimule_full", 3), ("exechon/exechon", 3), ("stewart/stewart", 6)])
def test_grubler_kutzbach_count(stem: str, expected: int) -> None:
    # hand counts, M = tree joints + 3 x point closures - 6 x closures: TriMule 12 + 9 - 18 = 3;
    # shared frame 10 + 9 - 18 = 1 (blind to its parallel s2 axes); full 21 + 0 - 18 = 3;
    # Exechon-like 5 + 5 + 5 tree joints - 2 welds x 6 = 3; Stewart (one leg's S in the tree)
    # 6 + 5 x 3 + 5 x 3 - 5 x 6 = 6
    assert grubler_kutzbach_mobility(load_description(REPO / "urdf" / f"{stem}.yaml")) == expected


def test_describe_reports_both_mobilities_of_the_overconstrained_shared_frame(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["describe", str(REPO / "urdf/trimule/trimule_shared_frame.yaml")]) == 0
    out = capsys.readouterr().out
    assert "Gruebler-Kutzbach count: 1" in out
    assert "closure Jacobian at home: rank 7 of 9 rows, 10 tree velocities -> mobility 3" in out
    assert "2 closure row(s) are redundant" in out


def test_validate_refuses_actuators_that_do_not_match_the_mobility(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # An Exechon-like whose roll bearings were given the R joints' axis by mistake: coaxial with
    # the R joint, each roll no longer relieves its limb's redundant constraint. The joint counts
    # still satisfy the loader (and Gruebler-Kutzbach still says 3), but the closure Jacobian
    # loses two rows of rank: mobility 5 (3 + two idle rolls) for 3 actuators.
    folder = tmp_path / "exechon"
    shutil.copytree(REPO / "urdf" / "exechon", folder)
    urdf = folder / "exechon.urdf"
    text = urdf.read_text()
    for i in (1, 2):
        old = ROLL_JOINT.format(i=i, axis="0.0 0.0 1.0")
        assert old in text
        text = text.replace(old, ROLL_JOINT.format(i=i, axis="1.0 0.0 0.0"))
    urdf.write_text(text)
    spec = folder / "exechon.yaml"
    assert grubler_kutzbach_mobility(load_description(spec)) == 3
    assert main(["describe", str(spec)]) == 0
    assert "-> mobility 5" in capsys.readouterr().out
    assert main(["validate", str(spec), "--out", str(tmp_path / "out"), "--samples", "11", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "mobility 5" in err and "3 actuated joints" in err and str(spec) in err and "Traceback" not in err
