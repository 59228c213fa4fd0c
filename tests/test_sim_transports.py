"""The simulator driven by the project's own client over TCP, a pty and sim://; maps; `arosctl sim`."""

from __future__ import annotations

import math
import subprocess
import threading
import time

import pytest

from arosctl.errors import BadFile
from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol.models import MODELS, get_model
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.connect import ConnectSettings, open_port
from arosctl.runtime.robot import LiveRobot
from arosctl.sim.clock import SimClock
from arosctl.sim.factory import SimSpec, make_robot
from arosctl.sim.server import SimServer
from arosctl.sim.world import builtin_world, load_map, parse_map
from conftest import MAPS, arosctl_exe

ROOM_MAP = """2D-Map
LineMinPos: -3000 -2000
LineMaxPos: 3000 2000
NumLines: 4
Cairn: RobotHome 0 0 0 "" ICON "Home"
LINES
-3000 -2000 3000 -2000
3000 -2000 3000 2000
3000 2000 -3000 2000
-3000 2000 -3000 -2000
DATA
"""


SPEED = 3.0  # faster than real time: the client's keep-alive (0.4 s) still beats the watchdog (2 s / 3)


@pytest.fixture(params=["tcp", "pty", "sim"])
def endpoint(request, tmp_path):
    """A port string for a p3dx-sh in a 6 m × 4 m room, over each transport."""
    map_file = tmp_path / "room.map"
    map_file.write_text(ROOM_MAP)
    if request.param == "sim":
        yield f"sim://p3dx-sh?map={map_file}&seed=1&speed={SPEED}"
        return
    server = SimServer(SimClock(SPEED))
    robot = make_robot(SimSpec("p3dx-sh", str(map_file), seed=1), now=0.0)
    ep = server.add_tcp(robot, "127.0.0.1", 0) if request.param == "tcp" else server.add_pty(robot)
    with server:
        yield f"tcp://{ep.label}" if request.param == "tcp" else ep.pty_path


def connect(port: str) -> LiveRobot:
    link, _spec = open_port(ConnectSettings(port=port), lambda _message: None)  # the way every command opens
    robot = LiveRobot(link, SessionOptions())
    robot.connect(timeout=3.0)
    return robot


def settle(robot: LiveRobot, timeout: float = 15.0):
    """Wait until a SIP shows the robot at rest after having moved."""
    robot.wait_for_sip(lambda s: s.moving, timeout=3.0)
    return robot.wait_for_sip(lambda s: not s.moving and s.vel_mm_s == 0, timeout=timeout)


def test_drive_1000_mm_forward(endpoint):
    with connect(endpoint) as robot:
        robot.enable_motors()
        robot.send("MOVE", 1000)
        sip = settle(robot)
        assert robot.pose.x_mm == pytest.approx(1000, rel=0.02)
        assert sip.x_mm == pytest.approx(1000, rel=0.02)
        assert abs(sip.y_mm) < 20


def test_rotate_90_degrees(endpoint):
    with connect(endpoint) as robot:
        robot.enable_motors()
        robot.send("DHEAD", 90)
        sip = settle(robot)
        assert abs(sip.th_deg - 90) <= 2


def test_sonar_matches_known_walls(endpoint):
    # LiveRobot at the origin of a 6 m × 4 m room: sonar 0 looks left at the wall y = 2000 from
    # y = 136; sonars 3 and 4 look ±10° ahead at x = 3000 from x = 166; 7 looks right.
    poses = get_model("p3dx-sh").sonar_poses
    expected = {0: 2000 - poses[0].y_mm, 7: 2000 + poses[7].y_mm, 3: 3000 - poses[3].x_mm,
                4: 3000 - poses[4].x_mm, 11: 3000 + poses[11].x_mm}
    with connect(endpoint) as robot:
        readings: dict[int, int] = {}
        deadline = time.monotonic() + 3
        while set(expected) - set(readings) and time.monotonic() < deadline:
            sip = robot.wait_for_sip(timeout=1.0)
            readings.update(sip.sonar_mm)
        for index, want in expected.items():
            assert readings[index] == pytest.approx(want, rel=0.05), index


