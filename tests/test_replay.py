"""Forward replay: the TriMule's computed F_a drive it along the plan within RK4's error bound,
and 1 % more force drives it far off; the CLI's report and errors."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.cli import main
from pkm_dyn.harness.replay import BOUND_SAFETY, rk4_bound, run_replay

from .conftest import TRIMULE_SPEC

#: h = 8 ms: 250 RK4 steps over the 2 s circle (the inverse dynamics on 1001 samples, h/4 apart).
STEP_S = 8e-3


@pytest.fixture(scope="module")
def nominal():
    return run_replay(TRIMULE_SPEC, step_s=STEP_S, show_progress=False)


def test_trimule_replays_within_the_rk4_bound(nominal) -> None:
    """Bound: BOUND_SAFETY * t * max|x^(5)| * h^4 / 120, RK4's global error (local error
    h^5 |x^(5)| / 120, t / h steps) with a safety factor for integrating joints, not task
    coordinates; 6.9e-6 m at the end here, the drift is ~1e-7 m."""
    r = nominal.reference
    assert nominal.passed and not r.flags and not r.warnings
    assert nominal.bound_m == pytest.approx(BOUND_SAFETY * 2.0 * nominal.fifth_derivative * STEP_S**4 / 120.0)
    bound_t = rk4_bound(r.time_s, nominal.fifth_derivative, STEP_S)
    assert np.all(r.task_drift_m <= bound_t + 1e-12)
    assert r.max_task_drift_m < nominal.bound_m
    # fourth order: halving the step divides the drift by ~16 (2^3.5 = 11 leaves room for the
    # higher-order terms at this step)
    assert r.observed_order > 3.5
    # Baumgarte keeps the closures at the integration error's size, far below a micrometre
    assert np.max(r.closure_drift) < 1e-6


def test_one_percent_more_force_drives_it_far_off(nominal) -> None:
    perturbed = run_replay(TRIMULE_SPEC, step_s=STEP_S, perturbation=0.01, show_progress=False)
    r = perturbed.reference
    assert not perturbed.passed
    assert r.max_task_drift_m > 1e4 * nominal.bound_m  # 0.58 m against 6.9e-6 m
    assert any("exceeds the RK4 bound" in w for w in r.warnings)
    assert any("halving the step" in f for f in r.flags)  # the drift does not shrink with h
    assert r.observed_order < 1.0


def test_cli_replay_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("mujoco")
    status = main(["replay", str(TRIMULE_SPEC), "--out", str(tmp_path), "--step", "0.02", "--quiet", "--engines", "mujoco"])
    printed = capsys.readouterr().out
    assert status == 0 and "observed order" in printed
    doc = json.loads((tmp_path / "replay.json").read_text())
    assert doc["step_s"] == pytest.approx(0.02) and [e["engine"] for e in doc["engines"]] == ["pinocchio", "mujoco"]
    pin_doc, mj_doc = doc["engines"]
    assert not pin_doc["flagged"] and pin_doc["max_task_drift_m"] < doc["task_drift_bound_m"]
    # MuJoCo's soft closures yield by about a millimetre (solref's 0.02 s time constant), far
    # beyond the exact closures' drift; reported with its observed order
    assert mj_doc["max_task_drift_m"] > 1e-4 and mj_doc["max_task_drift_m"] > 1e2 * pin_doc["max_task_drift_m"]
    assert np.isfinite(mj_doc["observed_order"])
    assert "solref" in mj_doc["note"]
    assert (tmp_path / "replay.png").read_bytes()[:4] == b"\x89PNG"
    header = (tmp_path / "replay.csv").read_text().splitlines()[0]
    assert header == "time [s],pinocchio task drift [m],pinocchio closure drift [m or rad],mujoco task drift [m],mujoco closure drift [m or rad]"


@pytest.mark.parametrize("args, message", [(["--step", "0"], "--step"), (["--step", "nan"], "--step"),
                                           (["--step", "5"], "fewer than 2 steps"), (["--perturb", "nan"], "--perturb"),
                                           (["--engines", "bullet"], "unknown engine")])
def test_cli_replay_bad_options_are_one_line(args: list[str], message: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["replay", str(TRIMULE_SPEC), "--out", str(tmp_path), "--quiet", *args])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and message in err


def test_baumgarte_closes_an_open_start() -> None:
    """The stated stabilisation acts: started 1e-6 rad off a closed pose (the closures open by
    ~1e-6 m) and held by the static forces, the closure error decays like (1 + w t) exp(-w t)
    (w = 20 rad/s: 5e-4 of it after 0.5 s); without it the gap would stay."""
    from pkm_dyn import pinocchio_model
    from pkm_dyn.description import load_description
    from pkm_dyn.pinocchio_model.replay import BAUMGARTE_OMEGA, replay
    from pkm_dyn.trajectory import description_samples

    description = load_description(TRIMULE_SPEC)
    clm = pinocchio_model.build_closed_loop_model(description)
    static = pinocchio_model.solve(clm, description_samples(description, samples=2))
    q0 = static.q[0].copy()
    q0[clm.model.idx_qs[clm.joint_ids["L1_U2"]]] += 1e-6
    time_s = np.linspace(0.0, 0.5, 251)  # h = 4 ms
    run = replay(clm, q0, np.zeros(clm.nv), time_s, np.repeat(static.F_a[:1], time_s.size, axis=0))
    assert run.closure_error[0] > 1e-7
    t_end = run.time_s[-1]
    decay = (1.0 + BAUMGARTE_OMEGA * t_end) * np.exp(-BAUMGARTE_OMEGA * t_end)
    assert decay < 1e-2 and run.closure_error[-1] < 3.0 * decay * run.closure_error[0]


def test_joints_that_move_no_mass_replay() -> None:
    """The Exechon's L1_R and L2_R turn massless links (M singular: constraintDynamics would
    return NaN); with the replay's armature floor it replays at fourth order."""
    run = run_replay(Path(TRIMULE_SPEC).parent.parent / "exechon" / "exechon.yaml", step_s=0.02, show_progress=False)
    assert run.passed and run.reference.observed_order > 3.0


def test_loaded_trimule_replays_under_its_process_wrench() -> None:
    """The drilling TriMule: payload in the model, the 1 kN process wrench applied at every RK4
    stage; without the wrench the forces would not reproduce the motion (flagged)."""
    spec = Path(TRIMULE_SPEC).parent / "trimule_loaded.yaml"
    run = run_replay(spec, step_s=0.02, show_progress=False)
    assert run.passed and run.reference.observed_order > 3.0


def test_replay_report_is_a_pkm_dyn_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Published whole with its run.json marker (a second run replaces it); a folder of other
    files is refused in one line and left alone."""
    out = tmp_path / "replay"
    for _ in range(2):
        assert main(["replay", str(TRIMULE_SPEC), "--out", str(out), "--step", "0.05", "--quiet"]) == 0
    marker = json.loads((out / "run.json").read_text())
    assert marker["tool"] == "pkm-dyn" and marker["kind"] == "replay"
    assert sorted(p.name for p in out.iterdir()) == ["replay.csv", "replay.json", "replay.png", "run.json"]
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main(["replay", str(TRIMULE_SPEC), "--out", str(foreign), "--step", "0.05", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "refusing to replace it" in err
    assert [p.name for p in foreign.iterdir()] == ["notes.txt"]
