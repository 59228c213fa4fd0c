"""Decoding traffic seen in both directions, as `sniff` and `replay` present it.

`SniffDecoder` takes stream events (time, direction, packet or junk) and turns each into a
`SniffRecord`: its JSON object (robot packets exactly as `decode --json` prints them, commands
with `name`, `number` and `arg`) and its text line. Names follow the session's context
(`protocol.command_view.CommandNamer`). The robot model for SIPs comes from the SYNC2 reply seen,
unless one is forced. It also keeps the end-of-run summary.

Also here: readers for pyserial `spy://` hexdump logs and raw binary dumps.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

from arosctl.capture import CaptureEvent, Record
from arosctl.protocol.command_view import CommandNamer
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import RobotModel, get_model, model_for_subclass
from arosctl.protocol.packet import Junk, JunkReason, Packet
from arosctl.protocol.server_packets import Sync2
from arosctl.render import packet_line


@dataclass(frozen=True)
class SniffRecord:
    t: float
    direction: str
    name: str  # command name, or packet type name (upper case), or JUNK
    obj: dict[str, Any]
    line: str
    wire: bytes


@dataclass
class SniffSummary:
    counts: dict[str, Counter[str]] = field(default_factory=lambda: {"tx": Counter(), "rx": Counter()})
    by_dir: Counter[str] = field(default_factory=Counter)
    checksum_failures: int = 0
    junk_bytes: int = 0
    first_t: float | None = None
    last_t: float | None = None

    def text(self) -> str:
        span = (self.last_t - self.first_t) if self.first_t is not None and self.last_t is not None else 0.0
        total = sum(self.by_dir.values())
        sides = []
        for side in ("tx", "rx"):
            parts = []
            for name, n in self.counts[side].most_common():
                rate = f" ({n / span:.1f}/s)" if span > 0 and n > 2 else ""
                parts.append(f"{name} {n}{rate}")
            sides.append(f"{side}: " + (", ".join(parts) or "none"))
        return (f"{total} packets in {span:.1f} s; " + "; ".join(sides)
                + f"; checksum failures {self.checksum_failures}; junk bytes {self.junk_bytes}")

    def to_json(self) -> dict[str, Any]:
        return {"tx": dict(self.counts["tx"]), "rx": dict(self.counts["rx"]),
                "checksum_failures": self.checksum_failures, "junk_bytes": self.junk_bytes}


class SniffDecoder:
    def __init__(self, model: str | None = None) -> None:
        self.forced: RobotModel | None = get_model(model) if model else None
        self.model: RobotModel = self.forced or get_model("p3dx-sh")
        self.names = CommandNamer()
        self.summary = SniffSummary()

    def record(self, ev: CaptureEvent) -> SniffRecord:
        s = self.summary
        s.first_t = ev.t if s.first_t is None else s.first_t
        s.last_t = ev.t
        if isinstance(ev.item, Junk):
            return self._junk(ev, ev.item)
        packet = ev.item
        s.by_dir[ev.direction] += 1
        if ev.direction == "tx":
            return self._command(ev, packet)
        return self._robot(ev, packet)

    def _junk(self, ev: CaptureEvent, junk: Junk) -> SniffRecord:
        bad = junk.reason is JunkReason.BAD_CHECKSUM
        self.summary.junk_bytes += len(junk.data)
        if bad and junk.data[:2] == b"\xfa\xfb":
            self.summary.checksum_failures += 1
        kind = "bad checksum" if bad else junk.reason.value
        obj = {"t": ev.t, "dir": ev.direction, "type": "junk", "reason": kind, "hex": junk.data.hex(" ").upper()}
        return SniffRecord(ev.t, ev.direction, "JUNK", obj, f"{len(junk.data)} junk byte(s) ({kind})", junk.data)

    @property
    def handshake(self) -> bool:
        return self.names.handshake

    def _command(self, ev: CaptureEvent, packet: Packet) -> SniffRecord:
        view = self.names.command(packet)
        self.summary.counts["tx"][view.name] += 1
        obj = {"t": ev.t, "dir": "tx", **view.to_json()}
        return SniffRecord(ev.t, "tx", view.name, obj, view.line(), packet.wire)

    def _robot(self, ev: CaptureEvent, packet: Packet) -> SniffRecord:
        decoded = decode_packet(packet, self.model)
        self.names.robot_packet(packet.type, decoded)
        if isinstance(decoded, Sync2) and self.forced is None:
            self.model, _ = model_for_subclass(decoded.subclass)
            decoded = decode_packet(packet, self.model)
        obj = {"t": ev.t, "dir": "rx", **decoded.to_json()}
        name = str(obj.get("type", "raw")).upper()
        self.summary.counts["rx"][name] += 1
        return SniffRecord(ev.t, "rx", name, obj, packet_line(decoded), packet.wire)


# ---- other input formats -----------------------------------------------------------------------

_SPY = re.compile(r"^(?P<t>\d+\.\d+)\s+(?P<dir>TX|RX)\s+(?P<off>[0-9A-Fa-f]{4})  (?P<rest>.*)$")


def read_spy_log(lines: Iterable[str]) -> Iterator[Record]:
    """pyserial `spy://` hexdump lines → records (`000000.002 TX   0000  FA FB 03 …  ascii`)."""
    for number, line in enumerate(lines, 1):
        m = _SPY.match(line.rstrip("\n"))
        if not m:
            continue
        rest = m.group("rest")
        data = _spy_row(rest)
        if data:
            yield Record(float(m.group("t")), m.group("dir").lower(), data, number)


def _spy_row(rest: str) -> bytes:
    # A row of n bytes is n × "XX ", one more space after the 8th, a space, then n ascii characters.
    for n in range(16, 0, -1):
        width = 3 * n + (1 if n >= 8 else 0)
        if len(rest) == width + 1 + n:
            try:
                return bytes.fromhex(rest[:width])
            except ValueError:
                continue
    tokens: list[str] = []
    for tok in rest.split():
        if len(tok) == 2 and all(c in "0123456789ABCDEFabcdef" for c in tok) and len(tokens) < 16:
            tokens.append(tok)
        else:
            break
    return bytes.fromhex("".join(tokens))


def read_raw_binary(data: bytes, direction: str, t: float = 0.0) -> Iterator[Record]:
    yield Record(t, direction, data, 0)
