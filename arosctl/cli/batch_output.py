"""What a batch (`run`, the piped shell) writes to its stdout: data only.

A batch's stdout is read by a program (awk, a CSV reader), so two things a one-shot command
prints are kept out of it there:

* what a `send` (or `say`) line put on the wire is a message, not data: it goes to stderr, and
  only with -v (the batch's own or the line's); a one-shot `send` keeps printing its bytes;
* a CSV header is written only when it differs from the last one written to that stdout, so
  that three `sonar-poll --csv` lines make one table, not three.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from arosctl.cli.output import emit_line, info

# None outside a batch; inside one, the batch's -v count.
_BATCH_VERBOSE: ContextVar[int | None] = ContextVar("arosctl_batch_verbose", default=None)

# (the stdout it went to, the header): a header is a table's first line only on that stream.
_last_header: list[tuple[object, str]] = []


@contextmanager
def batch_output(verbose: int) -> Iterator[None]:
    """Inside this block the lines run are a batch's: their stdout carries data only."""
    token = _BATCH_VERBOSE.set(verbose)
    try:
        yield
    finally:
        _BATCH_VERBOSE.reset(token)


def sent_is_data() -> bool:
    """Whether what a command sent is printed on stdout (a one-shot command, the interactive shell)."""
    return _BATCH_VERBOSE.get() is None


def say_sent(text: str, line_verbose: int) -> None:
    """What a batch's line sent, for the person watching: stderr, and only with -v."""
    if (_BATCH_VERBOSE.get() or 0) or line_verbose:
        info(f"arosctl: sent {text}")


def emit_csv_header(header: str) -> None:
    """A CSV header, unless the last header written to this stdout was the same one."""
    import sys

    if _last_header and _last_header[0] == (sys.stdout, header):
        return
    emit_line(header)
    _last_header[:] = [(sys.stdout, header)]
