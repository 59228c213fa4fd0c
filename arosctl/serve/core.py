"""The serve core: one robot shared by many clients, as a sans-IO state machine.

Events in, actions out, time passed in, as h11 gives a connection: the caller reports a client's
arrival (`client_connected`), its bytes (`client_data`), its leaving (`client_gone`), each packet
the robot sends (`robot_packet`) and the passing of time (`tick`, no later than
`next_deadline()`), and carries out what `actions()` returns, in order: `ToRobot` (write to the
robot), `ToClient` (write to one client), `HangUp` (close a client's link) and `Note` (log it).

Each client has its own `ServerSession`, which answers its SYNC0/1/2 and OPEN here, from the
robot's identity, with no round trip to the robot; its CONFIG is answered from the robot's last
CONFIG packet. What the robot sends reaches every client that has opened. A client's commands
go to the robot under these rules (the README's table):

=====================================  ==============================================================
a client sends                         serve
=====================================  ==============================================================
a motion command (VEL, RVEL, VEL2,     goes through; the sender holds the motion from now on (the
MOVE, HEAD, DHEAD, ENABLE 1, …)        client that last sent one holds it)
VEL 0, RVEL 0, VEL2 0 0, ENABLE 0      goes through from the holder; from anyone else it is dropped
                                       and logged (a watcher's way out never stops the robot)
ESTOP, QSTOP, STOP                     always goes through, from anyone
CLOSE, hang-up, silence (the           the client is detached; if it held the motion, serve sends
robot's watchdog time) of the holder   VEL 0, RVEL 0 and logs that it stopped the robot for it; a
                                       TCP client is hung up on after its CLOSE, as the robot does
a setting (SONAR, POLLING, SETV, …)    goes through from anyone and is logged: it affects everyone
RESET, MAINTENANCE, HOSTBAUD, SIM_EXIT refused and logged: serve owns the link
PULSE, unknown numbers                 PULSE only keeps that client's watchdog; unknown: dropped
=====================================  ==============================================================

serve's own keep-alive to the robot is the runtime's; it is no client's, so it never hides a
holder's silence: each client's watchdog runs here on the commands that client sent.
"""

from __future__ import annotations

from typing import NamedTuple

from arosctl.protocol import server_session as ss
from arosctl.protocol.command_table import CommandSpec
from arosctl.protocol.commands import encode
from arosctl.protocol.packet_types import CONFIG_TYPE

ANYONE_STOPS = frozenset({"ESTOP", "QSTOP", "STOP"})
REFUSED = frozenset({"RESET", "MAINTENANCE", "HOSTBAUD", "SIM_EXIT"})
# What serve sends for a holder that left or went silent: the set-points to zero, as `LiveRobot.stop`.
STOP_FOR_HOLDER = (("VEL", encode("VEL", 0)), ("RVEL", encode("RVEL", 0)))
# The watchdog trips strictly after its time: look a little after the deadline, not at it.
_WATCHDOG_MARGIN_S = 0.01


class ToRobot(NamedTuple):
    wire: bytes
    name: str


class ToClient(NamedTuple):
    client: int
    data: bytes


class HangUp(NamedTuple):
    client: int
    reason: str


class Note(NamedTuple):
    """A line of serve's log: `what` happened to or because of `client` (its address)."""

    client: str
    what: str  # connected, opened, holder, closed, left, stopped, dropped, refused, setting, stop, hung-up
    detail: str = ""

    def to_json(self) -> dict[str, str]:
        return {"client": self.client, "event": self.what, "detail": self.detail}

    def text(self) -> str:
        said = _SAID.get(self.what, self.what)
        return f"{self.client}: {said}" + (f" ({self.detail})" if self.detail else "")


_SAID = {"holder": "became the holder", "stopped": "robot stopped for it", "stop": "stop sent",
         "setting": "setting sent", "hung-up": "hung up on"}


Action = ToRobot | ToClient | HangUp | Note


