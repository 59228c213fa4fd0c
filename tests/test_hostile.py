"""Hostile conditions: fuzzed streams, a faulty link, bad input everywhere, damaged capture files."""

from __future__ import annotations

import io

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arosctl.cli.main import main
from arosctl.io.aroslog import read_records
from arosctl.io.records import capture_events
from arosctl.links.fault import Faults, FaultyLink
from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol.decode import decode_payload
from arosctl.protocol.models import MODELS, get_model
from arosctl.protocol.packet import Packet, PacketParser, parse_hex
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.robot import LiveRobot
from arosctl.sim.clock import SimClock
from arosctl.sim.factory import SimSpec, make_robot
from arosctl.sim.server import SimServer
from conftest import load_vectors
from peers import ScriptedRobot

SIPS = load_vectors("sips.json")
VALID = [parse_hex(v["hex"]) for v in SIPS["motor_sips"] + SIPS["other_sips"]]
STREAM = b"".join(VALID * 3)
MAX_PENDING = 3 + 255  # the most a parser ever holds back: one maximal candidate


# ---- fuzzing the parser and every decoder ------------------------------------------------------

@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 255), st.binary(max_size=300), st.sampled_from(sorted(MODELS)))
def test_every_decoder_survives_arbitrary_payloads(ptype, payload, model):
    decoded = decode_payload(ptype, payload, get_model(model))
    decoded.to_json()


def _mutate(data: bytes, ops) -> bytes:
    buf = bytearray(data)
    for kind, pos, value in ops:
        if not buf:
            break
        i = pos % len(buf)
        if kind == "flip":
            buf[i] ^= 1 << (value % 8)
        elif kind == "drop":
            del buf[i]
        elif kind == "insert":
            buf.insert(i, value)
        else:
            del buf[i:]
    return bytes(buf)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["flip", "drop", "insert", "truncate"]), st.integers(0, 10_000),
                          st.integers(0, 255)), max_size=12),
       st.integers(1, 64))
def test_parser_survives_flips_drops_inserts_and_truncation(ops, chunk):
    damaged = _mutate(STREAM, ops)
    parser = PacketParser()
    seen = b""
    for i in range(0, len(damaged), chunk):
        for ev in parser.feed(damaged[i : i + chunk]):
            seen += ev.wire if isinstance(ev, Packet) else ev.data
            if isinstance(ev, Packet):
                decode_payload(ev.type, ev.payload).to_json()
        assert parser.pending <= MAX_PENDING  # bounded memory whatever arrives
    for ev in parser.flush():
        seen += ev.wire if isinstance(ev, Packet) else ev.data
    assert seen == damaged  # every byte accounted for, nothing invented


def test_parser_memory_is_bounded_on_endless_garbage():
    parser = PacketParser()
    for _ in range(2000):
        parser.feed(b"\xfa\xfb\xff" + b"\x00" * 97)
        assert parser.pending <= MAX_PENDING


# ---- a faulty link ----------------------------------------------------------------------------------

def test_bit_errors_at_1e_4_keep_the_session_up_and_95_percent_of_sips():
    # At 10⁻⁴ a packet of n bytes survives with probability 0.9999^(8n): 96.8 % for the 41-byte
    # SIPs of a robot with its sonar off. With sonar off the robot's byte stream is the same on
    # every run, and so (seeded, per direction) are the faults: the figure is repeatable.
    speed = 20.0  # 200 SIPs per wall second, for a large enough sample
    fw = make_robot(SimSpec(seed=5), now=0.0)
    fw.sent_log = []
    server = SimServer(SimClock(speed))
    ep = server.add_tcp(fw, "127.0.0.1", 0)
    with server:
        link = FaultyLink(open_link(parse_port(f"tcp://{ep.label}")), Faults(bit_error_rate=1e-4, seed=42))
        robot = LiveRobot(link, SessionOptions(link_timeout=2.0))
        robot.connect(timeout=5)
        robot.send("SONAR", 0)
        robot.wait_for_sip(lambda sip: sip.sonar_arrays == 0, timeout=3)
        got: list[bytes] = []
        from arosctl.protocol import session as s

        robot.add_listener(lambda ev: got.append(ev.event.packet.wire) if isinstance(ev.event, s.PacketReceived)
                           else None)
        sent_before, got_before = fw.sips_sent, robot.sip_count
        assert not robot.wait_closed_or_lost(8.0)  # the session stays up throughout
        kept = robot.sip_count - got_before
        sent = fw.sips_sent - sent_before
        stats = robot.stats()
        robot.close()
    assert sent > 1000
    assert kept >= 0.95 * sent, (kept, sent, link.stats, stats)
    assert link.stats.bits_flipped > 0 and stats.checksum_failures > 0
    # Nothing corrupted is delivered as valid, short of a 16-bit checksum collision (measured).
    genuine = set(fw.sent_log)
    collisions = [w for w in got if w not in genuine]
    print(f"BER 1e-4: kept {kept}/{sent} SIPs, {stats.checksum_failures} checksum failures, "
          f"{len(collisions)} checksum collision(s)")
    assert len(collisions) <= 1


