"""`arosctl serve`: a client's handshake through serve, `status --json` through serve over a
9600-baud serial robot against `status` direct on the same line, and the time serve adds to
each SIP when it fans out to 20 clients.

The 9600-baud line is emulated: the simulator serves a pty, and a relay between it and a second
pty (the "serial port" the commands open) passes the bytes both ways at 960 bytes a second."""

from __future__ import annotations

import os
import selectors
import socket
import subprocess
import threading
import time

from bench.common import Row, arosctl_cmd, median, p99

LINE_BYTES_S = 960.0  # 9600 baud, 8N1
HANDSHAKE_TARGET_MS = 20.0
FANOUT_TARGET_MS = 5.0
FANOUT_CLIENTS = 20
MIN_SIPS = 300


def run(quick: bool = False) -> list[Row]:
    return [*_handshake(quick), *_status_over_serial(quick), *_fanout(quick)]


# ---- a client's handshake, through serve on an in-process sim:// robot -------------------------


class _Serve:
    """serve's hub around a sim:// robot, in this process, listening on a free port."""

    def __init__(self, port: str = "sim://?seed=1") -> None:
        from arosctl.links.listen import Acceptor
        from arosctl.runtime.connect import ConnectSettings, start_robot
        from arosctl.serve.hub import ServeHub

        self.robot = start_robot(ConnectSettings(port=port), lambda _m: None)
        self.first_seen: dict[bytes, float] = {}
        self.robot.add_listener(self._seen)  # before the hub's: the time serve has the SIP
        self.hub = ServeHub(self.robot, lambda _note: None)
        listener = Acceptor.tcp("127.0.0.1", 0, backlog=32, send_timeout=0.0)
        self.hub.add_acceptor(listener)
        self.address = listener.address
        self.hub.start()

    def _seen(self, ev) -> None:
        from arosctl.protocol import session as s

        e = ev.event
        if isinstance(e, s.PacketReceived) and e.packet.type in (0x32, 0x33):
            self.first_seen.setdefault(e.packet.wire, time.perf_counter())

    def close(self) -> None:
        self.hub.stop()
        self.robot.close()


def _handshake(quick: bool) -> list[Row]:
    from arosctl.links.resolve import open_link, parse_port
    from arosctl.protocol.session import SessionOptions
    from arosctl.runtime.robot import LiveRobot

    served = _Serve()
    times = []
    try:
        for _ in range(10 if quick else 40):
            client = LiveRobot(open_link(parse_port(served.address)), SessionOptions())
            t0 = time.perf_counter()
            client.connect(timeout=5)  # SYNC0/1/2, OPEN, CONFIG: connected
            times.append(time.perf_counter() - t0)
            client.close()
    finally:
        served.close()
    ms = median(times) * 1000
    return [Row("serve: a client's handshake (SYNC0-2, OPEN, CONFIG)", ms, "ms", f"< {HANDSHAKE_TARGET_MS:g} ms",
                f"median of {len(times)}; p99 {p99(times) * 1000:.1f} ms", ms < HANDSHAKE_TARGET_MS)]


# ---- status --json over a 9600-baud line: through serve, and direct -------------------------------


class _PacedLine:
    """A robot (the simulator on a pty) behind a 9600-baud line: `path` is the line's far end."""

    def __init__(self) -> None:
        from arosctl.links.listen import PtyLink
        from arosctl.sim.factory import SimSpec, make_robot
        from arosctl.sim.server import SimServer

        self.server = SimServer()
        ep = self.server.add_pty(make_robot(SimSpec(seed=1), now=0.0))
        self.server.start()
        assert ep.pty_path is not None
        self._robot_fd = os.open(ep.pty_path, os.O_RDWR | os.O_NOCTTY)
        import tty

        tty.setraw(self._robot_fd)  # no echo, no line discipline: bytes as they are, both ways
        self._port = PtyLink()  # the serial port the commands open
        self.path = self._port.path
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._relay, args=(a, b), daemon=True, name="bench-line")
                         for a, b in ((self._port.fileno(), self._robot_fd), (self._robot_fd, self._port.fileno()))]
        for t in self._threads:
            t.start()

    def _relay(self, src: int, dst: int) -> None:
        sel = selectors.DefaultSelector()
        sel.register(src, selectors.EVENT_READ)
        while not self._stop.is_set():
            if not sel.select(0.1):
                continue
            try:
                data = os.read(src, 64)
            except OSError:
                time.sleep(0.01)  # the far end is not open just now
                continue
            for i in range(len(data)):  # byte by byte, at the line's rate
                t0 = time.perf_counter()
                try:
                    os.write(dst, data[i:i + 1])
                except OSError:
                    break
                wait = 1 / LINE_BYTES_S - (time.perf_counter() - t0)
                if wait > 0:
                    time.sleep(wait)

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2)
        os.close(self._robot_fd)
        self._port.close()
        self.server.stop()


