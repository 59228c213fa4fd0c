"""`.aroslog` captures: one line per packet (or raw chunk), both directions, with timestamps.

    # arosctl capture v1 — comment and header lines start with '#'
    (1765584000.136239) tx FAFB03000000
    (1765584000.212634) rx FAFB03000000
    (1765584000.300000) rx-junk 13FA
    (1765584000.400000) rx-bad FAFB0611223344556677

`tx` is sent by the client, `rx` received from the robot; `rx-junk` and `rx-bad` are received
bytes that were not part of a valid packet (line noise, failed checksums), so a capture shows
what the wire really carried. The writer flushes every line, so nothing is lost if the process
dies. The reader also takes raw chunk logs (a line holding part of a packet, or several) and
`.gz` files; readers must therefore re-join each direction and parse it as a stream, which
`arosctl.io.records.capture_events` does. Bad lines are reported with their line number and skipped;
a file that cannot be read on (a truncated or corrupt `.gz`, a read error) ends the stream with
`BadFile`, naming the file and how many packets came before the damage, which were already yielded.
"""

from __future__ import annotations

import gzip
import io
import re
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from arosctl.errors import BadFile
from arosctl.io.records import DamagedFile, Record
from arosctl.protocol.packet import Junk, JunkReason, Packet

DIRECTIONS = ("tx", "rx", "rx-junk", "rx-bad", "tx-junk", "tx-bad")
HEADER = "# arosctl capture v1: (EPOCH.MICROS) tx|rx|rx-junk|rx-bad HEX  (tx = client to robot)"
_LINE = re.compile(r"^\((?P<t>[0-9]+(?:\.[0-9]*)?)\)\s+(?P<dir>[a-z-]+)\s+(?P<hex>[0-9A-Fa-f\s]*)$")


@dataclass(frozen=True, slots=True)
class LineProblem:
    line: int
    text: str
    reason: str

    def __str__(self) -> str:
        return f"line {self.line}: {self.reason}"


def format_line(t: float, direction: str, data: bytes) -> str:
    return f"({t:.6f}) {direction} {data.hex().upper()}"


def parse_line(text: str, number: int = 0) -> Record | LineProblem | None:
    """One capture line: a record, a problem, or None for a comment/blank line."""
    if text[:1] == "(":  # the shape the writer writes, `(T) dir HEX`, read without the regex
        close = text.find(") ", 2)
        t, parts = text[1:close], text[close + 2:].split()
        if close > 0 and len(parts) == 2 and parts[0] in DIRECTIONS and t.isascii() and t.replace(".", "", 1).isdigit():
            try:
                data = bytes.fromhex(parts[1])
            except ValueError:
                pass  # odd digits, not hex: the full check below says which
            else:
                return Record(float(t), parts[0], data, number)
    stripped = text.strip()
    if not stripped or stripped.startswith("#"):
        return None
    m = _LINE.match(stripped)
    if not m:
        return LineProblem(number, stripped, "not a capture line: expected '(TIME) tx|rx HEX'")
    if m.group("dir") not in DIRECTIONS:
        return LineProblem(number, stripped, f"unknown direction {m.group('dir')!r}")
    digits = "".join(m.group("hex").split())
    if len(digits) % 2:
        return LineProblem(number, stripped, "odd number of hex digits (truncated line?)")
    return Record(float(m.group("t")), m.group("dir"), bytes.fromhex(digits), number)


class _Lines:
    """A capture's lines; the ways a file can fail while being read become one `DamagedFile`."""

    def __init__(self, name: str, text: IO[str]) -> None:
        self.name, self._text = name, text

    def __iter__(self) -> Iterator[str]:
        try:
            yield from self._text
        except EOFError:  # gzip's word for a stream cut short (click would take it for Ctrl-D)
            raise DamagedFile(self.name, "truncated gzip stream") from None
        except (gzip.BadGzipFile, zlib.error) as exc:
            raise DamagedFile(self.name, f"corrupt gzip stream ({exc})") from None
        except OSError as exc:
            raise DamagedFile(self.name, exc.strerror or str(exc)) from None

    def close(self) -> None:
        self._text.close()


def open_text(path: str | Path) -> Iterable[str]:
    """A capture's lines for reading: `-` is stdin, `.gz` is decompressed on the fly."""
    import sys

    if str(path) == "-":
        return _Lines("stdin", sys.stdin)
    p = Path(path)
    try:
        raw = p.open("rb")
        head = raw.read(2)
        raw.seek(0)
    except OSError as exc:
        raise BadFile(f"cannot read {path}: {exc.strerror or exc}") from None
    if head == b"\x1f\x8b":
        return _Lines(str(path), io.TextIOWrapper(gzip.GzipFile(fileobj=raw), encoding="latin-1", errors="replace"))
    return _Lines(str(path), io.TextIOWrapper(raw, encoding="latin-1", errors="replace"))


def read_records(lines: Iterable[str], on_problem: Callable[[LineProblem], None] | None = None) -> Iterator[Record]:
    """Records from capture lines, streaming; problems go to `on_problem` and are skipped."""
    for number, text in enumerate(lines, 1):
        try:
            item = parse_line(text, number)
        except ValueError as exc:  # pragma: no cover - parse_line validates first
            item = LineProblem(number, text, str(exc))
        if item is None:
            continue
        if isinstance(item, LineProblem):
            if on_problem:
                on_problem(item)
            continue
        yield item


class CaptureWriter:
    """Appends packets to a capture file, flushing each line."""

    def __init__(self, path: str | Path, *, header: str | None = None) -> None:
        self.path = Path(path)
        try:
            # closed in close(): a writer lives as long as its session
            raw: IO[bytes] = gzip.GzipFile(self.path, "wb") if self.path.suffix == ".gz" else self.path.open("wb")  # type: ignore[assignment]
        except OSError as exc:
            raise BadFile(f"cannot write capture {path}: {exc.strerror or exc}") from None
        self._file = io.TextIOWrapper(raw, encoding="ascii", newline="\n", write_through=True)
        self._failed = False
        try:
            self._file.write(HEADER + "\n")
            if header:
                for line in header.splitlines():
                    self._file.write(f"# {line}\n")
            self._file.flush()
        except OSError as exc:  # the disk is full (/dev/full), a quota
            self._abandon()
            raise BadFile(f"cannot write capture {path}: {exc.strerror or exc}") from None

    def write(self, t: float, direction: str, data: bytes) -> None:
        """One line; the first write that fails says so (`BadFile`, naming the file), the rest are dropped."""
        if self._file.closed or self._failed:
            return
        try:
            self._file.write(format_line(t, direction, data) + "\n")
            self._file.flush()
        except OSError as exc:
            self._failed = True
            raise BadFile(f"cannot write capture {self.path}: {exc.strerror or exc}") from None

    def _abandon(self) -> None:
        """Close the file after a failed write, without writing (and failing) again."""
        self._failed = True
        try:
            self._file.close()
        except OSError:
            pass

    def write_item(self, t: float, side: str, item: Packet | Junk) -> None:
        if isinstance(item, Packet):
            self.write(t, side, item.wire)
        else:
            suffix = "bad" if item.reason is JunkReason.BAD_CHECKSUM else "junk"
            self.write(t, f"{side}-{suffix}", item.data)

    def close(self) -> None:
        if not self._file.closed:
            try:
                self._file.close()
            except OSError:
                if not self._failed:
                    raise
