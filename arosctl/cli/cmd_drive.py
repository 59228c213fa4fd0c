"""`arosctl drive`: move the robot by velocity for a time, by distance, by heading, or to a point.

The motion itself is the library's (`arosctl.runtime.motion`, `arosctl.runtime.goto` for
`--to`); this module parses the options, checks the robot is ready, and prints the result."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Annotated, Any

import typer

from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line
from arosctl.errors import BadArgument, RobotRefused

if TYPE_CHECKING:
    from arosctl.runtime.motion import Goal


@app.command(epilog="Examples: arosctl drive --port sim:// --enable --vel 300 --for 2   |   "
             "arosctl drive --enable --distance 1000   |   arosctl drive --enable --turn 90   |   "
             "arosctl drive --port 'sim://p3dx?map=office.map' --enable --to 2500,0")
@connection_options
def drive(
    conn: Connection,
    vel: Annotated[float | None, typer.Option("--vel", help="Translational velocity, mm/s (+ forward).")] = None,
    rvel: Annotated[float | None, typer.Option("--rvel", help="Rotational velocity, deg/s (+ left).")] = None,
    for_s: Annotated[float | None, typer.Option("--for", help="How long to drive at --vel/--rvel, seconds.")] = None,
    distance: Annotated[float | None, typer.Option("--distance", help="Drive this far, mm (MOVE).")] = None,
    turn: Annotated[float | None, typer.Option(
        "--turn", help="Turn by this much, degrees (+ left, up to 360 either way: DHEAD, led by HEAD beyond 135).")] = None,
    heading: Annotated[float | None, typer.Option("--heading", help="Turn to this heading, degrees (HEAD).")] = None,
    to: Annotated[str | None, typer.Option(
        "--to", help="Go to this point, X,Y[,TH] (mm, mm[, degrees]; the odometry frame, as status shows it), "
        "around the map's walls when a map is known.")] = None,
    map_file: Annotated[str | None, typer.Option(
        "--map", help="With --to: plan the route on this .map file (default: the simulator's own map).")] = None,
    start: Annotated[str | None, typer.Option(
        "--start", help="With --map: the pose of the odometry origin on the map, X,Y,TH (default: a simulator's "
        "true pose, else the map's RobotHome or Dock).")] = None,
    enable: Annotated[bool, typer.Option("--enable", help="Enable the motors first (never done implicitly).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Drive, wait until done, stop, and print the final pose.

    Exit 8 when the goal was not reached: the wheels stalled, a bumper in the direction of travel
    was hit, or a distance or turn ran out of time (--timeout). The robot is stopped either way,
    and --json says why (stopped_by, stalled, bumpers). A --vel or --rvel above the robot's
    CONFIG maximum is limited to it, with a warning.

    --to X,Y[,TH] re-aims at the point with every SIP and stops within 50 mm of it, then turns to
    TH. With a map (--map, or the simulator's own) the route goes round its walls, keeping the
    robot's radius and 100 mm clear; a goal in a wall or with no way to it is refused before the
    robot moves (exit 8). --json adds the route's waypoints; the time limit comes from its length.
    """
    if to is not None:
        _check_single(to, vel, rvel, for_s, distance, turn, heading)
        from arosctl.runtime.goto import parse_point

        point = parse_point(to)
        from arosctl.maps import load_map, parse_pose

        start_pose = parse_pose(start)
        if start_pose is not None and map_file is None:
            raise BadArgument("--start goes with --map (the pose of the odometry origin on that map)")
        walls = load_map(map_file) if map_file is not None else None
        _drive_to(conn, point, walls, start_pose, enable, json_out)
        return
    if map_file is not None or start is not None:
        raise BadArgument("--map and --start go with --to")
    goal = _plan(vel, rvel, for_s, distance, turn, heading)
    from arosctl.cli.session import robot_session
    from arosctl.runtime.motion import perform

    with robot_session(conn) as robot:
        _ready(robot, enable)
        progress = _Progress(robot)
        try:
            motion = perform(robot, goal, timeout=conn.timeout, on_sip=progress.show,
                             warn=lambda m: conn.say(f"arosctl: warning: {m}"))
        finally:
            progress.end()
        sip = robot.latest_sip
    result = {"type": "motion", **motion.to_json(), "vel_mm_s": sip.vel_mm_s if sip else None}
    if json_out:
        emit_json(result)
    else:
        emit_line(f"x={result['x_mm']:.0f} mm y={result['y_mm']:.0f} mm th={result['th_deg']:.1f}° "
                  f"distance={result['distance_mm']:.0f} mm in {result['duration_s']:.2f} s "
                  f"(stopped by {result['stopped_by']})")
    motion.check()  # MotionIncomplete: exit 8, after the result is out

