"""Runtime latency: command-to-wire (send() called → bytes arrive at the robot) and SIP-to-listener
(the robot writes a SIP → a listener is called), medians and p99, over TCP on 127.0.0.1."""

from __future__ import annotations

import select
import socket
import threading
import time

from arosctl.protocol.commands import encode
from arosctl.protocol.models import get_model
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.sim.firmware import SimFirmware
from arosctl.sim.world import builtin_world
from bench.common import Row, median, p99


class _TimedRobot:
    """The simulated firmware behind a socket, stamping when each packet arrives and leaves."""

    def __init__(self) -> None:
        self.fw = SimFirmware(get_model("p3dx-sh"), builtin_world(), seed=1)
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(1)
        self.port = f"tcp://127.0.0.1:{self.listener.getsockname()[1]}"
        self.received: list[tuple[float, bytes]] = []
        self.sip_sent: list[tuple[float, bytes]] = []
        self.stop = threading.Event()
        self.t0 = time.perf_counter()
        self.thread = threading.Thread(target=self._serve, name="arosctl-bench-peer", daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        conn, _ = self.listener.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        rx = PacketParser()
        while not self.stop.is_set():
            ready, _, _ = select.select([conn], [], [], 0.005)
            now = time.perf_counter()
            if ready:
                data = conn.recv(65536)
                if not data:
                    break
                for item in rx.feed(data):
                    if isinstance(item, Packet):
                        self.received.append((now, item.wire))
                self.fw.receive_data(data, now - self.t0)
            self.fw.advance(time.perf_counter() - self.t0)
            out = self.fw.data_to_send()
            if out:
                sips = [p.wire for p in PacketParser().feed(out) if isinstance(p, Packet) and p.type in (0x32, 0x33)]
                stamp = time.perf_counter()
                conn.sendall(out)
                self.sip_sent += [(stamp, w) for w in sips]
        conn.close()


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
    from arosctl.links.resolve import open_link, parse_port
    from arosctl.protocol import session as s
    from arosctl.runtime.robot import Robot

    peer = _TimedRobot()
    robot = Robot(open_link(parse_port(peer.port)), s.SessionOptions())
    robot.connect(timeout=5)
    heard: list[tuple[float, bytes]] = []
    robot.add_listener(lambda ev: heard.append((time.perf_counter(), ev.event.packet.wire))
                       if isinstance(ev.event, s.PacketReceived) and ev.event.packet.type in (0x32, 0x33) else None)
    n = 200 if quick else 1000
    calls: list[tuple[float, bytes]] = []
    for i in range(n):
        wire = encode("VEL", i % 500)
        t = time.perf_counter()
        robot.send_packet(wire)
        calls.append((t, wire))
        time.sleep(0.002)  # a paced command stream, as a teleop loop would send it
    time.sleep(0.2)
    robot.close()
    peer.stop.set()
    peer.thread.join(timeout=2)
    cmd_lat = _delays(calls, peer.received)
    sip_lat = _delays(peer.sip_sent, heard)
    rows = []
    for label, values in (("command-to-wire", cmd_lat), ("SIP-to-listener", sip_lat)):
        if not values:
            continue
        ms = [v * 1000 for v in values]
        rows.append(Row(f"{label} median", median(ms), "ms", "", f"{len(ms)} samples"))
        rows.append(Row(f"{label} p99", p99(ms), "ms", "< 5 ms", "", p99(ms) < 5))
    return rows
