"""`arosctl sonar-poll`: read the sonar ring, optionally in a firing sequence of your choice."""

from __future__ import annotations

import time
from typing import Annotated, Any

import typer

from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line, info, stdout_is_terminal
from arosctl.errors import BadArgument


def parse_sequence(text: str | None, sonar_num: int) -> list[int] | None:
    """`0,1,2,…` (0-based transducer numbers, as in SIPs) → validated list, or None."""
    if text is None:
        return None
    try:
        seq = [int(p) for p in text.replace(" ", "").split(",") if p]
    except ValueError:
        raise BadArgument(f"bad --sequence {text!r}", "give transducer numbers, e.g. 0,1,2,3") from None
    if not seq:
        raise BadArgument("--sequence is empty")
    bad = [n for n in seq if not 0 <= n < max(sonar_num, 1)]
    if bad:
        raise BadArgument(f"--sequence: no transducer {bad[0]} on this robot (0…{sonar_num - 1})")
    return seq


@app.command(name="sonar-poll", epilog="Examples: arosctl sonar-poll --port sim:// --once --json   |   "
             "arosctl sonar-poll --sequence 0,7,3,4 --duration 5 --csv")
@connection_options
def sonar_poll(
    conn: Connection,
    sequence: Annotated[str | None, typer.Option(
        "--sequence", help="Firing order, 0-based transducer numbers (sent as POLLING, 1-based).")] = None,
    count: Annotated[int | None, typer.Option("--count", "-n", min=1, help="Stop after N SIPs.")] = None,
    duration: Annotated[float | None, typer.Option("--duration", min=0.1, help="Stop after S seconds.")] = None,
    once: Annotated[bool, typer.Option("--once", help="One full ring (every transducer once), then exit.")] = False,
    csv: Annotated[bool, typer.Option("--csv", help="CSV lines: t,index,angle_deg,range_mm,x_mm,y_mm,th_deg "
                                      "(the odometry pose of the SIP that brought the reading).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Sonar readings: a live table on a terminal, lines, CSV or JSON Lines otherwise."""
    from arosctl.cli.session import first_sip, known_model, robot_session
    from arosctl.protocol.commands import polling

    if csv and json_out:
        raise BadArgument("--csv and --json are two output formats: give one of them")
    # Its form before any port is opened, and the numbers too when the robot's model is known
    # (--model, or the robot a script runs on: `run` checks its lines again once connected).
    known = known_model(conn)
    parse_sequence(sequence, known.sonar_num if known else 1 << 16)
    if known is not None and known.sonar_num == 0:
        raise BadArgument(f"the {known.subclass} has no sonar")
    with robot_session(conn) as robot:
        model = robot.model
        seq = parse_sequence(sequence, model.sonar_num)
        if model.sonar_num == 0:
            raise BadArgument(f"the {model.subclass} has no sonar")
        sip = first_sip(robot)
        was_on = sip.sonar_arrays != 0
        if seq is not None:
            robot.send_packet(polling(seq))
        if not was_on or seq is not None:
            robot.send("SONAR", 1)
        try:
            if stdout_is_terminal() and not (json_out or csv) and not once:
                from arosctl.ui.live import watch_live

                watch_live(robot, count, view="sonar")
            else:
                _stream(robot, seq, count, duration, once, csv, json_out)
        finally:
            if robot.lost is None:
                if seq is not None:  # back to the default order: every transducer of each array
                    robot.send_packet(polling(range(model.sonar_num)))
                if not was_on:
                    robot.send("SONAR", 0)


CSV_HEADER = "t,index,angle_deg,range_mm,x_mm,y_mm,th_deg"

# A reading with the pose of the SIP that brought it: (range_mm, (x_mm, y_mm, th_deg)).
Reading = tuple[int, tuple[float, float, float]]


def _pose_of(robot: Any, sip: Any) -> tuple[float, float, float]:
    """The odometry pose as of `sip` (unbounded, as `status` shows it; the SIP's own 15-bit
    counters wrap). Read as soon as the SIP is seen, before the next one (every 100 ms) comes."""
    pose = robot.pose
    if pose is None:
        return (sip.x_mm, sip.y_mm, sip.th_deg)
    return (round(pose.x_mm, 1), round(pose.y_mm, 1), round(pose.th_deg, 2))


def _stream(robot: Any, seq: list[int] | None, count: int | None, duration: float | None, once: bool, csv: bool,
            json_out: bool) -> None:
    from arosctl.cli.batch_output import emit_csv_header

    model = robot.model
    wanted = set(seq if seq is not None else model.transducers) & set(model.transducers)
    t0 = time.time()
    end = None if duration is None else time.monotonic() + duration
    ring: dict[int, Reading] = {}
    seen, sips = robot.sip_count, 0
    latest: tuple[float, float, float] | None = None
    if csv:
        emit_csv_header(CSV_HEADER)
    while True:
        if end is not None and time.monotonic() >= end:
            break
        if count is not None and sips >= count:
            break
        try:
            sip = robot.wait_for_sip(timeout=1.0 if end is None else max(0.01, min(1.0, end - time.monotonic())),
                                     newer_than=seen)
        except TimeoutError:
            continue
        pose = latest = _pose_of(robot, sip)
        seen = robot.sip_count
        sips += 1
        readings = {i: (r, pose) for i, r in sip.sonar if i in wanted}
        t = round(time.time(), 3)
        if once:
            ring.update(readings)
            if wanted <= set(ring):
                _emit(t, ring, model, csv, json_out, t0, pose)
                return
            continue
        if readings:
            _emit(t, readings, model, csv, json_out, t0, pose)
    if once:
        info(f"arosctl: warning: only {len(ring)} of {len(wanted)} transducers reported")
        _emit(round(time.time(), 3), ring, model, csv, json_out, t0, latest)


def _emit(t: float, readings: dict[int, Reading], model: Any, csv: bool, json_out: bool, t0: float,
          pose: tuple[float, float, float] | None) -> None:
    if json_out:
        # A ring gathered over several SIPs (--once) carries the pose of the last of them.
        x, y, th = pose if pose is not None else (None, None, None)
        emit_json({"type": "sonar", "t": t, "x_mm": x, "y_mm": y, "th_deg": th,
                   "sonar_mm": {str(i): r for i, (r, _pose) in sorted(readings.items())}})
    elif csv:
        for i, (r, (x, y, th)) in sorted(readings.items()):
            pose = model.sonar_pose(i)
            emit_line(f"{t},{i},{pose.heading_deg:g},{r},{x},{y},{th}")
    else:
        emit_line(f"{t - t0:7.2f} " + " ".join(f"{i}:{r}" for i, (r, _pose) in sorted(readings.items())))
