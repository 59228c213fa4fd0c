"""The client session against the simulated firmware, joined in memory on one fake clock (as h11's
ConnectionPair): handshake, keep-alive, both watchdogs, the safe close and a lost link, with no
sockets, no threads and no sleeps; and the answering side's session (`ServerSession`) on its own,
joined to a client session the same way."""

from __future__ import annotations

import itertools

import pytest

from arosctl.protocol import server_session as ss
from arosctl.protocol import session as s
from arosctl.protocol.commands import encode
from arosctl.protocol.models import DEFAULT_MODEL, get_model
from arosctl.protocol.packet import frame
from arosctl.sim.firmware import WATCHDOG_S, SimFirmware
from arosctl.sim.world import builtin_world

STEP = 0.01


class Pair:
    def __init__(self, **options: object) -> None:
        self.now = 0.0
        self.robot = SimFirmware(get_model(DEFAULT_MODEL), builtin_world(), now=0.0, seed=1)
        self.client = s.ClientSession(s.SessionOptions(**options))  # type: ignore[arg-type]
        self.events: list[s.SessionEvent] = []
        self.sent: list[tuple[float, bytes]] = []  # what reached the robot, when
        self.robot_mute = False  # the robot's bytes are lost on the way (a cut wire)

    def pump(self) -> None:
        """Deliver both ways until neither side has anything to say."""
        while True:
            out = self.client.data_to_send()
            for wire in out:
                self.sent.append((self.now, wire))
                self.robot.receive_data(wire, self.now)
            back = self.robot.data_to_send()
            if back and not self.robot_mute:
                self.events += self.client.receive_data(back, self.now)
            if not out and not back:
                return

    def run(self, seconds: float) -> None:
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = round(self.now + STEP, 6)
            self.robot.advance(self.now)
            self.events += self.client.tick(self.now)
            self.pump()

    def connect(self) -> None:
        self.events += self.client.start(self.now)
        self.pump()
        self.run(0.3)  # the first SIPs after OPEN

    def send(self, command: str, *args: int) -> None:
        self.events += self.client.send_command(encode(command, *args), self.now)
        self.pump()

    def names_sent(self) -> list[str]:
        return [e.name for e in self.events if isinstance(e, s.CommandSent)]


def test_handshake_opens_and_identifies_the_robot():
    pair = Pair()
    pair.connect()
    assert pair.client.phase is s.Phase.CONNECTED and pair.robot.is_open
    assert pair.names_sent()[:5] == ["SYNC0", "SYNC1", "SYNC2", "OPEN", "CONFIG"]
    assert pair.client.identity is not None and pair.client.identity.subclass == DEFAULT_MODEL
    assert pair.client.config is not None and pair.client.last_sip is not None
    phases = [e.phase for e in pair.events if isinstance(e, s.PhaseChanged)]
    assert phases == [s.Phase.SYNCING, s.Phase.OPENING, s.Phase.CONNECTED]


def test_keepalive_holds_off_the_robots_watchdog():
    pair = Pair()
    pair.connect()
    pair.send("ENABLE", 1)
    pair.send("VEL", 200)
    pair.run(3 * WATCHDOG_S)
    times = [t for t, _wire in pair.sent]
    gaps = [b - a for a, b in itertools.pairwise(times)]
    assert max(gaps) <= pair.client.options.keepalive + STEP + 1e-9
    assert "PULSE" in pair.names_sent()
    assert not pair.robot.watchdog_tripped and pair.robot.drive.moving
    assert pair.client.phase is s.Phase.CONNECTED


def test_without_keepalive_the_robots_watchdog_stops_the_wheels():
    pair = Pair(keepalive=100.0)
    pair.connect()
    pair.send("ENABLE", 1)
    pair.send("VEL", 200)
    pair.run(WATCHDOG_S / 2)
    assert pair.robot.drive.moving
    pair.run(WATCHDOG_S)
    assert pair.robot.watchdog_tripped and "PULSE" not in pair.names_sent()


def test_a_silent_robot_is_a_lost_session():
    pair = Pair()
    pair.connect()
    pair.robot_mute = True
    pair.run(pair.client.options.link_timeout + 0.2)
    lost = [e for e in pair.events if isinstance(e, s.ConnectionLost)]
    assert len(lost) == 1 and "no SIP" in lost[0].reason
    assert pair.client.phase is s.Phase.LOST
    assert pair.events[-1] == s.PhaseChanged(s.Phase.LOST, lost[0].reason)


