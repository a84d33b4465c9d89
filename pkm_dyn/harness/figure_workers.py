"""Report figures rendered in worker processes while this process writes the rest of the report.

A report's figures (:mod:`.plots`) cost most of a run's wall time below some 10^4 samples, and
their cost hardly depends on the sample count: it is matplotlib's layout, ticks and text, about
0.1-0.2 s a panel. They are independent of one another, so :class:`FigureWorkers` renders the
costliest of them in spawned worker processes, started when a run begins so that their imports
(numpy, matplotlib, the plotting modules) overlap the solvers, while this process writes the
tables and renders the others into the same staging folder (:mod:`.report` then publishes the
folder whole, as without workers).

The contract, tested in tests/test_figure_workers.py:

- A figure is the same file, byte for byte, whichever process draws it: a worker draws with this
  process's matplotlib settings (``rcParams``, except the backend; figures are drawn on
  ``matplotlib.figure.Figure``, never through pyplot).
- Workers only ever save time. A worker that is not ready when the figures start (still
  importing), is gone, or fails a figure leaves that figure to this process, which renders it
  itself: a failure raises here, with its own traceback, exactly as without workers. Where no
  worker can be started at all (a sandbox without processes or semaphores),
  :attr:`FigureWorkers.start_error` says why and everything is drawn here.
- Workers are stopped on :meth:`FigureWorkers.close` (a ``with`` block) and never outlive this
  process.

``processes=1`` (``pkm-dyn validate --jobs 1``, the default on a machine with one core) starts
no worker.
"""
from __future__ import annotations

import dataclasses
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeoutError
from pathlib import Path

from pkm_dyn.errors import OptionError

#: Workers a report can keep busy: its figures (at most seven: forces, residuals, reactions,
#: ablation, MuJoCo, two study curves) less the one this process draws meanwhile.
MAX_WORKERS = 6

#: How long [s] this process waits for the workers' figures once its own share is drawn: a
#: figure takes 0.1-2 s, so a worker still busy after this is stuck; it is stopped and its
#: figure drawn here.
REMOTE_TIMEOUT_S = 120.0

#: rcParams a worker keeps its own of: the backend (figures never go through pyplot).
_LOCAL_RC = ("backend", "backend_fallback")


def default_processes() -> int:
    """Processes a report's figures use by default: this one and one worker where the machine
    has two or more cores (more workers buy little: a report has two heavy figures)."""
    return 2 if (os.cpu_count() or 1) >= 2 else 1


def check_processes(value: int | None, option: str = "--jobs") -> int:
    """``--jobs`` checked: an integer from 1 (no worker) to 64; None gives
    :func:`default_processes`. Raises :class:`~pkm_dyn.errors.OptionError` naming ``option``."""
    if value is None:
        return default_processes()
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 64:
        raise OptionError(option, f"expects a whole number of processes from 1 (no worker) to 64, got {value!r}")
    return value


@dataclasses.dataclass(frozen=True)
class FiguresOnly:
    """What a figure reads of a solver's result: its F_a/F_c record (``forces``). A worker gets
    the run with each solver's result cut down to this, not the full records (about 10 kB a
    sample at 10,000 samples)."""

    forces: object


@dataclasses.dataclass(frozen=True)
class FigureJob:
    """One report figure: ``plot(run, **options)`` saved as ``stem.<format>`` (``formats``) at
    ``dpi`` [dots per inch]. ``weight``: its rough cost (panels), for sharing the jobs out."""

    stem: str
    plot: Callable
    options: dict
    weight: float = 1.0


def figure_view(run):
    """``run`` as the figures read it: each solver's result cut down to its forces
    (:class:`FiguresOnly`); everything else as it is."""
    return dataclasses.replace(run, reference=FiguresOnly(run.reference.forces),
                               candidate=FiguresOnly(run.candidate.forces))


def _rc_settings() -> dict:
    import matplotlib

    return {key: value for key, value in matplotlib.rcParams.items() if key not in _LOCAL_RC}


def _quiet_interrupts() -> None:
    """A worker ignores Ctrl-C: the terminal sends it to the whole process group, and this
    process, which handles it, stops the workers (no traceback from each of them)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _warm_up() -> bool:
    """A worker's first job: the imports a figure needs, and matplotlib's font list."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import font_manager

    from . import engines, plots, study_plots  # noqa: F401  (the plotting modules a job may name)

    font_manager.findfont(font_manager.FontProperties(family=matplotlib.rcParams["font.family"]))
    return True


def render(job: FigureJob, run, folder: Path, formats: tuple[str, ...], dpi: float,
           rc: dict | None = None) -> dict[str, Path]:
    """Draw ``job`` for ``run`` and save it into ``folder``; return its files by name. ``rc``:
    the matplotlib settings to draw with (a worker gets its parent's)."""
    import matplotlib

    from .figures import save_figure

    with matplotlib.rc_context(rc or {}):
        return save_figure(job.plot(run, **job.options), folder, job.stem, formats, dpi)


