"""Serve simulated robots over TCP and pseudo-terminals, all from one thread.

One selector loop owns every listening socket, client connection and pty: it reads, feeds each
robot's firmware, advances every robot to the current simulation time (`--speed` scales wall
time) and writes what the firmware produced. One robot per TCP port (8101, 8102, … for
`--robots N`), one client per robot at a time; a second client is refused at once with a
`busy_line` naming the first. A client that disconnects without CLOSE leaves the robot stopped
and ready for the next one. Listeners bind 127.0.0.1 unless told otherwise.
"""

from __future__ import annotations

import os
import selectors
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from arosctl.sim.firmware import SimFirmware

Log = Callable[[str], None]


class SimClock:
    """Simulation time: wall time since start × speed."""

    def __init__(self, speed: float = 1.0) -> None:
        self.speed = speed
        self._t0 = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self._t0) * self.speed

    def wall_delay(self, sim_seconds: float) -> float:
        return max(0.0, sim_seconds / self.speed)


@dataclass
class Endpoint:
    """One simulated robot and how it is reached."""

    robot: SimFirmware
    label: str
    listener: socket.socket | None = None
    client: socket.socket | None = None
    pty_master: int | None = None
    pty_slave: int | None = None
    pty_path: str | None = None
    link_path: str | None = None
    log_seen: int = field(default=0)
    client_addr: str = ""


def busy_line(holder: str) -> bytes:
    """What a second client of a simulated robot reads before the simulator hangs up (see
    `links.base.BUSY_PREFIX`: the client recognises it as the first bytes of a connection)."""
    from arosctl.links.base import BUSY_PREFIX

    return BUSY_PREFIX + f" {holder}\r\n".encode("ascii")


