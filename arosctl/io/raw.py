"""Raw binary dumps: the bytes of one direction, with no framing or times (which way they went
is the reader's to say)."""

from __future__ import annotations

import sys
from collections.abc import Iterator

from arosctl.errors import BadFile
from arosctl.io.records import Record


def read_bytes(path: str) -> bytes:
    """The whole file (`-` is stdin)."""
    if path == "-":
        return sys.stdin.buffer.read()
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as exc:
        raise BadFile(f"cannot read {path}: {exc.strerror or exc}") from None


def read_raw_binary(data: bytes, direction: str, t: float = 0.0) -> Iterator[Record]:
    yield Record(t, direction, data, 0)
