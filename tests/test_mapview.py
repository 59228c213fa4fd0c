"""The map view: braille canvas, world coordinates of sonar returns, teleop keys, and the real
shell in a pty drawing the wall a simulated robot drives along."""

from __future__ import annotations

import math
import os
import re
import threading
import time

import pytest
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput
from test_shell import Terminal

from arosctl import maps
from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.robot import LiveRobot
from arosctl.sim.world import load_map, parse_map
from arosctl.ui.braille import Canvas
from arosctl.ui.dashboard import VIEWS, Dashboard
from arosctl.ui.mapview import Frame, MapView, for_session, parse_span, scale_bar
from arosctl.ui.render_ansi import render_ansi
from arosctl.ui.teleop import DIGIT_VIEWS, VIEW_KEYS, TeleopController, TeleopLimits, run_teleop
from conftest import MAPS
from peers import ScriptedRobot

# A corridor: a wall 1 m below the robot's start, the other wall 3 m above it (out of sonar reach
# on the way up, so nothing should be drawn above the robot).
CORRIDOR = """2D-Map
Cairn: RobotHome 0 0 0 "" ICON "Home"
LINES
-3000 -1000 8000 -1000
-3000 3000 8000 3000
-3000 -1000 -3000 3000
8000 -1000 8000 3000
"""


def test_braille_cells_hold_two_by_four_dots():
    c = Canvas(2, 1)
    c.dot(0, 0, 1)
    assert c.cell_char(0, 0) == "\u2801"
    c.dot(1, 3, 2)
    assert c.cell_char(0, 0) == "\u2881" and c.cell_layer(0, 0) == 2
    c.line(2, 0, 3, 3, 1)  # the second cell, diagonal
    assert c.cell_char(1, 0) != " " and c.runs(0)[0] == ("\u2881", 2)
    c.dot(99, 99, 1)  # off the canvas: ignored


def test_the_frame_puts_the_first_odometry_pose_on_the_start_pose():
    f = Frame((1000.0, 2000.0, 90.0))
    x, y, th = f.pose(0.0, 0.0, 0.0)
    assert (round(x), round(y), round(math.degrees(th))) == (1000, 2000, 90)
    x, y, th = f.pose(500.0, 0.0, 0.0)  # half a metre forward is now half a metre north
    assert (round(x), round(y)) == (1000, 2500)
    assert Frame(None).pose(5.0, 6.0, 30.0)[:2] == (5.0, 6.0)


def test_spans_and_scale_bars():
    assert parse_span("5m") == 5 and parse_span("500mm") == 0.5 and parse_span("20") == 20
    for bad in ("", "m", "-3m", "far"):
        with pytest.raises(ValueError):
            parse_span(bad)
    length, cells = scale_bar(100.0)  # 10 cm per cell: 1 m is 10 cells
    assert (length, cells) == (1, 10)


@pytest.fixture
def corridor_robot():
    world = parse_map(CORRIDOR.splitlines())
    with ScriptedRobot(world=world) as peer:
        robot = LiveRobot(open_link(parse_port(peer.port)), SessionOptions())
        robot.connect(timeout=3)
        try:
            yield robot
        finally:
            robot.close()


def test_sonar_returns_land_on_the_wall_in_world_coordinates(corridor_robot):
    robot = corridor_robot
    view = MapView(robot)
    try:
        robot.enable_motors()
        robot.send("MOVE", 600)
        robot.wait_for_sip(lambda s: s.x_mm > 550 and not s.moving, timeout=10)
        below = [(x, y) for x, y, _t in view.sonar if y < 0]
        side = [y for x, y in below if abs(x - 600) < 400]
        assert len(side) >= 5
        # The side sonars face the wall square on: their returns are on it (±noise); slanted ones
        # read the nearest point of their cone and land short of it, never beyond.
        assert min(side) == pytest.approx(-1000, abs=30)
        assert all(y > -1040 for _x, y in below)
        assert not [y for x, y, _t in view.sonar if 0 < y < 1000 and x > -2500]  # the wall above is 3 m off
        assert view.path[0] == pytest.approx((0.0, 0.0), abs=1) and view.path[-1][0] > 550
    finally:
        view.close()


