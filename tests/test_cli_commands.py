"""Every command end to end, in a subprocess, against the simulator over TCP and over a pty."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import pytest

from arosctl.sim.clock import SimClock
from arosctl.sim.factory import SimSpec, make_robot
from arosctl.sim.server import SimServer
from conftest import CAPTURES, arosctl_exe
from peers import ScriptedRobot


def run(*args: str, stdin: str | None = None, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=timeout)


def eventually(predicate, timeout: float = 5.0) -> bool:
    """Poll the in-process simulator's state (it has no events to wait on) until `predicate` holds."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def objects(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines() if line.strip()]


@pytest.fixture(params=["tcp", "pty"])
def sim(request):
    """A simulator in this process; yields (port string, its firmware)."""
    server = SimServer(SimClock())
    robot = make_robot(SimSpec("p3dx-sh", seed=3), now=0.0)
    ep = server.add_tcp(robot, "127.0.0.1", 0) if request.param == "tcp" else server.add_pty(robot)
    with server:
        yield (f"tcp://{ep.label}" if request.param == "tcp" else ep.pty_path), robot


def test_sync_json(sim):
    port, _ = sim
    r = run("sync", "--port", port, "--json")
    assert r.returncode == 0, r.stderr
    (obj,) = objects(r.stdout)
    assert obj["subclass"] == "p3dx-sh" and obj["class"] == "Pioneer" and obj["model"] == "p3dx-sh"
    assert obj["config"]["watchdog"] == 2000 and obj["config"]["type"] == "config"
    assert obj["link"]
    assert "link" in r.stderr  # which link was chosen, said on stderr


def test_sync_no_open_identifies_only(sim):
    port, _robot = sim
    r = run("sync", "--port", port, "--no-open", "--json")
    assert r.returncode == 0, r.stderr
    assert objects(r.stdout)[0]["config"] is None


def test_status_json_is_the_decoded_sip_plus_pose_and_link(sim):
    port, _ = sim
    r = run("status", "--port", port, "--json")
    assert r.returncode == 0, r.stderr
    (obj,) = objects(r.stdout)
    assert obj["type"] == "sip" and "raw" in obj and "sonar_mm" in obj
    assert set(obj["pose"]) >= {"x_mm", "y_mm", "th_deg"} and obj["link"]["port"]
    assert obj["link"]["sip_rate_hz"] is None  # one SIP has no rate; 0 would say the robot sends none


def test_status_watch_json_lines(sim):
    port, _ = sim
    r = run("status", "--port", port, "--watch", "--count", "4", "--json")
    assert r.returncode == 0, r.stderr
    objs = objects(r.stdout)
    assert [o["type"] for o in objs] == ["sip"] * 4
    assert objs[-1]["link"]["sip_rate_hz"] > 0  # measured once three SIPs have come


def test_config_json(sim):
    port, _ = sim
    r = run("config", "--port", port, "--json")
    (obj,) = objects(r.stdout)
    assert obj["type"] == "config" and obj["serial"] == "SIM" and obj["sipcycle"] == 100


def test_drive_300_for_2_seconds(sim):
    port, robot = sim
    r = run("drive", "--port", port, "--enable", "--vel", "300", "--for", "2", "--json")
    assert r.returncode == 0, r.stderr
    (obj,) = objects(r.stdout)
    assert 500 <= obj["distance_mm"] <= 650
    assert obj["vel_mm_s"] == 0 and obj["stopped_by"] == "time"
    assert set(obj) >= {"x_mm", "y_mm", "th_deg", "distance_mm", "duration_s", "stopped_by"}
    assert not robot.drive.moving


def test_drive_distance_and_turn(sim):
    port, _ = sim
    r = run("drive", "--port", port, "--enable", "--distance", "400", "--json")
    assert objects(r.stdout)[0]["x_mm"] == pytest.approx(400, rel=0.02), r.stderr
    r = run("drive", "--port", port, "--enable", "--turn", "45", "--json")
    assert abs(objects(r.stdout)[0]["th_deg"] - 45) <= 2, r.stderr


def test_drive_refuses_when_motors_are_disabled(sim):
    port, robot = sim
    r = run("drive", "--port", port, "--vel", "100", "--for", "1")
    assert r.returncode == 6 and "motors are disabled" in r.stderr and "--enable" in r.stderr
    assert robot.drive.x == pytest.approx(robot.start_pose[0])