def test_walls_stop_the_robot_and_set_stall_bits(endpoint):
    with connect(endpoint) as robot:
        robot.enable_motors()
        robot.send("VEL", 500)
        sip = robot.wait_for_sip(lambda s: s.left_stall and s.right_stall, timeout=15.0)
        radius = max(425, 511) / 2
        assert sip.x_mm == pytest.approx(3000 - radius, abs=40)  # never through the wall
        robot.send("VEL", 0)


@pytest.mark.parametrize("model", ["p3dx-sh", "p3at-sh", "amigo-sh", "peoplebot-sh", "powerbot"])
def test_identity_per_model_over_tcp(model):
    server = SimServer(SimClock())
    ep = server.add_tcp(make_robot(SimSpec(model), now=0.0), "127.0.0.1", 0)
    with server, connect(f"tcp://{ep.label}") as robot:
        assert robot.identity.subclass == model
        assert robot.model.subclass == model
        assert robot.config.subtype == model and robot.config.serial == "SIM"


def test_a_client_that_leaves_without_close_leaves_the_simulator_serving():
    gone = threading.Event()
    server = SimServer(SimClock(), log=lambda line: gone.set() if "client disconnected" in line else None)
    ep = server.add_tcp(make_robot(SimSpec(), now=0.0), "127.0.0.1", 0)
    with server:
        link = open_link(parse_port(f"tcp://{ep.label}"))
        robot = LiveRobot(link, SessionOptions())
        robot.connect(timeout=3.0)
        robot.send("ENABLE", 1)
        robot.send("VEL", 300)
        robot._halt_thread()
        link._sock.close()  # vanish: no CLOSE, no stop
        with connect(f"tcp://{ep.label}") as again:  # at once: not refused as busy
            assert gone.is_set()
            sip = again.wait_for_sip(timeout=2.0)
            assert not sip.motors_enabled and sip.vel_mm_s == 0


def test_a_newcomer_seen_before_the_last_clients_leaving_is_not_refused():
    # The simulator's loop may see a connection waiting before it has read the previous client's
    # hang-up: the robot is free, and the newcomer must get it, not a "robot busy".
    import socket

    lines: list[str] = []
    server = SimServer(SimClock(), log=lines.append)  # not started: the test plays its loop
    ep = server.add_tcp(make_robot(SimSpec(), now=0.0), "127.0.0.1", 0)
    try:
        first = socket.create_connection(("127.0.0.1", server.tcp_port))
        server._accept(ep)
        assert ep.client is not None
        first.close()
        second = socket.create_connection(("127.0.0.1", server.tcp_port))
        server._accept(ep)  # the connection handled first, the hang-up not yet read
        host, port = second.getsockname()
        assert ep.client_addr == f"{host}:{port}", lines
        assert not any("busy" in line for line in lines), lines
        second.settimeout(0.2)
        with pytest.raises(TimeoutError):
            second.recv(100)  # no busy line, no hang-up: it holds the robot
        second.close()
    finally:
        server.stop()


def test_a_bash_loop_of_one_shot_commands_never_finds_the_robot_busy():
    with subprocess.Popen([*arosctl_exe(), "sim", "--listen", "127.0.0.1:0", "-q"], stdout=subprocess.PIPE,
                          text=True) as sim:
        try:
            port = sim.stdout.readline().strip()
            codes = [subprocess.run([*arosctl_exe(), "send", "-q", "--port", port, "PULSE"], capture_output=True,
                                    text=True, timeout=60).returncode for _ in range(20)]
            assert codes == [0] * 20
        finally:
            sim.terminate()


def test_builtin_world_needs_no_file():
    world = builtin_world()
    assert world.segments and not world.collides(0, 0, 300)


def test_malformed_map_names_the_line(tmp_path):
    bad = tmp_path / "bad.map"
    bad.write_text("2D-Map\nLINES\n0 0 100 100\n0 0 x 5\n")
    with pytest.raises(BadFile, match="line 4"):
        load_map(bad)
    with pytest.raises(BadFile, match="line 1"):
        parse_map(["not a map"], "x.map")


