"""Leaving teleop: a link that dies under a key, a second Esc on the way out, a loss said once."""

from __future__ import annotations

import os
import sys
import threading
import types

import pytest
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput
from test_shell import ESC, UP, Terminal

from arosctl.links.base import LinkClosed
from arosctl.links.listen import open_pty
from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.robot import LiveRobot
from arosctl.ui.dashboard import Dashboard
from arosctl.ui.teleop import TeleopController, TeleopLimits, run_teleop
from peers import ScriptedRobot


class DyingLink:
    """A link that fails under the keyboard's next command while the I/O thread's own traffic still
    passes: the command that finds the link gone is the key's, before anything else has noticed."""

    def __init__(self, inner):
        self.inner = inner
        self.dead = False

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def write(self, data: bytes) -> None:
        if self.dead and threading.current_thread() is threading.main_thread():
            raise LinkClosed("connection reset by peer")
        self.inner.write(data)


@pytest.mark.parametrize("by", ["key", "deadman"])
def test_a_link_that_dies_under_a_command_leaves_teleop(capfd, by):
    """The command's LinkLost must not reach prompt-toolkit's event loop: there it prints a traceback
    and stops the screen behind "Press ENTER to continue", every key ignored but Enter."""
    with ScriptedRobot() as peer:
        link = DyingLink(open_link(parse_port(peer.port)))
        robot = LiveRobot(link, SessionOptions())
        robot.connect(timeout=3)
        board = Dashboard(robot)
        controller = TeleopController(robot.send, TeleopLimits(500, 60), deadman_s=0.3)
        left = threading.Event()
        try:
            with create_pipe_input() as inp:
                def typist():
                    if by == "deadman":
                        inp.send_text(UP)  # drives; the deadman's stop is the command that finds the link gone
                        peer.wait_until(lambda p: any(s.type == 11 for s in p.received), timeout=10)
                    link.dead = True
                    if by == "key":
                        inp.send_text(UP)
                    while not left.wait(10):
                        inp.send_text("\r")  # dismiss each "Press ENTER to continue", so that the test ends

                t = threading.Thread(target=typist, name="arosctl-test-typist")
                t.start()
                try:
                    run_teleop(robot, board, controller, input=inp, output=DummyOutput())
                finally:
                    left.set()
                    t.join(timeout=20)
        finally:
            board.close()
            robot.close()
    out, _err = capfd.readouterr()
    assert "Unhandled exception" not in out, out
    assert controller.leave and controller.message.startswith("link lost"), controller.message


def test_a_second_esc_on_the_way_out_is_not_an_alt_key_at_the_prompt(tmp_path):
    """Esc, Esc, '#': the first Esc leaves teleop, the second reaches the prompt, which must not read
    it with the '#' as Alt-# (a comment line, entered at once) — nor with any other key."""
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    term = Terminal("shell", "--port", "sim://", cols=120, rows=40)
    try:
        assert term.wait_for("aros[p3dx-sh@sim]>", timeout=30), term.text()
        term.type("teleop\r")
        assert term.wait_for("TELEOP [", timeout=15), term.text()
        term.type(ESC + ESC + "#stray")
        assert term.wait_for("]> #stray", timeout=15), term.text()
        term.type("\x15exit\r")  # Ctrl-U
    finally:
        code = term.close()
    assert code == 0
    assert "\n+#\n" not in (tmp_path / "history").read_text()


def test_a_link_lost_in_teleop_is_said_once(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    with ScriptedRobot() as peer:
        term = Terminal("shell", "--port", peer.port, cols=120, rows=40)
        try:
            assert term.wait_for(f"aros[p3dx-sh@{peer.port}]>"), term.text()
            term.type("teleop\r")
            assert term.wait_for("TELEOP [", timeout=15), term.text()
            peer.mute = True  # the robot falls silent: teleop leaves on its own
            assert term.wait_for("aros[disconnected]>", timeout=20), term.text()
            lines = term.text().splitlines()
            said = [line for line in lines if line.startswith(("link lost:", "arosctl:")) and "no SIP" in line]
            assert len(said) == 1, term.text()
            assert any("watchdog stops it" in line for line in lines), term.text()
            term.type("exit\r")
        finally:
            code = term.close()
        assert code == 0


def test_teleop_holds_the_echo_until_the_prompt_after_it_has_read_a_line(monkeypatch):
    """Between teleop and the next prompt the terminal is in cooked mode for a few milliseconds (more
    on a busy machine): a key typed then was echoed by the line discipline, and the prompt drew itself
    over the echo at a column it did not know, so the screen did not show the line being edited. Echo
    is now off from teleop's start until the prompt after it has read a line; the keys are read."""
    import termios

    from arosctl.cli.shell import Shell

    master, slave, _path = open_pty()
    attrs = termios.tcgetattr(slave)
    attrs[3] |= termios.ECHO | termios.ICANON  # a terminal as a shell leaves it: cooked, echoing
    termios.tcsetattr(slave, termios.TCSANOW, attrs)
    seen = {}

    class LiveRobot:
        config = None
        lost = None

        class model:
            max_vel_mm_s, max_rvel_deg_s = 2200, 300

        def send(self, *_args):
            pass

    def fake_teleop(robot, board, controller, **_kw):
        seen["echo in teleop"] = bool(termios.tcgetattr(slave)[3] & termios.ECHO)

    with os.fdopen(slave, "r", closefd=False) as tty:
        monkeypatch.setattr(sys, "stdin", tty)
        monkeypatch.setattr("arosctl.ui.teleop.run_teleop", fake_teleop)
        shell = Shell(types.SimpleNamespace(port="sim://"))
        shell.interactive, shell.robot = True, LiveRobot()
        try:
            assert termios.tcgetattr(slave)[3] & termios.ECHO
            assert shell.teleop([]) == 0
            assert not termios.tcgetattr(slave)[3] & termios.ECHO, "echo is back before the prompt reads keys"
            assert seen["echo in teleop"] is False
            shell.echo_again()  # what the prompt loop does once it has the line
            assert termios.tcgetattr(slave)[3] & termios.ECHO
        finally:
            os.close(master)
            os.close(slave)
