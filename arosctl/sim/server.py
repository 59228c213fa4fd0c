"""Serve simulated robots over TCP and pseudo-terminals, all from one thread.

One selector loop owns every listener, client link and pty: it reads, feeds each robot's
firmware, advances every robot to the current simulation time (`--speed` scales wall time) and
writes what the firmware produced. Clients are accepted through `links.listen`: one robot per TCP
port (8101, 8102, … for `--robots N`), one client per robot at a time; a second client is turned
away at once with a `listen.busy_line` naming the first. A client that disconnects without CLOSE leaves
the robot stopped and ready for the next one. A TCP client that has not completed the handshake
within 5 s of connecting is hung up on (one that connects and says nothing, or a byte a second,
would hold the robot for good); a client that has a session keeps the robot as long as it stays,
as on a real serial port, where the robot has one end. Acceptors bind 127.0.0.1 unless told
otherwise.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from arosctl.links.base import HungUp, LinkClosed, host_port
from arosctl.links.listen import Acceptor, PtyLink
from arosctl.links.loop import SelectorLoop
from arosctl.links.tcp import TcpLink
from arosctl.protocol.server_session import HANDSHAKE_TIMEOUT_S, Closed
from arosctl.sim.clock import SimClock
from arosctl.sim.firmware import SimFirmware

Log = Callable[[str], None]


@dataclass
class Endpoint:
    """One simulated robot and how it is reached: a TCP listener and the client it has now, or a
    pty, whose link is its one client for good (a serial line stays up after CLOSE)."""

    robot: SimFirmware
    label: str
    listener: Acceptor | None = None
    client: TcpLink | PtyLink | None = None
    serial_line: bool = False
    pty_path: str | None = None
    link_path: str | None = None
    log_seen: int = field(default=0)
    client_addr: str = ""
    arrived_at: float = 0.0  # (wall clock) when the client connected, for the handshake's time limit


class SimServer(SelectorLoop):
    thread_name = "arosctl-sim-server"

    def __init__(self, clock: SimClock | None = None, log: Log | None = None) -> None:
        super().__init__()
        self.clock = clock or SimClock()
        self.log = log or (lambda _m: None)
        self.endpoints: list[Endpoint] = []
        self.exit_code: int | None = None

    # ---- endpoints ---------------------------------------------------------------------------------

    def add_tcp(self, robot: SimFirmware, host: str = "127.0.0.1", port: int = 8101) -> Endpoint:
        """Serve `robot` on HOST:PORT (port 0: any free port); OSError if the address is taken."""
        # One loop serves every robot: a client that reads nothing is dropped, not waited for.
        listener = Acceptor.tcp(host, port, backlog=4, send_timeout=0.0)
        ep = Endpoint(robot, host_port(host, listener.port), listener=listener)
        self.register(listener.fileno(), ("accept", ep))
        self._add(ep)
        return ep

    def add_pty(self, robot: SimFirmware, link: str | None = None) -> Endpoint:
        """Serve `robot` on a new pty (and on `link`, a symlink to it, if given)."""
        pty = PtyLink(link)
        os.set_blocking(pty.fileno(), False)  # bytes nobody reads are dropped, as on a serial line
        ep = Endpoint(robot, pty.path, client=pty, serial_line=True, pty_path=pty.path, link_path=pty.symlink)
        self.register(pty.fileno(), ("client", ep))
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
        return ep.listener.port

    # ---- running -----------------------------------------------------------------------------------

    def serve_forever(self) -> None:
        try:
            while not self.stopping:
                now = self.clock.now()
                deadlines = [d for d in (ep.robot.next_deadline() for ep in self.endpoints) if d is not None]
                timeout = 0.5 if not deadlines else min(0.5, self.clock.wall_delay(min(deadlines) - now))
                timeout = min([timeout, *self._handshake_waits()])
                # Clients before listeners: a client's leaving and the next one's arrival can be
                # seen in one round, and the robot must be free before the newcomer is judged.
                for kind, ep in sorted(self.ready(timeout), key=lambda data: data[0] == "accept"):
                    if kind == "accept":
                        self._accept(ep)
                    elif kind == "client":
                        self._read_client(ep)
                self._drop_stalled_handshakes()
                if self.endpoints:
                    self.clock.advance([ep.robot for ep in self.endpoints])
                for ep in self.endpoints:
                    self._flush(ep)
                    self._drain_log(ep)
        finally:
            if self._thread is None:
                self._shutdown()

    def _exit_requested(self, code: int) -> None:
        self.log("sim: SIM_EXIT received, shutting down")
        self.exit_code = code
        self._stop.set()

    def _handshake_waits(self) -> list[float]:
        """Wall seconds until each TCP client still in its handshake runs out of time."""
        now = time.monotonic()
        return [max(0.0, ep.arrived_at + HANDSHAKE_TIMEOUT_S - now) for ep in self.endpoints
                if ep.client is not None and not ep.serial_line and not ep.robot.session.handshake_done]

    def _drop_stalled_handshakes(self) -> None:
        now = time.monotonic()
        for ep in self.endpoints:
            if ep.client is not None and not ep.serial_line and ep.robot.session.handshake_overdue(ep.arrived_at, now):
                self._drop_client(ep, f"no handshake within {HANDSHAKE_TIMEOUT_S:g} s")

    # ---- I/O -----------------------------------------------------------------------------------

    def _accept(self, ep: Endpoint) -> None:
        assert ep.listener is not None
        if ep.client is not None:
            self._read_client(ep)  # has the holder gone already (its CLOSE or hang-up not yet read)?
        if ep.client is not None:
            self._refuse(ep)
            return
        client = ep.listener.accept(0)
        if client is None:
            return
        ep.client = client
        ep.client_addr = client.description.removeprefix("tcp://")
        ep.arrived_at = time.monotonic()
        self.register(client.fileno(), ("client", ep))
        self.log(f"sim: {ep.label}: client connected from {ep.client_addr}")

    def _refuse(self, ep: Endpoint) -> None:
        """One client per robot: a second one is told at once who holds it, then hung up on (a
        real robot's serial port has one end too; waiting in the backlog looked like a dead robot)."""
        assert ep.listener is not None
        who = ep.listener.turn_away(ep.client_addr)
        if who is not None:
            number = self.endpoints.index(ep) + 1
            self.log(f"sim: robot {number} busy: refused {who} (held by {ep.client_addr})")

    def _drop_client(self, ep: Endpoint, why: str) -> None:
        if ep.client is None:
            return
        self.unregister(ep.client.fileno())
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
            data = ep.client.read(65536, 0)
        except HungUp:
            self._drop_client(ep, "closed by the client")
            return
        except LinkClosed as exc:
            self._drop_client(ep, str(exc))
            return
        if not data:
            return  # nothing after all, or (a pty) no client has the device open right now
        self.clock.advance([ep.robot])
        events = ep.robot.receive_data(data, ep.robot.time)
        self._flush(ep)
        # A serial line stays up after CLOSE; AMRISim hangs up a TCP client that sent it.
        closed = any(isinstance(e, Closed) and e.by_client for e in events)
        if closed and not ep.serial_line and ep.robot.options.close_link_on_close:
            self._drop_client(ep, "CLOSE")

    def _flush(self, ep: Endpoint) -> None:
        data = ep.robot.data_to_send()
        if not data or ep.client is None:
            return
        try:
            ep.client.write(data)
        except LinkClosed as exc:
            if not ep.serial_line:  # nobody reading a pty: a real serial line drops the bytes too
                self._drop_client(ep, str(exc))

    def _drain_log(self, ep: Endpoint) -> None:
        log = ep.robot.log
        if len(log) > ep.log_seen:
            for line in log[ep.log_seen :]:
                self.log(f"sim: {ep.label}: {line}")
            log.clear()
            ep.log_seen = 0

    def _shutdown(self) -> None:
        for ep in self.endpoints:
            for part in (ep.client, ep.listener):
                if part is not None:
                    try:
                        part.close()
                    except OSError:
                        pass
            ep.client = ep.listener = None
            ep.link_path = None
        self.close_selector()
