"""Live traffic commands leave the robot safe and say the truth: a tap on a busy robot or a link
that goes, a proxy whose client's session is cut short, and an interrupted replay to a robot."""

from __future__ import annotations

import json
import os
import signal
import subprocess

import pytest
from test_trust import SimProcess

from arosctl.protocol.commands import encode
from arosctl.protocol.session import safe_close_packets
from conftest import arosctl_exe
from peers import ScriptedRobot


def run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=timeout, env=os.environ)


def popen(*args: str, stdout=subprocess.PIPE) -> subprocess.Popen[str]:
    return subprocess.Popen([*arosctl_exe(), *args], stdout=stdout, stderr=subprocess.PIPE, text=True)


def ended(proc: subprocess.Popen[str] | None) -> None:
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.communicate(timeout=10)


# ---- a passive tap ---------------------------------------------------------------------------------


def test_a_tap_on_a_busy_robot_is_refused_as_status_is():
    with SimProcess() as sim:
        holder = popen("status", "--watch", "--port", sim.port, stdout=subprocess.DEVNULL)
        try:
            assert sim.wait_log("OPEN: servers started"), sim.log
            status = run("status", "--port", sim.port)
            tap = run("sniff", "--port", sim.port, "--duration", "2")
            assert holder.poll() is None  # the holder's session goes on undisturbed
        finally:
            ended(holder)
    assert status.returncode == 3, status.stderr
    busy = [line for line in status.stderr.splitlines() if "robot busy: another client holds" in line]
    assert busy, status.stderr
    assert tap.returncode == 3, tap.stderr
    assert busy[0] in tap.stderr.splitlines()  # the same message, word for word
    assert "junk" not in tap.stderr and "packets in" not in tap.stderr  # no summary of the nothing seen
    assert tap.stdout == ""


def test_a_tap_whose_simulator_is_killed_reports_a_lost_link():
    with SimProcess() as sim:
        tap = popen("sniff", "--port", sim.port, "--duration", "30")
        try:
            assert sim.wait_log("client connected"), sim.log
            sim.proc.kill()  # kill -9: no goodbye of any kind
            _out, err = tap.communicate(timeout=15)
        finally:
            ended(tap)
    assert tap.returncode == 5, err
    assert any(line.startswith("arosctl: error: link lost during the tap") for line in err.splitlines()), err
    assert "arosctl: sniff: 0 packets in" in err  # the summary of what was seen, still said


def test_a_tap_whose_link_closes_keeps_what_it_saw(tmp_path):
    cap = tmp_path / "tap.aroslog"
    with ScriptedRobot(start_open=True) as peer:  # an open robot: SIPs with no command needed
        tap = popen("sniff", "--port", peer.port, "--json", "--capture", str(cap))
        try:
            seen = [tap.stdout.readline() for _ in range(3)]
            assert all('"type":"sip"' in line.replace(" ", "") for line in seen), seen
        finally:
            peer.close()  # the robot's end of the line goes
        try:
            # Not communicate(): it reads the pipe's descriptor, and would miss what readline()
            # above has buffered already.
            tap.wait(timeout=15)
            out, err = tap.stdout.read(), tap.stderr.read()
        finally:
            ended(tap)
    assert tap.returncode == 5, err
    assert "arosctl: error: link lost during the tap" in err
    shown = seen + out.splitlines()
    sips = [json.loads(line) for line in shown if line.strip()]
    assert f"arosctl: sniff: {len(sips)} packets in" in err
    from arosctl.io.aroslog import open_text, read_records
    from arosctl.io.records import capture_events
    from arosctl.protocol.packet import Packet

    captured = [e for e in capture_events(read_records(open_text(cap))) if isinstance(e.item, Packet)]
    assert len(captured) == len(sips) >= 3  # every packet shown is in the capture, which is whole


# ---- a proxy whose client's session is cut short -----------------------------------------------------


SAFE_TAIL = b"".join(wire for _name, wire in safe_close_packets(True))
VEL_300 = encode("VEL", 300)


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM", "SIGHUP", "client killed"])
def test_a_proxy_left_mid_session_stops_the_robot_itself(how):
    with ScriptedRobot() as peer:
        proxy = popen("sniff", "--listen", "127.0.0.1:0", "--port", peer.port)
        client = None
        try:
            where = proxy.stdout.readline().strip()
            assert where.startswith("tcp://127.0.0.1:"), proxy.stderr.read()
            client = popen("drive", "--enable", "--vel", "300", "--for", "30", "--port", where,
                           stdout=subprocess.DEVNULL)
            assert peer.wait_until(lambda p: any(s.wire == VEL_300 for s in p.received), timeout=20)
            assert peer.firmware.motors
            if how == "client killed":
                client.kill()  # leaves without CLOSE
            else:
                proxy.send_signal(getattr(signal, how))
            _out, err = proxy.communicate(timeout=15)
            assert peer.wait_until(lambda p: not p.firmware.motors, timeout=5), err
        finally:
            ended(proxy)
            ended(client)
        received = [s.wire for s in peer.received]
    last = max(i for i, wire in enumerate(received) if wire == VEL_300)
    after = b"".join(received[last + 1:])
    assert after.endswith(SAFE_TAIL), after.hex(" ")
    if how == "client killed":
        assert proxy.returncode == 0, err
        assert "arosctl: sniff: the client left without CLOSE; the robot was stopped and the session closed" \
            in err.splitlines(), err
    else:
        assert proxy.returncode == 130, err
        assert f"arosctl: interrupted ({how}); the robot was stopped and the session closed" in err.splitlines(), err


