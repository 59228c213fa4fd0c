"""The serve core's rules, row by row of the README's table, pumped in memory on one fake clock:
client sessions (the project's own `ClientSession`) ↔ `ServeCore` ↔ the simulated firmware, with
no socket, thread or sleep."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from arosctl.protocol import server_session as ss
from arosctl.protocol import session as s
from arosctl.protocol.commands import encode
from arosctl.protocol.config_packet import encode_config
from arosctl.protocol.models import DEFAULT_MODEL, get_model
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.serve import core as sc
from arosctl.sim.firmware import SimFirmware
from arosctl.sim.world import builtin_world

STEP = 0.01
KEEPALIVE_S = 0.4  # serve's own PULSE to the robot (the runtime's keep-alive)


class Shared:
    """One simulated robot whose session serve holds, and the clients of serve."""

    def __init__(self) -> None:
        self.now = 0.0
        self.robot = SimFirmware(get_model(DEFAULT_MODEL), builtin_world(), now=0.0, seed=1)
        self.robot.receive_data(b"".join(encode(n) for n in ("SYNC0", "SYNC1", "SYNC2")) + encode("OPEN", 1), 0.0)
        self.robot.data_to_send()  # serve's own handshake, done
        m = self.robot.model
        self.core = sc.ServeCore(ss.ServerIdentity(self.robot.options.name, m.robot_class, m.subclass), simulator=True,
                                 config=encode_config(self.robot.config(), upto=None))
        self.parser = PacketParser()
        self.clients: dict[int, s.ClientSession] = {}
        self.events: dict[int, list[s.SessionEvent]] = {}
        self.frozen: set[int] = set()  # SIGSTOP: sends nothing, reads nothing
        self.hung_up: list[int] = []
        self.forwarded: list[str] = []
        self.notes: list[sc.Note] = []
        self._pulse_at = KEEPALIVE_S

    def connect(self, **options: object) -> int:
        cid = self.core.client_connected(f"client-{len(self.clients) + len(self.hung_up) + 1}", self.now)
        # No SIM_STAT of the client's own (it asks a simulator for its true pose): what reaches the
        # robot is then only what each test sends.
        session = s.ClientSession(s.SessionOptions(**{"true_pose": False, **options}))  # type: ignore[arg-type]
        self.clients[cid] = session
        self.events[cid] = session.start(self.now)
        self.pump()
        return cid

    def pump(self) -> None:
        while True:
            busy = False
            for cid, session in list(self.clients.items()):
                if cid in self.frozen:
                    continue
                out = session.data_to_send()
                if out:
                    busy = True
                    self.core.client_data(cid, b"".join(out), self.now)
            busy |= self._carry_out()
            back = self.robot.data_to_send()
            for item in self.parser.feed(back):
                if isinstance(item, Packet):
                    self.core.robot_packet(item.wire)
            busy |= self._carry_out() or bool(back)
            if not busy:
                return

    def _carry_out(self) -> bool:
        actions = self.core.actions()
        for action in actions:
            if isinstance(action, sc.ToRobot):
                self.forwarded.append(action.name)
                self.robot.receive_data(action.wire, self.now)
            elif isinstance(action, sc.ToClient):
                if action.client in self.clients and action.client not in self.frozen:
                    self.events[action.client] += self.clients[action.client].receive_data(action.data, self.now)
            elif isinstance(action, sc.HangUp):
                self.hung_up.append(action.client)
                self.clients.pop(action.client, None)
            else:
                self.notes.append(action)
        return bool(actions)

    def run(self, seconds: float) -> None:
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = round(self.now + STEP, 6)
            self.robot.advance(self.now)
            if self.now >= self._pulse_at:  # serve's keep-alive: the robot's own watchdog never trips
                self.robot.receive_data(encode("PULSE"), self.now)
                self._pulse_at += KEEPALIVE_S
            for cid, session in self.clients.items():
                if cid not in self.frozen:
                    self.events[cid] += session.tick(self.now)
            self.core.tick(self.now)
            self.pump()

    def send(self, cid: int, command: str, *args: int) -> None:
        self.events[cid] += self.clients[cid].send_command(encode(command, *args), self.now)
        self.pump()

    def close(self, cid: int) -> None:
        self.events[cid] += self.clients[cid].close(self.now)
        self.pump()

    def vanish(self, cid: int) -> None:
        """kill -9: the link drops, nothing more is said."""
        del self.clients[cid]
        self.core.client_gone(cid, self.now)
        self.pump()

    def notes_of(self, what: str) -> list[str]:
        return [n.detail for n in self.notes if n.what == what]

    def sips(self, cid: int) -> int:
        return sum(1 for e in self.events[cid] if isinstance(e, s.PacketReceived) and e.packet.type in (0x32, 0x33))

    def driving(self, cid: int, vel: int = 200) -> None:
        self.send(cid, "ENABLE", 1)
        self.send(cid, "VEL", vel)
        self.run(1.0)
        assert self.robot.drive.moving


def test_a_clients_handshake_open_and_config_are_answered_by_serve():
    shared = Shared()
    cid = shared.connect()
    shared.run(0.3)
    client = shared.clients[cid]
    assert client.phase is s.Phase.CONNECTED
    assert client.identity is not None and client.identity.name == "arosctl-sim"
    assert client.config is not None and client.config.serial == "SIM"
    assert shared.forwarded == []  # no SYNC, OPEN or CONFIG reached the robot
    assert shared.sips(cid) >= 2
    assert [n.what for n in shared.notes] == ["connected", "opened"]


def test_everything_the_robot_sends_reaches_every_client_that_has_opened():
    shared = Shared()
    first, second = shared.connect(), shared.connect()
    identified_only = shared.connect(open_session=False)
    shared.run(1.0)
    assert shared.sips(first) >= 9 and abs(shared.sips(first) - shared.sips(second)) <= 1
    assert shared.sips(identified_only) == 0


def test_the_client_that_last_sent_a_motion_command_holds_the_motion():
    shared = Shared()
    a, b = shared.connect(), shared.connect()
    shared.send(a, "ENABLE", 1)
    assert shared.core.holder == a
    shared.send(a, "VEL", 200)
    shared.send(b, "RVEL", 10)
    assert shared.core.holder == b and shared.forwarded == ["ENABLE", "VEL", "RVEL"]
    assert shared.notes_of("holder") == ["ENABLE 1", "RVEL 10"]


def test_a_watcher_coming_and_going_never_changes_what_the_robot_does():
    shared = Shared()
    driver = shared.connect()
    shared.driving(driver)
    watcher = shared.connect()
    shared.run(0.3)
    shared.close(watcher)  # its way out: VEL 0, RVEL 0, CLOSE
    shared.run(0.5)
    assert shared.robot.drive.moving and shared.robot.drive.v == pytest.approx(200, abs=1)
    assert shared.notes_of("dropped") == ["VEL 0: not the holder", "RVEL 0: not the holder"]
    assert shared.forwarded == ["ENABLE", "VEL"] and shared.core.holder == driver
    assert "stopped" not in [n.what for n in shared.notes]


def test_an_estop_or_stop_from_anyone_goes_through():
    for command in ("ESTOP", "STOP"):
        shared = Shared()
        driver = shared.connect()
        shared.driving(driver)
        watcher = shared.connect()
        shared.send(watcher, command)
        shared.run(1.5)
        assert not shared.robot.drive.moving, command
        assert shared.forwarded[-1] == command and shared.notes_of("stop") == [command]


@pytest.mark.parametrize("how", ["close", "hang-up"])
def test_a_holder_that_leaves_gets_the_robot_stopped(how):
    shared = Shared()
    driver = shared.connect()
    shared.driving(driver)
    if how == "close":  # CLOSE without its stop first: a real robot stops on CLOSE, so serve does
        shared.clients[driver].send_command(encode("CLOSE", 1), shared.now)
        shared.pump()
    else:
        shared.vanish(driver)
    shared.run(1.5)
    assert not shared.robot.drive.moving
    assert shared.forwarded[-2:] == ["VEL", "RVEL"] and shared.core.holder is None
    why = "sent CLOSE" if how == "close" else "left without CLOSE"
    assert shared.notes_of("stopped") == [f"the holder {why}: VEL 0, RVEL 0 sent"]


def test_a_silent_holder_gets_the_robot_stopped_after_the_watchdog_time_despite_serves_keepalive():
    shared = Shared()
    driver = shared.connect()
    watcher = shared.connect()
    shared.driving(driver)
    shared.frozen.add(driver)  # SIGSTOP
    shared.run(ss.WATCHDOG_S - 0.1)
    assert shared.robot.drive.moving and not shared.robot.watchdog_tripped  # serve's PULSEs keep the robot's
    shared.run(0.2)
    assert shared.forwarded[-2:] == ["VEL", "RVEL"]
    assert shared.notes_of("stopped") == [f"the holder sent no command for {ss.WATCHDOG_S:g} s: VEL 0, RVEL 0 sent"]
    shared.run(1.5)
    assert not shared.robot.drive.moving and shared.core.holder is None
    assert watcher in shared.clients and shared.clients[watcher].phase is s.Phase.CONNECTED


def test_a_silent_watcher_stops_nothing():
    shared = Shared()
    driver, watcher = shared.connect(), shared.connect()
    shared.driving(driver)
    shared.frozen.add(watcher)
    shared.run(3 * ss.WATCHDOG_S)
    assert shared.robot.drive.moving and "stopped" not in [n.what for n in shared.notes]


def test_settings_go_through_from_anyone_are_logged_and_the_next_config_is_the_robots():
    shared = Shared()
    driver, watcher = shared.connect(), shared.connect()
    shared.send(watcher, "SETV", 300)
    assert shared.forwarded == ["SETV"] and shared.notes_of("setting") == ["SETV 300: affects every client"]
    late = shared.connect()
    shared.run(0.3)
    assert shared.forwarded == ["SETV", "CONFIG"]  # asked of the robot once: its limits changed
    config = shared.clients[late].config
    assert config is not None and config.transvelmax_mm_s == 300
    assert shared.core.holder is None and driver in shared.clients


@pytest.mark.parametrize("command", ["RESET", "MAINTENANCE", "HOSTBAUD", "SIM_EXIT"])
def test_commands_that_would_take_the_link_from_serve_are_refused(command):
    shared = Shared()
    cid = shared.connect()
    shared.run(0.2)
    wire = encode(command, 1) if command in ("HOSTBAUD", "SIM_EXIT") else encode(command)
    shared.clients[cid].send_command(wire, shared.now)
    shared.pump()
    shared.run(0.3)
    assert shared.forwarded == [] and shared.robot.is_open
    assert shared.notes_of("refused")[0].startswith(f"{command}") and "serve owns the link" in shared.notes_of(
        "refused")[0]


def test_a_pulse_only_keeps_its_clients_watchdog_and_an_unknown_command_is_dropped():
    shared = Shared()
    cid = shared.connect()
    shared.send(cid, "PULSE")
    shared.clients[cid].send_command(b"\xfa\xfb\x03\xc8\x00\xc8", shared.now)  # 200: no such command
    shared.pump()
    assert shared.forwarded == []
    assert shared.notes_of("dropped") == ["unknown command 200"]


def test_a_client_that_never_completes_the_handshake_is_hung_up_after_5_s_but_a_serial_line_is_not():
    shared = Shared()
    silent = shared.core.client_connected("silent", shared.now)
    line = shared.core.client_connected("/dev/pts/9", shared.now, serial_line=True)
    shared.core.client_data(silent, encode("SYNC0")[:3], shared.now)
    shared.run(ss.HANDSHAKE_TIMEOUT_S - 0.1)
    assert shared.hung_up == []
    shared.run(0.2)
    assert shared.hung_up == [silent] and line in shared.core.clients
    assert shared.notes_of("hung-up") == ["no handshake within 5 s"]


def test_the_core_is_sans_io():
    tree = ast.parse(Path(sc.__file__).read_text())
    roots = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    modules = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert not roots - {"__future__"}, roots
    assert all(m == "__future__" or m == "typing" or m.startswith("arosctl.protocol") for m in modules), modules
