"""Property-based test of the command line's input contract on mutated sidecars (hypothesis).

Starting from each shipped description (its folder copied to a temporary directory), a few
mutations are drawn and applied at any depth of the sidecar: delete a key or list item, rename a
key (a near miss, another valid key, or random text), retype a value, duplicate a key, perturb a
number (slightly, or to inf / nan / huge / tiny / negative), or cut the file short. Then
``pkm-dyn describe`` and ``pkm-dyn validate --samples 5`` run in-process, and the contract holds:

- exit 0 or 1 (the description is still valid): ``describe`` exits 0 too, and every JSON file of
  the report is strict JSON (no NaN or Infinity);
- otherwise exit 2 with exactly one line on stderr, ``pkm-dyn: error: <file>: ...`` naming a file
  of the copied description, and no ``--out`` folder created;
- never an exception escaping ``main`` (a traceback) or a RuntimeWarning (an overflow; the
  suite turns those into errors).

Profiles: the default ``ci`` profile runs 30 derandomized examples (reproducible, well under a
minute). For a longer, random search run

    PKM_DYN_FUZZ=long .venv/bin/python -m pytest -q tests/test_sidecar_fuzz.py

(``PKM_DYN_FUZZ_EXAMPLES`` sets its number of examples, default 1000; expect about a second per
example that stays valid, a few milliseconds per one refused.)
"""
from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from pkm_dyn.cli import main
from pkm_dyn.description.safe_yaml import read_yaml
from pkm_dyn.description.schema import sidecar_schema

from .conftest import REPO

SHIPPED = sorted(REPO.glob("urdf/*/*.yaml"))
ORIGINALS = {path: read_yaml(path).data for path in SHIPPED}

