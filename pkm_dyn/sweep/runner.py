"""Run a study's cases on Dask (``dask.distributed``) and collect one row per case.

By default a local cluster of worker *processes* (``LocalCluster(n_workers=N,
threads_per_worker=1, processes=True)``): each case is pure Python and numpy holding the GIL, so
threads would not run two at once. ``scheduler`` connects to a running cluster instead
(``dask scheduler`` / ``dask worker ADDRESS`` on other machines); its workers need pkm-dyn
installed and the description's files at the same path. Dask pins its workers' BLAS/OpenMP pools
to one thread (its ``distributed.nanny.pre-spawn-environ`` default), so N workers use N cores.

Only this module and :mod:`pkm_dyn.sweep.benchmark` import dask.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Iterator, TextIO

from pkm_dyn.errors import PkmDynError

from .case import run_case
from .study import Case


@dataclass(frozen=True)
class SweepRun:
    """The rows of every case (in case order), the wall time of the cases [s] and the workers used."""

    rows: tuple[dict[str, Any], ...]
    wall_s: float
    workers: int


class CaseProgress:
    """``sweep: done/total cases (k not run), t s`` on stderr: at most once a second on a terminal,
    in 10 % steps otherwise, and always at the end."""

    def __init__(self, total: int, stream: TextIO | None = None, enabled: bool = True) -> None:
        self.total, self.enabled = total, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()
        self.last_shown, self.last_step = -1.0, -1

    def __call__(self, done: int, failed: int) -> None:
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        step = int(10 * done / max(self.total, 1))
        tty = self.stream.isatty()
        if done < self.total and ((tty and elapsed - self.last_shown < 1.0) or (not tty and step == self.last_step)):
            return
        self.last_shown, self.last_step = elapsed, step
        end = "\n" if (done >= self.total or not tty) else ""
        prefix = "\r" if tty else ""
        self.stream.write(f"{prefix}sweep: {done}/{self.total} cases ({failed} not run), {elapsed:.1f} s{end}")
        self.stream.flush()


@contextmanager
def dask_client(workers: int = 2, scheduler: str | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: on a new local cluster of ``workers`` processes, or on the
    running cluster at ``scheduler`` (``tcp://host:8786``)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as err:
        raise PkmDynError("pkm-dyn sweep needs dask.distributed: pip install 'pkm-dyn[sweep]'") from err
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            raise PkmDynError(f"--scheduler {scheduler}: cannot connect to a Dask scheduler there ({err})") from err
        try:
            yield client
        finally:
            client.close()
        return
    if workers < 1:
        raise PkmDynError(f"--workers {workers}: need at least one worker")
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            yield client


def worker_count(client: Any) -> int:
    return len(client.scheduler_info().get("workers", {}))


def run_cases(cases: Sequence[Case], client: Any, on_case: Callable[[int, int], None] | None = None) -> SweepRun:
    """Every case on ``client``'s workers; ``on_case(done, not_run)`` after each. A worker's own
    bug (an exception :func:`run_case` does not record) stops the sweep and is raised."""
    from dask.distributed import as_completed

    start = time.perf_counter()
    futures = client.map(run_case, list(cases), pure=False)
    rows: dict[int, dict[str, Any]] = {}
    failed = 0
    try:
        for future in as_completed(futures):
            row = future.result()
            rows[row["case"]] = row
            failed += row["status"] != "ok"
            if on_case is not None:
                on_case(len(rows), failed)
    finally:
        client.cancel([f for f in futures if not f.done()])
    wall = time.perf_counter() - start
    return SweepRun(rows=tuple(rows[c.index] for c in cases), wall_s=wall, workers=worker_count(client))


def run_local(cases: Sequence[Case], workers: int = 2, scheduler: str | None = None,
              show_progress: bool = True) -> SweepRun:
    """:func:`run_cases` on a fresh local cluster (or ``scheduler``), with progress on stderr."""
    with dask_client(workers, scheduler) as client:
        return run_cases(cases, client, CaseProgress(len(cases), enabled=show_progress))