def test_drive_refuses_when_the_estop_is_pressed(sim):
    port, robot = sim
    robot.estop_button = True
    r = run("drive", "--port", port, "--enable", "--vel", "100", "--for", "1")
    assert r.returncode == 6 and "e-stop" in r.stderr


def test_send_then_sips_json(sim):
    port, _ = sim
    r = run("send", "--port", port, "SONAR", "0", "--then-sips", "2", "--json")
    assert r.returncode == 0, r.stderr
    out = objects(r.stdout)
    assert out[0] == {"type": "command", "name": "SONAR", "number": 28, "arg": 0, "hex": "FA FB 06 1C 3B 00 00 1C 3B"}
    assert [o["type"] for o in out[1:]] == ["sip", "sip"]
    assert out[-1]["sonar_arrays"] == 0


def test_send_refuses_reset_without_force(sim):
    port, _ = sim
    assert run("send", "--port", port, "RESET").returncode == 2


def test_sonar_poll_once_json(sim):
    port, _ = sim
    r = run("sonar-poll", "--port", port, "--once", "--json")
    assert r.returncode == 0, r.stderr
    (obj,) = objects(r.stdout)
    assert set(obj["sonar_mm"]) == {str(i) for i in range(16)} and "t" in obj


def test_sonar_poll_sequence_csv(sim):
    port, _ = sim
    r = run("sonar-poll", "--port", port, "--sequence", "0,7", "--count", "4", "--csv")
    lines = r.stdout.splitlines()
    assert lines[0] == "t,index,angle_deg,range_mm,x_mm,y_mm,th_deg"
    assert {line.split(",")[1] for line in lines[1:]} == {"0", "7"}


def test_say_json(sim):
    port, _robot = sim
    r = run("say", "--port", port, "C5:100", "rest:40", "--json")
    assert r.returncode == 0, r.stderr
    assert objects(r.stdout)[0]["tones"] == 2
    assert "simulator" in r.stderr  # warned that no sound comes out


def test_run_batch_over_one_session(sim):
    port, _robot = sim
    script = "sync --json\ndrive --enable --distance 200 --json\nwait 0.2\nstatus --json\n"
    r = run("run", "--port", port, "-v", "-", stdin=script)
    assert r.returncode == 0, r.stderr
    out = objects(r.stdout)
    assert out[0]["subclass"] == "p3dx-sh" and out[2]["pose"]["x_mm"] == pytest.approx(200, abs=5)
    assert r.stderr.count("arosctl> ") == 4  # -v echoes each line
    assert r.stderr.count("connected to") == 1  # one session for the whole batch


def test_run_stops_at_the_first_failure_with_its_code(sim):
    port, _ = sim
    r = run("run", "--port", port, "-", stdin="drive --vel 100 --for 0.1\nstatus --json\n")
    assert r.returncode == 6 and r.stdout == ""  # the motors are off and --enable was not given
    r = run("run", "--port", port, "--keep-going", "-", stdin="drive --vel 100 --for 0.1\nstatus --json\n")
    assert r.returncode == 6 and objects(r.stdout)[0]["type"] == "sip"


def test_sniff_input_of_a_capture_from_another_command(sim, tmp_path):
    port, _ = sim
    cap = tmp_path / "drive.aroslog"
    r = run("drive", "--port", port, "--enable", "--distance", "100", "--capture", str(cap))
    assert r.returncode == 0, r.stderr
    sniffed = objects(run("sniff", "--input", str(cap), "--json").stdout)
    from arosctl.io.aroslog import open_text, read_records
    from arosctl.io.records import capture_events
    from arosctl.protocol.packet import Packet

    wires = [e.item.wire.hex(" ").upper() for e in capture_events(read_records(open_text(cap)))
             if isinstance(e.item, Packet)]
    assert len(sniffed) == len(wires)
    names = [o["name"] for o in sniffed if o["dir"] == "tx"]
    assert names[:5] == ["SYNC0", "SYNC1", "SYNC2", "OPEN", "CONFIG"] and names[-1] == "CLOSE"
    assert "MOVE" in names and all("t" in o and o["dir"] in ("tx", "rx") for o in sniffed)


