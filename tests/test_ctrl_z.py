"""Ctrl-Z (SIGTSTP) stops the robot with the panic stop, then suspends for real; on `fg`
(SIGCONT) nothing moves by itself. The robot's side (a scripted robot) is the witness."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from arosctl.protocol.commands import encode
from arosctl.sim.world import World
from conftest import arosctl_exe
from peers import ScriptedRobot

VEL_100 = encode("VEL", 100)
CLOSE = encode("CLOSE", 1)
PULSE = encode("PULSE")
STOPS = {encode("ESTOP"), encode("VEL", 0), encode("RVEL", 0)}
WAY_OUT = [encode("VEL", 0), encode("RVEL", 0), encode("ENABLE", 0), CLOSE]


def state_of(pid: int) -> str:
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()[0]


def wait_for_state(pid: int, wanted: str, timeout: float = 20.0) -> bool:
    """The kernel's word on the process (T: stopped). Polled: no event tells a parent this except
    waitpid(WUNTRACED), which would take the exit status from `communicate` too."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if state_of(pid) == wanted:
            return True
        time.sleep(0.02)
    return False


# Each program runs in a process group of its own, as a shell's job does: a group whose parent
# has gone (a suite run in the background) is orphaned, and the kernel discards its stops.


def suspended_then_resumed(peer: ScriptedRobot, proc: subprocess.Popen[str]) -> tuple[str, str]:
    """Ctrl-Z mid-drive, then `fg`: returns stdout and stderr; checks the robot was stopped and closed before
    the process stopped, and that nothing went out after `fg`."""
    try:
        assert peer.wait_until(lambda p: VEL_100 in [s.wire for s in p.received], timeout=30), proc.stderr
        assert peer.wait_until(lambda p: p.firmware.drive.v > 50, timeout=10)
        os.kill(proc.pid, signal.SIGTSTP)
        assert wait_for_state(proc.pid, "T"), "not suspended"
        assert peer.wait_until(lambda p: p.received[-1].wire == CLOSE, timeout=10)
        wires = [s.wire for s in peer.received if s.wire != PULSE]
        tail = wires[max(i for i, w in enumerate(wires) if w == VEL_100) + 1:]
        assert tail[-4:] == WAY_OUT, tail
        assert set(tail[:-4]) <= STOPS and encode("ESTOP") in tail[:-4], tail  # the panic stop, then the close
        assert peer.firmware.drive.v == 0  # standing before it was suspended
        seen = len(peer.received)
        os.kill(proc.pid, signal.SIGCONT)
        out, err = proc.communicate(timeout=30)
        assert len(peer.received) == seen  # on `fg` nothing was sent: nothing moves by itself
        return out, err
    finally:
        if proc.poll() is None:
            proc.kill()