class _Client:
    __slots__ = ("arrived_at", "label", "serial_line", "session", "wants_config")

    def __init__(self, session: ss.ServerSession, label: str, arrived_at: float, serial_line: bool) -> None:
        self.session, self.label, self.arrived_at, self.serial_line = session, label, arrived_at, serial_line
        self.wants_config = False


def is_motion(spec: CommandSpec, argument: object) -> bool:
    return spec.moves or (spec.name == "ENABLE" and argument == 1)


def is_way_out(spec: CommandSpec, argument: object) -> bool:
    """A command that only stops what moves: what a client sends before its CLOSE."""
    if spec.name == "ENABLE":
        return argument == 0
    if spec.name == "VEL2":
        return argument == [0, 0]
    return spec.moves and spec.name in ("VEL", "RVEL", "ROTATE", "LATVEL") and argument == 0


def described(spec: CommandSpec, argument: object) -> str:
    if argument is None:
        return spec.name
    if isinstance(argument, list):
        return f"{spec.name} {' '.join(map(str, argument))}"
    return f"{spec.name} {argument}"


class ServeCore:
    def __init__(self, identity: ss.ServerIdentity, *, simulator: bool = False, watchdog_s: float = ss.WATCHDOG_S,
                 config: bytes | None = None) -> None:
        self.identity, self.simulator, self.watchdog_s = identity, simulator, watchdog_s
        self.config = config  # the robot's last CONFIG packet, as it came
        self._config_fresh = config is not None
        self._config_asked = False
        self.clients: dict[int, _Client] = {}
        self.holder: int | None = None
        self._next_id = 1
        self._actions: list[Action] = []

    # ---- what the caller reports -----------------------------------------------------------

    def client_connected(self, label: str, now: float, *, serial_line: bool = False) -> int:
        """A new client; its id. A `serial_line` (a pty) has no time limit on its handshake: the
        line stays up for whoever opens it next."""
        session = ss.ServerSession(self.identity, watchdog_s=self.watchdog_s, simulator=self.simulator, now=now)
        cid = self._next_id
        self._next_id += 1
        self.clients[cid] = _Client(session, label, now, serial_line)
        self._note(cid, "connected")
        return cid

    def client_data(self, cid: int, data: bytes, now: float) -> None:
        client = self.clients.get(cid)
        if client is None:
            return
        client.session.receive_data(data, now)
        while cid in self.clients and (event := client.session.next_event()) is not None:
            self._on_event(cid, event)
        self._reply(cid)

    def client_gone(self, cid: int, now: float) -> None:
        """The client's link closed or failed (without CLOSE, or after it)."""
        client = self.clients.pop(cid, None)
        if client is None:
            return
        client.session.connection_lost(now)
        self._actions.append(Note(client.label, "left"))
        self._release(cid, "left without CLOSE", client.label)

    def robot_packet(self, wire: bytes) -> None:
        """A packet from the robot: to every client that has opened (a CONFIG also to those that
        asked for it), and a CONFIG is kept to answer the next client's."""
        to = [cid for cid, c in self.clients.items() if c.session.is_open]
        if len(wire) > 3 and wire[3] == CONFIG_TYPE:
            self.config, self._config_fresh, self._config_asked = wire, True, False
            to += [cid for cid, c in self.clients.items() if c.wants_config and cid not in to]
            for c in self.clients.values():
                c.wants_config = False
        self._actions.extend(ToClient(cid, wire) for cid in to)

    def tick(self, now: float) -> None:
        """Each client's watchdog (the holder's silence stops the robot) and handshake time limit."""
        for cid, client in list(self.clients.items()):
            session = client.session
            if session.check_watchdog(now) and cid == self.holder:
                self._release(cid, f"sent no command for {self.watchdog_s:g} s", client.label)
            if not client.serial_line and session.handshake_overdue(client.arrived_at, now):
                self._note(cid, "hung-up", f"no handshake within {ss.HANDSHAKE_TIMEOUT_S:g} s")
                self._actions.append(HangUp(cid, "no handshake"))
                self.clients.pop(cid)

    def next_deadline(self) -> float | None:
        times: list[float] = []
        for client in self.clients.values():
            watchdog = client.session.watchdog_deadline()
            if watchdog is not None:
                times.append(watchdog + _WATCHDOG_MARGIN_S)
            if not client.serial_line and not client.session.handshake_done:
                times.append(client.arrived_at + ss.HANDSHAKE_TIMEOUT_S)
        return min(times, default=None)

    def actions(self) -> list[Action]:
        """What to do, in order, since the last call."""
        actions, self._actions = self._actions, []
        return actions

    def label(self, cid: int) -> str:
        client = self.clients.get(cid)
        return client.label if client is not None else f"client {cid}"

    # ---- internals ---------------------------------------------------------------------------

    def _note(self, cid: int, what: str, detail: str = "") -> None:
        self._actions.append(Note(self.label(cid), what, detail))

    def _reply(self, cid: int) -> None:
        data = self.clients[cid].session.data_to_send() if cid in self.clients else b""
        if data:
            self._actions.append(ToClient(cid, data))

    def _on_event(self, cid: int, event: ss.ServerEvent) -> None:
        if isinstance(event, ss.CommandReceived):
            self._reply(cid)  # what the session answered so far goes before anything for this command
            self._command(cid, event.spec, event.argument, event.packet.wire)
        elif isinstance(event, ss.Opened):
            self._note(cid, "opened")
        elif isinstance(event, ss.Closed):
            self._note(cid, "closed")
            self._release(cid, "sent CLOSE", self.label(cid))
            if not self.clients[cid].serial_line:
                self._hang_up_closed(cid)
        elif isinstance(event, ss.UnknownCommandReceived):
            self._note(cid, "dropped", f"unknown command {event.number}")

    def _command(self, cid: int, spec: CommandSpec, argument: object, wire: bytes) -> None:
        what = described(spec, argument)
        if spec.name in REFUSED or spec.dangerous:
            self._note(cid, "refused", f"{what}: serve owns the link")
        elif spec.name == "CONFIG":
            self._config_for(cid, wire)
        elif spec.name in ANYONE_STOPS:
            self._forward(wire, spec.name)
            self._note(cid, "stop", what)
        elif is_way_out(spec, argument):
            if cid == self.holder:
                self._forward(wire, spec.name)
            else:
                self._note(cid, "dropped", f"{what}: not the holder")
        elif is_motion(spec, argument):
            if cid != self.holder:
                self.holder = cid
                self._note(cid, "holder", what)
            self._forward(wire, spec.name)
        else:
            self._forward(wire, spec.name)
            self._config_fresh = False  # a setting may change what CONFIG says: ask the robot next time
            self._note(cid, "setting", f"{what}: affects every client")

    def _hang_up_closed(self, cid: int) -> None:
        """A TCP robot (the simulator, AMRISim) closes the socket on CLOSE: a new session is a new
        connection. So does serve, at once, rather than let the handshake's time limit find a client
        that has gone back to waiting for SYNC0."""
        client = self.clients.pop(cid)
        self._actions.append(HangUp(cid, "sent CLOSE"))
        self._actions.append(Note(client.label, "left"))

    def _config_for(self, cid: int, wire: bytes) -> None:
        if self.config is not None and self._config_fresh:
            self._actions.append(ToClient(cid, self.config))
            return
        self.clients[cid].wants_config = True
        if not self._config_asked:
            self._config_asked = True
            self._forward(wire, "CONFIG")

    def _forward(self, wire: bytes, name: str) -> None:
        self._actions.append(ToRobot(wire, name))

    def _release(self, cid: int, why: str, label: str) -> None:
        """The holder is gone (CLOSE, hang-up, silence): stop the robot for it."""
        if cid != self.holder:
            return
        self.holder = None
        self._actions.extend(ToRobot(wire, name) for name, wire in STOP_FOR_HOLDER)
        self._actions.append(Note(label, "stopped", f"the holder {why}: VEL 0, RVEL 0 sent"))
