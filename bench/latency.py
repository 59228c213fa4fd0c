"""Runtime latency: command-to-wire (send() called → bytes arrive at the robot) and SIP-to-listener
(the robot writes a SIP → a listener is called), medians and p99, over TCP on 127.0.0.1.

These are host-side figures on loopback: the time arosctl itself adds. A real serial link adds
the wire time of every byte (10 bits each at 8N1), stated beside the rows. The simulated robot
sends its SIPs ten times faster than the firmware's 100 ms cycle, so that a run collects enough
of them (at least 300) for a p99 that is not just the maximum."""

from __future__ import annotations

import threading
import time

import arosctl.sim.firmware as firmware
from arosctl.links.base import LinkClosed
from arosctl.links.listen import Acceptor
from arosctl.protocol.commands import encode
from arosctl.protocol.models import get_model
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.sim.firmware import SimFirmware
from arosctl.sim.world import builtin_world
from bench.common import Row, median, p99

MIN_SAMPLES = 300
FAST_SIP_CYCLE_S = 0.01


def wire_ms(n_bytes: int, baud: int) -> float:
    """How long `n_bytes` take on a serial line at `baud` (8N1: 10 bits a byte)."""
    return n_bytes * 10 / baud * 1000


def wire_note(what: str, n_bytes: int) -> str:
    return (f"+ wire on serial: {n_bytes}-byte {what} {wire_ms(n_bytes, 9600):.0f} ms at 9600 baud, "
            f"{wire_ms(n_bytes, 115200):.1f} ms at 115200")


class _TimedRobot:
    """The simulated firmware behind a socket, stamping when each packet arrives and leaves."""

    def __init__(self) -> None:
        self.fw = SimFirmware(get_model("p3dx-sh"), builtin_world(), seed=1)
        self.listener = Acceptor("127.0.0.1:0")
        self.port = self.listener.url
        self.received: list[tuple[float, bytes]] = []
        self.sip_sent: list[tuple[float, bytes]] = []
        self.stop = threading.Event()
        self.t0 = time.perf_counter()
        self.thread = threading.Thread(target=self._serve, name="arosctl-bench-peer", daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        conn = self.listener.accept()
        assert conn is not None
        rx = PacketParser()
        while not self.stop.is_set():
            try:
                data = conn.read(65536, 0.005)
            except LinkClosed:
                break
            now = time.perf_counter()
            if data:
                for item in rx.feed(data):
                    if isinstance(item, Packet):
                        self.received.append((now, item.wire))
                self.fw.receive_data(data, now - self.t0)
            self.fw.advance(time.perf_counter() - self.t0)
            out = self.fw.data_to_send()
            if out:
                sips = [p.wire for p in PacketParser().feed(out) if isinstance(p, Packet) and p.type in (0x32, 0x33)]
                stamp = time.perf_counter()
                conn.write(out)
                self.sip_sent += [(stamp, w) for w in sips]
        conn.close()
        self.listener.close()


def _delays(starts: list[tuple[float, bytes]], ends: list[tuple[float, bytes]]) -> list[float]:
    """Pair each packet's start with its next arrival of the same bytes; the delays in seconds."""
    arrivals: dict[bytes, list[float]] = {}
    for t, wire in ends:
        arrivals.setdefault(wire, []).append(t)
    out = []
    for t, wire in starts:
        times = arrivals.get(wire)
        if times:
            out.append(times.pop(0) - t)
    return out


def run(quick: bool = False) -> list[Row]:
    normal_cycle = firmware.SIP_CYCLE_S
    firmware.SIP_CYCLE_S = FAST_SIP_CYCLE_S  # 100 SIPs a second: enough samples in a few seconds
    try:
        return _measure(quick)
    finally:
        firmware.SIP_CYCLE_S = normal_cycle


def _measure(quick: bool) -> list[Row]:
    from arosctl.links.resolve import open_link, parse_port
    from arosctl.protocol import session as s
    from arosctl.runtime.robot import LiveRobot

    peer = _TimedRobot()
    robot = LiveRobot(open_link(parse_port(peer.port)), s.SessionOptions())
    heard: list[tuple[float, bytes]] = []
    # Listening from before OPEN: every SIP sent is heard, so pairing the same bytes in order
    # (a still robot's SIPs are all alike) cannot slip by one.
    robot.add_listener(lambda ev: heard.append((time.perf_counter(), ev.event.packet.wire))
                       if isinstance(ev.event, s.PacketReceived) and ev.event.packet.type in (0x32, 0x33) else None)
    robot.connect(timeout=5)
    n = MIN_SAMPLES if quick else 1000
    calls: list[tuple[float, bytes]] = []
    for i in range(n):
        wire = encode("VEL", i % 500)
        t = time.perf_counter()
        robot.send_packet(wire)
        calls.append((t, wire))
        time.sleep(0.002)  # a paced command stream, as a teleop loop would send it
    deadline = time.monotonic() + 30
    while (len(heard) < MIN_SAMPLES + 10 or len(peer.received) < len(calls)) and time.monotonic() < deadline:
        time.sleep(0.05)
    robot.close()
    peer.stop.set()
    peer.thread.join(timeout=2)
    cmd_lat = _delays(calls, peer.received)
    sip_lat = _delays(peer.sip_sent, heard)
    sip_bytes = len(peer.sip_sent[-1][1]) if peer.sip_sent else 50  # (the first, at OPEN, carries no sonar yet)
    rows = []
    for label, values, note in (("command-to-wire", cmd_lat, wire_note("VEL", len(encode("VEL", 0)))),
                                ("SIP-to-listener", sip_lat, wire_note("SIP", 50)
                                 + (f" (these SIPs: {sip_bytes} bytes)" if sip_bytes != 50 else ""))):
        if not values:
            continue
        ms = [v * 1000 for v in values]
        rows.append(Row(f"{label} median (host-side, loopback)", median(ms), "ms", "", f"{len(ms)} samples; {note}"))
        rows.append(Row(f"{label} p99 (host-side, loopback)", p99(ms), "ms", "< 5 ms",
                        f"{len(ms)} samples" + ("" if len(ms) >= MIN_SAMPLES else f" (fewer than {MIN_SAMPLES})"),
                        p99(ms) < 5))
    return rows
