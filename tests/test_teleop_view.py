"""What teleop and the dashboard show: the robot's state on every view's header, commanded beside
measured speed, the map's returns and poses labelled, the step sizes, no last frame left behind;
and the man page of the shell, `help` and `?` made from one table."""

from __future__ import annotations

import os
import subprocess

from test_dashboard_fit import WALL_AHEAD
from test_shell import ESC, UP, Terminal
from test_teleop_race import wait_gone

from arosctl.cli.shell_words import PROMPT_KEYS, SHELL_WORD_HELP, usage_of
from arosctl.docgen import _esc
from arosctl.ui.keys import ARROW_LAYOUT, GROUP_SEP, ROS_LAYOUT, STEP_RVEL_DEG_S, STEP_VEL_MM_S, described
from arosctl.ui.teleop import TeleopController, TeleopLimits
from conftest import ROOT, arosctl_exe

BRAILLE = tuple(chr(c) for c in range(0x2801, 0x2900))


def wait_screen(term: Terminal, predicate, timeout: float = 15.0) -> bool:
    """Wait until `predicate(screen text)` holds (woken by each write, as `Terminal.wait_for`)."""
    import time

    end = time.monotonic() + timeout
    with term._lock:
        while not predicate("\n".join(term.screen.display)):
            left = end - time.monotonic()
            if left <= 0:
                return False
            term._lock.wait(left)
        return True


def header_says(state: str):
    return lambda screen: any(line.startswith(state) and "arosctl-sim" in line for line in screen.splitlines())


def test_the_shell_man_page_help_and_question_mark_come_from_one_table():
    page = (ROOT / "man" / "arosctl-shell.1").read_text()
    for ros, layout in ((False, ARROW_LAYOUT), (True, ROS_LAYOUT)):
        shown = TeleopController(lambda *_a: None, TeleopLimits(400, 24), ros=ros).help_line()
        groups = [g for line in shown.splitlines() for g in line.split(GROUP_SEP)]
        assert groups == [f"{key.keys}: {key.does}" for key in layout]  # `?`: every key, nothing else
        for key in layout:
            assert f"\\fB{_esc(key.keys)}\\fR\n{_esc(described(key))}\n" in page, key
    for word, text in SHELL_WORD_HELP.items():
        assert f"\\fB{_esc(usage_of(word))}\\fR\n{_esc(text.split(': ', 1)[1])}\n" in page, word
    assert _esc(PROMPT_KEYS) in page
    r = subprocess.run([*arosctl_exe(), "shell", "--offline"], input="help\n", capture_output=True, text=True,
                       timeout=60, env={"COLUMNS": "200", "PATH": ""})
    said = " ".join(r.stdout.split())
    assert all(usage_of(word) in said for word in SHELL_WORD_HELP if word != "quit"), said


def test_the_step_sizes_are_in_the_help_the_readme_and_the_man_page():
    steps = (f"±{STEP_VEL_MM_S} mm/s", f"±{STEP_RVEL_DEG_S}°/s")
    shown = TeleopController(lambda *_a: None, TeleopLimits(400, 24)).help_line()
    readme = (ROOT / "README.md").read_text()
    groff = subprocess.run(["groff", "-man", "-Tutf8", "-ww", str(ROOT / "man" / "arosctl-shell.1")],
                           capture_output=True, text=True).stdout
    for step in steps:
        assert step in shown and step in readme, step
        assert step in groff.replace("\u2010", "-"), step


def test_teleop_against_a_wall_shows_the_stall_on_every_view_and_leaves_no_frame(tmp_path):
    room = tmp_path / "wall.map"
    room.write_text(WALL_AHEAD)
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    term = Terminal("shell", "--latched", "--port", f"sim://p3dx-sh?map={room}&start=400,0,0", cols=120, rows=40)
    try:
        assert term.wait_for("@sim]>", timeout=30), term.text()
        term.type("teleop\r")
        assert term.wait_for("TELEOP [", timeout=15), term.text()
        assert term.wait_for("MOTORS OFF  ", timeout=15), term.text()  # the header says it, before any key
        term.type("e")
        assert wait_gone(term, "MOTORS OFF", timeout=15), term.text()
        for _ in range(4):
            term.type(UP)
        assert term.wait_for("STALL L/R", timeout=30), term.report()
        assert term.wait_for("vel +200 mm/s (robot +0)", timeout=15), term.text()  # asked for, and made
        for key in "1234567890":
            term.type(key)
            assert wait_screen(term, header_says("STALL L/R  ")), (key, term.text())
        term.type("2")
        assert term.wait_for("odometry ", timeout=15), term.text()
        term.type("9")  # the map last: a screenful of braille
        assert term.wait_for("map pose (", timeout=15) and term.wait_for(" returns", timeout=15), term.text()
        term.type(ESC)
        assert term.wait_for("left teleop", timeout=15), term.text()
        term.type("view position\r")  # the panel under the prompt: no map either
        assert wait_screen(term, lambda screen: "odometry " in screen and "view position" in screen), term.text()
        screen = term.text()
        assert "TELEOP [" not in screen and not any(c in screen for c in BRAILLE), screen
        term.type("exit\r")
    finally:
        code = term.close()
    assert code == 0


def test_the_state_words_name_every_alarm_in_its_colour():
    from arosctl.protocol.models import get_model
    from arosctl.runtime.connect import ConnectSettings, start_robot
    from arosctl.ui.robot_state import ALARM, OK, WARN, state_words

    with start_robot(ConnectSettings(port="sim://"), lambda _m: None) as robot:
        sip = robot.wait_for_sip(timeout=5)
    model = get_model("p3dx-sh")
    assert state_words(sip, model) == [("MOTORS OFF", WARN)]
    assert state_words(sip._replace(motors_enabled=True), model) == [("motors on", OK)]
    worst = sip._replace(estop=True, left_stall=True, right_stall=True, front_bumper_bits=0b101, rear_bumper_bits=2)
    assert state_words(worst, model) == [("E-STOP", ALARM), ("MOTORS OFF", WARN), ("STALL L/R", ALARM),
                                         ("BUMPER front1 front3 rear2", ALARM)]
