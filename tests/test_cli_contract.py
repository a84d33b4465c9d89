"""The CLI's contract on bad input, through ``pkm_dyn.cli.main``: every error is one line naming
the file and the element or option at fault, exit 2 (130 for Ctrl-C), no traceback, and nothing
solved or created when the input is bad."""
from __future__ import annotations

import errno
import os
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn import pinocchio_model, screw
from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.errors import DescriptionError, NonFiniteError, OptionError, WorkspaceError
from pkm_dyn.harness import limits
from pkm_dyn.harness.report import strict_json
from pkm_dyn.pinocchio_model.diagnosis import check_home
from pkm_dyn.trajectory import description_samples

from .conftest import TRIMULE_SPEC, edit


def one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pkm-dyn: "), err
    assert "Traceback" not in err, err
    return err


@pytest.fixture
def no_solver(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Replace both solvers by recorders: a test using it proves nothing was solved."""
    calls: list[str] = []

    def record(name: str):
        def solver(*args, **kwargs):
            calls.append(name)
            raise AssertionError(f"the {name} solver ran")
        return solver

    monkeypatch.setattr(pinocchio_model, "solve", record("pinocchio"))
    monkeypatch.setattr(screw, "solve", record("screw"))
    return calls


@pytest.mark.parametrize("option, value, fragment", [
    ("--samples", "-5", "--samples: need at least 2 samples"),
    ("--samples", "1", "--samples: need at least 2 samples"),
    ("--samples", "1000000000", "--samples: 1,000,000,000 samples exceed the bound"),
    ("--duration", "0", "--duration: 0 s is outside [0.001, 1e+06] s"),
    ("--duration", "1e-200", "--duration: 1e-200 s is outside"),
    ("--duration", "-2", "--duration: -2 s is outside"),
    ("--duration", "1e9", "--duration: 1e+09 s is outside"),
    ("--duration", "nan", "--duration: must be a finite number of seconds"),
    ("--duration", "inf", "--duration: must be a finite number of seconds"),
])
def test_option_bounds_blame_the_option(option: str, value: str, fragment: str, tmp_path: Path, no_solver: list[str],
                                        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "new" / "report"
    assert main(["validate", str(TRIMULE_SPEC), option, value, "--out", str(out), "--quiet"]) == 2
    assert fragment in one_line_error(capsys)
    assert no_solver == [] and list(tmp_path.iterdir()) == []  # nothing solved, nothing created


# the loader refuses some values itself (NaN, fewer than 2 samples) and names them its way
# ("trajectory: 'duration_s' ..."); the harness's bounds name the key path
def test_a_malformed_option_is_one_line(tmp_path: Path, no_solver: list[str],
                                        capsys: pytest.CaptureFixture[str]) -> None:
    # argparse's own refusals (exit 2 by SystemExit, as --help and --version exit 0) in one line
    with pytest.raises(SystemExit) as done:
        main(["validate", str(TRIMULE_SPEC), "--samples", "many", "--out", str(tmp_path / "out")])
    assert done.value.code == 2
    assert "pkm-dyn validate: argument --samples: invalid int value: 'many'" in one_line_error(capsys)
    assert no_solver == [] and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("old, new, fragment", [
    # the schema's bounds (pkm_dyn/description/sidecar.schema.json, the same as limits.py's) first
    ("duration_s: 2.0", "duration_s: 1.0e-200", r"trajectory\.duration_s \(line \d+\): 1e-200 is outside the range \[0.001, 1e\+06\] \[s\]"),
    ("duration_s: 2.0", "duration_s: .nan", r"trajectory(\.|: ')duration_s"),
    ("samples: 1001", "samples: 1", r"trajectory(\.|: )samples"),
    ("samples: 1001", "samples: 1000000000", r"trajectory\.samples \(line \d+\): 1000000000 is outside the range \[2, 1e\+07\]"),
    # within the schema's cap, the memory bound of limits.py (500 GB of memory would hold these)
    ("samples: 1001", "samples: 9999999", r"trajectory\.samples: 9,999,999 samples exceed"),
])
def test_sidecar_values_blame_their_key_path(old: str, new: str, fragment: str, trimule_copy: Path, tmp_path: Path,
                                             no_solver: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    edit(trimule_copy / "trimule.yaml", old, new)
    out = tmp_path / "out"
    assert main(["validate", str(trimule_copy / "trimule.yaml"), "--out", str(out), "--quiet"]) == 2
    err = one_line_error(capsys)
    assert f"{trimule_copy / 'trimule.yaml'}: " in err and re.search(fragment, err), err
    assert "--duration" not in err and "--samples" not in err
    assert no_solver == [] and not out.exists()


def test_sample_bound_follows_the_memory() -> None:
    # 25 kB a sample for the TriMule (10 bodies, 4 limbs); half of 1 GB holds 20,000 of them
    per = limits.bytes_per_sample(10, 4)
    assert per == 25_000
    largest = int(limits.MEMORY_FRACTION * 1e9 // per)
    assert limits.check_samples(largest, bodies=10, limbs=4, option="--samples", memory_bytes=10**9) == largest
    with pytest.raises(OptionError, match=r"--samples: 20,001 samples exceed the bound of 20,000 \(about 25 kB"):
        limits.check_samples(largest + 1, bodies=10, limbs=4, option="--samples", memory_bytes=10**9)
    # the fixed cap holds on any machine
    with pytest.raises(OptionError, match="fixed cap 10,000,000"):
        limits.check_samples(limits.MAX_SAMPLES + 1, bodies=10, limbs=4, option="--samples", memory_bytes=10**15)
    with pytest.raises(DescriptionError, match=r"^s\.yaml: trajectory\.samples: must be a whole number"):
        limits.check_samples(2.5, bodies=1, limbs=1, sidecar="s.yaml")


def test_duration_bounds_are_inclusive() -> None:
    assert limits.check_duration(1e-3, option="--duration") == 1e-3
    assert limits.check_duration(1e6, option="--duration") == 1e6
    for bad in (0.999e-3, 1.001e6, True, "2"):
        with pytest.raises(OptionError, match="^--duration: "):
            limits.check_duration(bad, option="--duration")


def test_the_shortest_duration_still_solves(tmp_path: Path) -> None:
    # the lower bound is representable: the TriMule circle in 1 ms (accelerations ~2e7 m/s^2)
    # still agrees to round-off (the Pinocchio residual floors scale with the motion)
    assert main(["validate", str(TRIMULE_SPEC), "--duration", "1e-3", "--samples", "21", "--out",
                 str(tmp_path / "out"), "--quiet"]) == 0


def _overflowing_copy(folder: Path) -> Path:
    edit(folder / "trimule.urdf", '<mass value="80.077"/>', '<mass value="1e300"/>')
    edit(folder / "trimule.yaml", "gravity_m_s2: [0.0, 0.0, 9.81]", "gravity_m_s2: [0.0, 0.0, 1.0e+308]")
    return folder / "trimule.yaml"


def test_overflow_is_one_line_and_no_report(trimule_copy: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # a platform of 1e300 kg under 1e308 m/s^2 weighs more than a double holds: the run must stop
    # with one line naming the file (the loader may refuse the values first, the solvers must if
    # it does not), and write no report with an inf in it
    spec = _overflowing_copy(trimule_copy)
    out = tmp_path / "out"
    assert main(["validate", str(spec), "--samples", "11", "--out", str(out), "--quiet"]) == 2
    err = one_line_error(capsys)
    assert str(trimule_copy) in err, err
    assert not out.exists()


@pytest.fixture(scope="module")
def trimule() -> object:
    return load_description(TRIMULE_SPEC)


def test_screw_solver_names_the_body_that_overflows(trimule) -> None:
    # built past the loader: the solver itself must catch the overflow
    heavy = replace(trimule, gravity_m_s2=np.array([0.0, 0.0, 1e308]))
    samples = description_samples(trimule, samples=5)
    with pytest.raises(NonFiniteError) as info:
        screw.solve(heavy, samples)
    err = info.value
    assert err.sample == 0 and err.time_s == 0.0 and err.source == trimule.sidecar_path
    assert str(err).startswith(f"{trimule.sidecar_path}: sample 0 (t = 0 s): body '") and "not finite" in str(err)


def test_pinocchio_solver_stops_on_overflow(trimule) -> None:
    heavy = replace(trimule, gravity_m_s2=np.array([0.0, 0.0, 1e308]))
    samples = description_samples(trimule, samples=5)
    with pytest.raises(NonFiniteError) as info:
        pinocchio_model.solve(heavy, samples)
    err = info.value
    assert err.sample == 0 and err.source == trimule.sidecar_path
    assert str(err).startswith(f"{trimule.sidecar_path}: sample 0 (t = 0 s): the inverse dynamics") and "not finite" in str(err)


def test_task_samples_must_be_finite(trimule) -> None:
    # TaskSamples refuses non-finite arrays when built; the solvers check again (a defence for
    # samples built around it), tested here by swapping an array in after construction
    samples = description_samples(trimule, samples=5)
    bad = replace(samples)
    object.__setattr__(bad, "acceleration", np.where(np.arange(5)[:, None] == 3, np.inf, samples.acceleration))
    for solve in (screw.solve, pinocchio_model.solve):
        with pytest.raises(NonFiniteError, match=r"trimule.yaml: sample 3 \(t = 1.5 s\): the task acceleration is not finite"):
            solve(trimule, bad)


def test_reports_are_strict_json(tmp_path: Path) -> None:
    with pytest.raises(Exception, match="residuals.json: the report holds a value that is not finite"):
        strict_json({"peak": float("inf")}, tmp_path / "residuals.json")
    assert strict_json({"peak": 1.0}, tmp_path / "x.json") == '{\n  "peak": 1.0\n}\n'


def test_workspace_errors_name_the_file_and_the_time(trimule_copy: Path, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    # a 1.5 m circle takes A past the strokes of the limbs: both solvers say where and when
    spec = trimule_copy / "trimule.yaml"
    edit(spec, "radius_m: 0.45", "radius_m: 1.5")
    assert main(["validate", str(spec), "--out", str(tmp_path / "out"), "--samples", "51", "--quiet"]) == 2
    err = one_line_error(capsys)
    assert err.startswith(f"pkm-dyn: error: {spec}: sample ") and " s): " in err, err
    description = load_description(spec)
    samples = description_samples(description, samples=51)
    for solve in (screw.solve, pinocchio_model.solve):
        with pytest.raises(WorkspaceError) as info:
            solve(description, samples)
        assert info.value.source == str(spec) and str(info.value).startswith(f"{spec}: sample {info.value.sample} (t = ")
        assert info.value.time_s == pytest.approx(samples.time_s[info.value.sample])


def test_dependent_task_coordinates_are_the_first_message(trimule_copy: Path, tmp_path: Path, no_solver: list[str],
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    # z_A measured along x: two task coordinates are the same; this used to be reported as
    # "Newton did not converge ... the trajectory leaves the workspace" at sample 0
    spec = trimule_copy / "trimule.yaml"
    edit(spec, "{name: z_A, frame: A, axis: [0.0, 0.0, 1.0]}", "{name: z_A, frame: A, axis: [1.0, 0.0, 0.0]}")
    assert main(["validate", str(spec), "--out", str(tmp_path / "out"), "--samples", "11", "--quiet"]) == 2
    err = one_line_error(capsys)
    assert f"{spec}: " in err and "task coordinates ['x_A', 'y_A', 'z_A'] are dependent" in err, err
    assert "Newton" not in err and "workspace" not in err and "sample" not in err
    assert no_solver == []


def test_pinocchio_home_diagnosis_finds_dependent_task_coordinates(trimule_copy: Path) -> None:
    spec = trimule_copy / "trimule.yaml"
    edit(spec, "{name: z_A, frame: A, axis: [0.0, 0.0, 1.0]}", "{name: z_A, frame: A, axis: [1.0, 0.0, 0.0]}")
    clm = pinocchio_model.build_closed_loop_model(load_description(spec))
    with pytest.raises(DescriptionError, match=r"task coordinates \['x_A', 'y_A', 'z_A'\] are dependent .* K = \[J; J_t\]"):
        check_home(clm)


def test_pinocchio_home_diagnosis_finds_dependent_virtual_joints(trimule_copy: Path) -> None:
    # Fn made a copy of Fs2 (a prismatic along s2): limb 4's six joints span five motions
    spec = trimule_copy / "trimule.yaml"
    edit(spec, "{name: Fn, type: prismatic, link: sleeve, axis: [1.0, 0.0, 0.0],",
         "{name: Fn, type: prismatic, link: rotary_frame, axis: [0.0, 0.0, 1.0],")
    clm = pinocchio_model.build_closed_loop_model(load_description(spec))
    with pytest.raises(DescriptionError, match=r"trimule.yaml: the joints of limb 'limb4' are dependent at the home"):
        check_home(clm)


def test_pinocchio_home_diagnosis_passes_the_shipped_descriptions() -> None:
    conditions = check_home(pinocchio_model.build_closed_loop_model(load_description(TRIMULE_SPEC)))
    # measured 1.0-16.4 at the TriMule's home: far inside the 1e8 bound
    assert set(conditions) == {"limb limb1", "limb limb2", "limb limb3", "limb limb4", "K", "[S J^T]"}
    assert all(1.0 <= c < 1e3 for c in conditions.values())


def test_ctrl_c_exits_130_in_one_line(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pinocchio_model, "solve", interrupted)
    out = tmp_path / "out"
    assert main(["validate", str(TRIMULE_SPEC), "--samples", "11", "--out", str(out), "--quiet"]) == 130
    assert "interrupted" in one_line_error(capsys)
    assert not out.exists()


def test_an_unexpected_os_error_names_the_path(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    def broken(*args, **kwargs):
        raise OSError(errno.EIO, "Input/output error", "/dev/broken-disk/file")

    monkeypatch.setattr(pinocchio_model, "solve", broken)
    assert main(["validate", str(TRIMULE_SPEC), "--samples", "11", "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert "pkm-dyn: error: /dev/broken-disk/file: Input/output error" in one_line_error(capsys)


@pytest.mark.parametrize("out", ["/proc/pkm-dyn-test/report", "/proc/self/pkm-dyn-report", "/sys/pkm-dyn-report"])
def test_an_out_in_a_pseudo_file_system_fails_before_solving(out: str, no_solver: list[str],
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(TRIMULE_SPEC), "--samples", "11", "--out", out, "--quiet"]) == 2
    err = one_line_error(capsys)
    assert f"--out: {out}: cannot create a report there" in err, err
    assert no_solver == []


def test_a_read_only_parent_fails_before_solving(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, no_solver: list[str],
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    parent = tmp_path / "read_only"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        if os.access(parent, os.W_OK):  # root writes anywhere: refuse the way a read-only mount would
            import tempfile

            def read_only(*args, **kwargs):
                raise PermissionError(errno.EROFS, "Read-only file system")

            monkeypatch.setattr(tempfile, "mkdtemp", read_only)
        assert main(["validate", str(TRIMULE_SPEC), "--samples", "11", "--out", str(parent / "out"), "--quiet"]) == 2
        err = one_line_error(capsys)
        assert f"--out: {parent / 'out'}: cannot create a report there" in err, err
        assert no_solver == [] and list(parent.iterdir()) == []
    finally:
        parent.chmod(0o755)


def test_screw_solver_checks_the_forces_themselves(trimule) -> None:
    # an armature of 1e308 kg overflows F_a alone (no body wrench does): the check of F catches it
    heavy = replace(trimule, armature={"L1_P": 1e308})
    samples = description_samples(trimule, samples=5)
    with pytest.raises(NonFiniteError, match=r"trimule.yaml: sample \d \(t = .* s\): the generalized forces F"):
        screw.solve(heavy, samples)
