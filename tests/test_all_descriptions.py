"""Every description under urdf/ passes the exact level: a new mechanism is checked by being added."""
from __future__ import annotations

from pathlib import Path

import pytest

from pkm_dyn.description import load_description
from pkm_dyn.harness.harness import EXACT_THRESHOLD_REL, run_validation

REPO = Path(__file__).resolve().parent.parent
SPECS = sorted(REPO.glob("urdf/*/*.yaml"))


def test_descriptions_are_found() -> None:
    assert len(SPECS) >= 3, SPECS


@pytest.mark.parametrize("spec", SPECS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_exact_level_passes(spec: Path) -> None:
    description = load_description(spec)
    run = run_validation(spec, samples=101, show_progress=False)
    failing = [f"{c.channel} {c.max_rel:.2e}" for c in run.comparison.channels if not c.passed]
    assert run.passed, f"{description.name}: channels over {EXACT_THRESHOLD_REL:g} x peak: {failing}"
    assert len(run.comparison.channels) == 6
    # the second channel group: every real joint's reaction, six components in K
    assert run.reactions is not None and run.reactions.flags_agree
    failing = [f"{s.joint} {s.max_rel:.2e}" for s in run.reactions.joints if not s.passed]
    assert run.reactions.passed, f"{description.name}: joint reactions over {EXACT_THRESHOLD_REL:g} x peak: {failing}"
    assert sum(s.compared for s in run.reactions.joints) >= 5  # the shared-frame TriMule: limb 1 and R1
