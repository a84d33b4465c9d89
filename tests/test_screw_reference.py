"""The screw solver against its own stored results (tests/data/screw_reference.npz).

The reference was written by tests/data/make_screw_reference.py with the solver as it was before
its kinematics were batched for speed (the commit is stored in the file); the rewrite must
reproduce it on every shipped description to round-off, not merely to the cross-validation's
tolerances. The physics itself is checked elsewhere (against Pinocchio, power balance, RNEA).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_dyn import screw
from pkm_dyn.description import load_description
from pkm_dyn.trajectory import description_samples

REPO = Path(__file__).resolve().parent.parent
REFERENCE = np.load(REPO / "tests" / "data" / "screw_reference.npz")
CASES = [str(c) for c in REFERENCE["cases"]]
STRIDE = int(REFERENCE["wide_stride"])

#: Tree joint positions [rad, m]: both solvers stop Newton at a residual below RESIDUAL_TOL =
#: 1e-12 (m, rad), in practice ~1e-16 after the quadratic final step, so two converged solutions
#: differ by at most |J^+| x 2e-12 with |J^+| = 1/sigma_min of the residual Jacobian, of order 1-100
#: on the shipped descriptions (m or rad per m): 1e-10 covers it; a wrong sign anywhere in the
#: kinematics moves q by far more. Measured worst: 9e-16 (the 3-RPS).
Q_ATOL = 1e-10
#: Forces, twists, reactions: relative to the channel's peak |value| over the trajectory (for a
#: twist or wrench, each 3-vector half (v, w) or (f, m) of a body or joint is one channel: a
#: component can be small just by the orientation of the axes). They depend smoothly on q
#: (condition numbers of J_i, W below ~100 here), so a q difference of 1e-10 changes them by
#: ~1e-8 relative at the very worst; round-off of the 6x6 solves and sums is ~1e-14. A dropped
#: body or a sign error changes them by percent. Measured worst: F_a 1.9e-15, F_c 1e-13 (the
#: Tricept), conditions 1e-14; twists 5e-10 and reactions 3e-10, both in channels that are zero in
#: exact arithmetic (compared at ZERO_CHANNEL of their group's peak: 5e-16 of that peak).
REL_TOL = 1e-8
#: A channel whose peak is below this fraction of the largest of its group (all bodies' twists,
#: all joints' reactions, all of F_a or F_c) is zero in exact arithmetic (the angular velocity of
#: a body on a prismatic joint, a balanced component) and holds round-off only (~1e-16 of the
#: group's peak): it is compared relative to this fraction of the group's peak instead.
ZERO_CHANNEL = 1e-6


def _case_result(case: str):
    spec, _, variant = case.partition("@")
    description = load_description(REPO / "urdf" / f"{spec}.yaml")
    samples = description_samples(description, samples=int(REFERENCE["samples"]))
    np.testing.assert_array_equal(samples.time_s, REFERENCE[f"{spec}:time_s"])
    if variant == "paper":
        return screw.solve(description, samples, assumptions=screw.PaperAssumptions.paper())
    if variant == "joint_state":
        q = REFERENCE[f"{spec}:joint_positions"]
        return screw.solve_joint_state(description, q, REFERENCE[f"{case}:joint_velocities"],
                                       REFERENCE[f"{case}:joint_accelerations"], time_s=samples.time_s)
    return screw.solve(description, samples)


def _relative_error(new: np.ndarray, old: np.ndarray, *, halves: bool = False) -> float:
    """Largest |new - old| over the samples, per channel relative to its peak; a channel is a
    trailing index (F_a, F_c), or with ``halves`` a 3-vector half of each trailing 6-vector."""
    assert new.shape == old.shape, (new.shape, old.shape)
    if old.size == 0:
        return 0.0
    if halves:
        new, old = new.reshape(new.shape[:-1] + (2, 3)), old.reshape(old.shape[:-1] + (2, 3))
        peak = np.abs(old).max(axis=(0, -1))[..., None]
    else:
        peak = np.abs(old).max(axis=0)
    scale = np.maximum(peak, ZERO_CHANNEL * peak.max(initial=0.0))
    scale = np.where(scale > 0.0, scale, 1.0)
    return float((np.abs(new - old).max(axis=0) / scale).max())


def worst_differences(case: str) -> dict[str, float]:
    """The new solver's worst differences from the reference for ``case``, by quantity."""
    result = _case_result(case)
    ref = {name: REFERENCE[f"{case}:{name}"] for name in
           ("joint_positions", "F_a", "F_c", "condition_W", "condition_J", "body_twists_L", "reactions_wrench_K")}
    return {
        "q": float(np.abs(result.joint_positions - ref["joint_positions"]).max()),
        "F_a": _relative_error(result.forces.F_a, ref["F_a"]),
        "F_c": _relative_error(result.forces.F_c, ref["F_c"]),
        "condition_W": float(np.abs(result.condition_W / ref["condition_W"] - 1.0).max()),
        "condition_J": float(np.abs(result.condition_J / ref["condition_J"] - 1.0).max()),
        "body_twists_L": _relative_error(result.body_twists_L[::STRIDE], ref["body_twists_L"], halves=True),
        "reactions": _relative_error(result.reactions.wrench_K[::STRIDE], ref["reactions_wrench_K"], halves=True),
    }


def test_reference_covers_every_shipped_description() -> None:
    shipped = {f"{p.parent.name}/{p.stem}" for p in REPO.glob("urdf/*/*.yaml")}
    assert shipped <= set(CASES), shipped - set(CASES)
    assert len(str(REFERENCE["commit"])) == 40


@pytest.mark.parametrize("case", CASES)
def test_screw_solver_reproduces_reference(case: str) -> None:
    worst = worst_differences(case)
    assert worst["q"] <= Q_ATOL, worst
    # 2-norm condition numbers from singular values either way: round-off ~1e-15 relative, plus
    # their smooth dependence on q (cond x 1e-10 at most)
    assert worst["condition_W"] <= REL_TOL and worst["condition_J"] <= REL_TOL, worst
    for name in ("F_a", "F_c", "body_twists_L", "reactions"):
        assert worst[name] <= REL_TOL, (name, worst)


if __name__ == "__main__":  # print the measured worst differences
    for case in CASES:
        print(case, {k: f"{v:.1e}" for k, v in worst_differences(case).items()})
