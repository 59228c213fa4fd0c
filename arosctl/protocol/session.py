"""The client side of a robot session as a sans-IO state machine (PROTOCOL.md §5).

The caller owns the link and the clock. It feeds received bytes to `receive_data(data, now)`,
calls `tick(now)` no later than `next_deadline()`, writes each packet `data_to_send()` returns,
and reads the `SessionEvent`s that both return. A link that fails is reported in with
`connection_lost(reason, now)`, as h11 takes `receive_data(b"")`. Nothing here sleeps, reads or
writes, and only this class changes its phase (every change is a `PhaseChanged` event).

Phases and what moves between them::

    IDLE ──start──▶ SYNCING ──SYNC2 reply──▶ OPENING ──CONFIG (or 1 s)──▶ CONNECTED
                      │  ▲ SIP reply: robot left open → CLOSE, restart       │
                      │  └─ 0xFF reset / wrong reply: restart at SYNC0        │ close()
                      ▼                                                      ▼
                    FAILED (no sync)                 LOST (silence, reset) CLOSED

The handshake mirrors ARIA's (§5.2): send SYNC *s*, wait up to `sync_timeout` for one packet;
the echo of *s* advances, a standard SIP means a robot still open from an earlier client (sent
CLOSE for every SIP seen in a short window, then start again), 0xFF restarts. Unanswered
attempts are counted: after 3 misses OPEN is sent as well to dislodge a robot that is
connected but not open; after `max_misses` the connect fails. Once connected a PULSE goes out
whenever nothing else was sent for `keepalive` seconds, and the session is lost when no SIP has
arrived for `link_timeout` (default 2 s, well under ARIA's 8 s) or the controller reports a
reset (0xFF/0xFE). `close()` stops the robot (VEL 0, RVEL 0), disables the motors only if this
session enabled them, and sends CLOSE: `safe_close_packets`, which a replay of recorded commands
uses too. The session also keeps the robot's pose (`odometry`, integrated from every SIP), and
from a simulator (CONFIG serial `SIM`, or a simulator's name) its true pose: once connected it
asks for a SIMSTAT with every SIP (`SIM_STAT 2`) and keeps the latest (`true_pose`), with the map
file a SIM_MAP_CHANGED names (`simulator.map_file`).
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import Enum
from typing import TYPE_CHECKING, NamedTuple

from arosctl.protocol.command_table import lookup, lookup_number
from arosctl.protocol.command_view import SIM_SERIAL
from arosctl.protocol.commands import decode_argument, encode
from arosctl.protocol.decode import Decoded, decode_packet
from arosctl.protocol.errors import LocalProtocolError
from arosctl.protocol.models import DEFAULT_MODEL, RobotModel, get_model, model_for_subclass
from arosctl.protocol.motion_rules import sets_motion
from arosctl.protocol.odometry import Odometry
from arosctl.protocol.packet import Junk, Packet, PacketParser
from arosctl.protocol.packet_types import (
    CONFIG_TYPE,
    RESET,
    RESET_WITH_DATA,
    SIM_LASER,
    SIM_LASER_EXT,
    SIM_MAP_CHANGED,
    SIMSTAT,
    SIP_TYPES,
)
from arosctl.protocol.session_packets import Sync2
from arosctl.protocol.sim_status import SimulatorView, TruePose
from arosctl.protocol.sip import Sip

if TYPE_CHECKING:  # loaded when a laser packet, a laser command or a CONFIG first comes by
    from arosctl.protocol.config_packet import Config
    from arosctl.protocol.laser_scan import LaserScan, ScanAssembler

SYNC0, SYNC1, SYNC2 = 0, 1, 2
ENABLE = lookup("ENABLE").number
_LASER_TYPES = (SIM_LASER, SIM_LASER_EXT)  # decoded by server_packets, loaded when one first arrives
STILL_OPEN_TYPES = frozenset(range(0x30, 0x40))  # §5.2: treat any 0x3X reply as "still open"
SIMULATOR_NAMES = frozenset({"mobilesim", "amrisim", "arosctl-sim"})  # SYNC2 names of the known simulators
SIMSTAT_WITH_EVERY_SIP = 2  # SIM_STAT's argument: one SIMSTAT before every SIP


class Phase(Enum):
    IDLE = "idle"
    SYNCING = "syncing"
    OPENING = "opening"
    CONNECTED = "connected"
    IDENTIFIED = "identified"  # SYNC2 answered, not opened (--no-open)
    CLOSED = "closed"
    LOST = "lost"
    FAILED = "failed"


class SessionOptions(NamedTuple):
    sync_timeout: float = 1.0  # per handshake step (ARIA: 1000 ms)
    max_misses: int = 5  # unanswered steps before giving up (ARIA: > 5)
    max_attempts: int = 50
    still_open_window: float = 0.2  # keep sending CLOSE for SIPs seen this long (ARIA: 200 ms)
    open_session: bool = True  # False: stop after SYNC2 (identify only)
    request_config: bool = True
    config_retry: float = 0.2
    config_timeout: float = 1.0
    keepalive: float = 0.4  # PULSE after this much silence from us (ARIA: 500 ms)
    link_timeout: float = 2.0  # no SIP for this long = link lost
    model: str | None = None  # force a model instead of the SYNC2 subclass
    default_model: str = DEFAULT_MODEL
    aria_forms: bool = True  # OPEN/CLOSE/CONFIG with int 1, as ARIA sends them
    true_pose: bool = True  # once connected to a simulator, ask for its true pose with every SIP (SIM_STAT 2)


# ---- events -------------------------------------------------------------------------------
# NamedTuples: they are made for every packet and command, and cost little to create at import.


class PhaseChanged(NamedTuple):
    phase: Phase
    detail: str = ""


class Identified(NamedTuple):
    name: str
    robot_class: str
    subclass: str
    model: RobotModel
    model_matched: bool


class ConfigReceived(NamedTuple):
    config: Config


class PacketReceived(NamedTuple):
    packet: Packet
    decoded: Decoded


class LaserScanReceived(NamedTuple):
    """A simulator's laser scan, complete (after the laser packets that carried it)."""

    scan: LaserScan


