"""Finding the robot: --baud auto, no --port (localhost:8101 first), several serial ports."""

from __future__ import annotations

import json
import os
import subprocess

import pytest

from arosctl.errors import CannotOpen
from arosctl.links import resolve
from arosctl.sim.clock import SimClock
from arosctl.sim.factory import SimSpec, make_robot
from arosctl.sim.server import SimServer
from conftest import arosctl_exe
from peers import ScriptedRobot


def run(*args: str, env: dict | None = None, stdin: str | None = None, timeout: float = 60):
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=timeout, input=stdin,
                          env={**os.environ, **(env or {})})


def test_baud_auto_finds_the_robot():
    with ScriptedRobot(transport="pty") as peer:
        r = run("sync", "--port", peer.port, "--baud", "auto", "--json")
        assert r.returncode == 0, r.stderr
        assert "robot answers at 9600 baud" in r.stderr


@pytest.mark.xdist_group("localhost-8101")  # the usual port: one test at a time uses it
def test_no_port_tries_localhost_8101_first():
    server = SimServer(SimClock())
    try:
        server.add_tcp(make_robot(SimSpec("amigo-sh"), now=0.0), "127.0.0.1", 8101)
    except OSError:
        pytest.skip("port 8101 is taken here")
    with server:
        env = {k: v for k, v in os.environ.items() if k != "AROSCTL_PORT"}
        r = subprocess.run([*arosctl_exe(), "sync", "--json"], capture_output=True, text=True, timeout=60, env=env)
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["subclass"] == "amigo-sh"
        assert "auto-detected" in r.stderr


def test_auto_with_several_serial_ports_lists_them(monkeypatch):
    monkeypatch.setattr(resolve, "AUTO_TCP", ("127.0.0.1", 9))  # nothing listens on the discard port
    monkeypatch.setattr(resolve, "usb_serial_ports", lambda: [("/dev/ttyUSB0", "FT232R"), ("/dev/ttyUSB1", "CP2102")])
    with pytest.raises(CannotOpen) as info:
        resolve.open_link(resolve.parse_port(None))
    assert "/dev/ttyUSB0 (FT232R)" in str(info.value) and "--port" in (info.value.hint or "")
    monkeypatch.setattr(resolve, "usb_serial_ports", lambda: [])
    with pytest.raises(CannotOpen, match="no robot found"):
        resolve.open_link(resolve.parse_port(None))


@pytest.mark.parametrize("command", ["sync", "sniff", "replay"])
def test_baud_auto_scans_the_rates_for_every_command(command, tmp_path):
    """A robot on a serial line at 57600 baud (it hears and answers nothing at other rates):
    --baud auto finds it for a session, for a passive tap and for a replay alike."""
    with ScriptedRobot(transport="pty", baud=57600, start_open=command == "sniff") as peer:
        if command == "sync":
            r = run("sync", "--port", peer.port, "--baud", "auto", "--json")
        elif command == "sniff":
            r = run("sniff", "--port", peer.port, "--baud", "auto", "--count", "3", "--json")
        else:
            cap = tmp_path / "s.aroslog"
            assert run("sync", "--port", "sim://", "--capture", str(cap)).returncode == 0
            r = run("replay", str(cap), "--to", peer.port, "--baud", "auto", "--json")
        assert r.returncode == 0, r.stderr
        heard = "heard" if command == "sniff" else "answers"
        assert f"robot {heard} at 57600 baud" in r.stderr
        if command == "sniff":
            out = [json.loads(x) for x in r.stdout.splitlines()]
            assert len(out) == 3 and all(o["type"] == "sip" for o in out)
            assert peer.received == []  # the scan only listened
        if command == "replay":
            assert any(s.type == 0 for s in peer.received)  # the recorded SYNC0 reached the robot
