"""The answering (robot) side of a session as a sans-IO state machine (PROTOCOL.md §5).

`ClientSession` is the side that connects; this is the side a client connects to: the simulated
firmware has one, and `arosctl serve` one per client. The caller owns the link and the clock.
It feeds received bytes with `receive_data(data, now)`, takes the events one at a time with
`next_event()` (each is handled before the next packet is read, as with h11: a RESET handled by
the caller puts the session back to waiting for SYNC0 before the bytes after it are looked at),
queues its own packets with `send(wire)`, and writes what `data_to_send()` returns (the one source
of bytes out, in order). A link that drops is reported with `connection_lost(now)`. Only this
class changes its phase, in `_set_phase`.

Phases and what moves between them::

    SYNC0 ─SYNC0─▶ SYNC1 ─SYNC1─▶ SYNC2 ─SYNC2─▶ READY ─OPEN─▶ OPEN
      ▲  (while syncing a SYNC0 always restarts the handshake; any other packet, or a SYNC out
      │   of order, is ignored, as on the real controller)
      └──── CLOSE, `reset()` (RESET, MAINTENANCE), `connection_lost()` ◀── READY / OPEN

Each SYNC is echoed; SYNC2 is answered with the robot's name, class and subclass (`ServerIdentity`).
From READY on, every packet is a command: OPEN, CLOSE and PULSE are handled here (they change
the phase or only touch the watchdog); every other command comes out as `CommandReceived`, for
the caller to carry out (the simulator) or pass on (serve). Every command touches the watchdog:
`check_watchdog(now)` reports `WatchdogTripped` once when an open session has had none for
`watchdog_s`, and the next command `WatchdogReleased`. A client that has not finished the
handshake within `HANDSHAKE_TIMEOUT_S` of arriving is one a server may drop (`handshake_overdue`).
"""

from __future__ import annotations

from collections import deque
from enum import Enum
from typing import NamedTuple

from arosctl.protocol import server_packets
from arosctl.protocol.command_table import CommandSpec, lookup_number
from arosctl.protocol.commands import decode_argument
from arosctl.protocol.errors import UnknownCommand
from arosctl.protocol.packet import Junk, Packet, PacketParser, frame

WATCHDOG_S = 2.0  # the controller's default watchdog (PROTOCOL.md §6)
# A client that connects and never completes SYNC0/1/2 (or sends a byte a second) would hold a
# robot forever; a real one completes it in milliseconds, a slow serial line in well under 1 s.
HANDSHAKE_TIMEOUT_S = 5.0


class ServerPhase(Enum):
    SYNC0 = "waiting for SYNC0"
    SYNC1 = "waiting for SYNC1"
    SYNC2 = "waiting for SYNC2"
    READY = "ready"  # handshake complete, not open: commands are taken, no SIPs yet
    OPEN = "open"


_NEXT_SYNC = {ServerPhase.SYNC0: (0, ServerPhase.SYNC1), ServerPhase.SYNC1: (1, ServerPhase.SYNC2),
              ServerPhase.SYNC2: (2, ServerPhase.READY)}


class ServerIdentity(NamedTuple):
    """What SYNC2 is answered with."""

    name: str
    robot_class: str
    subclass: str


# ---- events ---------------------------------------------------------------------------------


class HandshakeCompleted(NamedTuple):
    """SYNC2 was answered: the client knows the robot."""


class Opened(NamedTuple):
    """OPEN: the client wants SIPs from now on."""


class Closed(NamedTuple):
    """The session ended; `by_client` for a CLOSE, else `reason` says how (reset, link dropped)."""

    reason: str
    by_client: bool = False


class CommandReceived(NamedTuple):
    spec: CommandSpec
    argument: object
    packet: Packet


class UnknownCommandReceived(NamedTuple):
    number: int
    packet: Packet


class JunkIgnored(NamedTuple):
    """Bytes that were not a packet (a bad checksum, noise); never an error."""

    junk: Junk


class WatchdogTripped(NamedTuple):
    silent_s: float


class WatchdogReleased(NamedTuple):
    """A command after the watchdog tripped: motion may resume."""


ServerEvent = (
    HandshakeCompleted | Opened | Closed | CommandReceived | UnknownCommandReceived | JunkIgnored
    | WatchdogTripped | WatchdogReleased
)
_ALWAYS_HANDLED = ("OPEN", "CLOSE", "PULSE")