def _status_over_serial(quick: bool) -> list[Row]:
    runs = 3 if quick else 7
    line = _PacedLine()
    try:
        direct, direct_failed = _time(arosctl_cmd("status", "--json", "-q", "--port", line.path), runs)
        serve = subprocess.Popen(arosctl_cmd("serve", "-q", "--port", line.path, "--listen", "127.0.0.1:0"),
                                 stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        try:
            assert serve.stdout is not None
            address = serve.stdout.readline().strip()
            shared, shared_failed = _time(arosctl_cmd("status", "--json", "-q", "--port", address), runs)
        finally:
            serve.terminate()
            serve.wait(timeout=20)
    finally:
        line.close()
    ratio = median(shared) / median(direct)
    return [
        Row("status --json direct, 9600-baud line", median(direct) * 1000, "ms", "",
            f"median of {len(direct)}" + (f"; {direct_failed} run(s) failed" if direct_failed else "")),
        Row("status --json through serve, same line", median(shared) * 1000, "ms", "≤ 0.5 × direct",
            f"median of {len(shared)}; {ratio:.2f} × direct" + (f"; {shared_failed} failed" if shared_failed else ""),
            ratio <= 0.5),
    ]


def _time(cmd: list[str], runs: int) -> tuple[list[float], int]:
    """The times of the runs that succeeded, and how many did not (a handshake lost on the
    emulated line, which a loaded machine sometimes makes: counted and shown, not hidden)."""
    times, failed = [], 0
    for _ in range(runs):
        t0 = time.perf_counter()
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
        if result.returncode == 0:
            times.append(time.perf_counter() - t0)
        else:
            failed += 1
    if not times:
        raise RuntimeError(f"{' '.join(cmd)}: every run failed")
    return times, failed


# ---- SIP fan-out to 20 clients -----------------------------------------------------------------------


def _fanout(quick: bool) -> list[Row]:
    import json
    import sys

    # The robot and the 20 clients each in a process of their own (50 SIPs a second): only serve
    # is in this one, so what is timed is what serve adds, not this interpreter's other work.
    sim = subprocess.Popen(arosctl_cmd("sim", "--listen", "127.0.0.1:0", "-q", "--speed", "5", "--seed", "1"),
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert sim.stdout is not None
    served = _Serve(sim.stdout.readline().strip())
    wanted = MIN_SIPS if quick else 2 * MIN_SIPS
    try:
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        clients = subprocess.run([sys.executable, "-m", "bench.serve", served.address, str(wanted)], cwd=root,
                                 capture_output=True, text=True, timeout=120, check=True)
    finally:
        served.close()
        sim.terminate()
        sim.wait(timeout=10)
    arrived = {bytes.fromhex(w): t for w, t in json.loads(clients.stdout).items()}
    added = [t - served.first_seen[w] for w, t in arrived.items() if w in served.first_seen]
    worst = p99(added) * 1000
    return [Row(f"serve: SIP fan-out to {FANOUT_CLIENTS} clients (added, p99)", worst, "ms",
                f"< {FANOUT_TARGET_MS:g} ms", f"{len(added)} SIPs; median {median(added) * 1000:.2f} ms",
                worst < FANOUT_TARGET_MS)]


def _clients(address: str, wanted: int) -> dict[str, float]:
    """20 clients of serve at `address`: for each SIP all of them got, when the last one got it."""
    from arosctl.protocol.commands import encode
    from arosctl.protocol.packet import Packet, PacketParser

    socks, parsers = [], []
    arrived: dict[bytes, list[float]] = {}
    host, port = address.rsplit(":", 1)
    for _ in range(FANOUT_CLIENTS):
        sock = socket.create_connection((host, int(port)))
        sock.sendall(b"".join(encode(n) for n in ("SYNC0", "SYNC1", "SYNC2")) + encode("OPEN", 1))
        sock.setblocking(False)
        socks.append(sock)
        parsers.append(PacketParser())
    sel = selectors.DefaultSelector()
    for i, sock in enumerate(socks):
        sel.register(sock, selectors.EVENT_READ, i)
    start = last_pulse = time.perf_counter()
    complete: dict[str, float] = {}
    while time.perf_counter() - start < 60 and len(complete) < wanted:
        for key, _mask in sel.select(0.1):
            t = time.perf_counter()
            i = key.data
            for item in parsers[i].feed(socks[i].recv(65536)):
                if isinstance(item, Packet) and item.type in (0x32, 0x33):
                    times = arrived.setdefault(item.wire, [])
                    times.append(t)
                    if len(times) == FANOUT_CLIENTS:
                        complete[item.wire.hex()] = t
                    elif len(times) > FANOUT_CLIENTS:  # the same bytes twice (a still robot): not one SIP
                        complete.pop(item.wire.hex(), None)
        if time.perf_counter() - last_pulse > 0.3:  # the clients' keep-alive
            last_pulse = time.perf_counter()
            for sock in socks:
                sock.sendall(encode("PULSE"))
    for sock in socks:
        sock.close()
    return complete


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(_clients(sys.argv[1], int(sys.argv[2]))))
