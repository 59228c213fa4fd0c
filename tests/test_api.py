"""The Python API: offline codec, a live robot over sim:// and TCP, and the robot stopped on every way out."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import warnings

import pytest

import arosctl
from arosctl.protocol.commands import encode as protocol_encode
from arosctl.runtime.robot import CallbackFailed
from arosctl.sim.world import World
from conftest import CAPTURES
from peers import ScriptedRobot

VEL_300 = protocol_encode("VEL", 300)
STOPS = [protocol_encode("VEL", 0), protocol_encode("RVEL", 0)]
CLOSE_TAIL = [protocol_encode("VEL", 0), protocol_encode("RVEL", 0), protocol_encode("ENABLE", 0),
              protocol_encode("CLOSE", 1)]


def test_the_public_surface_is_all_and_every_name_has_a_docstring():
    for name in arosctl.__all__:
        value = getattr(arosctl, name)
        if name != "__version__":
            assert (value.__doc__ or "").strip(), name
    public_methods = [m for m in vars(arosctl.Robot) if not m.startswith("_")]
    assert {"drive", "turn", "heading", "sips", "on_sip", "sonar", "say", "send", "stop", "enable_motors",
            "identity", "config", "sip", "pose", "close"} <= set(public_methods)
    for m in public_methods:
        assert (getattr(arosctl.Robot, m).__doc__ or "").strip(), m
    with pytest.raises(AttributeError):
        arosctl.nosuchname  # noqa: B018


def test_the_exceptions_are_the_ones_the_cli_maps_to_exit_codes():
    from arosctl.cli.boundary import exit_status_for

    codes = {"UsageError": 2, "PortError": 3, "NoSync": 4, "LinkLost": 5, "RobotRefused": 6, "BadFile": 7,
             "MotionIncomplete": 8}
    for name, code in codes.items():
        cls = getattr(arosctl, name)
        assert issubclass(cls, arosctl.ArosError)
        assert exit_status_for(cls("x")) == code, name


def test_encode_and_decode_offline():
    assert arosctl.encode("VEL", 200) == bytes.fromhex("FA FB 06 0B 3B C8 00 D3 3B")  # vectors/commands.json
    with pytest.raises(arosctl.UsageError):
        arosctl.encode("VEL", 99999)
    with pytest.raises(arosctl.UsageError):
        arosctl.encode("NOSUCH")
    (cmd,) = arosctl.decode(arosctl.encode("VEL", 200), direction="tx")
    assert cmd.name == "VEL" and cmd.arg == 200
    packets = arosctl.decode("00 FA FB 03 00 00 00")  # a junk byte first: skipped
    assert len(packets) == 1
    with pytest.raises(arosctl.UsageError):
        arosctl.decode("zz")


def test_read_capture_streams_decoded_packets_both_ways():
    items = list(arosctl.read_capture(CAPTURES / "a_simpleConnect_p3dx.aroslog"))
    sips = [c.packet for c in items if isinstance(c.packet, arosctl.Sip)]
    assert sips and all(s.model.startswith("p3dx") for s in sips)
    assert any(c.direction == "tx" and getattr(c.packet, "name", "") == "OPEN" for c in items)
    with pytest.raises(arosctl.BadFile):
        next(arosctl.read_capture("/no/such/file.aroslog"))


def test_read_capture_reads_raw_bytes_of_one_direction(tmp_path):
    raw = tmp_path / "dump.bin"
    raw.write_bytes(b"\x00" + protocol_encode("VEL", 200) + protocol_encode("RVEL", -10))
    with pytest.raises(arosctl.UsageError):
        next(arosctl.read_capture(raw))  # which way did the bytes go?
    items = list(arosctl.read_capture(raw, direction="tx"))
    assert [getattr(c.packet, "name", "junk") for c in items] == ["junk", "VEL", "RVEL"]


def test_a_live_robot_over_sim():
    with arosctl.connect("sim://p3at-sh?speed=4", timeout=5) as robot:
        assert robot.identity.subclass == "p3at-sh" and robot.identity.robot_class == "Pioneer"
        assert robot.config is not None and robot.config.transvelmax_mm_s > 0
        with pytest.raises(arosctl.RobotRefused):  # motors off: refused, nothing moves
            robot.drive(distance=100)
        robot.enable_motors()
        m = robot.drive(distance=300)
        assert m.completed and m.stopped_by == "done" and m.distance_mm == pytest.approx(300, abs=5)
        m = robot.turn(90)
        assert m.pose.th_deg == pytest.approx(90, abs=2)
        m = robot.heading(0)
        assert abs(m.pose.th_deg) < 2
        m = robot.drive(vel=200, duration=0.5)
        assert m.stopped_by == "time"
        got = list(robot.sips(count=3, timeout=5))
        assert len(got) == 3 and robot.sip is not None
        seen: list[arosctl.Sip] = []
        off = robot.on_sip(seen.append)
        list(robot.sips(count=2, timeout=5))
        off()
        assert len(seen) >= 2
        n = len(seen)
        list(robot.sips(count=2, timeout=5))
        assert len(seen) <= n + 1  # unsubscribed (one may have been in flight)
        ranges = robot.sonar()
        assert set(ranges) == set(robot.model.transducers)
        robot.say("C5:200 E5:200")
        assert robot.send("SONAR", 0)[:2] == b"\xfa\xfb"
        with pytest.raises(arosctl.UsageError):
            robot.send("VEL", 99999)
        with pytest.raises(arosctl.UsageError):
            robot.drive(distance=100, vel=100)
        robot.stop()
    with pytest.raises(arosctl.LinkLost):
        robot.send("VEL", 100)  # closed


def test_a_blocked_drive_raises_motion_incomplete_with_the_motion(tmp_path):
    from test_motion import WALL_MAP

    (tmp_path / "box.map").write_text(WALL_MAP)
    with arosctl.connect(f"sim://?map={tmp_path / 'box.map'}&start=500,5000,180") as robot:
        robot.enable_motors()
        with pytest.raises(arosctl.MotionIncomplete) as info:
            robot.drive(distance=1500)
        m = info.value.motion
        assert m is not None and m.stopped_by == "stall" and m.stalled and not m.completed
        m = robot.drive(vel=300, duration=30, check=False)
        assert m.stopped_by == "stall" and m.duration_s < 15


def test_a_failing_sip_callback_is_a_warning_and_the_session_goes_on():
    def bad(_sip: arosctl.Sip) -> None:
        raise ValueError("bug in the callback")

    with arosctl.connect("sim://") as robot, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        off = robot.on_sip(bad)
        assert len(list(robot.sips(count=3, timeout=5))) == 3
        off()
    failed = [w.message for w in caught if isinstance(w.message, CallbackFailed)]
    assert failed and isinstance(failed[0].error, ValueError)  # the error itself, not text about it
    assert "a listener failed: ValueError: bug in the callback" in str(failed[0])


def test_importing_arosctl_loads_no_api_module():
    r = subprocess.run([sys.executable, "-c", "import sys, arosctl; print(sorted(m for m in sys.modules "
                        "if m.startswith('arosctl.')))"], capture_output=True, text=True, timeout=30)
    assert r.stdout.strip() == "[]", r.stdout  # CLI start-up pays for nothing it does not use


def test_a_velocity_above_the_maximum_warns():
    with arosctl.connect("sim://") as robot:
        robot.enable_motors()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            robot.drive(vel=3000, duration=0.3)
        assert any("limited to 2200 mm/s" in str(w.message) for w in caught)


def test_connection_errors_are_typed():
    with pytest.raises(arosctl.PortError):
        arosctl.connect("/dev/nosuchport")
    with pytest.raises(arosctl.UsageError):
        arosctl.connect("sim://", model="nosuchmodel")  # checked before the port is opened
    with pytest.raises(arosctl.UsageError):
        arosctl.connect("sim://", timeout=0)
    with ScriptedRobot(mute=True) as peer, pytest.raises(arosctl.NoSync):
        arosctl.connect(peer.port, timeout=0.5)


# ---- every way out of a script stops the robot (asserted on the simulator's side) ---------------

SCRIPT = """
import os, signal, sys
import arosctl

