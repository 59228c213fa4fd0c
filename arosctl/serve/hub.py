"""The threads and sockets around the serve core: clients in through `links.listen`, the robot
through a runtime `LiveRobot`.

One loop (`serve_forever`, on the caller's thread, so that a signal ends it) accepts clients on
every acceptor, reads them, feeds the core, runs its timers and carries out its actions. What
the robot sends comes in on the `LiveRobot`'s own I/O thread, as a listener's events, and is fanned
out from there at once. Both go through one lock, so the core sees one event at a time. A client
that reads nothing of what it is sent is dropped (`send_timeout=0`), never waited for; a pty is
a serial line, which stays up for whoever opens it next, so what nobody reads there is lost, as
on a real line.
"""

from __future__ import annotations

import ipaddress
import os
import threading
import time
from collections.abc import Callable, Sequence

from arosctl.errors import LinkLost
from arosctl.links.base import LinkClosed
from arosctl.links.listen import Acceptor, PtyLink
from arosctl.links.loop import SelectorLoop
from arosctl.links.tcp import TcpLink
from arosctl.protocol import session as s
from arosctl.protocol.commands import encode
from arosctl.protocol.server_session import WATCHDOG_S, ServerIdentity
from arosctl.runtime.robot import LiveRobot, RobotEvent
from arosctl.serve.core import HangUp, Note, ServeCore, ToClient, ToRobot

Network = ipaddress.IPv4Network | ipaddress.IPv6Network


def allowed(host: str, networks: Sequence[Network]) -> bool:
    """Whether a client from `host` may connect: anyone when no network is named, else one from
    a named network or from this machine."""
    if not networks:
        return True
    address = ipaddress.ip_address(host.split("%")[0])
    address = getattr(address, "ipv4_mapped", None) or address
    return address.is_loopback or any(address in net for net in networks)


def robot_watchdog_s(robot: LiveRobot) -> float:
    config = robot.config
    return config.watchdog_ms / 1000 if config is not None and config.watchdog_ms else WATCHDOG_S


