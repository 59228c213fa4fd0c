"""Where a session's odometry frame lies on a map, and which map: for `drive --to`, the shell, views.

The odometry frame is the frame of `status`'s pose; a map has its own. `MapFrame` holds a map and
the pose of the odometry origin on it (x mm, y mm, heading degrees), and converts points between
the two. Where that pose comes from, first found first:

* `--start X,Y,TH` given with the map: it *is* the odometry origin's pose;
* a simulator's true pose (its SIMSTAT, `LiveRobot.true_pose`) beside odometry of the same moment;
* otherwise the map's RobotHome or Dock, where a robot switched on at home has its origin.

The map is the one given (`--map`), else the one a shell was started with (`remember`), else
the map file the simulator named in its SIM_MAP_CHANGED, when that file is readable here.
"""

from __future__ import annotations

import math
import weakref
from typing import TYPE_CHECKING, NamedTuple

from arosctl.protocol.sim_status import TruePose, odometry_origin

if TYPE_CHECKING:  # maps loads only where a map is used: a one-shot status waits for a true pose here too
    from arosctl.maps import MapFile, MapPose
    from arosctl.protocol.odometry import Pose as OdometryPose
    from arosctl.runtime.robot import LiveRobot

TRUE_POSE_SIPS = 3  # a simulator asked for SIMSTATs sends one before each SIP: this many SIPs are plenty

_REMEMBERED: weakref.WeakKeyDictionary[LiveRobot, tuple[MapFile | None, MapPose | None]] = weakref.WeakKeyDictionary()
_ROUTES: weakref.WeakKeyDictionary[LiveRobot, tuple[tuple[float, float], ...]] = weakref.WeakKeyDictionary()


class MapFrame(NamedTuple):
    walls: MapFile
    origin: MapPose  # the odometry origin's pose on the map: mm, mm, degrees
    source: str  # how the origin was found: "--start", "true pose" or the map's "RobotHome"/"Dock"

    def to_map(self, x: float, y: float) -> tuple[float, float]:
        ox, oy, oth = self.origin
        c, s = math.cos(math.radians(oth)), math.sin(math.radians(oth))
        return ox + c * x - s * y, oy + s * x + c * y

    def to_odometry(self, x: float, y: float) -> tuple[float, float]:
        ox, oy, oth = self.origin
        c, s = math.cos(math.radians(oth)), math.sin(math.radians(oth))
        dx, dy = x - ox, y - oy
        return c * dx + s * dy, -s * dx + c * dy


def remember(robot: LiveRobot, walls: MapFile | None, start: MapPose | None) -> None:
    """The map (and start) a shell was given, for the commands it runs on `robot`."""
    _REMEMBERED[robot] = (walls, start)


def origin_from_start(start: MapPose | None, pose: OdometryPose | None) -> MapPose | None:
    """The odometry origin's pose on a map, from the robot's pose on it now (`start`, the shell's
    --start: where the robot stands at connect) and its odometry pose now."""
    if start is None:
        return None
    if pose is None:
        return start
    o = odometry_origin(TruePose(*start), pose.x_mm, pose.y_mm, pose.th_deg)
    return (o.x_mm, o.y_mm, o.th_deg)


def note_route(robot: LiveRobot, waypoints: tuple[tuple[float, float], ...]) -> None:
    """The route a `drive --to` follows (odometry frame), for the map view to draw."""
    _ROUTES[robot] = waypoints


def last_route(robot: LiveRobot) -> tuple[tuple[float, float], ...]:
    try:
        return _ROUTES.get(robot, ())
    except TypeError:  # something standing in for a robot that cannot be weakly referred to: no route of its own
        return ()


def wait_for_true_pose(robot: LiveRobot) -> TruePose | None:
    """A simulator's true pose, waiting a few SIPs for its first SIMSTAT; None from a real robot
    (or a simulator that sends none)."""
    if not robot.is_simulator or not robot.session.options.true_pose:
        return None
    seen = robot.sip_count
    for _ in range(TRUE_POSE_SIPS):
        if robot.true_pose is not None:
            break
        try:
            robot.wait_for_sip(timeout=2.0, newer_than=seen)
        except TimeoutError:
            break
        seen = robot.sip_count
    return robot.true_pose


def simulator_map(robot: LiveRobot) -> MapFile | None:
    """The map the simulator said it uses (SIM_MAP_CHANGED), when that file can be read here."""
    name = robot.session.simulator.map_file
    if not name:
        return None
    from arosctl.errors import BadFile
    from arosctl.maps import load_map

    try:
        return load_map(name)
    except BadFile:
        return None


def known_map(robot: LiveRobot, walls: MapFile | None = None) -> MapFile | None:
    """The map given, else the shell's, else the simulator's own."""
    if walls is not None:
        return walls
    remembered = _REMEMBERED.get(robot, (None, None))[0]
    return remembered if remembered is not None else simulator_map(robot)


def map_frame(robot: LiveRobot, walls: MapFile | None = None, start: MapPose | None = None) -> MapFrame | None:
    """The map known for this session and where its odometry origin lies on it; None without a map."""
    remembered_walls, remembered_start = _REMEMBERED.get(robot, (None, None))
    if walls is None and start is None:
        walls, start = remembered_walls, remembered_start
    walls = known_map(robot, walls)
    if walls is None:
        return None
    if start is not None:
        return MapFrame(walls, start, "--start")
    true = wait_for_true_pose(robot)
    pose = robot.pose
    if true is not None and pose is not None:
        origin = odometry_origin(true, pose.x_mm, pose.y_mm, pose.th_deg)
        return MapFrame(walls, (origin.x_mm, origin.y_mm, origin.th_deg), "true pose")
    if walls.start is not None:
        return MapFrame(walls, walls.start, "RobotHome" if walls.home is not None else "Dock")
    return MapFrame(walls, (0.0, 0.0, 0.0), "the map's origin")
