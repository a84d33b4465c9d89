"""The published sidecar schema (pkm_dyn/description/sidecar.schema.json): it is a valid JSON
Schema, it accepts every shipped sidecar, it refuses every unknown key at every depth with the
nearest valid key, and its messages are one line naming the key path and line."""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
import yaml

from pkm_dyn.description import load_description
from pkm_dyn.description.safe_yaml import read_yaml
from pkm_dyn.description.schema import check_sidecar, format_path, schema_errors, sidecar_schema
from pkm_dyn.errors import DescriptionError
from pkm_dyn.trajectory import TRAJECTORY_KEYS

from .conftest import REPO, edit

SIDECARS = sorted(REPO.glob("urdf/*/*.yaml"))


def _objects(schema: Any, where: str = "#"):
    """Every sub-schema of ``schema`` that is an object schema, with its JSON pointer."""
    if isinstance(schema, dict):
        if schema.get("type") == "object":
            yield where, schema
        for key, value in schema.items():
            yield from _objects(value, f"{where}/{key}")
    elif isinstance(schema, list):
        for index, value in enumerate(schema):
            yield from _objects(value, f"{where}/{index}")


def test_schema_is_valid_draft_2020_12() -> None:
    schema = sidecar_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)


def test_every_object_closes_its_keys() -> None:
    """No object schema lets an unlisted key through: each says additionalProperties (false for a
    fixed set of keys, a value schema for {name: value} maps such as home), or, for a variant
    chosen by its 'type' (the trajectory), each if/then branch does and 'type' is an enum."""
    objects = list(_objects(sidecar_schema()))
    assert len(objects) >= 10
    for where, schema in objects:
        if "additionalProperties" not in schema and "allOf" in schema:
            assert "enum" in schema["properties"]["type"], where
            for branch in schema["allOf"]:
                assert _resolve(branch["then"]["$ref"])["additionalProperties"] is False, where
            continue
        assert "additionalProperties" in schema, f"{where} lets unknown keys through"
        if "properties" in schema:
            assert schema["additionalProperties"] is False, where


def test_every_key_has_a_description() -> None:
    """Each named key says what it is (units in brackets where it has any)."""
    def walk(schema: Any, where: str) -> None:
        if isinstance(schema, dict):
            for key, sub in schema.get("properties", {}).items():
                if key != "type" or "const" not in sub:
                    assert "description" in sub or "$ref" in sub and "description" in _resolve(sub["$ref"]), f"{where}.{key}"
            for key, value in schema.items():
                walk(value, f"{where}/{key}")
        elif isinstance(schema, list):
            for value in schema:
                walk(value, where)
    walk(sidecar_schema(), "#")


def _resolve(ref: str) -> dict:
    node: Any = sidecar_schema()
    for part in ref.removeprefix("#/").split("/"):
        node = node[part]
    return node


@pytest.mark.parametrize("path", SIDECARS, ids=lambda p: p.name)
def test_shipped_sidecars_conform(path: Path) -> None:
    assert schema_errors(read_yaml(path).data) == []


def test_trajectory_variants_match_the_trajectory_module() -> None:
    """Each trajectory type of the schema has its if/then branch, and its keys are the ones
    pkm_dyn/trajectory/ reads (so neither accepts a key the other ignores)."""
    trajectory = sidecar_schema()["$defs"]["trajectory"]
    types = trajectory["properties"]["type"]["enum"]
    branches = {b["if"]["properties"]["type"]["const"]: _resolve(b["then"]["$ref"]) for b in trajectory["allOf"]}
    assert sorted(branches) == sorted(types) == sorted(TRAJECTORY_KEYS)
    for name, branch in branches.items():
        assert branch["properties"]["type"] == {"const": name}
        assert set(branch["properties"]) == TRAJECTORY_KEYS[name], name


def test_format_path() -> None:
    assert format_path(("limbs", 3, "virtual_joints", 0)) == "limbs[3].virtual_joints[0]"
    assert format_path(()) == ""
    assert format_path(("home", "L1_P")) == "home.L1_P"


def _message(data: Any) -> str:
    with pytest.raises(DescriptionError) as info:
        check_sidecar(data, "my.yaml")
    message = str(info.value)
    assert "\n" not in message and message.startswith("my.yaml: "), message
    return message.removeprefix("my.yaml: ")


def _trimule() -> dict:
    return read_yaml(REPO / "urdf/trimule/trimule.yaml").data


# (key path of the mapping, misspelt key, the key it stands for)
MISSPELT = [
    ((), "gravity", "gravity_m_s2"),
    (("platform",), "reference_fram", "reference_frame"),
    (("closures", 1), "frame_1", "frame1"),
    (("limbs", 3), "virtual_joint", "virtual_joints"),
    (("limbs", 3, "virtual_joints", 0), "point", "point_m"),
    (("task_coordinates", 2), "frme", "frame"),
    (("trajectory",), "radius", "radius_m"),
]


