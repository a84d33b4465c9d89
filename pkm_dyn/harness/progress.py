"""A quiet-by-default progress display on stderr for long runs."""
from __future__ import annotations

import sys
import time
from typing import TextIO

#: Runs shorter than this show nothing [s].
SHOW_AFTER_S = 2.0


class ProgressBar:
    """Callable ``(done, total)``; draws ``label [####......] done/total`` once the stage has run
    for SHOW_AFTER_S seconds: in place on a terminal, in 25 % steps otherwise."""

    def __init__(self, label: str, stream: TextIO | None = None, enabled: bool = True, unit: str = "samples") -> None:
        self.label = label
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.start = time.perf_counter()
        self.shown = False
        self.last_quarter = -1

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        elapsed = time.perf_counter() - self.start
        if elapsed < SHOW_AFTER_S and done < total:
            return
        if not self.shown and done >= total and elapsed < SHOW_AFTER_S:
            return
        self.shown = True
        fraction = done / total
        if self.stream.isatty():
            width = 30
            bar = "#" * int(width * fraction) + "." * (width - int(width * fraction))
            end = "\n" if done >= total else ""
            self.stream.write(f"\r{self.label:<22} [{bar}] {done}/{total} {elapsed:6.1f} s{end}")
        else:
            quarter = int(fraction * 4)
            if quarter == self.last_quarter:
                return
            self.last_quarter = quarter
            self.stream.write(f"{self.label}: {done}/{total} {self.unit}, {elapsed:.1f} s\n")
        self.stream.flush()