settings.register_profile("ci", max_examples=30, deadline=None, derandomize=True, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("long", max_examples=int(os.environ.get("PKM_DYN_FUZZ_EXAMPLES", "1000")), deadline=None,
                          print_blob=True, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
PROFILE = settings.get_profile(os.environ.get("PKM_DYN_FUZZ", "ci"))


def _schema_words() -> list[str]:
    words: set[str] = set()

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            words.update(node.get("properties", {}))
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)
    walk(sidecar_schema())
    return sorted(words)


KEY_WORDS = _schema_words()
ODD_NUMBERS = [math.inf, -math.inf, math.nan, 1e308, -1e308, 1e300, 1e-300, -1e-300, 0.0, -0.0, 0, -1, 2**63, 10**30, 1e6, -1e3]
ODD_VALUES = [None, True, False, "", "text", "L1_P", "platform", 0, -1, 1.5, [], {}, [0.0, 0.0, 1.0], [1.0, 2.0],
              [[0.0]], {"a": 1}, {"name": "x"}, ["x", "y"], "1e-3", ".nan"]
PLAIN_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: Top-level keys whose mappings are {URDF name: value}: a renamed key there may name another joint.
NAME_MAPS = {"home", "armature", "body_owners"}


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path into ``node`` (mapping keys and list indices), at any depth."""
    found = []
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return found
    for key, value in items:
        found.append(prefix + (key,))
        found.extend(_paths(value, prefix + (key,)))
    return found


def _containers(node: Any) -> set[int]:
    """ids of every mapping and list reachable from ``node``."""
    found = set()
    stack = [node]
    while stack:
        item = stack.pop()
        if isinstance(item, (dict, list)):
            found.add(id(item))
            stack.extend(item.values() if isinstance(item, dict) else item)
    return found


def _has_non_finite(node: Any) -> bool:
    if isinstance(node, dict):
        return any(_has_non_finite(v) for v in node.values())
    if isinstance(node, list):
        return any(_has_non_finite(v) for v in node)
    return isinstance(node, float) and not math.isfinite(node)


def _parent(doc: Any, path: tuple) -> Any:
    for part in path[:-1]:
        doc = doc[part]
    return doc


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _near_miss(draw: Any, key: str) -> str:
    """A misspelling of ``key``, another valid key, or random text."""
    kind = draw(st.sampled_from(["drop", "insert", "swap", "case", "other", "random"]))
    if kind == "other" or not key:
        return draw(st.sampled_from(KEY_WORDS))
    if kind == "random":
        return draw(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789", min_size=1, max_size=12))
    index = draw(st.integers(0, len(key) - 1))
    if kind == "drop":
        return key[:index] + key[index + 1:] or "x"
    if kind == "insert":
        return key[:index] + draw(st.sampled_from("aeiou_s1")) + key[index:]
    if kind == "swap" and len(key) > 1:
        index = min(index, len(key) - 2)
        return key[:index] + key[index + 1] + key[index] + key[index + 2:]
    return key.upper()


def _perturbed(draw: Any, value: float) -> Any:
    kind = draw(st.sampled_from(["slight", "slight", "odd", "negate", "scale", "any"]))
    if kind == "slight":
        return value * (1.0 + draw(st.floats(-0.05, 0.05))) + draw(st.sampled_from([0.0, 1e-9, -1e-3]))
    if kind == "odd":
        return draw(st.sampled_from(ODD_NUMBERS))
    if kind == "negate":
        return -value
    if kind == "scale":
        return value * draw(st.sampled_from([10.0, 1e3, 1e-3, 1e100, -2.0]))
    return draw(st.floats(allow_nan=True, allow_infinity=True))


@st.composite
def mutated_sidecar(draw: Any) -> tuple[Path, str, list[str], bool]:
    """(shipped sidecar, mutated YAML text, the mutations applied (for the failure report), and
    whether the result can only be refused: a duplicated key, a key no schema entry has, or a
    non-finite number left in the document)."""
    spec = draw(st.sampled_from(SHIPPED))
    doc = copy.deepcopy(ORIGINALS[spec])
    done: list[str] = []
    duplicates: list[tuple[str, str]] = []
    refusing: list[tuple[dict, tuple[str, ...]]] = []  # (mapping, keys) whose presence alone makes the file invalid
    truncate = False
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["delete", "rename", "retype", "duplicate", "number", "number", "truncate"]))
        paths = _paths(doc)
        if op in ("rename", "duplicate"):
            paths = [p for p in paths if isinstance(p[-1], str)]
        if op == "number":
            paths = [p for p in paths if _is_number(_parent(doc, p)[p[-1]])]
        if op == "truncate":
            truncate = True
            continue
        if not paths:
            continue
        path = draw(st.sampled_from(paths))
        parent, last = _parent(doc, path), path[-1]
        if op == "delete":
            del parent[last]
        elif op == "rename":
            new = _near_miss(draw, last)
            parent[new] = parent.pop(last)
            if new not in KEY_WORDS and path[0] not in NAME_MAPS:
                refusing.append((parent, (new,)))
        elif op == "retype":
            parent[last] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
        elif op == "duplicate":
            if not PLAIN_KEY.match(last):
                continue
            marker = f"zzdup{len(duplicates)}"
            parent[marker] = copy.deepcopy(parent[last]) if draw(st.booleans()) else draw(st.sampled_from(ODD_VALUES))
            duplicates.append((marker, last))
            refusing.append((parent, (marker, last)))  # both there: the text holds 'last' twice
        else:
            parent[last] = _perturbed(draw, parent[last])
        done.append(f"{op} {path!r}")
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=1000)
    for marker, key in duplicates:
        text = text.replace(f"{marker}:", f"{key}:", 1)
    live = _containers(doc)
    must_refuse = any(id(parent) in live and all(k in parent for k in keys) for parent, keys in refusing) or _has_non_finite(doc)
    if truncate:
        cut = draw(st.integers(0, len(text)))
        text = text[:cut]
        done.append(f"truncate at {cut}")
        must_refuse = False  # the cut may fall before what made it invalid
    return spec, text, done, must_refuse


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def _strict_json(text: str) -> Any:
    def refuse(token: str) -> Any:
        raise AssertionError(f"non-finite number {token} in a report")
    return json.loads(text, parse_constant=refuse)


NON_FINITE_TEXT = {"nan", "-nan", "inf", "+inf", "-inf", "infinity", "-infinity"}


def _no_non_finite_text(node: Any, where: str, mutations: list[str]) -> None:
    """No value of a report is a non-finite number written as text ("nan"); names such as a
    joint called '.nan' (a fuzzed name) are the file's own text and allowed."""
    if isinstance(node, dict):
        for value in node.values():
            _no_non_finite_text(value, where, mutations)
    elif isinstance(node, list):
        for value in node:
            _no_non_finite_text(value, where, mutations)
    else:
        assert not (isinstance(node, str) and node.strip().lower() in NON_FINITE_TEXT), (where, node, mutations)


def _check_refusal(status: int, stderr: str, folder: Path, command: str) -> None:
    assert status == 2, (command, status, stderr)
    lines = stderr.splitlines()
    assert len(lines) == 1, f"{command}: {len(lines)} lines on stderr:\n{stderr}"
    assert lines[0].startswith(f"pkm-dyn: error: {folder}"), f"{command}: the message names no file of the description: {lines[0]}"
    assert "Traceback" not in stderr


@PROFILE
@given(case=mutated_sidecar())
def test_mutated_sidecars_keep_the_contract(case: tuple[Path, str, list[str], bool]) -> None:
    event(f"validate exit {check_contract(case)}")


def check_contract(case: tuple[Path, str, list[str], bool]) -> int:
    """Run describe and validate on one mutated sidecar and assert the contract; return
    validate's exit status."""
    spec, text, mutations, must_refuse = case
    with tempfile.TemporaryDirectory(prefix="pkm-dyn-fuzz-") as tmp:
        folder = Path(tmp) / spec.parent.name
        shutil.copytree(spec.parent, folder)
        sidecar = folder / spec.name
        sidecar.write_text(text)
        out = Path(tmp) / "report"

        describe_status, _, describe_err = _run(["describe", str(sidecar)])
        status, _, stderr = _run(["validate", str(sidecar), "--samples", "5", "--out", str(out), "--quiet"])
        if must_refuse:
            assert status == 2 and describe_status == 2, f"accepted, but a duplicate or unknown key or a NaN is left: {mutations}"
        if status in (0, 1):
            assert describe_status == 0, (mutations, describe_err)
            written = sorted(out.glob("*.json"))
            assert out / "residuals.json" in written, mutations
            for path in written:
                _no_non_finite_text(_strict_json(path.read_text()), path.name, mutations)
        else:
            _check_refusal(status, stderr, folder, "validate")
            assert not out.exists(), f"a refused input created {out}: {mutations}"
        if describe_status != 0:
            _check_refusal(describe_status, describe_err, folder, "describe")
    return status


def test_the_mutations_reach_every_depth_and_stay_parsable() -> None:
    """The strategy's building blocks do what the docstring says (a test of the test): paths reach
    the deepest keys, a duplicated key really appears twice, and dumped text reads back."""
    trimule = ORIGINALS[REPO / "urdf/trimule/trimule.yaml"]
    paths = _paths(trimule)
    assert ("limbs", 3, "virtual_joints", 0, "point_m", 2) in paths
    assert ("trajectory", "radius_m") in paths
    doc = copy.deepcopy(trimule)
    doc["platform"]["zzdup0"] = "x"
    text = yaml.safe_dump(doc, sort_keys=False, width=1000).replace("zzdup0:", "link:", 1)
    assert re.findall(r"^  link: .*$", text, re.MULTILINE) == ["  link: platform", "  link: x"]
    assert yaml.safe_load(yaml.safe_dump(trimule, sort_keys=False, width=1000)) == trimule
    assert not _has_non_finite(trimule)
    doc["limbs"][3]["virtual_joints"][0]["point_m"][1] = math.nan
    assert _has_non_finite(doc)
    assert id(doc["limbs"][3]["virtual_joints"][0]) in _containers(doc)
    assert id(trimule["limbs"][3]) not in _containers(doc)
    _no_non_finite_text({"joint": ".nan", "peak": [1.0, "1.5"]}, "r.json", [])  # a name, not a number
    with pytest.raises(AssertionError):
        _no_non_finite_text({"channels": [{"max_rel": "NaN"}]}, "r.json", [])


def _edited(spec: str, edit: Any) -> tuple[Path, str]:
    doc = copy.deepcopy(ORIGINALS[REPO / spec])
    edit(doc)
    return REPO / spec, yaml.safe_dump(doc, sort_keys=False, width=1000)


def test_found_by_fuzzing_home_open_within_tolerance_still_validates() -> None:
    """An actuator's home 6.5e-8 m off (inside the loader's 1e-6 closure tolerance) was refused
    by the screw side's first continuation step; it is a valid description."""
    spec, text = _edited("urdf/trimule/trimule.yaml", lambda d: d["home"].update(L1_P=1.0869748392873475))
    assert check_contract((spec, text, ["home L1_P + 6.5e-8"], False)) == 0


def test_found_by_fuzzing_six_task_values_unreachable_is_one_line() -> None:
    """A 6-DOF task position out of reach: the message printed the task vector over two lines
    (and named no file)."""
    spec, text = _edited("urdf/stewart/stewart.yaml", lambda d: d["trajectory"]["center"].__setitem__(3, -1.0))
    assert check_contract((spec, text, ["center[3] = -1"], False)) == 2
