"""Output into a pipe whose reader stops early (``pkm-dyn list | head -1``) ends quietly with
128 + SIGPIPE: no "error" line blaming a file, no traceback."""
from __future__ import annotations

import io

import pytest

from pkm_dyn.cli import EXIT_BROKEN_PIPE, main


class _ClosedPipe(io.TextIOBase):
    """A stdout whose reader has gone: every write raises what a closed pipe raises."""

    def write(self, text: str) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    def fileno(self) -> int:
        raise io.UnsupportedOperation("no file descriptor")


@pytest.mark.parametrize("argv", [["list"], ["describe", "trimule"]])
def test_a_closed_pipe_is_not_reported_as_an_error(argv, monkeypatch, capsys) -> None:
    monkeypatch.setattr("sys.stdout", _ClosedPipe())
    assert main(argv) == EXIT_BROKEN_PIPE
    assert capsys.readouterr().err == ""  # no 'pkm-dyn: error: a file: Broken pipe'
