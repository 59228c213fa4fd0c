"""Reading any traffic file: the format from the file's name, else from its first bytes.

As python-can's `io` does, a table keyed by suffix names the format; a name the table does not
know (`.log`, `.txt`, stdin) is recognised by its content: gzip or `(TIME) dir HEX` lines are
.aroslog, `TIME TX|RX OFFSET` rows are spy:// logs, anything else is raw bytes.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from typing import Any

from arosctl.errors import BadArgument, BadFile
from arosctl.io.records import Record

FORMATS = ("aroslog", "spy", "raw")
SUFFIXES = {".aroslog": "aroslog", ".aroslog.gz": "aroslog", ".spy": "spy", ".bin": "raw", ".raw": "raw"}
_SPY_LINE = re.compile(r"^\d+\.\d+\s+(TX|RX)\s")


def open_records(path: str, fmt: str | None = None, *, direction: str | None = None,
                 on_problem: Callable[[Any], None] | None = None) -> Iterator[Record]:
    """The records of `path` (`-` is stdin) in format `fmt`, or the guessed one.

    Raw bytes carry no direction: `direction` says which way they went. Lines of a text format
    that cannot be read go to `on_problem` and are skipped."""
    kind = fmt or guess_format(path)
    if kind not in FORMATS:
        raise BadArgument(f"unknown --format {kind!r}", "use " + ", ".join(FORMATS[:-1]) + " or " + FORMATS[-1])
    if kind == "raw":
        from arosctl.io.raw import read_bytes, read_raw_binary

        if direction is None:
            raise BadArgument("raw binary input needs --dir rx or --dir tx (which way the bytes went)")
        return read_raw_binary(read_bytes(path), direction)
    from arosctl.io.aroslog import open_text

    lines = open_text(path)
    if kind == "spy":
        from arosctl.io.spy import read_spy_log

        return read_spy_log(lines)
    from arosctl.io.aroslog import read_records

    return read_records(lines, on_problem)


def guess_format(path: str) -> str:
    if path == "-":
        return "aroslog"
    name = path.lower()
    for suffix in sorted(SUFFIXES, key=len, reverse=True):
        if name.endswith(suffix):
            return SUFFIXES[suffix]
    head = _read_head(path)
    if head[:2] == b"\x1f\x8b":
        return "aroslog"
    for line in head.decode("latin-1", "replace").splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        if line.startswith("("):
            return "aroslog"
        if _SPY_LINE.match(line):
            return "spy"
        break
    return "raw"


def _read_head(path: str) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read(4096)
    except OSError as exc:
        raise BadFile(f"cannot read {path}: {exc.strerror or exc}") from None
