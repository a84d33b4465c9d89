"""Packaging facts checked without building: the version, where yourdfpy belongs, the installed
data folders (tests/test_wheel_install.py builds and installs the wheel itself)."""
from __future__ import annotations

import ast
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

import pkm_dyn
from pkm_dyn.cli import main
from pkm_dyn.description.catalog import descriptions_root

from .conftest import REPO

PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    version = PYPROJECT["project"]["version"]
    assert capsys.readouterr().out.strip() == f"pkm-dyn {version}"
    assert pkm_dyn.__version__ == metadata.version("pkm-dyn") == version


def test_no_module_imports_yourdfpy_and_it_is_a_test_dependency_only() -> None:
    for path in sorted((REPO / "pkm_dyn").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(n.split(".")[0] == "yourdfpy" for n in names), f"{path.relative_to(REPO)} imports yourdfpy"
    runtime = [d.split(">")[0].split("=")[0].strip().lower() for d in PYPROJECT["project"]["dependencies"]]
    test = [d.split(">")[0].split("=")[0].strip().lower() for d in PYPROJECT["project"]["optional-dependencies"]["test"]]
    assert "yourdfpy" not in runtime and "yourdfpy" in test


def test_the_checkout_folders_are_the_installed_packages() -> None:
    # an editable install maps urdf/ and validation/ into the package (setup.py package_dir)
    assert descriptions_root().resolve() == (REPO / "urdf").resolve()
    import pkm_dyn.validation_suite as suite

    assert Path(suite.__file__).resolve() == (REPO / "validation" / "__init__.py").resolve()
