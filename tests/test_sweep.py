"""Design sweeps (pkm_dyn/sweep): study files, description edits on a copy, trajectory families,
and a small study on a local Dask cluster whose table equals direct runs of the same cases."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.errors import PkmDynError
from pkm_dyn.harness.harness import run_validation
from pkm_dyn.mechanisms import trimule
from pkm_dyn.sweep.edit import Change, read_value, write_case_description
from pkm_dyn.sweep.families import duration_s, family_samples
from pkm_dyn.sweep.study import Motion, StudyError, load_study, study_cases
from pkm_dyn.sweep.table import read_table

pytest.importorskip("dask.distributed")

SIDECAR = Path(__file__).resolve().parent.parent / "urdf" / "trimule" / "trimule.yaml"

#: a small study: platform mass x1 and x1.3, four start points of which two (x_A = 3 m) lie far
#: outside the TriMule's reach (the limbs would need more than their 1.8 m stroke)
SMALL_STUDY = f"""
name: small
description: {SIDECAR}
samples: 21
parameters:
  - name: platform_mass_scale
    urdf: "link[name=platform].inertial.mass"
    scale: [1.0, 1.3]
trajectories:
  grid:
    center: [0.0, -0.145, 0.75]
    axes: [0, 1]
    ranges:
      - {{start: 0.1, stop: 3.0, count: 2}}
      - {{start: -0.3, stop: 0.0, count: 2}}
  motion: {{type: circle, law: cycloidal, radius_m: 0.05, speed_m_s: 0.5, acceleration_m_s2: 5.0}}