def test_replay_to_a_robot_replays_the_client_side(sim, tmp_path):
    port, robot = sim
    cap = tmp_path / "c.aroslog"
    run("drive", "--port", port, "--enable", "--distance", "150", "--capture", str(cap))
    x0 = robot.drive.x
    r = run("replay", str(cap), "--to", port, "--json", "--speed", "2")
    assert r.returncode == 0, r.stderr
    out = objects(r.stdout)
    assert "MOVE" in [o.get("name") for o in out if o["dir"] == "tx"]
    assert any(o["dir"] == "rx" and o["type"] == "sip" for o in out)
    assert robot.drive.x > x0 + 50
    assert eventually(lambda: not robot.drive.moving)


def test_ports_json():
    r = run("ports", "--json")
    assert r.returncode == 0
    for obj in objects(r.stdout):
        assert "device" in obj and "vid_pid" in obj


def test_link_cut_mid_drive_exits_5_and_the_robot_is_stopped():
    server = SimServer(SimClock())
    robot = make_robot(SimSpec(), now=0.0)
    ep = server.add_tcp(robot, "127.0.0.1", 0)
    with server:
        proc = subprocess.Popen([*arosctl_exe(), "drive", "--port", f"tcp://{ep.label}", "--enable", "--vel", "200",
                                 "--for", "30"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert eventually(lambda: robot.drive.v >= 100, timeout=10)
            cut = socket.fromfd(ep.client.fileno(), socket.AF_INET, socket.SOCK_STREAM)
            cut.shutdown(socket.SHUT_RDWR)  # the link goes away under the running command; the server
            cut.close()  # thread sees it as it would a cable cut (calling into the server from here raced it)
            _out, err = proc.communicate(timeout=10)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 5, err
        assert "link lost" in err
        assert eventually(lambda: not robot.drive.moving, timeout=3)


def test_link_cut_on_a_serial_line_exits_5_and_the_watchdog_stops_the_robot():
    with ScriptedRobot(transport="pty") as peer:
        proc = subprocess.Popen([*arosctl_exe(), "drive", "--port", peer.port, "--enable", "--vel", "200",
                                 "--for", "30"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert peer.wait_until(lambda p: p.firmware.drive.v > 100, timeout=10)
            peer.mute = True  # the robot's transmit line is cut: no more SIPs reach the client
            _out, err = proc.communicate(timeout=15)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 5, err
        assert peer.wait_until(lambda p: not p.firmware.drive.moving, timeout=10)


def test_sniff_proxy_relays_a_full_session_unchanged(tmp_path):
    with ScriptedRobot() as peer:
        proc = subprocess.Popen([*arosctl_exe(), "sniff", "--listen", "127.0.0.1:0", "--port", peer.port, "--json"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            where = proc.stdout.readline().strip()
            assert where.startswith("tcp://127.0.0.1:")
            cap = tmp_path / "client.aroslog"
            r = run("drive", "--port", where, "--enable", "--distance", "100", "--capture", str(cap))
            assert r.returncode == 0, r.stderr
            out, err = proc.communicate(timeout=15)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 0, err
        from arosctl.io.aroslog import open_text, read_records
        from arosctl.io.records import capture_events
        from arosctl.protocol.packet import Packet

        events = [e for e in capture_events(read_records(open_text(cap))) if isinstance(e.item, Packet)]
        client_tx = b"".join(e.item.wire for e in events if e.direction == "tx")
        client_rx = b"".join(e.item.wire for e in events if e.direction == "rx")
        assert b"".join(s.wire for s in peer.received) == client_tx  # the robot got exactly what the client sent
        assert bytes(peer.raw_sent).startswith(client_rx)  # the client got what the robot sent, in order
        sniffed = objects(out)
        tx = [o for o in sniffed if o["dir"] == "tx"]
        rx = [o for o in sniffed if o["dir"] == "rx"]
        assert len(tx) == len(peer.received) and [o["name"] for o in tx][:3] == ["SYNC0", "SYNC1", "SYNC2"]
        assert any(o["type"] == "sip" for o in rx) and any(o["type"] == "config" for o in rx)


@pytest.mark.parametrize("capture", sorted(p.name for p in CAPTURES.glob("*.aroslog")))
def test_sniff_real_captures(capture):
    r = run("sniff", "--input", str(CAPTURES / capture), "--json")
    assert r.returncode == 0, r.stderr
    out = objects(r.stdout)
    assert any(o["dir"] == "rx" and o["type"] == "sip" for o in out)
    names = {o["name"] for o in out if o["dir"] == "tx"}
    assert {"SYNC0", "SYNC1", "SYNC2", "OPEN", "CLOSE"} <= names
    assert "checksum failures 0" in r.stderr


def test_sniff_reads_gzip_and_stdin_and_spy_logs(tmp_path):
    import gzip

    src = (CAPTURES / "a_simpleConnect_p3dx.aroslog").read_bytes()
    gz = tmp_path / "a.aroslog.gz"
    gz.write_bytes(gzip.compress(src))
    assert run("sniff", "--input", str(gz), "--json").stdout == run("sniff", "--input", "-", "--json",
                                                                     stdin=src.decode()).stdout
    spy = tmp_path / "spy.log"
    spy.write_text("000000.002 TX   0000  FA FB 03 00 00 00                                ......\n"
                   "000000.010 RX   0000  FA FB 03 00 00 00                                ......\n")
    out = objects(run("sniff", "--input", str(spy), "--json").stdout)
    assert [(o["dir"], o.get("name") or o["type"]) for o in out] == [("tx", "SYNC0"), ("rx", "sync0")]


def test_sniff_raw_binary_needs_a_direction(tmp_path):
    raw = tmp_path / "dump.bin"
    raw.write_bytes(bytes.fromhex("FAFB03000000FAFB060B3BC800D33B"))
    assert run("sniff", "--input", str(raw)).returncode == 2
    out = objects(run("sniff", "--input", str(raw), "--dir", "tx", "--json").stdout)
    assert [o["name"] for o in out] == ["SYNC0", "VEL"]


def test_every_help_runs_and_shows_an_example():
    r = run("--help")
    assert r.returncode == 0
    commands = ["sync", "status", "config", "ports", "drive", "send", "sonar-poll", "say", "sniff", "decode",
                "sim", "run", "replay"]
    for name in commands:
        assert name in r.stdout
        h = run(name, "--help")
        assert h.returncode == 0, (name, h.stderr)
        assert "Example" in h.stdout, name


def test_help_does_not_import_prompt_toolkit_or_serial():
    code = ("import sys; from arosctl.cli.main import main; rc = main(['--help']); "
            "print('MODULES', 'prompt_toolkit' in sys.modules, 'serial' in sys.modules, "
            "'arosctl.sim.firmware' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env={**os.environ, "COLUMNS": "100"})
    assert "MODULES False False False" in r.stdout, r.stdout + r.stderr


def test_drive_to_where_the_robot_already_is_ends_done_not_timeout():
    r = run("drive", "--port", "sim://?speed=3", "--enable", "--distance", "0", "--json")
    assert r.returncode == 0, r.stderr
    obj = objects(r.stdout)[0]
    assert obj["stopped_by"] == "done" and obj["distance_mm"] == 0


def test_a_robot_behind_its_origin_is_at_a_negative_position_in_every_session():
    """Its SIP counters are 15-bit: a robot 300 mm behind the origin sends 32 468, and the next
    session's status, get and drive put it there, 32 m away."""
    from test_trust import SimProcess

    def arosctl(*args: str, stdin: str | None = None) -> str:
        r = subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        return r.stdout

    with SimProcess() as sim:
        arosctl("drive", "--port", sim.port, "--enable", "--distance", "-300")
        assert arosctl("status", "--port", sim.port).startswith("SIP x=-300 y=0 mm ")
        assert "x_mm = -300.0" in arosctl("shell", "--port", sim.port, stdin="get x_mm\n")
        motion = json.loads(arosctl("drive", "--port", sim.port, "--enable", "--turn", "90", "--json"))
        assert abs(motion["x_mm"] + 300) < 5 and abs(motion["y_mm"]) < 5, motion
        status = json.loads(arosctl("status", "--port", sim.port, "--json"))
        assert status["x_mm"] > 32000 and abs(status["pose"]["x_mm"] + 300) < 5  # the SIP's own counter, and the pose
