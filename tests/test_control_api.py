"""The Python API for control loops: a held set-point, the sonar ring and its nearest return in a
sector, a motion that ends on a predicate, exact types, and `dir(arosctl)`."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest
from test_motion import WALL_MAP

import arosctl
from arosctl.protocol.commands import encode
from conftest import ROOT
from peers import ScriptedRobot


def after_the_last(peer: ScriptedRobot, wire: bytes) -> int:
    """Where the robot's record goes on after the last `wire` it received (waited for: the robot
    reads what was sent a moment later)."""
    assert peer.wait_until(lambda p: wire in [s.wire for s in p.received], timeout=10)
    return max(i for i, s in enumerate(peer.received) if s.wire == wire) + 1


def test_a_held_set_point_outlives_the_watchdog_until_stop():
    with ScriptedRobot() as peer, arosctl.connect(peer.port) as robot:
        robot.enable_motors()
        assert robot.set_velocity(rvel=20) == (0, 20)
        # Three seconds of SIPs, past the firmware's 2 s watchdog: still turning, the set-point re-sent.
        sips = list(robot.sips(count=30))
        assert abs(sips[-1].rotvel_deg_s - 20) < 2, sips[-1]
        resent = [s for s in peer.received if s.wire == encode("RVEL", 20)]
        assert len(resent) >= 4, len(resent)
        robot.stop()
        stopped_at = after_the_last(peer, encode("RVEL", 0))
        assert any(abs(s.rotvel_deg_s) < 0.5 for s in robot.sips(count=30))
        assert encode("RVEL", 20) not in [s.wire for s in peer.received[stopped_at:]]  # no longer held


def test_a_motion_or_a_motion_command_ends_the_held_set_point():
    with ScriptedRobot() as peer, arosctl.connect(peer.port) as robot:
        robot.enable_motors()
        robot.set_velocity(rvel=15)
        robot.send("RVEL", 0)  # the script's own command wins
        after = after_the_last(peer, encode("RVEL", 0))
        list(robot.sips(count=12))
        assert encode("RVEL", 15) not in [s.wire for s in peer.received[after:]]
        robot.set_velocity(rvel=15)
        robot.turn(10)
        after = after_the_last(peer, encode("RVEL", 0))  # the turn's own stop
        list(robot.sips(count=12))
        assert encode("RVEL", 15) not in [s.wire for s in peer.received[after:]]


def test_leaving_the_with_block_stops_a_held_set_point():
    with ScriptedRobot() as peer:
        with arosctl.connect(peer.port) as robot:
            robot.enable_motors()
            robot.set_velocity(vel=100)
            list(robot.sips(count=5))
        closed = [s.wire for s in peer.received]
        assert closed[-4:] == [encode("VEL", 0), encode("RVEL", 0), encode("ENABLE", 0), encode("CLOSE", 1)]


def test_ranges_gather_the_whole_ring_and_nearest_takes_a_sector():
    with arosctl.connect("sim://") as robot:
        ranges = robot.ranges(timeout=3)
        model = robot.model
        assert [r.transducer for r in ranges] == list(model.transducers)
        for r in ranges:
            pose = model.sonar_pose(r.transducer)
            assert pose is not None and r.angle_deg == pose.heading_deg
            assert 0 < r.range_mm <= 5000 and 0 <= r.age_s < 3
        ahead = [r for r in ranges if -20 <= r.angle_deg <= 20]
        closest = min(ahead, key=lambda r: r.range_mm)
        front = robot.nearest(-20, 20)
        assert front is not None and front.transducer in [r.transducer for r in ahead]
        assert front.range_mm <= closest.range_mm + 50  # (a reading or two newer than the list's)
        behind = robot.nearest(160, -160)  # the sector through 180°
        assert behind is not None and abs(behind.angle_deg) >= 160
        assert robot.nearest(91, 92) is None  # no transducer looks there


def test_drive_until_a_predicate_holds_ends_as_done_by_until(tmp_path):
    (tmp_path / "box.map").write_text(WALL_MAP)

    def wall_close(_sip: arosctl.Sip) -> bool:
        front = robot.nearest(-20, 20, timeout=0)
        return front is not None and front.range_mm < 800

    with arosctl.connect(f"sim://?map={tmp_path / 'box.map'}&start=8000,5000,0") as robot:
        robot.enable_motors()
        motion = robot.drive(vel=300, until=wall_close, timeout=30)
        assert motion.stopped_by == "until" and motion.completed
        front = robot.nearest(-20, 20, timeout=0)
        assert front is not None and 300 < front.range_mm < 800, front  # 2 m from the wall, it drove most of it
        assert motion.distance_mm > 1000
        with pytest.raises(arosctl.MotionIncomplete):  # the predicate never holds before the time limit
            robot.drive(vel=-100, until=lambda _sip: False, duration=0.5)
        with pytest.raises(arosctl.UsageError):
            robot.drive(vel=100, until=wall_close)  # no limit at all


def test_dir_shows_the_public_names_only():
    code = "import arosctl; arosctl.connect; print(' '.join(dir(arosctl)))"
    names = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert names == sorted(arosctl.__all__)
    assert not {"Any", "TYPE_CHECKING", "annotations", "api"} & set(names)


def test_every_public_field_is_typed_exactly(tmp_path):
    """No `Any` where a script reads what the robot said: a SIP's fields, CONFIG's, a command's."""
    script = tmp_path / "reveal_public_types.py"
    script.write_text(textwrap.dedent('''
        import arosctl
        robot = arosctl.connect("sim://")
        sip = robot.sip
        assert sip is not None
        reveal_type(sip)
        reveal_type(sip.raw)
        reveal_type(robot.config)
        reveal_type(robot.pose)
        reveal_type(robot.identity)
        reveal_type(robot.ranges())
        reveal_type(robot.nearest(-20, 20))
        reveal_type(robot.drive(100))
        reveal_type(robot.set_velocity(vel=100))
        reveal_type(robot.model.sonar_pose(0))
        reveal_type(arosctl.decode(b"", "tx"))
        reveal_type(next(arosctl.read_capture("x.aroslog")))
    '''))
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--no-incremental", str(script)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    revealed = [line for line in r.stdout.splitlines() if "Revealed type" in line]
    assert len(revealed) == 12, r.stdout
    assert not [line for line in revealed if "Any" in line], revealed


def test_a_callback_may_return_a_value_and_type_checks(tmp_path):
    """`on_sip` ignores what its callback returns, so a function that returns something (a logger
    that returns what it wrote) is a callback too; it was refused by the type checker."""
    script = tmp_path / "callback_returns.py"
    script.write_text(textwrap.dedent('''
        import arosctl

        def log(sip: arosctl.Sip) -> float:
            print(sip.x_mm)
            return sip.x_mm

        with arosctl.connect("sim://") as robot:
            robot.on_sip(log)
    '''))
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--no-incremental", str(script)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stdout