@pytest.mark.parametrize("path, wrong, right", MISSPELT, ids=[format_path(p + (w,)) for p, w, _ in MISSPELT])
def test_misspelt_key_names_path_and_nearest_key(path: tuple, wrong: str, right: str) -> None:
    data = _trimule()
    node = data
    for part in path:
        node = node[part]
    node[wrong] = node.pop(right) if right in node else 1.0
    message = _message(data)
    where = format_path(path)
    assert message.startswith(f"{where}: " if where else "unknown top-level key"), message
    assert f"unknown {'key' if path else 'top-level key'} {wrong!r}" in message
    assert f"(did you mean {right!r}?)" in message


def test_unknown_key_far_from_any_lists_the_valid_keys() -> None:
    data = _trimule()
    data["platform"]["colour"] = "red"
    assert _message(data) == "platform: unknown key 'colour'; valid keys: link, reference_frame"


def test_unknown_key_wins_over_the_missing_key_it_misspells(trimule_copy: Path) -> None:
    """'hme:' (line 31) makes 'home' missing (reported at the top, line 1): the misspelling is the cause."""
    sidecar = trimule_copy / "trimule.yaml"
    edit(sidecar, "\nhome:", "\nhme:")
    line = next(i for i, text in enumerate(sidecar.read_text().splitlines(), 1) if text.startswith("hme:"))
    with pytest.raises(DescriptionError) as info:
        load_description(sidecar)
    assert str(info.value) == f"{sidecar}: line {line}: unknown top-level key 'hme' (did you mean 'home'?)"


# (key path of the mapping, required key removed)
MISSING = [((), "home"), (("platform",), "link"), (("closures", 1), "frame1"), (("closures", 0), "type"),
           (("limbs", 3, "virtual_joints", 2), "axis"), (("limbs", 3, "virtual_joints", 0), "link"),
           (("task_coordinates", 1), "axis"), (("trajectory",), "center"), (("trajectory",), "type")]


@pytest.mark.parametrize("path, key", MISSING, ids=[format_path(p + (k,)) for p, k in MISSING])
def test_missing_required_key(path: tuple, key: str) -> None:
    data = _trimule()
    node = data
    for part in path:
        node = node[part]
    del node[key]
    where = format_path(path)
    assert _message(data) == (f"{where}: " if where else "") + f"missing required key {key!r}"


def test_trajectory_message_is_the_branch_of_its_type() -> None:
    """A circle's keys under type: lissajous are blamed on the lissajous branch, by name."""
    data = _trimule()
    data["trajectory"]["type"] = "lissajous"
    data["trajectory"]["amplitude"] = [0.1, 0.1, 0.0]
    assert _message(data).startswith("trajectory: unknown key 'radius_m' for type 'lissajous'; valid keys: type, center, amplitude")
    data["trajectory"]["type"] = "spiral"
    assert _message(data) == "trajectory.type: 'spiral' is not one of 'circle', 'lissajous', 'waypoints', 'file'"


# (key path, bad value, message after the path)
BAD_VALUES = [
    (("urdf",), "", "empty text"),
    (("limbs", 0, "closure"), ["S1"], "expected text, got a list of 1"),
    (("limbs", 0, "closure"), None, "expected text, got an empty value"),
    (("gravity_m_s2", 2), float("nan"), "expected a number, got nan (numbers must be finite)"),
    (("gravity_m_s2", 2), float("inf"), "expected a number, got inf (numbers must be finite)"),
    (("gravity_m_s2", 2), 1e308, "1e+308 is outside the range [-1000, 1000] [m/s^2]"),
    (("gravity_m_s2",), [0.0, 9.81], "expected a list of 3 values, got 2"),
    (("gravity_m_s2", 0), True, "expected a number, got the boolean true (quote it to make it text)"),
    (("home", "R1"), "zero", "expected a number, got the text 'zero'"),
    (("home", "R1"), 1e4, "10000.0 is outside the range [-1000, 1000] [rad or m]"),
    (("limbs", 3, "virtual_joints", 0, "point_m", 1), -1e9, "-1000000000.0 is outside the range [-1000, 1000] [m]"),
    (("limbs", 3, "virtual_joints", 0, "type"), "revolve", "'revolve' is not one of 'revolute', 'prismatic' (did you mean 'revolute'?)"),
    (("closures", 2, "type"), "ball", "'ball' is not one of 'point', 'weld'"),
    (("actuated_joints",), ["L1_P", "L1_P", "L3_P"], "'L1_P' is listed twice"),
    (("actuated_joints",), ["L1_P"], "has 1 entries; at least 2 expected"),
    (("trajectory", "duration_s"), 1e-200, "1e-200 is outside the range [0.001, 1e+06] [s]"),
    (("trajectory", "samples"), 10**9, "1000000000 is outside the range [2, 1e+07]"),
    (("trajectory", "samples"), 10.5, "expected a whole number, got the number 10.5"),
    (("trajectory", "axes"), [0, 0], "0 is listed twice"),
    (("trajectory", "radius_m"), -0.1, "-0.1 is outside the range [0, 1000] [m]"),
    (("armature",), {"L1_P": -1.0}, None),
    (("notes", 0), {"gravity": "down"}, "expected text, got a mapping (quote text that contains ': ')"),
]


