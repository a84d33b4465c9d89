"""Report figures drawn in worker processes (pkm_dyn/harness/figure_workers.py): the same files
byte for byte as drawn here, with this process's matplotlib settings; a worker that fails, is
killed or is not ready only leaves its figure to this process; Ctrl-C and ``close`` leave no
worker behind; ``--jobs`` is checked."""
from __future__ import annotations

import multiprocessing
import os
import signal
import time
from pathlib import Path

import matplotlib
import pytest

from pkm_dyn.cli import main
from pkm_dyn.errors import OptionError
from pkm_dyn.harness import figure_workers
from pkm_dyn.harness.figure_workers import FigureJob, FigureWorkers, check_processes, render
from pkm_dyn.harness.harness import run_validation
from pkm_dyn.harness.report import figure_jobs, run_record, write_report
from pkm_dyn.harness.suite import load_suite, run_suite

from .conftest import TRIMULE_SPEC

#: generous: a worker's start-up (imports, font list) takes 1-3 s on the 2-core CI machine
READY_TIMEOUT_S = 120.0


@pytest.fixture(scope="module")
def small_run():
    return run_validation("trimule", samples=21, show_progress=False)


def ready_workers(processes: int = 2) -> FigureWorkers:
    workers = FigureWorkers(processes)
    deadline = time.monotonic() + READY_TIMEOUT_S
    while workers.ready() < processes - 1:
        assert time.monotonic() < deadline, "the figure workers did not start"
        time.sleep(0.05)
    return workers


def _files(folder: Path) -> dict[str, bytes]:
    # the NPZ records are zip archives stamped with the time of writing: the rest, byte for byte
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.suffix != ".npz"}


def test_figures_from_a_worker_are_the_same_files(small_run, tmp_path: Path) -> None:
    record = run_record(small_run)
    write_report(small_run, tmp_path / "here", record)
    with ready_workers() as workers:
        write_report(small_run, tmp_path / "there", record, workers=workers)
        drawn = list(workers.drawn_by_workers)
    assert drawn, "no figure was drawn by the worker: the test would prove nothing"
    here, there = _files(tmp_path / "here"), _files(tmp_path / "there")
    assert sorted(here) == sorted(there) and {f"{stem}.png" for stem in drawn} <= set(there)
    for name in here:
        assert here[name] == there[name], name
    assert sorted(p.name for p in (tmp_path / "here").iterdir()) == sorted(p.name for p in (tmp_path / "there").iterdir())


def test_a_worker_draws_with_this_process_settings(small_run, tmp_path: Path) -> None:
    job = next(j for j in figure_jobs(small_run, ("png",)) if j.stem == "residuals")
    settings = {"lines.linewidth": 4.0, "axes.facecolor": "#e0e0f0", "font.size": 7.0}
    (tmp_path / "default").mkdir()
    render(job, small_run, tmp_path / "default", ("png",), 60.0)
    (tmp_path / "here").mkdir()
    (tmp_path / "there").mkdir()
    with matplotlib.rc_context(settings):
        render(job, small_run, tmp_path / "here", ("png",), 60.0)
        # two jobs: the heavier one goes to the worker while this process draws the other
        light = FigureJob("light", job.plot, job.options, weight=0.5)
        with ready_workers() as workers:
            workers.render_all([light, job], small_run, tmp_path / "there", ("png",), 60.0)
            assert workers.drawn_by_workers == ["residuals"]
    here = (tmp_path / "here" / "residuals.png").read_bytes()
    assert here != (tmp_path / "default" / "residuals.png").read_bytes()  # the settings show in the file
    assert (tmp_path / "there" / "residuals.png").read_bytes() == here


def _fails_outside(run, parent_pid: int):
    """A figure that can only be drawn in the process ``parent_pid``."""
    if os.getpid() != parent_pid:
        raise RuntimeError("drawn in a worker")
    from pkm_dyn.harness.plots import plot_reaction_residuals

    return plot_reaction_residuals(run)