class JunkReceived(NamedTuple):
    junk: Junk


class CommandSent(NamedTuple):
    wire: bytes
    name: str
    keepalive: bool = False


class SessionWarning(NamedTuple):
    message: str


class ConnectFailed(NamedTuple):
    reason: str
    attempts: int
    misses: int


class ConnectionLost(NamedTuple):
    """The session is lost: the robot went silent or reset, or the link failed (see
    `connection_lost`). The exception the layers above raise for it is `arosctl.errors.LinkLost`."""

    reason: str


SessionEvent = (
    PhaseChanged | Identified | ConfigReceived | PacketReceived | JunkReceived | CommandSent | SessionWarning
    | ConnectFailed | ConnectionLost | LaserScanReceived
)


def enables_motors(wire: bytes) -> bool:
    """Whether this command packet turns the motors on (ENABLE 1)."""
    return len(wire) >= 9 and wire[3] == ENABLE and decode_argument(lookup("ENABLE"), wire[4:-2]) == 1


# The panic stop: ESTOP (maximum deceleration, overriding SETA/SETRA; PROTOCOL.md §6), then zero
# set-points, so that nothing resumes once the firmware lets the wheels go again.
EMERGENCY_STOP: tuple[tuple[str, tuple[int, ...]], ...] = (("ESTOP", ()), ("VEL", (0,)), ("RVEL", (0,)))


def emergency_stop_packets() -> list[tuple[str, bytes]]:
    return [(name, encode(name, *args)) for name, args in EMERGENCY_STOP]


def safe_close_packets(enabled_by_us: bool, *, aria_forms: bool = True) -> list[tuple[str, bytes]]:
    """What leaving a robot safely sends: stop, disable the motors if we enabled them, CLOSE."""
    packets = [("VEL", encode("VEL", 0)), ("RVEL", encode("RVEL", 0))]
    if enabled_by_us:
        packets.append(("ENABLE", encode("ENABLE", 0)))
    return [*packets, ("CLOSE", _close_packet(aria_forms))]