def test_dropped_duplicated_delayed_and_stalled_bytes_do_not_break_the_session():
    with ScriptedRobot() as peer:
        inner = open_link(parse_port(peer.port))
        link = FaultyLink(inner, Faults(drop_rate=2e-4, duplicate_rate=2e-4, delay_s=0.01, stall_every_s=1.0,
                                        stall_for_s=0.3, seed=7), affect_writes=False)
        robot = LiveRobot(link, SessionOptions(link_timeout=2.0))
        robot.connect(timeout=5)
        first = robot.sip_count
        assert not robot.wait_closed_or_lost(3.0)
        assert robot.sip_count - first >= 20
        robot.close()
        assert peer.received[-1].type == 2


def test_a_disconnect_is_link_lost_exit_5_and_the_watchdog_stops_the_robot(monkeypatch, capsys):
    import arosctl.runtime.connect as connect_mod

    with ScriptedRobot(transport="pty") as peer:
        made: list[FaultyLink] = []

        def faulty_open(spec, baud=9600, **kw):
            link = FaultyLink(open_link(spec, baud), Faults())
            made.append(link)
            return link

        monkeypatch.setattr(connect_mod, "open_link", faulty_open)
        import threading

        def cut_when_moving():
            assert peer.wait_until(lambda p: p.firmware.drive.v > 100, timeout=10)
            made[0].disconnect()

        cutter = threading.Thread(target=cut_when_moving, name="arosctl-test-cutter")
        cutter.start()
        code = main(["drive", "--port", peer.port, "--enable", "--vel", "200", "--for", "30", "-q"])
        cutter.join()
        assert code == 5
        err = capsys.readouterr().err
        assert "link lost" in err
        assert err.count("watchdog") == 1, err  # what became of the robot, said once
        assert peer.wait_until(lambda p: not p.firmware.drive.moving, timeout=10)
        assert peer.firmware.watchdog_tripped  # stopped by its watchdog: nothing arrives on a cut cable


# ---- bad input everywhere ------------------------------------------------------------------------------

