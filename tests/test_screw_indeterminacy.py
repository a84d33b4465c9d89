"""The screw solver states by itself which F_c channels are statically indeterminate (they
depend on ``body_owners``), and the harness fails when the two solvers disagree on them."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn import screw
from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.screw import indeterminacy
from pkm_dyn.screw.chains import compile_description
from pkm_dyn.screw.kinematics import configuration, partial_screws
from pkm_dyn.screw.position import solve_positions
from pkm_dyn.trajectory import description_samples

from .conftest import TRIMULE_DIR, TRIMULE_SPEC, edit

SHARED = TRIMULE_DIR / "trimule_shared_frame.yaml"


@pytest.fixture(scope="module")
def shared():
    description = load_description(SHARED)
    samples = description_samples(description, samples=21)
    return description, samples, screw.solve(description, samples)


def test_shared_frame_marks_the_owner_dependent_channels(shared) -> None:
    description, _, result = shared
    assert result.indeterminate_constraints == ("Mc", "Fs2")
    assert "rotary_frame" in result.indeterminacy_note and "body_owners" in result.indeterminacy_note


@pytest.mark.parametrize("spec", [TRIMULE_SPEC, TRIMULE_DIR / "trimule_full.yaml", "urdf/stewart/stewart.yaml",
                                  "urdf/exechon/exechon.yaml"])
def test_descriptions_without_shared_bodies_are_determinate(spec) -> None:
    path = Path(spec) if Path(spec).is_absolute() else TRIMULE_DIR.parent.parent / spec
    description = load_description(path)
    result = screw.solve(description, description_samples(description, samples=5))
    assert result.indeterminate_constraints == () and result.indeterminacy_note.startswith("determinate")


def test_another_owner_changes_exactly_the_marked_channels(shared, trimule_copy: Path) -> None:
    # the independent check of the criterion: solve again with the rotary frame given to limb 2
    description, samples, result = shared
    spec = trimule_copy / "trimule_shared_frame.yaml"
    edit(spec, "body_owners: {rotary_frame: limb4}", "body_owners: {rotary_frame: limb2}")
    other = screw.solve(load_description(spec), samples)
    assert other.indeterminate_constraints == ("Mc", "Fs2")
    change = np.abs(np.hstack([other.forces.F_a, other.forces.F_c]) - np.hstack([result.forces.F_a, result.forces.F_c])).max(axis=0)
    peak = np.abs(np.hstack([result.forces.F_a, result.forces.F_c])).max(axis=0)
    names = list(result.forces.actuator_names) + list(result.forces.constraint_names)
    for name, c, p in zip(names, change, peak):
        if name in ("Mc", "Fs2"):
            assert c > 1e-2 * p, name  # the rotary frame's weight moves to other constraint channels
        else:
            assert c < 1e-10 * p, name  # round-off of two different sums (~1e-14 of peak)


def test_real_motions_move_a_shared_body_alike_through_every_chain(shared) -> None:
    # the criterion's premise: the F_a columns of the partial screws do not depend on the owner
    description, samples, _ = shared
    model = compile_description(description)
    q = solve_positions(model, samples)
    config = indeterminacy.sample_configuration(configuration(model, q, samples.time_s))
    (body,) = indeterminacy.shared_bodies(model)
    assert body.link == "rotary_frame" and [model.limbs[c].name for c in body.carriers] == ["limb2", "limb3", "limb4"]
    columns = [partial_screws(model, config, indeterminacy._probe_body(model, body.link, c)) for c in body.carriers]
    f = model.dof
    for other in columns[1:]:
        np.testing.assert_allclose(other[:, :, :f], columns[0][:, :, :f], rtol=0, atol=1e-12)
        assert np.abs(other[:, :, f:] - columns[0][:, :, f:]).max() > 0.1


def test_the_harness_fails_when_the_solvers_disagree(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    # a screw side that missed the indeterminacy: the verdict must fail, saying why
    import pkm_dyn.screw.solver as screw_solver

    real = screw_solver.owner_indeterminacy

    def blind(model, config):
        found = real(model, config)
        return indeterminacy.Indeterminacy((), found.shared_bodies, found.column_change * 0.0, "determinate (blind)")

    monkeypatch.setattr(screw_solver, "owner_indeterminacy", blind)
    out = tmp_path / "out"
    assert main(["validate", str(SHARED), "--samples", "21", "--out", str(out), "--quiet"]) == 1
    stdout = capsys.readouterr().out
    message = "the solvers disagree on which F_c channels are statically indeterminate: screw names none, pinocchio ['Fs2', 'Mc']"
    assert f"FAIL: {message}" in stdout and f"FAIL ({message})" in stdout
    doc = json.loads((out / "residuals.json").read_text())
    assert doc["passed"] is False and doc["indeterminacy"]["agree"] is False
    assert doc["indeterminacy"]["disagreement"] == message


def test_two_screw_side_criteria_agree(shared) -> None:
    # the owner-choice criterion (partial screws) and the joint-reaction null space
    # (pkm_dyn/screw/reactions.py) are two analyses of the same method: they name the same channels
    _, _, result = shared
    assert result.reactions is not None
    assert set(result.reactions.indeterminate_constraints) == set(result.indeterminate_constraints) == {"Mc", "Fs2"}
