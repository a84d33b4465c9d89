"""Trajectories from data through the harness: ``pkm-dyn validate --trajectory FILE`` (a CSV of a
quintic move, a YAML waypoints file), the option errors, the coarse-sampling warning on stderr and
in the report, and the kept CSV description against the analytic moves that wrote its file."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from pkm_dyn import pinocchio_model
from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.harness.harness import run_validation
from pkm_dyn.mechanisms import trimule
from pkm_dyn.trajectory import TaskSamples, description_trajectory, sample, waypoint_samples

from .conftest import TRIMULE_DIR, TRIMULE_SPEC

HOME_A_M = [0.0, 0.305, 0.75]  # the sidecar's home: the circle's start


def write_positions_csv(path: Path, samples: TaskSamples) -> Path:
    lines = ["time [s],x_A [m],y_A [m],z_A [m]"]
    lines += [",".join(repr(float(v)) for v in (t, *x)) for t, x in zip(samples.time_s, samples.position)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_validate_with_a_csv_of_a_quintic_move(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    move = waypoint_samples([HOME_A_M, [0.2, -0.1, 0.85]], law="quintic", segment_duration_s=1.0, samples=201)
    csv = write_positions_csv(tmp_path / "my.csv", move)
    out = tmp_path / "report"
    assert main(["validate", "trimule", "--trajectory", str(csv), "--out", str(out), "--quiet"]) == 0
    doc = json.loads((out / "residuals.json").read_text())
    assert doc["passed"] and doc["samples"] == 201 and doc["duration_s"] == pytest.approx(1.0)
    # the report states the trajectory actually run: the file, the method, the error estimate
    ran = next(a for a in doc["assumptions"] if a.startswith("trajectory as run:"))
    assert str(csv) in ran and "quintic spline" in ran and "derivative error estimate" in ran
    assert "circle" not in ran
    assert "warning" not in capsys.readouterr().err
    assert main(["validate", "trimule", "--trajectory", str(csv), "--samples", "51", "--out", str(out), "--quiet"]) == 0
    doc = json.loads((out / "residuals.json").read_text())
    assert doc["samples"] == 51 and "resampled" in next(a for a in doc["assumptions"] if a.startswith("trajectory as run:"))


def test_validate_with_a_yaml_waypoints_file(tmp_path: Path) -> None:
    spec = {"type": "waypoints", "points": [HOME_A_M, [0.2, 0.0, 0.8], [-0.1, -0.2, 0.72]], "law": "s_curve",
            "limits": {"velocity": 0.6, "acceleration": 3.0, "jerk": 40.0}, "dwell_s": 0.1, "samples": 151}
    (tmp_path / "moves.yaml").write_text(yaml.safe_dump(spec))
    out = tmp_path / "report"
    assert main(["validate", str(TRIMULE_SPEC), "--trajectory", str(tmp_path / "moves.yaml"), "--out", str(out), "--quiet"]) == 0
    doc = json.loads((out / "residuals.json").read_text())
    assert doc["samples"] == 151
    assert any(a.startswith("trajectory as run: waypoints: 3 points, 2 rest-to-rest moves (s_curve") for a in doc["assumptions"])


def test_duration_with_a_trajectory_file_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    move = waypoint_samples([HOME_A_M, [0.1, 0.2, 0.8]], segment_duration_s=1.0, samples=41)
    csv = write_positions_csv(tmp_path / "my.csv", move)
    assert main(["validate", str(TRIMULE_SPEC), "--trajectory", str(csv), "--duration", "3", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pkm-dyn: error: --duration: cannot change the trajectory of --trajectory") and "\n" not in err
    # the same for a sidecar whose trajectory is a file
    assert main(["validate", "trimule_csv", "--duration", "3", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pkm-dyn: error: --duration: cannot change the file trajectory of ") and "\n" not in err
    (tmp_path / "bad.csv").write_text("t,x_A,y_A,z_A\n0,0,0.305,0.75\n0.1,0,0.305\n")
    assert main(["validate", str(TRIMULE_SPEC), "--trajectory", str(tmp_path / "bad.csv"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"pkm-dyn: error: {tmp_path / 'bad.csv'}: line 3 has 3 values, the header (line 1) has 4 columns"


def test_coarse_sampling_warns_on_stderr_and_in_the_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    circle = description_trajectory(load_description(TRIMULE_SPEC))
    csv = write_positions_csv(tmp_path / "coarse.csv", sample(circle, 21))
    out = tmp_path / "report"
    main(["validate", str(TRIMULE_SPEC), "--trajectory", str(csv), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert "pkm-dyn: warning: " + str(csv) + ": sampling too coarse for the accelerations of x_A" in err
    report = (out / "report.md").read_text()
    assert "- warning: " + str(csv) + ": sampling too coarse for the accelerations of y_A" in report


@pytest.fixture(scope="module")
def csv_run():
    return run_validation(TRIMULE_DIR / f"{trimule.CSV_STEM}.yaml", show_progress=False)


def test_kept_csv_description_validates(csv_run) -> None:
    assert csv_run.passed  # both solvers agree to round-off on the data-driven trajectory
    assert csv_run.samples.count == int(round(trimule.csv_waypoints().duration_s * trimule.CSV_RATE_HZ)) + 1
    assert csv_run.samples.warnings == ()  # 250 Hz is fine enough (the generator's comment)


def test_kept_csv_description_matches_the_analytic_moves(csv_run) -> None:
    """F_a on the CSV (spline derivatives) equals F_a on the analytic quintic moves that wrote it,
    to the spline's derivative error propagated through the dynamics."""
    from_csv = csv_run.samples
    analytic = trimule.csv_waypoints().evaluate(from_csv.time_s)
    np.testing.assert_allclose(from_csv.position, analytic.position, atol=1e-12)  # 12 significant digits in the file
    # every third row (ten solves of all 751 would take ~10 s on a shared machine; the bound below
    # holds sample by sample, so a subset checks it where it is taken)
    rows = np.arange(0, from_csv.count, 3)
    F_csv = csv_run.reference.forces.F_a[rows]
    closed_loop = pinocchio_model.build_closed_loop_model(csv_run.description)

    def F_a(velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        task = TaskSamples(analytic.time_s[rows], analytic.position[rows], velocity[rows], acceleration[rows])
        return pinocchio_model.solve(closed_loop, task).forces.F_a

    F_ref = F_a(analytic.velocity, analytic.acceleration)
    # the reader's per-coordinate error estimates (max over the rows) [m/s, m/s^2]
    parts = from_csv.description.split("upper estimate): ")[1].split("; ")[0].split(", ")
    dv = np.array([float(p.split()[1]) for p in parts])
    da = np.array([float(p.split(" and ")[1].split()[0]) for p in parts])
    # the estimate bounds the derivative errors actually made (printed with 2 digits: 5 % slack)
    assert np.all(np.abs(from_csv.velocity - analytic.velocity).max(0) <= dv * 1.05)
    assert dv.shape == da.shape == (3,)
    assert np.all(np.abs(from_csv.acceleration - analytic.acceleration).max(0) <= da * 1.05)
    # propagate: F_a is affine in the task acceleration, so a unit step of coordinate k gives its
    # sensitivity exactly; it is quadratic in the task velocity, so a central difference gives the
    # velocity sensitivity exactly too
    bound = np.zeros_like(F_ref)
    eps = 1e-3  # m/s
    for k in range(3):
        unit = np.zeros(3)
        unit[k] = 1.0
        bound += np.abs(F_a(analytic.velocity, analytic.acceleration + unit) - F_ref) * da[k]
        bound += np.abs(F_a(analytic.velocity + eps * unit, analytic.acceleration)
                        - F_a(analytic.velocity - eps * unit, analytic.acceleration)) / (2 * eps) * dv[k]
    # slack: the quadratic velocity term's second order (~ moving mass 280 kg x dv^2 ~ 2e-6 N) and the
    # file's 12-digit positions (5e-13 m x stiffness of F_a in x, ~1e4 N/m: 5e-9 N)
    slack = 1e-5
    assert np.all(np.abs(F_csv - F_ref) <= bound + slack)
    # and the bound is tight enough to mean something: under 1 % of the F_a peak
    assert bound.max() < 1e-2 * np.abs(F_ref).max()


def test_readme_trajectory_example_runs() -> None:
    import re

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = readme[readme.index("## Trajectories"):]
    code = re.findall(r"```python\n(.*?)```", section, re.S)[0]
    exec(compile(code, "README.md (Trajectories)", "exec"), {})  # the example asserts its own result
