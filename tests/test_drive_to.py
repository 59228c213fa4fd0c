"""`drive --to X,Y[,TH]`: to a point, re-aiming as it goes, round the map's walls when a map is known.

The map case is the one that matters: on triangle.map, from (5000, 4500) facing 90°, the straight
line to the odometry point (2500, 0) runs through the triangle, so only a planned route arrives
without a stall. A goal inside a wall or shut off from the robot is refused before anything moves."""

from __future__ import annotations

import itertools
import json
import math
import subprocess

import pytest

import arosctl
from arosctl.maps import MapFile
from arosctl.route import CELL_MM, NoRoute, plan_route
from conftest import MAPS, arosctl_exe

TRIANGLE = MAPS / "triangle.map"
needs_triangle = pytest.mark.skipif(not TRIANGLE.exists(), reason="../shared/maps/triangle.map is not here")


def _drive(*args: str, port: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), "drive", "--port", port, *args], capture_output=True, text=True,
                          timeout=120)


@needs_triangle
def test_drive_to_goes_round_the_triangle_and_stops_near_the_goal(tmp_path):
    port = f"sim://p3dx?map={TRIANGLE}&start=5000,4500,90"
    r = _drive("--enable", "--to", "2500,0", "--json", port=port)
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert result["stopped_by"] == "done" and not result["stalled"]
    assert math.dist((result["x_mm"], result["y_mm"]), (2500, 0)) < 150
    route = result["route"]
    assert route["planned"] and len(route["waypoints"]) > 2  # not the straight line
    assert route["waypoints"][-1] == {"x_mm": 2500.0, "y_mm": 0.0}
    assert route["map_waypoints"][-1] == {"x_mm": 5000.0, "y_mm": 7000.0}  # the goal on the map
    assert route["length_mm"] > 2500 + 200  # longer than the straight line
    assert route["length_mm"] / 400 < result["time_limit_s"] < 60  # from the route's length, at a moderate speed
    assert "planning on" in r.stderr and "true pose" in r.stderr


@needs_triangle
def test_drive_to_without_a_map_drives_straight_into_the_triangle():
    """The same goal with the map given as an empty one: the straight line, and the stall it meets."""
    port = f"sim://p3dx?map={TRIANGLE}&start=5000,4500,90"
    with arosctl.connect(port) as robot:
        robot.enable_motors()
        from arosctl.runtime.goto import drive_to

        arrival = drive_to(robot._rt, 2500, 0)  # no frame: no map known to the route
    assert not arrival.planned and arrival.motion.stopped_by == "stall"


@needs_triangle
@pytest.mark.parametrize("goal,why", [("1250,-50", "in a wall"), ("0,7000", "close it off")],
                         ids=["goal-in-the-triangle", "outside-the-room"])
def test_an_unreachable_goal_is_refused_before_the_robot_moves(tmp_path, goal, why):
    capture = tmp_path / "c.aroslog"
    port = f"sim://p3dx?map={TRIANGLE}&start=5000,4500,90"
    r = _drive("--enable", "--to", goal, "--capture", str(capture), port=port)
    assert r.returncode == 8, r.stderr
    x, y = goal.split(",")
    assert f"no route to ({x}, {y}) on the map" in r.stderr and why in r.stderr
    assert r.stderr.count("\n") < 8 and "Traceback" not in r.stderr
    sent = [c.packet for c in arosctl.read_capture(capture) if c.direction == "tx"]
    names = [p.name for p in sent]
    assert "ENABLE" not in names and "MOVE" not in names
    assert all(p.arg == 0 for p in sent if p.name in ("VEL", "RVEL"))  # only the close's stop


def test_drive_to_with_no_map_reaches_a_point_and_turns_to_its_heading():
    with arosctl.connect("sim://p3dx?start=0,0,0") as robot:
        robot.enable_motors()
        motion = robot.drive_to(800, 600, heading=-90)
        assert motion.completed
        assert math.dist((motion.pose.x_mm, motion.pose.y_mm), (800, 600)) <= 60
        assert abs(motion.pose.th_deg + 90) < 3


