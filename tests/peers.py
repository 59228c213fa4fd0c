"""Scripted robots for tests: the project's simulated firmware behind a real TCP socket or pty,
recording every packet both ways and able to misbehave on cue (fall silent, stay open, reset)."""

from __future__ import annotations

import os
import termios
import threading
import time
from dataclasses import dataclass, field

from arosctl.links.base import LinkClosed
from arosctl.links.listen import Acceptor
from arosctl.protocol.models import get_model
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.protocol.server_session import Closed
from arosctl.sim.firmware import SimFirmware, SimOptions
from arosctl.sim.world import builtin_world


@dataclass
class Seen:
    t: float
    wire: bytes

    @property
    def type(self) -> int:
        return self.wire[3]


@dataclass
class ScriptedRobot:
    """Serve one client at a time; `mute` drops everything we would send (a dead robot)."""

    model: str = "p3dx-sh"
    transport: str = "tcp"  # or "pty"
    mute: bool = False
    start_open: bool = False  # a robot left open by an earlier client: SIPs before any SYNC
    baud: int | None = None  # (pty) the robot's rate: at any other, neither side hears the other
    world: object = None  # a sim World (default: the built-in room)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str | None = None  # the SYNC2 name (default arosctl-sim's)
    received: list[Seen] = field(default_factory=list)
    sent: list[Seen] = field(default_factory=list)
    raw_sent: bytearray = field(default_factory=bytearray)

    def __post_init__(self) -> None:
        options = SimOptions(name=self.name) if self.name else None
        self.firmware = SimFirmware(get_model(self.model), self.world or builtin_world(), start=self.start, now=0.0,
                                    seed=1, options=options)
        self._t0 = time.monotonic()
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._rx = PacketParser()
        self._tx = PacketParser()
        if self.start_open:
            self.firmware.receive_data(b"".join(_sync_script()), 0.0)
            self.firmware.data_to_send()
        self._listener = Acceptor("127.0.0.1:0" if self.transport == "tcp" else "pty")
        self.port = self._listener.address
        self._pty = self._listener.accept() if self.transport == "pty" else None  # a pty's one client, at once
        if self._pty is not None:
            os.set_blocking(self._pty.fileno(), False)
        self._thread = threading.Thread(target=self._serve, name="arosctl-test-peer", daemon=True)
        self._thread.start()

    def now(self) -> float:
        return time.monotonic() - self._t0

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=3)
        self._listener.close()
        if self._pty is not None:
            self._pty.close()

    def __enter__(self) -> ScriptedRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def wait_until(self, predicate, timeout: float = 5.0) -> bool:
        end = time.monotonic() + timeout
        with self._cond:
            while not predicate(self):
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def names(self) -> list[int]:
        return [s.type for s in self.received]

    # ---- serving ------------------------------------------------------------------------------

    def _serve(self) -> None:
        if self._pty is not None:
            self._pump(self._pty)
            return
        while not self._stop.is_set():
            try:
                client = self._listener.accept(timeout=0.1)
            except OSError:
                return
            if client is None:
                continue
            try:
                self._pump(client)
            finally:
                client.close()
            self.firmware.client_gone()

    def _pump(self, link) -> None:
        while not self._stop.is_set():
            deadline = self.firmware.next_deadline()
            wait = 0.05 if deadline is None else max(0.0, min(0.05, deadline - self.now()))
            try:
                data = link.read(65536, wait)
            except LinkClosed:
                return
            now = self.now()
            if not self._line_speed_matches():
                data = b""
            with self._cond:
                closed = False
                if data:
                    for item in self._rx.feed(data):
                        if isinstance(item, Packet):
                            self.received.append(Seen(now, item.wire))
                    events = self.firmware.receive_data(data, now)
                    closed = any(isinstance(e, Closed) and e.by_client for e in events)
                self.firmware.advance(now)
                out = self.firmware.data_to_send()
                self.firmware.log.clear()
                if out and not self.mute:
                    self.raw_sent += out
                    for item in self._tx.feed(out):
                        if isinstance(item, Packet):
                            self.sent.append(Seen(now, item.wire))
                self._cond.notify_all()
            if out and not self.mute and self._line_speed_matches():
                try:
                    link.write(out)
                except LinkClosed:
                    return
            if self.transport == "tcp" and closed:
                return

    def _line_speed_matches(self) -> bool:
        """A pty's speed is what the client set on its end (the two ends share their settings)."""
        if self.baud is None or self.transport != "pty":
            return True
        try:
            assert self._pty is not None
            return termios.tcgetattr(self._pty.fileno())[4] == getattr(termios, f"B{self.baud}")
        except termios.error:
            return False


def _sync_script() -> list[bytes]:
    from arosctl.protocol.commands import encode

    return [encode("SYNC0"), encode("SYNC1"), encode("SYNC2"), encode("OPEN", 1)]
