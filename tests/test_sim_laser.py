"""The simulated laser, started as the vendor library starts it, over TCP.

The client here is deliberately bare: a socket, hand-built packets and the decoders. After the
handshake it plays the vendor library's start-up (`36 -90`, `37 90`, `38 100`, `35 2`, or the
SIM_LRF_* numbers), collects complete scans and checks every range against a brute-force ray cast
written in this file (every wall and every map point, no grid).
"""

from __future__ import annotations

import math
import re
import socket
import struct
import time

import pytest

from arosctl.protocol.command_view import CommandNamer
from arosctl.protocol.config_packet import decode_config
from arosctl.protocol.laser_mounts import laser_mount
from arosctl.protocol.laser_scan import LaserScan, ScanAssembler
from arosctl.protocol.models import get_model
from arosctl.protocol.packet import Packet, PacketParser, frame
from arosctl.protocol.server_packets import decode_sim_laser, decode_sim_laser_ext
from arosctl.sim.firmware import SimFirmware
from arosctl.sim.laser import LASER_MAX_MM
from arosctl.sim.server import SimServer
from arosctl.sim.world import POINT_RADIUS_MM, parse_map

# A room with a slanted wall, a short wall seen end-on, a row of map points and a diagonal one
# (points on a 20 mm grid, as maps have them: the laser must not slip between them).
ROOM = """2D-Map
MinPos: -3000 -2000
MaxPos: 4000 3000
Cairn: RobotHome 1000 500 30 "" ICON "Home"
LINES
-3000 -2000 4000 -2000
4000 -2000 4000 3000
4000 3000 -3000 3000
-3000 3000 -3000 -2000
1500 1200 2500 1800
2000 -500 2000 -1500
DATA
""" + "\n".join(f"{x} 2500" for x in range(-200, 1001, 20)) + "\n" + "\n".join(
    f"{x} {x - 2000}" for x in range(2500, 3201, 20)) + "\n"


def com_int(number: int, value: int) -> bytes:
    """A command with an integer argument, byte for byte as the vendor library's comInt sends it."""
    return frame(bytes((number, 0x3B if value >= 0 else 0x1B)) + struct.pack("<H", abs(value)))


def brute_force_range(segments, points, x, y, heading, max_range):
    """Nearest hit of a ray against every segment and every point disc, or None."""
    c, s = math.cos(heading), math.sin(heading)
    best = math.inf
    for x1, y1, x2, y2 in segments:
        ex, ey = x2 - x1, y2 - y1
        den = c * ey - s * ex
        if abs(den) < 1e-12:
            continue
        t = ((x1 - x) * ey - (y1 - y) * ex) / den
        u = ((x1 - x) * s - (y1 - y) * c) / den
        if t >= 0 and 0 <= u <= 1:
            best = min(best, t)
    r = POINT_RADIUS_MM
    for px, py in points:
        along = (px - x) * c + (py - y) * s
        across = (px - x) * s - (py - y) * c
        if along > 0 and abs(across) < r:
            best = min(best, along - math.sqrt(r * r - across * across))
    return best if best <= max_range else None


