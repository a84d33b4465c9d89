"""The published sidecar schema (``sidecar.schema.json``, JSON Schema draft 2020-12) and its check.

:func:`check_sidecar` validates a parsed sidecar against the schema with ``jsonschema`` and turns
the most relevant violation into one line: the key path (``limbs[3].virtual_joints[0]``), its
line in the file, and what is wrong; an unknown key gets the nearest valid key
(``did you mean 'point_m'?``). Numbers must also be finite, which JSON Schema cannot say: the
validator's ``number`` type excludes ``inf`` and ``nan``. The cross-file checks (names in the URDF,
the home closes, mobility) are the loader's, after this one.
"""
from __future__ import annotations

import difflib
import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from functools import lru_cache
from importlib import resources
from typing import Any

import jsonschema
from jsonschema.exceptions import ValidationError, best_match, relevance

from ..errors import DescriptionError

SCHEMA_FILE = "sidecar.schema.json"
#: The ``yaml-language-server`` modeline at the top of every shipped sidecar (relative to a
#: folder two levels below the repository root, e.g. ``urdf/trimule/``): editors that honour it
#: (VS Code's YAML extension, any yaml-language-server client) complete and check the keys.
SCHEMA_MODELINE = f"# yaml-language-server: $schema=../../pkm_dyn/description/{SCHEMA_FILE}"