class ServerSession:
    """One client's session with a robot, seen from the robot; see the module docstring."""

    def __init__(self, identity: ServerIdentity, *, watchdog_s: float = WATCHDOG_S, simulator: bool = False,
                 now: float = 0.0) -> None:
        self.identity = identity
        self.watchdog_s = watchdog_s
        self.simulator = simulator  # 35–38 are the old laser commands (the robot reports serial SIM)
        self.phase = ServerPhase.SYNC0
        self.watchdog_tripped = False
        self.last_command_at = now
        self._parser = PacketParser()
        self._items: deque[tuple[Packet | Junk, float]] = deque()
        self._events: deque[ServerEvent] = deque()
        self._out = bytearray()

    # ---- what the caller drives ----------------------------------------------------------

    def receive_data(self, data: bytes, now: float) -> None:
        """Bytes from the client; their events come out of `next_event`."""
        self._items.extend((item, now) for item in self._parser.feed(data))

    def next_event(self) -> ServerEvent | None:
        """The next event from what was received (None: nothing left). One packet is read at a
        time, so what the caller does about an event applies to the packets after it."""
        while not self._events and self._items:
            item, now = self._items.popleft()
            if isinstance(item, Junk):
                self._events.append(JunkIgnored(item))
            else:
                self._on_packet(item, now)
        return self._events.popleft() if self._events else None

    def events(self) -> list[ServerEvent]:
        """Every event left, for a caller whose handling never changes the session."""
        out: list[ServerEvent] = []
        while (event := self.next_event()) is not None:
            out.append(event)
        return out

    def send(self, wire: bytes) -> None:
        """Queue a packet of the caller's (a SIP, a CONFIG reply …) after what is queued already."""
        self._out += wire

    def data_to_send(self) -> bytes:
        data = bytes(self._out)
        self._out.clear()
        return data

    def check_watchdog(self, now: float) -> list[ServerEvent]:
        """`WatchdogTripped`, once, when an open session has sent no command for `watchdog_s`."""
        silent = now - self.last_command_at
        if self.phase is ServerPhase.OPEN and not self.watchdog_tripped and silent > self.watchdog_s:
            self.watchdog_tripped = True
            return [WatchdogTripped(silent)]
        return []

    def watchdog_deadline(self) -> float | None:
        """When `check_watchdog` would next trip (None: it cannot now)."""
        if self.phase is ServerPhase.OPEN and not self.watchdog_tripped:
            return self.last_command_at + self.watchdog_s
        return None

    def reset(self, reason: str) -> list[ServerEvent]:
        """The controller resets (RESET, MAINTENANCE): back to waiting for SYNC0."""
        return self._end(reason)

    def connection_lost(self, now: float) -> list[ServerEvent]:
        """The client's link dropped; a session it had ends without CLOSE."""
        self._parser = PacketParser()
        self._items.clear()
        self.last_command_at = now
        return self._end("the client left without CLOSE")

    def handshake_overdue(self, arrived_at: float, now: float) -> bool:
        """A client that arrived at `arrived_at` and still has not completed the handshake."""
        return not self.handshake_done and now - arrived_at >= HANDSHAKE_TIMEOUT_S

    @property
    def handshake_done(self) -> bool:
        return self.phase in (ServerPhase.READY, ServerPhase.OPEN)

    @property
    def is_open(self) -> bool:
        return self.phase is ServerPhase.OPEN

    # ---- internals -----------------------------------------------------------------------

    def _set_phase(self, phase: ServerPhase) -> None:
        """The one place the phase changes."""
        self.phase = phase

    def _end(self, reason: str, by_client: bool = False) -> list[ServerEvent]:
        was = self.phase
        self._set_phase(ServerPhase.SYNC0)
        self.watchdog_tripped = False
        if was in (ServerPhase.READY, ServerPhase.OPEN):
            return [Closed(reason, by_client)]
        return []

    def _on_packet(self, packet: Packet, now: float) -> None:
        if not self.handshake_done:
            self._on_sync(packet.type, now)
            return
        self._touch_watchdog(now)
        try:
            spec = lookup_number(packet.type, handshake=False, simulator=self.simulator)
        except UnknownCommand:
            self._events.append(UnknownCommandReceived(packet.type, packet))
            return
        if spec.name not in _ALWAYS_HANDLED:
            self._events.append(CommandReceived(spec, decode_argument(spec, packet.payload), packet))
        elif spec.name == "OPEN" and self.phase is ServerPhase.READY:
            self._set_phase(ServerPhase.OPEN)
            self._events.append(Opened())
        elif spec.name == "CLOSE":
            self._events.extend(self._end("CLOSE", by_client=True))

    def _on_sync(self, number: int, now: float) -> None:
        if number == 0 and self.phase is not ServerPhase.SYNC0:
            self._set_phase(ServerPhase.SYNC0)  # a SYNC0 always restarts the handshake
        step, following = _NEXT_SYNC[self.phase]
        if number != step:
            return  # anything else before the handshake is ignored, as on the real controller
        self._set_phase(following)
        if following is not ServerPhase.READY:
            self._out += frame(bytes([number]))
            return
        ident = self.identity
        self._out += server_packets.encode_sync2(ident.name, ident.robot_class, ident.subclass)
        self.last_command_at = now
        self._events.append(HandshakeCompleted())

    def _touch_watchdog(self, now: float) -> None:
        self.last_command_at = now
        if self.watchdog_tripped:
            self.watchdog_tripped = False
            self._events.append(WatchdogReleased())
