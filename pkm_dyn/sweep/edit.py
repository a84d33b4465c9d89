"""Values inside a description, read and written by a path (the study file's ``urdf:`` and
``sidecar:`` keys; :mod:`pkm_dyn.sweep.study` gives the grammar).

A case's description is a copy: :func:`write_case_description` copies the sidecar's folder into a
new folder, edits the copy and, when a joint origin moved, re-assembles the copy's home. The
user's files are never written.
"""
from __future__ import annotations

import re
import shutil
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pkm_dyn.errors import DescriptionError

_SEGMENT = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?:\[(?P<attr>[A-Za-z_][A-Za-z0-9_]*)=(?P<value>[^\]]+)\])?(?:\[(?P<index>\d+)\])?$")
_KEY = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?P<indices>(?:\[\d+\])*)$")


@dataclass(frozen=True)
class Change:
    """Set the value at ``path`` (``kind`` ``urdf`` or ``sidecar``) to ``value``, or to
    ``value`` times the description's own value when ``relative``."""

    kind: str
    path: str
    value: float
    relative: bool = False


def _urdf_target(root: ET.Element, path: str, source: str) -> tuple[ET.Element, str, int | None]:
    """(element, attribute, vector index or None) that ``path`` names in the URDF tree."""
    segments = path.split(".")
    element = root
    for k, segment in enumerate(segments):
        match = _SEGMENT.match(segment)
        if match is None:
            raise DescriptionError(source, f"URDF path {path!r}: cannot read segment {segment!r} "
                                           "(use tag, tag[attribute=value], or an attribute, with an optional [i])")
        name, index = match["name"], match["index"]
        last = k == len(segments) - 1
        children = [c for c in element if c.tag == name and (match["attr"] is None or c.get(match["attr"]) == match["value"])]
        if last and not children and match["attr"] is None and name in element.attrib:
            return element, name, None if index is None else int(index)
        if not children:
            what = f"<{name}" + (f" {match['attr']}={match['value']!r}" if match["attr"] else "") + ">"
            raise DescriptionError(source, f"URDF path {path!r}: no {what} inside <{element.tag}>"
                                   + (f" {element.get('name')!r}" if element.get("name") else ""))
        if len(children) > 1:
            raise DescriptionError(source, f"URDF path {path!r}: {len(children)} <{name}> elements match {segment!r}; "
                                           "select one with [name=...]")
        element = children[0]
        if last:
            if "value" not in element.attrib:
                raise DescriptionError(source, f"URDF path {path!r}: <{name}> has no 'value' attribute; name the attribute")
            return element, "value", None if index is None else int(index)
    raise DescriptionError(source, f"URDF path {path!r} is empty")


def _urdf_edit(root: ET.Element, path: str, source: str, value: float | None = None, relative: bool = False) -> float:
    """Read the URDF value at ``path`` (and set it when ``value`` is given); returns the old value."""
    element, attribute, index = _urdf_target(root, path, source)
    text = element.get(attribute, "")
    parts = text.split()
    try:
        numbers = [float(p) for p in parts]
    except ValueError as err:
        raise DescriptionError(source, f"URDF path {path!r}: {attribute}={text!r} is not numeric") from err
    if index is None and len(numbers) != 1:
        raise DescriptionError(source, f"URDF path {path!r}: {attribute}={text!r} has {len(numbers)} values; pick one with [i]")
    k = 0 if index is None else index
    if k >= len(numbers):
        raise DescriptionError(source, f"URDF path {path!r}: index {k} past the {len(numbers)} values of {attribute}={text!r}")
    old = numbers[k]
    if value is not None:
        numbers[k] = old * value if relative else value
        element.set(attribute, " ".join(repr(float(n)) for n in numbers))
    return old


