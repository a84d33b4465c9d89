"""Edit the TriMule in a temporary copy (scale one body's mass, move one pivot);
both solvers follow the change, and their residual stays at round-off."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.errors import DescriptionError
from pkm_dyn.harness.harness import EXACT_THRESHOLD_REL, run_validation

from .conftest import TRIMULE_SPEC, edit

SAMPLES = 101


@pytest.fixture(scope="module")
def original():
    return run_validation(TRIMULE_SPEC, samples=SAMPLES, show_progress=False)


def _assert_follows(original, changed, min_change_rel: float) -> None:
    assert changed.passed, [f"{c.channel} {c.max_rel:.2e}" for c in changed.comparison.channels]
    assert changed.comparison.worst.max_rel < EXACT_THRESHOLD_REL
    for solver in ("reference", "candidate"):  # each solver on its own moved with the edit
        before, after = getattr(original, solver).forces.F_a, getattr(changed, solver).forces.F_a
        change = np.abs(after - before).max() / np.abs(before).max()
        assert change > min_change_rel, (solver, change)


def test_scaled_mass_is_followed_by_both_solvers(original, trimule_copy: Path) -> None:
    # the platform 20 % heavier: its weight and inertia load every actuator
    edit(trimule_copy / "trimule.urdf", '<mass value="80.077"/>', '<mass value="96.0924"/>')
    changed = run_validation(trimule_copy / "trimule.yaml", samples=SAMPLES, show_progress=False)
    # 16 kg more on a ~350 kg machine whose actuators carry mostly the platform: F_a moves by
    # several percent of its peak, far above round-off
    _assert_follows(original, changed, min_change_rel=0.02)


def test_moved_pivot_is_followed_after_reassembly(original, trimule_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # B2 moves 3 cm outward along x: the sidecar's home no longer closes S2 ...
    edit(trimule_copy / "trimule.urdf", '<origin xyz="0.32 0.0 0.0"', '<origin xyz="0.35 0.0 0.0"')
    spec = trimule_copy / "trimule.yaml"
    with pytest.raises(DescriptionError, match="home configuration does not close closure 'S2'.*pkm-dyn assemble"):
        load_description(spec)
    # ... until `pkm-dyn assemble --write` re-assembles it
    assert main(["assemble", str(spec), "--write"]) == 0
    assert "wrote the assembled home" in capsys.readouterr().out
    home = load_description(spec).home
    assert home["L2_P"] != pytest.approx(load_description(TRIMULE_SPEC).home["L2_P"], abs=1e-3)
    changed = run_validation(spec, samples=SAMPLES, show_progress=False)
    # a 3 cm pivot move changes limb 2's lever arms by ~10 %: F_a changes by more than 0.5 %
    _assert_follows(original, changed, min_change_rel=0.005)


def test_assemble_prints_a_home_that_closes(trimule_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["assemble", str(trimule_copy / "trimule.yaml")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("home:") and "L1_P: 1.08697477449860" in out  # the committed home is already assembled


def test_assemble_refuses_a_pivot_out_of_reach(trimule_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    edit(trimule_copy / "trimule.urdf", '<origin xyz="0.32 0.0 0.0"', '<origin xyz="3.2 0.0 0.0"')
    assert main(["assemble", str(trimule_copy / "trimule.yaml")]) == 2
    assert "cannot be closed near the given home" in capsys.readouterr().err
