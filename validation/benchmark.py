"""Benchmark: wall time per sample of each solver and of the whole ``validate`` run.

Run ``python validation/benchmark.py`` from the repository root, or ``python -m
pkm_dyn.validation_suite.benchmark`` in an installed copy. Prints figures; asserts nothing (speed
is measured here, not in timed tests). Four parts, all in one run:

1. the TriMule (or the description given) at each ``--samples``: each solver's microseconds a
   sample and the whole ``validate`` (loading, both solvers, the comparison and the report
   folder written to a temporary directory, its figures shared with ``--jobs`` processes as
   ``pkm-dyn validate`` shares them), best of ``--repeat``;
2. the share of each stage of that whole ``validate`` at the largest sample count: setup
   (descriptions, models, home checks), each solver's positions, kinematics and dynamics, the
   comparison, and the report (files: JSON, CSV, NPZ, markdown; figures: the wall time they add
   after the files, the workers' share drawn meanwhile; stopping the workers);
3. every shipped description at ``--each-samples``: each solver's microseconds a sample, and the
   ratio to a minimal Python loop of ``pin.rnea`` over the same states (the Pinocchio model's q,
   v, a): the floor a Python user of Pinocchio hits with one call a sample;
4. the sweep's speed-up on 1 and 2 Dask workers (``--sweep``; needs the sweep extra).
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

# Only light modules here. A figure worker is a spawned process, which imports this script again
# as its main module: what the script imports at the top the worker imports too (Pinocchio and
# scipy would be 0.3-0.4 s more of the other core's time than the worker of `pkm-dyn validate`
# takes, and slow the solvers being timed). The solvers and the harness are imported where used.
from pkm_dyn.errors import OptionError, PkmDynError  # noqa: E402
from pkm_dyn.harness.figure_workers import FigureWorkers, check_processes  # noqa: E402

#: The solvers' stages, as both report them (``stage_seconds`` of ``screw.solve`` and
#: ``pinocchio_model.solve``).
STAGES = ("positions", "kinematics", "dynamics")


def _cpu_name() -> str:
    """The processor's name as Linux gives it (``/proc/cpuinfo``), else as Python does: the
    figures below are only comparable on like machines."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown processor"


def _best_of(repeat: int, function: Callable[[], object]) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def _whole_validate(spec, count: int, processes: int) -> dict[str, float]:
    """One whole ``validate`` (as ``pkm-dyn validate`` runs it, without printing, its figures
    shared with ``processes`` processes): its stages [s]; ``total`` is the wall time."""
    from pkm_dyn.harness.harness import prepare_validation

    stages: dict[str, float] = {}
    begin = start = time.perf_counter()
    workers = FigureWorkers(processes)  # started where the CLI starts them: before the inputs are read
    stages["starting workers"] = time.perf_counter() - start
    try:
        start = time.perf_counter()
        setup = prepare_validation(spec, samples=count)
        stages["setup"] = time.perf_counter() - start
        _solve_and_report(setup, stages, workers)
    finally:
        start = time.perf_counter()
        workers.close()
        stages["stopping workers"] = time.perf_counter() - start
    total = time.perf_counter() - begin
    stages["other"] = total - sum(stages.values())  # the temporary report folder, this function's own steps
    stages["total"] = total
    return stages


def _solve_and_report(setup, stages: dict[str, float], workers: FigureWorkers) -> None:
    """The solve, the comparison and the report of :func:`_whole_validate`, their stages into ``stages`` [s]."""
    from pkm_dyn.harness.harness import solve_validation
    from pkm_dyn.harness.report import write_report

    start = time.perf_counter()
    run = solve_validation(setup, show_progress=False)
    solve = time.perf_counter() - start
    solved = 0.0
    for solver in ("pinocchio", "screw"):
        for stage in STAGES:
            stages[f"{solver} {stage}"] = run.timings_s.get(f"{solver}_{stage}_s", 0.0)
        solved += run.timings_s[f"{solver}_s"]
        # progress bars, result records, finite checks: inside the solver's call, outside its stages
        stages[f"{solver} other"] = run.timings_s[f"{solver}_s"] - sum(stages[f"{solver} {s}"] for s in STAGES)
    stages["comparison"] = solve - solved
    report: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as folder:
        write_report(run, Path(folder) / "report", stage_seconds=report, workers=workers)
    stages["report files"] = report["report_files"]
    stages["report figures"] = report["report_figures"]


def _trimule_table(spec, counts: Sequence[int], repeat: int, processes: int) -> dict[str, float]:
    from pkm_dyn import pinocchio_model, screw
    from pkm_dyn.description import load_description
    from pkm_dyn.trajectory import description_samples

    description = load_description(spec)
    print(f"{description.name}; best of {repeat}; the report's figures on {processes} process(es)")
    header = (f"{'samples':>8} {'pinocchio [us/sample]':>22} {'screw [us/sample]':>18} {'pin/screw':>10} "
              f"{'validate [s]':>13} {'validate [us/sample]':>21}")
    print(header)
    print("-" * len(header))
    stages: dict[str, float] = {}
    for count in counts:
        task = description_samples(description, samples=count)
        runs = repeat
        closed_loop = pinocchio_model.build_closed_loop_model(description)
        screw_model = screw.compile_description(description)
        t_pin = _best_of(runs, lambda: pinocchio_model.solve(closed_loop, task))
        t_screw = _best_of(runs, lambda: screw.solve(description, task, model=screw_model))
        best = None
        for _ in range(runs):
            measured = _whole_validate(spec, count, processes)
            if best is None or measured["total"] < best["total"]:
                best = measured
        stages = best
        print(f"{count:8d} {1e6 * t_pin / count:22.1f} {1e6 * t_screw / count:18.1f} {t_pin / t_screw:10.2f} "
              f"{best['total']:13.2f} {1e6 * best['total'] / count:21.1f}", flush=True)
    return stages


