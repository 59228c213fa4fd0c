"""Where output goes: data on stdout (text or JSON Lines, flushed per line), messages on stderr."""

from __future__ import annotations

import json
import sys
from typing import Any

# One encoder made once: the bytes of json.dumps(obj, ensure_ascii=False, separators=(",", ":")),
# without building an encoder for every object (a sniff prints hundreds of thousands of them).
json_text = json.JSONEncoder(ensure_ascii=False, separators=(",", ":")).encode


def emit_json(obj: Any, flush: bool = True) -> None:
    """One JSON object per line, flushed so a pipe reader sees it at once (unless `flush` is False:
    a file decoded offline, flushed at the end of the run)."""
    sys.stdout.write(json_text(obj) + "\n")
    if flush:
        sys.stdout.flush()


def emit_line(text: str, flush: bool = True) -> None:
    sys.stdout.write(text + "\n")
    if flush:
        sys.stdout.flush()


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