def test_close_stops_disables_what_we_enabled_and_closes():
    pair = Pair()
    pair.connect()
    pair.send("ENABLE", 1)
    pair.send("VEL", 300)
    pair.run(0.5)
    start = len(pair.events)
    pair.events += pair.client.close(pair.now)
    pair.pump()
    closing = [e.name for e in pair.events[start:] if isinstance(e, s.CommandSent)]
    assert closing == [name for name, _wire in s.safe_close_packets(True)] == ["VEL", "RVEL", "ENABLE", "CLOSE"]
    assert not pair.robot.is_open and not pair.robot.motors
    assert pair.client.phase is s.Phase.CLOSED and pair.client.close(pair.now) == []


def test_close_leaves_the_motors_alone_when_we_did_not_enable_them():
    pair = Pair()
    pair.connect()
    pair.events += pair.client.close(pair.now)
    assert [name for name, _wire in s.safe_close_packets(False)] == ["VEL", "RVEL", "CLOSE"]
    assert pair.names_sent()[-3:] == ["VEL", "RVEL", "CLOSE"]


def test_a_failed_link_is_fed_in_and_changes_the_phase_once():
    pair = Pair()
    pair.connect()
    events = pair.client.connection_lost("cable pulled", pair.now)
    assert [type(e) for e in events] == [s.ConnectionLost, s.PhaseChanged]
    assert events == [s.ConnectionLost("cable pulled"), s.PhaseChanged(s.Phase.LOST, "cable pulled")]
    assert pair.client.connection_lost("again", pair.now) == [s.ConnectionLost("again")]  # already lost
    closed = Pair()
    closed.connect()
    closed.client.close(closed.now)
    assert closed.client.connection_lost("after", closed.now) == [s.ConnectionLost("after")]
    assert closed.client.phase is s.Phase.CLOSED


def test_enables_motors_reads_the_enable_argument():
    assert s.enables_motors(encode("ENABLE", 1))
    assert not s.enables_motors(encode("ENABLE", 0)) and not s.enables_motors(encode("VEL", 1))


def test_the_session_keeps_the_odometry():
    pair = Pair()
    pair.connect()
    pair.send("ENABLE", 1)
    pair.send("VEL", 250)
    pair.run(1.5)
    pose = pair.client.odometry.pose
    true_x, true_y, _th = pair.robot.pose
    assert pose.x_mm > 200 and abs(pose.x_mm - true_x) < 40 and abs(pose.y_mm - true_y) < 40


# ---- the answering side: ServerSession, which SimFirmware and serve build on --------------------

IDENTITY = ss.ServerIdentity("pump-robot", "Pioneer", "p3dx-sh")


class ServerPair:
    """A ClientSession joined to a bare ServerSession: the test plays what stands behind it."""

    def __init__(self, **options: object) -> None:
        self.now = 0.0
        self.server = ss.ServerSession(IDENTITY, now=0.0)
        self.client = s.ClientSession(s.SessionOptions(**options))  # type: ignore[arg-type]
        self.server_events: list[ss.ServerEvent] = []

    def pump(self) -> None:
        while True:
            out = self.client.data_to_send()
            for wire in out:
                self.server.receive_data(wire, self.now)
            self.server_events += self.server.events()
            back = self.server.data_to_send()
            if back:
                self.client.receive_data(back, self.now)
            if not out and not back:
                return


def test_the_server_session_answers_a_client_sessions_handshake_and_open():
    pair = ServerPair(request_config=False)
    pair.client.start(pair.now)
    pair.pump()
    assert pair.client.identity is not None
    assert (pair.client.identity.name, pair.client.identity.subclass) == ("pump-robot", "p3dx-sh")
    assert pair.client.phase is s.Phase.CONNECTED
    assert pair.server_events == [ss.HandshakeCompleted(), ss.Opened()]
    assert pair.server.phase is ss.ServerPhase.OPEN and pair.server.is_open


def test_commands_other_than_open_close_and_pulse_come_out_for_the_caller():
    pair = ServerPair()
    pair.client.start(pair.now)
    pair.pump()
    names = [e.spec.name for e in pair.server_events if isinstance(e, ss.CommandReceived)]
    assert names == ["CONFIG"]  # OPEN was the session's own
    pair.client.send_command(encode("VEL", 150), pair.now)
    pair.client.send_command(encode("PULSE"), pair.now)
    pair.pump()
    last = pair.server_events[-1]
    assert isinstance(last, ss.CommandReceived) and (last.spec.name, last.argument) == ("VEL", 150)


