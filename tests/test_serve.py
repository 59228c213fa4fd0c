"""`arosctl serve` as its users run it: a real serve process in front of the in-process simulator
(sim://) or of a TCP `arosctl sim`, real arosctl commands as its clients over TCP and a pty, a
watcher in this process (a runtime `LiveRobot`) as the witness of what the robot does."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest

from arosctl.io.aroslog import open_text, read_records
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.connect import ConnectSettings, open_port
from arosctl.runtime.robot import LiveRobot, at_rest
from conftest import CAPTURES, arosctl_exe

MOVING = 190  # mm/s: a robot told VEL 200 is under way


class Served:
    """A serve process (and the simulator behind it), its addresses and its log."""

    def __init__(self, robot: str, *, pty: bool = False) -> None:
        self.sim: subprocess.Popen[str] | None = None
        port = "sim://?seed=1"
        if robot == "tcp-sim":
            self.sim = subprocess.Popen([*arosctl_exe(), "sim", "--listen", "127.0.0.1:0", "-q"],
                                        stdout=subprocess.PIPE, text=True)
            assert self.sim.stdout is not None
            port = self.sim.stdout.readline().strip()
        args = [*arosctl_exe(), "serve", "--port", port, "--listen", "127.0.0.1:0"] + (["--pty"] if pty else [])
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        self.pty_path = self.proc.stdout.readline().strip() if pty else None
        self.address = self.proc.stdout.readline().strip()
        assert self.address.startswith("127.0.0.1:"), (self.address, self._stderr_now())
        self.log: list[str] = []
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read_log, name="test-serve-log", daemon=True)
        self._reader.start()

    def _stderr_now(self) -> str:
        self.proc.kill()
        return self.proc.communicate(timeout=10)[1]

    def _read_log(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            with self._changed:
                self.log.append(line.rstrip("\n"))
                self._changed.notify_all()

    def wait_log(self, text: str, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        with self._changed:
            while not any(text in line for line in self.log):
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._changed.wait(left)
            return True

    def close(self) -> None:
        for proc in (self.proc, self.sim):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=20)
        self._reader.join(timeout=5)

    def __enter__(self) -> Served:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@pytest.fixture(params=["sim-url", "tcp-sim"])
def served(request):
    with Served(request.param) as s:
        yield s


def watcher(address: str) -> LiveRobot:
    link, _spec = open_port(ConnectSettings(port=address), lambda _m: None)
    robot = LiveRobot(link, SessionOptions())
    robot.connect(timeout=10.0)
    return robot


def arosctl(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=timeout)


def driving(port: str, seconds: float = 30) -> subprocess.Popen[str]:
    return subprocess.Popen([*arosctl_exe(), "drive", "--port", port, "--enable", "--vel", "200", "--for",
                             str(seconds)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def speeds(robot: LiveRobot) -> list[tuple[float, float]]:
    """(arrival, vel mm/s) of every SIP from now on, as they come."""
    seen: list[tuple[float, float]] = []
    from arosctl.protocol import session as s
    from arosctl.protocol.sip import Sip

    def note(ev) -> None:
        if isinstance(ev.event, s.PacketReceived) and isinstance(ev.event.decoded, Sip):
            seen.append((time.monotonic(), ev.event.decoded.vel_mm_s))

    robot.add_listener(note)
    return seen


def final_x(drive_output: str) -> int:
    """The x of `drive`'s last line: `x=300 mm y=0 mm th=0.0° …`."""
    return int(drive_output.split("x=")[1].split(" mm")[0])


def end(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGCONT)
        proc.kill()
    proc.communicate(timeout=20)


def test_a_logger_and_a_driver_at_once_and_a_watcher_coming_and_going_does_not_cut_the_motion(served):
    with watcher(served.address) as logger:
        seen = speeds(logger)
        drive = driving(served.address, seconds=6)
        try:
            logger.wait_for_sip(lambda sip: sip.vel_mm_s >= MOVING, timeout=20)
            since = time.monotonic()
            for _ in range(2):  # one-shot watchers: each connects, reads, closes (its VEL 0 / RVEL 0 dropped)
                result = arosctl("status", "--port", served.address, "--json")
                assert result.returncode == 0, result.stderr
                assert '"type":"sip"' in result.stdout
            until = time.monotonic()
            _out, err = drive.communicate(timeout=60)
        finally:
            end(drive)
        assert drive.returncode == 0, err
        during = [v for t, v in seen if since <= t <= until]
        assert during and min(during) >= MOVING, during
        assert served.wait_log("dropped (VEL 0: not the holder)")
        assert served.wait_log("became the holder (ENABLE 1)")


