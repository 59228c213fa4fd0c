"""The client session state machine, packet by packet against scripted peers, with a fake clock."""

from __future__ import annotations

import pytest

from arosctl.protocol import session as s
from arosctl.protocol.commands import encode
from arosctl.protocol.packet import frame, packets_in, parse_hex
from conftest import load_vectors

SESSION = load_vectors("session.json")["steps"]
SIPS = load_vectors("sips.json")
SYNC2_REPLY = parse_hex(next(v["hex"] for v in SIPS["other_sips"] if v["name"].startswith("SYNC2 reply (AMRISim")))
CONFIG = parse_hex(next(v["hex"] for v in SIPS["other_sips"] if v["name"].startswith("CONFIG")))
SIP = parse_hex(SIPS["motor_sips"][0]["hex"])


def sent(session: s.ClientSession) -> list[bytes]:
    return session.data_to_send()


def connect(session: s.ClientSession, now: float = 0.0) -> float:
    session.start(now)
    for reply in (frame(b"\x00"), frame(b"\x01"), SYNC2_REPLY):
        session.data_to_send()
        session.receive_data(reply, now)
    session.data_to_send()
    session.receive_data(CONFIG, now)
    assert session.phase is s.Phase.CONNECTED
    return now


def test_the_recorded_aria_session_packet_by_packet():
    """Client bytes must match the vectors' session for every step our side sends (the ARIA
    program recorded there asked the simulator for no SIMSTAT: neither do we, here)."""
    session = s.ClientSession(s.SessionOptions(true_pose=False))
    now = 0.0
    out = [p.wire for p in packets_in(b"".join(e.wire for e in session.start(now) if isinstance(e, s.CommandSent)))]
    session.data_to_send()
    expected_client = [parse_hex(st["hex"]) for st in SESSION if st["dir"] == "c->s"]
    for st in SESSION:
        if st["dir"] == "s->c":
            events = session.receive_data(parse_hex(st["hex"]), now)
            out += [e.wire for e in events if isinstance(e, s.CommandSent)]
            session.data_to_send()
    assert session.phase is s.Phase.CONNECTED
    assert session.identity is not None and session.identity.subclass == "p3dx"
    assert session.model.subclass == "p3dx"
    # ENABLE 1, VEL 200, RVEL -15 from the user; then a PULSE from the keep-alive.
    for wire in expected_client[5:8]:
        out += [e.wire for e in session.send_command(wire, now) if isinstance(e, s.CommandSent)]
    now += session.options.keepalive
    out += [e.wire for e in session.tick(now) if isinstance(e, s.CommandSent)]
    close = session.close(now)
    out += [e.wire for e in close if isinstance(e, s.CommandSent)]
    assert out[:9] == expected_client[:9]
    # Safe close: stop motion first, then ENABLE 0 (we enabled), then CLOSE 1 — as in the vectors.
    assert out[9:] == [encode("VEL", 0), encode("RVEL", 0), *expected_client[9:]]


def test_keepalive_pulse_after_silence_and_not_before():
    session = s.ClientSession()
    connect(session)
    assert session.tick(0.39) == []
    assert [e.name for e in session.tick(0.4) if isinstance(e, s.CommandSent)] == ["PULSE"]
    session.data_to_send()
    session.receive_data(SIP, 0.5)
    session.send_command(encode("VEL", 100), 0.6)
    assert session.tick(0.99) == []  # the VEL reset the keep-alive timer
    assert s.commands_of(session.tick(1.0)) == ["PULSE"]
    assert session.next_deadline() == pytest.approx(1.4)


def test_silence_after_open_is_link_loss():
    session = s.ClientSession(s.SessionOptions(link_timeout=2.0))
    connect(session)
    session.receive_data(SIP, 1.0)
    assert not any(isinstance(e, s.ConnectionLost) for e in session.tick(2.9))
    events = session.tick(3.0)
    assert any(isinstance(e, s.ConnectionLost) for e in events)
    assert session.phase is s.Phase.LOST


def test_robot_left_open_is_closed_then_the_handshake_restarts():
    session = s.ClientSession()
    session.start(0.0)
    assert sent(session) == [encode("SYNC0")]
    events = session.receive_data(SIP + SIP, 0.05)
    assert s.commands_of(events) == ["CLOSE", "CLOSE"]
    assert sent(session) == [encode("CLOSE", 1)] * 2
    assert session.tick(0.1) == []  # inside the close window
    assert s.commands_of(session.receive_data(SIP, 0.15)) == ["CLOSE"]
    session.data_to_send()
    assert s.commands_of(session.tick(0.26)) == ["SYNC0"]
    for reply in (frame(b"\x00"), frame(b"\x01"), SYNC2_REPLY):
        session.receive_data(reply, 0.3)
    assert session.phase is s.Phase.OPENING


