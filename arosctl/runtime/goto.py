"""Go to a point: `drive --to X,Y[,TH]`, the shell's and `run`'s, and `LiveRobot.drive_to` of the API.

The goal is in the odometry frame (that of `status`'s pose). With a map known (`placement`),
the route is planned around its walls (`arosctl.route`) with the robot's radius plus a margin,
and refused before anything moves when there is none (`NoRoute`, exit 8); without a map the
route is the straight line. The robot then follows the route's waypoints by velocity
set-points renewed with every SIP, re-aiming as it goes (as ARIA's ArActionGoto does, rather
than one MOVE): it turns on the spot toward a waypoint far off its heading, otherwise drives
while steering, slowing so that it can stop at the goal; it stops within `ARRIVED_MM` of the
goal, then turns to TH when one is given. A stall, or a front bumper, stops it as every motion
(`stopped_by`); so does the time limit, by default from the route's length.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

from arosctl.errors import BadArgument
from arosctl.protocol.odometry import Pose
from arosctl.runtime.motion import (
    Goal,
    Motion,
    StopReason,
    bumper_names,
    check_seconds,
    only_motion,
    perform,
    stopping,
)
from arosctl.runtime.readiness import ready_sip, refuse_unless_opened, refuse_unless_ready

if TYPE_CHECKING:
    from arosctl.protocol.sip import Sip
    from arosctl.route import Route
    from arosctl.runtime.placement import MapFrame
    from arosctl.runtime.robot import LiveRobot

Point = tuple[float, float]
ARRIVED_MM = 50.0  # the robot stops this close to the goal, or closer
AIM_MM = 25.0  # what it aims for: the stop itself takes a few millimetres
PASSED_DEG = 90.0  # within ARRIVED_MM and the goal behind: arrived (no turning round for millimetres)
WAYPOINT_MM = 150.0  # an intermediate waypoint this close is passed
TURN_IN_PLACE_DEG = 40.0  # farther off the heading than this: turn on the spot first
NEAR_GOAL_MM = 150.0  # this close to the goal it never turns on the spot (it would spin round the goal)
MARGIN_MM = 100.0  # clearance beyond the robot's radius on a planned route
SPEED_MM_S = 400.0  # at most (and never above the robot's CONFIG maximum)
MIN_SPEED_MM_S = 40.0
TURN_GAIN = 2.0  # deg/s of RVEL per degree off
MAX_RVEL_DEG_S = 60.0
SLOW_DOWN = 0.6  # of the speed from which the robot's deceleration would stop it just in time
APPROACH_PER_S = 1.2  # near the goal, the speed in mm/s is this times the distance left in mm


class Plan(NamedTuple):
    """A route's waypoints in the odometry frame, from where the robot was to the goal; whether
    they were planned on a map (else the straight line), the same in the map's frame, and the length."""

    waypoints: tuple[Point, ...]
    planned: bool
    map_waypoints: tuple[Point, ...] | None
    length_mm: float


class Arrival(NamedTuple):
    """A `drive --to`: the motion, the goal, and the route's waypoints in the odometry frame
    (`planned`: around a map's walls; else the straight line), also in the map's frame."""

    motion: Motion
    goal: tuple[float, float, float | None]
    waypoints: tuple[Point, ...]
    planned: bool
    map_waypoints: tuple[Point, ...] | None = None
    length_mm: float = 0.0

    def to_json(self) -> dict[str, Any]:
        x, y, th = self.goal
        limit = self.motion.limit_s
        out: dict[str, Any] = {"type": "motion", **self.motion.to_json(),
                               "goal": {"x_mm": x, "y_mm": y, "th_deg": th},
                               "time_limit_s": None if limit is None else round(limit, 1),
                               "route": {"planned": self.planned, "length_mm": round(self.length_mm, 1),
                                         "waypoints": [{"x_mm": round(a, 1), "y_mm": round(b, 1)}
                                                       for a, b in self.waypoints]}}
        if self.map_waypoints is not None:
            out["route"]["map_waypoints"] = [{"x_mm": round(a, 1), "y_mm": round(b, 1)} for a, b in self.map_waypoints]
        return out


