"""Shipped descriptions by name: derived from the sidecars, listed, copied out for editing, and
the default of ``pkm-dyn validate`` wherever it runs."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from pkm_dyn.cli import main
from pkm_dyn.description import catalog, load_description
from pkm_dyn.errors import DescriptionError, PkmDynError

from .conftest import REPO, TRIMULE_DIR

SHIPPED_SIDECARS = sorted(p for p in (REPO / "urdf").rglob("*.yaml")
                          if {"platform", "actuated_joints"} <= set(yaml.safe_load(p.read_text())))


def test_every_shipped_sidecar_has_a_name() -> None:
    names = catalog.shipped_descriptions()
    assert sorted(names) == sorted(p.stem for p in SHIPPED_SIDECARS)
    assert {"trimule", "trimule_full", "trimule_shared_frame", "tricept", "three_rps", "stewart", "exechon"} <= set(names)
    for entry in names.values():
        assert entry.sidecar.is_file() and entry.urdf.is_file(), entry.name
        assert load_description(entry.name).sidecar_path == str(entry.sidecar)


def test_a_new_folder_is_picked_up(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root = tmp_path / "descriptions"
    (root / "mine").mkdir(parents=True)
    (root / "mine" / "mine.yaml").write_text((TRIMULE_DIR / "trimule.yaml").read_text().replace("name: TriMule", "name: Mine"))
    (root / "mine" / "mine.urdf").write_text((TRIMULE_DIR / "trimule.urdf").read_text())
    (root / "mine" / "waypoints.yaml").write_text("points: [[0, 0, 0]]\n")  # a data file, not a description
    monkeypatch.setattr(catalog, "descriptions_root", lambda: root)
    entries = catalog.shipped_descriptions()
    assert list(entries) == ["mine"] and entries["mine"].mechanism.startswith("Mine")
    assert entries["mine"].dof == 3 and entries["mine"].summary == "4 limbs, 3 point closures, 3 virtual joints; task x_A, y_A, z_A"


def test_a_name_reads_only_its_own_files_and_a_shared_name_is_an_error(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Finding ``mine`` reads the YAML files of that stem only (not every sidecar: that is most
    of a short run's set-up), a name that is a glob pattern matches nothing, and two shipped
    sidecars of one name are still an error naming both."""
    root = tmp_path / "descriptions"
    for folder, stem in (("mine", "mine"), ("other", "other"), ("again", "mine_data")):
        (root / folder).mkdir(parents=True)
        (root / folder / f"{stem}.yaml").write_text((TRIMULE_DIR / "trimule.yaml").read_text())
        (root / folder / f"{stem}.urdf").write_text((TRIMULE_DIR / "trimule.urdf").read_text())
    monkeypatch.setattr(catalog, "descriptions_root", lambda: root)
    read: list[str] = []
    entry = catalog._entry
    monkeypatch.setattr(catalog, "_entry", lambda sidecar: read.append(sidecar.name) or entry(sidecar))
    assert catalog.find_description("mine").sidecar == root / "mine" / "mine.yaml"
    assert read == ["mine.yaml"]
    with pytest.raises(DescriptionError, match="names: mine, mine_data, other"):
        catalog.find_description("mine*")
    (root / "again" / "mine.yaml").write_text((TRIMULE_DIR / "trimule.yaml").read_text())
    with pytest.raises(PkmDynError, match="two shipped descriptions are named 'mine'"):
        catalog.find_description("mine")


def test_an_existing_path_wins_over_a_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "trimule").write_text((TRIMULE_DIR / "trimule.yaml").read_text().replace("name: TriMule", "name: Local"))
    (tmp_path / "trimule.urdf").write_text((TRIMULE_DIR / "trimule.urdf").read_text())
    monkeypatch.chdir(tmp_path)
    assert load_description("trimule").name.startswith("Local")
    monkeypatch.chdir(tmp_path.parent)
    assert load_description("trimule").name.startswith("TriMule")


def test_an_unknown_name_gets_one_line_listing_the_names(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["describe", "trimul"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pkm-dyn: error: trimul: ")
    for name in catalog.shipped_descriptions():
        assert name in err


def test_list_shows_name_f_and_mechanism(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for entry in catalog.shipped_descriptions().values():
        assert any(line.split()[:2] == [entry.name, str(entry.dof)] and entry.mechanism in line for line in out.splitlines()), entry.name
    assert "stewart" in out and "  6  Gough-Stewart" in out


def test_copy_writes_the_description_and_nothing_else(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "mine"
    assert main(["copy", "trimule", str(target)]) == 0
    written = sorted(p.name for p in target.iterdir())
    # not trimule_full.* nor trimule_shared_frame.*; the folder's data file (trimule_csv's
    # trajectory) comes along, as every data file of the folder does
    assert written == ["README.md", "trimule.urdf", "trimule.yaml", "trimule_csv.csv"]
    for name in written:
        assert (target / name).read_bytes() == (TRIMULE_DIR / name).read_bytes(), name
    assert main(["validate", str(target / "trimule.yaml"), "--samples", "11", "--quiet", "--out", str(tmp_path / "out")]) == 0
    assert json.loads((tmp_path / "out" / "residuals.json").read_text())["description"] == str(target / "trimule.yaml")


def test_copy_refuses_to_overwrite_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "mine"
    target.mkdir()
    (target / "trimule.urdf").write_text("my own work")
    assert main(["copy", "trimule", str(target)]) == 2
    assert "not overwriting" in capsys.readouterr().err
    assert sorted(p.name for p in target.iterdir()) == ["trimule.urdf"]
    assert (target / "trimule.urdf").read_text() == "my own work"


def test_copy_takes_every_data_file_of_the_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root = tmp_path / "descriptions" / "trimule"
    root.mkdir(parents=True)
    for name in ("trimule.yaml", "trimule.urdf", "trimule_full.yaml", "trimule_full.urdf", "README.md"):
        (root / name).write_text((TRIMULE_DIR / name).read_text())
    (root / "data").mkdir()
    (root / "data" / "move.csv").write_text("t,x\n0,0\n")
    monkeypatch.setattr(catalog, "descriptions_root", lambda: root.parent)
    written = catalog.copy_description("trimule_full", tmp_path / "out")
    assert sorted(str(p.relative_to(tmp_path / "out")) for p in written) == [
        "README.md", "data/move.csv", "trimule_full.urdf", "trimule_full.yaml"]


def test_assemble_write_refuses_a_shipped_description(capsys: pytest.CaptureFixture[str]) -> None:
    before = (TRIMULE_DIR / "trimule.yaml").read_bytes()
    assert main(["assemble", "trimule", "--write"]) == 2
    assert "pkm-dyn copy" in capsys.readouterr().err
    assert (TRIMULE_DIR / "trimule.yaml").read_bytes() == before


def test_validate_by_name_from_an_empty_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # no urdf/ here: the default and the name come from the package
    assert main(["validate", "--samples", "11", "--quiet", "--out", "a"]) == 0
    assert main(["validate", "stewart", "--samples", "11", "--quiet", "--out", "b"]) == 0
    assert json.loads((tmp_path / "a" / "residuals.json").read_text())["description"] == str(TRIMULE_DIR / "trimule.yaml")
    assert json.loads((tmp_path / "b" / "residuals.json").read_text())["mechanism"].startswith("Gough-Stewart")
