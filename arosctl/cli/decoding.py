"""What `decode` does once its arguments are known (shared by the Typer command and the fast path)."""

from __future__ import annotations

from arosctl.cli.output import emit_json, emit_line, info
from arosctl.errors import BadArgument


def decode_words(words: list[str], model: str, json_out: bool, direction: str, *, simulator: bool = False) -> None:
    from arosctl.protocol.decode import decode_packet
    from arosctl.protocol.models import get_model
    from arosctl.protocol.packet import Junk, JunkReason, Packet, PacketParser, parse_hex
    from arosctl.render import packet_line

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
            from arosctl.protocol.command_view import describe_command

            view = describe_command(event, handshake=False, simulator=simulator)
            emit_json(view.to_json()) if json_out else emit_line(view.line())
            continue
        decoded = decode_packet(event, robot)
        emit_json(decoded.to_json()) if json_out else emit_line(packet_line(decoded))
    if not decoded_any:
        failures = parser.stats.checksum_failures
        raise BadArgument("no valid packet in the input" + (f" ({failures} checksum failure(s))" if failures else ""))
