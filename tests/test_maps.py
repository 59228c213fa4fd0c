"""Map files read into plain data (`arosctl.maps`), shared by the simulator, the map view and plots."""

from __future__ import annotations

import math

import pytest

from arosctl.errors import BadArgument, BadFile
from arosctl.maps import Frame, Placed, parse_map, parse_pose

MAP = """2D-Map
LineMinPos: 0 0
Cairn: Dock -2822 -2937 -91.9 "" ICON "Dock"
Cairn: RobotHome 1000 1498 45 "" ICON "Home"
Cairn: RobotHome 7 7 7 "" ICON "second home, ignored"
MapInfo: Whatever
LINES
0 0 4000 0
DATA
100 200
"""


def test_a_map_file_reads_into_lines_points_and_cairns():
    m = parse_map(MAP.splitlines(), "t.map")
    assert m.lines == [(0.0, 0.0, 4000.0, 0.0)] and m.points == [(100.0, 200.0)]
    assert m.home == (1000.0, 1498.0, 45.0) and m.dock == (-2822.0, -2937.0, -91.9)
    assert m.start == m.home
    assert m.bounds == (0.0, 0.0, 4000.0, 200.0)


def test_the_dock_is_the_start_when_there_is_no_robot_home():
    m = parse_map([ln for ln in MAP.splitlines() if "RobotHome" not in ln])
    assert m.home is None and m.start == (-2822.0, -2937.0, -91.9)


def test_bad_map_lines_name_the_line():
    with pytest.raises(BadFile, match="line 8"):
        parse_map(MAP.replace("0 0 4000 0", "0 0 x 0").splitlines(), "t.map")
    with pytest.raises(BadFile, match="not a map file"):
        parse_map(["LINES"])


def test_start_poses_from_the_command_line():
    assert parse_pose(" 1,2,90 ") == (1.0, 2.0, 90.0)
    assert parse_pose("1000;500;-45") == (1000.0, 500.0, -45.0)
    assert parse_pose(None) is None and parse_pose("") is None
    for bad in ("1,2,3,4", "1000,500", "nan,0,0", "0,inf,0", "0,0,-inf"):  # X,Y,TH as `sim --start` takes them
        with pytest.raises(BadArgument, match="three numbers"):
            parse_pose(bad)
    with pytest.raises(BadArgument):
        parse_pose("north")


def test_a_point_in_a_robots_frame_is_placed_in_the_world():
    facing_north = Placed(1000.0, 500.0, math.pi / 2)
    ahead, left = facing_north.to_world(100.0, 0.0), facing_north.to_world(0.0, 100.0)
    assert ahead == pytest.approx((1000.0, 600.0)) and left == pytest.approx((900.0, 500.0))
    placed = Frame((0.0, 0.0, 90.0)).pose(0.0, 0.0, 0.0)  # the frame gives a placed pose, heading in radians
    assert isinstance(placed, Placed) and placed.to_world(100.0, 0.0) == pytest.approx((0.0, 100.0))
