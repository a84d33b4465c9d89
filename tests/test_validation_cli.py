"""``pkm-dyn validate`` in-process: pass, a deliberately perturbed model failing, bad input, and
the report files' shape."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.cli import main

from .conftest import TRIMULE_DIR, TRIMULE_SPEC, edit

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def exact_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, Path]:
    out = tmp_path_factory.mktemp("exact")
    return main(["validate", str(TRIMULE_SPEC), "--out", str(out), "--samples", "201", "--quiet"]), out


def test_exact_level_passes(exact_report: tuple[int, Path], capsys: pytest.CaptureFixture[str]) -> None:
    status, out = exact_report
    assert status == 0
    doc = json.loads((out / "residuals.json").read_text())
    assert doc["passed"] is True and doc["level"] == "exact"
    # exact level: both solvers on the same data agree to round-off on every channel
    assert max(c["max_rel"] for c in doc["channels"].values()) < 1e-8


def test_report_shape(exact_report: tuple[int, Path]) -> None:
    _, out = exact_report
    doc = json.loads((out / "residuals.json").read_text())
    for key, kind in (("mechanism", str), ("level", str), ("samples", int), ("duration_s", float),
                      ("threshold_rel", float), ("passed", bool), ("channels", dict)):
        assert isinstance(doc[key], kind), key
    assert doc["samples"] == 201 and doc["duration_s"] == pytest.approx(2.0)
    assert list(doc["channels"]) == ["F_a1", "F_a2", "F_a3", "F_c1", "F_c2", "F_c3"]
    for name, channel in doc["channels"].items():
        assert set(channel) >= {"unit", "peak", "max_abs", "rms", "max_rel", "passed"}, name
        assert channel["max_rel"] == pytest.approx(channel["max_abs"] / channel["scale"])
        assert channel["peak"] > 0
    assert [doc["channels"][c]["unit"] for c in doc["channels"]] == ["N", "N", "N", "N m", "N", "N"]
    assert any("rod centre of mass" in a for a in doc["assumptions"])
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time [s]" and "screw F_a1 L1_P [N]" in header and "pinocchio F_c1 Mc [N m]" in header
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    assert table.shape == (201, 13)
    for png in ("forces.png", "residuals.png"):
        data = (out / png).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 20_000, png  # a real plot, not an empty canvas
    assert "PASS" in (out / "report.md").read_text()
    with np.load(out / "pinocchio_model.npz") as record:  # the reference model's full record
        assert record["F_a"].shape == (201, 3) and record["q"].shape[0] == 201
    assert not (out / "pinocchio_model.csv").exists()  # the CSV views only with --tables csv


def test_tables_csv_writes_the_records_as_csv_too(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "report"
    assert main(["validate", str(TRIMULE_SPEC), "--samples", "7", "--quiet", "--out", str(out), "--tables", "csv"]) == 0
    capsys.readouterr()
    record = (out / "pinocchio_model.csv").read_text().splitlines()
    assert record[0].startswith("time [s],F_a1 L1_P [N]") and len(record) == 8
    table = np.loadtxt(out / "pinocchio_model.csv", delimiter=",", skiprows=1)
    with np.load(out / "pinocchio_model.npz") as npz:  # the CSV holds the NPZ's numbers, exactly
        assert np.array_equal(table[:, 1:4], npz["F_a"]) and np.array_equal(table[:, 0], npz["time_s"])
    header = (out / "joint_reactions.csv").read_text().splitlines()[0].split(",")
    reactions = np.loadtxt(out / "joint_reactions.csv", delimiter=",", skiprows=1)
    with np.load(out / "joint_reactions.npz") as npz:
        names = list(npz["screw_joint_names"])
        j = names.index("S1")
        assert np.array_equal(reactions[:, header.index("screw S1 K fx [N]")], npz["screw_wrench_K"][:, j, 0])
        j = list(npz["pinocchio_joint_names"]).index("L1_P")
        assert np.array_equal(reactions[:, header.index("pinocchio L1_P child mz [N m]")],
                              npz["pinocchio_wrench_child"][:, j, 5])


@pytest.mark.parametrize("value, message", [("xlsx", "unknown table format 'xlsx'"), ("npz,", "comma-separated"),
                                            ("", "comma-separated")])
def test_tables_option_is_checked_before_solving(tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str,
                                                 message: str) -> None:
    assert main(["validate", str(TRIMULE_SPEC), "--samples", "7", "--quiet", "--out", str(tmp_path / "r"),
                 "--tables", value]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pkm-dyn: error: --tables") and message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_perturbed_model_fails_the_exact_level(trimule_copy: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the screw solver reads a copy whose platform is 0.1 % heavier: a modelling error that the
    # exact level must catch and report
    edit(trimule_copy / "trimule.urdf", '<mass value="80.077"/>', '<mass value="80.157077"/>')
    out = tmp_path / "perturbed"
    status = main(["validate", str(TRIMULE_SPEC), "--screw-spec", str(trimule_copy / "trimule.yaml"),
                   "--out", str(out), "--samples", "101", "--quiet"])
    assert status == 1
    doc = json.loads((out / "residuals.json").read_text())
    assert doc["passed"] is False
    assert not doc["channels"]["F_a1"]["passed"] and doc["channels"]["F_a1"]["max_rel"] > 1e-5
    assert "FAIL" in capsys.readouterr().out


@pytest.mark.parametrize("args, fragment", [
    (["validate", "no/such/file.yaml"], "no/such/file.yaml: description file not found"),
    (["validate", str(TRIMULE_SPEC), "--samples", "1"], "--samples: need at least 2 samples"),
    (["validate", str(TRIMULE_SPEC), "--duration", "0"], "--duration: 0 s is outside"),
])
def test_bad_input_exits_2(args: list[str], fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(args + ["--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err and err.count("\n") == 1


def test_paper_level_reports_the_ablation(tmp_path: Path) -> None:
    status = main(["validate", "--level", "paper", "--out", str(tmp_path / "out"), "--samples", "201", "--quiet"])
    doc = json.loads((tmp_path / "out" / "residuals.json").read_text())
    assert doc["level"] == "paper" and doc["description"].endswith("trimule_full.yaml")
    # the shipped study fails the 5 % bound (README): the S-joint bodies alone take more than it.
    # This verdict pins the shipped trimule_full parameters (FullParameters(): S-joint bodies
    # 2.3 kg per joint, socket share 0.35, lead 0.025 m, rotor 5e-5 kg m^2, g = 9.81 m/s^2) and
    # the sidecar's T = 2 s: the sensitivity study shows lighter S joints (mass ratio 0.02) still
    # fail through the screw drives, and slower motion raises the S-joint share
    assert status == 1 and doc["passed"] is False
    s_joints = next(row for row in doc["ablation"] if row["label"].startswith("neglect_s_joint_bodies"))
    assert max(s_joints["max_rel"].values()) > doc["threshold_rel"]
    labels = [row["label"] for row in doc["ablation"]]
    assert labels[0] == "none (exact)" and labels[-1] == "all (paper)" and len(labels) == 5
    # with no simplification the screw solver reproduces the full model to round-off ...
    assert max(doc["ablation"][0]["max_rel"].values()) < 1e-8
    # ... and each simplification alone leaves a real, visible residual on the actuators
    for row in doc["ablation"][1:]:
        assert max(row["max_rel"][c] for c in ("F_a1", "F_a2", "F_a3")) > 1e-6, row["label"]
    assert (tmp_path / "out" / "ablation.png").read_bytes().startswith(PNG_MAGIC)


def test_full_model_matches_at_the_exact_level(tmp_path: Path) -> None:
    assert main(["validate", str(TRIMULE_DIR / "trimule_full.yaml"), "--out", str(tmp_path / "out"), "--samples", "101", "--quiet"]) == 0


def test_a_trajectory_leaving_the_workspace_exits_2(trimule_copy: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # a 1.5 m circle takes A far past the strokes of the limbs: the error names the sample and time
    edit(trimule_copy / "trimule.yaml", "radius_m: 0.45", "radius_m: 1.5")
    assert main(["validate", str(trimule_copy / "trimule.yaml"), "--out", str(tmp_path / "out"), "--samples", "51", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1
    assert "sample " in err and "(t = " in err, err


def test_an_unwritable_report_folder_exits_2_before_solving(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["validate", str(TRIMULE_SPEC), "--out", str(blocker), "--quiet"]) == 2
    captured = capsys.readouterr()
    assert f"--out: {blocker} exists and is not a folder" in captured.err and captured.out == ""  # nothing solved or printed


def test_a_platform_at_rest_passes_the_exact_level(trimule_copy: Path, tmp_path: Path) -> None:
    # radius 0: the platform holds still under gravity; constraint channels that are zero by
    # symmetry must be scaled by the mechanism's loads, not by their own round-off
    edit(trimule_copy / "trimule.yaml", "radius_m: 0.45", "radius_m: 0.0")
    assert main(["validate", str(trimule_copy / "trimule.yaml"), "--out", str(tmp_path / "out"), "--samples", "21", "--quiet"]) == 0
    doc = json.loads((tmp_path / "out" / "residuals.json").read_text())
    assert doc["channels"]["F_c1"]["peak"] < 1e-9 * doc["channels"]["F_a1"]["peak"]  # Mc vanishes at rest here


@pytest.mark.parametrize("count", [2, 3, 5])
def test_very_few_samples_still_agree(count: int, tmp_path: Path) -> None:
    # coarse samples are far apart along the circle: both solvers must stay on the assembly branch
    # they start on (a branch jump once made 3 samples fail with a platform turned by pi)
    assert main(["validate", str(TRIMULE_SPEC), "--out", str(tmp_path / "out"), "--samples", str(count), "--quiet"]) == 0