def _sidecar_edit(data: Any, path: str, source: str, value: float | None = None, relative: bool = False) -> float:
    """Read the sidecar value at ``path`` (and set it when ``value`` is given); returns the old value."""
    node, parent, key = data, None, None
    for segment in path.split("."):
        match = _KEY.match(segment)
        if match is None:
            raise DescriptionError(source, f"sidecar path {path!r}: cannot read segment {segment!r} (use key or key[i])")
        steps: list[Any] = [match["name"]] + [int(i) for i in re.findall(r"\[(\d+)\]", match["indices"])]
        for step in steps:
            if isinstance(step, str):
                if not isinstance(node, dict) or step not in node:
                    raise DescriptionError(source, f"sidecar path {path!r}: no key {step!r} there")
            elif not isinstance(node, list) or step >= len(node):
                raise DescriptionError(source, f"sidecar path {path!r}: no list entry [{step}] there")
            parent, key, node = node, step, node[step]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise DescriptionError(source, f"sidecar path {path!r}: {node!r} is not a number")
    old = float(node)
    if value is not None:
        parent[key] = old * value if relative else float(value)
    return old


def _sidecar_data(sidecar: Path) -> dict:
    data = yaml.safe_load(sidecar.read_text())
    if not isinstance(data, dict):
        raise DescriptionError(str(sidecar), "the sidecar is not a mapping")
    return data


def _urdf_file(sidecar: Path, data: dict) -> Path:
    return (sidecar.parent / str(data["urdf"])) if "urdf" in data else sidecar.with_suffix(".urdf")


def read_value(sidecar: str | Path, kind: str, path: str) -> float:
    """The description's own value at ``path`` (``kind`` ``urdf`` or ``sidecar``)."""
    sidecar = Path(sidecar)
    data = _sidecar_data(sidecar)
    if kind == "sidecar":
        return _sidecar_edit(data, path, str(sidecar))
    urdf = _urdf_file(sidecar, data)
    return _urdf_edit(ET.parse(urdf).getroot(), path, str(urdf))


def changes_geometry(changes: Sequence[Change]) -> bool:
    """True when a change moves a joint (a URDF joint's origin or axis): the home must be re-assembled."""
    return any(c.kind == "urdf" and c.path.startswith("joint") for c in changes)


def write_case_description(sidecar: str | Path, changes: Sequence[Change], folder: str | Path) -> Path:
    """Copy ``sidecar``'s folder into ``folder``, apply ``changes`` to the copy, re-assemble its
    home when the geometry changed, and return the copied sidecar's path."""
    sidecar = Path(sidecar).resolve()
    target = Path(folder) / sidecar.parent.name
    shutil.copytree(sidecar.parent, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.png", "*.npz.tmp"))
    copy = target / sidecar.name
    data = _sidecar_data(copy)
    original_urdf = _urdf_file(sidecar, data).resolve()
    rewrite = False
    if not original_urdf.is_relative_to(sidecar.parent):  # a URDF elsewhere: the copy points at it
        data["urdf"] = str(original_urdf)
        rewrite = True
    urdf = _urdf_file(copy, data)
    urdf_changes = [c for c in changes if c.kind == "urdf"]
    if urdf_changes:
        if not urdf.resolve().is_relative_to(target.resolve()):
            raise DescriptionError(str(sidecar), f"its URDF {urdf} lies outside the sidecar's folder; a study cannot copy it")
        tree = ET.parse(urdf)
        for change in urdf_changes:
            _urdf_edit(tree.getroot(), change.path, str(urdf), change.value, change.relative)
        tree.write(urdf, encoding="unicode", xml_declaration=True)
    sidecar_changes = [c for c in changes if c.kind == "sidecar"]
    for change in sidecar_changes:
        _sidecar_edit(data, change.path, str(copy), change.value, change.relative)
    if sidecar_changes or rewrite:
        copy.write_text(yaml.safe_dump(data, sort_keys=False))
    if changes_geometry(changes):
        from pkm_dyn.description import load_description
        from pkm_dyn.pinocchio_model.assemble import assemble_home, write_home

        write_home(copy, assemble_home(load_description(copy, check_home=False)))
    return copy