class FigureWorkers:
    """``processes - 1`` worker processes for report figures (module docstring), but no more
    than the machine has cores besides this process's (at least one) or :data:`MAX_WORKERS`:
    more would only compete for the cores. Use as a ``with`` block, started as early as possible
    (their start-up overlaps the solvers)."""

    def __init__(self, processes: int | None = None) -> None:
        self.processes = check_processes(processes, "processes")
        self._pool: ProcessPoolExecutor | None = None
        self._warm: list[Future] = []
        #: the stems of the figures the workers drew (the rest were drawn here)
        self.drawn_by_workers: list[str] = []
        #: why no worker could be started (this platform or sandbox allows no process or
        #: semaphore), or None; everything is then drawn here
        self.start_error: str | None = None
        #: the worker processes started
        self.workers = 0
        if self.processes > 1:
            self.workers = min(self.processes - 1, max(1, (os.cpu_count() or 1) - 1), MAX_WORKERS)
            context = multiprocessing.get_context("spawn")  # no fork: safe beside threads, on every OS
            try:
                self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context,
                                                 initializer=_quiet_interrupts)
                self._warm = [self._pool.submit(_warm_up) for _ in range(self.workers)]
            except (OSError, ImportError, NotImplementedError, RuntimeError) as err:  # e.g. no sem_open
                self.close()
                self._warm, self.workers = [], 0
                self.start_error = f"{type(err).__name__}: {err}"

    def warn_if_unstarted(self, option: str = "--jobs") -> None:
        """One warning line on stderr when no worker could be started (:attr:`start_error`)."""
        if self.start_error is not None:
            print(f"pkm-dyn: warning: {option} {self.processes}: no worker process could be started "
                  f"({self.start_error}); the figures are drawn in this process", file=sys.stderr)

    def __enter__(self) -> "FigureWorkers":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the workers now, whatever they are doing (a worker still starting up is not
        waited for); when this returns, none is left to write a file."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        processes = list((getattr(pool, "_processes", None) or {}).values())  # the executor's worker list
        for process in processes:
            process.terminate()
        # the executor's thread sees them gone, reaps them and ends (only it waits for them: two
        # waiters on one process race)
        pool.shutdown(wait=True, cancel_futures=True)

    def ready(self) -> int:
        """Workers that have finished starting and can take a figure now."""
        if self._pool is None:
            return 0
        return sum(1 for w in self._warm if w.done() and w.exception() is None and w.result())

    def render_all(self, jobs: Sequence[FigureJob], run, folder: Path, formats: tuple[str, ...], dpi: float,
                   local_first: Callable[[], None] | None = None) -> dict[str, Path]:
        """Render every job into ``folder`` and return the files by name, in the jobs' order.

        This process first runs ``local_first`` (the report's other files), then takes the
        lightest job left, again and again; before each step, every worker that is ready and idle
        takes the heaviest job left (a worker still starting up joins when it is ready). A
        figure a worker fails is drawn again here."""
        left = sorted(range(len(jobs)), key=lambda i: jobs[i].weight)  # lightest first
        remote: dict[int, Future] = {}
        pending_first = local_first
        done: dict[int, dict[str, Path]] = {}
        try:
            self._share_out(jobs, run, folder, formats, dpi, left, remote, done, pending_first)
            deadline = time.monotonic() + REMOTE_TIMEOUT_S
            for i, future in remote.items():
                try:
                    done[i] = future.result(timeout=max(0.0, deadline - time.monotonic()))
                    self.drawn_by_workers.append(jobs[i].stem)
                except FutureTimeoutError:  # a worker stuck: stopped first, so that it never writes here again
                    self.close()
                    done[i] = render(jobs[i], run, folder, formats, dpi)
                except Exception:  # the worker failed or is gone: draw it here, where a real error raises
                    done[i] = render(jobs[i], run, folder, formats, dpi)
        except BaseException:  # Ctrl-C or a failure: no worker may write into the folder after this
            self.close()
            raise
        paths: dict[str, Path] = {}
        for i in range(len(jobs)):
            paths.update(done[i])
        return paths

    def _share_out(self, jobs: Sequence[FigureJob], run, folder: Path, formats: tuple[str, ...], dpi: float,
                   left: list[int], remote: dict[int, Future], done: dict[int, dict[str, Path]],
                   pending_first: Callable[[], None] | None) -> None:
        view = rc = None
        while left or pending_first is not None:
            idle = self.ready() - sum(1 for f in remote.values() if not f.done())
            # hand a job out only while this process has other work meanwhile
            while idle > 0 and (len(left) > 1 or (left and pending_first is not None)):
                if view is None:
                    view, rc = figure_view(run), _rc_settings()
                try:
                    remote[left[-1]] = self._pool.submit(render, jobs[left[-1]], view, folder, formats, dpi, rc)
                except RuntimeError:  # the pool is broken (a worker was killed) or shut down
                    break
                left.pop()
                idle -= 1
            if pending_first is not None:
                pending_first()
                pending_first = None
            elif left:
                i = left.pop(0)
                done[i] = render(jobs[i], run, folder, formats, dpi)