def test_an_interrupted_watcher_leaves_the_drivers_motion_alone(served):
    """`timeout` on a logger (SIGTERM) ends a session that never moved the robot: it sends no panic
    stop, so another client's drive goes on, and its line says that nothing was stopped."""
    with watcher(served.address) as logger:
        seen = speeds(logger)
        drive = driving(served.address, seconds=30)
        log = subprocess.Popen([*arosctl_exe(), "sonar-poll", "--port", served.address, "--csv"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            logger.wait_for_sip(lambda sip: sip.vel_mm_s >= MOVING, timeout=20)
            assert log.stdout is not None and log.stdout.readline().startswith("t,")  # it is logging
            log.send_signal(signal.SIGTERM)
            _out, err = log.communicate(timeout=30)
            after = len(seen)
            logger.wait_for_sip(lambda _sip: len(seen) >= after + 10, timeout=20)  # a second of SIPs since
            assert drive.poll() is None, drive.communicate()
        finally:
            end(log)
            end(drive)
        assert log.returncode == 130, err
        assert "this session never moved the robot" in err or "it never moved the robot" in err, err
        assert [v for _t, v in seen[after:]] and min(v for _t, v in seen[after:]) >= MOVING, seen[after:]
        assert not [line for line in served.log if "ESTOP" in line], served.log


def test_an_estop_from_a_watcher_stops_the_robot(served):
    with watcher(served.address) as logger:
        drive = driving(served.address)
        try:
            logger.wait_for_sip(lambda sip: sip.vel_mm_s >= MOVING, timeout=20)
            result = arosctl("send", "--port", served.address, "ESTOP")
            assert result.returncode == 0, result.stderr
            logger.wait_for_sip(at_rest, timeout=5)
            assert served.wait_log("stop sent (ESTOP)")
        finally:
            end(drive)


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGSTOP], ids=["kill-9", "SIGSTOP"])
def test_a_holder_killed_or_frozen_gets_the_robot_stopped_within_2_5_s(served, how):
    with watcher(served.address) as logger:
        logger.send("SETA", -3000)  # a setting from anyone: the stop itself takes no time to see
        drive = driving(served.address)
        try:
            logger.wait_for_sip(lambda sip: sip.vel_mm_s >= MOVING, timeout=20)
            signalled = time.monotonic()
            drive.send_signal(how)
            logger.wait_for_sip(at_rest, timeout=10)
            took = time.monotonic() - signalled
            assert served.wait_log("robot stopped for it")
        finally:
            end(drive)
        assert took <= 2.5, f"the robot stood {took:.2f} s after the holder's {how.name}"


def test_the_pose_persists_from_one_one_shot_command_to_the_next(served):
    xs = []
    for _ in range(2):
        result = arosctl("drive", "--port", served.address, "--enable", "--distance", "300")
        assert result.returncode == 0, result.stderr
        xs.append(final_x(result.stdout))
    assert xs[0] == pytest.approx(300, abs=20) and xs[1] == pytest.approx(600, abs=40), xs


def test_a_client_replaying_the_vendor_librarys_start_up_connects(served):
    """ARIA's simpleConnect, byte for byte as captured against the vendor's simulator: its SYNCs,
    OPEN 1, CONFIG 1, BATTERYINFO, ENABLE 1, settings, PULSEs, ENABLE 0, CLOSE 1."""
    records = [r for r in read_records(open_text(CAPTURES / "a_simpleConnect_p3dx.aroslog")) if r.direction == "tx"]
    parser, got = PacketParser(), []
    with socket.create_connection(tuple(served.address.rsplit(":", 1))) as sock:  # type: ignore[arg-type]
        sock.settimeout(0.05)
        previous = records[0].t
        for record in records:
            pause = min(record.t - previous, 0.5)  # its own pace, a little quicker where it waited
            previous = record.t
            until = time.monotonic() + pause
            while time.monotonic() < until:
                got += _receive(sock, parser)
            sock.sendall(record.data)
        until = time.monotonic() + 0.5
        while time.monotonic() < until:
            got += _receive(sock, parser)
    types = [p.type for p in got]
    assert types[:3] == [0x00, 0x01, 0x02], types[:10]
    assert b"arosctl-sim" in got[2].payload
    assert 0x20 in types and sum(t in (0x32, 0x33) for t in types) >= 10
    assert served.wait_log("became the holder (ENABLE 1)")
    assert served.wait_log("setting sent (SETV 3000: affects every client)")
    assert served.wait_log(": closed")
    assert not any("refused" in line for line in served.log), served.log


