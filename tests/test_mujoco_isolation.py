"""MuJoCo stays in its own modules: only ``pkm_dyn.mujoco_model`` imports ``mujoco``, and it
imports neither the Pinocchio model nor the screw solver (its kinematics and dynamics are its
own; it shares the description loader and the trajectory, as the other two do)."""
from __future__ import annotations

from pathlib import Path

from .test_screw_isolation import _imported_modules

PKM_DYN = Path(__file__).resolve().parent.parent / "pkm_dyn"
ENGINE = PKM_DYN / "mujoco_model"


def _imports(path: Path) -> list[str]:
    package = ["pkm_dyn"] + list(path.relative_to(PKM_DYN).parent.parts)
    return _imported_modules(path.read_text(), package)


def test_only_mujoco_model_imports_mujoco() -> None:
    outside = [p for p in sorted(PKM_DYN.rglob("*.py")) if ENGINE not in p.parents]
    assert len(outside) > 20
    for path in outside:
        for name in _imports(path):
            assert name != "mujoco" and not name.startswith("mujoco."), f"{path.relative_to(PKM_DYN)} imports {name}"


def test_mujoco_model_imports_no_other_engine() -> None:
    files = sorted(ENGINE.glob("*.py"))
    assert len(files) >= 5
    forbidden = ("pinocchio", "pkm_dyn.pinocchio_model", "pkm_dyn.screw")
    for path in files:
        for name in _imports(path):
            assert not any(name == bad or name.startswith(bad + ".") for bad in forbidden), f"{path.name} imports {name}"
