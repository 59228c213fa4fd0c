"""Commands that keep running: the simulator stopped by SIM_EXIT, status --watch on a terminal."""

from __future__ import annotations

import os
import subprocess
import time

from conftest import arosctl_exe
from peers import ScriptedRobot


def run(*args: str, env: dict | None = None, stdin: str | None = None, timeout: float = 60):
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=timeout, input=stdin,
                          env={**os.environ, **(env or {})})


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
