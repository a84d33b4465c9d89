"""Benchmark: wall time per sample of each solver and of the whole ``validate`` run.

Run ``python validation/benchmark.py`` from the repository root, or ``python -m
pkm_dyn.validation_suite.benchmark`` in an installed copy. Prints figures; asserts nothing (speed
is measured here, not in timed tests).
"""
from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repository importable
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pkm_dyn import pinocchio_model, screw  # noqa: E402
from pkm_dyn.description import load_description  # noqa: E402
from pkm_dyn.trajectory import description_samples  # noqa: E402
from pkm_dyn.harness.harness import default_spec, run_validation  # noqa: E402
from pkm_dyn.harness.report import write_report  # noqa: E402


def _best_of(repeat: int, function) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", nargs="?", default=None, help="description (default: the TriMule)")
    parser.add_argument("--samples", type=int, nargs="+", default=[100, 1000, 10000])
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs (1 for 10,000 samples)")
    parser.add_argument("--sweep", choices=("yes", "no", "only"), default="yes",
                        help="also time the sweep on 1 and 2 Dask workers (needs the sweep extra); 'only': just that")
    args = parser.parse_args(None if argv is None else list(argv))
    if args.sweep == "only":
        _sweep_benchmark()
        return 0
    spec = args.spec or default_spec("exact")
    description = load_description(spec)
    print(f"{description.name}; best of {args.repeat} (one run from 10,000 samples on)")
    header = f"{'samples':>8} {'pinocchio [ms/sample]':>22} {'screw [ms/sample]':>18} {'pin/screw':>10} {'validate [s]':>13} {'validate [ms/sample]':>21}"
    print(header)
    print("-" * len(header))
    for count in args.samples:
        task = description_samples(description, samples=count)
        repeat = 1 if count >= 10000 else args.repeat
        t_pin = _best_of(repeat, lambda: pinocchio_model.solve(description, task))
        t_screw = _best_of(repeat, lambda: screw.solve(description, task))

        def whole() -> None:
            run = run_validation(spec, samples=count, show_progress=False)
            with tempfile.TemporaryDirectory() as folder:
                write_report(run, Path(folder))

        t_all = _best_of(repeat, whole)
        print(f"{count:8d} {1e3 * t_pin / count:22.3f} {1e3 * t_screw / count:18.3f} {t_pin / t_screw:10.2f} "
              f"{t_all:13.2f} {1e3 * t_all / count:21.3f}", flush=True)
    if args.sweep == "yes":
        _sweep_benchmark()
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