def _always_fails(run):
    raise ValueError("this figure cannot be drawn")


def test_a_figure_a_worker_fails_is_drawn_here(small_run, tmp_path: Path) -> None:
    jobs = [FigureJob("light", _fails_outside, {"parent_pid": os.getpid()}, 0.5),
            FigureJob("heavy", _fails_outside, {"parent_pid": os.getpid()}, 9.0)]
    with ready_workers() as workers:
        paths = workers.render_all(jobs, small_run, tmp_path, ("png",), 40.0)
        assert workers.drawn_by_workers == []
    assert set(paths) == {"light.png", "heavy.png"} and (tmp_path / "heavy.png").stat().st_size > 0


def test_a_real_failure_raises_here_as_without_workers(small_run, tmp_path: Path) -> None:
    jobs = [FigureJob("light", _fails_outside, {"parent_pid": os.getpid()}, 0.5),
            FigureJob("heavy", _always_fails, {}, 9.0)]
    with ready_workers() as workers:
        with pytest.raises(ValueError, match="this figure cannot be drawn"):
            workers.render_all(jobs, small_run, tmp_path, ("png",), 40.0)


def test_a_killed_worker_leaves_its_figures_here(small_run, tmp_path: Path) -> None:
    jobs = figure_jobs(small_run, ("png",))
    with ready_workers() as workers:
        processes = list(workers._pool._processes.values())
        assert processes
        for process in processes:
            os.kill(process.pid, signal.SIGKILL)
            process.join()
        paths = workers.render_all(jobs, small_run, tmp_path, ("png",), 40.0)
        assert workers.drawn_by_workers == []
    assert set(paths) == {f"{j.stem}.png" for j in jobs}
    assert all((tmp_path / name).stat().st_size > 0 for name in paths)


def _busy(marker: Path, seconds: float) -> None:
    marker.write_text("started")
    time.sleep(seconds)


def test_workers_ignore_ctrl_c_and_close_stops_them(small_run, tmp_path: Path) -> None:
    workers = ready_workers()
    processes = list(workers._pool._processes.values())
    # the terminal sends Ctrl-C to the whole process group: only this process handles it
    assert workers._pool.submit(signal.getsignal, signal.SIGINT).result() == signal.SIG_IGN
    busy = tmp_path / "busy"
    workers._pool.submit(_busy, busy, 60.0)  # a worker busy with a long figure is not waited for
    deadline = time.monotonic() + READY_TIMEOUT_S
    while not busy.exists():
        assert time.monotonic() < deadline, "the worker did not start its job"
        time.sleep(0.05)
    start = time.monotonic()
    workers.close()
    # 20 s: terminating and reaping a process takes well under a second; waiting for the busy
    # worker instead would take the full 60 s
    assert time.monotonic() - start < 20.0
    assert processes and not any(p.is_alive() for p in processes)
    assert workers.ready() == 0
    workers.close()  # twice is harmless


def test_ctrl_c_here_stops_the_workers(small_run, tmp_path: Path) -> None:
    def interrupted(run):
        raise KeyboardInterrupt

    jobs = [FigureJob("here", interrupted, {}, 0.5)] + figure_jobs(small_run, ("png",))
    workers = ready_workers()
    processes = list(workers._pool._processes.values())
    with pytest.raises(KeyboardInterrupt):
        workers.render_all(jobs, small_run, tmp_path, ("png",), 40.0)
    # stopped before the interrupt went on: none of them can write into the folder any more
    assert not any(p.is_alive() for p in processes)


