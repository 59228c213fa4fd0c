"""The client session against the simulated firmware, joined in memory on one fake clock (as h11's
ConnectionPair): handshake, keep-alive, both watchdogs, the safe close and a lost link, with no
sockets, no threads and no sleeps."""

from __future__ import annotations

import itertools

from arosctl.protocol import session as s
from arosctl.protocol.commands import encode
from arosctl.protocol.models import DEFAULT_MODEL, get_model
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