class SimServer:
    def __init__(self, clock: SimClock | None = None, log: Log | None = None) -> None:
        self.clock = clock or SimClock()
        self.log = log or (lambda _m: None)
        self.endpoints: list[Endpoint] = []
        self._sel = selectors.DefaultSelector()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._sel.register(self._wake_r, selectors.EVENT_READ, ("wake", None))
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.exit_code: int | None = None

    # ---- endpoints ---------------------------------------------------------------------------------

    def add_tcp(self, robot: SimFirmware, host: str = "127.0.0.1", port: int = 8101) -> Endpoint:
        from arosctl.links.listen import listening_socket

        listener = listening_socket(host, port, backlog=4)
        listener.setblocking(False)
        ep = Endpoint(robot, f"{host}:{listener.getsockname()[1]}", listener=listener)
        self._sel.register(listener, selectors.EVENT_READ, ("accept", ep))
        self._add(ep)
        return ep

    def add_pty(self, robot: SimFirmware, link: str | None = None) -> Endpoint:
        from arosctl.links.listen import open_pty

        master, slave, path = open_pty()
        os.set_blocking(master, False)
        ep = Endpoint(robot, path, pty_master=master, pty_slave=slave, pty_path=path)
        if link:
            if os.path.islink(link):
                os.unlink(link)
            os.symlink(path, link)
            ep.link_path = link
        self._sel.register(master, selectors.EVENT_READ, ("pty", ep))
        self._add(ep)
        return ep

    def _add(self, ep: Endpoint) -> None:
        ep.robot.on_exit = self._exit_requested
        self.endpoints.append(ep)

    @property
    def tcp_port(self) -> int:
        """The first TCP endpoint's port (for tests that bind port 0)."""
        ep = next(e for e in self.endpoints if e.listener is not None)
        assert ep.listener is not None
        return int(ep.listener.getsockname()[1])

    # ---- running -----------------------------------------------------------------------------------

    def start(self) -> SimServer:
        """Run the loop in a background thread (tests, in-process use)."""
        self._thread = threading.Thread(target=self.serve_forever, name="arosctl-sim-server", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        self._shutdown()

    def __enter__(self) -> SimServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def serve_forever(self) -> None:
        try:
            while not self._stop.is_set():
                now = self.clock.now()
                deadlines = [d for d in (ep.robot.next_deadline() for ep in self.endpoints) if d is not None]
                timeout = 0.5 if not deadlines else min(0.5, self.clock.wall_delay(min(deadlines) - now))
                for key, _mask in self._sel.select(timeout):
                    kind, ep = key.data
                    if kind == "wake":
                        try:
                            self._wake_r.recv(64)
                        except OSError:
                            pass
                    elif kind == "accept":
                        self._accept(ep)
                    elif kind == "client":
                        self._read_client(ep)
                    elif kind == "pty":
                        self._read_pty(ep)
                now = self.clock.now()
                for ep in self.endpoints:
                    ep.robot.advance(now)
                    self._flush(ep)
                    self._drain_log(ep)
        finally:
            if self._thread is None:
                self._shutdown()

    def _exit_requested(self, code: int) -> None:
        self.log("sim: SIM_EXIT received, shutting down")
        self.exit_code = code
        self._stop.set()

    # ---- I/O -----------------------------------------------------------------------------------

    def _accept(self, ep: Endpoint) -> None:
        assert ep.listener is not None
        try:
            conn, addr = ep.listener.accept()
        except BlockingIOError:
            return
        if ep.client is not None:
            self._refuse(ep, conn, f"{addr[0]}:{addr[1]}")
            return
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        ep.client = conn
        ep.client_addr = f"{addr[0]}:{addr[1]}"
        self._sel.register(conn, selectors.EVENT_READ, ("client", ep))
        self.log(f"sim: {ep.label}: client connected from {ep.client_addr}")

    def _refuse(self, ep: Endpoint, conn: socket.socket, who: str) -> None:
        """One client per robot: a second one is told at once who holds it, then hung up on (a
        real robot's serial port has one end too; waiting in the backlog looked like a dead robot)."""
        try:
            conn.setblocking(True)
            conn.settimeout(0.5)
            conn.sendall(busy_line(ep.client_addr))
        except OSError:
            pass
        finally:
            conn.close()
        number = self.endpoints.index(ep) + 1
        self.log(f"sim: robot {number} busy: refused {who} (held by {ep.client_addr})")

    def _drop_client(self, ep: Endpoint, why: str) -> None:
        if ep.client is None:
            return
        self._sel.unregister(ep.client)
        try:
            ep.client.close()
        except OSError:
            pass
        ep.client = None
        ep.robot.client_gone()
        self._drain_log(ep)
        self.log(f"sim: {ep.label}: client disconnected ({why})")

    def _read_client(self, ep: Endpoint) -> None:
        assert ep.client is not None
        try:
            data = ep.client.recv(65536)
        except BlockingIOError:
            return
        except OSError as exc:
            self._drop_client(ep, str(exc))
            return
        if not data:
            self._drop_client(ep, "closed by the client")
            return
        ep.robot.receive_data(data, self.clock.now())
        self._flush(ep)
        if ep.robot.closed_by_client:
            ep.robot.closed_by_client = False
            if ep.robot.options.close_link_on_close:
                self._drop_client(ep, "CLOSE")

    def _read_pty(self, ep: Endpoint) -> None:
        assert ep.pty_master is not None
        try:
            data = os.read(ep.pty_master, 65536)
        except BlockingIOError:
            return
        except OSError:
            return  # no client has the slave open right now
        ep.robot.receive_data(data, self.clock.now())
        ep.robot.closed_by_client = False  # a serial line stays up after CLOSE
        self._flush(ep)

    def _flush(self, ep: Endpoint) -> None:
        data = ep.robot.data_to_send()
        if not data:
            return
        if ep.client is not None:
            try:
                ep.client.sendall(data)
            except OSError as exc:
                self._drop_client(ep, str(exc))
        elif ep.pty_master is not None:
            try:
                os.write(ep.pty_master, data)
            except OSError:
                pass  # nobody reading: a real serial line drops the bytes too

    def _drain_log(self, ep: Endpoint) -> None:
        log = ep.robot.log
        if len(log) > ep.log_seen:
            for line in log[ep.log_seen :]:
                self.log(f"sim: {ep.label}: {line}")
            log.clear()
            ep.log_seen = 0

    def _shutdown(self) -> None:
        for ep in self.endpoints:
            for sock in (ep.client, ep.listener):
                if sock is not None:
                    try:
                        sock.close()
                    except OSError:
                        pass
            ep.client = ep.listener = None
            for fd in (ep.pty_master, ep.pty_slave):
                if fd is not None:
                    try:
                        os.close(fd)
                    except OSError:
                        pass
            ep.pty_master = ep.pty_slave = None
            if ep.link_path and os.path.islink(ep.link_path):
                os.unlink(ep.link_path)
                ep.link_path = None
        for s in (self._wake_r, self._wake_w):
            try:
                s.close()
            except OSError:
                pass
        try:
            self._sel.close()
        except Exception:
            pass
