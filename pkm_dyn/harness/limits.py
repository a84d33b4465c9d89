"""Documented bounds on a validation run's size: the number of samples and the duration.

A value given on the command line is blamed on its option (``--samples``, ``--duration``:
:class:`~pkm_dyn.errors.OptionError`); one read from the sidecar on its key path
(``trajectory.samples``, ``trajectory.duration_s``: :class:`~pkm_dyn.errors.DescriptionError`).

Samples. The screw solver is batched over the samples (every ``J_i``, ``W``, ``P_i`` and each
body's partial screws is an (N, 6, 6) array), so its peak memory grows linearly with N. Measured
with ``tracemalloc`` at 2000 samples: 18.9 kB a sample for the TriMule paper model (10 bodies,
4 limbs), 30.2 kB for ``trimule_full`` (19 bodies, 4 limbs), 34.1 kB for the Stewart platform
(19 bodies, 6 limbs); the Pinocchio side keeps under 1 kB a sample. :func:`bytes_per_sample`
bounds them all from above, ``8000 + 1300 bodies + 1000 limbs`` bytes (TriMule: 25 kB), and a run
may use at most :data:`MEMORY_FRACTION` of the memory available when it starts. On top of that,
:data:`MAX_SAMPLES` caps any machine: ten million samples of a 2 s motion are 0.2 us apart, far
past anything a force history needs (the shipped descriptions use 1001).

Duration. The motion law psi(t) (``pkm_dyn/trajectory/lissajous.py``) has accelerations ~ r (2 pi / T)^2:
below :data:`MIN_DURATION_S` = 1 ms the TriMule circle already reaches 1.8e7 m/s^2 (and forces
of 1e9 N), the pose changes by whole turns between samples and the motion has no physical
meaning for a machine; much shorter durations overflow (1e-200 s gives accelerations of 1e400).
Above :data:`MAX_DURATION_S` = 1e6 s (11.6 days) the inertial terms are below 1e-11 m/s^2,
under 1e-12 of gravity: the run is a static analysis to every printed digit, and such a value is
more likely a unit mistake (ms for s).
"""
from __future__ import annotations

import math
import os

from pkm_dyn.errors import DescriptionError, OptionError

MIN_SAMPLES = 2
MAX_SAMPLES = 10_000_000
#: Share of the available memory a run may plan to use [-]: the rest is left to the system, the
#: report's plots and the interpreter.
MEMORY_FRACTION = 0.5
MIN_DURATION_S = 1e-3
MAX_DURATION_S = 1e6


def bytes_per_sample(bodies: int, limbs: int) -> int:
    """Upper estimate of a validation run's peak memory per sample [bytes] (module docstring)."""
    return 8000 + 1300 * int(bodies) + 1000 * int(limbs)


def available_memory_bytes() -> int | None:
    """MemAvailable of /proc/meminfo, else physical memory from ``sysconf``; None if unknown."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return None


def max_samples(bodies: int, limbs: int, memory_bytes: int | None = None) -> tuple[int, str]:
    """The largest sample count a run may take, and why (for the message)."""
    memory = available_memory_bytes() if memory_bytes is None else memory_bytes
    per = bytes_per_sample(bodies, limbs)
    if memory is None:
        return MAX_SAMPLES, f"the fixed cap {MAX_SAMPLES:,}"
    by_memory = int(MEMORY_FRACTION * memory // per)
    if by_memory >= MAX_SAMPLES:
        return MAX_SAMPLES, f"the fixed cap {MAX_SAMPLES:,}"
    return max(by_memory, MIN_SAMPLES), (f"about {per / 1000:.0f} kB a sample for this mechanism within "
                                         f"{MEMORY_FRACTION:.0%} of the {memory / 1e9:.1f} GB of memory available")


def _fail(option: str | None, sidecar: str | None, key: str, message: str) -> Exception:
    if option is not None:
        return OptionError(option, message)
    return DescriptionError(str(sidecar), f"{key}: {message}")


def check_samples(value: object, *, bodies: int, limbs: int, option: str | None = None, sidecar: str | None = None,
                  memory_bytes: int | None = None) -> int:
    """``value`` as a sample count within [MIN_SAMPLES, :func:`max_samples`]; raises naming
    ``option`` (a command-line value) or the sidecar's ``trajectory.samples``."""
    key = "trajectory.samples"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (isinstance(value, float) and not value.is_integer()):
        raise _fail(option, sidecar, key, f"must be a whole number of samples, got {value!r}")
    count = int(value)
    if count < MIN_SAMPLES:
        raise _fail(option, sidecar, key, f"need at least {MIN_SAMPLES} samples (the first and last instant), got {count}")
    largest, why = max_samples(bodies, limbs, memory_bytes)
    if count > largest:
        raise _fail(option, sidecar, key, f"{count:,} samples exceed the bound of {largest:,} ({why})")
    return count


def check_duration(value: object, *, option: str | None = None, sidecar: str | None = None) -> float:
    """``value`` as a duration [s] within [MIN_DURATION_S, MAX_DURATION_S]; raises naming
    ``option`` (a command-line value) or the sidecar's ``trajectory.duration_s``."""
    key = "trajectory.duration_s"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(option, sidecar, key, f"must be a number of seconds, got {value!r}")
    duration = float(value)
    if not math.isfinite(duration):
        raise _fail(option, sidecar, key, f"must be a finite number of seconds, got {value!r}")
    if not MIN_DURATION_S <= duration <= MAX_DURATION_S:
        raise _fail(option, sidecar, key, f"{duration:g} s is outside [{MIN_DURATION_S:g}, {MAX_DURATION_S:g}] s (a "
                    "shorter motion is not representable by the motion law, a longer one is static; see "
                    "pkm_dyn/harness/limits.py)")
    return duration


__all__ = ["MIN_SAMPLES", "MAX_SAMPLES", "MEMORY_FRACTION", "MIN_DURATION_S", "MAX_DURATION_S", "bytes_per_sample",
           "available_memory_bytes", "max_samples", "check_samples", "check_duration"]
