"""A signal stops the robot with the panic stop, and "stopped" is said only once the robot reports
standing still. A plain stop took the normal deceleration: the line said "the robot was stopped"
while the robot rolled on for most of a metre, and the close turned its motors off while it rolled."""

from __future__ import annotations

import json
import re
import subprocess
import time

from test_shell import Terminal, shell_at_prompt
from test_trust import SimProcess

from arosctl.cli.session import close_outcome
from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol.commands import encode
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.robot import LiveRobot
from conftest import arosctl_exe
from peers import ScriptedRobot

SPEED = re.compile(r"speed\s+(-?\d+) mm/s")


def wait_for_speed(term: Terminal, at_least: int, timeout: float = 30.0) -> bool:
    """The progress line or the dashboard shows the robot going at least `at_least` mm/s."""
    end = time.monotonic() + timeout
    with term._lock:
        while not any(abs(int(v)) >= at_least for v in SPEED.findall(term.text())):
            left = end - time.monotonic()
            if left <= 0:
                return False
            term._lock.wait(left)
        return True


def robot_velocity(port: str) -> float:
    r = subprocess.run([*arosctl_exe(), "status", "--port", port, "--json"], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)["vel_mm_s"]


def test_ctrl_c_during_a_one_shot_drive_leaves_the_robot_standing_when_it_says_stopped():
    with SimProcess() as sim:
        term = Terminal("drive", "--port", sim.port, "--enable", "--distance", "4000", cols=120, rows=30)
        try:
            assert wait_for_speed(term, 400), term.text()
            term.type("\x03")  # the line discipline makes it SIGINT: a drive reads no keys
            assert term.wait_for("arosctl: interrupted (SIGINT); the robot was stopped and the session closed",
                                 timeout=15), term.text()
        finally:
            code = term.close()
        assert code == 130
        assert robot_velocity(sim.port) == 0  # it was standing when the line said so


def test_ctrl_c_during_a_shell_drive_stops_the_robot_before_saying_so(tmp_path):
    term = shell_at_prompt(tmp_path)
    try:
        term.type("drive --enable --distance 4000\r")
        assert wait_for_speed(term, 400), term.text()
        term.type("\x03")
        assert term.wait_for("arosctl: interrupted (SIGINT); the robot was stopped", timeout=15), term.text()
        term.type("get vel_mm_s\r")
        assert term.wait_for("vel_mm_s = ", timeout=15), term.text()
        said = re.search(r"vel_mm_s = (-?[\d.]+)", term.text())
        assert said and float(said.group(1)) == 0.0, term.text()
        term.type("exit\r")
    finally:
        code = term.close()
    assert code == 0


def test_a_robot_that_never_reports_standing_still_is_not_said_to_have_stopped():
    with ScriptedRobot() as peer:
        robot = LiveRobot(open_link(parse_port(peer.port)), SessionOptions(link_timeout=30.0))
        robot.connect(timeout=5)
        try:
            peer.mute = True  # it takes the stop and says nothing more
            assert robot.halt(timeout=0.3) is False
            assert peer.wait_until(lambda p: encode("ESTOP") in [s.wire for s in p.received], timeout=5)
            robot.close()
            assert close_outcome(robot) == ("emergency stop sent; the robot did not report standing still "
                                            "within 2 s and the session closed")
        finally:
            robot.close()