def test_ctrl_z_in_a_one_shot_drive_stops_closes_suspends_and_ends_interrupted():
    with ScriptedRobot(world=World(name="open floor")) as peer:
        proc = subprocess.Popen([*arosctl_exe(), "drive", "--port", peer.port, "--enable", "--vel", "100", "--for",
                                 "60", "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, process_group=0)
        _out, err = suspended_then_resumed(peer, proc)
        assert proc.returncode == 130, err
        assert "Traceback" not in err
        assert [line for line in err.splitlines() if "interrupted" in line] == [
            "arosctl: interrupted (SIGTSTP, suspended); the robot was stopped and the session closed"], err


SCRIPT = """
import sys
import arosctl

with arosctl.connect(sys.argv[1]) as robot:
    robot.enable_motors()
    robot.drive(vel=100, duration=60)
print("not reached")
"""


def test_ctrl_z_in_a_library_script_blocked_in_drive_stops_the_robot_before_it_is_suspended(tmp_path):
    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    with ScriptedRobot(world=World(name="open floor")) as peer:
        proc = subprocess.Popen([sys.executable, str(script), peer.port], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, process_group=0)
        out, err = suspended_then_resumed(peer, proc)
        assert proc.returncode == 130, err  # the drive ended as interrupted, and the script with it
        assert "not reached" not in out


# ---- where Ctrl-Z is a key (the shell's prompt, teleop) or a signal under a shell command --------
# On a test's pty the shell leads its own session, an orphaned process group: the kernel discards
# the stop there, so these see everything up to the suspension and the prompt that follows it.


def test_ctrl_z_under_a_shell_drive_stops_the_robot_and_comes_back_at_the_prompt(tmp_path):
    from test_halt import wait_for_speed
    from test_shell import shell_at_prompt

    term = shell_at_prompt(tmp_path)
    try:
        term.type("drive --enable --distance 4000\r")
        assert wait_for_speed(term, 300), term.text()
        term.type("\x1a")  # the line discipline makes it SIGTSTP
        assert term.wait_for("arosctl: interrupted (SIGTSTP, suspended); the robot was stopped", timeout=15), \
            term.text()
        term.type("get vel_mm_s\r")
        assert term.wait_for("vel_mm_s = ", timeout=15), term.text()
        assert "vel_mm_s = 0.0" in term.text() or "vel_mm_s = 0\n" in term.text() + "\n", term.text()
        term.type("exit\r")
    finally:
        code = term.close()
    assert code == 0


@pytest.mark.parametrize("how", ["key", "kill -TSTP"])
def test_ctrl_z_at_the_shell_prompt_stops_the_robot_and_draws_the_prompt_again(how, tmp_path):
    from test_shell import shell_at_prompt

    with ScriptedRobot() as peer:
        term = shell_at_prompt(tmp_path, peer.port)
        try:
            term.type("send VEL 100\r")  # this shell sets the robot moving: Ctrl-Z has it to stop
            assert peer.wait_until(lambda p: encode("VEL", 100) in [s.wire for s in p.received], timeout=15), \
                term.text()
            assert term.wait_for_raw_mode(), term.text()  # the prompt reads keys again
            if how == "key":
                term.type("\x1a")  # the prompt's terminal is raw: a key
            else:
                os.kill(term.pid, signal.SIGTSTP)  # a signal from outside
            assert peer.wait_until(lambda p: encode("ESTOP") in [s.wire for s in p.received], timeout=15), \
                term.text()
            assert term.wait_for("arosctl: suspended (Ctrl-Z); the robot was stopped", timeout=15), term.text()
            term.type("get battery_v\r")
            assert term.wait_for("battery_v = ", timeout=15), term.text()  # the prompt took the next line
            term.type("exit\r")
        finally:
            code = term.close()
        assert code == 0


def test_ctrl_z_in_latched_teleop_stops_the_robot_at_once_and_teleop_is_back_at_zero_speed(tmp_path):
    from test_shell import UP, Terminal, vel_packets

    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    with ScriptedRobot() as peer:
        term = Terminal("shell", "--port", peer.port, "--latched", cols=120)  # the teleop line and its note on one line
        try:
            assert term.wait_for(f"aros[p3dx-sh@{peer.port}]>"), term.text()
            term.type("teleop\r")
            assert term.wait_for("TELEOP"), term.text()
            term.type("e")
            term.type(UP)
            term.type(UP)
            assert peer.wait_until(lambda p: encode("VEL", 100) in vel_packets(p), timeout=10)
            term.type("\x1a")
            assert peer.wait_until(lambda p: encode("ESTOP") in [s.wire for s in p.received], timeout=10)
            assert term.wait_for("Ctrl-Z: stopped, at zero", timeout=10), term.text()
            assert term.wait_for("vel +0 mm/s", timeout=10), term.text()  # back in teleop, at zero
            assert vel_packets(peer)[-2:] == [encode("VEL", 0), encode("RVEL", 0)]
            term.type("?")
            assert term.wait_for("Ctrl-Z: E-STOP, suspend", timeout=10), term.text()  # `?` says what it does
            term.type("\x1b")
            assert term.wait_for("]>", timeout=10), term.text()
            term.type("exit\r")
        finally:
            term.close()
        assert peer.firmware.drive.v_set == 0

