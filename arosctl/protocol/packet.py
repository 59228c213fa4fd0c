"""Packet framing, checksum and the fault-tolerant streaming parser (PROTOCOL.md §2–3).

One packet, the same in both directions::

    offset  0    1    2        3              4 … N        N+1     N+2
          +----+----+--------+--------------+------------+-------+-------+
          | FA | FB | N      | command/type | argument / | ck hi | ck lo |
          |    |    | (3-255)| byte         | data bytes |       |       |
          +----+----+--------+--------------+------------+-------+-------+
                     `-- N counts everything after itself: type + data + 2 checksum bytes

The checksum covers offsets 3 … N: big-endian 16-bit words summed modulo 2¹⁶, a last odd byte
XORed into the low byte, transmitted high byte first (data integers are little-endian).

Receiving: the parser hunts for ``FA FB``; a false start (``FA`` not followed by ``FB``) re-tests
the very next byte, so ``FA FA FB …`` is found (ARIA misses it). After a checksum failure hunting
resumes at the byte after the ``FA`` that began the bad candidate, because a real packet may start
inside it. ``FA``/``FB`` bytes inside data and checksums are harmless: only the count defines a
boundary. Every input byte ends up in exactly one event — a `Packet` or a `Junk` run — so byte
accounting and captures are exact, and nothing a peer sends can raise.
"""

from __future__ import annotations

import struct
from enum import Enum
from typing import NamedTuple

HEADER = b"\xfa\xfb"
HEADER1 = 0xFA
HEADER2 = 0xFB
MIN_COUNT = 3
MAX_RECEIVE_COUNT = 255
# §2.1 DISAGREE: manuals 249, ARIA/AMRISim ~200, p2os 198. We never send more than 200.
MAX_SEND_COUNT = 200


_WORDS: dict[int, struct.Struct] = {}  # big-endian 16-bit words, by count (filled as packets arrive)


def _words(n: int) -> struct.Struct:
    st = _WORDS.get(n)
    if st is None:
        st = _WORDS[n] = struct.Struct(f">{n}H")
    return st


def checksum(body: bytes | bytearray | memoryview) -> int:
    """Checksum of `body` (offset 3 up to, not including, the checksum bytes)."""
    return checksum_at(body, 0, len(body))


def checksum_at(buf: bytes | bytearray | memoryview, lo: int, hi: int) -> int:
    """Checksum of `buf[lo:hi]` without copying it."""
    n = hi - lo
    total: int = sum(_words(n >> 1).unpack_from(buf, lo)) & 0xFFFF
    if n & 1:
        total ^= buf[hi - 1]
    return total


def frame(body: bytes) -> bytes:
    """Wrap a packet body (command/type byte + data) in header, count and checksum."""
    count = len(body) + 2
    if not MIN_COUNT <= count <= MAX_RECEIVE_COUNT:
        raise ValueError(f"packet body of {len(body)} bytes cannot be framed")
    ck = checksum(body)
    return HEADER + bytes((count,)) + body + bytes((ck >> 8, ck & 0xFF))


class Packet(NamedTuple):
    """A complete, checksum-valid packet as it was on the wire.

    (Parser results are NamedTuples, not dataclasses: they are made for every packet, and
    keeping `dataclasses` out of the import chain halves a one-shot command's start-up.)"""

    wire: bytes

    @property
    def type(self) -> int:
        """Command number (client→robot) or packet type (robot→client)."""
        return self.wire[3]

    @property
    def payload(self) -> bytes:
        """The bytes after the command/type byte, without the checksum."""
        return self.wire[4:-2]

    @property
    def body(self) -> bytes:
        return self.wire[3:-2]


class JunkReason(Enum):
    NOISE = "noise"  # bytes outside any packet candidate
    BAD_CHECKSUM = "bad"  # bytes of a candidate whose checksum failed
    TRUNCATED = "truncated"  # an unfinished packet left when the stream ended


class Junk(NamedTuple):
    """Bytes that were not part of any valid packet."""

    data: bytes
    reason: JunkReason


ParseEvent = Packet | Junk


class ParserStats:
    __slots__ = ("checksum_failures", "junk_bytes", "packets", "resyncs")

    def __init__(self) -> None:
        self.packets = 0
        self.junk_bytes = 0
        self.checksum_failures = 0
        self.resyncs = 0  # times the parser had to hunt past junk to find the next packet

    def __repr__(self) -> str:
        return (f"ParserStats(packets={self.packets}, junk_bytes={self.junk_bytes}, "
                f"checksum_failures={self.checksum_failures}, resyncs={self.resyncs})")


