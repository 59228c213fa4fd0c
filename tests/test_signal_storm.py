"""However many signals come, the way out is whole: the panic stop, the wait for rest, ENABLE 0
and CLOSE, with the capture (the robot's side) as the witness, and a final line that says what
the session recorded."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

import arosctl
from arosctl.protocol.commands import encode
from conftest import ROOT, arosctl_exe
from peers import ScriptedRobot

VEL_100 = encode("VEL", 100)
CLOSE = encode("CLOSE", 1)
PULSE = encode("PULSE")
WAY_OUT = [encode("VEL", 0), encode("RVEL", 0), encode("ENABLE", 0), CLOSE]
STOPS = {encode("ESTOP"), encode("VEL", 0), encode("RVEL", 0)}


def drive(peer: ScriptedRobot, *prefix: str, capture: Path | None = None) -> subprocess.Popen[str]:
    cmd = [*prefix, *arosctl_exe(), "drive", "--port", peer.port, "--enable", "--vel", "100", "--for", "20", "-q"]
    if capture is not None:
        cmd += ["--capture", str(capture)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def driving(peer: ScriptedRobot, since: int = 0) -> bool:
    return peer.wait_until(lambda p: VEL_100 in [s.wire for s in p.received[since:]], timeout=30)


def way_out_of(peer: ScriptedRobot, since: int) -> list[bytes]:
    """What the robot received after the last VEL 100 of the run that began at `since`."""
    wires = [s.wire for s in peer.received[since:]]
    last = max(i for i, w in enumerate(wires) if w == VEL_100)
    return [w for w in wires[last + 1:] if w != PULSE]


def assert_whole(tail: list[bytes], err: str) -> None:
    assert tail[-4:] == WAY_OUT, (tail, err)
    assert set(tail[:-4]) <= STOPS and encode("ESTOP") in tail[:-4], (tail, err)


PAIRS = [(signal.SIGTERM, signal.SIGTERM), (signal.SIGINT, signal.SIGINT), (signal.SIGTERM, signal.SIGINT),
         (signal.SIGINT, signal.SIGTERM)]


@pytest.mark.parametrize("gap_ms", [0, 10, 50, 200])
@pytest.mark.parametrize("pair", PAIRS, ids=lambda p: f"{p[0].name}+{p[1].name}")
def test_two_signals_leave_the_robot_stopped_and_the_session_closed(pair, gap_ms):
    with ScriptedRobot() as peer:
        proc = drive(peer)
        try:
            assert driving(peer), proc.stderr
            os.kill(proc.pid, pair[0])
            if gap_ms:
                time.sleep(gap_ms / 1000)  # the gap between the two signals is what is under test
            os.kill(proc.pid, pair[1])
            _out, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert peer.wait_until(lambda p: p.received[-1].wire == CLOSE, timeout=10), err
        assert_whole(way_out_of(peer, 0), err)
        assert proc.returncode == 130, err
        assert "Traceback" not in err
        said = [line for line in err.splitlines() if "interrupted" in line]
        first = {pair[0].name} if gap_ms else {sig.name for sig in pair}  # (two at once: either is first)
        assert said in [[f"arosctl: interrupted ({name}); the robot was stopped and the session closed"]
                        for name in first], err


@pytest.mark.skipif(shutil.which("timeout") is None, reason="needs GNU timeout")
def test_timeout_ends_a_drive_with_close_as_the_last_packet_every_time(tmp_path):
    # GNU timeout sends SIGTERM to the command, then again to its process group.
    with ScriptedRobot() as peer:
        for run in range(10):
            since = len(peer.received)
            capture = tmp_path / f"run{run}.aroslog"
            proc = drive(peer, "timeout", "1.5", capture=capture)
            _out, err = proc.communicate(timeout=60)
            assert peer.wait_until(lambda p, since=since: len(p.received) > since and p.received[-1].wire == CLOSE,
                                   timeout=10), (run, err)
            if any(s.wire == VEL_100 for s in peer.received[since:]):  # (a slow start may end before driving)
                assert_whole(way_out_of(peer, since), err)
            assert proc.returncode == 124, (run, err)  # timeout's own code for "the command timed out"
            said = [line for line in err.splitlines() if "interrupted" in line]
            assert said in ([], ["arosctl: interrupted (SIGTERM); the robot was stopped and the session closed"]), err
            sent = [c.packet.name for c in arosctl.read_capture(capture) if c.direction == "tx"]
            assert sent[-1] == "CLOSE", (run, sent[-8:])  # its own capture ends with the CLOSE too



def test_a_sigterm_while_the_shell_survives_a_ctrl_c_still_ends_the_shell_with_the_close(tmp_path):
    from test_shell import shell_at_prompt

    with ScriptedRobot() as peer:
        term = shell_at_prompt(tmp_path, peer.port)
        try:
            term.type("drive --enable --vel 100 --for 60\r")
            assert driving(peer), term.text()
            os.kill(term.pid, signal.SIGINT)  # survived: the shell stops the robot and goes on…
            time.sleep(0.05)  # (the gap under test)
            os.kill(term.pid, signal.SIGTERM)  # …but not this one, which came while it did
            assert peer.wait_until(lambda p: p.received[-1].wire == CLOSE, timeout=20), term.text()
        finally:
            code = term.close()
        assert_whole(way_out_of(peer, 0), term.text())
        assert code == 130, term.text()


class _CutShort(threading.Condition):
    """A wait cut short by a signal while it took the lock back: released, not retaken."""

    def wait(self, timeout=None):
        self.release()
        raise KeyboardInterrupt


def test_a_signal_cut_into_a_waits_retaking_of_its_lock_is_the_signal_not_an_internal_error():
    from arosctl.runtime.signals import waiting_on

    plain = _CutShort(threading.RLock())
    with pytest.raises(RuntimeError, match="un-acquired"), plain:  # what a `with cond:` makes of it
        plain.wait(1)
    cond = _CutShort(threading.RLock())
    with pytest.raises(KeyboardInterrupt), waiting_on(cond):
        cond.wait(1)
    assert cond.acquire(blocking=False)  # the lock is free for the next one
    cond.release()


def test_the_runtimes_waits_take_their_lock_with_waiting_on():
    """Every `with` block of the runtime that waits on a condition takes it with `waiting_on`."""
    import ast

    bare = []
    for name in ("robot.py", "sonar_ring.py"):
        tree = ast.parse((ROOT / "arosctl" / "runtime" / name).read_text())
        for node in ast.walk(tree):
            if not isinstance(node, ast.With):
                continue
            waits = any(isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and n.func.attr == "wait"
                        for n in ast.walk(node))
            taken = node.items[0].context_expr
            with_waiting_on = isinstance(taken, ast.Call) and getattr(taken.func, "id", "") == "waiting_on"
            if waits and not with_waiting_on:
                bare.append(f"{name}:{node.lineno}")
    assert not bare, bare
