"""Bad input gets one clear error naming the file and the element at fault."""
from __future__ import annotations

from pathlib import Path

import pytest

from pkm_dyn.description import load_description
from pkm_dyn.errors import DescriptionError

from .conftest import edit

# (file, old text, new text, expected message fragment)
CASES = {
    "malformed XML": ("trimule.urdf", '<link name="sleeve">', '<link name="sleeve"', "malformed XML"),
    "missing link": ("trimule.yaml", "platform: {link: platform,", "platform: {link: platfrom,",
                     "platform.link: link/frame 'platfrom' is not in trimule.urdf (did you mean 'platform'?)"),
    "missing frame": ("trimule.yaml", "frame1: L2_S_rod", "frame1: L2_S_road",
                      "closure 'S2' frame1: link/frame 'L2_S_road' is not in trimule.urdf"),
    "missing joint": ("trimule.yaml", "{joint: L3_P,", "{joint: L3_PP,",
                      "actuated_joints: joint 'L3_PP' is not in trimule.urdf (did you mean 'L3_P'?)"),
    "fixed actuated joint": ("trimule.yaml", "{joint: L3_P,",
                             "{joint: A_frame,", "joint 'A_frame' is fixed"),
    "unknown closure type": ("trimule.yaml", "{name: S3, type: point,", "{name: S3, type: ball,",
                             "closures[2].type (line 15): 'ball' is not one of 'point', 'weld'"),
    "zero axis": ("trimule.urdf", '<joint name="R2" type="revolute">', '<joint name="R2" type="revolute">\n    <axis xyz="0 0 0"/>',
                  "joint 'R2': axis has zero length"),
    "negative mass": ("trimule.urdf", '<mass value="14.329"/>', '<mass value="-14.329"/>',
                      "link 'sleeve': mass -14.329 kg is negative"),
    "inertia not positive definite": ("trimule.urdf", 'ixx="0.126"', 'ixx="-0.126"', "link 'sleeve': inertia tensor is not positive semi-definite"),
    "triangle inequality": ("trimule.urdf", 'izz="0.115"', 'izz="0.5"', "link 'sleeve': principal moments"),
    "home does not close": ("trimule.yaml", "  L2_P: 0.8305118903423359", "  L2_P: 0.85",
                            "home configuration does not close closure 'S2'"),
    "virtual joints do not complete a limb": (
        "trimule.yaml", "      - {name: Fn, type: prismatic, link: sleeve, axis: [1.0, 0.0, 0.0], label: constraint force along n}\n", "",
        "limb 'limb4' has 3 tree joints + 0 cut-joint axes + 2 virtual joints = 5"),
    "actuated plus virtual is not six": ("trimule.yaml", "  - {joint: L3_P, label: limb 3 actuator}\n",
                                         "  - {joint: L3_P, label: limb 3 actuator}\n" "  - L1_U1\n", "4 actuated joints + 3 virtual joints = 7"),
    "virtual joint on a missing link": ("trimule.yaml", "link: sleeve, axis", "link: slieve, axis",
                                        "limb 'limb4' virtual joint 'Fn' link: link/frame 'slieve' is not in trimule.urdf"),
    "malformed YAML": ("trimule.yaml", "limbs:\n", "limbs: [\n", "malformed YAML"),
    "unknown sidecar key": ("trimule.yaml", "base_link: base", "base_link: base\nclosure: []", "line 6: unknown top-level key 'closure' (did you mean 'closures'?)"),
    "armature not a number": ("trimule.yaml", "  - {joint: L3_P, label: limb 3 actuator}\n",
                              "  - {joint: L3_P, label: limb 3 actuator}\n" "armature: {L1_P: heavy}\n", "armature.L1_P (line 12): expected a number, got the text 'heavy'"),
    "note that is not text": ("trimule.yaml", "notes:\n", "notes:\n  - gravity: down\n", "notes[0] (line 50): expected text, got a mapping (quote text that contains ': ')"),
    "virtual joint on another limb": ("trimule.yaml", "link: sleeve, axis", "link: L1_rod, axis",
                                      "limb 'limb4' virtual joint 'Fn': link 'L1_rod' is not on this limb's chain"),
    "trajectory duration not a number": ("trimule.yaml", "duration_s: 2.0", "duration_s: two", "trajectory.duration_s (line 34): expected a number, got the text 'two'"),
    "trajectory radius not a number": ("trimule.yaml", "radius_m: 0.45", "radius_m: big", "trajectory.radius_m (line 33): expected a number, got the text 'big'"),
    "trajectory axes not indices": ("trimule.yaml", "radius_m: 0.45", "radius_m: 0.45\n  axes: [0, x]", "trajectory.axes[1] (line 34): expected a whole number, got the text 'x'"),
    "trajectory samples not a count": ("trimule.yaml", "samples: 1001", "samples: many", "trajectory.samples (line 35): expected a whole number, got the text 'many'"),
    "joints forming a cycle": ("trimule.urdf", "</robot>", '<link name="X"/><link name="Y"/><joint name="xy" type="fixed"><parent link="X"/>'
                               '<child link="Y"/></joint><joint name="yx" type="fixed"><parent link="Y"/><child link="X"/></joint></robot>',
                               "link(s) ['X', 'Y'] are not reached from the root 'base'"),
}


@pytest.mark.parametrize("case", CASES)
def test_bad_input_is_named(case: str, trimule_copy: Path) -> None:
    filename, old, new, fragment = CASES[case]
    edit(trimule_copy / filename, old, new)
    with pytest.raises(DescriptionError) as info:
        load_description(trimule_copy / "trimule.yaml")
    message = str(info.value)
    assert fragment in message
    assert message.startswith(str(trimule_copy / filename)), message  # names the file at fault


def test_a_link_without_inertial_is_massless(trimule_copy: Path) -> None:
    d = load_description(trimule_copy / "trimule.yaml")
    assert d.links["A"].inertial is None
    assert "A" not in d.massive_links()


def test_urdf_path_with_sidecar_beside_it(trimule_copy: Path) -> None:
    d = load_description(trimule_copy / "trimule.urdf")
    assert d.sidecar_path.endswith("trimule.yaml")


def test_urdf_without_sidecar(tmp_path: Path, trimule_copy: Path) -> None:
    (trimule_copy / "trimule.yaml").unlink()
    with pytest.raises(DescriptionError, match="no sidecar trimule.yaml beside this URDF"):
        load_description(trimule_copy / "trimule.urdf")
