"""`arosctl decode`: decode packets given as hex, with no port at all."""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from arosctl.cli.main import app
from arosctl.cli.options import JsonOpt, ModelOpt
from arosctl.cli.output import emit_json, emit_line, info
from arosctl.errors import BadArgument


@app.command(
    context_settings={"ignore_unknown_options": True},
    epilog="Example: arosctl decode --json 'FA FB 03 00 00 00'   |   arosctl decode - < packets.hex",
)
def decode(
    hex_text: Annotated[
        list[str] | None, typer.Argument(metavar="HEX...", help="Packet bytes in hex (spaces allowed), or - for stdin.")
    ] = None,
    model: ModelOpt = "p3dx-sh",
    json_out: JsonOpt = False,
    direction: Annotated[
        str, typer.Option("--dir", help="rx: robot packets (default); tx: client commands.")
    ] = "rx",
) -> None:
    """Decode packets given as hex and print each one."""
    from arosctl.protocol.command_view import describe_command
    from arosctl.protocol.decode import decode_packet
    from arosctl.protocol.models import get_model
    from arosctl.protocol.packet import Junk, JunkReason, Packet, PacketParser, parse_hex
    from arosctl.render import packet_line

    words = list(hex_text or [])
    if not words or words == ["-"]:
        if sys.stdin.isatty() and not words:
            raise BadArgument("no packet given", "pass hex bytes, or - to read them from stdin")
        words = [sys.stdin.read()]
    if direction not in ("rx", "tx"):
        raise BadArgument(f"--dir must be rx or tx, not {direction!r}")
    robot = get_model(model)
    try:
        data = parse_hex(" ".join(words))
    except ValueError as exc:
        raise BadArgument(f"bad hex input: {exc}") from None
    parser = PacketParser()
    events = parser.feed(data) + parser.flush()
    decoded_any = False
    for event in events:
        if isinstance(event, Junk):
            kind = "bad checksum" if event.reason is JunkReason.BAD_CHECKSUM else event.reason.value
            info(f"arosctl: skipped {len(event.data)} byte(s) ({kind}): {event.data.hex(' ').upper()}")
            continue
        assert isinstance(event, Packet)
        decoded_any = True
        if direction == "tx":
            view = describe_command(event, handshake=False)
            emit_json(view.to_json()) if json_out else emit_line(view.line())
            continue
        decoded = decode_packet(event, robot)
        emit_json(decoded.to_json()) if json_out else emit_line(packet_line(decoded))
    if not decoded_any:
        failures = parser.stats.checksum_failures
        raise BadArgument("no valid packet in the input" + (f" ({failures} checksum failure(s))" if failures else ""))
