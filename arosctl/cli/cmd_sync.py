"""`arosctl sync`: handshake, OPEN and CONFIG, then print who the robot is, and close cleanly."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line


@app.command(epilog="Examples: arosctl sync --port /dev/ttyUSB0   |   arosctl sync --port sim:// --json")
@connection_options
def sync(
    conn: Connection,
    no_open: Annotated[bool, typer.Option("--no-open", help="Stop after SYNC2 (identify only).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Connect, identify the robot, read its CONFIG, and disconnect."""
    from arosctl.cli.session import robot_session

    conn.say("arosctl: syncing")
    with robot_session(conn, open_session=not no_open) as robot:
        ident = robot.identity
        assert ident is not None
        sip = None
        if not no_open:
            try:
                sip = robot.latest_sip or robot.wait_for_sip(timeout=1.0, newer_than=0)
            except TimeoutError:
                conn.say("arosctl: warning: no SIP arrived after OPEN")
        result: dict[str, Any] = {
            "type": "robot",
            "name": ident.name,
            "class": ident.robot_class,
            "subclass": ident.subclass,
            "model": robot.model.subclass,
            "model_matched": ident.model_matched,
            "config": robot.config.to_json() if robot.config else None,
            "link": robot.link.description,
            "battery_v": sip.battery_real_v if sip else None,
        }
    if json_out:
        emit_json(result)
        return
    for line in _human(result):
        emit_line(line)


def _human(r: dict[str, Any]) -> list[str]:
    lines = [f"name:      {r['name']}", f"class:     {r['class']}", f"subclass:  {r['subclass']}",
             f"model:     {r['model']}" + ("" if r["model_matched"] else " (default; subclass not known)"),
             f"link:      {r['link']}"]
    c = r["config"]
    if c:
        lines += [
            f"firmware:  {c['firmware_version'] or '?'}",
            f"serial:    {c['serial'] or '?'}",
            f"sip cycle: {c['sipcycle']} ms",
            f"watchdog:  {c['watchdog']} ms",
            f"max vel:   {c['transvelmax']} mm/s (top {c['transveltop']}), "
            f"rot {c['rotvelmax']} deg/s (top {c['rotveltop']})",
        ]
    if r["battery_v"] is not None:
        lines.append(f"battery:   {r['battery_v']:.1f} V")
    return lines
