"""The threaded runtime over real links (TCP on 127.0.0.1 and a pty) against scripted robots."""

from __future__ import annotations

import itertools
import sys
import threading
import time

import pytest

from arosctl.errors import LinkLost, NoSync
from arosctl.io.aroslog import open_text, read_records
from arosctl.io.records import capture_events
from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol import session as ses
from arosctl.protocol.commands import encode
from arosctl.protocol.packet import Packet
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.connect import ConnectSettings, start_robot
from arosctl.runtime.robot import LiveRobot
from peers import ScriptedRobot

PULSE, CLOSE, VEL, RVEL, ENABLE = 0, 2, 11, 21, 4


@pytest.fixture(params=["tcp", "pty"])
def peer(request):
    with ScriptedRobot(transport=request.param) as p:
        yield p


def robot_on(peer: ScriptedRobot, **options) -> LiveRobot:
    link = open_link(parse_port(peer.port))
    robot = LiveRobot(link, SessionOptions(**options))
    robot.connect(timeout=3.0)
    return robot


def after_close(peer: ScriptedRobot, last_user_command: bytes) -> list[bytes]:
    """What the robot received after `last_user_command`, once CLOSE has arrived."""
    assert peer.wait_until(lambda p: p.received and p.received[-1].type == CLOSE, timeout=3.0)
    wires = [s.wire for s in peer.received]
    last = max(i for i, w in enumerate(wires) if w == last_user_command)
    return [w for w in wires[last + 1 :] if w != encode("PULSE")]


def test_connect_and_sips_flow(peer):
    with robot_on(peer) as robot:
        assert robot.identity.subclass == "p3dx-sh"
        assert robot.config is not None and robot.config.watchdog_ms == 2000
        first = robot.sip_count
        robot.wait_for_sip(lambda sip: robot.sip_count >= first + 3, timeout=2.0)
        assert robot.stats().sips >= 3


def test_keepalive_is_on_the_wire_at_the_promised_interval(peer):
    with robot_on(peer, keepalive=0.4) as robot:
        start = len(peer.received)
        assert peer.wait_until(lambda p: [s.type for s in p.received[start:]].count(PULSE) >= 4, timeout=4.0)
        times = [s.t for s in peer.received[start:]]
        assert robot.stats().pulses_sent >= 4
    gaps = [b - a for a, b in itertools.pairwise(times)]
    assert max(gaps) <= 0.5, gaps  # never 500 ms without a command


def test_safe_close_after_normal_exit(peer):
    with robot_on(peer) as robot:
        robot.send("ENABLE", 1)
        robot.send("VEL", 200)
    assert after_close(peer, encode("VEL", 200)) == [
        encode("VEL", 0), encode("RVEL", 0), encode("ENABLE", 0), encode("CLOSE", 1)]


def test_safe_close_after_an_exception(peer):
    with pytest.raises(ZeroDivisionError), robot_on(peer) as robot:
        robot.send("VEL", 150)
        1 / 0  # noqa: B018
    assert after_close(peer, encode("VEL", 150)) == [encode("VEL", 0), encode("RVEL", 0), encode("CLOSE", 1)]


def test_link_loss_is_detected_and_close_still_stops_the_robot(peer):
    robot = robot_on(peer, link_timeout=0.5)
    robot.send("VEL", 100)
    peer.mute = True
    assert robot.wait_closed_or_lost(timeout=3.0)
    assert "no SIP" in (robot.lost or "")
    with pytest.raises(LinkLost):
        robot.send("VEL", 100)
    robot.close()
    assert after_close(peer, encode("VEL", 100)) == [encode("VEL", 0), encode("RVEL", 0), encode("CLOSE", 1)]


def _inside(thread: threading.Thread, function: str) -> bool:
    frame = sys._current_frames().get(thread.ident or -1)
    return frame is not None and frame.f_code.co_name == function


def test_a_command_racing_the_readers_loss_is_refused_as_link_lost():
    """The reader marked the link lost between a send's check and its write: the session refused
    the command with a RuntimeError, which reached teleop's key handler and froze its screen behind
    prompt-toolkit's "Press ENTER"."""
    with ScriptedRobot() as peer:
        robot = robot_on(peer)
        raised: list[BaseException] = []

        def send() -> None:
            try:
                robot.send("VEL", 100)
            except BaseException as exc:  # whatever it is, the test says it
                raised.append(exc)

        sender = threading.Thread(target=send, name="arosctl-test-sender")
        try:
            with robot._lock:  # the reader's loss comes while the send waits for the lock
                sender.start()
                deadline = time.monotonic() + 5.0
                while not _inside(sender, "send_packet"):
                    assert sender.is_alive() and time.monotonic() < deadline, raised
                    time.sleep(0.001)
                robot._mark_lost("connection reset")
            sender.join(timeout=5.0)
            assert not sender.is_alive()
            assert len(raised) == 1 and isinstance(raised[0], LinkLost), raised
        finally:
            robot.close()


def test_tcp_peer_closing_the_connection_is_link_loss():
    with ScriptedRobot() as peer:
        robot = robot_on(peer)
        robot.send("CLOSE", 1)  # the simulator drops the TCP connection on CLOSE
        assert robot.wait_closed_or_lost(timeout=3.0)
        robot.close()


def test_robot_left_open_is_recovered():
    with ScriptedRobot(transport="pty", start_open=True) as peer, robot_on(peer) as robot:
        assert robot.identity is not None
        assert CLOSE in peer.names()[:3]  # SIPs answered our SYNC0: we closed it first