def parse_point(text: str) -> tuple[float, float, float | None]:
    """`X,Y` or `X,Y,TH` (mm, mm, degrees) → the goal; `BadArgument` otherwise."""
    from arosctl.maps import parse_numbers

    values = parse_numbers(text, (2, 3), "goal", "two or three numbers, X,Y[,TH]",
                           "use X,Y or X,Y,TH (mm, mm, degrees; the odometry frame, as status shows it), e.g. 2500,0")
    return values[0], values[1], values[2] if len(values) == 3 else None


def check_goal(x: float, y: float, heading: float | None = None) -> None:
    """`BadArgument` unless the goal is finite numbers (a heading may be None)."""
    for v in (x, y, *(() if heading is None else (heading,))):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise BadArgument(f"the goal must be finite numbers, not {v!r}")


def plan(robot: LiveRobot, x: float, y: float, frame: MapFrame | None, margin: float = MARGIN_MM) -> Plan:
    """The route from where the robot is to (x, y): on the map of `frame`, else straight.
    `NoRoute` when the map has none."""
    pose = robot.pose
    if pose is None:
        pose = Pose(0.0, 0.0, 0.0, 0.0, 0.0)
    here = (pose.x_mm, pose.y_mm)
    if frame is None:
        return Plan((here, (x, y)), False, None, math.dist(here, (x, y)))
    from arosctl.route import plan_route

    radius = max(robot.model.width_mm, robot.model.length_mm) / 2.0
    mx, my = frame.to_map(x, y)
    said = f"({x:.0f}, {y:.0f}) on the map" + ("" if math.dist((x, y), (mx, my)) < 1 else f" (its {mx:.0f}, {my:.0f})")
    route: Route = plan_route(frame.walls, frame.to_map(*here), (mx, my), radius + margin, said)
    odometry = tuple(frame.to_odometry(*p) for p in route.waypoints)
    return Plan((here, *odometry[1:-1], (x, y)), True, route.waypoints, route.length_mm)


def drive_to(robot: LiveRobot, x: float, y: float, heading: float | None = None, *, frame: MapFrame | None = None,
             route: Plan | None = None, timeout: float | None = None, on_sip: Callable[[Sip], None] | None = None,
             warn: Callable[[str], None] | None = None, margin: float = MARGIN_MM) -> Arrival:
    """Plan (refusing an unreachable goal before anything moves; `route`: planned already),
    follow, stop, and turn to `heading`. One motion at a time, as `perform`: the turn to
    `heading` is a motion of its own, after the route's."""
    check_goal(x, y, heading)
    check_seconds(timeout, "timeout")
    refuse_unless_opened(robot)
    with only_motion(robot):
        arrival = _drive_to(robot, x, y, frame, route, timeout, on_sip, warn, margin)
    if arrival.motion.stopped_by != "done" or heading is None:
        return arrival
    turned = perform(robot, Goal.heading(heading), on_sip=on_sip, warn=warn)
    m = arrival.motion
    pose = turned.pose
    motion = Motion(pose, m.distance_mm + turned.distance_mm, m.duration_s + turned.duration_s, turned.stopped_by,
                    m.stalled or turned.stalled, tuple(sorted({*m.bumpers, *turned.bumpers})), None,
                    m.turned_deg + turned.turned_deg, m.limit_s)
    return arrival._replace(motion=motion, goal=(x, y, heading))


