"""Reports that cannot lie: written whole into a temporary folder and renamed into place,
byte-identical ``residuals.json`` across identical runs, ``run.json`` for what varies, an existing
``--out`` replaced whole only when it is a pkm-dyn report, Ctrl-C and concurrent runs leaving
one complete report or none, never a mix."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn import pinocchio_model, screw
from pkm_dyn.cli import main
from pkm_dyn.errors import OptionError, PkmDynError
from pkm_dyn.harness import report
from pkm_dyn.harness.harness import run_validation

from .conftest import REPO, TRIMULE_DIR, TRIMULE_SPEC

REPORT_FILES = {"residuals.json", "run.json", "timeseries.csv", "forces.png", "residuals.png", "report.md",
                "pinocchio_model.npz", "joint_reactions.npz", "reaction_residuals.png"}


@pytest.fixture(autouse=True)
def quick_plots(monkeypatch: pytest.MonkeyPatch) -> None:
    """One-inch figures instead of the report's plots: these tests are about which files appear
    where and when, not about their pictures (tests/test_validation_cli.py checks those), and a
    real figure costs a second each."""
    from matplotlib.figure import Figure

    def tiny(run, bins=None):
        figure = Figure(figsize=(1, 1))
        figure.subplots().plot([0, 1], [0, 1])
        return figure

    for name in ("plot_fig3", "plot_residuals", "plot_ablation", "plot_reaction_residuals"):
        monkeypatch.setattr(report, name, tiny)


def digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def leftovers(parent: Path) -> list[str]:
    """Temporary folders of a report left beside it (there must be none)."""
    return sorted(p.name for p in parent.iterdir() if ".pkm-dyn-" in p.name)


@pytest.fixture(scope="module")
def exact_run():
    return run_validation(TRIMULE_SPEC, samples=21, show_progress=False)


@pytest.fixture(scope="module")
def paper_run():
    return run_validation(TRIMULE_DIR / "trimule_full.yaml", level="paper", samples=21, show_progress=False)


def test_residuals_are_byte_identical_and_run_json_holds_what_varies(tmp_path: Path) -> None:
    args = ["validate", str(TRIMULE_SPEC), "--samples", "21", "--quiet"]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    assert main(args + ["--out", str(tmp_path / "b")]) == 0
    a, b = (tmp_path / "a" / "residuals.json").read_bytes(), (tmp_path / "b" / "residuals.json").read_bytes()
    assert a == b
    doc = json.loads(a)
    assert "timings_s" not in doc and "date_utc" not in doc and "version" not in doc
    record = json.loads((tmp_path / "a" / "run.json").read_text())
    assert record["tool"] == "pkm-dyn" and record["version"] and record["date_utc"].startswith("20")
    assert record["command"] == ["pkm-dyn"] + args + ["--out", str(tmp_path / "a")]
    stages = {f"{solver}_{stage}_s" for solver in ("pinocchio", "screw") for stage in ("positions", "kinematics", "dynamics")}
    assert set(record["timings_s"]) == {"pinocchio_s", "screw_s"} | stages and all(t > 0 for t in record["timings_s"].values())
    for solver in ("pinocchio", "screw"):  # the stages are parts of the solver's time
        assert sum(record["timings_s"][f"{solver}_{s}_s"] for s in ("positions", "kinematics", "dynamics")) <= \
            record["timings_s"][f"{solver}_s"]
    assert set(os.listdir(tmp_path / "a")) == REPORT_FILES
    assert leftovers(tmp_path) == []


def test_the_published_folder_is_readable_by_others(exact_run, tmp_path: Path) -> None:
    report.write_report(exact_run, tmp_path / "out")
    mode = (tmp_path / "out").stat().st_mode & 0o777
    assert mode == 0o777 & ~report._umask()  # not mkdtemp's private 0700


def test_a_report_is_replaced_whole_no_stale_ablation(exact_run, paper_run, tmp_path: Path) -> None:
    out = tmp_path / "out"
    report.write_report(paper_run, out)
    assert (out / "ablation.png").exists()
    status = main(["validate", str(TRIMULE_SPEC), "--samples", "21", "--out", str(out), "--quiet"])
    assert status == 0
    assert set(os.listdir(out)) == REPORT_FILES  # the paper run's ablation.png is gone
    assert json.loads((out / "residuals.json").read_text())["level"] == "exact"
    assert leftovers(tmp_path) == []


def test_an_empty_folder_is_used(exact_run, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    report.write_report(exact_run, out)
    assert set(os.listdir(out)) == REPORT_FILES


def test_a_folder_that_is_not_a_report_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("years of work")
    solved = []
    monkeypatch.setattr(pinocchio_model, "solve", lambda *a, **k: solved.append(1))
    assert main(["validate", str(TRIMULE_SPEC), "--samples", "21", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--out: {out} holds files that are not a pkm-dyn report" in err
    assert solved == [] and os.listdir(out) == ["chapter1.tex"] and (out / "chapter1.tex").read_text() == "years of work"


def test_write_report_refuses_a_foreign_folder_too(exact_run, tmp_path: Path) -> None:
    out = tmp_path / "other"
    out.mkdir()
    (out / "data.csv").write_text("1,2\n")
    with pytest.raises(OptionError, match="not a pkm-dyn report"):
        report.write_report(exact_run, out)
    assert os.listdir(out) == ["data.csv"] and leftovers(tmp_path) == []


def test_a_report_from_before_run_json_is_recognised(exact_run, tmp_path: Path) -> None:
    out = tmp_path / "old"
    out.mkdir()
    (out / "residuals.json").write_text(json.dumps({"reference": "pinocchio", "candidate": "screw"}))
    (out / "ablation.png").write_bytes(b"stale")
    report.write_report(exact_run, out)
    assert set(os.listdir(out)) == REPORT_FILES


def test_ctrl_c_while_writing_keeps_the_old_report(exact_run, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    report.write_report(exact_run, out)
    before = digest(out)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "plot_residuals", interrupted)  # after residuals.json and the CSV are written
    assert main(["validate", str(TRIMULE_SPEC), "--samples", "31", "--out", str(out), "--quiet"]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted" in err and "Traceback" not in err
    assert digest(out) == before  # the old report, whole: not the new residuals.json beside it
    assert leftovers(tmp_path) == []


def test_ctrl_c_on_a_first_report_leaves_none(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "plot_fig3", interrupted)
    out = tmp_path / "first"
    assert main(["validate", str(TRIMULE_SPEC), "--samples", "21", "--out", str(out), "--quiet"]) == 130
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_between_the_renames_puts_the_old_report_back(exact_run, paper_run, tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out"
    report.write_report(paper_run, out)
    before = digest(out)
    real_rename = os.rename
    calls = []

    def rename(src, dst):
        calls.append((Path(src).name, Path(dst).name))
        if len(calls) == 3:  # 1: staging -> out refused (out is a report), 2: out -> aside, 3: staging -> out
            raise KeyboardInterrupt
        return real_rename(src, dst)

    monkeypatch.setattr(report.os, "rename", rename)
    with pytest.raises(KeyboardInterrupt):
        report.write_report(exact_run, out)
    monkeypatch.setattr(report.os, "rename", real_rename)
    assert calls[3] == ("report", "out")  # the restore
    assert len(calls) == 4 and digest(out) == before and leftovers(tmp_path) == []


def test_a_failed_write_names_the_path_and_changes_nothing(exact_run, tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out"
    report.write_report(exact_run, out)
    before = digest(out)

    def full_disk(path, columns):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(report, "write_csv", full_disk)
    with pytest.raises(PkmDynError, match=r"timeseries.csv: cannot write the report \(No space left on device\); .* is unchanged"):
        report.write_report(exact_run, out)
    assert digest(out) == before and leftovers(tmp_path) == []


def _fake_report(parent: Path, writer: int, index: int) -> Path:
    staging = parent / f".out.pkm-dyn-tmp-{writer}-{index}"
    staging.mkdir()
    for k in range(8):
        (staging / f"part{k}.txt").write_text(f"{writer}-{index}")
    (staging / f"only-{writer}.txt").write_text(f"{writer}-{index}")  # as ablation.png is only in some reports
    (staging / report.MARKER).write_text(json.dumps({"tool": "pkm-dyn", "writer": f"{writer}-{index}"}))
    return staging


def test_concurrent_publishers_leave_one_complete_report(tmp_path: Path) -> None:
    # four threads publish 25 complete folders each onto the same --out as fast as they can: at
    # the end --out is exactly one of them, whole, and nothing is left beside it
    out = tmp_path / "out"
    errors: list[BaseException] = []

    def publisher(writer: int) -> None:
        try:
            for index in range(25):
                report._publish(_fake_report(tmp_path, writer, index), out)
        except BaseException as err:  # noqa: BLE001 - reported by the main thread
            errors.append(err)

    threads = [threading.Thread(target=publisher, args=(w,)) for w in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    contents = {p.name: p.read_text() for p in out.iterdir()}
    owner = json.loads(contents.pop(report.MARKER))["writer"]
    assert set(contents) == {f"part{k}.txt" for k in range(8)} | {f"only-{owner.split('-')[0]}.txt"}
    assert set(contents.values()) == {owner}  # not a mix of two writers' parts
    assert leftovers(tmp_path) == []


def test_two_processes_on_one_out_leave_one_complete_report(tmp_path: Path) -> None:
    out = tmp_path / "out"
    # an exact-level and a paper-level run: only the latter writes ablation.png, so a merge of the
    # two folders would show
    commands = [[sys.executable, "-m", "pkm_dyn.cli", "validate", *level, "--samples", str(n), "--out", str(out),
                 "--quiet"] for level, n in (([str(TRIMULE_SPEC)], 21), (["--level", "paper"], 11))]
    processes = [subprocess.Popen(c, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for c in commands]
    for p in processes:
        _, err = p.communicate(timeout=300)
        assert p.returncode in (0, 1), err  # the shipped paper-level study (FullParameters(), T = 2 s) fails its 5 % bound (README)
    record = json.loads((out / "run.json").read_text())
    paper = "paper" in record["command"]
    assert set(os.listdir(out)) == REPORT_FILES | ({"ablation.png"} if paper else set())
    samples = int(record["command"][record["command"].index("--samples") + 1])
    doc = json.loads((out / "residuals.json").read_text())
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    with np.load(out / "pinocchio_model.npz") as npz:
        rows = npz["F_a"].shape[0]
    assert doc["samples"] == samples == table.shape[0] == rows  # every file from the same run
    assert doc["level"] == ("paper" if paper else "exact")
    assert leftovers(tmp_path) == []


def test_check_out_folder_creates_nothing(tmp_path: Path) -> None:
    report.check_out_folder(tmp_path / "a" / "b" / "c")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(OptionError, match="exists and is not a folder"):
        (tmp_path / "file").write_text("")
        report.check_out_folder(tmp_path / "file")


def test_the_current_folder_is_never_replaced(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    for out in (".", "..", str(tmp_path)):
        with pytest.raises(OptionError, match="is the current folder or holds it"):
            report.check_out_folder(Path(out))
    report.check_out_folder(Path("sub"))


def test_screw_side_states_indeterminacy_in_the_report(tmp_path: Path) -> None:
    out = tmp_path / "out"
    spec = TRIMULE_DIR / "trimule_shared_frame.yaml"
    assert main(["validate", str(spec), "--samples", "21", "--out", str(out), "--quiet"]) == 0
    doc = json.loads((out / "residuals.json").read_text())
    assert doc["indeterminacy"]["screw"]["constraints"] == ["Mc", "Fs2"] == doc["indeterminacy"]["pinocchio"]["constraints"]
    assert doc["indeterminacy"]["agree"] is True
    assert "rotary_frame" in doc["indeterminacy"]["screw"]["note"]
    for channel in ("F_c1", "F_c2"):  # stated beside the channels themselves
        assert doc["channels"][channel]["compared"] is False and "indeterminate" in doc["channels"][channel]["indeterminate"]
    assert "indeterminate" not in doc["channels"]["F_c3"] and doc["channels"]["F_c3"]["compared"] is True
    markdown = (out / "report.md").read_text()
    assert "## Static indeterminacy" in markdown and "the two agree" in markdown
    assert "n/a: F_c1, F_c2 statically indeterminate" in markdown


def test_a_folder_without_its_marker_is_never_published(tmp_path: Path) -> None:
    def unmarked(folder: Path) -> dict[str, Path]:
        (folder / "loads.json").write_text("{}\n")
        return {"loads.json": folder / "loads.json"}

    with pytest.raises(PkmDynError, match="left out run.json"):
        report.publish_report(tmp_path / "out", unmarked)
    assert list(tmp_path.iterdir()) == []  # a folder without run.json could never be replaced again
