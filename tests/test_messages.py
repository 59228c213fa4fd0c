"""What arosctl says on the way to a robot: --baud auto searching, then the rate found; a bare
device name's /dev/ hint; an interactive shell with no robot there starting disconnected; and a
goal the robot is already at, ended at once."""

from __future__ import annotations

import os
import subprocess

import pytest
from test_shell import Terminal

from arosctl.protocol.command_table import lookup_name
from conftest import arosctl_exe
from peers import ScriptedRobot


def run(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "AROSCTL_CONFIG"}
    return subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=60, env=env)


def test_baud_auto_says_it_is_searching_then_the_rate_it_found():
    with ScriptedRobot(transport="pty", baud=38400) as peer:
        r = run("sync", "--port", peer.port, "--baud", "auto", "--json")
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    searching = [i for i, line in enumerate(lines) if line.startswith(f"arosctl: link {peer.port}: searching for")]
    found = [i for i, line in enumerate(lines) if f"robot answers at 38400 baud: link {peer.port} @ 38400" in line]
    assert searching and found and searching[0] < found[0], r.stderr
    assert "@ 9600 baud" not in r.stderr  # the first rate tried is no rate found


@pytest.mark.parametrize("name", ["ttyUSB7", "ttyACM9"])
def test_a_bare_serial_device_name_gets_the_dev_path_as_a_hint(name):
    r = run("status", "--port", name)
    assert r.returncode == 3
    assert r.stderr.splitlines()[-1] == f"  hint: did you mean --port /dev/{name}?"


def test_a_name_that_is_no_device_gets_no_dev_hint():
    r = run("status", "--port", "robotzero")
    assert r.returncode == 3 and "/dev/" not in r.stderr and "arosctl ports" in r.stderr


def test_an_interactive_shell_with_no_robot_there_starts_disconnected_and_offers_connect(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    term = Terminal("shell", "--port", "/dev/ttyUSBnothing", cols=120, rows=30)
    try:
        assert term.wait_for("aros[disconnected]>", timeout=30), term.text()
        screen = term.text()
        assert "no such device /dev/ttyUSBnothing" in screen and "connect" in screen, screen
        term.type("connect sim://\r")
        assert term.wait_for("aros[p3dx-sh@sim]>", timeout=30), term.text()
        term.type("exit\r")
    finally:
        code = term.close()
    assert code == 0


def test_the_piped_shell_with_no_robot_there_still_exits_3():
    r = run("shell", "--port", "/dev/ttyUSBnothing", stdin="status\n")
    assert r.returncode == 3, r.stderr
    assert "disconnected" not in r.stderr


POSITION_COMMANDS = {lookup_name(name).number for name in ("MOVE", "DHEAD", "HEAD")}


@pytest.mark.parametrize("goal", [["--turn", "0"], ["--distance", "0"], ["--heading", "0"]])
def test_a_goal_already_reached_ends_at_once_without_a_command(goal):
    with ScriptedRobot() as peer:
        r = run("drive", "--port", peer.port, "--enable", *goal, "--json")
        assert r.returncode == 0, r.stderr
        assert '"stopped_by":"done"' in r.stdout
        assert not [s for s in peer.received if s.type in POSITION_COMMANDS]
