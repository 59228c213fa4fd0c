"""`arosctl status` and `arosctl config`: what the robot reports, once or live."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line, stdout_is_terminal


def status_json(robot: Any, sip: Any) -> dict[str, Any]:
    """The object `status --json` prints: the SIP as `decode --json` has it, plus when it came (`t`,
    the wall clock's seconds, as every streaming record has it), pose and link."""
    out: dict[str, Any] = {"t": round(robot.last_sip_time, 3), **sip.to_json()}
    pose = robot.pose
    if pose is not None:
        out["pose"] = {"x_mm": round(pose.x_mm, 1), "y_mm": round(pose.y_mm, 1), "th_deg": round(pose.th_deg, 2),
                       "distance_mm": round(pose.distance_mm, 1)}
    true = robot.true_pose
    if true is not None:
        out["true_pose"] = true.to_json()
    st = robot.stats()
    # A rate needs three SIPs; one SIP (a one-shot status) has none, which is not a rate of 0.
    rate = round(st.sip_rate_hz, 1) if st.sips > 2 else None
    out["link"] = {"port": robot.link.description, "sip_rate_hz": rate,
                   "checksum_failures": st.checksum_failures, "junk_bytes": st.junk_bytes}
    scan = robot.latest_scan
    if scan is not None:
        out["laser"] = scan.to_json()
    return out


def start_laser(robot: Any) -> None:
    """Start a simulator's laser (field of view −90°…90°, 1°) and wait for its first scan."""
    from arosctl.errors import BadArgument

    if not robot.is_simulator:
        raise BadArgument("--laser needs a simulator (the robot reported no serial SIM, nor a simulator's name)",
                          "a real robot's laser is on its own port; this reads the simulator's laser packets")
    from arosctl.protocol.laser_mounts import laser_mount

    if laser_mount(robot.model.subclass) is None:  # the simulator would only log the commands
        raise BadArgument(f"--laser: the {robot.model.subclass} has no laser (none in its parameter file)",
                          "the simulator gives a model a laser where the vendor's parameter file has one "
                          "(e.g. sim://p3dx)")
    for command, value in (("SIM_LRF_SET_FOV_START", -90), ("SIM_LRF_SET_FOV_END", 90), ("SIM_LRF_SET_RES", 100),
                           ("SIM_LRF_ENABLE", 2)):
        robot.send(command, value)
    try:
        robot.wait_for_scan(timeout=3.0)
    except TimeoutError:
        from arosctl.errors import LinkLost

        # The model has a laser (checked above): a scan that did not come was late, not missing.
        raise LinkLost(f"the simulator's laser sent no scan within 3 s of being started ({robot.sip_count} SIPs came)",
                       "is the simulator's machine overloaded, or its --speed too high?") from None


@app.command(epilog="Examples: arosctl status --port sim://   |   arosctl status --json | jq .battery_v   |   "
             "arosctl status --watch")
@connection_options
def status(
    conn: Connection,
    watch: Annotated[bool, typer.Option("--watch", "-w", help="Keep showing every SIP (a live table on a terminal).")]
    = False,
    count: Annotated[int | None, typer.Option("--count", "-n", min=1, help="With --watch: stop after N SIPs.")] = None,
    laser: Annotated[bool, typer.Option("--laser", help="Start a simulator's laser and show its latest scan "
                                        "(nearest return per sector).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Show one decoded SIP (pose, velocities, battery, flags, sonar)."""
    from arosctl.cli.session import first_sip, robot_session
    from arosctl.render import laser_line, sip_line, true_pose_text
    from arosctl.runtime.placement import wait_for_true_pose

    if count is not None and not watch:
        from arosctl.errors import BadArgument

        raise BadArgument(f"--count {count} goes with --watch (without it, status shows one SIP)",
                          f"arosctl status --watch --count {count}")

    def show(sip: Any) -> None:
        if json_out:
            emit_json(status_json(robot, sip))
            return
        true = robot.true_pose
        emit_line(sip_line(sip, robot.pose) + (f" {true_pose_text(true)}" if true is not None else ""))
        if laser and robot.latest_scan is not None:
            emit_line(laser_line(robot.latest_scan))

    with robot_session(conn) as robot:
        if laser:
            start_laser(robot)
        sip = first_sip(robot)
        if wait_for_true_pose(robot) is not None:
            sip = robot.latest_sip  # the SIP beside the true pose
        if not watch:
            show(sip)
            return
        if stdout_is_terminal() and not json_out:
            from arosctl.ui.live import watch_live

            watch_live(robot, count)
            return
        seen, printed = 0, 0
        while count is None or printed < count:
            sip = robot.wait_for_sip(timeout=3.0, newer_than=seen)
            seen = robot.sip_count
            show(sip)
            printed += 1


@app.command(name="config", epilog="Examples: arosctl config --port /dev/ttyUSB0   |   arosctl config --json")
@connection_options
def config_cmd(conn: Connection, json_out: JsonOpt = False) -> None:
    """Show the robot's CONFIG packet (limits, SIP cycle, watchdog, firmware)."""
    from arosctl.cli.session import robot_session
    from arosctl.errors import LinkLost

    with robot_session(conn) as robot:
        cfg = robot.config
        if cfg is None:
            raise LinkLost("the robot sent no CONFIG packet", "old firmware (before P2OS 1.4) has none")
    data = cfg.to_json()
    if json_out:
        emit_json(data)
        return
    for key, value in data.items():
        if key != "type":
            emit_line(f"{key:<26} {value}")


@app.command(epilog="Example: arosctl ports --json")
def ports(json_out: JsonOpt = False) -> None:
    """List serial ports (USB adapters show VID:PID and a description)."""
    from serial.tools import list_ports

    for p in sorted(list_ports.comports(), key=lambda p: p.device):
        vidpid = f"{p.vid:04X}:{p.pid:04X}" if p.vid is not None else None
        if json_out:
            emit_json({"type": "port", "device": p.device, "vid_pid": vidpid, "description": p.description,
                       "serial_number": p.serial_number, "manufacturer": p.manufacturer})
        else:
            emit_line(f"{p.device:<20} {vidpid or '-':<10} {p.description or ''}")
