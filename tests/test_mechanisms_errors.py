"""What the loader says when a description of the mechanism family is wrong (data for the
walk-through): each test breaks one thing in a temporary copy and checks the message names it."""
from __future__ import annotations

import re
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from pkm_dyn.description.loader import load_description
from pkm_dyn.errors import DescriptionError

ROOT = Path(__file__).resolve().parents[1]


def _broken(tmp_path: Path, name: str, edit: Callable[[dict], None]) -> Path:
    folder = tmp_path / name
    shutil.copytree(ROOT / "urdf" / name, folder)
    sidecar = folder / f"{name}.yaml"
    data = yaml.safe_load(sidecar.read_text())
    edit(data)
    sidecar.write_text(yaml.safe_dump(data, sort_keys=False))
    return sidecar


def _limb(data: dict, name: str) -> dict:
    return next(limb for limb in data["limbs"] if limb["name"] == name)


def test_missing_virtual_joint(tmp_path: Path) -> None:
    def edit(data: dict) -> None:
        del _limb(data, "limb2")["virtual_joints"]

    with pytest.raises(DescriptionError, match=re.escape("limb 'limb2' has 2 tree joints + 3 cut-joint axes + 0 virtual joints = 5")):
        load_description(_broken(tmp_path, "three_rps", edit))


def test_weld_declared_as_point(tmp_path: Path) -> None:
    """A point closure cuts an S joint (3 joints); the Exechon's R joints are in the tree already."""
    def edit(data: dict) -> None:
        data["closures"][0]["type"] = "point"

    with pytest.raises(DescriptionError, match=re.escape("limb 'limb1' has 5 tree joints + 3 cut-joint axes + 1 virtual joints = 9")):
        load_description(_broken(tmp_path, "exechon", edit))


def test_actuator_missing(tmp_path: Path) -> None:
    def edit(data: dict) -> None:
        data["actuated_joints"].remove("L6_P")
        data["task_coordinates"].pop()
        del data["trajectory"]

    with pytest.raises(DescriptionError, match=re.escape("5 actuated joints + 0 virtual joints = 5; they must number six")):
        load_description(_broken(tmp_path, "stewart", edit))


def test_home_that_does_not_close(tmp_path: Path) -> None:
    def edit(data: dict) -> None:
        data["home"]["L1_P"] += 1e-3

    with pytest.raises(DescriptionError, match=r"home configuration does not close closure 'S1': .* are 1\.0\d*e-03 m apart"):
        load_description(_broken(tmp_path, "tricept", edit))


def test_task_coordinate_off_the_platform(tmp_path: Path) -> None:
    def edit(data: dict) -> None:
        data["task_coordinates"][0]["frame"] = "L1_rod"

    with pytest.raises(DescriptionError, match=re.escape("task coordinate 'z_A': frame 'L1_rod' is not on the platform")):
        load_description(_broken(tmp_path, "three_rps", edit))


def test_weld_frame_on_the_wrong_side(tmp_path: Path) -> None:
    def edit(data: dict) -> None:
        data["closures"][0]["frame1"], data["closures"][0]["frame2"] = "platform_R1", "L1_R_out"

    with pytest.raises(DescriptionError, match=re.escape("closure 'W1': frame2 'L1_R_out' must be on the platform")):
        load_description(_broken(tmp_path, "exechon", edit))