def test_a_simulated_laser_scan_is_drawn_on_the_walls(corridor_robot):
    robot = corridor_robot
    view = MapView(robot)
    try:
        robot.wait_for_sip(timeout=2)
        robot.send("SIM_LRF_ENABLE", 2)
        robot.wait_for_scan(timeout=5)
        robot.wait_for_scan(timeout=5)
        assert len(view.scan) > 100
        # Every return is on a wall of the corridor (y = -1000 or 3000, or its far ends).
        for x, y in view.scan:
            assert min(abs(y + 1000), abs(y - 3000), abs(x - 8000), abs(x + 3000)) < 60, (x, y)
        text = view.render(80, 20)
        assert any(span.style == "bright_red" for span in text.spans)
    finally:
        view.close()


@pytest.mark.parametrize("start", ["1000,500,90", "outside", "random"])
def test_the_shells_map_view_takes_any_sim_url_the_simulator_takes(start):
    """`arosctl shell --port 'sim://p3dx?start=outside'` ended at once with `bad start pose
    'outside'`: the view read the URL with a parser of its own, which knew only X,Y,TH."""
    from arosctl.runtime.connect import ConnectSettings, start_robot

    with start_robot(ConnectSettings(port=f"sim://p3dx?start={start}&seed=4"), lambda _m: None) as robot:
        robot.wait_for_sip(timeout=2)
        view = for_session(robot)
        try:
            assert view.walls is not None and view.walls.lines  # the simulator's built-in room
            if start == "1000,500,90":
                assert view.frame.pose(0.0, 0.0, 0.0)[:2] == (1000.0, 500.0)
        finally:
            view.close()


def test_a_scan_is_drawn_from_the_models_laser_mount():
    """A P3-AT's laser sits 125 mm ahead of its centre: the shell's map view (`for_session`) puts
    the return straight ahead on the end wall, not 125 mm short of it."""
    world = parse_map(CORRIDOR.splitlines())
    with ScriptedRobot(world=world, model="p3at-sh") as peer:
        robot = LiveRobot(open_link(parse_port(peer.port)), SessionOptions())
        robot.connect(timeout=3)
        view = for_session(robot, walls=maps.parse_map(CORRIDOR.splitlines(), "corridor"))
        try:
            assert view.laser_mount == (125.0, 0.0, 0.0)
            robot.wait_for_sip(timeout=2)
            robot.send("SIM_LRF_ENABLE", 2)
            robot.wait_for_scan(timeout=5)
            robot.wait_for_scan(timeout=5)
            ahead = [(x, y) for x, y in view.scan if abs(y) < 30]
            assert ahead and all(x == pytest.approx(8000, abs=25) for x, _y in ahead), ahead
        finally:
            view.close()
            robot.close()


def test_the_map_fits_small_and_large_terminals(corridor_robot):
    robot = corridor_robot
    view = MapView(robot, walls=None)
    board = Dashboard(robot)
    board.map, board.view = view, "map"
    try:
        robot.wait_for_sip(timeout=2)
        robot.wait_for_sip(timeout=2)
        for cols, rows in ((60, 15), (120, 40), (80, 24)):
            lines = render_ansi(board.render(cols, rows), cols, color=False).splitlines()
            assert len(lines) <= rows - 1 and all(len(line) <= cols for line in lines), (cols, rows)
            assert any(line.startswith("map 8 m across") for line in lines)
            assert any(ch in "\u2800\u28ff" or 0x2800 < ord(ch) <= 0x28FF for line in lines for ch in line)
        tiny = view.render(30, 1).plain
        assert tiny.startswith("map") and "\n" not in tiny
    finally:
        board.close()
        view.close()


