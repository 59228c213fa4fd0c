"""`arosctl send`: any command of the table by name or number, or a raw packet."""

from __future__ import annotations

from typing import Annotated

import typer

from arosctl.cli.complete import command_names
from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line
from arosctl.cli.sending import build_packet, print_sent
from arosctl.errors import BadArgument


@app.command(
    context_settings={"ignore_unknown_options": True},
    epilog="Examples: arosctl send --dry-run VEL -200   |   arosctl send --port sim:// SONAR 0 --then-sips 3   |   "
    "arosctl send --dry-run --hex 'FA FB 03 00 00 00'.  Note: when the command ends the robot is stopped, "
    "and motors this session enabled are disabled again (use 'arosctl run' for sequences).",
)
@connection_options
def send(
    conn: Connection,
    command: Annotated[str | None, typer.Argument(metavar="CMD", help="Command name or number.",
                                                  autocompletion=command_names)] = None,
    args: Annotated[list[str] | None, typer.Argument(metavar="[ARG...]", help="Argument(s).")] = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", "-n", help="Print the packet; open no port.")] = False,
    raw_hex: Annotated[str | None, typer.Option("--hex", help="Send this raw packet instead.")] = None,
    fix_checksum: Annotated[bool, typer.Option("--fix-checksum", help="Compute the --hex packet's checksum.")] = False,
    aria_string: Annotated[
        bool, typer.Option("--aria-string", help="String arguments in ARIA's form (with a trailing NUL).")
    ] = False,
    list_commands: Annotated[bool, typer.Option("--list", help="List every command and exit.")] = False,
    then_sips: Annotated[int, typer.Option("--then-sips", min=0, help="Then print the next N decoded SIPs.")] = 0,
    force: Annotated[bool, typer.Option("--force", help="Allow RESET and MAINTENANCE.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Send one command (by name or number) and print what was sent."""
    from arosctl.protocol.command_view import describe_command
    from arosctl.protocol.packet import Packet

    if list_commands:
        _list(json_out)
        return
    def built(simulator: bool) -> bytes:
        return build_packet(command, list(args or []), raw_hex=raw_hex, fix_checksum=fix_checksum,
                            aria_string=aria_string, simulator=simulator)

    # To a simulator 35–38 are its laser commands, with ranges of their own: a sim:// port is one;
    # another port's robot says so at connect, so a number the firmware's table refuses waits for it.
    simulated = (conn.port or "").startswith("sim://")
    late: BadArgument | None = None
    try:
        packet = built(simulated)
    except BadArgument as exc:
        if dry_run or simulated or raw_hex is not None or not _laser_number(command):
            raise
        packet, late = b"", exc
    if dry_run:
        print_sent(describe_command(Packet(packet), handshake=(command or "").upper().startswith("SYNC"),
                                    simulator=simulated), packet, json_out)
        return
    if late is None:
        _refuse_dangerous(packet, force)
    from arosctl.cli.session import robot_session
    from arosctl.render import sip_line

    with robot_session(conn) as robot:
        if late is not None:
            if not robot.is_simulator:
                raise late
            packet = built(True)
        view = describe_command(Packet(packet), handshake=(command or "").upper().startswith("SYNC"),
                                simulator=robot.is_simulator)
        seen = robot.sip_count
        robot.send_packet(packet)
        print_sent(view, packet, json_out, sent_by=conn)
        for _ in range(then_sips):
            try:
                sip = robot.wait_for_sip(timeout=2.0, newer_than=seen)
            except TimeoutError:
                raise BadArgument("no SIP arrived after the command") from None
            seen = robot.sip_count
            emit_json({"t": round(robot.last_sip_time, 3), **sip.to_json()}) if json_out else emit_line(
                sip_line(sip, robot.pose))


def _laser_number(command: str | None) -> bool:
    """Is `command` a number a simulator reads otherwise than the firmware (its laser's, 35–38)?"""
    from arosctl.protocol.command_table import lookup_number
    from arosctl.protocol.errors import UnknownCommand

    try:
        number = int((command or "").strip(), 0)
        return lookup_number(number, simulator=True) is not lookup_number(number)
    except (ValueError, UnknownCommand):
        return False


def _refuse_dangerous(packet: bytes, force: bool) -> None:
    from arosctl.protocol.command_table import resets_controller

    if resets_controller(packet[3]) and not force:
        raise BadArgument("that command resets the robot's controller (and aborts AMRISim/MobileSim)",
                          "add --force if you really mean it")


def _list(json_out: bool) -> None:
    from arosctl.protocol.command_table import COMMANDS

    for c in COMMANDS:
        if json_out:
            emit_json({"type": "command_info", "number": c.number, "name": c.name, "aliases": list(c.aliases),
                       "arg": c.arg.value, "range": list(c.range) if c.arg.value in ("int", "uint") else None,
                       "units": c.units, "meaning": c.meaning, "firmware": c.firmware, "amrisim": c.amrisim.value})
        else:
            emit_line(f"{c.number:3d}  {c.name:<26} {c.arg.value:<9} {c.meaning}")
