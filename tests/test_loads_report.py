"""``pkm-dyn loads``: its tables against the screw solver's own numbers (the report reads the
Pinocchio model), URDF limit exceedances with time and value, the exit status; its folder
published whole as the validation report's (a foreign --out refused before solving, a failed
run leaving the earlier report as it was, no stale file, no non-finite value)."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn import pinocchio_model, screw
from pkm_dyn.cli import main
from pkm_dyn.errors import PkmDynError
from pkm_dyn.harness import loads_report
from pkm_dyn.description import load_description
from pkm_dyn.trajectory import description_samples

from .conftest import TRIMULE_DIR

SAMPLES = 21


def _run(spec: Path, out: Path) -> tuple[int, dict]:
    code = main(["loads", str(spec), "--samples", str(SAMPLES), "--quiet", "--out", str(out)])
    return code, json.loads((out / "loads.json").read_text())


def test_loads_report_tables_match_the_screw_solver(tmp_path: Path) -> None:
    spec = TRIMULE_DIR / "trimule_loaded.yaml"
    code, doc = _run(spec, tmp_path)
    assert code == 0 and doc["cross_check"]["passed"]
    for name in ("loads.md", "actuators.png", "force_speed.png", "bearings.png"):
        assert (tmp_path / name).stat().st_size > 0
    description = load_description(spec)
    samples = description_samples(description, samples=SAMPLES)
    result = screw.solve(description, samples)
    t = samples.time_s
    # the two solvers agree to ~1e-13 of peak (the cross-check); 1e-9 leaves room
    for k, row in enumerate(doc["actuators"]):
        F, v, a = result.forces.F_a[:, k], result.qdot[:, k], result.qddot[:, k]
        peak = np.abs(F).max()
        assert abs(row["peak_force"] - peak) < 1e-9 * peak
        assert row["peak_force_time_s"] == t[np.argmax(np.abs(F))]
        assert abs(row["rms_force"] - np.sqrt(np.mean(F ** 2))) < 1e-9 * peak
        assert abs(row["peak_speed"] - np.abs(v).max()) < 1e-9 * np.abs(v).max()
        assert abs(row["peak_power_W"] - np.abs(F * v).max()) < 1e-9 * np.abs(F * v).max()
        lead, rotor = 0.025, 5.0e-5  # the sidecar's ball screw [m/rev] and rotor [kg m^2]
        r = lead / (2 * np.pi)
        torque = F * r + rotor * a / r  # no armature in this description
        assert abs(row["motor"]["peak_torque_N_m"] - np.abs(torque).max()) < 1e-9 * np.abs(torque).max()
        assert abs(row["motor"]["peak_speed_rpm"] - np.abs(v).max() / r * 60 / (2 * np.pi)) < 1e-6
    reactions = result.reactions
    for row in doc["bearings"]:
        j = reactions.index(row["joint"])
        f = reactions.wrench_child[:, j, :3]
        if row["kind"] == "revolute":
            s = reactions.joints[j].axis_child
            axial = np.abs(f @ s)
            radial = np.linalg.norm(np.cross(f, s), axis=1)  # |f x s| = |f - (f.s)s| for unit s
            assert abs(row["peak_axial_force_N"] - axial.max()) < 1e-9 * np.abs(f).max()
            assert abs(row["peak_radial_force_N"] - radial.max()) < 1e-9 * np.abs(f).max()
        if row["kind"] == "spherical":
            assert abs(row["peak_force_N"] - np.linalg.norm(f, axis=1).max()) < 1e-9 * np.abs(f).max()
    assert doc["exceedances"] == []


def test_limit_exceedances_are_reported_with_time_and_value(trimule_copy: Path) -> None:
    """Lower L2_P's URDF effort and L1_P's velocity limit under the motion's peaks: both appear,
    with the first sample over and the worst value (the screw solver's), and the exit status
    stays about the cross-check (0)."""
    urdf = trimule_copy / "trimule.urdf"
    text = urdf.read_text()
    start = text.index('<joint name="L2_P"')
    head, tail = text[:start], text[start:]
    urdf.write_text(head + tail.replace('effort="1e5"', 'effort="2000"', 1))
    start = text.index('<joint name="L1_P"')
    text = urdf.read_text()
    urdf.write_text(text[:start] + text[start:].replace('velocity="10"', 'velocity="0.5"', 1))
    spec = trimule_copy / "trimule_loaded.yaml"
    code, doc = _run(spec, trimule_copy / "out")
    assert code == 0
    description = load_description(spec)
    samples = description_samples(description, samples=SAMPLES)
    result = screw.solve(description, samples)
    over = {(e["joint"], e["limit"]): e for e in doc["exceedances"]}
    assert set(over) == {("L2_P", "effort"), ("L1_P", "velocity")}
    F = result.forces.F_a[:, 1]
    e = over[("L2_P", "effort")]
    assert e["first_time_s"] == samples.time_s[np.flatnonzero(np.abs(F) > 2000.0)[0]]
    assert abs(abs(e["worst_value"]) - np.abs(F).max()) < 1e-9 * np.abs(F).max()
    v = result.qdot[:, 0]
    e = over[("L1_P", "velocity")]
    assert e["samples_over"] == int(np.sum(np.abs(v) > 0.5)) and e["limit_value"] == 0.5
    assert "L2_P | effort" in (trimule_copy / "out" / "loads.md").read_text()


def test_loads_on_a_bad_spec_exits_2(tmp_path: Path, capsys) -> None:
    assert main(["loads", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.startswith("pkm-dyn: error: ")


def test_loads_refuses_a_folder_that_is_not_a_report_before_solving(tmp_path: Path, capsys,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("years of work")
    solved = []
    monkeypatch.setattr(pinocchio_model, "solve", lambda *a, **k: solved.append(1))
    assert main(["loads", "trimule_loaded", "--samples", str(SAMPLES), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--out: {out} holds files that are not a pkm-dyn report" in err, err
    assert solved == [] and os.listdir(out) == ["chapter1.tex"]


def test_a_loads_report_is_published_whole(tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "loads"
    assert main(["loads", "trimule_loaded", "--samples", str(SAMPLES), "--format", "png,svg", "--out", str(out),
                 "--quiet"]) == 0
    assert {"loads.json", "loads.md", "loads.csv", "run.json", "bearings.png", "bearings.svg"} <= set(os.listdir(out))
    record = json.loads((out / "run.json").read_text())
    assert record["tool"] == "pkm-dyn" and record["command"][:2] == ["pkm-dyn", "loads"]
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    # a figure failing on the next run: the earlier report stays whole, no temporary folder is left
    def broken(report):
        raise RuntimeError("the bearings figure broke")

    monkeypatch.setattr(loads_report, "plot_bearings", broken)
    with pytest.raises(RuntimeError, match="bearings figure broke"):
        main(["loads", "trimule_loaded", "--samples", "31", "--out", str(out), "--quiet"])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["loads"]
    monkeypatch.undo()

    # a PNG-only run replaces the folder whole: no SVG of the earlier run survives beside it
    assert main(["loads", "trimule_loaded", "--samples", "31", "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert not any(name.endswith(".svg") for name in os.listdir(out))
    assert json.loads((out / "loads.json").read_text())["samples"] == 31


def test_a_non_finite_loads_value_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from pkm_dyn.harness.harness import run_validation

    report = loads_report.compute_loads(run_validation("trimule_loaded", samples=SAMPLES, show_progress=False))
    as_json = loads_report.LoadsReport.as_json
    monkeypatch.setattr(loads_report.LoadsReport, "as_json", lambda self: {**as_json(self), "peak": float("nan")})
    out = tmp_path / "loads"
    with pytest.raises(PkmDynError, match=r"loads\.json: the report holds a value that is not finite"):
        loads_report.write_loads_report(report, out)
    assert list(tmp_path.iterdir()) == []