def test_silence_retries_then_fails_with_no_sync():
    session = s.ClientSession(s.SessionOptions(sync_timeout=1.0, max_misses=5))
    session.start(0.0)
    session.data_to_send()
    t, names = 0.0, []
    while session.phase is s.Phase.SYNCING and t < 100:
        t += 1.0
        names += s.commands_of(session.tick(t))
    assert session.phase is s.Phase.FAILED
    assert names.count("SYNC0") == 5 and "OPEN" in names  # OPEN "dislodges" after 3 misses (ARIA)
    assert t == pytest.approx(6.0)


def test_garbage_during_handshake_is_skipped():
    session = s.ClientSession()
    session.start(0.0)
    events = session.receive_data(b"\x13\x37\xfa\x00" + frame(b"\x00"), 0.01)
    assert any(isinstance(e, s.JunkReceived) for e in events)
    assert s.commands_of(events) == ["SYNC1"]


def test_wrong_reply_restarts_at_sync0():
    session = s.ClientSession()
    session.start(0.0)
    session.data_to_send()
    events = session.receive_data(frame(b"\x01"), 0.01)  # SYNC1 echo to our SYNC0
    assert s.commands_of(events) == ["SYNC0"]


def test_reset_during_handshake_restarts_and_reset_mid_session_is_lost():
    session = s.ClientSession()
    session.start(0.0)
    session.data_to_send()
    assert s.commands_of(session.receive_data(frame(b"\xff"), 0.01)) == ["SYNC0"]
    session2 = s.ClientSession()
    connect(session2)
    events = session2.receive_data(frame(b"\xff"), 0.2)
    assert any(isinstance(e, s.ConnectionLost) for e in events)
    assert session2.phase is s.Phase.LOST


def test_config_is_requested_again_and_connect_proceeds_without_it():
    session = s.ClientSession()
    session.start(0.0)
    for reply in (frame(b"\x00"), frame(b"\x01"), SYNC2_REPLY):
        session.receive_data(reply, 0.0)
    assert sent(session)[-2:] == [encode("OPEN", 1), encode("CONFIG", 1)]
    assert s.commands_of(session.tick(0.2)) == ["CONFIG"]
    events = session.tick(1.0)
    assert any(isinstance(e, s.SessionWarning) for e in events)
    assert session.phase is s.Phase.CONNECTED and session.config is None


def test_unknown_subclass_falls_back_to_the_default_model_with_a_warning():
    session = s.ClientSession()
    session.start(0.0)
    weird = frame(b"\x02Bob\x00Pioneer\x00zz-bot\x00")
    session.receive_data(frame(b"\x00"), 0)
    session.receive_data(frame(b"\x01"), 0)
    events = session.receive_data(weird, 0)
    assert session.model.subclass == "p3dx-sh"
    assert any(isinstance(e, s.SessionWarning) and "zz-bot" in e.message for e in events)


def test_a_model_forced_over_the_robots_own_is_used_and_said():
    """`--model p3dx-sh` on a robot that says p3at-sh: its conversions are used, as asked, and the
    user is told that the robot says otherwise (a p3at's distance factor is not a p3dx's)."""
    for forced, robot, warned in (("p3dx-sh", "p3at-sh", True), ("p3dx-sh", "p3dx-sh", False)):
        session = s.ClientSession(s.SessionOptions(model=forced))
        session.start(0.0)
        session.receive_data(frame(b"\x00"), 0)
        session.receive_data(frame(b"\x01"), 0)
        events = session.receive_data(frame(b"\x02Bob\x00Pioneer\x00" + robot.encode() + b"\x00"), 0)
        assert session.model.subclass == forced
        said = [e.message for e in events if isinstance(e, s.SessionWarning)]
        assert said == ([f"the robot says it is a {robot}; using the {forced} model as asked "
                         "(its sizes and unit conversions)"] if warned else []), said


def test_no_open_stops_after_identification():
    session = s.ClientSession(s.SessionOptions(open_session=False))
    session.start(0.0)
    for reply in (frame(b"\x00"), frame(b"\x01"), SYNC2_REPLY):
        session.receive_data(reply, 0.0)
    assert session.phase is s.Phase.IDENTIFIED
    assert encode("OPEN", 1) not in sent(session)
    assert s.commands_of(session.close(0.1)) == ["CLOSE"]  # back to waiting for SYNC0


def test_close_does_not_disable_motors_it_did_not_enable():
    session = s.ClientSession()
    connect(session)
    assert s.commands_of(session.close(1.0)) == ["VEL", "RVEL", "CLOSE"]