def test_no_worker_draws_before_it_is_ready(small_run, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with FigureWorkers(2) as workers:
        monkeypatch.setattr(workers, "ready", lambda: 0)  # a worker still importing
        paths = workers.render_all(figure_jobs(small_run, ("png",)), small_run, tmp_path, ("png",), 40.0)
        assert workers.drawn_by_workers == [] and len(paths) == 3


def test_one_process_starts_no_worker(small_run, tmp_path: Path) -> None:
    with FigureWorkers(1) as workers:
        assert workers._pool is None and workers.ready() == 0
        workers.render_all(figure_jobs(small_run, ("png",)), small_run, tmp_path, ("png",), 40.0)
        assert workers.drawn_by_workers == []


def test_the_default_is_one_worker_on_a_multi_core_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(figure_workers.os, "cpu_count", lambda: 8)
    assert check_processes(None) == 2
    monkeypatch.setattr(figure_workers.os, "cpu_count", lambda: 1)
    assert check_processes(None) == 1
    monkeypatch.setattr(figure_workers.os, "cpu_count", lambda: None)  # unknown: no worker
    assert check_processes(None) == 1


@pytest.mark.parametrize("value", [0, -1, 65, True, 2.0, "2"])
def test_a_bad_process_count_names_the_option(value) -> None:
    with pytest.raises(OptionError, match=r"^--jobs: expects a whole number of processes from 1"):
        check_processes(value)


@pytest.mark.parametrize("value, fragment", [("0", "--jobs: expects a whole number of processes from 1"),
                                             ("65", "--jobs: expects a whole number"),
                                             ("two", "argument --jobs: invalid int value: 'two'")])
def test_cli_jobs_is_checked_before_solving(value: str, fragment: str, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "report"
    argv = ["validate", str(TRIMULE_SPEC), "--samples", "5", "--out", str(out), "--jobs", value, "--quiet"]
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's own type check exits (the CLI's usage errors)
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err, err
    assert not out.exists()


@pytest.mark.parametrize("argv, fragment", [(["no_such_description"], "no_such_description: "),
                                            (["--samples", "1"], "--samples: "),
                                            (["--format", "gif"], "--format: unknown format")])
def test_cli_workers_start_first_and_a_bad_input_stops_them(argv: list[str], fragment: str, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str],
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """``pkm-dyn validate`` starts its figure workers before it reads the inputs (their imports
    then overlap its own); a bad input still gets its one line and exit 2, with no worker left
    running, no warning and no report folder."""
    made: list[FigureWorkers] = []

    class Recorded(FigureWorkers):
        def __init__(self, processes: int | None = None) -> None:
            super().__init__(processes)
            made.append(self)

    monkeypatch.setattr(figure_workers, "FigureWorkers", Recorded)
    out = tmp_path / "report"
    spec = [] if argv[0].startswith("no_such") else [str(TRIMULE_SPEC)]
    assert main(["validate", *spec, *argv, "--out", str(out), "--jobs", "2", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pkm-dyn: error: ") and fragment in err, err
    assert len(made) == 1 and made[0].workers == 1  # started before the inputs were read
    assert made[0]._pool is None and multiprocessing.active_children() == []  # and stopped
    assert not out.exists()


def test_cli_reports_are_the_same_with_one_or_two_processes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for jobs in ("1", "2"):
        assert main(["validate", str(TRIMULE_SPEC), "--samples", "9", "--out", str(tmp_path / jobs), "--jobs", jobs,
                     "--quiet"]) == 0
    capsys.readouterr()
    one, two = _files(tmp_path / "1"), _files(tmp_path / "2")
    assert sorted(one) == sorted(two)
    for name in one:
        if name != "run.json":  # the command line, date and timings differ
            assert one[name] == two[name], name


def test_a_suite_shares_its_workers_across_the_cases(tmp_path: Path) -> None:
    suite = tmp_path / "suite.yaml"
    suite.write_text("cases:\n"
                     "  - {description: trimule, level: exact, samples: 9, threshold: 1.0e-8}\n"
                     "  - {description: three_rps, level: exact, samples: 9, threshold: 1.0e-8}\n")
    cases = load_suite(suite)
    run_suite(cases, out_dir=tmp_path / "here")
    with ready_workers() as workers:
        run_suite(cases, out_dir=tmp_path / "there", workers=workers)
        drawn = list(workers.drawn_by_workers)
    assert len(drawn) >= len(cases), "the worker did not draw a figure of every case"
    for case in ("trimule", "three_rps"):
        here, there = _files(tmp_path / "here" / case), _files(tmp_path / "there" / case)
        assert sorted(here) == sorted(there) and here, case
        for name in here:
            if name != "run.json":  # its date and timings differ
                assert here[name] == there[name], (case, name)


@pytest.mark.parametrize("value", ["0", "65"])
def test_cli_suite_jobs_is_checked_before_solving(value: str, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "reports"
    assert main(["suite", "--out", str(out), "--jobs", value, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--jobs: expects a whole number of processes from 1" in err, err
    assert not out.exists()


def test_a_platform_without_worker_processes_draws_here(small_run, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    def no_semaphores(*args, **kwargs):
        raise ImportError("This platform lacks a functioning sem_open implementation")

    monkeypatch.setattr(figure_workers, "ProcessPoolExecutor", no_semaphores)
    with FigureWorkers(2) as workers:
        assert workers._pool is None and "sem_open" in workers.start_error
        paths = workers.render_all(figure_jobs(small_run, ("png",)), small_run, tmp_path, ("png",), 40.0)
        assert workers.drawn_by_workers == [] and len(paths) == 3
    # the command line says so in one warning line, and the report is written all the same
    out = tmp_path / "report"
    assert main(["validate", str(TRIMULE_SPEC), "--samples", "9", "--out", str(out), "--jobs", "2", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pkm-dyn: warning: --jobs 2: no worker process could be started")
    assert (out / "forces.png").is_file() and (out / "residuals.png").is_file()


def test_no_more_workers_than_cores_or_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    started = []

    class Recorder:  # stands in for the process pool: records how many workers it was asked for
        def __init__(self, max_workers, **kwargs):
            started.append(max_workers)

        def submit(self, function, *args):
            return None

        def shutdown(self, **kwargs):
            pass

    monkeypatch.setattr(figure_workers, "ProcessPoolExecutor", Recorder)
    for cores, processes, expected in [(2, 8, 1), (1, 2, 1), (4, 3, 2), (64, 64, figure_workers.MAX_WORKERS)]:
        monkeypatch.setattr(figure_workers.os, "cpu_count", lambda: cores)
        workers = FigureWorkers(processes)
        assert workers.workers == expected == started[-1] == len(workers._warm), (cores, processes)
        workers.close()


def _slow_outside(run, parent_pid: int):
    """A figure that never finishes in a worker (a stuck one), at once here."""
    if os.getpid() != parent_pid:
        time.sleep(600.0)
    from pkm_dyn.harness.plots import plot_reaction_residuals

    return plot_reaction_residuals(run)


def test_a_stuck_worker_is_stopped_and_its_figure_drawn_here(small_run, tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(figure_workers, "REMOTE_TIMEOUT_S", 2.0)
    jobs = [FigureJob("light", _fails_outside, {"parent_pid": os.getpid()}, 0.5),
            FigureJob("heavy", _slow_outside, {"parent_pid": os.getpid()}, 9.0)]
    workers = ready_workers()
    processes = list(workers._pool._processes.values())
    start = time.monotonic()
    paths = workers.render_all(jobs, small_run, tmp_path, ("png",), 40.0)
    # 60 s: the 2 s wait, stopping the worker and two small figures; waiting for it would take 600 s
    assert time.monotonic() - start < 60.0
    assert workers.drawn_by_workers == [] and workers._pool is None  # stopped: it cannot write here later
    assert not any(p.is_alive() for p in processes)
    assert set(paths) == {"light.png", "heavy.png"} and (tmp_path / "heavy.png").stat().st_size > 0
