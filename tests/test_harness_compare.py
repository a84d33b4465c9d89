"""Unit tests of the harness's comparison and report that fail on the mutations that would
change published numbers: a verdict by ``any`` instead of ``all``, peaks taken from the
candidate, the two solvers' CSV columns swapped, the paper level built without one of its
simplifications, and the solvers' indeterminacy statements ignored."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn import pinocchio_model, screw
from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.harness.compare import compare
from pkm_dyn.harness.harness import ASSUMPTION_FLAGS, paper_assumptions, run_validation
from pkm_dyn.harness.report import residuals_json, timeseries_columns
from pkm_dyn.results import ForceSeries
from pkm_dyn.trajectory import description_samples

from .conftest import TRIMULE_DIR, TRIMULE_SPEC, edit

T = np.linspace(0.0, 2.0, 201)


def series(F_a: np.ndarray, F_c: np.ndarray, solver: str = "pinocchio") -> ForceSeries:
    return ForceSeries(solver=solver, mechanism="test", time_s=T, F_a=F_a, F_c=F_c,
                       actuator_names=("a1", "a2", "a3"), actuator_units=("N", "N", "N"),
                       constraint_names=("c1", "c2", "c3"), constraint_units=("N m", "N", "N"))


def reference_forces() -> tuple[np.ndarray, np.ndarray]:
    F_a = np.stack([1000.0 * np.sin(T), 2000.0 * np.cos(T), 1500.0 + 100.0 * T], axis=1)
    F_c = np.stack([50.0 * np.sin(2 * T), 200.0 * np.cos(3 * T), 300.0 * np.sin(T + 0.3)], axis=1)
    return F_a, F_c


@pytest.mark.parametrize("channel", range(6))
def test_one_channel_off_fails_the_verdict(channel: int) -> None:
    # five channels identical, one off by 1e-6 of its peak (100 times the exact threshold): FAIL,
    # and only that channel fails
    F_a, F_c = reference_forces()
    ref = series(F_a, F_c)
    off = np.hstack([F_a, F_c])
    off[100, channel] += 1e-6 * np.abs(off[:, channel]).max()
    cand = series(off[:, :3], off[:, 3:], "screw")
    result = compare(ref, cand, 1e-8)
    assert [c.passed for c in result.channels] == [k != channel for k in range(6)]
    assert result.passed is False
    assert compare(ref, series(F_a.copy(), F_c.copy(), "screw"), 1e-8).passed is True


def test_peaks_and_scales_are_the_references() -> None:
    # the candidate is twice the reference: its peaks are twice as large; scaling by them would
    # halve every max_rel
    F_a, F_c = reference_forces()
    ref, cand = series(F_a, F_c), series(2.0 * F_a, 2.0 * F_c, "screw")
    result = compare(ref, cand, 1e-8)
    stacked = np.hstack([F_a, F_c])
    for k, c in enumerate(result.channels):
        peak = np.abs(stacked[:, k]).max()
        assert c.peak == peak and c.scale == peak  # no channel here is below the peak floor
        assert c.max_abs == pytest.approx(peak) and c.max_rel == pytest.approx(1.0)
        assert c.rms == pytest.approx(np.sqrt(np.mean(stacked[:, k] ** 2)))


def test_statistics_of_huge_forces_stay_finite() -> None:
    # forces near 1e300 N are finite doubles, their squares are not: the RMS is taken scaled
    F_a, F_c = reference_forces()
    ref, cand = series(1e297 * F_a, 1e297 * F_c), series(1.5e297 * F_a, 1.5e297 * F_c, "screw")
    for c in compare(ref, cand, 1e-8).channels:
        assert np.isfinite(c.rms) and np.isfinite(c.max_rel) and c.max_rel == pytest.approx(0.5)


def test_disagreeing_indeterminacy_fails_the_verdict() -> None:
    F_a, F_c = reference_forces()
    ref, cand = series(F_a, F_c), series(F_a.copy(), F_c.copy(), "screw")
    agreed = compare(ref, cand, 1e-8, ("c1", "c2"), candidate_indeterminate=("c2", "c1"))
    assert agreed.passed and agreed.indeterminacy_disagreement is None
    assert [c.compared for c in agreed.channels] == [True] * 3 + [False, False, True]
    disagree = compare(ref, cand, 1e-8, ("c1", "c2"), candidate_indeterminate=())
    assert disagree.passed is False and all(c.passed for c in disagree.channels)
    assert disagree.indeterminacy_disagreement == ("the solvers disagree on which F_c channels are statically "
                                                   "indeterminate: screw names none, pinocchio ['c1', 'c2']")


@pytest.fixture(scope="module")
def perturbed_run(tmp_path_factory: pytest.TempPathFactory):
    # the screw solver reads a platform 0.1 % heavier: the two solvers' columns differ by ~1e-4 of
    # peak, so each CSV column can be told apart and matched to a direct solve of its own solver
    folder = tmp_path_factory.mktemp("perturbed")
    import shutil

    shutil.copytree(TRIMULE_DIR, folder / "trimule")
    edit(folder / "trimule" / "trimule.urdf", '<mass value="80.077"/>', '<mass value="80.157077"/>')
    out = folder / "out"
    status = main(["validate", str(TRIMULE_SPEC), "--screw-spec", str(folder / "trimule" / "trimule.yaml"),
                   "--samples", "41", "--out", str(out), "--quiet"])
    return status, out, folder / "trimule" / "trimule.yaml"


def test_csv_columns_are_each_solvers_own(perturbed_run) -> None:
    status, out, screw_spec = perturbed_run
    assert status == 1
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    column = {name: table[:, k] for k, name in enumerate(header)}
    reference = load_description(TRIMULE_SPEC)
    samples = description_samples(reference, samples=41)
    direct = {"pinocchio": pinocchio_model.solve(reference, samples).forces,
              "screw": screw.solve(load_description(screw_spec), samples).forces}
    np.testing.assert_array_equal(column["time [s]"], samples.time_s)
    for solver, forces in direct.items():
        values = np.hstack([forces.F_a, forces.F_c])
        names = [f"F_a{k + 1} {n}" for k, n in enumerate(forces.actuator_names)] + \
                [f"F_c{k + 1} {n}" for k, n in enumerate(forces.constraint_names)]
        units = forces.actuator_units + forces.constraint_units
        for k, (name, unit) in enumerate(zip(names, units)):
            # the solves are repeated exactly (same code, same inputs); 1e-12 of peak allows for
            # nothing but the CSV's round trip, far below the 1e-4 that separates the solvers
            np.testing.assert_allclose(column[f"{solver} {name} [{unit}]"], values[:, k], rtol=0,
                                       atol=1e-12 * np.abs(values[:, k]).max(), err_msg=f"{solver} {name}")


def test_csv_and_json_agree_on_the_residual(perturbed_run) -> None:
    _, out, _ = perturbed_run
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    doc = json.loads((out / "residuals.json").read_text())
    for channel, stats in doc["channels"].items():
        cand = table[:, header.index(next(h for h in header if h.startswith(f"screw {channel} ")))]
        ref = table[:, header.index(next(h for h in header if h.startswith(f"pinocchio {channel} ")))]
        assert stats["peak"] == np.abs(ref).max()  # the reference's peak, not the candidate's
        assert stats["max_abs"] == pytest.approx(np.abs(cand - ref).max(), rel=1e-12)


def test_paper_assumptions_are_all_on() -> None:
    paper = screw.PaperAssumptions.paper()
    assert all(getattr(paper, flag) is True for flag in ASSUMPTION_FLAGS)
    assert set(ASSUMPTION_FLAGS) == set(screw.PaperAssumptions.__dataclass_fields__)
    assert paper_assumptions("paper") == screw.PaperAssumptions(True, True, True)
    assert paper_assumptions("exact") == screw.PaperAssumptions(False, False, False)


@pytest.fixture(scope="module")
def paper_run():
    return run_validation(TRIMULE_DIR / "trimule_full.yaml", level="paper", samples=21, show_progress=False)


def test_the_paper_level_uses_every_simplification(paper_run) -> None:
    doc = residuals_json(paper_run)
    assert doc["screw_assumptions"] == {flag: True for flag in ASSUMPTION_FLAGS}
    last = doc["ablation"][-1]
    assert last["label"] == "all (paper)" and last["assumptions"] == {flag: True for flag in ASSUMPTION_FLAGS}
    assert last["max_rel"] == {name: c["max_rel"] for name, c in doc["channels"].items()}
    # ... and the forces are those of the screw solver with all three switched on explicitly
    description = load_description(TRIMULE_DIR / "trimule_full.yaml")
    direct = screw.solve(description, paper_run.samples, assumptions=screw.PaperAssumptions(True, True, True))
    np.testing.assert_array_equal(paper_run.candidate.forces.F_a, direct.forces.F_a)
    np.testing.assert_array_equal(paper_run.candidate.forces.F_c, direct.forces.F_c)
    # each row "X alone" switches on X only
    for row in doc["ablation"][1:-1]:
        flag = row["label"].removesuffix(" alone")
        assert row["assumptions"] == {f: f == flag for f in ASSUMPTION_FLAGS}


def test_timeseries_columns_follow_the_solvers(paper_run) -> None:
    columns = timeseries_columns(paper_run)
    np.testing.assert_array_equal(columns["screw F_a1 L1_P [N]"], paper_run.candidate.forces.F_a[:, 0])
    np.testing.assert_array_equal(columns["pinocchio F_a1 L1_P [N]"], paper_run.reference.forces.F_a[:, 0])
    # at the paper level they differ by several % (README), so a swap is not a round-off matter
    assert np.abs(columns["screw F_a1 L1_P [N]"] - columns["pinocchio F_a1 L1_P [N]"]).max() > 1.0