def test_teleop_opens_on_the_map_m_shows_it_and_plus_minus_zoom(corridor_robot):
    robot = corridor_robot
    board = Dashboard(robot)
    board.map = MapView(robot)
    views = []
    zoomed = threading.Event()
    original = board.map.zoom

    def zoom(steps):
        original(steps)
        views.append((steps, board.view))
        zoomed.set()

    board.map.zoom = zoom
    controller = TeleopController(robot.send, TeleopLimits(500, 60), latched=True)
    with create_pipe_input() as inp:
        def typist():
            inp.send_text("+")
            assert zoomed.wait(10)
            inp.send_text("a")
            inp.send_text("-")
            inp.send_text("m")
            inp.send_text("-")
            inp.send_text("\x1b")

        t = threading.Thread(target=typist, name="arosctl-test-typist")
        t.start()
        run_teleop(robot, board, controller, input=inp, output=DummyOutput())
        t.join(timeout=5)
    board.close()
    board.map.close()
    assert views == [(1, "map"), (-1, "all"), (-1, "map")]  # sonar present: teleop opened on the map
    assert board.map.span_m == pytest.approx(8.0 * 1.5)
    assert board.view == "map"  # chosen with m in teleop: kept after it


@pytest.mark.parametrize(("keys", "ros"), [("0", False), ("l", False), ("0", True)], ids=["0", "l", "ros-0"])
def test_teleop_shows_the_laser_on_0_and_on_l_in_the_arrow_layout(corridor_robot, keys, ros):
    """Every dashboard view has a teleop key: the laser's is 0, and l as in the vendor's demo (in
    the ROS layout l turns, so there only 0)."""
    robot = corridor_robot
    board = Dashboard(robot)
    controller = TeleopController(robot.send, TeleopLimits(500, 60), latched=True, ros=ros)
    with create_pipe_input() as inp:
        inp.send_text(keys + "\x1b")
        run_teleop(robot, board, controller, input=inp, output=DummyOutput())
    board.close()
    assert board.view == "laser"
    assert all(v in VIEWS for v in (*DIGIT_VIEWS.values(), *VIEW_KEYS.values()))
    assert set(VIEWS) <= set(DIGIT_VIEWS.values())  # each view has a key in either layout


# ---- the real shell in a pty ------------------------------------------------------------------

POSE = re.compile(r"map (?P<span>[0-9.]+) m across.*\((?P<x>-?[0-9.]+), (?P<y>-?[0-9.]+)\) m")
SONAR_FG = ("brown", "brightbrown")


