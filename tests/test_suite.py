"""``pkm-dyn suite``: the shipped suite lists every shipped description and passes; a suite file
of the user's runs, fails when a case fails, and bad files get one line naming file and case."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from pkm_dyn.cli import main
from pkm_dyn.harness import suite as suite_module
from pkm_dyn.description.catalog import shipped_descriptions
from pkm_dyn.harness.suite import load_suite, shipped_suite

from .conftest import REPO, TRIMULE_DIR


def test_the_shipped_suite_is_the_repository_file_and_covers_every_description() -> None:
    assert shipped_suite().resolve() == (REPO / "validation" / "suite.yaml").resolve()
    cases = load_suite(shipped_suite())
    named = {Path(c.description).stem for c in cases}
    assert set(shipped_descriptions()) <= named, f"not in the suite: {set(shipped_descriptions()) - named}"
    assert {c.level for c in cases} == {"exact", "paper"}


def test_the_shipped_suite_passes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["suite", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert out.count(" PASS") == len(load_suite(shipped_suite())) and " FAIL" not in out


def test_a_failing_case_fails_the_suite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "mine").mkdir()
    for name in ("trimule.yaml", "trimule.urdf"):
        (tmp_path / "mine" / name).write_text((TRIMULE_DIR / name).read_text())
    suite = tmp_path / "suite.yaml"
    # round-off between the solvers is ~1e-14 of peak: 1e-8 passes, 1e-20 cannot
    suite.write_text("cases:\n"
                     "  - {description: mine/trimule.yaml, level: exact, samples: 11, threshold: 1.0e-8}\n"
                     "  - {name: too strict, description: stewart, level: exact, samples: 11, threshold: 1.0e-20}\n")
    assert main(["suite", str(suite), "--quiet", "--out", str(tmp_path / "reports")]) == 1
    out = capsys.readouterr().out
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith(("mine/", "too"))}
    mine = rows["mine/trimule.yaml"]
    assert mine.split()[1:3] == ["exact", "11"] and mine.endswith("PASS")
    assert rows["too"].endswith("FAIL") and "1e-20" in rows["too"]
    assert "1 of 2 cases pass" in out
    assert (tmp_path / "reports" / "too_strict" / "residuals.json").is_file()
    # the relative path was taken from the suite file's folder (the tests run elsewhere)
    doc = json.loads((tmp_path / "reports" / "mine_trimule.yaml" / "residuals.json").read_text())
    assert doc["description"] == str(tmp_path / "mine" / "trimule.yaml")


@pytest.mark.parametrize("text, fragment", [
    ("cases: []\n", "a suite file is a mapping with one key, 'cases'"),
    ("cases:\n  - {description: trimule, level: exact, samples: 11}\n", "cases[0]: missing key(s) ['threshold']"),
    ("cases:\n  - {description: trimule, level: exact, samples: 11, threshold: 1.0e-8, colour: red}\n",
     "cases[0]: unknown key(s) ['colour']"),
    ("cases:\n  - {description: trimule, level: exactly, samples: 11, threshold: 1.0e-8}\n", "cases[0]: level 'exactly'"),
    ("cases:\n  - {description: trimule, level: exact, samples: 1, threshold: 1.0e-8}\n", "cases[0].samples: need at least 2"),
    ("cases:\n  - {description: trimule, level: exact, samples: 11, threshold: -1}\n", "cases[0].threshold: must be positive"),
    ("cases:\n  - {description: trimule, level: exact, samples: 11.5, threshold: 1.0e-8}\n", "cases[0].samples: 11.5 is not an integer"),
    ("cases:\n  - {description: trimule, level: exact, samples: 11, threshold: 1.0e-8}\n"
     "  - {description: trimule, level: exact, samples: 21, threshold: 1.0e-8}\n", "cases[1]: case name 'trimule' is used twice"),
    ("cases:\n  - {name: a b, description: trimule, level: exact, samples: 11, threshold: 1.0e-8}\n"
     "  - {name: a/b, description: trimule, level: exact, samples: 21, threshold: 1.0e-8}\n",
     "cases[1]: case name 'a/b' gives the report folder 'a_b' of case 'a b'"),
    ("cases:\n  - {name: '..', description: trimule, level: exact, samples: 11, threshold: 1.0e-8}\n",
     "cases[0]: case name '..' leaves no report folder name"),
    ("cases:\n  - {name: '/', description: trimule, level: exact, samples: 11, threshold: 1.0e-8}\n",
     "cases[0]: case name '/' leaves no report folder name"),
    ("cases:\n  - {description: trimule, level: exact, samples: 11, threshold: 1.0e-8, groups: [torques]}\n",
     "cases[0].groups: ['torques'] is not a non-empty list of ['forces', 'reactions']"),
    ("cases:\n  - {description: trimul, level: exact, samples: 11, threshold: 1.0e-8}\n", "trimul: no such file, and not a shipped"),
    ("cases: [\n  - {description: trimule}\n", "malformed YAML at line 2, column 3"),
    ("cases:\n  - {description: trimule, level: exact, level: paper, samples: 11, threshold: 1.0e-8}\n",
     "line 2, column 42: duplicate key 'level' (first given at line 2)"),
])
def test_a_bad_suite_file_gets_one_line(text: str, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    suite = tmp_path / "bad.yaml"
    suite.write_text(text)
    assert main(["suite", str(suite), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err
    if "trimul:" not in fragment:
        assert str(suite) in err


def test_every_case_folder_is_checked_before_any_case_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    suite = tmp_path / "suite.yaml"
    suite.write_text("cases:\n"
                     "  - {description: three_rps, level: exact, samples: 11, threshold: 1.0e-8}\n"
                     "  - {description: trimule, level: exact, samples: 11, threshold: 1.0e-8}\n")
    mine = tmp_path / "reports" / "trimule"  # the second case's folder holds someone's own files
    mine.mkdir(parents=True)
    (mine / "notes.txt").write_text("mine")
    ran = []
    monkeypatch.setattr(suite_module, "run_validation", lambda *a, **k: ran.append(a))
    assert main(["suite", str(suite), "--quiet", "--out", str(tmp_path / "reports")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--out: {mine} holds files that are not a pkm-dyn report" in err, err
    assert ran == [] and sorted(p.name for p in (tmp_path / "reports").iterdir()) == ["trimule"]