@pytest.mark.parametrize("path, value, expected", BAD_VALUES, ids=[format_path(p) + f"={v!r}" for p, v, _ in BAD_VALUES])
def test_bad_value_names_its_path(path: tuple, value: Any, expected: str | None) -> None:
    data = _trimule()
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    message = _message(data)
    if expected is None:  # a mapping replaced whole: the message names the entry inside it
        assert message == "armature.L1_P: -1.0 is outside the range [0, 1e+06] [kg or kg m^2]"
    else:
        assert message == f"{format_path(path)}: {expected}"


def test_not_a_mapping() -> None:
    assert _message(None) == "the sidecar: expected a mapping, got an empty value"
    assert _message(["a"]) == "the sidecar: expected a mapping, got a list of 1"


def test_first_error_in_the_file_is_reported(trimule_copy: Path) -> None:
    """Of two errors, the one earlier in the file, with its line (jsonschema's own order would
    report trajectory's, the later one)."""
    sidecar = trimule_copy / "trimule.yaml"
    edit(sidecar, "radius_m: 0.45", "radius_m: -1")
    edit(sidecar, "gravity_m_s2: [0.0, 0.0, 9.81]", "gravity_m_s2: [0.0, 0.0, 9.81e5]")
    lines = sidecar.read_text().splitlines()
    gravity_line = next(i for i, line in enumerate(lines, 1) if line.startswith("gravity_m_s2:"))
    with pytest.raises(DescriptionError) as info:
        load_description(sidecar)
    assert str(info.value) == f"{sidecar}: gravity_m_s2[2] (line {gravity_line}): 981000.0 is outside the range [-1000, 1000] [m/s^2]"


def test_virtual_joint_point_is_read_back_exactly(trimule_copy: Path) -> None:
    """A non-zero point_m reaches the Description bit for bit (and a revolute's summary shows it)."""
    point = [0.1, -0.2500000000000001, 1.0 / 3.0]
    sidecar = trimule_copy / "trimule.yaml"
    edit(sidecar, "axis: [0.0, -1.0, 0.0], point_m: [0.0, 0.0, 0.0]", f"axis: [0.0, -1.0, 0.0], point_m: [{', '.join(repr(p) for p in point)}]")
    description = load_description(sidecar)
    mc = description.limbs[3].virtual_joints[0]
    assert mc.name == "Mc" and mc.type == "revolute"
    assert np.array_equal(mc.point_m, np.array(point))  # exact: repr() round-trips a float
    assert np.array_equal(description.limbs[3].virtual_joints[1].point_m, np.zeros(3))  # Fs2 gives none: the default


def test_misspelt_point_is_an_error(trimule_copy: Path) -> None:
    """``point:`` for ``point_m:`` used to be ignored (the default point used, F_c1 wrong, PASS)."""
    sidecar = trimule_copy / "trimule.yaml"
    edit(sidecar, "point_m: [0.0, 0.0, 0.0]", "point: [0.0, 0.0, 0.5]")
    line = next(i for i, text in enumerate(sidecar.read_text().splitlines(), 1) if "point: [0.0, 0.0, 0.5]" in text)
    with pytest.raises(DescriptionError) as info:
        load_description(sidecar)
    assert str(info.value) == (f"{sidecar}: limbs[3].virtual_joints[0] (line {line}): unknown key 'point' "
                               "(did you mean 'point_m'?)")


def test_schema_ships_with_the_package() -> None:
    """The schema is package data (pyproject's package-data), found through importlib.resources."""
    from importlib import resources

    assert resources.files("pkm_dyn.description").joinpath("sidecar.schema.json").is_file()
    text = (REPO / "pyproject.toml").read_text()
    assert '"pkm_dyn.description" = ["sidecar.schema.json"]' in text


def _readme_sidecar_table() -> dict[str, str]:
    """{key: row text} of the README's sidecar table (section '2. The sidecar')."""
    text = (REPO / "README.md").read_text()
    section = text.split("### 2. The sidecar", 1)[1].split("\n### ", 1)[0]
    rows = {}
    for line in section.splitlines():
        match = re.match(r"^\| `([A-Za-z0-9_]+)`[^|]*\|(.*)\|\s*$", line)
        if match:
            rows[match.group(1)] = line
    assert rows, "the README's sidecar table was not found"
    return rows


