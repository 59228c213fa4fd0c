"""`arosctl drive`: move the robot by velocity for a time, by distance, or by heading, then stop."""

from __future__ import annotations

import sys
import time
from typing import Annotated, Any

import typer

from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line
from arosctl.errors import BadArgument, RobotRefused

STOP_WAIT_S = 5.0
RESEND_S = 0.5  # ARIA resends motion commands at least every 500 ms


@app.command(epilog="Examples: arosctl drive --port sim:// --enable --vel 300 --for 2   |   "
             "arosctl drive --enable --distance 1000   |   arosctl drive --enable --turn 90")
@connection_options
def drive(
    conn: Connection,
    vel: Annotated[float | None, typer.Option("--vel", help="Translational velocity, mm/s (+ forward).")] = None,
    rvel: Annotated[float | None, typer.Option("--rvel", help="Rotational velocity, deg/s (+ left).")] = None,
    for_s: Annotated[float | None, typer.Option("--for", help="How long to drive at --vel/--rvel, seconds.")] = None,
    distance: Annotated[float | None, typer.Option("--distance", help="Drive this far, mm (MOVE).")] = None,
    turn: Annotated[float | None, typer.Option("--turn", help="Turn by this much, degrees (DHEAD).")] = None,
    heading: Annotated[float | None, typer.Option("--heading", help="Turn to this heading, degrees (HEAD).")] = None,
    enable: Annotated[bool, typer.Option("--enable", help="Enable the motors first (never done implicitly).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Drive, wait until done, stop, and print the final pose."""
    plan = _plan(vel, rvel, for_s, distance, turn, heading)
    from arosctl.cli.session import first_sip, robot_session

    with robot_session(conn) as robot:
        sip = first_sip(robot)
        if sip.estop:
            raise RobotRefused("the robot's e-stop is pressed", "release the STOP button, then try again")
        if enable:
            robot.enable_motors()
        elif not sip.motors_enabled:
            raise RobotRefused("the motors are disabled", "pass --enable to enable them (the robot will move)")
        result = _run(robot, plan, conn)
    if json_out:
        emit_json(result)
    else:
        emit_line(f"x={result['x_mm']:.0f} mm y={result['y_mm']:.0f} mm th={result['th_deg']:.1f}° "
                  f"distance={result['distance_mm']:.0f} mm in {result['duration_s']:.2f} s "
                  f"(stopped by {result['stopped_by']})")


def _plan(vel: float | None, rvel: float | None, for_s: float | None, distance: float | None,
          turn: float | None, heading: float | None) -> dict[str, Any]:
    from arosctl.protocol.command_table import lookup
    from arosctl.protocol.commands import encode

    position = [name for name, v in (("--distance", distance), ("--turn", turn), ("--heading", heading))
                if v is not None]
    velocity = vel is not None or rvel is not None
    if len(position) > 1 or (position and velocity):
        raise BadArgument(f"choose one motion: {', '.join(position + (['--vel/--rvel'] if velocity else []))}")
    if velocity:
        if for_s is None or for_s <= 0:
            raise BadArgument("--vel/--rvel need --for SECONDS (a positive duration)")
        cmds = [("VEL", round(vel or 0)), ("RVEL", round(rvel or 0))]
    elif position:
        if for_s is not None:
            raise BadArgument("--for goes with --vel/--rvel, not with " + position[0])
        name = {"--distance": "MOVE", "--turn": "DHEAD", "--heading": "HEAD"}[position[0]]
        value = distance if distance is not None else turn if turn is not None else heading
        cmds = [(name, round(value or 0))]
    else:
        raise BadArgument("nothing to do", "give --vel/--rvel with --for, or --distance, --turn or --heading")
    for name, value in cmds:
        encode(lookup(name), value)  # validates the range before any port is opened
    return {"mode": "velocity" if velocity else "position", "commands": cmds, "for": for_s}


def _run(robot: Any, plan: dict[str, Any], conn: Connection) -> dict[str, Any]:
    start_pose = robot.pose
    t0 = time.monotonic()
    stopped_by = "done"
    progress = _Progress(robot, start_pose)
    try:
        if plan["mode"] == "velocity":
            end = t0 + plan["for"]
            while (left := end - time.monotonic()) > 0:
                for name, value in plan["commands"]:
                    robot.send(name, value)
                if robot.wait_closed_or_lost(min(RESEND_S, left)):
                    break
                progress.show()
            stopped_by = "time"
        else:
            (name, value), = plan["commands"]
            seen = robot.sip_count
            robot.send(name, value)
            limit = conn.timeout if conn.timeout is not None else _estimate(robot, name, value)
            stopped_by = _wait_position(robot, seen, t0 + limit, progress)
    except KeyboardInterrupt:
        stopped_by = "interrupt"
        raise
    finally:
        if robot.lost is None:
            robot.stop()
        progress.end()
    if robot.lost is None:
        try:
            robot.wait_for_sip(lambda sip: sip.vel_mm_s == 0 and abs(sip.rotvel_deg_s) < 0.05, STOP_WAIT_S)
        except TimeoutError:
            conn.say("arosctl: warning: the robot did not report a stop within 5 s")
    else:
        from arosctl.errors import LinkLost

        raise LinkLost(f"link lost while driving: {robot.lost}", "the robot's watchdog stops it within 2 s")
    pose = robot.pose
    sip = robot.latest_sip
    return {
        "x_mm": round(pose.x_mm, 1), "y_mm": round(pose.y_mm, 1), "th_deg": round(pose.th_deg, 2),
        "distance_mm": round(pose.distance_mm - start_pose.distance_mm, 1),
        "duration_s": round(time.monotonic() - t0, 3), "stopped_by": stopped_by,
        "vel_mm_s": sip.vel_mm_s if sip else None,
    }


def _estimate(robot: Any, name: str, value: int) -> float:
    config = robot.config
    if name == "MOVE":
        speed = max(100.0, float(config.transvelmax_mm_s if config and config.transvelmax_mm_s else 400))
        return 5.0 + 3.0 * abs(value) / min(speed, 500.0)
    return 5.0 + 3.0 * abs(value) / 30.0


def _wait_position(robot: Any, seen: int, deadline: float, progress: _Progress) -> str:
    """Until the robot has moved and come to rest again (or stalls, or time runs out)."""
    started = False
    first = seen
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return "timeout"
        try:
            sip = robot.wait_for_sip(timeout=min(left, 0.5), newer_than=seen)
        except TimeoutError:
            continue
        seen = robot.sip_count
        progress.show()
        moving = abs(sip.vel_mm_s) > 0 or abs(sip.rotvel_deg_s) > 0.05
        if sip.left_stall or sip.right_stall:
            return "stall"
        if moving:
            started = True
        elif started:
            return "done"
        elif robot.sip_count - first > 20:
            return "done"  # 20 SIPs (2 s) without moving: it was already there


class _Progress:
    """A one-line progress display on stderr, only on a terminal."""

    def __init__(self, robot: Any, start: Any) -> None:
        self.robot, self.start = robot, start
        self.active = sys.stderr.isatty()

    def show(self) -> None:
        if not self.active or self.robot.pose is None:
            return
        p, sip = self.robot.pose, self.robot.latest_sip
        speed = sip.vel_mm_s if sip else 0.0
        sys.stderr.write(f"\r  distance {p.distance_mm - self.start.distance_mm:7.0f} mm  heading {p.th_deg:7.1f}°"
                         f"  speed {speed:6.0f} mm/s ")
        sys.stderr.flush()

    def end(self) -> None:
        if self.active:
            sys.stderr.write("\n")
            sys.stderr.flush()