def boom(signum, frame):
    raise RuntimeError("the script failed mid-drive")

signal.signal(signal.SIGUSR1, boom)
with arosctl.connect(sys.argv[1]) as robot:
    robot.enable_motors()
    if sys.argv[2] == "raise-after-send":
        robot.send("VEL", 300)
        for sip in robot.sips(timeout=20):
            if sip.vel_mm_s > 50:
                raise RuntimeError("the script failed while the robot moves")
    robot.drive(vel=300, duration=30)
print("not reached")
"""


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM", "SIGHUP", "raise-in-drive", "raise-after-send"])
def test_a_script_stopped_mid_drive_leaves_the_robot_stopped(how, tmp_path):
    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    # An open floor: however late a loaded machine delivers the signal, the robot has nothing to
    # stall on, so the drive is still running when the signal comes.
    with ScriptedRobot(world=World(name="open floor")) as peer:
        proc = subprocess.Popen([sys.executable, str(script), peer.port, how], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            assert peer.wait_until(lambda p: VEL_300 in [s.wire for s in p.received], timeout=20), proc.stderr
            assert peer.wait_until(lambda p: p.firmware.drive.v > 50, timeout=10)
            if how != "raise-after-send":
                os.kill(proc.pid, {"raise-in-drive": signal.SIGUSR1}.get(how) or signal.Signals[how])
            _out, err = proc.communicate(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert peer.wait_until(lambda p: p.received[-1].wire == CLOSE_TAIL[-1], timeout=10), err
        wires = [s.wire for s in peer.received if s.wire != protocol_encode("PULSE")]
        last_go = max(i for i, w in enumerate(wires) if w == VEL_300)
        tail = wires[last_go + 1:]
        assert tail[-4:] == CLOSE_TAIL and set(tail[:-4]) <= {*STOPS, protocol_encode("ESTOP")}, tail
        if how.startswith("SIG"):  # a signal: the panic stop, and the close once the robot stands
            assert protocol_encode("ESTOP") in tail, tail
            assert peer.firmware.drive.v == 0
        # The simulator's own state: set-points zero and motors off (it stops advancing once the
        # client has gone, so its wheels are not watched further here).
        assert peer.firmware.drive.v_set == 0 and peer.firmware.drive.w_set == 0 and not peer.firmware.motors
        assert "not reached" not in _out
        expected = {"SIGINT": -signal.SIGINT, "SIGTERM": 130, "SIGHUP": 130}.get(how, 1)
        assert proc.returncode == expected, err


def test_the_readme_example_runs_over_tcp_to_arosctl_sim(tmp_path):
    from test_docs import python_api_example

    sim = subprocess.Popen([sys.executable, "-m", "arosctl", "sim", "--listen", "127.0.0.1:0", "--speed", "4"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        line = sim.stderr.readline()
        assert " on 127.0.0.1:" in line, line
        port = line.rsplit(" on ", 1)[1].strip()
        script = tmp_path / "example.py"
        script.write_text(python_api_example().replace('"sim://"', f'"{port}"'))
        r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        assert "stopped by done" in r.stdout
    finally:
        sim.terminate()
        sim.communicate(timeout=10)


def test_connect_takes_a_profile_from_the_config_file(tmp_path, monkeypatch):
    config = tmp_path / "config.toml"
    config.write_text('[defaults]\nport = "sim://"\n\n[profiles.lab]\nport = "sim://p3at-sh"\n')
    monkeypatch.setenv("AROSCTL_CONFIG", str(config))
    with arosctl.connect(profile="lab") as robot:
        assert robot.identity.subclass == "p3at-sh"
    with arosctl.connect("sim://amigo-sh", profile="lab") as robot:  # what is given here wins
        assert robot.identity.subclass == "amigo-sh"
    with pytest.raises(arosctl.UsageError):
        arosctl.connect(profile="nosuch")


def test_a_scripts_own_sys_exit_is_a_normal_end_not_a_panic_stop():
    with ScriptedRobot() as peer:
        r = subprocess.run([sys.executable, "-c", "import sys, arosctl\nwith arosctl.connect(sys.argv[1]):\n"
                            "    sys.exit(3)\n", peer.port], capture_output=True, text=True, timeout=60)
        assert r.returncode == 3, r.stderr
        assert peer.wait_until(lambda p: p.received and p.received[-1].wire == CLOSE_TAIL[-1], timeout=10)
        assert protocol_encode("ESTOP") not in [s.wire for s in peer.received]
