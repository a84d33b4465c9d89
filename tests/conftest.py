"""Shared fixtures: the repository's description files and temporary editable copies."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TRIMULE_DIR = REPO / "urdf" / "trimule"
TRIMULE_SPEC = TRIMULE_DIR / "trimule.yaml"


@pytest.fixture
def trimule_copy(tmp_path: Path) -> Path:
    """A private copy of urdf/trimule; returns the copied folder."""
    target = tmp_path / "trimule"
    shutil.copytree(TRIMULE_DIR, target)
    return target


def edit(path: Path, old: str, new: str, count: int = 1) -> None:
    """Replace ``old`` by ``new`` in a file; fail loudly when ``old`` is absent (a stale test)."""
    text = path.read_text()
    assert old in text, f"{old!r} not found in {path}"
    path.write_text(text.replace(old, new, count))


_NUMBER = re.compile(r"([-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?)")

#: Committed generated files against the generator: numbers agree to this relative size (and
#: this absolute one, for round-off zeros such as 3e-17). The generators' numbers pass through
#: numpy's matmul and norm, whose CPU-dispatched kernels (SIMD width, FMA) differ in the last
#: ulp or two from one processor to another; any change to a model changes a number by many
#: orders more than 1e-13.
GENERATED_RTOL, GENERATED_ATOL = 1e-13, 1e-15


def assert_generated_text(stored: str, generated: str, hint: str = "") -> None:
    """``stored`` is ``generated``: the same text between the numbers, the same numbers to
    round-off (:data:`GENERATED_RTOL`); the first difference is named, line and all."""
    a, b = _NUMBER.split(stored), _NUMBER.split(generated)
    line = 1
    for index, (x, y) in enumerate(zip(a, b)):
        same = x == y
        if not same and index % 2 == 1:  # odd pieces are the numbers
            same = abs(float(x) - float(y)) <= GENERATED_ATOL + GENERATED_RTOL * abs(float(y))
        assert same, f"line {line}: stored {x!r}, generated {y!r}; {hint}"
        line += x.count("\n")
    assert len(a) == len(b), f"the stored text has {len(a) // 2} numbers, the generated {len(b) // 2}; {hint}"