class BareClient:
    """A TCP client that speaks the protocol with hand-built packets (no arosctl session)."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.parser = PacketParser()
        self.backlog: list[Packet] = []

    def packets(self, deadline: float):
        while time.monotonic() < deadline:
            while self.backlog:
                yield self.backlog.pop(0)
            self.sock.settimeout(max(0.05, deadline - time.monotonic()))
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            if not data:
                return
            self.backlog += [p for p in self.parser.feed(data) if isinstance(p, Packet)]

    def expect(self, ptype: int, timeout: float = 10.0) -> Packet:
        for p in self.packets(time.monotonic() + timeout):
            if p.type == ptype:
                return p
        raise AssertionError(f"no packet 0x{ptype:02X} in time")

    def connect(self) -> None:
        for step in (0, 1, 2):
            self.sock.sendall(frame(bytes((step,))))
            self.expect(step)
        self.sock.sendall(com_int(1, 1))  # OPEN 1, as the vendor library sends it
        self.sock.sendall(com_int(18, 1))  # CONFIG 1
        config = self.expect(0x20)
        assert b"SIM\x00" in config.payload  # the serial by which the vendor library spots a simulator

    def scans(self, count: int, timeout: float = 15.0) -> tuple[list[LaserScan], list[str]]:
        """`count` complete scans, and the packet sequence seen meanwhile ('S' SIP, 'L' laser)."""
        assembler = ScanAssembler()
        out: list[LaserScan] = []
        order: list[str] = []
        for p in self.packets(time.monotonic() + timeout):
            if p.type in (0x32, 0x33):
                order.append("S")
            elif p.type in (0x60, 0x61):
                decoded = decode_sim_laser_ext(p.payload) if p.type == 0x61 else decode_sim_laser(p.payload)
                assert decoded.count <= 32
                order.append("L")
                scan = assembler.feed(decoded)
                if scan is not None:
                    out.append(scan)
                    if len(out) == count:
                        return out, order
        raise AssertionError(f"only {len(out)} complete scan(s) in time")

    def close(self) -> None:
        self.sock.sendall(com_int(2, 1))
        self.sock.close()


@pytest.fixture
def room_server():
    world = parse_map(ROOM.splitlines(), "room")
    robot = SimFirmware(get_model("p3dx-sh"), world, start=world.home or (0, 0, 0), seed=3)
    server = SimServer()
    server.add_tcp(robot, "127.0.0.1", 0)
    with server:
        yield server, world, robot


def expected_ranges(world, start_deg: float, step_deg: float, n: int, model: str = "p3dx-sh") -> list[int]:
    mount = laser_mount(model)
    assert mount is not None and mount.x_mm > 0
    x0, y0, th0 = world.home
    th = math.radians(th0)
    lx, ly = x0 + mount.x_mm * math.cos(th), y0 + mount.x_mm * math.sin(th)
    segs = [(s.x1, s.y1, s.x2, s.y2) for s in world.segments]
    out = []
    for i in range(n):
        r = brute_force_range(segs, world.points, lx, ly, th + math.radians(start_deg + i * step_deg), LASER_MAX_MM)
        out.append(LASER_MAX_MM if r is None else round(r))
    return out


def test_vendor_laser_start_up_gives_complete_scans_that_match_the_map(room_server):
    server, world, _robot = room_server
    client = BareClient(server.tcp_port)
    try:
        client.connect()
        for number, value in ((36, -90), (37, 90), (38, 100), (35, 2)):
            client.sock.sendall(com_int(number, value))
        scans, order = client.scans(3)
    finally:
        client.close()
    want = expected_ranges(world, -90, 1, 181)
    for scan in scans:
        assert len(scan.ranges_mm) == 181
        bad = [(i - 90, got, exp) for i, (got, exp) in enumerate(zip(scan.ranges_mm, want, strict=True))
               if abs(got - exp) > 1]
        assert not bad, f"readings (bearing, got, expected) off: {bad[:10]}"
    # The map's walls, the slanted wall and the point rows are all in view: ranges vary widely.
    assert min(want) < 1500 and max(want) > 3000
    # One complete scan per SIP cycle: 181 readings = 6 packets right after each SIP.
    text = "".join(order)
    body = text[text.index("SLLLLLL"):text.rindex("S")]
    assert body and all(chunk == "LLLLLL" for chunk in body.split("S")[1:])


def test_sim_lrf_commands_set_field_of_view_and_resolution(room_server):
    server, world, _robot = room_server
    client = BareClient(server.tcp_port)
    try:
        client.connect()
        for number, value in ((231, -45), (232, 45), (233, 50), (230, 2)):  # half-degree steps over 90°
            client.sock.sendall(com_int(number, value))
        (scan,), _ = client.scans(1)
        client.sock.sendall(com_int(230, 1))  # the older packet type, 0x60
        client.expect(0x60)
    finally:
        client.close()
    assert len(scan.ranges_mm) == 181
    want = expected_ranges(world, -45, 0.5, 181)
    assert all(abs(a - b) <= 1 for a, b in zip(scan.ranges_mm, want, strict=True))


def test_a_robot_without_a_laser_sends_no_scans():
    world = parse_map(ROOM.splitlines(), "room")
    fw = SimFirmware(get_model("amigo"), world, start=world.home or (0, 0, 0), seed=1)
    for step in (0, 1, 2):
        fw.receive_data(frame(bytes((step,))), 0.0)
    fw.receive_data(com_int(1, 1) + com_int(35, 2), 0.0)
    fw.advance(1.0)
    sent = [p.type for p in PacketParser().feed(fw.data_to_send()) if isinstance(p, Packet)]
    assert 0x32 in sent and not {0x60, 0x61} & set(sent)
    assert any("no laser" in line for line in fw.log)


def test_commands_35_to_38_are_named_as_laser_commands_only_to_a_simulator():
    from arosctl.protocol.config_packet import Config, encode_config

    def config_packet(serial: str) -> Packet:
        wire = encode_config(Config(robot_type="Pioneer", subtype="p3dx-sh", serial=serial), upto=None)
        return Packet(wire)

    laser = [Packet(com_int(n, v)) for n, v in ((36, -90), (37, 90), (38, 100), (35, 2))]
    for serial, names in (("SIM", ["SIM_LASER_FOV_START", "SIM_LASER_FOV_END", "SIM_LASER_RES", "SIM_LASER_ENABLE"]),
                          ("DX123", ["GRIPPERVAL", "GRIPPERPACREQUEST", "GYROCALCW", "ADSEL"])):
        namer = CommandNamer()
        config = config_packet(serial)
        from arosctl.protocol.decode import decode_packet

        namer.robot_packet(config.type, decode_packet(config, get_model("p3dx-sh")))
        views = [namer.command(p) for p in laser]
        assert [v.name for v in views] == names
        assert views[0].arg == -90


def run_cli(*args: str):
    import subprocess

    from conftest import arosctl_exe

    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=60)


def test_status_laser_shows_the_nearest_return_per_sector():
    import json

    r = run_cli("status", "--port", "sim://", "--laser", "--json")
    assert r.returncode == 0, r.stderr
    laser = json.loads(r.stdout)["laser"]
    assert laser["readings"] == 181 and laser["fov_deg"] == [-90.0, 90.0]
    sectors = laser["sectors"]
    assert len(sectors) == 8 and sectors[0]["from_deg"] == -90 and sectors[-1]["to_deg"] == 90
    # The built-in room: walls 5 m around the origin, a box ahead and to the left. The laser sits
    # 21 mm ahead of the centre, so straight ahead is 4979 mm. The box's corner (2500, 2000) lies at
    # 38.9°: the nearest beam is the one at 39°, which meets the box's near face x = 2500.
    ahead = sectors[4]
    assert ahead["from_deg"] == 0 and ahead["min_mm"] == 4979 and ahead["bearing_deg"] == 0
    corner = sectors[5]
    assert corner["bearing_deg"] == 39 and corner["min_mm"] == round((2500 - 21) / math.cos(math.radians(39)))
    assert laser["min_mm"] == min(s["min_mm"] for s in sectors) == corner["min_mm"]
    text = run_cli("status", "--port", "sim://", "--laser")
    assert text.returncode == 0 and "LASER 181 readings: " in text.stdout and "0..22° 4979@0°" in text.stdout


@pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning")  # the peer must not crash
def test_status_laser_on_a_robot_that_is_not_a_simulator_is_refused():
    from peers import ScriptedRobot

    robot = ScriptedRobot(name="Pioneer")  # not named as a simulator in its SYNC2 reply
    real_config = robot.firmware.config
    robot.firmware.config = lambda: real_config()._replace(serial="X1")  # nor one by its serial
    with robot:
        r = run_cli("status", "--port", robot.port, "--laser")
    assert r.returncode == 2 and "--laser needs a simulator" in r.stderr
    configs = [decode_config(p.wire[4:-2]) for p in robot.sent if p.type == 0x20]
    assert configs and all(c.serial == "X1" for c in configs), "the robot's CONFIG said serial X1, not SIM"
    assert not any(p.type in (35, 230) for p in robot.received), "no laser command was sent to a non-simulator"


def test_dashboard_laser_view_and_log_name_the_laser_commands():
    from arosctl.links.resolve import open_link, parse_port
    from arosctl.protocol.session import SessionOptions
    from arosctl.runtime.robot import LiveRobot
    from arosctl.ui.dashboard import Dashboard
    from arosctl.ui.render_ansi import render_ansi
    from peers import ScriptedRobot

    with ScriptedRobot() as peer:
        robot = LiveRobot(open_link(parse_port(peer.port)), SessionOptions())
        robot.connect(timeout=3)
        board = Dashboard(robot)
        try:
            board.view = "laser"
            assert "no laser scan" in render_ansi(board.render(100), 100, color=False)
            for number, value in ((36, -90), (37, 90), (38, 100), (35, 2)):  # the vendor library's start-up
                robot.send_packet(com_int(number, value))
            scan = robot.wait_for_scan(timeout=5)
            robot.wait_for_scan(timeout=5)  # the board has taken at least one by now
            text = render_ansi(board.render(100), 100, color=False)
            assert re.search(r"^ *laser: 181 readings, [0-9.]+ s old$", text, re.M), text  # one line, not wrapped
            nearest = min(s.min_mm for s in scan.sectors() if s.min_mm is not None)
            assert str(nearest) in text
            board.view = "log"
            log = render_ansi(board.render(100), 100, color=False)
            assert "tx SIM_LASER_FOV_START (36) -90" in log and "tx SIM_LASER_ENABLE (35) 2" in log
            assert "SIM_LASER_EXT" not in log  # six packets a cycle: not logged one by one
        finally:
            board.close()
            robot.close()


def test_sniff_names_35_to_38_by_the_session_it_reads(tmp_path):
    capture = tmp_path / "laser.aroslog"
    sent = run_cli("send", "--port", "sim://", "36", "-90", "--capture", str(capture))
    assert sent.returncode == 0, sent.stderr
    sniffed = run_cli("sniff", "--input", str(capture))
    assert sniffed.returncode == 0, sniffed.stderr
    assert "tx SIM_LASER_FOV_START (36) -90" in sniffed.stdout and "GRIPPERVAL" not in sniffed.stdout


def test_decode_names_the_laser_commands_when_told_the_robot_is_a_simulator():
    wire = com_int(36, -90).hex(" ")
    as_sim = run_cli("decode", "--dir", "tx", "--sim", wire)
    plain = run_cli("decode", "--dir", "tx", wire)
    assert as_sim.returncode == plain.returncode == 0, as_sim.stderr + plain.stderr
    assert as_sim.stdout.strip() == "SIM_LASER_FOV_START (36) -90"
    assert plain.stdout.strip() == "GRIPPERVAL (36) -90"


def test_send_gives_the_old_laser_numbers_their_own_ranges_on_a_simulator():
    import json

    # To firmware 37 is GRIPPERPACREQUEST and 38 GYROCALCW; to a simulator they set the laser.
    r = run_cli("send", "--port", "sim://", "--json", "37", "-90")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["name"] == "SIM_LASER_FOV_END" and json.loads(r.stdout)["arg"] == -90
    r = run_cli("send", "--port", "sim://", "--json", "38", "50")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["name"] == "SIM_LASER_RES"
    r = run_cli("send", "--port", "sim://", "38", "-5")  # the laser's resolution is positive
    assert r.returncode == 2 and "SIM_LASER_RES -5 is out of range" in r.stderr
    r = run_cli("send", "--dry-run", "37", "-90")  # no simulator: the firmware's command and range
    assert r.returncode == 2 and "GRIPPERPACREQUEST" in r.stderr


def test_the_python_api_sends_the_old_laser_numbers_with_their_own_ranges_to_a_simulator():
    import arosctl
    from lockstep import LockstepLink, api_robot, firmware

    link = LockstepLink(firmware())
    with api_robot(link) as robot:
        wire = robot.send(37, -90)  # to firmware GRIPPERPACREQUEST, whose range stops at 0
        assert wire[3:7] == bytes((37, 0x1B, 90, 0))  # 37, a negative integer (0x1B), 90
        robot.send(36, -120)
        robot.send(38, 50)
        list(robot.sips(count=1, timeout=5))  # the commands have reached the firmware
        laser = link.firmware.laser
        assert (laser.fov_start_deg, laser.fov_end_deg, laser.res_deg) == (-120.0, -90.0, 0.5)
        with pytest.raises(arosctl.UsageError, match="SIM_LASER_RES -5 is out of range"):
            robot.send(38, -5)