def _check_single(to: str, *others: float | None) -> None:
    if any(v is not None for v in others):
        raise BadArgument("choose one motion: --to goes alone (with --map and --start)")


def _ready(robot: Any, enable: bool) -> None:
    from arosctl.cli.session import first_sip
    from arosctl.runtime.readiness import ready_sip, refuse_if_estopped

    first_sip(robot)  # (a lost link is said as such)
    sip = ready_sip(robot)  # a script's `send ENABLE 1` just before: the SIP that shows it
    refuse_if_estopped(sip)  # before --enable's ENABLE, and before "the motors are disabled"
    if enable:
        robot.enable_motors()
    elif not sip.motors_enabled:
        raise RobotRefused("the motors are disabled", "pass --enable to enable them (the robot will move)")


def _drive_to(conn: Connection, point: tuple[float, float, float | None], walls: Any, start: Any, enable: bool,
              json_out: bool) -> None:
    from arosctl.cli.session import robot_session
    from arosctl.runtime.goto import drive_to
    from arosctl.runtime.placement import map_frame

    x, y, th = point
    with robot_session(conn) as robot:
        frame = map_frame(robot, walls, start)
        if frame is not None:
            conn.say(f"arosctl: planning on {frame.walls.name} (odometry origin at {frame.origin[0]:.0f}, "
                     f"{frame.origin[1]:.0f} mm, {frame.origin[2]:.1f}° on the map, from the {frame.source})")
        from arosctl.runtime.goto import plan

        route = plan(robot, x, y, frame)  # no route: refused before the motors are touched
        _ready(robot, enable)
        progress = _Progress(robot)
        try:
            arrival = drive_to(robot, x, y, th, frame=frame, route=route, timeout=conn.timeout, on_sip=progress.show,
                               warn=lambda m: conn.say(f"arosctl: warning: {m}"))
        finally:
            progress.end()
    result = arrival.to_json()
    motion = arrival.motion
    if json_out:
        emit_json(result)
    else:
        via = len(arrival.waypoints) - 2
        emit_line(f"x={result['x_mm']:.0f} mm y={result['y_mm']:.0f} mm th={result['th_deg']:.1f}° "
                  f"distance={result['distance_mm']:.0f} mm in {result['duration_s']:.2f} s "
                  f"({'a route round the map' if arrival.planned else 'straight'}"
                  f"{f', {via} waypoint' + 's' * (via != 1) if via > 0 else ''}; stopped by {result['stopped_by']})")
    motion.check()  # MotionIncomplete: exit 8, after the result is out


def _plan(vel: float | None, rvel: float | None, for_s: float | None, distance: float | None,
          turn: float | None, heading: float | None) -> Goal:
    """The one motion the options ask for, range-checked before any port is opened."""
    from arosctl.runtime.motion import Goal

    position = [name for name, v in (("--distance", distance), ("--turn", turn), ("--heading", heading))
                if v is not None]
    velocity = vel is not None or rvel is not None
    if len(position) > 1 or (position and velocity):
        raise BadArgument(f"choose one motion: {', '.join(position + (['--vel/--rvel'] if velocity else []))}")
    if velocity:
        if for_s is None or for_s <= 0:
            raise BadArgument("--vel/--rvel need --for SECONDS (a positive duration)")
        return Goal.velocity(vel or 0.0, rvel or 0.0, duration=for_s)
    if not position:
        raise BadArgument("nothing to do", "give --vel/--rvel with --for, or --distance, --turn or --heading")
    if for_s is not None:
        raise BadArgument("--for goes with --vel/--rvel, not with " + position[0])
    if distance is not None:
        return Goal.distance(distance)
    if turn is not None:
        return Goal.turn(turn)
    assert heading is not None
    return Goal.heading(heading)


class _Progress:
    """A one-line progress display on stderr, only on a terminal."""

    def __init__(self, robot: Any) -> None:
        self.robot, self.start = robot, robot.pose
        self.active = sys.stderr.isatty()

    def show(self, sip: Any) -> None:
        if not self.active or self.robot.pose is None or self.start is None:
            return
        p, speed = self.robot.pose, sip.vel_mm_s
        sys.stderr.write(f"\r  distance {p.distance_mm - self.start.distance_mm:7.0f} mm  heading {p.th_deg:7.1f}°"
                         f"  speed {speed:6.0f} mm/s ")
        sys.stderr.flush()

    def end(self) -> None:
        if self.active:
            sys.stderr.write("\n")
            sys.stderr.flush()
