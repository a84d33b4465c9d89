"""The Pinocchio closed-loop solver against its stored reference (``tests/data/pinocchio_reference.npz``,
written by ``tests/data/make_pinocchio_reference.py`` with the per-sample solver, before it was
restructured into batched passes): the same motion, forces and reactions on every shipped
description, to round-off.

A regression test, not a physics test: the physics is checked in ``tests/test_pinocchio_physics.py``
(power balance, static equilibrium, finite differences) and against the screw solver in the harness.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_dyn import pinocchio_model
from pkm_dyn.description import load_description
from pkm_dyn.description.catalog import shipped_descriptions
from pkm_dyn.pinocchio_model import PinocchioResult
from pkm_dyn.trajectory import description_samples

REFERENCE = Path(__file__).resolve().parent / "data" / "pinocchio_reference.npz"
NAMES = sorted(shipped_descriptions())

#: q [rad, m]: both solves stop Newton below NEWTON_TOLERANCE (1e-13) on the closure and task
#: residuals, from different warm starts; two such solutions differ by at most kappa(K) times the
#: residual, kappa(K) <= 31 on the shipped trajectories (kinematics.CONDITION_NUMBER_BOUND's note),
#: i.e. 3e-12. 1e-11 keeps a factor 3 over that bound (quadratic convergence usually leaves ~1e-16).
Q_ATOL = 1e-11
#: v, a, lambda, reactions, per channel, relative to that channel's peak over the trajectory:
#: each is a least-squares / LU solve with condition number <= 31 (K) or <= 25 ([S J^T]) of
#: inputs that change by the q difference above (3e-12 relative to unit lever arms) and by
#: round-off (eps = 2.2e-16 times a few hundred operations): kappa * 3e-12 ~ 1e-10 for a channel
#: near its kind's largest, more for a small one (its round-off is that of the large channels it
#: is computed from). Measured worst (printed with -s): v 2.8e-11, a 3.1e-11 (the Exechon),
#: lambda 5.2e-11, reactions 7.6e-11 (the weld TriMule's small moment channels); 1e-9 leaves a
#: decade over them.
REL_TOL = 1e-9
#: F_a and F_c, per channel, relative to its peak: determinate forces of order 1e2-1e3 N out of
#: the same solves; measured worst 1.7e-13 (F_a) and 1.6e-12 (F_c, the 3-RPS), so 1e-10 is met
#: with a factor 60 to spare and still fails any change of the forces above round-off.
FORCE_REL_TOL = 1e-10
#: A channel's scale is its own peak, but at least this fraction of the largest channel of its kind
#: (a channel that is zero or tiny, e.g. the moment of a point closure or an F_c of a few 1e-8 N m,
#: holds round-off of the big channels it is computed from, ~1e-15 of their size).
FLOOR_OF_LARGEST = 1e-4


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(REFERENCE) as data:
        return {key: data[key] for key in data.files}


def _solve(name: str, samples: int) -> PinocchioResult:
    description = load_description(shipped_descriptions()[name].sidecar)
    return pinocchio_model.solve(description, description_samples(description, samples=samples))


def _worst_relative(new: np.ndarray, old: np.ndarray, keep: np.ndarray) -> float:
    """max over kept channels (last axis) of max |new - old| / scale (see FLOOR_OF_LARGEST)."""
    assert new.shape == old.shape, (new.shape, old.shape)
    if not keep.any():
        return 0.0
    axes = tuple(range(old.ndim - 1))
    peak = np.max(np.abs(old), axis=axes)
    scale = np.maximum(peak, FLOOR_OF_LARGEST * float(np.max(peak[keep])) if np.max(peak[keep]) > 0 else 1.0)
    error = np.max(np.abs(new - old), axis=axes) / scale
    return float(np.max(error[keep]))


def test_the_reference_covers_every_shipped_description(reference: dict[str, np.ndarray]) -> None:
    stored = {key.split("/")[0] for key in reference if "/" in key}
    assert stored == set(NAMES), "regenerate tests/data/pinocchio_reference.npz (a description was added or removed)"
    assert len(str(reference["commit"])) >= 40


@pytest.mark.parametrize("name", NAMES)
def test_the_solver_reproduces_its_reference(name: str, reference: dict[str, np.ndarray]) -> None:
    ref = {key.split("/", 1)[1]: value for key, value in reference.items() if key.startswith(name + "/")}
    result = _solve(name, int(reference["samples"]))
    np.testing.assert_array_equal(result.time_s, ref["time_s"])
    # the indeterminacy analysis names the same channels
    assert result.indeterminate == tuple(ref["indeterminate"])
    assert result.indeterminate_constraints == tuple(ref["indeterminate_constraints"])
    assert result.reactions is not None
    assert result.reactions.names == tuple(ref["reaction_names"])
    assert result.reactions.indeterminate == tuple(ref["indeterminate_reactions"])

    q_error = float(np.max(np.abs(result.q - ref["q"])))
    assert q_error < Q_ATOL, f"{name}: q differs by {q_error:.3e}"
    stride = int(reference["reaction_stride"])
    lam_keep = np.array([label not in set(ref["indeterminate"]) for label in result.lambda_labels], dtype=bool)
    fc_keep = np.array([c not in set(ref["indeterminate_constraints"]) for c in result.forces.constraint_names], dtype=bool)
    joint_keep = np.array([j not in set(ref["indeterminate_reactions"]) for j in result.reactions.names], dtype=bool)
    channels = {
        "v": (result.v, ref["v"], np.ones(result.v.shape[1], dtype=bool)),
        "a": (result.a, ref["a"], np.ones(result.a.shape[1], dtype=bool)),
        "F_a": (result.F_a, ref["F_a"], np.ones(result.F_a.shape[1], dtype=bool)),
        "F_c": (result.F_c, ref["F_c"], fc_keep),
        "lambda": (result.lambda_, ref["lambda"], lam_keep),
        # (N, J, 6) -> (N, 6 J): one channel per joint component; indeterminate joints dropped
        "reactions": (result.reactions.wrench_K[::stride].reshape(-1, 6 * len(joint_keep)),
                      ref["reaction_K"].reshape(-1, 6 * len(joint_keep)), np.repeat(joint_keep, 6)),
    }
    worst = {key: _worst_relative(*values) for key, values in channels.items()}
    print(f"{name}: q {q_error:.1e}", " ".join(f"{key} {value:.1e}" for key, value in worst.items()))
    tolerance = {"F_a": FORCE_REL_TOL, "F_c": FORCE_REL_TOL}
    failing = {key: f"{value:.3e}" for key, value in worst.items() if not value < tolerance.get(key, REL_TOL)}
    assert not failing, f"{name}: channels off the reference (relative to their peak): {failing}"
