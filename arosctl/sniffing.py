"""Decoding traffic seen in both directions, as `sniff` and `replay` present it.

`SniffDecoder` takes stream events (time, direction, packet or junk) and turns each into a
`SniffRecord`: its JSON object (robot packets exactly as `decode --json` prints them, commands
with `name`, `number` and `arg`) and its text line. Names follow the session's context
(`protocol.command_view.CommandNamer`). The robot model for SIPs comes from the SYNC2 reply seen,
unless one is forced. It also keeps the end-of-run summary.

`TrafficPrinter` is what `sniff` and `replay` show: it applies the filters (names, direction,
count, junk), records every event to a capture, and hands each shown record to the output.
The files it reads are in `arosctl.io`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from arosctl.io.records import CaptureEvent
from arosctl.protocol.command_view import CommandNamer
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import DEFAULT_MODEL, RobotModel, get_model, model_for_subclass
from arosctl.protocol.packet import Junk, JunkReason, Packet
from arosctl.protocol.session_packets import Sync2
from arosctl.protocol.sip import Sip
from arosctl.render import packet_line


class SniffRecord(NamedTuple):
    t: float
    direction: str
    name: str  # command name, or packet type name (upper case), or JUNK
    obj: dict[str, Any] | None  # None when only the text is wanted (SniffDecoder.shows), or in `json`
    line: str | None  # None when only the JSON is wanted
    wire: bytes
    json: str | None = None  # the JSON object already written out (SIPs: Sip.json_text), instead of `obj`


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

    def add(self, other: SniffSummary) -> None:
        """Count `other`'s traffic in too (a relay's total over its clients)."""
        for side in ("tx", "rx"):
            self.counts[side].update(other.counts[side])
        self.by_dir.update(other.by_dir)
        self.checksum_failures += other.checksum_failures
        self.junk_bytes += other.junk_bytes
        if other.first_t is not None:
            self.first_t = other.first_t if self.first_t is None else min(self.first_t, other.first_t)
        if other.last_t is not None:
            self.last_t = other.last_t if self.last_t is None else max(self.last_t, other.last_t)

    def to_json(self) -> dict[str, Any]:
        return {"tx": dict(self.counts["tx"]), "rx": dict(self.counts["rx"]),
                "checksum_failures": self.checksum_failures, "junk_bytes": self.junk_bytes}


class SniffDecoder:
    def __init__(self, model: str | None = None) -> None:
        self.forced: RobotModel | None = get_model(model) if model else None
        self.model: RobotModel = self.forced or get_model(DEFAULT_MODEL)
        self.names = CommandNamer()
        self.summary = SniffSummary()
        self.total = SniffSummary()  # the clients before this one (`next_client`)
        self._json = self._text = True

    def next_client(self) -> SniffSummary:
        """One client's traffic is over (`sniff --listen --keep`): its summary, and a fresh start
        for the next one (its own handshake, command names and model). `total` keeps the sum."""
        done, self.summary = self.summary, SniffSummary()
        self.total.add(done)
        self.names = CommandNamer()
        self.model = self.forced or get_model(DEFAULT_MODEL)
        return done

    def shows(self, json_out: bool) -> None:
        """Records carry only the form that will be printed: the JSON object or the text line
        (building both costs every packet a serialisation that is thrown away)."""
        self._json, self._text = json_out, not json_out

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
        obj = {"t": ev.t, "dir": "tx", **view.to_json()} if self._json else None
        line = view.line() if self._text else None
        if ev.by:  # not the client's: the relay's own safe close for a client that left
            obj = None if obj is None else {**obj, "by": ev.by}
            line = None if line is None else f"{line}  (sent by {ev.by}, not the client)"
        return SniffRecord(ev.t, "tx", view.name, obj, line, packet.wire)

    def _robot(self, ev: CaptureEvent, packet: Packet) -> SniffRecord:
        decoded = decode_packet(packet, self.model)
        self.names.robot_packet(packet.type, decoded)
        if isinstance(decoded, Sync2) and self.forced is None:
            self.model, _ = model_for_subclass(decoded.subclass)
            decoded = decode_packet(packet, self.model)
        line = packet_line(decoded) if self._text else None
        if isinstance(decoded, Sip):
            self.summary.counts["rx"]["SIP"] += 1
            text = decoded.json_text(f'"t":{ev.t!r},"dir":"rx",') if self._json else None
            return SniffRecord(ev.t, "rx", "SIP", None, line, packet.wire, text)
        obj: dict[str, Any] | None = None
        if self._json:
            obj = {"t": ev.t, "dir": "rx", **decoded.to_json()}
            name = str(obj.get("type", "raw")).upper()
        else:
            name = str(decoded.to_json().get("type", "raw")).upper()
        self.summary.counts["rx"][name] += 1
        return SniffRecord(ev.t, "rx", name, obj, line, packet.wire)


class TrafficPrinter:
    """Shows decoded traffic: applies the filters, hands each shown record to the output, and
    records every event (shown or not) to a capture."""

    def __init__(self, decoder: SniffDecoder, *, emit_json: Callable[[Any], None], emit_line: Callable[[str], None],
                 wanted: set[str] | None = None, direction: str | None = None, count: int | None = None,
                 raw: bool = False, json_out: bool = False, junk: bool = True, capture: Any = None) -> None:
        self.decoder, self.wanted, self.direction = decoder, wanted or set(), direction
        self.count, self.raw, self.json_out, self.junk, self.capture = count, raw, json_out, junk, capture
        self.emit_json, self.emit_line = emit_json, emit_line
        decoder.shows(json_out)
        self.shown = 0
        self.t0: float | None = None

    @property
    def done(self) -> bool:
        return self.count is not None and self.shown >= self.count

    def handle(self, ev: CaptureEvent) -> None:
        if self.capture:
            self.capture.write_item(ev.t, ev.direction, ev.item)
        rec = self.decoder.record(ev)
        if self.done or (self.direction and rec.direction != self.direction):
            return
        if rec.name == "JUNK":
            if not self.junk or self.wanted:
                return
        elif self.wanted and rec.name not in self.wanted:
            return
        self.shown += 1
        if self.json_out:
            if rec.json is not None:  # written out already: "hex", with --raw, is its last key
                self.emit_line(rec.json[:-1] + f',"hex":"{rec.wire.hex(" ").upper()}"}}' if self.raw else rec.json)
                return
            assert rec.obj is not None
            self.emit_json({**rec.obj, "hex": rec.wire.hex(" ").upper()} if self.raw else rec.obj)
            return
        self.t0 = rec.t if self.t0 is None else self.t0
        line = f"{rec.t - self.t0:9.3f} {rec.direction} {rec.line}"
        self.emit_line(line + (f"  [{rec.wire.hex(' ').upper()}]" if self.raw else ""))