def _drive_to(robot: LiveRobot, x: float, y: float, frame: MapFrame | None, route: Plan | None, timeout: float | None,
              on_sip: Callable[[Sip], None] | None, warn: Callable[[str], None] | None, margin: float) -> Arrival:
    refuse_unless_ready(ready_sip(robot))
    waypoints, planned, on_map, length = route if route is not None else plan(robot, x, y, frame, margin)
    from arosctl.runtime.placement import note_route

    note_route(robot, waypoints)
    start = robot.pose
    assert start is not None
    config = robot.config
    speed = min(SPEED_MM_S, float(config.transvelmax_mm_s)) if config and config.transvelmax_mm_s else SPEED_MM_S
    decel = float(config.transdecel_mm_s2) if config and config.transdecel_mm_s2 else 300.0
    turns = len(waypoints) * 180.0 / MAX_RVEL_DEG_S
    limit = timeout if timeout is not None else 10.0 + 3.0 * length / speed + turns
    t0 = robot.now()
    follower = _Follower(robot, waypoints, speed, decel, on_sip)
    with stopping(robot, warn or (lambda _m: None)):
        stopped_by = follower.follow(t0 + limit)
    pose = robot.pose
    assert pose is not None
    motion = Motion(pose, pose.distance_mm - start.distance_mm, robot.now() - t0, stopped_by,
                    follower.stalled, tuple(sorted(follower.bumpers)), None, pose.turned_deg - start.turned_deg, limit)
    return Arrival(motion, (x, y, None), waypoints, planned, on_map, length)


class _Follower:
    """Velocity set-points, renewed with every SIP, along the waypoints."""

    def __init__(self, robot: LiveRobot, waypoints: tuple[Point, ...], speed: float, decel: float,
                 on_sip: Callable[[Sip], None] | None) -> None:
        self.robot, self.waypoints, self.speed, self.decel, self.on_sip = robot, waypoints, speed, decel, on_sip
        self.seen = robot.sip_count
        self.stalled = False
        self.bumpers: set[str] = set()
        self.next = 1

    def follow(self, deadline: float) -> StopReason:
        while self.robot.now() < deadline:
            done = self.steer()
            if done:
                return "done"
            left = deadline - self.robot.now()
            if left <= 0:
                break
            try:
                sip = self.robot.wait_for_sip(timeout=min(left, 0.5), newer_than=self.seen)
            except TimeoutError:
                continue
            self.seen = self.robot.sip_count
            if self.on_sip is not None:
                self.on_sip(sip)
            if reason := self.blocked(sip):
                return reason
        return "timeout"

    def blocked(self, sip: Sip) -> StopReason | None:
        hit = bumper_names(sip, self.robot.model)
        self.bumpers |= hit
        if sip.left_stall or sip.right_stall:
            self.stalled = True
            return "stall"
        if any(b.startswith("front") for b in hit):  # it only ever drives forward
            return "bumper"
        return None

    def steer(self) -> bool:
        """Send the set-points for where the robot is now; True once it has arrived."""
        pose = self.robot.pose
        assert pose is not None
        here = (pose.x_mm, pose.y_mm)
        last = len(self.waypoints) - 1
        while self.next < last and math.dist(here, self.waypoints[self.next]) < WAYPOINT_MM:
            self.next += 1
        target = self.waypoints[self.next]
        to_goal = math.dist(here, self.waypoints[last])
        off = _off_heading(pose, target)
        if self.next == last and (to_goal <= AIM_MM or (to_goal <= ARRIVED_MM and abs(off) > PASSED_DEG)):
            return True
        left = math.dist(here, target) + sum(math.dist(a, b) for a, b in itertools.pairwise(self.waypoints[self.next:]))
        rvel = max(-MAX_RVEL_DEG_S, min(MAX_RVEL_DEG_S, TURN_GAIN * off))
        if abs(off) > TURN_IN_PLACE_DEG and to_goal > NEAR_GOAL_MM:
            vel = 0.0
        else:
            fast = min(self.speed, SLOW_DOWN * math.sqrt(2.0 * self.decel * left), APPROACH_PER_S * left)
            vel = max(MIN_SPEED_MM_S, fast) * max(0.0, math.cos(math.radians(off)))
        self.robot.send("VEL", round(vel))
        self.robot.send("RVEL", round(rvel))
        return False


def _off_heading(pose: Pose, target: Point) -> float:
    """How far (degrees, + left) the target's bearing is from the robot's heading."""
    bearing = math.degrees(math.atan2(target[1] - pose.y_mm, target[0] - pose.x_mm))
    return (bearing - pose.th_deg + 180.0) % 360.0 - 180.0