def _close_packet(aria_forms: bool) -> bytes:
    return encode("CLOSE", 1) if aria_forms else encode("CLOSE")


class SessionStats:
    """A session's counters. (A plain slots class, like `ParserStats`: a dataclass costs a
    one-shot command half a millisecond to define, and `dataclasses` another to import.)"""

    __slots__ = ("commands_sent", "packets_by_type", "pulses_sent", "restarts", "sips")

    def __init__(self) -> None:
        self.packets_by_type: dict[str, int] = {}
        self.sips = 0
        self.commands_sent = 0
        self.pulses_sent = 0
        self.restarts = 0

    def __repr__(self) -> str:
        return (f"SessionStats(packets_by_type={self.packets_by_type}, sips={self.sips}, commands_sent="
                f"{self.commands_sent}, pulses_sent={self.pulses_sent}, restarts={self.restarts})")


class ClientSession:
    """One connection's protocol state; see the module docstring."""

    def __init__(self, options: SessionOptions | None = None) -> None:
        self.options = options or SessionOptions()
        self.phase = Phase.IDLE
        self.parser = PacketParser()
        self.stats = SessionStats()
        self.identity: Identified | None = None
        self.config: Config | None = None
        self.model: RobotModel = get_model(self.options.model or self.options.default_model)
        self.last_sip: Sip | None = None
        self.odometry: Odometry | None = None  # from the identified model's units; every SIP moves it
        self._laser: ScanAssembler | None = None
        self.last_scan: LaserScan | None = None
        self.simulator = SimulatorView()  # a simulator's true pose and map file, once it says them
        self.motors_enabled_by_us = False
        # Whether this session ever sent a command that can move the robot (`motion_rules`): one
        # that never did has nothing of its own to stop, and a panic stop on its way out would stop
        # another program's motion (a watcher through `arosctl serve`).
        self.moved_robot = False
        self.enable_asked_at: int | None = None  # the SIP count when ENABLE 1 last went out
        self._out: list[bytes] = []
        self._step = SYNC0
        self._attempts = 0
        self._misses = 0
        self._step_deadline = 0.0
        self._close_window_until: float | None = None
        self._last_sent = 0.0
        self._last_sip_at = 0.0
        self._opened_at = 0.0
        self._config_next = 0.0

    # ---- what the caller drives ----------------------------------------------------------

    def start(self, now: float) -> list[SessionEvent]:
        if self.phase is not Phase.IDLE:
            raise LocalProtocolError(f"session already started ({self.phase.value})")
        events: list[SessionEvent] = [self._set_phase(Phase.SYNCING)]
        events += self._send_sync(SYNC0, now)
        return events

    def data_to_send(self) -> list[bytes]:
        """The packets queued since the last call, in order: write each as it is."""
        packets, self._out = self._out, []
        return packets

    def connection_lost(self, reason: str, now: float) -> list[SessionEvent]:
        """The link itself failed or closed: the session is lost (unless it had already ended)."""
        events: list[SessionEvent] = [ConnectionLost(reason)]
        if self.phase not in (Phase.CLOSED, Phase.LOST):
            events.append(self._set_phase(Phase.LOST, reason))
        return events

    def receive_data(self, data: bytes, now: float) -> list[SessionEvent]:
        events: list[SessionEvent] = []
        for item in self.parser.feed(data):
            events += self._on_parse_event(item, now)
        return events

    def tick(self, now: float) -> list[SessionEvent]:
        """Handle timeouts: handshake retries, CONFIG retries, keep-alive, link loss."""
        if self.phase is Phase.SYNCING:
            return self._tick_syncing(now)
        if self.phase is Phase.OPENING:
            return self._tick_opening(now)
        if self.phase is Phase.CONNECTED:
            return self._tick_connected(now)
        return []

    def next_deadline(self) -> float | None:
        """The latest time at which `tick` must next be called (None: no timer running)."""
        if self.phase is Phase.SYNCING:
            if self._close_window_until is not None:
                return self._close_window_until
            return self._step_deadline
        if self.phase is Phase.OPENING:
            return min(self._config_next, self._opened_at + self.options.config_timeout)
        if self.phase is Phase.CONNECTED:
            return min(self._last_sent + self.options.keepalive, self._last_sip_at + self.options.link_timeout)
        return None

    def send_command(self, wire: bytes, now: float) -> list[SessionEvent]:
        """Queue an already-encoded command packet (from `commands.encode`)."""
        if self.phase is Phase.IDENTIFIED:
            raise LocalProtocolError("cannot send a command: the session was not opened (identified only)",
                                     "connect with the session opened (the default) to send commands")
        if self.phase not in (Phase.CONNECTED, Phase.OPENING):
            raise LocalProtocolError(f"cannot send a command while {self.phase.value}")
        if enables_motors(wire):
            self.motors_enabled_by_us = True
            self.enable_asked_at = self.stats.sips  # the SIPs until the robot says so may still say off
        if not self.moved_robot and self._sets_motion(wire):
            self.moved_robot = True
        name = self._name_of(wire)
        if name.startswith(("SIM_LRF_SET_FOV", "SIM_LASER_FOV")):
            self.laser.note_command(name, decode_argument(lookup_number(wire[3], simulator=True), wire[4:-2]))
        return [self._queue(wire, now, name)]

    @property
    def laser(self) -> ScanAssembler:
        """The laser scans being put together (made when first needed: most robots have no laser)."""
        if self._laser is None:
            from arosctl.protocol.laser_scan import ScanAssembler

            self._laser = ScanAssembler()
        return self._laser

    @property
    def is_simulator(self) -> bool:
        """The robot reported serial `SIM` in its CONFIG, as the vendor library checks, or gave a
        known simulator's name in its SYNC2 reply (MobileSim, AMRISim, arosctl-sim)."""
        if self.config is not None and self.config.serial == SIM_SERIAL:
            return True
        return self.identity is not None and self.identity.name.lower() in SIMULATOR_NAMES

    @property
    def true_pose(self) -> TruePose | None:
        """A simulator's true pose from its latest SIMSTAT (None from a real robot)."""
        return self.simulator.true_pose

    def close(self, now: float) -> list[SessionEvent]:
        """The safe-close sequence: stop, disable motors if we enabled them, CLOSE."""
        if self.phase in (Phase.CLOSED, Phase.FAILED, Phase.IDLE):
            return []
        packets = safe_close_packets(self.motors_enabled_by_us, aria_forms=self.options.aria_forms)
        if self.phase not in (Phase.CONNECTED, Phase.OPENING, Phase.LOST):
            packets = packets[-1:]  # nothing was opened to stop: CLOSE only
        # CLOSE also returns a robot that was only identified to waiting for SYNC0.
        if self.phase is Phase.SYNCING and self._step == SYNC0:
            packets = [p for p in packets if p[0] != "CLOSE"]
        events: list[SessionEvent] = [self._queue(wire, now, name) for name, wire in packets]
        self.motors_enabled_by_us = False
        events.append(self._set_phase(Phase.CLOSED))
        return events

    @property
    def connected(self) -> bool:
        return self.phase is Phase.CONNECTED

    # ---- internals ---------------------------------------------------------------------------

    def _set_phase(self, phase: Phase, detail: str = "") -> PhaseChanged:
        """The one place the phase changes; the event says so."""
        self.phase = phase
        return PhaseChanged(phase, detail)

    def _queue(self, wire: bytes, now: float, name: str, keepalive: bool = False) -> CommandSent:
        self._out.append(wire)
        self._last_sent = now
        self.stats.commands_sent += 1
        return CommandSent(wire, name, keepalive)

    def _sets_motion(self, wire: bytes) -> bool:
        try:
            spec = lookup_number(wire[3], simulator=self.is_simulator)
            return sets_motion(spec, decode_argument(spec, wire[4:-2]))
        except Exception:  # not a command of the table (raw bytes): it may move the robot
            return True

    def _name_of(self, wire: bytes) -> str:
        try:
            return lookup_number(wire[3], handshake=self.phase is Phase.SYNCING, simulator=self.is_simulator).name
        except Exception:
            return f"CMD{wire[3]}"

    def _close_packet(self) -> bytes:
        return _close_packet(self.options.aria_forms)

    def _send_sync(self, step: int, now: float) -> list[SessionEvent]:
        self._step = step
        self._attempts += 1
        self._step_deadline = now + self.options.sync_timeout
        return [self._queue(encode(("SYNC0", "SYNC1", "SYNC2")[step]), now, f"SYNC{step}")]

    def _restart(self, now: float, why: str) -> list[SessionEvent]:
        self.stats.restarts += 1
        events: list[SessionEvent] = [SessionWarning(f"handshake restarted: {why}")]
        if self._attempts >= self.options.max_attempts:
            return events + self._fail(f"no complete handshake after {self._attempts} attempts")
        return events + self._send_sync(SYNC0, now)

    def _fail(self, reason: str) -> list[SessionEvent]:
        return [ConnectFailed(reason, self._attempts, self._misses), self._set_phase(Phase.FAILED, reason)]

    def _on_parse_event(self, item: Packet | Junk, now: float) -> list[SessionEvent]:
        if isinstance(item, Junk):
            return [JunkReceived(item)]
        decoded = decode_packet(item, self.model)
        name = type(decoded).__name__
        self.stats.packets_by_type[name] = self.stats.packets_by_type.get(name, 0) + 1
        events: list[SessionEvent] = [PacketReceived(item, decoded)]
        if isinstance(decoded, Sip) and self.odometry is not None:
            self.odometry.update(decoded.raw)
        if self.phase is Phase.SYNCING:
            events += self._on_sync_reply(item, decoded, now)
        elif self.phase in (Phase.OPENING, Phase.CONNECTED):
            events += self._on_session_packet(item, decoded, now)
        return events

    def _on_sync_reply(self, packet: Packet, decoded: Decoded, now: float) -> list[SessionEvent]:
        ptype = packet.type
        if ptype in STILL_OPEN_TYPES:
            # A robot left open by an earlier client: CLOSE it (once per SIP) and start again.
            events: list[SessionEvent] = []
            if self._close_window_until is None:
                self._close_window_until = now + self.options.still_open_window
                events.append(SessionWarning("robot was left open by another client: closing it first"))
            events.append(self._queue(self._close_packet(), now, "CLOSE"))
            return events
        if self._close_window_until is not None:
            return []  # still inside the window; the restart happens on the tick
        if ptype == RESET:
            self.parser = PacketParser()
            return self._restart(now, "controller reset (0xFF)")
        if ptype != self._step:
            return self._restart(now, f"reply type 0x{ptype:02X} to SYNC{self._step}")
        if self._step < SYNC2:
            return self._send_sync(self._step + 1, now)
        assert isinstance(decoded, Sync2)
        return self._on_identified(decoded, now)

    def _on_identified(self, sync2: Sync2, now: float) -> list[SessionEvent]:
        said, known = model_for_subclass(sync2.subclass, self.options.default_model)
        if self.options.model:
            model, matched = get_model(self.options.model), True
        else:
            model, matched = said, known
        self.model = model
        self.odometry = Odometry(model)
        ident = Identified(sync2.name, sync2.robot_class, sync2.subclass, model, matched)
        self.identity = ident
        events: list[SessionEvent] = [ident]
        if self.options.model and known and said.subclass != model.subclass:
            events.append(SessionWarning(
                f"the robot says it is a {sync2.subclass}; using the {model.subclass} model as asked "
                "(its sizes and unit conversions)"))
        if not matched:
            events.append(SessionWarning(
                f"unknown subclass {sync2.subclass!r}: using the {model.subclass} model (override with --model)"))
        if not self.options.open_session:
            events.append(self._set_phase(Phase.IDENTIFIED, "not opened"))
            return events
        events.append(self._queue(encode("OPEN", 1) if self.options.aria_forms else encode("OPEN"), now, "OPEN"))
        self._opened_at = now
        self._last_sip_at = now
        if self.options.request_config:
            events.append(self._set_phase(Phase.OPENING))
            events += self._request_config(now)
        else:
            events += self._connected(now)
        return events

    def _request_config(self, now: float) -> list[SessionEvent]:
        self._config_next = now + self.options.config_retry
        return [self._queue(encode("CONFIG", 1) if self.options.aria_forms else encode("CONFIG"), now, "CONFIG")]

    def _on_session_packet(self, packet: Packet, decoded: Decoded, now: float) -> list[SessionEvent]:
        ptype = packet.type
        if ptype in (RESET, RESET_WITH_DATA):
            return [ConnectionLost("the robot's controller reset"), self._set_phase(Phase.LOST, "controller reset")]
        events: list[SessionEvent] = []
        if ptype in SIP_TYPES and isinstance(decoded, Sip):
            self.stats.sips += 1
            self._last_sip_at = now
            self.last_sip = decoded
        elif ptype == CONFIG_TYPE:
            from arosctl.protocol.config_packet import Config  # loaded: it decoded this packet

            if isinstance(decoded, Config):
                self.config = decoded
                events.append(ConfigReceived(decoded))
                if self.phase is Phase.OPENING:
                    events += self._connected(now)
        elif ptype in (SIMSTAT, SIM_MAP_CHANGED):
            self.simulator.observe(decoded)
        elif ptype in _LASER_TYPES:
            from arosctl.protocol.server_packets import SimLaser, SimLaserExtended  # loaded: it decoded this packet

            if isinstance(decoded, (SimLaser, SimLaserExtended)):
                scan = self.laser.feed(decoded)
                if scan is not None:
                    self.last_scan = scan
                    events.append(LaserScanReceived(scan))
        return events

    def _tick_syncing(self, now: float) -> list[SessionEvent]:
        if self._close_window_until is not None:
            if now < self._close_window_until:
                return []
            self._close_window_until = None
            return self._restart(now, "closed a robot that was left open")
        if now < self._step_deadline:
            return []
        self._misses += 1
        o = self.options
        if (self._misses > o.max_misses and self._misses >= self._attempts) or self._misses > 2 * o.max_misses:
            return self._fail(f"no answer to SYNC{self._step} ({self._misses} attempts unanswered)")
        events: list[SessionEvent] = []
        if self._misses > 3:
            # ARIA: "dislodge" a robot that is connected but not open.
            events.append(self._queue(encode("OPEN", 1), now, "OPEN"))
        return events + self._send_sync(SYNC0, now)

    def _tick_opening(self, now: float) -> list[SessionEvent]:
        if now >= self._opened_at + self.options.config_timeout:
            return [SessionWarning("no CONFIG packet from the robot; using the model's defaults"), *self._connected(now)]
        if now >= self._config_next:
            return self._request_config(now)
        return []

    def _connected(self, now: float) -> list[SessionEvent]:
        """Into CONNECTED; a simulator is asked for its true pose with every SIP (SIMSTAT), as
        MobileSim's own clients do to show where the robot really is."""
        events: list[SessionEvent] = [self._set_phase(Phase.CONNECTED)]
        if self.options.true_pose and self.is_simulator:
            events.append(self._queue(encode("SIM_STAT", SIMSTAT_WITH_EVERY_SIP), now, "SIM_STAT"))
        return events

    def _tick_connected(self, now: float) -> list[SessionEvent]:
        # The same sums as next_deadline's: `now - last >= interval` can be false at the very time
        # that deadline named, and a caller woken for it would find nothing due, and spin.
        if now >= self._last_sip_at + self.options.link_timeout:
            reason = f"no SIP from the robot for {now - self._last_sip_at:.1f} s"
            return [ConnectionLost(reason), self._set_phase(Phase.LOST, reason)]
        if now >= self._last_sent + self.options.keepalive:
            self.stats.pulses_sent += 1
            return [self._queue(encode("PULSE"), now, "PULSE", keepalive=True)]
        return []


def commands_of(events: Sequence[SessionEvent]) -> list[str]:
    """The names of the commands among `events` (for tests and logs)."""
    return [e.name for e in events if isinstance(e, CommandSent)]