def test_a_client_that_sends_close_is_hung_up_on_at_once_as_a_tcp_robot_does(served):
    """The simulator and AMRISim close the socket on CLOSE; serve too, and logs the client as left,
    not as one that never finished its handshake (it has gone back to waiting for SYNC0)."""
    from arosctl.protocol.commands import encode

    host, port = served.address.rsplit(":", 1)
    with socket.create_connection((host, int(port)), timeout=20) as sock:
        label = "{}:{}".format(*sock.getsockname())
        parser, got = PacketParser(), []
        sock.sendall(b"".join(encode(name) for name in ("SYNC0", "SYNC1", "SYNC2")) + encode("OPEN", 1))
        while not any(p.type in (0x32, 0x33) for p in got):  # a SIP: it is open
            data = sock.recv(65536)
            assert data, served.log
            got += [p for p in parser.feed(data) if isinstance(p, Packet)]
        sock.sendall(encode("CLOSE", 1))
        while sock.recv(65536):  # what was on its way, then serve's end of the connection
            pass
    assert served.wait_log(f"{label}: left"), served.log
    assert not any("hung up on" in line for line in served.log), served.log


def _receive(sock: socket.socket, parser: PacketParser) -> list[Packet]:
    try:
        data = sock.recv(65536)
    except TimeoutError:
        return []
    return [p for p in parser.feed(data) if isinstance(p, Packet)]


@pytest.mark.parametrize("robot", ["sim-url", "tcp-sim"])
def test_over_a_pty_a_driver_holds_and_a_frozen_one_gets_the_robot_stopped(robot):
    with Served(robot, pty=True) as served, watcher(served.address) as logger:
        assert served.pty_path and Path(served.pty_path).exists()
        result = arosctl("drive", "--port", served.pty_path, "--enable", "--distance", "300")
        assert result.returncode == 0, result.stderr
        assert final_x(result.stdout) == pytest.approx(300, abs=20), result.stdout
        logger.send("SETA", -3000)
        drive = driving(served.pty_path)
        try:
            logger.wait_for_sip(lambda sip: sip.vel_mm_s >= MOVING, timeout=20)
            signalled = time.monotonic()
            os.kill(drive.pid, signal.SIGSTOP)  # a serial line has no hang-up: silence is all serve sees
            logger.wait_for_sip(at_rest, timeout=10)
            took = time.monotonic() - signalled
        finally:
            end(drive)
        assert served.wait_log("sent no command for 2 s")
        assert took <= 2.5, took


# ---- the command's edges -----------------------------------------------------------------------------


def test_serving_on_the_robots_own_address_or_a_taken_port_is_a_usage_error_that_suggests_listen():
    from arosctl.links.listen import Acceptor

    itself = arosctl("serve", "--port", "127.0.0.1:8101")
    assert itself.returncode == 2 and "where serve would listen" in itself.stderr and "--listen" in itself.stderr
    assert itself.stderr.count("\n") <= 2 and "Traceback" not in itself.stderr
    with Acceptor("127.0.0.1:0") as taken:
        busy = arosctl("serve", "--port", "sim://", "--listen", taken.address)
    assert busy.returncode == 2 and f"cannot listen on {taken.address}" in busy.stderr and "--listen" in busy.stderr
    assert "connected" not in busy.stderr  # refused before any handshake


@pytest.mark.parametrize(("args", "said"), [
    (["--link", "/tmp/x"], "--link goes with --pty"),
    (["--allow", "not-a-net"], "--allow: 'not-a-net' is not an address or a network"),
    (["--listen", "127.0.0.1:99999"], "bad listen address"),
])
def test_bad_options_are_one_line_usage_errors(args, said):
    result = arosctl("serve", "--port", "sim://", *args)
    assert result.returncode == 2 and said in result.stderr and "Traceback" not in result.stderr


def test_a_link_that_cannot_be_made_is_a_usage_error_before_the_robot_is_connected(tmp_path):
    taken = tmp_path / "robot"
    taken.write_text("")
    for link, said in [(str(tmp_path / "no-such-folder" / "robot"), "there is no folder"),
                       (str(taken), "that path exists already")]:
        result = arosctl("serve", "--port", "sim://", "--pty", "--link", link)
        assert result.returncode == 2 and f"--link {link}: {said}" in result.stderr, result.stderr
        assert "connected" not in result.stderr and "Traceback" not in result.stderr
    assert taken.read_text() == ""