def test_silent_peer_gives_no_sync():
    with ScriptedRobot(mute=True) as peer:
        link = open_link(parse_port(peer.port))
        robot = LiveRobot(link, SessionOptions(sync_timeout=0.2))
        with pytest.raises(NoSync) as info:
            robot.connect(timeout=1.0)
        robot.close()
    assert info.value.hint


def test_capture_reads_back_to_exactly_the_packets_on_the_wire(tmp_path, peer):
    path = tmp_path / "session.aroslog"
    robot = start_robot(ConnectSettings(port=peer.port, capture=str(path)), lambda _m: None)
    with robot:
        robot.send("ENABLE", 1)
        robot.send("VEL", 100)
        robot.wait_for_sip(timeout=2.0)
    assert peer.wait_until(lambda p: p.received and p.received[-1].type == CLOSE, timeout=2.0)
    events = list(capture_events(read_records(open_text(path))))
    tx = [e.item.wire for e in events if e.direction == "tx" and isinstance(e.item, Packet)]
    rx = [e.item.wire for e in events if e.direction == "rx" and isinstance(e.item, Packet)]
    assert tx == [s.wire for s in peer.received]
    assert rx == [s.wire for s in peer.sent][: len(rx)]
    assert len(rx) >= len(peer.sent) - 2  # at most the packets in flight at CLOSE are unread


def test_listeners_see_the_events_in_wire_order_while_one_is_slow():
    """The I/O thread is still handing the CONFIG to a slow listener (a capture writing to a slow
    disk) when the main thread, which that CONFIG let out of `connect`, sends VEL: every listener
    still sees the CONFIG first, as the wire had it. (A capture had `tx 36` before the `rx CONFIG`
    that made the session a simulator's, and sniff then named the command as a real robot's.)"""
    seen: list[str] = []
    sent, both = threading.Event(), threading.Event()

    def slow(ev) -> None:
        e = ev.event
        if isinstance(e, ses.ConfigReceived):
            sent.wait(timeout=3.0)  # held here until the main thread's send has returned
            seen.append("CONFIG")
        elif isinstance(e, ses.CommandSent) and e.name == "VEL" and "VEL" not in seen:  # (the close sends one too)
            seen.append("VEL")
        if {"CONFIG", "VEL"} <= set(seen):
            both.set()

    with ScriptedRobot(transport="tcp") as peer:
        robot = LiveRobot(open_link(parse_port(peer.port)), SessionOptions())
        robot.add_listener(slow)
        with robot:
            robot.connect(timeout=3.0)
            robot.send("VEL", 0)
            sent.set()
            assert both.wait(timeout=3.0)
    assert seen == ["CONFIG", "VEL"]


# ---- closing does not wait out the I/O thread's read -------------------------------------------


class LongReads:
    """A link whose every read waits up to 10 s for data: only `cancel_read` ends one sooner."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def read(self, max_bytes: int, timeout: float) -> bytes:
        return self.inner.read(max_bytes, 10.0)


def test_close_does_not_wait_out_a_read_on_a_robot_quiet_after_close():
    """A serial robot stays on the line and falls silent at CLOSE: the I/O thread's read is cut
    short, not waited out (which each one-shot command paid on the way out)."""
    with ScriptedRobot(transport="pty") as peer:
        robot = LiveRobot(LongReads(open_link(parse_port(peer.port))), SessionOptions())
        robot.connect(timeout=3.0)
        t0 = time.monotonic()
        robot.close()
        took = time.monotonic() - t0
        assert peer.wait_until(lambda p: CLOSE in p.names(), timeout=3.0)
    assert took < 1.0


def _read_in_a_thread(read) -> tuple[threading.Thread, list]:
    got: list = []
    thread = threading.Thread(target=lambda: got.append(read()), name="arosctl-test-reader")
    thread.start()
    return thread, got


def _waiting(thread: threading.Thread) -> bool:
    """The thread is inside its wait: `select` on a descriptor, or a condition's wait."""
    import linecache

    frame = sys._current_frames().get(thread.ident or -1)
    if frame is None:
        return False
    if frame.f_code.co_name == "wait" and frame.f_code.co_filename == threading.__file__:
        return True
    return "select.select(" in linecache.getline(frame.f_code.co_filename, frame.f_lineno)


def _cancelled_at_once(thread: threading.Thread, got: list, cancel) -> bool:
    deadline = time.monotonic() + 5.0
    while not _waiting(thread):  # the cancel must end a wait that has begun, not one still to come
        assert thread.is_alive() and time.monotonic() < deadline, "the reader never waited"
        time.sleep(0.001)
    t0 = time.monotonic()
    cancel()
    thread.join(timeout=5.0)
    return not thread.is_alive() and got == [b""] and time.monotonic() - t0 < 1.0


def test_a_tcp_read_returns_at_once_when_cancelled():
    from arosctl.links.listen import Acceptor

    with Acceptor("127.0.0.1:0") as listener:
        link = open_link(parse_port(listener.url))
        peer = listener.accept(timeout=5.0)
        assert peer is not None
        try:
            thread, got = _read_in_a_thread(lambda: link.read(64, 10.0))
            assert _cancelled_at_once(thread, got, link.cancel_read)
            peer.write(b"\xfa\xfb")
            assert link.read(64, 5.0) == b"\xfa\xfb"  # a cancel ends one wait, not the link
        finally:
            peer.close()
            link.close()


def test_a_sim_url_read_returns_at_once_when_cancelled():
    from arosctl.sim.protocol_sim import Serial

    port = Serial("sim://", timeout=10.0)  # the robot is not opened: it sends nothing
    try:
        thread, got = _read_in_a_thread(lambda: port.read(1))
        assert _cancelled_at_once(thread, got, port.cancel_read)
    finally:
        port.close()