class MapTerminal(Terminal):
    def wait_until(self, predicate, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        with self._lock:
            while not predicate("\n".join(self.screen.display)):
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._lock.wait(left)
            return True


class MapScreen:
    """The map part of a pty screen: where the robot is and which cells hold what."""

    def __init__(self, term: Terminal) -> None:
        with term._lock:
            self.cells = [[term.screen.buffer[y][x] for x in range(term.screen.columns)]
                          for y in range(term.screen.lines)]
            display = list(term.screen.display)
        self.title = next(i for i, line in enumerate(display) if POSE.search(line))
        m = POSE.search(display[self.title])
        self.span_mm = float(m["span"]) * 1000
        self.x_mm, self.y_mm = float(m["x"]) * 1000, float(m["y"]) * 1000
        columns = term.screen.columns - 1
        self.mm_per_row = 4 * self.span_mm / (2 * columns)
        self.mm_per_col = 2 * self.span_mm / (2 * columns)
        robot = [(y, x) for y, row in enumerate(self.cells) for x, c in enumerate(row)
                 if y > self.title and c.fg == "brightcyan" and _braille(c.data)]
        assert robot, "the robot is not drawn"
        self.row = (min(y for y, _ in robot) + max(y for y, _ in robot)) / 2
        self.col = columns / 2

    def row_of(self, y_mm: float) -> int:
        return round(self.row + (self.y_mm - y_mm) / self.mm_per_row)

    def count(self, rows: range, fg: tuple[str, ...]) -> int:
        return sum(1 for y in rows if self.title < y < len(self.cells)
                   for c in self.cells[y] if c.fg in fg and _braille(c.data))


def _braille(ch: str) -> bool:
    return 0x2800 < ord(ch[:1] or " ") <= 0x28FF


def drive_in_shell(term: MapTerminal, span: str, distance: int, x_done_mm: float) -> None:
    assert term.wait_for("aros["), term.text()
    term.type(f"view map {span}\r")
    assert term.wait_for(f"map {span.rstrip('m')} m across"), term.text()
    term.type(f"drive --enable --distance {distance}\r")

    def arrived(text: str) -> bool:
        m = POSE.search(text)
        return bool(m) and float(m["x"]) * 1000 >= x_done_mm
    assert term.wait_until(arrived, timeout=30), term.text()


def eventually(term: MapTerminal, failures) -> None:
    """Wait for a whole frame that passes (the screen is redrawn at 10 Hz; a snapshot may be mid-frame)."""
    last: list[str] = []

    def ok(_text: str) -> bool:
        try:
            last[:] = failures(MapScreen(term))
        except (StopIteration, AssertionError) as exc:
            last[:] = [f"no map on screen ({exc})"]
        return not last
    assert term.wait_until(ok, timeout=15), "\n".join([*last, term.text()])


def test_pty_view_map_draws_the_simulators_walls_and_the_sonar_on_them(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    corridor = tmp_path / "corridor.map"
    corridor.write_text(CORRIDOR)
    # Under the prompt the map has about half the rows: 64 leave it the wall 1 m below the robot.
    term = MapTerminal("shell", "--port", f"sim://?map={corridor}", "--latched", cols=100, rows=64)

    def failures(screen: MapScreen) -> list[str]:
        wall = screen.row_of(-1000)
        out = []
        if (n := screen.count(range(wall - 1, wall + 2), ("brightblack",))) < 80:
            out.append(f"the wall, dim, across the view: {n} cells")
        if (n := screen.count(range(wall - 3, wall + 2), SONAR_FG)) < 8:
            out.append(f"sonar returns on the wall: {n} cells")
        if n := screen.count(range(screen.row_of(1300), screen.row_of(300)), SONAR_FG):
            out.append(f"sonar returns in free space above the robot: {n} cells")
        if (n := screen.count(range(round(screen.row) - 1, round(screen.row) + 2), ("green",))) < 5:
            out.append(f"the path behind the robot: {n} cells")
        return out

    try:
        drive_in_shell(term, "5m", 1000, 950)
        eventually(term, failures)
        term.type("exit\r")
    finally:
        code = term.close()
    assert code == 0


def test_pty_view_map_along_a_wall_of_office_map(tmp_path):
    office = MAPS / "office.map"
    if not office.is_file():
        pytest.skip("../shared/maps/office.map is not beside this checkout (third-party maps are not committed)")
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    world = load_map(office)

    def failures(screen: MapScreen) -> list[str]:
        # Home is (1000, 1498) facing east; the wall y = 675 runs under the robot to x = 2050.
        wall = screen.row_of(675)
        mirror = range(screen.row_of(2321) - 1, screen.row_of(2321) + 4)
        on_wall = screen.count(range(wall - 3, wall + 2), SONAR_FG)
        out = []
        if on_wall < 8 or on_wall < 2 * screen.count(mirror, SONAR_FG):
            out.append(f"sonar returns on the wall: {on_wall}, as far above the robot: "
                       f"{screen.count(mirror, SONAR_FG)}")
        if (n := screen.count(range(wall - 1, wall + 2), ("brightblack",))) < 20:
            out.append(f"the map's wall (--map): {n} cells")
        return out

    with ScriptedRobot(world=world, start=world.home) as peer:  # over TCP, the map given with --map
        # (64 rows: under the prompt the map has about half of them)
        term = MapTerminal("shell", "--port", peer.port, "--latched", "--map", str(office), cols=100, rows=64)
        try:
            drive_in_shell(term, "5m", 700, 1650)
            eventually(term, failures)
            term.type("exit\r")
        finally:
            code = term.close()
    assert code == 0


def test_view_map_spans_and_a_bad_map_file_from_the_command_line(tmp_path):
    import subprocess

    from conftest import arosctl_exe

    r = subprocess.run([*arosctl_exe(), "shell", "--port", "sim://"], input="view map 5m\nview map\n",
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([*arosctl_exe(), "shell", "--port", "sim://"], input="view map far\n", capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "bad map span 'far'" in r.stderr
    r = subprocess.run([*arosctl_exe(), "shell", "--port", "sim://", "--map", str(tmp_path / "none.map")],
                       input="", capture_output=True, text=True, timeout=60)
    assert r.returncode == 7 and "cannot read map" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([*arosctl_exe(), "shell", "--port", "sim://", "--start", "north"], input="",
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "bad start pose" in r.stderr