@needs_triangle
def test_the_api_drive_to_plans_on_a_map_given_with_the_odometry_origin(tmp_path):
    """A real robot's case: --map and --start (the pose of the odometry origin on the map)."""
    with arosctl.connect("sim://p3dx?start=-1000,-1000,90") as robot:  # the simulator in its own room, no triangle
        robot.enable_motors()
        with pytest.raises(arosctl.MotionIncomplete, match="no route"):
            robot.drive_to(1250, -50, map=TRIANGLE, start=(5000, 4500, 90))
        assert robot.pose.distance_mm == 0


def test_the_planner_keeps_the_clearance_and_refuses_a_walled_in_goal():
    walls = MapFile(lines=[(0, -1000, 0, 1000), (-3000, -3000, 3000, -3000), (3000, -3000, 3000, 3000),
                           (3000, 3000, -3000, 3000), (-3000, 3000, -3000, -3000)])
    route = plan_route(walls, (-1500, 0), (1500, 0), 300)
    assert len(route.waypoints) > 2 and route.length_mm > 3000
    for (ax, ay), (bx, by) in itertools.pairwise(route.waypoints):
        for k in range(21):  # every point of the route stays clear of the wall at x = 0
            x, y = ax + (bx - ax) * k / 20, ay + (by - ay) * k / 20
            assert math.hypot(x, max(0, abs(y) - 1000)) >= 300 - CELL_MM / math.sqrt(2)  # a cell's slack at most
    boxed = MapFile(lines=[*walls.lines, (1000, -500, 2000, -500), (2000, -500, 2000, 500), (2000, 500, 1000, 500),
                           (1000, 500, 1000, -500)])
    with pytest.raises(NoRoute, match="close it off"):
        plan_route(boxed, (-1500, 0), (1500, 0), 300)


def test_bad_goals_are_usage_errors():
    for goal in ("2500", "a,b", "1,2,3,4", "nan,0"):
        r = _drive("--to", goal, port="sim://")
        assert r.returncode == 2 and "bad goal" in r.stderr, (goal, r.stderr)
    r = _drive("--to", "1,1", "--distance", "5", port="sim://")
    assert r.returncode == 2




def test_the_shell_plans_drive_to_on_its_own_map(tmp_path):
    """A wall the shell's --map has (and the simulator's room has not) refuses a goal inside it."""
    walls = tmp_path / "walls.map"
    walls.write_text("2D-Map\nLINES\n1000 -2000 1000 2000\n")
    r = subprocess.run([*arosctl_exe(), "shell", "--port", "sim://p3dx", "--map", str(walls), "--start", "0,0,0"],
                       input="drive --enable --to 1000,0\n", capture_output=True, text=True, timeout=60)
    assert r.returncode == 8, r.stderr
    assert "no route to (1000, 0) on the map: the goal is in a wall" in r.stderr


@needs_triangle
def test_run_drives_to_a_point_round_the_triangle():
    port = f"sim://p3dx?map={TRIANGLE}&start=5000,4500,90&speed=2"
    r = subprocess.run([*arosctl_exe(), "run", "--port", port, "-"], input="drive --enable --to 2500,0,180 --json\n",
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert result["stopped_by"] == "done" and result["route"]["planned"]
    assert math.dist((result["x_mm"], result["y_mm"]), (2500, 0)) < 150
    assert abs(abs(result["th_deg"]) - 180) < 3


def test_drive_to_is_one_motion_at_a_time():
    import threading

    with arosctl.connect("sim://p3dx?start=-2000,0,0") as robot:
        robot.enable_motors()
        done: list[object] = []
        going = threading.Thread(target=lambda: done.append(robot.drive_to(1500, 0)))
        going.start()
        try:
            for _sip in robot.sips(timeout=10):
                if robot.pose.distance_mm > 100:  # under way
                    break
            with pytest.raises(arosctl.UsageError, match="a motion is already running"):
                robot.drive(200)
        finally:
            going.join(timeout=30)
        assert done and done[0].completed  # the first went on undisturbed
