"""The sweep's wall time and speed-up on 1 and 2 Dask workers, for the fixed study
``validation/studies/sweep_benchmark.yaml`` (``python validation/benchmark.py`` calls
:func:`print_sweep_benchmark`). Prints figures; asserts nothing.

Each worker count gets a fresh local cluster whose workers first run one case each (imports and
first-call costs, not part of a sweep's steady state); then the whole study is timed from
submission to the last row. A serial loop of :func:`pkm_dyn.sweep.case.run_case` in this process
is the baseline without Dask. Speed-up = wall time on 1 worker / wall time on N workers.
"""
from __future__ import annotations

import os
import time
from collections.abc import Sequence

from .case import run_case
from .driver import find_study
from .runner import dask_client, run_cases
from .study import load_study, study_cases

BENCHMARK_STUDY = "sweep_benchmark"


def _load_average() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "unknown"


def sweep_benchmark(worker_counts: Sequence[int] = (1, 2), study: str = BENCHMARK_STUDY) -> dict[str, float]:
    """Wall times [s]: ``serial`` (no Dask) and ``workers=N`` for each N; ``case serial`` and
    ``case workers=N``: the mean time of one case as measured inside the process that ran it
    (equal on 1 and 2 workers when the two cores are free; larger when something else takes one)."""
    cases = study_cases(load_study(find_study(study)))
    times: dict[str, float] = {}
    run_case(cases[0])  # warm this process up as the workers are
    start = time.perf_counter()
    rows = [run_case(case) for case in cases]
    times["serial"] = time.perf_counter() - start
    times["case serial"] = sum(r["case wall time [s]"] for r in rows) / len(rows)
    for n in worker_counts:
        with dask_client(workers=n) as client:
            client.wait_for_workers(n)
            # one case on each worker first (imports, first calls); not timed
            warm = [client.submit(run_case, cases[k % len(cases)], pure=False, workers=[w])
                    for k, w in enumerate(client.scheduler_info()["workers"])]
            client.gather(warm)
            run = run_cases(cases, client)
            times[f"workers={n}"] = run.wall_s
            times[f"case workers={n}"] = sum(r["case wall time [s]"] for r in run.rows) / len(run.rows)
    return times


def print_sweep_benchmark(worker_counts: Sequence[int] = (1, 2)) -> dict[str, float]:
    cases = study_cases(load_study(find_study(BENCHMARK_STUDY)))
    print(f"\nsweep: study {BENCHMARK_STUDY} ({len(cases)} cases, {cases[0].samples} samples each) on {os.cpu_count()} "
          f"cores; load average before: {_load_average()}")
    times = sweep_benchmark(worker_counts)
    base = times[f"workers={worker_counts[0]}"]
    header = f"{'run':>12} {'wall [s]':>9} {'cases/s':>8} {'one case [s]':>13} {'speed-up vs 1 worker':>21}"
    print(header)
    print("-" * len(header))
    print(f"{'serial':>12} {times['serial']:9.2f} {len(cases) / times['serial']:8.2f} {times['case serial']:13.3f} "
          f"{'(no Dask)':>21}")
    for n in worker_counts:
        t = times[f"workers={n}"]
        print(f"{f'{n} worker(s)':>12} {t:9.2f} {len(cases) / t:8.2f} {times[f'case workers={n}']:13.3f} {base / t:21.2f}",
              flush=True)
    print(f"load average after: {_load_average()}")
    return times
