"""Where output goes: data on stdout (text or JSON Lines, flushed per line), messages on stderr.

Stdout that cannot be written (a full disk, `> /dev/full`, stdout closed with `>&-`) is a
`BadFile` saying so (exit 7), raised where the line was written, so that a robot command unwinds
its session (the robot stopped) on the way out; a reader that left a pipe stays a
`BrokenPipeError` (exit 141, no message)."""

from __future__ import annotations

import io
import json
import sys
from typing import Any

from arosctl.errors import BadFile

# One encoder made once: the bytes of json.dumps(obj, ensure_ascii=False, separators=(",", ":")),
# without building an encoder for every object (a sniff prints hundreds of thousands of them).
json_text = json.JSONEncoder(ensure_ascii=False, separators=(",", ":")).encode


class ClosedStdout(io.TextIOBase):
    """Stands for a stdout the process was started without (`>&-`: Python sets sys.stdout to None):
    every write fails as writing to a closed descriptor does."""

    def write(self, text: str) -> int:
        import errno

        raise OSError(errno.EBADF, "stdout is closed")


def unwritable(exc: OSError) -> BadFile:
    """The error for stdout failing to take the output."""
    return BadFile(f"cannot write the output: {exc.strerror or exc}")


def _write(text: str, flush: bool) -> None:
    try:
        sys.stdout.write(text)
        if flush:
            sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:
        raise unwritable(exc) from None


def emit_json(obj: Any, flush: bool = True) -> None:
    """One JSON object per line, flushed so a pipe reader sees it at once (unless `flush` is False:
    a file decoded offline, flushed at the end of the run)."""
    _write(json_text(obj) + "\n", flush)


def emit_line(text: str, flush: bool = True) -> None:
    _write(text + "\n", flush)


def info(text: str) -> None:
    """A message for the person at the terminal (stderr)."""
    print(text, file=sys.stderr, flush=True)


def stdout_is_terminal() -> bool:
    return sys.stdout.isatty()


def stdin_is_terminal() -> bool:
    try:
        return sys.stdin.isatty()
    except (AttributeError, ValueError):
        return False
