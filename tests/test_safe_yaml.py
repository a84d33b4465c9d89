"""The sidecar's YAML is read safely: one line naming the file and position for every refusal,
no hang or memory blow-up, no key silently dropped (pkm_dyn/description/safe_yaml.py)."""
from __future__ import annotations

import re
import time
import tracemalloc
from pathlib import Path

import pytest

from pkm_dyn.description import load_description
from pkm_dyn.description.safe_yaml import MAX_DEPTH, MAX_SIDECAR_BYTES, read_yaml
from pkm_dyn.errors import DescriptionError

#: The classic "billion laughs": nine levels of nine aliases, 9^9 (387 million) strings once expanded.
BILLION_LAUGHS = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n' + "".join(
    f"{chr(98 + k)}: &{chr(98 + k)} [" + ",".join([f"*{chr(97 + k)}"] * 9) + "]\n" for k in range(8))

# (file content, fragment of the one-line message)
REFUSED = {
    "duplicate top-level key": (b"name: a\nurdf: x.urdf\nname: b\n", "line 3, column 1: duplicate key 'name' (first given at line 1)"),
    "duplicate nested key": (b"limbs:\n  - name: l1\n    closure: S1\n    name: l2\n", "line 4, column 5: duplicate key 'name' (first given at line 2)"),
    "duplicate flow key": (b"platform: {link: a, link: b}\n", "line 1, column 21: duplicate key 'link'"),
    "alias": (b"a: [1, 2]\nb: *x\n", "line 2, column 4: YAML alias *x is not supported"),
    "anchor": (b"a: &x [1, 2]\n", "line 1, column 4: YAML anchor &x is not supported"),
    "billion laughs": (BILLION_LAUGHS.encode(), "line 1, column 4: YAML anchor &a is not supported"),
    "merge key": (b"platform:\n  <<: {link: a}\n", "line 2, column 3: YAML merge key '<<' is not supported"),
    "standard tag": (b"name: !!str 12\n", "line 1, column 7: YAML tag '!!str' is not supported"),
    "python tag": (b"name: !!python/object/apply:os.system [echo]\n", "YAML tag '!!python/object/apply:os.system' is not supported"),
    "local tag": (b"name: !thing x\n", "YAML tag '!thing' is not supported"),
    "not UTF-8": ("name: caf\u00e9\n".encode("latin-1"), "not UTF-8 text: byte 0xe9 at line 1 (offset 9)"),
    "binary garbage": (bytes(range(256)) * 4, "not UTF-8 text: byte 0x80 at line 2 (offset 128)"),
    "NUL character": (b"name: a\x00b\n", "line 1, column 8: unacceptable character #x0000"),
    "malformed flow list": (b"name: a\nlimbs: [\n  - x\n", "malformed YAML at line 3, column 3:"),
    "bad indentation": (b"a:\n  - b\n - c\n", "malformed YAML at line 3, column 2: expected <block end>"),
    "two documents": (b"name: a\n---\nname: b\n", "malformed YAML at line 2, column 1: but found another document"),
    "nesting too deep": (b"a: " + b"[" * 100_000, f"nested deeper than {MAX_DEPTH} levels"),
    "a list as key": (b"? [a, b]\n: 1\n", "line 1, column 3: a mapping key must be text"),
    "too many digits": (b"samples: " + b"9" * 5000 + b"\n", "line 1, column 10: cannot read a whole number of 5000 characters"),
}


@pytest.mark.parametrize("case", REFUSED)
def test_refused_in_one_line(case: str, tmp_path: Path) -> None:
    content, fragment = REFUSED[case]
    path = tmp_path / "bad.yaml"
    path.write_bytes(content)
    with pytest.raises(DescriptionError) as info:
        read_yaml(path)
    message = str(info.value)
    assert "\n" not in message, message
    assert message.startswith(f"{path}: "), message
    assert fragment in message, message


def test_billion_laughs_through_the_loader_is_quick_and_small(trimule_copy: Path) -> None:
    """The nested-alias bomb inside a real sidecar: refused before anything walks the aliases."""
    sidecar = trimule_copy / "trimule.yaml"
    sidecar.write_text(sidecar.read_text() + "bomb:\n" + "".join(f"  {line}\n" for line in BILLION_LAUGHS.splitlines()))
    tracemalloc.start()
    start = time.perf_counter()
    with pytest.raises(DescriptionError, match="YAML anchor &a is not supported"):
        load_description(sidecar)
    elapsed = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert elapsed < 5.0  # a few ms in fact; the bomb took minutes and gigabytes
    assert peak < 50e6  # bytes; the loader holds a few hundred kB for a sidecar


def test_size_bound(tmp_path: Path) -> None:
    path = tmp_path / "big.yaml"
    path.write_text("notes:\n" + '  - "' + "x" * MAX_SIDECAR_BYTES + '"\n')
    with pytest.raises(DescriptionError, match=r"larger than 1048576 bytes \(1 MiB\)"):
        read_yaml(path)
    path.write_text("notes:\n" + '  - "' + "x" * (MAX_SIDECAR_BYTES - 100) + '"\n')  # just under: read
    assert len(read_yaml(path).data["notes"][0]) == MAX_SIDECAR_BYTES - 100


def test_directory_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(DescriptionError) as info:
        read_yaml(tmp_path)
    assert "cannot read the sidecar" in str(info.value) and "\n" not in str(info.value)


def test_values_read_as_a_sidecar_means_them(tmp_path: Path) -> None:
    """YAML 1.2 numbers (1e-3 is a number, YAML 1.1 made it text), keys always text, dates text,
    and a UTF-8 byte-order mark ignored."""
    path = tmp_path / "ok.yaml"
    path.write_bytes("\ufeffa: [1e-3, -2E+2, .5, 1, 0x10, .inf]\n1: one\nyes: 2\nd: 2024-01-01\n".encode())
    document = read_yaml(path)
    assert document.data == {"a": [0.001, -200.0, 0.5, 1, 16, float("inf")], "1": "one", "yes": 2, "d": "2024-01-01"}
    assert isinstance(document.data["a"][0], float) and isinstance(document.data["a"][3], int)
    assert document.positions[("a",)] == (1, 1)
    assert document.positions[("a", 2)] == (1, 18)
    assert document.positions[("d",)] == (4, 1)


def _as_yaml_1_2(value: object) -> object:
    """PyYAML's (YAML 1.1) reading of a value with the numbers YAML 1.2 reads (5e-05) as numbers."""
    if isinstance(value, dict):
        return {k: _as_yaml_1_2(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_as_yaml_1_2(v) for v in value]
    if isinstance(value, str) and re.fullmatch(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?", value):
        return float(value)
    return value


def test_shipped_sidecars_read_as_plain_yaml_does() -> None:
    """On every shipped sidecar the safe reader gives what PyYAML's SafeLoader gives, but for
    numbers such as 5e-05, which YAML 1.1 leaves as text (the transmission of trimule_loaded)."""
    import yaml

    for path in sorted(Path(__file__).resolve().parent.parent.glob("urdf/*/*.yaml")):
        assert read_yaml(path).data == _as_yaml_1_2(yaml.safe_load(path.read_text())), path
