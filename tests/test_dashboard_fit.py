"""The dashboard fits its screen: under the prompt it leaves the last command's output in view, its
header never wraps, and each view shows what its name says (flags, bumpers, the laser's absence)."""

from __future__ import annotations

import os
import subprocess

import pytest
from test_shell import ESC, Terminal

from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.robot import LiveRobot
from arosctl.sim.world import parse_map
from arosctl.ui.dashboard import Dashboard, prompt_rows
from arosctl.ui.render_ansi import render_ansi
from arosctl.ui.teleop import TeleopController, TeleopLimits
from conftest import arosctl_exe
from peers import ScriptedRobot

PROMPT = "aros[p3dx@sim]>"
WALL_AHEAD = """2D-Map
LINES
1000 -2000 1000 2000
-3000 -2000 1000 -2000
-3000 2000 1000 2000
-3000 -2000 -3000 2000
"""


class FitTerminal(Terminal):
    def wait_until(self, predicate, timeout: float = 10.0) -> bool:
        import time

        end = time.monotonic() + timeout
        with self._lock:
            while not predicate(list(self.screen.display)):
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._lock.wait(left)
            return True


def output_then_prompt(needles: tuple[str, ...], typed: str):
    """A screen with each of `needles` on it, then below them the prompt holding `typed`, then the map."""
    def ok(lines: list[str]) -> bool:
        found = [next((i for i, line in enumerate(lines) if needle in line), None) for needle in needles]
        prompt = next((i for i, line in enumerate(lines) if line.rstrip() == f"{PROMPT} {typed}"), None)
        title = next((i for i, line in enumerate(lines) if line.startswith("map 8 m across")), None)
        return None not in found and prompt is not None and title is not None \
            and max(f for f in found if f is not None) < prompt < title
    return ok


@pytest.mark.parametrize(("cols", "rows", "key"), [(120, 40, "9"), (80, 24, "m")], ids=["120x40-9", "80x24-m"])
def test_pty_in_the_map_view_a_commands_output_stays_on_the_screen(tmp_path, cols, rows, key):
    """The prompt's dashboard took the whole height in the map view (the map fills what it is given):
    drawn under the prompt, it scrolled the output of the command just run off the screen. Typing
    a character at the next prompt makes sure that prompt, dashboard and all, has been drawn."""
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    term = FitTerminal("shell", "--port", "sim://p3dx", cols=cols, rows=rows)
    try:
        assert term.wait_for(PROMPT, timeout=30), term.text()
        term.type("view map\r")
        assert term.wait_for("map 8 m across"), term.text()
        term.type("help\r")
        assert term.wait_for("keys:"), term.text()
        # Typed before the next prompt reads keys, the terminal itself would echo the x where the
        # cursor is (as under any shell): the test types it to the prompt.
        assert term.wait_for_raw_mode(), term.text()
        term.type("x")
        assert term.wait_until(output_then_prompt(("shell words:", "keys:"), "x")), term.text()
        header = next(line for line in term.screen.display if "SIP" in line and "Hz" in line)
        assert "link ok" in header, term.text()  # one line, not wrapped
        term.type("\x7f")  # the x rubbed out again
        term.type("teleop\r")
        assert term.wait_for("TELEOP"), term.text()
        term.type(key)  # the map, chosen in teleop: the prompt keeps it
        assert term.wait_for("map 8 m across"), term.text()
        term.type(ESC)
        assert term.wait_for("left teleop"), term.text()
        term.type("y")
        assert term.wait_until(output_then_prompt(("left teleop",), "y")), term.text()
        term.type("\x7fexit\r")
    finally:
        code = term.close()
    assert code == 0


def test_the_prompt_leaves_about_half_the_screen_to_the_output():
    assert prompt_rows(40) == 20 and prompt_rows(24) == 12 and prompt_rows(8) == 8 and prompt_rows(5) == 5


@pytest.fixture
def sim_robot(request):
    """A robot on the project's simulated firmware; `request.param`: (model, world text or None)."""
    model, world = getattr(request, "param", ("p3dx-sh", None))
    with ScriptedRobot(model=model, world=parse_map(world.splitlines()) if world else None) as peer:
        robot = LiveRobot(open_link(parse_port(peer.port)), SessionOptions())
        robot.connect(timeout=3)
        robot.wait_for_sip(timeout=3)
        board = Dashboard(robot)
        try:
            yield robot, board, peer
        finally:
            board.close()
            robot.close()