class PacketParser:
    """Incremental parser: `feed()` arbitrary chunks, iterate the events they complete."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._bad_until = 0  # buffer offset below which discarded bytes belong to a bad candidate
        self._in_junk = False
        self.stats = ParserStats()

    def feed(self, data: bytes | bytearray | memoryview) -> list[ParseEvent]:
        """Add bytes; return the events they complete, in stream order."""
        if not self._buf and not self._in_junk and type(data) is bytes:
            # A chunk that is exactly one valid packet (a capture line, most reads of a quiet link):
            # the packet as it is, without the trip through the buffer.
            size = len(data)
            if (size >= MIN_COUNT + 3 and data[0] == HEADER1 and data[1] == HEADER2 and data[2] + 3 == size
                    and checksum_at(data, 3, size - 2) == (data[size - 2] << 8 | data[size - 1])):
                self.stats.packets += 1
                return [tuple.__new__(Packet, (data,))]
        self._buf += data
        return self._drain()

    def flush(self) -> list[ParseEvent]:
        """End of stream: nothing buffered can grow into a packet any more.

        A candidate that claimed more bytes than ever came is abandoned byte by byte, so packets
        it swallowed are still recovered; what is left is junk.
        """
        events: list[ParseEvent] = []
        while self._buf:
            for event in self.abandon_candidate():
                last = events[-1] if events else None
                if isinstance(event, Junk) and isinstance(last, Junk):
                    events[-1] = Junk(last.data + event.data, last.reason)
                else:
                    events.append(event)
        return events

    def abandon_candidate(self) -> list[ParseEvent]:
        """Give up on a packet that stopped arriving mid-way (ARIA: 100 ms of silence).

        The candidate's first byte becomes junk and the rest is scanned again, so a real packet
        that began inside a corrupted one is not held back until enough bytes arrive.
        """
        if not self._buf:
            return []
        events: list[ParseEvent] = [self._junk(0, 1, JunkReason.TRUNCATED)]
        del self._buf[:1]
        self._bad_until = max(0, self._bad_until - 1)
        self._in_junk = True
        events.extend(self._drain())
        return events

    @property
    def pending(self) -> int:
        """Bytes held back waiting for the rest of a packet."""
        return len(self._buf)

    def _drain(self) -> list[ParseEvent]:
        """Scan the buffer; the hot path of every live link and offline file, so kept flat."""
        buf = self._buf
        size = len(buf)
        out: list[ParseEvent] = []
        stats = self.stats
        pos = 0
        junk_start = 0
        new_packet = tuple.__new__
        while True:
            start = buf.find(HEADER1, pos)
            if start < 0:
                pos = size  # everything scanned is junk
                break
            if start + 2 >= size:
                if start + 1 < size and buf[start + 1] != HEADER2:
                    pos = start + 1
                    continue
                pos = start  # a partial header: wait for more
                break
            if buf[start + 1] != HEADER2:
                pos = start + 1  # re-test the very next byte
                continue
            count = buf[start + 2]
            if count < MIN_COUNT:
                pos = start + 1
                continue
            end = start + 3 + count
            if end > size:
                pos = start
                break
            if checksum_at(buf, start + 3, end - 2) != (buf[end - 2] << 8 | buf[end - 1]):
                stats.checksum_failures += 1
                if end > self._bad_until:
                    self._bad_until = end
                pos = start + 1
                continue
            if junk_start < start:
                self._junk_runs(out, junk_start, start)
                stats.resyncs += 1
                self._in_junk = False
            elif self._in_junk:
                stats.resyncs += 1
                self._in_junk = False
            stats.packets += 1
            out.append(new_packet(Packet, (bytes(buf[start:end]),)))
            pos = junk_start = end
        if junk_start < pos:
            self._junk_runs(out, junk_start, pos)
            self._in_junk = True
        del buf[:pos]
        self._bad_until = max(0, self._bad_until - pos)
        return out

    def _junk_runs(self, out: list[ParseEvent], start: int, stop: int) -> None:
        """Split discarded bytes [start, stop) into bad-candidate and plain-noise runs."""
        split = min(max(self._bad_until, start), stop)
        if split > start:
            out.append(self._junk(start, split, JunkReason.BAD_CHECKSUM))
        if stop > split:
            out.append(self._junk(split, stop, JunkReason.NOISE))

    def _junk(self, start: int, stop: int, reason: JunkReason) -> Junk:
        self.stats.junk_bytes += stop - start
        return Junk(bytes(self._buf[start:stop]), reason)


def whole_packet_problem(data: bytes) -> str | None:
    """Why `data` is not exactly one valid packet (None if it is); for raw packets users type."""
    if len(data) < 3 + MIN_COUNT or data[:2] != HEADER:
        return "a packet is FA FB, a byte count, the command and argument, and a 2-byte checksum"
    if data[2] != len(data) - 3:
        return f"the byte count says {data[2]} but {len(data) - 3} bytes follow it"
    want = checksum_at(data, 3, len(data) - 2)
    if want != (data[-2] << 8 | data[-1]):
        return f"bad checksum {data[-2]:02X} {data[-1]:02X}, expected {want >> 8:02X} {want & 0xFF:02X}"
    return None


def parse_all(data: bytes) -> list[ParseEvent]:
    """Parse a complete byte string (for tests, offline decoding and tools)."""
    parser = PacketParser()
    return parser.feed(data) + parser.flush()


def packets_in(data: bytes) -> list[Packet]:
    return [e for e in parse_all(data) if isinstance(e, Packet)]


def hex_bytes(data: bytes) -> str:
    """`FA FB 03 …` — the spelling used in vectors, captures and output."""
    return data.hex(" ").upper()


def parse_hex(text: str) -> bytes:
    """Bytes from hex text; whitespace, `:`, `-`, `,` and `0x` prefixes are allowed."""
    cleaned = text.replace("0x", "").replace("0X", "")
    for sep in (":", "-", ",", "_"):
        cleaned = cleaned.replace(sep, " ")
    digits = "".join(cleaned.split())
    if len(digits) % 2:
        raise ValueError(f"odd number of hex digits ({len(digits)})")
    try:
        return bytes.fromhex(digits)
    except ValueError:
        bad = next((c for c in digits if c not in "0123456789abcdefABCDEF"), "?")
        raise ValueError(f"not a hex digit: {bad!r}") from None