class ServeHub(SelectorLoop):
    thread_name = "arosctl-serve"

    def __init__(self, robot: LiveRobot, on_note: Callable[[Note], None], *, allow: Sequence[Network] = (),
                 clock: Callable[[], float] = time.monotonic) -> None:
        ident = robot.identity
        if ident is None:
            raise ValueError("serve needs a robot that has been identified")
        super().__init__()
        self.core = ServeCore(ServerIdentity(ident.name, ident.robot_class, ident.subclass), simulator=robot.is_simulator,
                              watchdog_s=robot_watchdog_s(robot))
        self.robot = robot
        self.allow = tuple(allow)
        self.failure: LinkLost | None = None
        self._note, self._clock = on_note, clock
        self._lock = threading.RLock()
        self._links: dict[int, TcpLink | PtyLink] = {}
        self.acceptors: list[Acceptor] = []
        self._closed = False
        self._remove = robot.add_listener(self._on_robot_event)
        # The handshake's CONFIG came before this listener: ask again, for the clients' CONFIG.
        self._to_robot(encode("CONFIG", 1))

    # ---- clients' ways in ----------------------------------------------------------------------

    def add_acceptor(self, acceptor: Acceptor) -> None:
        """Serve the clients of `acceptor` (a TCP one: `Acceptor.tcp(..., send_timeout=0)`)."""
        self.acceptors.append(acceptor)
        self.register(acceptor.fileno(), ("accept", acceptor))

    def add_pty(self, symlink: str | None = None) -> PtyLink:
        """A pty whose path (or `symlink`) a client opens as a serial port."""
        pty = PtyLink(symlink)
        os.set_blocking(pty.fileno(), False)
        with self._lock:
            cid = self.core.client_connected(pty.symlink or pty.path, self._clock(), serial_line=True)
            self._links[cid] = pty
        self.register(pty.fileno(), ("client", cid))
        self._carry_out()
        return pty

    # ---- running -------------------------------------------------------------------------------

    def serve_forever(self) -> None:
        """Serve until `stop()` or the robot's link is lost (`LinkLost` is raised then)."""
        try:
            while not self.stopping and self.failure is None:
                with self._lock:
                    deadline = self.core.next_deadline()
                wait = 0.5 if deadline is None else min(0.5, max(0.0, deadline - self._clock()))
                for kind, what in self.ready(wait):
                    if kind == "accept":
                        self._accept(what)
                    else:
                        self._read(what)
                with self._lock:
                    self.core.tick(self._clock())
                self._carry_out()
        finally:
            self.close()
        if self.failure is not None:
            raise self.failure

    def _run_in_thread(self) -> None:
        try:
            self.serve_forever()
        except LinkLost:
            pass  # kept in `failure`

    # ---- I/O -----------------------------------------------------------------------------------

    def _accept(self, acceptor: Acceptor) -> None:
        link = acceptor.accept(0)
        if not isinstance(link, TcpLink):
            return
        if not allowed(link.host, self.allow):
            link.close()
            self._note(Note(link.address, "refused", "not in --allow"))
            return
        with self._lock:
            cid = self.core.client_connected(link.address, self._clock())
            self._links[cid] = link
        self.register(link.fileno(), ("client", cid))
        self._carry_out()

    def _read(self, cid: int) -> None:
        link = self._links.get(cid)
        if link is None:
            return
        try:
            data = link.read(65536, 0)
        except LinkClosed:
            self._gone(cid)
            return
        if data:
            with self._lock:
                self.core.client_data(cid, data, self._clock())
            self._carry_out()

    def _gone(self, cid: int) -> None:
        self._close_link(cid)
        with self._lock:
            self.core.client_gone(cid, self._clock())
        self._carry_out()

    def _close_link(self, cid: int) -> None:
        link = self._links.pop(cid, None)
        if link is None:
            return
        self.unregister(link.fileno())
        try:
            link.close()
        except OSError:
            pass

    def _carry_out(self) -> None:
        """Do what the core asked, in order, until it asks nothing more."""
        with self._lock:
            while actions := self.core.actions():
                for action in actions:
                    if isinstance(action, ToClient):
                        self._to_client(action.client, action.data)
                    elif isinstance(action, ToRobot):
                        self._to_robot(action.wire)
                    elif isinstance(action, HangUp):
                        self._close_link(action.client)
                    else:
                        self._note(action)

    def _to_client(self, cid: int, data: bytes) -> None:
        link = self._links.get(cid)
        if link is None:
            return
        try:
            link.write(data)
        except LinkClosed as exc:
            if isinstance(link, TcpLink):  # (nobody reading a pty: a serial line drops the bytes too)
                self._close_link(cid)
                self.core.client_gone(cid, self._clock())
                self._note(Note(self.core.label(cid), "hung-up", str(exc)))

    def _to_robot(self, wire: bytes) -> None:
        if self.failure is not None:
            return
        try:
            self.robot.send_packet(wire)
        except LinkLost as exc:
            self.failure = exc
            self.wake()

    def _on_robot_event(self, ev: RobotEvent) -> None:
        """On the robot's I/O thread: its packets go out to the clients at once."""
        event = ev.event
        if isinstance(event, s.PacketReceived):
            with self._lock:
                self.core.robot_packet(event.packet.wire)
                self._carry_out()
        elif isinstance(event, s.ConnectionLost):
            self.failure = LinkLost(f"link lost: {event.reason}", "check the cable / that the robot is powered")
            self.wake()

    def close(self) -> None:
        """Let go of every client, acceptor and pty (a pty's symlink too); idempotent. `serve_forever`
        ends so; whoever made the hub calls it too, for a way out before that (a signal, an error)."""
        if self._closed:
            return
        self._closed = True
        self._remove()
        with self._lock:
            for cid in list(self._links):
                self._close_link(cid)
            for acceptor in self.acceptors:
                self.unregister(acceptor.fileno())
                acceptor.close()
            self.acceptors.clear()
        self.close_selector()

    def _shutdown(self) -> None:  # the loop's `stop()` ends here, as `serve_forever` does
        self.close()