@lru_cache(maxsize=1)
def sidecar_schema() -> dict[str, Any]:
    """The sidecar schema (parsed ``pkm_dyn/description/sidecar.schema.json``); do not mutate."""
    text = resources.files(__package__).joinpath(SCHEMA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


def _is_finite_number(checker: Any, instance: Any) -> bool:
    if isinstance(instance, bool) or not isinstance(instance, (int, float)):
        return False
    return isinstance(instance, int) or math.isfinite(instance)


def _is_finite_integer(checker: Any, instance: Any) -> bool:
    if isinstance(instance, bool):
        return False
    return isinstance(instance, int) or (isinstance(instance, float) and instance.is_integer())


_BASE = jsonschema.Draft202012Validator
_SidecarValidator = jsonschema.validators.extend(
    _BASE, type_checker=_BASE.TYPE_CHECKER.redefine_many({"number": _is_finite_number, "integer": _is_finite_integer}))


@lru_cache(maxsize=1)
def _validator() -> Any:
    schema = sidecar_schema()
    _BASE.check_schema(schema)
    return _SidecarValidator(schema)


def format_path(path: Iterable[str | int]) -> str:
    """``('limbs', 3, 'virtual_joints', 0)`` -> ``'limbs[3].virtual_joints[0]'``."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


_TYPE_NAMES = {"string": "text", "number": "a number", "integer": "a whole number", "array": "a list",
               "object": "a mapping", "boolean": "true or false", "null": "nothing"}


_UNIT = re.compile(r"\[[^\]]+\]")


def _shown(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _kind(value: Any) -> str:
    """What a YAML value is, for a message."""
    if value is None:
        return "an empty value"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()} (quote it to make it text)"
    if isinstance(value, float) and not math.isfinite(value):
        return f"{value} (numbers must be finite)"
    if isinstance(value, (int, float)):
        return f"the number {_shown(value)}"
    if isinstance(value, str):
        return f"the text {_shown(value)}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, Mapping):
        return "a mapping (quote text that contains ': ')"
    return type(value).__name__


def _nearest(word: str, choices: Sequence[str]) -> str | None:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return close[0] if close else None


def _allowed_keys(schema: Mapping[str, Any]) -> list[str]:
    return list(schema.get("properties", {}))


def _unknown_keys(error: ValidationError) -> list[str]:
    allowed = set(_allowed_keys(error.schema))
    return [key for key in error.instance if key not in allowed]


def _error_path(error: ValidationError) -> tuple[str | int, ...]:
    """The key path an error is about: for an unknown key, that key's own path."""
    path = tuple(error.absolute_path)
    if error.validator == "additionalProperties" and isinstance(error.instance, Mapping):
        unknown = _unknown_keys(error)
        if unknown:
            return path + (unknown[0],)
    return path


def _describe(error: ValidationError) -> str:
    """One line saying what is wrong (without the path)."""
    kind, expected, value, schema = error.validator, error.validator_value, error.instance, error.schema
    if kind == "additionalProperties" and isinstance(value, Mapping):
        unknown = _unknown_keys(error)
        allowed = _allowed_keys(schema)
        where = "key" if error.absolute_path else "top-level key"
        text = f"unknown {where} {unknown[0]!r}"
        variant = schema.get("properties", {}).get("type", {}).get("const")
        if variant is not None:
            text += f" for type {variant!r}"
        nearest = _nearest(unknown[0], allowed)
        text += f" (did you mean {nearest!r}?)" if nearest else f"; valid keys: {', '.join(allowed)}"
        if len(unknown) > 1:
            text += f"; also unknown: {', '.join(repr(k) for k in unknown[1:])}"
        return text
    if kind == "required":
        missing = [key for key in expected if isinstance(value, Mapping) and key not in value]
        return f"missing required key {missing[0]!r}" if missing else error.message
    if kind == "type":
        names = [expected] if isinstance(expected, str) else list(expected)
        return f"expected {' or '.join(_TYPE_NAMES.get(n, n) for n in names)}, got {_kind(value)}"
    if kind in ("enum", "const"):
        choices = [expected] if kind == "const" else list(expected)
        text = f"{_shown(value)} is not one of {', '.join(repr(c) for c in choices)}"
        nearest = _nearest(value, [str(c) for c in choices]) if isinstance(value, str) else None
        return text + (f" (did you mean {nearest!r}?)" if nearest else "")
    if kind in ("minItems", "maxItems"):
        low, high = schema.get("minItems", 0), schema.get("maxItems")
        count = len(value)
        if low == high:
            return f"expected a list of {low} values, got {count}"
        bound = f"at least {low}" if kind == "minItems" else f"at most {high}"
        return f"has {count} entries; {bound} expected"
    if kind in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        low = schema.get("minimum", schema.get("exclusiveMinimum"))
        high = schema.get("maximum", schema.get("exclusiveMaximum"))
        unit = _UNIT.search(str(schema.get("description", "")))
        unit_text = f" {unit.group(0)}" if unit else ""
        if low is not None and high is not None:
            return f"{_shown(value)} is outside the range [{low:g}, {high:g}]{unit_text}"
        if low is not None:
            return f"{_shown(value)} is below the minimum {low:g}{unit_text}"
        return f"{_shown(value)} is above the maximum {high:g}{unit_text}"
    if kind == "uniqueItems":
        seen: list[Any] = []
        for item in value:
            if item in seen:
                return f"{_shown(item)} is listed twice"
            seen.append(item)
        return "entries are not unique"
    if kind == "minLength":
        return "empty text"
    if kind == "propertyNames":
        return f"invalid key {_shown(value)}"
    return " ".join(error.message.split())[:200]


def describe_error(error: ValidationError, positions: Mapping[tuple, tuple[int, int]] | None = None) -> str:
    """``'<key path> (line N): <what is wrong>'`` for one validation error."""
    path = _error_path(error)
    text = _describe(error)
    if not path:
        return f"the sidecar: {text}" if error.validator == "type" else text
    line = _line(path, positions)
    if error.validator == "additionalProperties":
        path = tuple(error.absolute_path)  # the mapping holding the unknown key; the line is the key's
    if not path:
        return (f"line {line}: " if line is not None else "") + text
    return format_path(path) + (f" (line {line})" if line is not None else "") + f": {text}"


def _line(path: tuple, positions: Mapping[tuple, tuple[int, int]] | None) -> int | None:
    if not positions:
        return None
    path = tuple(path)
    while path:
        if path in positions:
            return positions[path][0]
        path = path[:-1]
    return positions.get((), (None, None))[0]


def schema_errors(data: Any) -> list[ValidationError]:
    """Every violation of the schema by ``data`` (empty when it conforms)."""
    return list(_validator().iter_errors(data))


def _resolve(schema: Mapping[str, Any], root: Mapping[str, Any]) -> Mapping[str, Any]:
    """Follow a local ``$ref`` (``#/$defs/...``) of ``schema`` within ``root``."""
    while isinstance(schema, Mapping) and isinstance(schema.get("$ref"), str) and schema["$ref"].startswith("#/"):
        node: Any = root
        for part in schema["$ref"][2:].split("/"):
            node = node[part]
        schema = node
    return schema


def select_error(errors: Iterable[ValidationError], positions: Mapping[tuple, tuple[int, int]] | None = None,
                 root: Mapping[str, Any] | None = None) -> ValidationError | None:
    """The violation to report: an unknown key first (a misspelt key is why a required one is
    missing), then the earliest in the file, then ``jsonschema``'s ``best_match`` relevance (the
    shallower key, a keyword other than anyOf / oneOf). Inside a ``oneOf`` / ``anyOf`` of variants
    told apart by their ``type`` (a ``const``), the errors of the branch the instance's ``type``
    names are reported, not those of whichever branch failed least; where a text or a mapping may
    stand, a mapping gets the mapping branch's errors."""
    root = sidecar_schema() if root is None else root

    def key(error: ValidationError) -> tuple:
        line = _line(_error_path(error), positions)
        return (error.validator == "additionalProperties", -(line if line is not None else 0), *relevance(error))

    errors = list(errors)
    if not errors:
        return None
    best = max(errors, key=key)
    while best.validator in ("oneOf", "anyOf") and isinstance(best.instance, Mapping):
        chosen = None
        for index, branch in enumerate(best.validator_value):
            const = _resolve(branch, root).get("properties", {}).get("type", {}).get("const")
            if const is not None and const == best.instance.get("type"):
                chosen = [e for e in best.context if e.relative_schema_path and e.relative_schema_path[0] == index]
        if not chosen:
            # a mapping where a name or a mapping may stand (an actuated joint): the mapping branch
            objects = [i for i, branch in enumerate(best.validator_value) if _resolve(branch, root).get("type") == "object"]
            if len(objects) == 1:
                chosen = [e for e in best.context if e.relative_schema_path and e.relative_schema_path[0] == objects[0]]
        if not chosen:
            break
        best = max(chosen, key=key)
    return best_match([best], key=key)  # descends any other anyOf / oneOf as jsonschema does


def check_sidecar(data: Any, source: str, positions: Mapping[tuple, tuple[int, int]] | None = None) -> None:
    """Raise a one-line :class:`DescriptionError` for the most relevant schema violation of ``data``
    (:func:`select_error`); ``positions`` (key path -> (line, column)) gives the lines, as
    :func:`~pkm_dyn.description.safe_yaml.read_yaml` returns them."""
    best = select_error(schema_errors(data), positions)
    if best is not None:
        raise DescriptionError(source, describe_error(best, positions))


__all__ = ["SCHEMA_FILE", "SCHEMA_MODELINE", "check_sidecar", "describe_error", "format_path", "schema_errors", "select_error",
           "sidecar_schema"]