def test_map_tolerates_unknown_lines_and_reads_robothome(tmp_path):
    world = parse_map(ROOM_MAP.replace("LINES", "Frobnicate: 1 2 3\nLINES").splitlines())
    assert world.home == (0.0, 0.0, 0.0) and len(world.segments) == 4


@pytest.mark.skipif(not MAPS.is_dir(), reason="../shared/maps is not beside this checkout (third-party maps "
                    "are not committed)")
@pytest.mark.parametrize("name", ["triangle.map", "office.map", "ActivMediaLab.map", "AMROffice.map"])
def test_shared_maps_load_and_serve(name):
    world = load_map(MAPS / name)
    assert world.segments
    if name == "AMROffice.map":
        # 243 map lines, and the four sides of each of its five Sim.BoxObstacle boxes
        assert len(world.points) == 23181 and len(world.segments) == 243 + 5 * 4
    if name == "triangle.map":
        assert world.home == (5090.0, 3580.0, 54.0)
    fw = make_robot(SimSpec("p3dx-sh", str(MAPS / name)), now=0.0, world=world)
    x, y, th = fw.pose
    reading = world.sonar_range(x, y, math.radians(th), 5000)
    assert reading is None or 0 < reading <= 5000


def test_arosctl_sim_runs_in_the_foreground_on_localhost():
    proc = subprocess.Popen([*arosctl_exe(), "sim", "--listen", "127.0.0.1:0", "--robots", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline().strip()
        second = proc.stdout.readline().strip()
        assert first.startswith("tcp://127.0.0.1:") and second.startswith("tcp://127.0.0.1:")
        with connect(second) as robot:
            assert robot.identity.subclass == "p3dx-sh"
        proc.terminate()
        _out, err = proc.communicate(timeout=10)
        assert proc.returncode == 0, err
        assert "client connected" in err and "stopped" in err
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.xdist_group("localhost-8101")  # the usual port: one test at a time uses it
def test_arosctl_sim_default_binds_127_0_0_1_port_8101():
    proc = subprocess.Popen([*arosctl_exe(), "sim"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()
        if not line:
            pytest.skip(f"port 8101 is taken here: {proc.stderr.read().strip()}")
        assert line == "tcp://127.0.0.1:8101"
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_arosctl_sim_pty_prints_a_path_and_makes_the_link(tmp_path):
    link = tmp_path / "robot"
    proc = subprocess.Popen([*arosctl_exe(), "sim", "--pty", "--link", str(link), "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == str(link)
        with connect(str(link)) as robot:
            assert robot.identity is not None
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert not link.exists()


@pytest.mark.parametrize("model", sorted(MODELS))
def test_every_model_over_sim_url_has_its_identity_and_units(model):
    with connect(f"sim://{model}?speed={SPEED}") as robot:
        assert robot.identity.subclass == model and robot.model.subclass == model
        assert robot.identity.robot_class == get_model(model).robot_class
        sip = robot.wait_for_sip(timeout=2.0)
        assert sip.model == model
        assert robot.config.transvelmax_mm_s <= get_model(model).max_vel_mm_s


def test_a_listener_polled_from_a_loop_takes_one_client_and_turns_the_next_away():
    """What the simulator's one loop does with each robot's listener: look (nothing waiting: no
    client, nobody refused), take the first client, then refuse the second with the busy line."""
    import select

    from arosctl.links.base import LinkBusy
    from arosctl.links.listen import Acceptor
    from arosctl.links.tcp import TcpLink

    with Acceptor.tcp("127.0.0.1", 0) as listener:
        assert listener.accept(0) is None and listener.turn_away("nobody") is None
        first = TcpLink("127.0.0.1", listener.port)
        assert select.select([listener], [], [], 3.0)[0], "a waiting client makes the listener readable"
        held = listener.accept(0)
        assert held is not None
        second = TcpLink("127.0.0.1", listener.port)
        assert select.select([listener], [], [], 3.0)[0]
        holder = held.description.removeprefix("tcp://")
        refused = listener.turn_away(holder)
        assert refused is not None and refused.startswith("127.0.0.1:") and refused != holder
        with pytest.raises(LinkBusy, match=f"another client holds {holder}"):
            second.read(256, 3.0)
        first.write(b"still here")
        assert held.read(256, 3.0) == b"still here"  # the first client is undisturbed
        for link in (first, second, held):
            link.close()


def test_a_client_that_reads_nothing_is_dropped_not_waited_for():
    """The simulator's listeners give their clients `send_timeout=0`: one stuck client must not
    stall the loop that serves every robot."""
    from arosctl.links.base import LinkClosed
    from arosctl.links.listen import Acceptor
    from arosctl.links.tcp import TcpLink

    with Acceptor.tcp("127.0.0.1", 0, send_timeout=0.0) as listener:
        stuck = TcpLink("127.0.0.1", listener.port)  # connects, then never reads
        served = listener.accept(3.0)
        assert served is not None
        chunk = bytes(1 << 20)
        t0 = time.monotonic()
        with pytest.raises(LinkClosed, match="reads nothing"):
            for _ in range(512):  # far more than any socket buffers
                served.write(chunk)
        assert time.monotonic() - t0 < 5.0
        served.close()
        stuck.close()


def test_sim_pty_link_onto_an_existing_path_is_one_line_and_exit_2(tmp_path):
    taken = tmp_path / "robot"
    taken.write_text("someone's file")
    r = subprocess.run([*arosctl_exe(), "sim", "--pty", "--link", str(taken)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.splitlines()[0] == f"arosctl: error: --link {taken}: that path exists already"
    assert "Errno" not in r.stderr and taken.read_text() == "someone's file"


def test_a_client_that_never_completes_the_handshake_is_dropped_and_one_with_a_session_keeps_its_robot():
    # Two robots of one simulator, two clients arriving together: one completes the handshake, the
    # other sends one byte and then nothing. The silent one is hung up on (after 5 s); the other,
    # by then as long connected, still has its robot.
    import socket

    from arosctl.protocol.commands import encode

    lines: list[str] = []
    server = SimServer(SimClock(), log=lines.append)
    eps = [server.add_tcp(make_robot(SimSpec(), now=0.0), "127.0.0.1", 0) for _ in range(2)]
    with server:
        talker, silent = (socket.create_connection(("127.0.0.1", ep.listener.port)) for ep in eps)
        talker.settimeout(5.0)
        silent.settimeout(30.0)
        talker.sendall(b"".join(encode(f"SYNC{step}") for step in range(3)))
        reply = b""
        while b"arosctl-sim" not in reply:  # the SYNC2 reply names the robot
            reply += talker.recv(4096)
        assert b"arosctl-sim" in reply
        silent.sendall(b"\xfa")
        t0 = time.monotonic()
        assert silent.recv(100) == b""  # hung up on
        assert time.monotonic() - t0 >= 4.0
        talker.sendall(encode("OPEN", 1))
        assert talker.recv(4096)  # SIPs: the robot is still this client's
        assert any("no handshake within 5 s" in line for line in lines), lines
        assert not any(eps[0].label in line and "disconnected" in line for line in lines), lines
        talker.close()
        silent.close()


def test_an_ipv6_simulator_prints_an_address_that_port_takes_back():
    """`sim --listen [::1]:0` prints `tcp://[::1]:PORT`, and `--port` connects to what it printed."""
    import socket as _socket

    if not _socket.has_ipv6:
        pytest.skip("no IPv6 on this machine")
    try:
        with _socket.socket(_socket.AF_INET6) as probe:
            probe.bind(("::1", 0))
    except OSError:
        pytest.skip("::1 cannot be bound here")
    proc = subprocess.Popen([*arosctl_exe(), "sim", "--listen", "[::1]:0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        address = proc.stdout.readline().strip()
        assert address.startswith("tcp://[::1]:"), address
        r = subprocess.run([*arosctl_exe(), "status", "--port", address, "--json"], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 0, r.stderr
        assert f'"link":{{"port":"{address}"' in r.stdout.replace(" ", ""), r.stdout
    finally:
        proc.terminate()
        proc.communicate(timeout=20)
