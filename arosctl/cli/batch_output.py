"""What a batch (`run`, the piped shell) writes to its stdout: data only.

A batch's stdout is read by a program (awk, a CSV reader), so two things a one-shot command
prints are kept out of it there:

* what a `send` (or `say`) line put on the wire is a message, not data: it goes to stderr, and
  only with -v (the batch's own or the line's); a one-shot `send` keeps printing its bytes;
* a CSV header is written only when it differs from the last one written to that stdout, so
  that three `sonar-poll --csv` lines make one table, not three.

Whether a line is a batch's is its `SessionHandle`'s `batch_verbose` (None: it is not).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from arosctl.cli.output import emit_line, info

if TYPE_CHECKING:
    from arosctl.cli.session_handle import SessionHandle

# (the stream, the header) last written. The stream's own state, not a session's: a table is
# one stream's, whoever writes to it, so this is remembered per stream and for the process.
_last_header: list[tuple[object, str]] = []


def sent_is_data(handle: SessionHandle) -> bool:
    """Whether what a command sent is printed on stdout (a one-shot command, the interactive shell)."""
    return handle.batch_verbose is None


def say_sent(text: str, handle: SessionHandle, line_verbose: int) -> None:
    """What a batch's line sent, for the person watching: stderr, and only with -v."""
    if handle.batch_verbose or line_verbose:
        info(f"arosctl: sent {text}")


def emit_csv_header(header: str) -> None:
    """A CSV header, unless the last header written to this stdout was the same one."""
    import sys

    if _last_header and _last_header[0] == (sys.stdout, header):
        return
    emit_line(header)
    _last_header[:] = [(sys.stdout, header)]
