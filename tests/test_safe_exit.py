"""Every way out of a running `arosctl` stops the robot and closes the session (seen on the wire)."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
from test_shell import STACKDUMP, _read_text

from arosctl.protocol.commands import encode
from conftest import arosctl_exe
from peers import ScriptedRobot

VEL_100 = encode("VEL", 100)
CLOSE = 2


def start_drive(peer: ScriptedRobot, stacks: str | None = None) -> subprocess.Popen[str]:
    """`stacks`: a file where SIGUSR1 makes the program write its threads' stacks (see `stacks_of`)."""
    cmd = [*arosctl_exe(), "drive", "--port", peer.port, "--enable", "--vel", "100", "--for", "60", "-q"]
    env = dict(os.environ)
    if stacks is not None:
        env["AROSCTL_TEST_STACKS"] = stacks
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [STACKDUMP, os.environ.get("PYTHONPATH")]))
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def stacks_of(proc: subprocess.Popen[str], stacks: str) -> str:
    """Where a program that did not end stands: each of its threads' stacks."""
    proc.send_signal(signal.SIGUSR1)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and "Thread 0x" not in _read_text(stacks):
        time.sleep(0.05)
    return _read_text(stacks)


def after_last(peer: ScriptedRobot, wire: bytes) -> list[bytes]:
    wires = [s.wire for s in peer.received]
    last = max(i for i, w in enumerate(wires) if w == wire)
    return [w for w in wires[last + 1 :] if w not in (encode("PULSE"),)]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
@pytest.mark.parametrize("transport", ["tcp", "pty"])
def test_signal_stops_the_robot_and_closes(sig, transport, tmp_path):
    with ScriptedRobot(transport=transport) as peer:
        stacks = os.path.join(tmp_path, "stacks.txt")
        proc = start_drive(peer, stacks)
        try:
            assert peer.wait_until(lambda p: VEL_100 in [s.wire for s in p.received], timeout=10), proc.stderr
            stop_at = peer.now()
            os.kill(proc.pid, sig)
            try:
                _out, err = proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                pytest.fail(f"still running 10 s after {sig.name}:\n{stacks_of(proc, stacks)}\n"
                            f"the robot last received: {[s.wire.hex(' ') for s in peer.received[-8:]]}")
        finally:
            if proc.poll() is None:
                proc.kill()
        assert peer.wait_until(lambda p: p.received[-1].type == CLOSE, timeout=10)
        tail = after_last(peer, VEL_100)
        stops = {encode("VEL", 0), encode("RVEL", 0), encode("ESTOP")}
        assert tail[-4:] == [encode("VEL", 0), encode("RVEL", 0), encode("ENABLE", 0), encode("CLOSE", 1)]
        assert set(tail[:-4]) <= stops, tail  # nothing but stops between the signal and the close
        assert encode("ESTOP") in tail[:-4], tail  # the panic stop: a signal is no time for a slow one
        estop_at = next(s.t for s in peer.received if s.t >= stop_at and s.wire == encode("ESTOP"))
        assert estop_at - stop_at < 0.2  # on the wire within 200 ms of the signal
        assert proc.returncode == 130, err
        assert "Traceback" not in err
        # Every signal, Ctrl-C's too, says in one line what was done.
        said = [line for line in err.splitlines() if "interrupted" in line]
        assert said == [f"arosctl: interrupted ({sig.name}); the robot was stopped and the session closed"], err


def test_sigkill_leaves_the_robot_to_its_watchdog():
    # On a serial line (a pty here) nothing tells the robot that its client died: only the
    # firmware's watchdog can stop it.
    with ScriptedRobot(transport="pty") as peer:
        proc = start_drive(peer)
        try:
            assert peer.wait_until(lambda p: VEL_100 in [s.wire for s in p.received], timeout=10)
            assert peer.wait_until(lambda p: p.firmware.drive.v > 50, timeout=10)
            proc.kill()
            proc.wait(timeout=5)
        finally:
            if proc.poll() is None:
                proc.kill()
        # Nothing more arrives; the watchdog (2 s after the last command) trips and the wheels
        # decelerate from 100 mm/s at 300 mm/s² (a third of a second) to a stop.
        assert peer.wait_until(lambda p: not p.firmware.drive.moving, timeout=10)
        stopped_at = peer.now()
        assert peer.firmware.watchdog_tripped
        last_command = peer.received[-1].t
        assert 2.0 <= stopped_at - last_command <= 2.0 + 100 / 300 + 0.25