"""


def _write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_small_study_table_equals_direct_runs(tmp_path, capsys):
    study_path = _write(tmp_path, SMALL_STUDY)
    out = tmp_path / "out"
    assert main(["sweep", str(study_path), "--out", str(out), "--workers", "2"]) == 0
    captured = capsys.readouterr()
    assert "sweep: 8/8 cases (4 not run)" in captured.err  # progress shown
    for name in ("sweep.csv", "workspace_map.png", "sensitivity.png"):
        assert (out / name).stat().st_size > 0
    rows = read_table(out / "sweep.csv")
    cases = study_cases(load_study(study_path))
    assert [int(r["case"]) for r in rows] == [c.index for c in cases] == list(range(8))
    own_mass = read_value(SIDECAR, "urdf", "link[name=platform].inertial.mass")
    ran = 0
    for case, row in zip(cases, rows):
        assert row["platform_mass_scale"] == case.changes[0][3]
        assert row["platform_mass_scale (set)"] == pytest.approx(case.changes[0][3] * own_mass, rel=1e-15)
        assert (row["start x_A [m]"], row["start y_A [m]"]) == pytest.approx(case.start[:2], rel=0, abs=1e-15)
        if case.start[0] > 2.0:  # the unreachable start point: recorded, never fatal
            assert row["status"] == "failed" and row["passed"] == ""
            # the error names the user's sidecar (the case's copy is gone), the sample and the joint
            assert row["error"].startswith(f"WorkspaceError: {SIDECAR} (case copy): sample 0 (t = 0 s): joint ")
            assert "leaves the workspace" in row["error"]
            assert math.isnan(row["peak |F_a1| L1_P [N]"]) if isinstance(row["peak |F_a1| L1_P [N]"], float) else row["peak |F_a1| L1_P [N]"] == ""
            continue
        ran += 1
        assert row["status"] == "ok" and row["passed"] is True
        # the direct run: the same modified description and samples, straight into run_validation
        sidecar = write_case_description(case.description, [Change(k, p, v, rel) for _, k, p, v, rel in case.changes],
                                         tmp_path / f"direct{case.index}")
        assert load_description(sidecar).links["platform"].inertial.mass_kg == pytest.approx(case.changes[0][3] * own_mass, rel=1e-15)
        task = family_samples(case.motion, case.start, case.axes, case.samples)
        run = run_validation(sidecar, task, show_progress=False)
        F_a, F_c = run.candidate.forces.F_a, run.candidate.forces.F_c
        # same code on the same inputs in another process: only BLAS threading may reorder a sum
        # (~1e-16 relative), which the Newton stopping rule (1e-12 m) can pass on to ~1e-12 of a
        # force; 1e-9 still fails any real difference (a 1 % mass change moves F_a by ~1e-3)
        for k, name in enumerate(("L1_P", "L2_P", "L3_P")):
            assert row[f"peak |F_a{k + 1}| {name} [N]"] == pytest.approx(np.max(np.abs(F_a[:, k])), rel=1e-9)
            assert row[f"rms F_a{k + 1} {name} [N]"] == pytest.approx(np.sqrt(np.mean(F_a[:, k] ** 2)), rel=1e-9)
        for k, (name, unit) in enumerate((("Mc", "N m"), ("Fs2", "N"), ("Fn", "N"))):
            assert row[f"peak |F_c{k + 1}| {name} [{unit}]"] == pytest.approx(np.max(np.abs(F_c[:, k])), rel=1e-9)
        wrench = run.candidate.reactions.wrench_K
        assert row["peak reaction force [N]"] == pytest.approx(np.linalg.norm(wrench[:, :, :3], axis=2).max(), rel=1e-9)
        assert row["peak reaction moment [N m]"] == pytest.approx(np.linalg.norm(wrench[:, :, 3:], axis=2).max(), rel=1e-9)
        # residuals are round-off (~1e-11 of peak): equal to within their own size
        assert row["worst residual [-]"] < 1e-8
        assert row["duration [s]"] == pytest.approx(task.time_s[-1], rel=1e-15)
    assert ran == 4
    # the heavier platform needs more force somewhere: the parameter reached the solvers
    light = [r for r in rows if r["status"] == "ok" and r["platform_mass_scale"] == 1.0]
    heavy = [r for r in rows if r["status"] == "ok" and r["platform_mass_scale"] == 1.3]
    assert max(r["peak |F_a2| L2_P [N]"] for r in heavy) > 1.1 * max(r["peak |F_a2| L2_P [N]"] for r in light)


def test_edits_go_to_a_copy_and_a_moved_pivot_reassembles(tmp_path):
    before = {p: p.read_bytes() for p in SIDECAR.parent.iterdir() if p.is_file()}
    original = load_description(SIDECAR)
    changes = [Change("urdf", "link[name=platform].inertial.mass", 1.25, relative=True),
               Change("urdf", "link[name=platform].inertial.inertia.izz", 0.9),
               Change("urdf", "joint[name=L1_U1].origin.xyz[1]", -0.6),
               Change("sidecar", "gravity_m_s2[2]", 9.0)]
    copy = write_case_description(SIDECAR, changes, tmp_path)
    assert copy.parent.parent == tmp_path
    edited = load_description(copy)  # check_home: the re-assembled home closes every loop
    assert edited.links["platform"].inertial.mass_kg == pytest.approx(1.25 * original.links["platform"].inertial.mass_kg, rel=1e-15)
    assert edited.links["platform"].inertial.inertia_com_kg_m2[2, 2] == 0.9
    assert edited.joints["L1_U1"].origin[1, 3] == -0.6
    assert list(edited.gravity_m_s2) == [0.0, 0.0, 9.0]
    # the re-assembled home against the closed form (pkm_dyn/mechanisms/trimule.py): the platform
    # pose from the passive limb's R1, R2, P4, then each limb's length |B_i A_i| with B_1 moved to
    # y = -0.6 m; the assembly closes to 1e-12 m, so 1e-9 m is loose yet far below the 45 mm move
    home = edited.home
    R = trimule.rot_x(home["R1"]) @ trimule.rot_y(home["R2"])
    A = home["P4"] * R[:, 2]
    B = {1: np.array([0.0, -0.6, 0.0]), 2: trimule.B_POINTS_M[2], 3: trimule.B_POINTS_M[3]}
    for i in (1, 2, 3):
        assert home[f"L{i}_P"] == pytest.approx(np.linalg.norm(A + R @ trimule.A_OFFSETS_M[i] - B[i]), abs=1e-9)
    assert home["L1_P"] != pytest.approx(original.home["L1_P"], abs=1e-3)  # the pivot did move
    assert {p: p.read_bytes() for p in SIDECAR.parent.iterdir() if p.is_file()} == before


def test_families_respect_their_limits_and_start_at_the_grid_point():
    move = Motion("move", "cycloidal", speed_m_s=0.5, acceleration_m_s2=5.0, displacement_m=(0.06, 0.0, 0.08))
    # hand: L = 0.1 m; speed binds: T = L * 2 / 0.5 = 0.4 s (acceleration would allow sqrt(0.1 * 2 pi / 5) = 0.354 s)
    assert duration_s(move) == pytest.approx(0.4, rel=1e-15)
    task = family_samples(move, (0.1, -0.1, 0.7), (0, 1), 4001)
    assert task.position[0] == pytest.approx([0.1, -0.1, 0.7]) and task.position[-1] == pytest.approx([0.16, -0.1, 0.78])
    speed = np.linalg.norm(task.velocity, axis=1)
    assert speed.max() == pytest.approx(0.5, rel=1e-6)  # sampled max of a smooth peak: 1e-6 at 4001 samples
    circle = Motion("circle", "quintic", speed_m_s=2.0, acceleration_m_s2=1.0, radius_m=0.05)
    # hand: L = 0.1 pi m; acceleration binds: T = sqrt(L * (10 / sqrt 3) / 1) = 1.3469 s
    assert duration_s(circle) == pytest.approx(math.sqrt(0.1 * math.pi * 10.0 / math.sqrt(3.0)), rel=1e-15)
    task = family_samples(circle, (0.0, 0.2, 0.7), (0, 1), 4001)
    assert task.position[0] == pytest.approx([0.05, 0.2, 0.7], abs=1e-15)
    assert np.linalg.norm(task.velocity[[0, -1]]) == 0.0
    assert np.linalg.norm(task.position[:, :2] - [0.0, 0.2], axis=1) == pytest.approx(0.05, rel=1e-12)
    # velocity and acceleration are the derivatives of position (central differences, O(h^2) ~ 1e-7 m/s)
    h = task.time_s[1] - task.time_s[0]
    dv = (task.position[2:] - task.position[:-2]) / (2 * h)
    da = (task.velocity[2:] - task.velocity[:-2]) / (2 * h)
    assert np.max(np.abs(dv - task.velocity[1:-1])) < 1e-5
    assert np.max(np.abs(da - task.acceleration[1:-1])) < 1e-4
    tangential = np.einsum("ij,ij->i", task.acceleration, task.velocity) / np.maximum(np.linalg.norm(task.velocity, axis=1), 1e-300)
    assert np.abs(tangential).max() == pytest.approx(1.0, rel=1e-5)
    # the limit laws of pkm_dyn/trajectory/laws.py: the binding limit is reached, none is passed
    # (sampled maxima of piecewise-polynomial profiles: 1e-3 at 4001 samples)
    for law, jerk in (("trapezoidal", None), ("s_curve", 40.0)):
        motion = Motion("move", law, speed_m_s=0.5, acceleration_m_s2=2.0, displacement_m=(0.3, 0.0, 0.0), jerk_m_s3=jerk)
        task = family_samples(motion, (0.0, 0.0, 0.7), (0, 1), 4001)
        assert task.position[-1] == pytest.approx([0.3, 0.0, 0.7], abs=1e-12)
        assert np.abs(task.velocity[:, 0]).max() == pytest.approx(0.5, rel=1e-3)
        assert np.abs(task.acceleration[:, 0]).max() <= 2.0 * (1 + 1e-9)
        if jerk is not None:  # the s_curve's jerk phases run at the limit (acceleration piecewise linear)
            da = np.diff(task.acceleration[:, 0]) / np.diff(task.time_s)
            assert np.abs(da).max() == pytest.approx(jerk, rel=1e-6)


BAD_STUDIES = {
    "unknown key": ("samples: 21\nextra: 1\n", "extra: unknown key"),
    "unknown motion key": ("motion_extra", "trajectories.motion.speed: unknown key"),
    "law": ("law_bad", "trajectories.motion.law: 'linear' is not one of"),
    "s_curve without jerk": ("s_curve", "trajectories.motion: 'jerk_m_s3' is a required property"),
    "trapezoidal with jerk": ("trap_jerk", "trajectories.motion.jerk_m_s3: a trapezoidal law has no jerk limit"),
    "circle without radius": ("no_radius", "trajectories.motion: 'radius_m' is a required property"),
    "zero count": ("zero_count", "trajectories.grid.ranges[0].count: 0 is less than the minimum of 1"),
    "neither urdf nor sidecar": ("no_kind", "parameters[0]: give exactly one of 'urdf'"),
    "missing link": ("bad_link", "parameters[0].urdf: URDF path 'link[name=nope].inertial.mass': no <link name='nope'>"),
    "missing sidecar key": ("bad_key", "parameters[0].sidecar: sidecar path 'gravity_m_s2[5]': no list entry [5] there"),
    "center size": ("center", "trajectories.grid.center: 2 values for the 3 task coordinates"),
    "yaml": ("yaml", "malformed YAML at line"),
    "duplicate key": ("duplicate", "line 4"),
}


def _bad_text(kind: str) -> str:
    text = SMALL_STUDY
    if kind.startswith("samples:"):
        return text.replace("samples: 21\n", kind)
    edits = {
        "motion_extra": ("acceleration_m_s2: 5.0}", "acceleration_m_s2: 5.0, speed: 1}"),
        "law_bad": ("law: cycloidal", "law: linear"),
        "s_curve": ("law: cycloidal", "law: s_curve"),
        "trap_jerk": ("law: cycloidal", "law: trapezoidal, jerk_m_s3: 10"),
        "no_radius": ("radius_m: 0.05, ", ""),
        "zero_count": ("stop: 3.0, count: 2", "stop: 3.0, count: 0"),
        "no_kind": ('    urdf: "link[name=platform].inertial.mass"\n', ""),
        "bad_link": ("link[name=platform]", "link[name=nope]"),
        "bad_key": ('urdf: "link[name=platform].inertial.mass"', 'sidecar: "gravity_m_s2[5]"'),
        "center": ("center: [0.0, -0.145, 0.75]", "center: [0.0, -0.145]"),
        "yaml": ("axes: [0, 1]", "axes: [0, 1"),
        "duplicate": ("samples: 21\n", "samples: 21\nsamples: 31\n"),
    }
    old, new = edits[kind]
    assert old in text
    return text.replace(old, new)


@pytest.mark.parametrize("case", sorted(BAD_STUDIES))
def test_bad_study_files_give_one_line(tmp_path, capsys, case):
    edit, expected = BAD_STUDIES[case]
    path = _write(tmp_path, _bad_text(edit))
    with pytest.raises(StudyError) as info:
        study_cases(load_study(path))
    assert expected in str(info.value), str(info.value)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"pkm-dyn: error: {path}: ") and expected in err
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_parquet_table_equals_the_csv(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from pkm_dyn.sweep.table import write_table

    columns = ["case", "status", "passed", "peak |F_a1| L1_P [N]", "error"]
    rows = [{"case": 0, "status": "ok", "passed": True, "peak |F_a1| L1_P [N]": 812.25, "error": ""},
            {"case": 1, "status": "failed", "passed": "", "peak |F_a1| L1_P [N]": math.nan, "error": "WorkspaceError: x"}]
    paths = write_table(rows, columns, tmp_path)
    assert [p.name for p in paths] == ["sweep.csv", "sweep.parquet"]
    table = pq.read_table(tmp_path / "sweep.parquet").to_pydict()
    assert list(table) == columns
    assert table == {"case": [0, 1], "status": ["ok", "failed"], "passed": [True, None],
                     "peak |F_a1| L1_P [N]": [812.25, None], "error": [None, "WorkspaceError: x"]}
    csv_rows = read_table(tmp_path / "sweep.csv")
    assert csv_rows[0]["peak |F_a1| L1_P [N]"] == 812.25 and csv_rows[1]["error"] == "WorkspaceError: x"


def test_sweep_on_an_existing_cluster(tmp_path, capsys):
    from dask.distributed import LocalCluster

    # two start points: the first in the workspace, the second far outside it
    text = SMALL_STUDY.replace("""parameters:
  - name: platform_mass_scale
    urdf: "link[name=platform].inertial.mass"
    scale: [1.0, 1.3]
