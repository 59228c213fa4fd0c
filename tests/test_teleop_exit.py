"""Leaving teleop: a link that dies under a key, a second Esc on the way out, a loss said once."""

from __future__ import annotations

import os
import threading

import pytest
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput
from test_shell import ESC, UP, Terminal

from arosctl.links.base import LinkClosed
from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.robot import Robot
from arosctl.ui.dashboard import Dashboard
from arosctl.ui.teleop import Limits, TeleopController, run_teleop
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
        robot = Robot(link, SessionOptions())
        robot.connect(timeout=3)
        board = Dashboard(robot)
        controller = TeleopController(robot.send, Limits(500, 60), deadman_s=0.3)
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