def test_serve_ending_before_it_serves_removes_its_pty_link(tmp_path):
    link = tmp_path / "robot"
    proc = subprocess.Popen([*arosctl_exe(), "serve", "--port", "sim://", "--pty", "--link", str(link)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    proc.stdout.close()  # the reader leaves before serve has said where it serves
    _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 141, err
    assert not os.path.lexists(link), err


def test_a_link_left_by_a_killed_serve_is_taken_over(tmp_path):
    left = tmp_path / "robot"
    left.symlink_to(tmp_path / "a-pty-gone-with-its-serve")
    proc = subprocess.Popen([*arosctl_exe(), "serve", "--port", "sim://", "--pty", "--link", str(left)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == str(left)
        assert os.readlink(left).startswith("/dev/pts/")
    finally:
        proc.terminate()
        _out, err = proc.communicate(timeout=20)
    assert proc.returncode == 130, err
    assert not os.path.lexists(left), err  # serve's own link goes with it


def test_serve_needs_a_port_named_since_one_looked_for_could_be_its_own_address():
    unported = subprocess.run([*arosctl_exe(), "serve"], capture_output=True, text=True, timeout=60,
                              env={k: v for k, v in os.environ.items() if k != "AROSCTL_PORT"})
    assert unported.returncode == 2 and "serve needs --port" in unported.stderr


def test_a_non_loopback_address_is_served_with_a_warning_and_allow_names_who_may_connect():
    import ipaddress

    from arosctl.serve.hub import allowed

    lan = [ipaddress.ip_network("192.168.1.0/24")]
    assert allowed("192.168.1.7", lan) and allowed("127.0.0.1", lan) and allowed("::ffff:192.168.1.9", lan)
    assert not allowed("10.0.0.5", lan) and allowed("10.0.0.5", [])
    proc = subprocess.Popen([*arosctl_exe(), "serve", "--port", "sim://", "--listen", "0.0.0.0:0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().startswith("0.0.0.0:")
    finally:
        proc.terminate()
        _out, err = proc.communicate(timeout=20)
    assert "no authentication" in err and "--allow CIDR" in err


def test_the_log_as_json_lines_and_the_robots_safe_close_on_sigterm():
    import json

    proc = subprocess.Popen([*arosctl_exe(), "serve", "--port", "sim://", "--listen", "127.0.0.1:0", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        first = json.loads(proc.stdout.readline())
        assert first["event"] == "serving"
        assert arosctl("status", "--port", first["address"]).returncode == 0
        lines = [json.loads(proc.stdout.readline()) for _ in range(7)]
    finally:
        proc.terminate()
        _out, err = proc.communicate(timeout=20)
    # ("setting": status asks a simulator for its true pose, SIM_STAT 2, a setting serve passes on.)
    assert [line["event"] for line in lines] == ["connected", "opened", "setting", "dropped", "dropped", "closed",
                                                 "left"]
    assert "SIM_STAT" in lines[2]["detail"]
    assert all(set(line) == {"t", "client", "event", "detail"} for line in lines)
    # No client moved the robot, so serve, on their behalf, had nothing to stop: it says so.
    assert proc.returncode == 130 and "the session closed; it never moved the robot" in err


def test_a_robot_that_goes_away_ends_serve_as_a_lost_link():
    with Served("tcp-sim") as served, watcher(served.address) as logger:
        assert served.sim is not None
        served.sim.kill()
        served.proc.wait(timeout=20)
        assert served.proc.returncode == 5
        assert served.wait_log("link lost")
        from arosctl.errors import LinkLost

        with pytest.raises(LinkLost):  # the clients lose their robot too
            logger.wait_for_sip(timeout=5)


def test_a_hub_run_in_a_thread_stops_and_lets_go_of_its_clients():
    """`ServeHub.start()` / `stop()` (tests, benchmarks, in-process use): stop ends the loop and
    closes what it holds (it raised NotImplementedError)."""
    from arosctl.errors import LinkLost
    from arosctl.links.listen import Acceptor
    from arosctl.serve.hub import ServeHub

    link, _spec = open_port(ConnectSettings(port="sim://"), lambda _m: None)
    robot = LiveRobot(link, SessionOptions())
    robot.connect(timeout=10.0)
    with robot:
        hub = ServeHub(robot, lambda _note: None)
        acceptor = Acceptor.tcp("127.0.0.1", 0, send_timeout=0.0)
        hub.add_acceptor(acceptor)
        hub.start()
        with watcher(acceptor.address) as client:
            client.wait_for_sip(timeout=10)
            hub.stop()
            with pytest.raises(LinkLost):  # the hub let go: the client's link is gone
                client.wait_for_sip(timeout=10, newer_than=client.sip_count + 50)
        assert hub.acceptors == []
