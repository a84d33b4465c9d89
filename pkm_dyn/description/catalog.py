"""The shipped descriptions, found by name, listed and copied out for editing.

The repository's top-level ``urdf/`` folder is installed as the package ``pkm_dyn.descriptions``
(``setup.py``); this module reads it with :mod:`importlib.resources`, so an editable install and
an installed wheel see the same files. A description's *name* is its sidecar's file stem
(``urdf/trimule/trimule_full.yaml`` is ``trimule_full``). Every YAML mapping under that folder
with the sidecar keys ``platform`` and ``actuated_joints`` is a description, so a new folder
``urdf/NAME/NAME.yaml`` is picked up without a list to maintain.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import yaml

from ..errors import DescriptionError, PkmDynError

PACKAGE = "pkm_dyn.descriptions"
#: Top-level keys that make a YAML mapping a sidecar (a description), not another data file.
SIDECAR_MARKERS = ("platform", "actuated_joints")


@dataclass(frozen=True)
class CatalogEntry:
    """One shipped description.

    Attributes:
        name: the sidecar's stem, what ``pkm-dyn validate NAME`` accepts.
        sidecar: the sidecar file (inside the installed package).
        urdf: the URDF file it names (``urdf:`` key, default the same stem).
        mechanism: the sidecar's ``name`` (human-readable).
        dof: f, the number of actuated joints.
        summary: one line: limbs, closures, virtual joints and task coordinates.
    """

    name: str
    sidecar: Path
    urdf: Path
    mechanism: str
    dof: int
    summary: str


def descriptions_root() -> Path:
    """The folder holding the shipped descriptions (``urdf/`` of a checkout, or the installed
    ``pkm_dyn/descriptions``)."""
    root = resources.files(PACKAGE)
    if not isinstance(root, Path):  # a zipped install: the loader needs real files
        raise PkmDynError(f"the shipped descriptions are not plain files ({root}); install pkm-dyn unzipped (pip does)")
    return root


def _summary(data: dict) -> str:
    def names(key: str) -> list:
        value = data.get(key)
        return value if isinstance(value, list) else []

    limbs = names("limbs")
    virtual = sum(len(limb.get("virtual_joints") or []) for limb in limbs if isinstance(limb, dict))
    kinds: dict[str, int] = {}
    for closure in names("closures"):
        if isinstance(closure, dict):
            kinds[str(closure.get("type"))] = kinds.get(str(closure.get("type")), 0) + 1
    closures = ", ".join(f"{n} {kind}" for kind, n in sorted(kinds.items())) or "no"
    task = [str(t.get("name")) for t in names("task_coordinates") if isinstance(t, dict)]
    return (f"{len(limbs)} limbs, {closures} closure{'s' if sum(kinds.values()) != 1 else ''}, "
            f"{virtual} virtual joint{'s' if virtual != 1 else ''}; task {', '.join(task)}")


def _entry(sidecar: Path) -> CatalogEntry | None:
    try:
        data = yaml.safe_load(sidecar.read_text())
    except (OSError, yaml.YAMLError):
        return None  # not a sidecar; the test of every shipped description loads each one
    if not isinstance(data, dict) or not all(key in data for key in SIDECAR_MARKERS):
        return None
    urdf = sidecar.parent / str(data.get("urdf", sidecar.with_suffix(".urdf").name))
    actuated = data.get("actuated_joints")
    return CatalogEntry(name=sidecar.stem, sidecar=sidecar, urdf=urdf, mechanism=str(data.get("name", sidecar.stem)),
                        dof=len(actuated) if isinstance(actuated, list) else 0, summary=_summary(data))


def _yaml_files(root: Path, stem: str | None = None) -> list[Path]:
    """The YAML files under ``root``, sorted; with ``stem``, only those of that stem (found by
    listing, not globbing: a name is never read as a pattern)."""
    files = sorted([*root.rglob("*.yaml"), *root.rglob("*.yml")])
    return files if stem is None else [path for path in files if path.stem == stem]


def shipped_descriptions(name: str | None = None) -> dict[str, CatalogEntry]:
    """Every shipped description by name, sorted by name; with ``name``, only the one of that
    name (or none): only the YAML files of that stem are read (reading all of them takes a
    tenth of a second, most of a short run's set-up)."""
    root = descriptions_root()
    entries: dict[str, CatalogEntry] = {}
    for sidecar in _yaml_files(root, name):
        entry = _entry(sidecar)
        if entry is None:
            continue
        if entry.name in entries:
            raise PkmDynError(f"two shipped descriptions are named {entry.name!r}: {entries[entry.name].sidecar} and {sidecar}")
        entries[entry.name] = entry
    return dict(sorted(entries.items()))


def looks_like_name(spec: str | Path) -> bool:
    """True for a bare word (no folder, no file suffix), which may name a shipped description."""
    text = str(spec)
    return bool(text) and "/" not in text and "\\" not in text and Path(text).suffix == ""


def find_description(name: str) -> CatalogEntry:
    """The shipped description ``name``, or a :class:`DescriptionError` listing the names."""
    entries = shipped_descriptions(name)
    if name not in entries:
        entries = shipped_descriptions()  # for the list of names
        known = f"names: {', '.join(entries)}" if entries else f"none are installed in {descriptions_root()}"
        raise DescriptionError(name, f"no such file, and not a shipped description ({known})")
    return entries[name]


def list_text() -> str:
    """The table ``pkm-dyn list`` prints: name, f, mechanism and a one-line summary."""
    entries = shipped_descriptions()
    width = max([len("name")] + [len(n) for n in entries])
    rows = [f"{'name':<{width}}  f  mechanism / summary", "-" * (width + 60)]
    for entry in entries.values():
        rows.append(f"{entry.name:<{width}}  {entry.dof}  {entry.mechanism}")
        rows.append(f"{'':<{width}}     {entry.summary}")
    return "\n".join(rows)


def description_files(name: str) -> tuple[CatalogEntry, list[Path]]:
    """The files ``copy_description`` writes, relative to the description's folder: its sidecar,
    its URDF, and every other file of the folder (README, data files such as trajectory CSVs,
    subfolders) except the other descriptions' sidecars and URDFs."""
    entry = find_description(name)
    folder = entry.sidecar.parent
    if not entry.urdf.resolve().is_relative_to(folder.resolve()):
        raise DescriptionError(str(entry.sidecar), f"its URDF {entry.urdf} lies outside its folder; copy it by hand")
    mine = {entry.sidecar.resolve(), entry.urdf.resolve()}
    others = {path.resolve() for other in shipped_descriptions().values() if other.name != name
              for path in (other.sidecar, other.urdf)} - mine
    files = []
    for path in sorted(folder.rglob("*")):
        if not path.is_file() or "__pycache__" in path.parts or path.suffix in (".py", ".pyc"):
            continue
        if path.resolve() in others:
            continue
        files.append(path.relative_to(folder))
    return entry, files


def copy_description(name: str, folder: str | Path) -> list[Path]:
    """Write the shipped description ``name`` into ``folder`` (created) for editing; return the
    written files. Refuses, writing nothing, when any of them exists already."""
    entry, files = description_files(name)
    target = Path(folder)
    clashes = [str(target / f) for f in files if (target / f).exists()]
    if clashes:
        raise PkmDynError(f"not overwriting existing file(s): {', '.join(clashes)}")
    written = []
    try:
        for relative in files:
            (target / relative).parent.mkdir(parents=True, exist_ok=True)
            written.append(Path(shutil.copyfile(entry.sidecar.parent / relative, target / relative)))
    except OSError as err:
        raise PkmDynError(f"cannot write into {target}: {err.strerror or err}") from err
    return written