def _stage_table(stages: dict[str, float], count: int) -> None:
    total = stages["total"]
    print(f"\nstages of the whole validate at {count} samples (the best run above):")
    print(f"{'stage':24s} {'[s]':>8} {'share':>7} {'[us/sample]':>12}")
    for name, seconds in stages.items():
        if name != "total":
            print(f"{name:24s} {seconds:8.3f} {100 * seconds / total:6.1f}% {1e6 * seconds / count:12.1f}")
    print(f"{'total':24s} {total:8.3f} {100.0:6.1f}% {1e6 * total / count:12.1f}")


def _each_description(count: int, repeat: int) -> None:
    from pkm_dyn import pinocchio_model, screw
    from pkm_dyn.description import load_description
    from pkm_dyn.description.catalog import shipped_descriptions
    from pkm_dyn.pinocchio_model.floor import rnea_loop_seconds
    from pkm_dyn.trajectory import description_samples

    print(f"\nevery shipped description at {count} samples (best of {repeat}); rnea loop: one pin.rnea a sample "
          "over the Pinocchio model's q, v, a")
    names = sorted(shipped_descriptions().items())
    width = max(len("description"), *(len(name) for name, _ in names))
    header = (f"{'description':{width}s} {'f':>2} {'screw [us]':>11} {'pinocchio [us]':>15} {'rnea loop [us]':>15} "
              f"{'pin/rnea':>9} {'screw/rnea':>11}  screw stages (pos/kin/dyn)  pinocchio stages")
    print(header)
    print("-" * len(header))
    for name, entry in names:
        description = load_description(entry.sidecar)
        task = description_samples(description, samples=count)
        closed_loop = pinocchio_model.build_closed_loop_model(description)
        screw_model = screw.compile_description(description)
        screw_stages: dict[str, float] = {}
        pin_stages: dict[str, float] = {}
        t_screw = _best_of(repeat, lambda: screw.solve(description, task, model=screw_model))
        t_pin = _best_of(repeat, lambda: pinocchio_model.solve(closed_loop, task))
        screw.solve(description, task, model=screw_model, stage_seconds=screw_stages)
        result = pinocchio_model.solve(closed_loop, task, stage_seconds=pin_stages)
        t_rnea = min(rnea_loop_seconds(closed_loop, result.q, result.v, result.a) for _ in range(repeat))

        def shares(stages: dict[str, float]) -> str:
            total = sum(stages.get(s, 0.0) for s in STAGES)
            return "/".join(f"{100 * stages.get(s, 0.0) / total:.0f}" for s in STAGES) + " %"

        us = 1e6 / task.count
        print(f"{name:{width}s} {len(description.actuated_joints):2d} {us * t_screw:11.1f} {us * t_pin:15.1f} "
              f"{us * t_rnea:15.2f} {t_pin / t_rnea:9.1f} {t_screw / t_rnea:11.1f}  {shares(screw_stages):26s} "
              f"{shares(pin_stages)}", flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", nargs="?", default=None, help="description of parts 1-2 (default: the TriMule)")
    parser.add_argument("--samples", type=int, nargs="+", default=[1000, 10000])
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    parser.add_argument("--jobs", type=int, default=None,
                        help="processes for the report's figures, as pkm-dyn validate --jobs (default: its default)")
    parser.add_argument("--each-samples", type=int, default=2000,
                        help="samples of every shipped description in part 3 (0: skip it)")
    parser.add_argument("--sweep", choices=("yes", "no", "only"), default="yes",
                        help="also time the sweep on 1 and 2 Dask workers (needs the sweep extra); 'only': just that")
    args = parser.parse_args(None if argv is None else list(argv))
    try:
        # the figures' inputs checked before anything is timed: one line for a bad one
        if args.repeat < 1:
            raise OptionError("--repeat", f"expects a whole number of runs from 1, got {args.repeat}")
        if args.each_samples < 0 or args.each_samples == 1:
            raise OptionError("--each-samples", f"expects 0 (skip part 3) or at least 2 samples, got {args.each_samples}")
        bad = [n for n in args.samples if n < 2]
        if bad:
            raise OptionError("--samples", f"expects sample counts of at least 2, got {bad[0]}")
        if args.sweep == "only":
            _sweep_benchmark()
            return 0
        from pkm_dyn.harness.harness import default_spec

        processes = check_processes(args.jobs)
        print(f"machine: {_cpu_name()}, {os.cpu_count()} cores; Python {platform.python_version()}")
        spec = args.spec or default_spec("exact")
        stages = _trimule_table(spec, args.samples, args.repeat, processes)
        _stage_table(stages, args.samples[-1])
        if args.each_samples > 0:
            _each_description(args.each_samples, args.repeat)
        if args.sweep == "yes":
            _sweep_benchmark()
    except PkmDynError as err:
        print(f"benchmark: error: {err}", file=sys.stderr)
        return 2
    return 0


def _sweep_benchmark() -> None:
    try:
        from pkm_dyn.sweep.benchmark import print_sweep_benchmark
    except ImportError as err:
        print(f"\nsweep: not timed ({err.name} missing: pip install 'pkm-dyn[sweep]')")
        return
    print_sweep_benchmark((1, 2))


if __name__ == "__main__":
    raise SystemExit(main())