def _schema_keys(schema: Any, chain: tuple[str, ...] = ()):
    """(chain of property names from the top, name) for every property at every depth, with the
    enum values of each property as (chain, value)."""
    if isinstance(schema, dict):
        if "$ref" in schema:
            yield from _schema_keys(_resolve(schema["$ref"]), chain)
        for name, sub in schema.get("properties", {}).items():
            yield chain, name
            for value in sub.get("enum", []):
                yield chain + (name,), value
            yield from _schema_keys(sub, chain + (name,))
        for key in ("items", "additionalProperties"):
            if isinstance(schema.get(key), dict):
                yield from _schema_keys(schema[key], chain)
        for branch in schema.get("allOf", []):
            yield from _schema_keys(branch.get("then", {}), chain)


def _mentions(text: str, word: str) -> bool:
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(word)}(?![A-Za-z0-9_])", text) is not None


def test_readme_table_rows_are_the_schema_keys() -> None:
    """Every top-level key of the schema has a row, and every row names a key of the schema."""
    rows = _readme_sidecar_table()
    top = set(sidecar_schema()["properties"])
    everywhere = {name for _, name in _schema_keys(sidecar_schema())}
    assert top - set(rows) == set(), "schema keys without a README row"
    assert set(rows) - everywhere == set(), "README rows naming no schema key"


def test_readme_table_mentions_every_nested_key_and_choice() -> None:
    """Each key below the top (and each enum choice, e.g. a trajectory type) is named in the row
    of one of the keys above it (a virtual joint's point_m in the virtual_joints row)."""
    rows = _readme_sidecar_table()
    for chain, name in _schema_keys(sidecar_schema()):
        if not chain:
            continue
        text = " ".join(rows.get(key, "") for key in chain)
        assert _mentions(text, str(name)), f"{'.'.join(chain)}.{name} is not in the README rows of {list(chain)}"


@pytest.mark.parametrize("path", SIDECARS, ids=lambda p: p.name)
def test_shipped_sidecars_name_the_schema_for_editors(path: Path) -> None:
    """Line 1 is the yaml-language-server modeline, and its relative path reaches the schema."""
    first = path.read_text().splitlines()[0]
    assert first.startswith("# yaml-language-server: $schema=")
    target = (path.parent / first.split("$schema=", 1)[1]).resolve()
    assert target == (REPO / "pkm_dyn" / "description" / "sidecar.schema.json").resolve()


def test_one_of_variants_report_the_branch_of_their_type() -> None:
    """For a oneOf of variants told apart by 'type' (as another area may add them), the error is
    the named variant's, not best_match's pick among branches (which prefers the branch whose
    errors are deepest: here the 'circle' branch's, for a 'line')."""
    from pkm_dyn.description.schema import describe_error, select_error

    root = {
        "$defs": {
            "circle": {"type": "object", "additionalProperties": False, "required": ["type", "radius_m"],
                       "properties": {"type": {"const": "circle"}, "radius_m": {"type": "number"}}},
            "line": {"type": "object", "additionalProperties": False, "required": ["type", "length_m"],
                     "properties": {"type": {"const": "line"}, "length_m": {"type": "number"}}},
        },
        "type": "object",
        "properties": {"path": {"oneOf": [{"$ref": "#/$defs/circle"}, {"$ref": "#/$defs/line"}]}},
    }
    validator = jsonschema.Draft202012Validator(root)
    instance = {"path": {"type": "line", "lenght_m": 2.0}}
    chosen = select_error(validator.iter_errors(instance), root=root)
    assert describe_error(chosen) == "path: unknown key 'lenght_m' for type 'line' (did you mean 'length_m'?)"
    instance = {"path": {"type": "circle", "radius_m": "big"}}
    assert describe_error(select_error(validator.iter_errors(instance), root=root)) == "path.radius_m: expected a number, got the text 'big'"


def test_trajectory_bounds_are_the_harness_limits() -> None:
    """One set of bounds: the schema's duration and sample range are pkm_dyn/harness/limits.py's
    (which also bounds --duration, --samples and the memory)."""
    from pkm_dyn.harness import limits

    defs = sidecar_schema()["$defs"]
    assert (defs["duration_s"]["minimum"], defs["duration_s"]["maximum"]) == (limits.MIN_DURATION_S, limits.MAX_DURATION_S)
    assert (defs["samples"]["minimum"], defs["samples"]["maximum"]) == (limits.MIN_SAMPLES, limits.MAX_SAMPLES)
