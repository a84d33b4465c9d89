"""Three engines on every shipped description: screw theory, Pinocchio and MuJoCo (its own URDF
parser and rigid-body dynamics) agree on F_a and F_c to the exact level, pair by pair; the
report carries every pair; asking for MuJoCo without the extra is one line."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from pkm_dyn.cli import main  # noqa: E402
from pkm_dyn.description import load_description  # noqa: E402
from pkm_dyn.harness.engines import parse_engines  # noqa: E402
from pkm_dyn.harness.harness import EXACT_THRESHOLD_REL, run_validation  # noqa: E402
from pkm_dyn.harness.plots import plot_fig3  # noqa: E402

from .conftest import REPO, TRIMULE_SPEC  # noqa: E402

#: every shipped description, those with angle task coordinates (spherical 3-RRR: euler; Stewart
#: pose: rotation) included
SPECS = sorted(str(p.relative_to(REPO)) for p in (REPO / "urdf").glob("*/*.yaml"))
PAIRS = ("screw - pinocchio", "mujoco - pinocchio", "screw - mujoco")


@pytest.mark.parametrize("spec", SPECS)
def test_three_engines_agree(spec: str) -> None:
    """Five samples of each description's own trajectory (rest, both accelerating and
    decelerating phases, the middle): every pair within 1e-8 of peak (round-off of three
    double-precision solves is ~1e-13 of peak; the reason for 1e-8 is in harness.py)."""
    run = run_validation(REPO / spec, samples=5, show_progress=False, engines=("screw", "pinocchio", "mujoco"))
    assert run.mujoco is not None and run.passed
    for name, comparison in {"screw - pinocchio": run.comparison, **run.mujoco.pairs}.items():
        assert comparison.threshold_rel == EXACT_THRESHOLD_REL
        worst = max(c.max_rel for c in comparison.channels if c.compared)
        assert worst < EXACT_THRESHOLD_REL, (name, worst)


def test_a_perturbed_mujoco_side_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    """The MuJoCo pairs can fail: 0.1 % more mass on the MuJoCo platform only."""
    from pkm_dyn.mujoco_model import model as mujoco_model_module

    original = mujoco_model_module.build_mujoco_model

    def heavier(description, **kwargs):
        mm = original(description, **kwargs)
        body = mm.model.body_mass
        pid = mm.platform_body
        body[pid] = body[pid] * 1.001
        return mm

    monkeypatch.setattr("pkm_dyn.mujoco_model.build_mujoco_model", heavier)  # what the harness builds with
    run = run_validation(TRIMULE_SPEC, samples=5, show_progress=False, engines=("screw", "pinocchio", "mujoco"))
    assert run.comparison.passed and not run.passed
    assert not run.mujoco.pairs["mujoco - pinocchio"].passed and not run.mujoco.pairs["screw - mujoco"].passed


def test_report_has_every_pair(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["validate", str(TRIMULE_SPEC), "--out", str(tmp_path), "--samples", "5", "--quiet",
                   "--engines", "screw,pinocchio,mujoco", "--tables", "npz,csv"])
    assert status == 0
    printed = capsys.readouterr().out
    assert "mujoco - pinocchio" in printed and "soft constraints" in printed
    doc = json.loads((tmp_path / "residuals.json").read_text())
    assert doc["engines"] == ["screw", "pinocchio", "mujoco"]
    assert set(doc["pairs"]) == set(PAIRS)
    for pair in doc["pairs"].values():
        assert pair["passed"] and list(pair["channels"]) == ["F_a1", "F_a2", "F_a3", "F_c1", "F_c2", "F_c3"]
    soft = doc["mujoco"]["soft_constraints"]
    assert soft["solref"] == [0.02, 1.0] and min(soft["F_a_max_rel_to_exact"]) > 0.1
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0]
    assert "mujoco F_a1 L1_P [N]" in header
    assert (tmp_path / "mujoco_soft.png").read_bytes()[:4] == b"\x89PNG"
    record = (tmp_path / "mujoco_model.csv").read_text().splitlines()
    assert len(record) == 6  # header and five samples
    for column in ("F_a1 L1_P [N]", "qpos L1_P [m]", "qacc R1 [rad/s^2]", "lambda S1.fx [N]", "soft F_a1 L1_P [N]"):
        assert column in record[0].split(","), column
    with np.load(tmp_path / "mujoco_model.npz") as npz:  # the same table, exactly
        assert list(npz["columns"]) == record[0].split(",") and npz["values"].shape == (5, len(npz["columns"]))
        assert np.array_equal(npz["values"], np.loadtxt(tmp_path / "mujoco_model.csv", delimiter=",", skiprows=1))


def test_fig3_overlays_three_engines() -> None:
    run = run_validation(TRIMULE_SPEC, samples=3, show_progress=False, engines=("screw", "pinocchio", "mujoco"))
    figure = plot_fig3(run)
    panels = [ax for ax in figure.axes if ax.get_visible()]
    assert len(panels) == 6
    for ax in panels:
        assert len(ax.lines) == 3
    labels = [line.get_label() for line in panels[0].lines]
    assert any("MuJoCo" in label for label in labels)
    np.testing.assert_allclose(panels[0].lines[2].get_ydata(), run.mujoco.result.F_a[:, 0])


def test_default_engines_are_two(tmp_path: Path) -> None:
    assert parse_engines(None) == ("screw", "pinocchio")
    assert main(["validate", str(TRIMULE_SPEC), "--out", str(tmp_path), "--samples", "3", "--quiet"]) == 0
    doc = json.loads((tmp_path / "residuals.json").read_text())
    assert doc["engines"] == ["screw", "pinocchio"] and "mujoco" not in doc


def test_missing_extra_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    """Without the extra (``import pkm_dyn.mujoco_model`` raising ImportError, as when ``mujoco``
    is not installed) asking for mujoco exits 2 with one line and writes nothing."""
    monkeypatch.setitem(sys.modules, "pkm_dyn.mujoco_model", None)  # makes the import raise ImportError
    out = tmp_path / "report"
    status = main(["validate", str(TRIMULE_SPEC), "--out", str(out), "--samples", "3", "--quiet",
                   "--engines", "screw,pinocchio,mujoco", "--tables", "npz,csv"])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("pkm-dyn: error: ") and "pkm-dyn[mujoco]" in err
    assert not (out / "residuals.json").exists()


@pytest.mark.parametrize("value, message", [("screw,pinocchio,bullet", "unknown engine"),
                                            ("pinocchio,mujoco", "always runs screw and pinocchio")])
def test_bad_engines_are_one_line(value: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["validate", str(TRIMULE_SPEC), "--out", str(tmp_path), "--samples", "3", "--quiet", "--engines", value])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and message in err