def lines_of(board: Dashboard, width: int, height: int | None = None) -> list[str]:
    return render_ansi(board.render(width, height), width, color=False).splitlines()


def test_the_header_fits_80_and_120_columns(sim_robot):
    robot, board, _peer = sim_robot
    robot.wait_for_sip(timeout=3)
    for width in (80, 100, 120):
        head = lines_of(board, width, 24)[0]
        assert len(head) <= width and head.endswith("link ok"), (width, head)
        # The robot's state first (its motors are off: nobody turned them on), then the link.
        assert head.startswith("MOTORS OFF  arosctl-sim") and robot.link.description in head and " Hz" in head, \
            (width, head)
    assert "checksum errors 0  junk 0 B" in lines_of(board, 120)[0]  # where there is room: all of it
    for width in (40, 30):  # narrower than any terminal this is for: cut, never wrapped
        assert len(lines_of(board, width, 24)[0]) <= width


def test_a_long_map_url_in_the_header_is_elided_not_wrapped(tmp_path):
    from arosctl.runtime.connect import ConnectSettings, start_robot

    deep = tmp_path / ("maps-of-the-building-" * 4) / "second-floor-east-wing"
    deep.mkdir(parents=True)
    room = deep / "corridor.map"
    room.write_text(WALL_AHEAD)
    port = f"sim://p3dx?map={room}&start=0,0,0"
    with start_robot(ConnectSettings(port=port), lambda _m: None) as robot:
        robot.wait_for_sip(timeout=3)
        board = Dashboard(robot)
        try:
            assert len(robot.link.description) > 120
            for width in (80, 120):
                lines = lines_of(board, width, 24)
                head = lines[0]
                assert len(head) <= width and head.endswith("link ok"), (width, head)
                assert "sim://p3dx?map=" in head and "…" in head, head  # the port's start, its middle left out
                assert not lines[1].strip().startswith(("corridor", "…")), lines[:2]  # no wrapped tail
        finally:
            board.close()


def test_a_lost_link_stays_in_the_header_at_80_columns(sim_robot):
    robot, board, peer = sim_robot
    peer.mute = True
    assert robot.wait_closed_or_lost(timeout=15)
    head = lines_of(board, 80, 24)[0]
    assert len(head) <= 80 and "LINK LOST" in head, head


@pytest.mark.parametrize("sim_robot", [("amigo", None)], indirect=True)
def test_the_laser_view_on_a_model_without_a_laser_says_so(sim_robot):
    """The simulator only logs SIM_LRF_ENABLE for a model with no laser in its parameter file: the
    view must not go on saying that the command would start one."""
    robot, board, _peer = sim_robot
    board.view = "laser"
    robot.send("SIM_LRF_ENABLE", 2)
    seen = robot.sip_count
    robot.wait_for_sip(timeout=3, newer_than=seen + 2)
    text = "\n".join(lines_of(board, 100, 24))
    assert "(no laser: the amigo has none in its parameter file)" in text, text
    assert "SIM_LRF_ENABLE" not in text


def test_the_laser_view_gives_the_start_hint_only_where_it_would_work(sim_robot):
    _robot, board, _peer = sim_robot
    board.view = "laser"
    assert "a simulator's laser starts with 'send SIM_LRF_ENABLE 2'" in "\n".join(lines_of(board, 100, 24))


def test_the_laser_view_on_a_real_robot_names_no_simulator_command():
    robot = ScriptedRobot(name="Pioneer")  # not named as a simulator in its SYNC2 reply
    real_config = robot.firmware.config
    robot.firmware.config = lambda: real_config()._replace(serial="X1")  # nor one by its serial
    with robot as peer:
        r = LiveRobot(open_link(parse_port(peer.port)), SessionOptions())
        r.connect(timeout=3)
        board = Dashboard(r)
        try:
            board.view = "laser"
            text = "\n".join(lines_of(board, 100, 24))
            assert "SIM_LRF_ENABLE" not in text and "a real robot's laser is on a port of its own" in text, text
        finally:
            board.close()
            r.close()


