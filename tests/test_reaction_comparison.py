"""The joint-reaction channel group of ``validate``: components in K (a wrong direction of the
same magnitude fails), floors for moments that vanish by construction, the report's files."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pkm_dyn.cli import main
from pkm_dyn.description.reaction_joints import ReactionJoint
from pkm_dyn.harness.compare_reactions import compare_reactions
from pkm_dyn.joint_reactions import JointReactions

from .conftest import TRIMULE_DIR


def _record(solver: str, wrench: np.ndarray, indeterminate: tuple[str, ...] = ()) -> JointReactions:
    n, j = wrench.shape[:2]
    joints = tuple(ReactionJoint(f"J{k}", "revolute", "a", "b", ("limb",), False, np.array([0.0, 0.0, 1.0]))
                   for k in range(j))
    return JointReactions(solver=solver, time_s=np.linspace(0.0, 1.0, n), joints=joints, wrench_K=wrench,
                          wrench_child=wrench, origin_K=np.zeros((n, j, 3)), R_K_child=np.tile(np.eye(3), (n, j, 1, 1)),
                          indeterminate=indeterminate)


def test_a_wrong_direction_of_the_same_magnitude_fails() -> None:
    rng = np.random.default_rng(0)
    reference = rng.normal(size=(5, 2, 6)) * 100.0
    turned = reference.copy()
    turned[:, 1, :3] = reference[:, 1, [1, 0, 2]]  # same |f|, another direction
    result = compare_reactions(_record("pinocchio", reference), _record("screw", turned), 1e-8)
    assert np.allclose(np.linalg.norm(turned[..., :3], axis=-1), np.linalg.norm(reference[..., :3], axis=-1))
    assert [s.passed for s in result.joints] == [True, False] and not result.passed
    assert result.worst.joint == "J1" and result.worst.force_rel > 1e-3


def test_round_off_on_a_zero_moment_is_floored_and_flags_must_agree() -> None:
    reference = np.zeros((4, 1, 6))
    reference[:, 0, :3] = 1000.0  # N; the moment is zero by construction (an S joint's)
    noisy = reference.copy()
    noisy[:, 0, 3:] = 1e-12  # N m of round-off
    result = compare_reactions(_record("pinocchio", reference), _record("screw", noisy), 1e-8)
    assert result.passed and result.joints[0].moment_rel < 1e-8
    flagged = compare_reactions(_record("pinocchio", reference, ("J0",)), _record("screw", noisy + 5.0), 1e-8)
    assert not flagged.joints[0].compared and not flagged.passed  # the screw side did not flag J0


def test_validate_reports_the_reactions(tmp_path: Path, capsys) -> None:
    assert main(["validate", str(TRIMULE_DIR / "trimule_loaded.yaml"), "--samples", "3", "--quiet", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "joint reactions" in out and "S1" in out
    doc = json.loads((tmp_path / "residuals.json").read_text())
    group = doc["reactions"]
    assert group["components"] == "K" and group["passed"] and len(group["joints"]) == 15
    assert all(j["max_rel"] < 1e-8 for j in group["joints"].values())
    with np.load(tmp_path / "joint_reactions.npz") as record:  # both solvers' records, 15 joints
        assert record["screw_wrench_K"].shape == record["pinocchio_wrench_child"].shape == (3, 15, 6)
        assert "S1" in record["screw_joint_names"] and "L1_P" in record["pinocchio_joint_names"]
    assert (tmp_path / "reaction_residuals.png").stat().st_size > 0
    assert "## Joint reactions" in (tmp_path / "report.md").read_text()
