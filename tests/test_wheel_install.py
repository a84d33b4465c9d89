"""The wheel, installed into a fresh virtual environment (not editable), works from an empty
folder: the shipped descriptions and the suite come inside it, and no top-level ``validation``
module is installed.

Marked ``slow`` (about 1-2 min: building the wheel, creating the environment, installing
Pinocchio and the other dependencies from pip's cache); ``-m "not slow"`` leaves it out.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import venv
import zipfile
from email.parser import Parser
from pathlib import Path

import pytest

from pkm_dyn.description.catalog import shipped_descriptions
from pkm_dyn.harness.suite import load_suite

from .conftest import REPO

pytestmark = pytest.mark.slow

IGNORED = shutil.ignore_patterns(".venv", ".git", "out", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
                                 ".ipynb_checkpoints")


def walkthrough_commands(readme: str) -> list[str]:
    """The pkm-dyn commands of the README's bash block under "From `pip install` to your own URDF"."""
    section = readme.split("\n## From `pip install` to your own URDF\n", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"^```bash\n(.*?)^```", section, flags=re.S | re.M).group(1)
    commands = [line.split("  #", 1)[0].strip() for line in block.splitlines()]
    return [c for c in commands if c.startswith("pkm-dyn ")]


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(the built wheel, the bin folder of a fresh environment it is installed into)."""
    root = tmp_path_factory.mktemp("wheel")
    source = root / "source"
    shutil.copytree(REPO, source, ignore=IGNORED)  # build from a copy: no build/ or egg-info in the checkout
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(source), "-w", str(root / "dist")],
                   check=True, capture_output=True, text=True)
    wheel = next((root / "dist").glob("pkm_dyn-*.whl"))
    venv.create(root / "env", with_pip=True)
    bin_dir = root / "env" / "bin"
    subprocess.run([str(bin_dir / "python"), "-m", "pip", "install", "-q", str(wheel)], check=True, capture_output=True, text=True)
    return wheel, bin_dir


def test_the_wheel_carries_the_descriptions_and_no_validation_module(installed: tuple[Path, Path]) -> None:
    wheel, _ = installed
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        info = next(n for n in names if n.endswith(".dist-info/METADATA"))
        metadata = Parser().parsestr(archive.read(info).decode())
        top_level = archive.read(info.replace("METADATA", "top_level.txt")).decode().split()
    for entry in shipped_descriptions().values():
        folder = entry.sidecar.parent.name
        for file in (entry.sidecar.name, entry.urdf.name, "README.md"):
            assert f"pkm_dyn/descriptions/{folder}/{file}" in names, f"{folder}/{file} is not in the wheel"
    assert "pkm_dyn/validation_suite/suite.yaml" in names
    assert "pkm_dyn/description/sidecar.schema.json" in names  # the loader checks every sidecar against it
    assert top_level == ["pkm_dyn"] and not any(n.startswith("validation/") for n in names)
    for module in (REPO / "pkm_dyn").rglob("*.py"):  # every package of pkm_dyn, whoever adds one
        if "__pycache__" not in module.parts:
            assert str(module.relative_to(REPO)) in names, f"{module.relative_to(REPO)} is not in the wheel"
    requires = metadata.get_all("Requires-Dist")
    assert any(r.startswith("jsonschema") and "extra" not in r for r in requires)
    assert any(r.startswith("yourdfpy") and 'extra == "test"' in r for r in requires)
    assert not any(r.startswith("yourdfpy") and "extra" not in r for r in requires), "yourdfpy is a run-time dependency again"


def test_the_installed_cli_validates_and_runs_the_walkthrough_from_an_empty_folder(installed: tuple[Path, Path], tmp_path: Path) -> None:
    _, bin_dir = installed
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(list(args), cwd=work, env=env, capture_output=True, text=True)

    pyproject = tomllib.loads((REPO / "pyproject.toml").read_text())
    version = run("pkm-dyn", "--version")
    assert version.returncode == 0 and version.stdout.strip() == f"pkm-dyn {pyproject['project']['version']}"
    out = tmp_path / "report"
    done = run("pkm-dyn", "validate", "trimule", "--samples", "51", "--out", str(out))
    assert done.returncode == 0, done.stderr
    doc = json.loads((out / "residuals.json").read_text())
    assert doc["passed"] and doc["samples"] == 51 and "site-packages" in doc["description"]
    # the package runs without yourdfpy, and installs no module named validation
    probe = run("python", "-c", "import importlib.util as u; print(u.find_spec('yourdfpy'), u.find_spec('validation'))")
    assert probe.stdout.strip() == "None None", probe.stdout + probe.stderr
    # the README's walk-through, command by command, in this installed copy
    commands = walkthrough_commands((REPO / "README.md").read_text())
    assert any(c.startswith("pkm-dyn copy ") for c in commands) and any(c.startswith("pkm-dyn validate mine/") for c in commands)
    printed = {}
    for command in commands:
        step = run(*command.split())
        assert step.returncode == 0, f"{command}: {step.stdout + step.stderr}"
        printed[command] = step.stdout
    cases = len(load_suite(REPO / "validation" / "suite.yaml"))
    assert f"{cases} of {cases} cases pass" in printed["pkm-dyn suite"]  # the shipped suite, found in the package
    assert (work / "mine" / "trimule.yaml").is_file() and json.loads((work / "out" / "mine" / "residuals.json").read_text())["passed"]