""", "").replace("{start: -0.3, stop: 0.0, count: 2}", "{start: 0.0, stop: 0.0, count: 1}")
    path = _write(tmp_path, text)
    # an earlier sweep's folder at --out, with a sensitivity figure this study will not draw
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "run.json").write_text('{"tool": "pkm-dyn", "kind": "sweep"}\n')
    (tmp_path / "out" / "sensitivity.png").write_bytes(b"an earlier study's")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler", cluster.scheduler_address,
                     "--quiet"]) == 0
        assert len(cluster.scheduler.workers) == 1  # the sweep left the cluster as it found it
    out = capsys.readouterr()
    assert "small: 2 cases on 1 Dask worker(s)" in out.out and "sweep:" not in out.err  # --quiet: no progress
    rows = read_table(tmp_path / "out" / "sweep.csv")
    assert [r["status"] for r in rows] == ["ok", "failed"]
    # no parameter varied: no sensitivity plot, and the earlier one went with its folder
    assert not (tmp_path / "out" / "sensitivity.png").exists()
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert record["kind"] == "sweep" and record["cases"] == 2 and record["study"] == "small"
    assert sorted(p.name for p in tmp_path.iterdir() if ".pkm-dyn-" in p.name) == []  # no temporary folder left


def test_sweep_refuses_a_folder_that_is_not_a_report_before_any_case(tmp_path, capsys, monkeypatch):
    from pkm_dyn.sweep import driver

    out = tmp_path / "results"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    ran = []
    monkeypatch.setattr(driver, "run_local", lambda *a, **k: ran.append(1))
    assert main(["sweep", str(_write(tmp_path, SMALL_STUDY)), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--out: {out} holds files that are not a pkm-dyn report" in err, err
    assert ran == [] and [p.name for p in out.iterdir()] == ["notes.txt"]


def test_shipped_studies_load_by_name():
    from pkm_dyn.sweep.driver import find_study, shipped_studies

    assert set(shipped_studies()) == {"trimule_workspace", "sweep_benchmark"}
    study = load_study(find_study("trimule_workspace"))
    cases = study_cases(study)
    assert len(cases) == 3 * 9 * 9
    # the grid is centred on the paper's Eq. (11) circle of the shipped TriMule, at its height
    assert list(study.grid.center) == load_description("trimule").trajectory["center"]
    assert {c.changes[0][2] for c in cases} == {"joint[name=L1_U1].origin.xyz[1]"}
    with pytest.raises(PkmDynError, match="no such study file, nor a shipped study"):
        find_study("no_such_study")
