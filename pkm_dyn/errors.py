"""One exception hierarchy for pkm-dyn.

Every error a user can cause by bad input derives from :class:`PkmDynError`; the CLI turns any
of them into a one-line message and exit status 2. Messages always name the file, link, joint,
closure, command-line option or time step at fault.
"""
from __future__ import annotations


class PkmDynError(Exception):
    """Base class of every pkm-dyn error caused by input (description, trajectory, options)."""


class DescriptionError(PkmDynError):
    """A mechanism description (URDF or sidecar) is malformed or inconsistent.

    The message starts with the file at fault and names the element (link, joint, closure, key).
    """

    def __init__(self, source: str, message: str) -> None:
        self.source = str(source)
        self.detail = message
        super().__init__(f"{self.source}: {message}")


class OptionError(PkmDynError):
    """A command-line option has a value out of its documented range; names the option
    (``--samples``, ``--duration``, ``--out``)."""

    def __init__(self, option: str, message: str) -> None:
        self.option = option
        self.detail = message
        super().__init__(f"{option}: {message}")


class TrajectoryError(PkmDynError):
    """A task trajectory specification is invalid (wrong size, non-positive duration, ...)."""


class SampleError(PkmDynError):
    """A trajectory sample cannot be solved; names the sample index, its time and, once the
    solver has attached it (:meth:`located`), the description file.

    Message: ``<file>: sample <k> (t = <time> s): <detail>``.
    """

    def __init__(self, sample: int, time_s: float, message: str) -> None:
        self.sample = int(sample)
        self.time_s = float(time_s)
        self.detail = message
        self.source: str | None = None
        super().__init__(self._text())

    def _text(self) -> str:
        where = f"sample {self.sample} (t = {self.time_s:.6g} s): {self.detail}"
        return where if self.source is None else f"{self.source}: {where}"

    def located(self, source: str) -> "SampleError":
        """A copy of this error (same class and attributes) that names the file ``source``; an
        error that already names one is returned unchanged."""
        if self.source is not None:
            return self
        located = _rebuild(type(self), {**self.__dict__, "source": str(source)})
        return located

    def __reduce__(self):  # picklable (the default would call __init__ with the message alone)
        return _rebuild, (type(self), dict(self.__dict__))


def _rebuild(cls: type, state: dict) -> SampleError:
    error = cls.__new__(cls)
    error.__dict__.update(state)
    error.args = (error._text(),)
    return error


class KinematicsError(SampleError):
    """A trajectory sample's pose cannot be solved (sample index, time, file)."""


class WorkspaceError(KinematicsError):
    """The closure/task equations have no solution near the previous sample (pose unreachable)."""


class SingularityError(KinematicsError):
    """A Jacobian (W, J_i, or the closed-loop Jacobian) is singular or ill-conditioned."""


class NonFiniteError(SampleError):
    """An intermediate result of a solver overflowed or became NaN (an inf or NaN is never
    reported as a force); names the sample, its time, the file and, where known, the body."""