BAD_INPUT = [
    ["send", "VEL", "40000"], ["send", "VEL", "-32768"], ["send", "VEL", "fast"], ["send", "VEL"],
    ["send", "VEL", "1", "2"], ["send", "ENABLE", "2"], ["send", "VEL2", "200", "0"], ["send", "VEL2", "1"],
    ["send", "DIGOUT", "256", "0"], ["send", "SAY", "1,2,3"], ["send", "TTY2", "x" * 300], ["send", "NOSUCH"],
    ["send", "999"], ["send", "POLLING", "0"], ["send", "--hex", "FA FB 03 00 00 01"], ["send", "--hex", "zz"],
    ["send", ""], ["send", "SIM_SET_POSE", "1", "2"], ["send", "SIM_SET_POSE", "1", "2", str(2**40)],
    ["drive", "--vel", "100"], ["drive", "--vel", "100", "--for", "-1"], ["drive", "--vel", "99999", "--for", "1"],
    ["drive", "--distance", "100", "--turn", "5"], ["drive"], ["drive", "--vel", "x", "--for", "1"],
    ["drive", "--heading", "720"], ["drive", "--turn", ""],
    ["say", "A9:100"], ["say", "C4:6000"], ["say", "C4:x"], ["say", "nonsense"], ["say"], ["say", "300:256"],
    ["say", "--tune", "nosuch"], ["sonar-poll", "--count", "0"], ["sonar-poll", "--duration", "-1"],
    ["status", "--count", "0"], ["status", "--timeout", "-3"], ["sync", "--baud", "fast"], ["sync", "--port", "tcp://x"],
    ["decode", "FA FB 0"], ["decode", "zz"], ["decode", "--model", "nosuch", "FAFB03000000"],
    ["decode", "--dir", "up", "FAFB03000000"], ["sim", "--robots", "0"], ["sim", "--speed", "0"],
    ["sim", "--start", "a,b"], ["sim", "--model", "nosuch"], ["sim", "--listen", "nowhere"],
    ["sniff", "--dir", "sideways"], ["sniff", "--input", "x", "--listen", "pty"], ["replay", "x"],
    ["run"], ["nosuch-command"], ["drive", "--nosuch-option"],
]


@pytest.mark.parametrize("args", BAD_INPUT, ids=lambda a: " ".join(a)[:40])
def test_bad_input_exits_2_with_one_line_and_sends_nothing(args, capsys):
    with ScriptedRobot() as peer:
        uses_port = args[0] in ("send", "drive", "say", "sonar-poll", "status", "sync")
        argv = [*args, "--port", peer.port] if uses_port and "--port" not in args else args
        code = main(argv)
        err = capsys.readouterr()
        assert code == 2, (code, err.err)
        assert err.out == ""
        lines = [line for line in err.err.splitlines() if line.startswith("arosctl: error:")]
        assert len(lines) == 1, err.err
        assert "Traceback" not in err.err
        commands = [s for s in peer.received if s.type not in (0, 1, 2, 18)]  # beyond the handshake
        assert commands == [], commands


# ---- damaged capture files -------------------------------------------------------------------------------

def test_damaged_capture_lines_are_reported_and_skipped():
    text = "\n".join([
        "# header",
        "(1.000000) tx FAFB03000000",
        "(1.100000) rx FAFB0300",       # part of a packet: fine, the stream joins it
        "(1.100001) rx 0000",
        "garbage line",
        "(1.2) tx FAFB0300000",         # odd number of digits: truncated
        "(1.3) up FAFB03000000",        # unknown direction
        "(1.4) tx FAFB03010001",
        "(1.5) rx FAFB030000",          # half-written last line
    ])
    problems = []
    records = list(read_records(io.StringIO(text), problems.append))
    assert [p.line for p in problems] == [5, 6, 7]
    events = list(capture_events(records))
    packets = [(e.direction, e.item.wire) for e in events if isinstance(e.item, Packet)]
    assert packets == [("tx", parse_hex("FAFB03000000")), ("rx", parse_hex("FAFB03000000")),
                       ("tx", parse_hex("FAFB03010001"))]
    junk = [e.item.data for e in events if not isinstance(e.item, Packet)]
    assert junk == [parse_hex("FAFB030000")]  # the half-written packet is kept as junk, not lost


def test_sniff_reports_bad_lines_with_their_numbers(tmp_path, capsys):
    cap = tmp_path / "bad.aroslog"
    cap.write_text("(1.0) tx FAFB03000000\nnot a line\n(1.1) tx FAFB0301000\n(1.2) tx FAFB03010001\n")
    assert main(["sniff", "--input", str(cap), "--json"]) == 0
    out = capsys.readouterr()
    assert "line 2" in out.err and "line 3" in out.err
    assert out.out.count('"dir":"tx"') == 2


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([0x30, 0x31, 0x32, 0x33, 0x34]), st.binary(max_size=250))
def test_sip_packets_of_any_length_decode_without_raising(ptype, body):
    from arosctl.protocol.decode import decode_packet
    from arosctl.protocol.packet import frame

    decode_packet(Packet(frame(bytes([ptype]) + body))).to_json()
