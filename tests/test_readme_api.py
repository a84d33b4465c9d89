"""The README's "Python API" section runs as written, and the API it shows is what ``pkm_dyn``
exports: names in ``__all__``, documented, importable without pinocchio."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pkm_dyn

README = Path(__file__).resolve().parent.parent / "README.md"


def api_blocks(text: str) -> list[str]:
    """The fenced python blocks of the README section headed "## Python API"."""
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"^```python\n(.*?)^```", section, flags=re.S | re.M)


def test_the_section_covers_the_api() -> None:
    code = "\n".join(api_blocks(README.read_text()))
    for call in ("load_description(", "description_samples(", "TaskSamples(", "screw.solve(",
                 "pinocchio_model.solve(", "validate(", "write_report("):
        assert call in code, f"the README's Python API section does not show {call}"


def test_readme_api_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)  # the examples write out/...; an empty folder, no checkout files
    blocks = api_blocks(README.read_text())
    assert len(blocks) >= 4
    namespace: dict = {"__name__": "__readme__"}
    for block in blocks:
        exec(compile(block, "README.md (Python API)", "exec"), namespace)
    run = namespace["run"]
    assert run.passed and run.samples.count == 161
    assert (tmp_path / "out" / "quintic" / "residuals.json").is_file()
    # the two solvers ran on the user's samples, not on the description's circle
    np.testing.assert_array_equal(namespace["by_screw"].forces.time_s, namespace["move"].time_s)
    report = (tmp_path / "out" / "quintic" / "report.md").read_text()
    assert "quintic move of A over 0.8 s" in report and "circle" not in report
    printed = capsys.readouterr().out
    assert "trimule " in printed and "circle (Eq. 11) of radius 0.45 m" in printed


def test_all_names_exist_and_are_documented() -> None:
    assert len(pkm_dyn.__all__) == len(set(pkm_dyn.__all__))
    for name in pkm_dyn.__all__:
        value = getattr(pkm_dyn, name)
        if callable(value) or isinstance(value, type(pkm_dyn)):
            assert (value.__doc__ or "").strip(), f"pkm_dyn.{name} has no docstring"
    with pytest.raises(AttributeError):
        pkm_dyn.no_such_name  # noqa: B018


def test_importing_pkm_dyn_loads_no_pinocchio_or_matplotlib(tmp_path: Path) -> None:
    code = ("import sys, pkm_dyn\n"
            "d = pkm_dyn.load_description('trimule')\n"
            "pkm_dyn.screw.solve(d, pkm_dyn.description_samples(d, samples=3))\n"
            "print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in ('pinocchio', 'matplotlib'))))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"loaded: {out.stdout.strip()[:200]}"
    code = "import sys, pkm_dyn\npkm_dyn.pinocchio_model\nprint('pinocchio' in sys.modules)\n"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"  # the lazy attribute does load it (the check above can fail)
