"""What every traffic format reads into: timed chunks of bytes per direction, and the events parsed
from them.

A `Record` is one chunk as a file (or a live tap) holds it: a time, a direction and some bytes,
which may be a whole packet, part of one, or several. `capture_events` re-joins each direction
and parses it as a stream, so packets split across chunks come out whole and junk is kept in order.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import NamedTuple

from arosctl.errors import BadFile
from arosctl.protocol.packet import Junk, Packet, PacketParser


class Record(NamedTuple):
    t: float
    direction: str  # tx or rx, optionally with -junk / -bad (see arosctl.io.aroslog.DIRECTIONS)
    data: bytes
    line: int = 0
    by: str = ""  # who sent it, when not the side `direction` names: "arosctl" (a relay's own safe close)


class DamagedFile(BadFile):
    """The file stopped making sense part-way (a truncated or corrupt `.gz`, a read error)."""

    def __init__(self, name: str, reason: str) -> None:
        super().__init__(f"cannot read {name}: {reason}")
        self.name, self.reason = name, reason


class CaptureEvent(NamedTuple):
    t: float
    direction: str  # "tx" or "rx"
    item: Packet | Junk
    by: str = ""  # as `Record.by`


_SIDE = {"tx": "tx", "rx": "rx", "rx-junk": "rx", "rx-bad": "rx", "tx-junk": "tx", "tx-bad": "tx"}


def capture_events(records: Iterable[Record]) -> Iterator[CaptureEvent]:
    """Re-join each direction's chunks and parse them as a stream (packets and junk, in order).

    `records` may be a file's records or a live source (a queue read until its end); a tail
    that never completed a packet comes out as junk when the records end. A file damaged part-way
    ends the stream with `BadFile`, saying how many packets came before the damage."""
    # One stream per side and sender: a relay's own packets never join a client's half-sent one.
    parsers = {("tx", ""): PacketParser(), ("rx", ""): PacketParser()}
    last_t = dict.fromkeys(parsers, 0.0)
    packets = 0
    try:
        for rec in records:
            key = (_SIDE.get(rec.direction) or rec.direction.split("-")[0], rec.by)
            if key not in parsers:
                parsers[key] = PacketParser()
            last_t[key] = rec.t
            for item in parsers[key].feed(rec.data):
                packets += isinstance(item, Packet)
                yield CaptureEvent(rec.t, key[0], item, rec.by)
    except DamagedFile as exc:
        raise BadFile(f"{exc} (after {packets} packets)") from None
    for key, parser in parsers.items():
        for item in parser.flush():
            yield CaptureEvent(last_t[key], key[0], item, key[1])
