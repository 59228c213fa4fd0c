"""More of the command line: profiles and precedence, port auto-detection, --baud auto, replay --serve,
sniff on a pty and as a passive tap."""

from __future__ import annotations

import json
import os
import subprocess
import time

import pytest

from arosctl.errors import CannotOpen
from arosctl.links import resolve
from arosctl.sim.factory import SimSpec, make_robot
from arosctl.sim.server import SimClock, SimServer
from conftest import arosctl_exe
from peers import ScriptedRobot


def run(*args: str, env: dict | None = None, stdin: str | None = None, timeout: float = 60):
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=timeout, input=stdin,
                          env={**os.environ, **(env or {})})


def test_profile_precedence_cli_over_env_over_profile_over_defaults(tmp_path):
    with ScriptedRobot(model="p3at-sh") as peer:
        cfg = tmp_path / "config.toml"
        cfg.write_text(f'[defaults]\nport = "sim://amigo-sh"\n\n[profiles.lab]\nport = "{peer.port}"\n')
        env = {"AROSCTL_CONFIG": str(cfg)}
        env_no_port = {k: v for k, v in os.environ.items() if k != "AROSCTL_PORT"}
        base = {**env_no_port, **env}
        sub = lambda *a, **kw: subprocess.run([*arosctl_exe(), *a], capture_output=True, text=True,  # noqa: E731
                                              timeout=60, env={**base, **kw})
        assert json.loads(sub("sync", "--json").stdout)["subclass"] == "amigo-sh"  # [defaults]
        assert json.loads(sub("sync", "--json", "--profile", "lab").stdout)["subclass"] == "p3at-sh"  # profile
        r = sub("sync", "--json", "--profile", "lab", AROSCTL_PORT="sim://powerbot")  # env beats profile
        assert json.loads(r.stdout)["subclass"] == "powerbot"
        r = sub("sync", "--json", "--profile", "lab", "--port", "sim://p3dx-sh", AROSCTL_PORT="sim://powerbot")
        assert json.loads(r.stdout)["subclass"] == "p3dx-sh"  # the command line beats everything
        r = sub("sync", "--profile", "nosuch")
        assert r.returncode == 2 and "lab" in r.stderr


def test_bad_config_file_is_exit_7(tmp_path):
    cfg = tmp_path / "config.toml"
    cfg.write_text("[defaults\nport=")
    r = run("sync", env={"AROSCTL_CONFIG": str(cfg)})
    assert r.returncode == 7 and "config" in r.stderr


def test_baud_auto_finds_the_robot():
    with ScriptedRobot(transport="pty") as peer:
        r = run("sync", "--port", peer.port, "--baud", "auto", "--json")
        assert r.returncode == 0, r.stderr
        assert "robot answers at 9600 baud" in r.stderr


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


def test_replay_serve_plays_the_robot_side_to_a_client(tmp_path):
    cap = tmp_path / "s.aroslog"
    assert run("sync", "--port", "sim://", "--capture", str(cap)).returncode == 0
    proc = subprocess.Popen([*arosctl_exe(), "replay", str(cap), "--serve", "127.0.0.1:0", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        where = proc.stdout.readline().strip()
        assert where.startswith("tcp://127.0.0.1:")
        r = run("sync", "--port", where, "--json")  # a client connecting to the replay gets the recorded robot
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["name"] == "arosctl-sim"
        out, _err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    lines = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
    assert any(o["dir"] == "rx" and o["type"] == "sync2" for o in lines)
    assert any(o["dir"] == "tx" and o.get("name") == "SYNC0" for o in lines)


def test_sniff_listen_pty_relays_a_serial_client():
    server = SimServer(SimClock())
    ep = server.add_tcp(make_robot(SimSpec(), now=0.0), "127.0.0.1", 0)
    with server:
        proc = subprocess.Popen([*arosctl_exe(), "sniff", "--listen", "pty", "--port", f"tcp://{ep.label}", "--json",
                                 "--duration", "6"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            path = proc.stdout.readline().strip()
            assert path.startswith("/dev/pts/")
            r = run("sync", "--port", path, "--json")
            assert r.returncode == 0, r.stderr
            out, _ = proc.communicate(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
    sniffed = [json.loads(x) for x in out.splitlines()]
    assert {"SYNC0", "SYNC1", "SYNC2", "OPEN", "CLOSE"} <= {o.get("name") for o in sniffed if o["dir"] == "tx"}
    assert any(o["type"] == "config" for o in sniffed if o["dir"] == "rx")


def test_sniff_passive_tap_only_listens():
    with ScriptedRobot(transport="pty", start_open=True) as peer:
        r = run("sniff", "--port", peer.port, "--dir", "rx", "--count", "5", "--json", timeout=30)
        assert r.returncode == 0, r.stderr
        out = [json.loads(x) for x in r.stdout.splitlines()]
        assert len(out) == 5 and all(o["dir"] == "rx" and o["type"] == "sip" for o in out)
        assert peer.received == []  # a tap never sends a byte


def test_sim_exit_command_stops_the_simulator():
    proc = subprocess.Popen([*arosctl_exe(), "sim", "--listen", "127.0.0.1:0", "-q"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        where = proc.stdout.readline().strip()
        script = "send SIM_EXIT 3\n"
        run("run", "--port", where, "-", stdin=script)
        assert proc.wait(timeout=10) == 3
    finally:
        if proc.poll() is None:
            proc.kill()


def test_watch_draws_a_live_table_on_a_terminal():
    import pty
    import select

    with ScriptedRobot() as peer:
        pid, fd = pty.fork()
        if pid == 0:
            os.execv(arosctl_exe()[0], [*arosctl_exe(), "status", "--port", peer.port, "--watch", "--count", "5"])
        out = b""
        end = time.monotonic() + 20
        while time.monotonic() < end:
            ready, _, _ = select.select([fd], [], [], 0.2)
            if ready:
                try:
                    chunk = os.read(fd, 65536)
                except OSError:
                    break
                if not chunk:
                    break
                out += chunk
        os.waitpid(pid, 0)
        os.close(fd)
    text = out.decode(errors="replace")
    assert "\x1b[" in text  # colour and redraw: it is a terminal
    assert "x mm" in text and "battery" in text and "sonar" in text.lower()