def test_a_sync_out_of_order_is_ignored_and_a_sync0_restarts_the_handshake():
    server = ss.ServerSession(IDENTITY)
    replies = []
    for step in (1, 0, 0, 2, 1, 2):
        server.receive_data(encode(f"SYNC{step}"), 0.0)
        assert server.events() == ([ss.HandshakeCompleted()] if len(replies) == 5 else [])
        replies.append(server.data_to_send())
    assert [r[3:4] for r in replies[:5]] == [b"", b"\x00", b"\x00", b"", b"\x01"]
    assert replies[5][3] == 2 and b"pump-robot\x00Pioneer\x00p3dx-sh\x00" in replies[5]
    assert server.handshake_done and not server.is_open


def test_close_ends_the_session_and_the_next_client_starts_from_sync0():
    pair = ServerPair(request_config=False)
    pair.client.start(pair.now)
    pair.pump()
    pair.client.close(pair.now)
    pair.pump()
    assert pair.server_events[-1] == ss.Closed("CLOSE", by_client=True)
    assert pair.server.phase is ss.ServerPhase.SYNC0
    again = s.ClientSession(s.SessionOptions(request_config=False))
    pair.client = again
    again.start(pair.now)
    pair.pump()
    assert again.phase is s.Phase.CONNECTED and pair.server.is_open


def test_the_watchdog_trips_once_for_a_silent_client_and_any_command_releases_it():
    pair = ServerPair(request_config=False)
    pair.client.start(pair.now)
    pair.pump()
    assert pair.server.watchdog_deadline() == pytest.approx(ss.WATCHDOG_S)
    assert pair.server.check_watchdog(1.9) == []
    tripped = pair.server.check_watchdog(2.1)
    assert [type(e) for e in tripped] == [ss.WatchdogTripped] and pair.server.watchdog_tripped
    assert pair.server.check_watchdog(5.0) == [] and pair.server.watchdog_deadline() is None
    pair.now = 5.0
    pair.client.send_command(encode("PULSE"), pair.now)  # a PULSE is a command: it touches the watchdog
    pair.pump()
    assert pair.server_events[-1] == ss.WatchdogReleased() and not pair.server.watchdog_tripped
    assert pair.server.watchdog_deadline() == pytest.approx(5.0 + ss.WATCHDOG_S)


def test_what_the_caller_does_about_one_packet_applies_to_the_packets_after_it():
    # RESET and SYNC0 in one read: the caller's reset must come before SYNC0 is looked at, and its
    # 0xFF reply before the SYNC0 echo.
    server = ss.ServerSession(IDENTITY)
    server.receive_data(b"".join(encode(n) for n in ("SYNC0", "SYNC1", "SYNC2")) + encode("OPEN", 1)
                        + encode("RESET") + encode("SYNC0"), 0.0)
    seen = []
    while (event := server.next_event()) is not None:
        seen.append(type(event))
        if isinstance(event, ss.CommandReceived) and event.spec.name == "RESET":
            assert server.reset("RESET") == [ss.Closed("RESET")]
            server.send(frame(b"\xff"))
    assert seen == [ss.HandshakeCompleted, ss.Opened, ss.CommandReceived]
    out = server.data_to_send()
    assert out.endswith(frame(b"\xff") + frame(b"\x00")) and server.phase is ss.ServerPhase.SYNC1


def test_a_dropped_link_ends_an_open_session_without_close_and_junk_is_only_reported():
    server = ss.ServerSession(IDENTITY)
    corrupt = bytearray(encode("SYNC0"))
    corrupt[-1] ^= 0xFF  # a bad checksum
    server.receive_data(bytes(corrupt) + b"".join(encode(n) for n in ("SYNC0", "SYNC1", "SYNC2")), 0.0)
    assert [type(e) for e in server.events()] == [ss.JunkIgnored, ss.HandshakeCompleted]
    assert server.connection_lost(1.0) == [ss.Closed("the client left without CLOSE")]
    assert server.phase is ss.ServerPhase.SYNC0 and server.connection_lost(1.0) == []


def test_a_client_that_never_completes_the_handshake_is_overdue_after_5_s():
    server = ss.ServerSession(IDENTITY)
    for t in range(5):  # a byte a second
        server.receive_data(encode("SYNC0")[t:t + 1], float(t))
        server.events()
    assert not server.handshake_overdue(0.0, 4.9) and server.handshake_overdue(0.0, ss.HANDSHAKE_TIMEOUT_S)
    server.receive_data(encode("SYNC0")[5:] + encode("SYNC1") + encode("SYNC2"), 5.5)
    server.events()
    assert not server.handshake_overdue(0.0, 60.0)


def test_the_simulators_receive_data_reports_a_clients_close():
    pair = Pair()
    pair.connect()
    pair.client.close(pair.now)
    events = []
    for wire in pair.client.data_to_send():
        events += pair.robot.receive_data(wire, pair.now)
    assert ss.Closed("CLOSE", by_client=True) in events and not pair.robot.is_open
