"""What `send` builds and prints (shared by the Typer command and the fast path)."""

from __future__ import annotations

from typing import Any

from arosctl.cli.output import emit_json, emit_line
from arosctl.errors import BadArgument


def build_packet(command: str | None, args: list[str], *, raw_hex: str | None, fix_checksum: bool,
                 aria_string: bool, simulator: bool = False) -> bytes:
    """The exact bytes `send` would write, validated; raises BadArgument and builds nothing.
    `simulator`: numbers 35–38 are a simulator's laser commands."""
    from arosctl.protocol.commands import StringForm, encode_text
    from arosctl.protocol.packet import frame, parse_hex, whole_packet_problem

    if raw_hex is not None:
        if command:
            raise BadArgument("give either a command or --hex, not both")
        try:
            data = parse_hex(raw_hex)
        except ValueError as exc:
            raise BadArgument(f"bad --hex: {exc}") from None
        problem = whole_packet_problem(data)
        checksum_only = bool(problem and problem.startswith("bad checksum"))
        if problem and not (fix_checksum and checksum_only):
            raise BadArgument(f"--hex: {problem}", "use --fix-checksum to have it computed" if checksum_only else None)
        return frame(data[3:-2]) if fix_checksum else data
    if not command:
        raise BadArgument("no command given", "e.g. arosctl send VEL 200; see arosctl send --list")
    form = StringForm.ARIA if aria_string else StringForm.COUNTED
    return encode_text(command, args, form, simulator=simulator)


def print_sent(view: Any, packet: bytes, json_out: bool, *, sent_by: Any = None) -> None:
    """The packet built (a dry run's output), or sent by the command whose `Connection` is
    `sent_by`: a batch's line says it on stderr, with -v only, since its stdout is data only
    (`batch_output`)."""
    from arosctl.protocol.packet import hex_bytes

    if sent_by is not None:
        from arosctl.cli.batch_output import say_sent, sent_is_data

        if not sent_is_data(sent_by.handle):
            say_sent(hex_bytes(packet), sent_by.handle, sent_by.verbose)
            return
    if json_out:
        emit_json({**view.to_json(), "hex": hex_bytes(packet)})
    else:
        emit_line(hex_bytes(packet))