def test_status_laser_on_a_model_without_a_laser_says_so_at_once():
    """It waited three seconds for a scan and then blamed the link (exit 5)."""
    with ScriptedRobot(model="amigo") as peer:
        r = subprocess.run([*arosctl_exe(), "status", "--port", peer.port, "--laser"], capture_output=True, text=True,
                           timeout=30)
    assert r.returncode == 2 and "the amigo has no laser (none in its parameter file)" in r.stderr, r.stderr
    assert r.stdout == ""
    assert not any(p.type in (35, 230) for p in peer.received), "no laser command was sent"


@pytest.mark.parametrize("sim_robot", [("peoplebot-sh", WALL_AHEAD)], indirect=True)
def test_the_bumpers_and_flags_views_show_different_things(sim_robot):
    """Both showed the all view's one line of flags. The bumpers view shows the model's segments
    (a PeopleBot has five front and five rear) and which are pressed; the flags view the FLAGS word
    bit by bit and the wheels' stall bits."""
    robot, board, _peer = sim_robot
    board.view = "bumpers"
    idle = "\n".join(lines_of(board, 100, 40))
    assert "front   1 2 3 4 5   -" in idle and "rear    1 2 3 4 5   -" in idle, idle
    robot.enable_motors()
    robot.send("VEL", 300)  # into the wall 1 m ahead, and on pushing
    robot.wait_for_sip(lambda s: s.front_bumper_bits and s.left_stall, timeout=15)
    robot.wait_for_sip(timeout=3)  # the board has it too
    bumped = "\n".join(lines_of(board, 100, 40))
    assert "front   1 2 3 4 5   1 2 3 4 5" in bumped and "rear    1 2 3 4 5   -" in bumped, bumped
    assert "LEFT STALL" in bumped and "RIGHT STALL" in bumped, bumped
    board.view = "flags"
    flags = "\n".join(lines_of(board, 100, 40))
    robot.send("VEL", 0)
    assert "FLAGS 0x001F" in flags, flags  # motors on, the four sonar arrays
    for name, state in (("motors (bit 0)", "ON"), ("sonar arrays (1-4)", "1 2 3 4"), ("e-stop pressed (5)", "no"),
                        ("left wheel stall", "STALL"), ("right wheel stall", "STALL"), ("joystick button (9)", "no")):
        assert any(name in line and line.split(name)[1].split()[0] == state.split()[0] for line in flags.splitlines()), \
            (name, flags)
    assert "segments" not in flags and "FLAGS" not in bumped
    for width in (60, 80, 120):  # the grid narrows with the terminal
        assert all(len(line) <= width for line in lines_of(board, width, 40))


def test_the_bumpers_view_of_a_model_without_bumpers_says_so(sim_robot):
    _robot, board, _peer = sim_robot
    board.view = "bumpers"
    text = "\n".join(lines_of(board, 100, 24))
    assert "(no bumpers: the p3dx-sh has none in its parameter file)" in text, text


def test_a_view_taller_than_its_rows_is_cut_and_says_so():
    """The sonar table of a 32-transducer robot at 80 columns takes 17 lines: under the prompt of
    an 80x24 terminal the board has 10."""
    with ScriptedRobot(model="peoplebot-sh") as peer:
        robot = LiveRobot(open_link(parse_port(peer.port)), SessionOptions())
        robot.connect(timeout=3)
        board = Dashboard(robot)
        try:
            robot.wait_for_sip(timeout=3)
            board.view = "sonar"
            assert len(lines_of(board, 80)) > 12
            lines = lines_of(board, 80, prompt_rows(24))
            assert len(lines) == prompt_rows(24) - 2 and lines[-1].startswith("… 9 more lines"), lines
        finally:
            board.close()
            robot.close()


def test_the_teleop_help_fits_80_columns():
    for ros in (False, True):
        controller = TeleopController(lambda *_a: None, TeleopLimits(400, 24), ros=ros)
        lines = controller.help_line().splitlines()
        assert len(lines) >= 2 and all(len(line) <= 80 for line in lines), lines
        assert "Esc: leave" in lines[-1] and "Space: E-STOP" in "\n".join(lines)
