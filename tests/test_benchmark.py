"""The benchmark script runs end to end on a few samples and prints every part it promises
(validation/benchmark.py: figures are printed, never asserted; this checks the printout's
structure and that the stage split adds up)."""
from __future__ import annotations

from pathlib import Path

import pytest

from pkm_dyn.description.catalog import shipped_descriptions
from pkm_dyn.validation_suite import benchmark


def test_benchmark_prints_every_part(capsys: pytest.CaptureFixture[str]) -> None:
    assert benchmark.main(["--samples", "30", "--repeat", "1", "--each-samples", "30", "--sweep", "no"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    row = next(line for line in lines if line.split()[:1] == ["30"])
    assert len(row.split()) == 6 and all(float(v) > 0.0 for v in row.split()[1:])
    # the stage split of the whole validate: every stage, shares adding up to the total
    start = next(i for i, line in enumerate(lines) if line.startswith("stages of the whole validate"))
    stages = {}
    for line in lines[start + 2:]:
        if not line.strip():
            break
        parts = line.rsplit(None, 3)
        stages[parts[0]] = float(parts[1])
    for name in ("setup", "pinocchio positions", "pinocchio kinematics", "pinocchio dynamics", "screw positions",
                 "screw kinematics", "screw dynamics", "comparison", "report files", "report figures",
                 "starting workers", "stopping workers", "other"):
        assert stages[name] >= 0.0, name
    assert stages["pinocchio positions"] > 0.0 and stages["screw dynamics"] > 0.0 and stages["report figures"] > 0.0
    total = stages.pop("total")
    assert sum(stages.values()) == pytest.approx(total, abs=1e-3 * len(stages))  # printed to 1 ms each
    # every shipped description, with both solvers and the rnea floor
    for name in shipped_descriptions():
        row = next(line for line in lines if line.split()[:1] == [name])
        screw_us, pin_us, rnea_us = (float(v) for v in row.split()[2:5])
        assert screw_us > 0.0 and pin_us > rnea_us > 0.0, name


@pytest.mark.parametrize("argv, fragment", [
    (["--samples", "1"], "--samples: expects sample counts of at least 2, got 1"),
    (["--repeat", "0"], "--repeat: expects a whole number of runs from 1"),
    (["--each-samples", "1"], "--each-samples: expects 0 (skip part 3) or at least 2"),
    (["--jobs", "0"], "--jobs: expects a whole number of processes from 1"),
    (["nosuch", "--samples", "10"], "nosuch: no such file"),
])
def test_bad_benchmark_options_get_one_line(argv: list[str], fragment: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert benchmark.main([*argv, "--sweep", "no"]) == 2  # each fails before anything is timed
    err = capsys.readouterr().err
    assert err.startswith("benchmark: error: ") and err.count("\n") == 1 and fragment in err, err


def test_the_script_as_a_workers_main_module_imports_no_solver() -> None:
    """A spawned figure worker runs the benchmark script again as its main module
    (``__mp_main__``): it must import what the worker of ``pkm-dyn validate`` imports, not
    Pinocchio or scipy, or the benchmark's workers load the other core more than the CLI's and
    the whole ``validate`` it times is slower than the one a user runs."""
    import subprocess
    import sys

    script = Path(benchmark.__file__)
    code = ("import runpy, sys; runpy.run_path(sys.argv[1], run_name='__mp_main__'); "
            "print(sorted(m for m in ('pinocchio', 'scipy', 'matplotlib.pyplot', 'pkm_dyn.screw', 'pkm_dyn.harness.harness') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code, str(script)], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
