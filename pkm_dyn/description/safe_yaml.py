"""Read a sidecar's YAML safely: bounded, plain data only, every problem one line with its position.

PyYAML's ``SafeLoader`` builds only plain Python values, but it lets the last of two equal keys
win silently, expands aliases (a few kilobytes of nested aliases reach gigabytes once anything
walks the result), recurses once per nesting level, and reports errors over several lines.
:class:`SidecarLoader` is a ``SafeLoader`` that, while composing the node tree, refuses

- a file larger than :data:`MAX_SIDECAR_BYTES` or text that is not UTF-8,
- aliases (``*name``), anchors (``&name``) and merge keys (``<<``): write the values out,
- explicit tags (``!!str``, ``!thing``): a sidecar holds only text, numbers, lists and mappings,
- a key given twice in one mapping (at the line of the second) and a key that is not text,
- nesting deeper than :data:`MAX_DEPTH` or more than :data:`MAX_NODES` values;

and reads every mapping key as text (``1:`` is the key ``'1'``), numbers as YAML 1.2 does (``1e-3``
is a number, not the text YAML 1.1 makes of it) and dates as text. Every refusal is a
:class:`~pkm_dyn.errors.DescriptionError` of one line naming the file, line and column.
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from yaml.events import AliasEvent, CollectionStartEvent, NodeEvent
from yaml.nodes import MappingNode, ScalarNode, SequenceNode
from yaml.reader import ReaderError

from ..errors import DescriptionError

#: Largest sidecar read [bytes]: 1 MiB. A sidecar is a few kilobytes (the largest shipped one
#: is under 5 KB); the bound keeps a wrong file (a log, a binary) from being parsed at all.
MAX_SIDECAR_BYTES = 1 << 20
#: Deepest nesting of lists and mappings. The schema's deepest value is 6 levels down
#: (limbs[i].virtual_joints[j].axis[k]); PyYAML composes recursively, so the bound also keeps
#: a file of ``[[[[...`` from exhausting the Python stack.
MAX_DEPTH = 32
#: Most values (scalars, lists and mappings) in one sidecar; a 6-DOF description has a few hundred.
MAX_NODES = 100_000

#: A key path into the document: mapping keys (text) and list indices.
KeyPath = tuple[str | int, ...]

_FLOAT_1_2 = re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?$")
_TIMESTAMP = "tag:yaml.org,2002:timestamp"
_MERGE = "tag:yaml.org,2002:merge"


class _Refused(yaml.MarkedYAMLError):
    """A construct the sidecar reader refuses, at a position."""


class SidecarLoader(yaml.SafeLoader):
    """A ``SafeLoader`` that refuses what a sidecar never needs (module docstring)."""

    # dates stay text: drop the timestamp resolver (class-level, so copy before editing)
    yaml_implicit_resolvers = {
        first: [(tag, regexp) for tag, regexp in resolvers if tag != _TIMESTAMP]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if isinstance(event, AliasEvent):
            raise _Refused(problem=f"YAML alias *{event.anchor} is not supported (write the value out)",
                           problem_mark=event.start_mark)
        if isinstance(event, NodeEvent) and event.anchor is not None:
            raise _Refused(problem=f"YAML anchor &{event.anchor} is not supported (write the values out, no aliases)",
                           problem_mark=event.start_mark)
        tag = getattr(event, "tag", None)
        if tag is not None:
            shown = tag.replace("tag:yaml.org,2002:", "!!")
            raise _Refused(problem=f"YAML tag {shown!r} is not supported (a sidecar holds text, numbers, lists and mappings)",
                           problem_mark=event.start_mark)
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise _Refused(problem=f"more than {MAX_NODES} values; a sidecar has a few hundred", problem_mark=event.start_mark)
        collection = isinstance(event, CollectionStartEvent)
        if collection:
            self._depth += 1
            if self._depth > MAX_DEPTH:
                raise _Refused(problem=f"lists and mappings nested deeper than {MAX_DEPTH} levels",
                               problem_mark=event.start_mark)
        try:
            return super().compose_node(parent, index)
        finally:
            if collection:
                self._depth -= 1

    def compose_mapping_node(self, anchor: Any) -> MappingNode:
        node = super().compose_mapping_node(anchor)
        seen: dict[str, Any] = {}
        for key_node, _ in node.value:
            if not isinstance(key_node, ScalarNode):
                raise _Refused(problem="a mapping key must be text, not a list or mapping", problem_mark=key_node.start_mark)
            if key_node.tag == _MERGE:
                raise _Refused(problem="YAML merge key '<<' is not supported (write the keys out)", problem_mark=key_node.start_mark)
            if key_node.value in seen:
                first = seen[key_node.value]
                raise _Refused(problem=f"duplicate key {key_node.value!r} (first given at line {first.line + 1})",
                               problem_mark=key_node.start_mark)
            seen[key_node.value] = key_node.start_mark
        return node

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[str, Any]:
        # keys are text as written (compose_mapping_node refused non-scalar, merge and duplicate keys)
        return {key_node.value: self.construct_object(value_node, deep=deep) for key_node, value_node in node.value}

    def construct_yaml_int(self, node: ScalarNode) -> int:
        try:
            return super().construct_yaml_int(node)
        except ValueError as err:  # e.g. more digits than Python converts
            raise _Refused(problem=f"cannot read a whole number of {len(node.value)} characters", problem_mark=node.start_mark) from err


SidecarLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_1_2, list("-+0123456789."))
SidecarLoader.add_constructor("tag:yaml.org,2002:int", SidecarLoader.construct_yaml_int)


@dataclass(frozen=True)
class YamlDocument:
    """A parsed sidecar: its plain data and where each value starts.

    Attributes:
        data: the document (mappings with text keys, lists, text, numbers, booleans, None).
        positions: key path -> (line, column), both from 1, of the key (for a mapping entry) or
            the item (for a list entry); the empty path is the document.
    """

    data: Any
    positions: Mapping[KeyPath, tuple[int, int]]

    def line_of(self, path: KeyPath) -> int | None:
        """Line (from 1) of ``path`` or of its nearest ancestor that was written; None if none was."""
        path = tuple(path)
        while path:
            if path in self.positions:
                return self.positions[path][0]
            path = path[:-1]
        return self.positions.get((), (None, None))[0]


def _positions(root: Any) -> dict[KeyPath, tuple[int, int]]:
    positions: dict[KeyPath, tuple[int, int]] = {}
    stack: list[tuple[KeyPath, Any]] = [((), root)]
    if root is not None:
        positions[()] = (root.start_mark.line + 1, root.start_mark.column + 1)
    while stack:
        path, node = stack.pop()
        if isinstance(node, MappingNode):
            for key_node, value_node in node.value:
                child = path + (key_node.value,)
                positions[child] = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
                stack.append((child, value_node))
        elif isinstance(node, SequenceNode):
            for index, item in enumerate(node.value):
                child = path + (index,)
                positions[child] = (item.start_mark.line + 1, item.start_mark.column + 1)
                stack.append((child, item))
    return positions


def _one_line(err: yaml.YAMLError, text: str) -> str:
    """A PyYAML error as one line: position first, then the problem (and its context, if any)."""
    if isinstance(err, ReaderError):
        line = text.count("\n", 0, err.position) + 1
        column = err.position - (text.rfind("\n", 0, err.position) + 1) + 1
        character = err.character if isinstance(err.character, int) else ord(err.character)
        return f"line {line}, column {column}: unacceptable character #x{character:04x} (not a text file?)"
    if isinstance(err, yaml.MarkedYAMLError):
        mark = err.problem_mark or err.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = " ".join(str(err.problem or "").split())
        context = " ".join(str(err.context or "").split())
        if context and err.context_mark is not None and err.context_mark is not mark:
            context += f" started at line {err.context_mark.line + 1}"
        message = f"{where}{problem}" + (f" ({context})" if context else "")
        return message if isinstance(err, _Refused) else f"malformed YAML at {message}"
    return "malformed YAML: " + " ".join(str(err).split())


def read_yaml(path: Path, source: str | None = None, what: str = "sidecar") -> YamlDocument:
    """Read the YAML file ``path`` under the rules of the module docstring.

    Raises :class:`~pkm_dyn.errors.DescriptionError` naming ``source`` (default ``path``); ``what``
    names the kind of file in the messages (``sidecar``, ``suite file``).
    """
    source = str(path) if source is None else source
    try:
        with open(path, "rb") as stream:
            raw = stream.read(MAX_SIDECAR_BYTES + 1)  # read(), not stat(): a pipe or /dev/zero has no size
    except OSError as err:
        raise DescriptionError(source, f"cannot read the {what}: {err.strerror or err}") from err
    if len(raw) > MAX_SIDECAR_BYTES:
        raise DescriptionError(source, f"the {what} is larger than {MAX_SIDECAR_BYTES} bytes (1 MiB); a {what} is a few kilobytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw.count(b"\n", 0, err.start) + 1
        raise DescriptionError(
            source, f"not UTF-8 text: byte 0x{raw[err.start]:02x} at line {line} (offset {err.start}); save the {what} as UTF-8") from err
    text = text.removeprefix("\ufeff")
    loader = None
    try:
        loader = SidecarLoader(text)  # checks the characters at once
        root = loader.get_single_node()
        data = loader.construct_document(root) if root is not None else None
    except yaml.YAMLError as err:
        raise DescriptionError(source, _one_line(err, text)) from err
    finally:
        if loader is not None:
            loader.dispose()
    return YamlDocument(data=data, positions=_positions(root))


__all__ = ["MAX_DEPTH", "MAX_NODES", "MAX_SIDECAR_BYTES", "KeyPath", "SidecarLoader", "YamlDocument", "read_yaml"]