def test_a_proxy_whose_client_closed_sends_nothing_more():
    with ScriptedRobot() as peer:
        proxy = popen("sniff", "--listen", "127.0.0.1:0", "--port", peer.port)
        try:
            where = proxy.stdout.readline().strip()
            r = run("drive", "--enable", "--vel", "100", "--for", "0.5", "--port", where)
            assert r.returncode == 0, r.stderr
            _out, err = proxy.communicate(timeout=15)
        finally:
            ended(proxy)
        received = b"".join(s.wire for s in peer.received)
    assert proxy.returncode == 0, err
    assert received.count(encode("CLOSE", 1)) == 1  # the client's own, and no second one from the proxy
    assert "the robot was stopped" not in err


# ---- an interrupted replay ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def driving_capture(tmp_path_factory):
    cap = tmp_path_factory.mktemp("replay") / "drive.aroslog"
    r = run("drive", "--port", "sim://", "--enable", "--vel", "300", "--for", "4", "--capture", str(cap))
    assert r.returncode == 0, r.stderr
    return cap


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_an_interrupted_replay_says_it_stopped_the_robot(driving_capture, sig):
    with SimProcess() as sim:
        replay = popen("replay", str(driving_capture), "--to", sim.port, "--json")
        try:
            while True:  # until the recorded VEL 300 has gone out
                line = replay.stdout.readline()
                assert line, replay.stderr.read()
                o = json.loads(line)
                if o["dir"] == "tx" and o.get("name") == "VEL" and o.get("arg") == 300:
                    break
            assert sim.wait_log("motors enabled"), sim.log
            replay.send_signal(getattr(signal, sig))
            _out, err = replay.communicate(timeout=15)
            assert sim.wait_log("motors disabled") and sim.wait_log("CLOSE: session ended"), sim.log
        finally:
            ended(replay)
    assert replay.returncode == 130, err
    assert f"arosctl: interrupted ({sig}); the robot was stopped and the session closed" in err.splitlines(), err


def test_a_proxy_to_a_busy_robot_tells_its_client_so():
    with SimProcess() as sim:
        holder = popen("status", "--watch", "--port", sim.port, stdout=subprocess.DEVNULL)
        proxy = None
        try:
            assert sim.wait_log("OPEN: servers started"), sim.log
            direct = run("status", "--port", sim.port)
            proxy = popen("sniff", "--listen", "127.0.0.1:0", "--port", sim.port)
            where = proxy.stdout.readline().strip()
            through = run("status", "--port", where)
            _out, err = proxy.communicate(timeout=15)
        finally:
            ended(proxy)
            ended(holder)
    busy = [line for line in direct.stderr.splitlines() if "robot busy: another client holds" in line]
    assert direct.returncode == 3 and busy, direct.stderr
    assert through.returncode == 3, through.stderr  # the client hears the refusal, not a silent hang-up
    assert busy[0] in through.stderr.splitlines()
    assert proxy.returncode == 3, err
    assert busy[0] in err.splitlines()


def proxy_address(proxy: subprocess.Popen[str]) -> str:
    """The address `sniff --listen 127.0.0.1:0` prints for its clients to dial."""
    where = proxy.stdout.readline().strip()
    assert where.startswith("tcp://127.0.0.1:"), proxy.stderr.read()
    return where


def test_a_second_client_of_a_proxy_is_refused_at_once_as_the_simulator_refuses():
    with ScriptedRobot() as peer:
        proxy = popen("sniff", "--listen", "127.0.0.1:0", "--port", peer.port)
        try:
            where = proxy_address(proxy)
            holder = popen("status", "--watch", "--port", where, stdout=subprocess.DEVNULL)
            try:
                assert peer.wait_until(lambda p: any(s.wire == encode("OPEN") for s in p.received), timeout=20)
                second = run("status", "--port", where, timeout=30)
                assert holder.poll() is None and proxy.poll() is None  # the relay goes on undisturbed
            finally:
                ended(holder)
        finally:
            ended(proxy)
    assert second.returncode == 3, second.stderr
    busy = [line for line in second.stderr.splitlines() if "robot busy: another client holds 127.0.0.1:" in line]
    assert busy, second.stderr
