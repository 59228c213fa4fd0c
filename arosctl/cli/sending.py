"""What `send` builds and prints (shared by the Typer command and the fast path)."""

from __future__ import annotations

from typing import Any

from arosctl.cli.output import emit_json, emit_line
from arosctl.errors import BadArgument


def build_packet(command: str | None, args: list[str], *, raw_hex: str | None, fix_checksum: bool,
                 aria_string: bool) -> bytes:
    """The exact bytes `send` would write, validated; raises BadArgument and builds nothing."""
    from arosctl.protocol.commands import StringForm, encode_text
    from arosctl.protocol.packet import checksum, frame, packets_in, parse_hex

    if raw_hex is not None:
        if command:
            raise BadArgument("give either a command or --hex, not both")
        try:
            data = parse_hex(raw_hex)
        except ValueError as exc:
            raise BadArgument(f"bad --hex: {exc}") from None
        if len(data) < 6 or data[:2] != b"\xfa\xfb" or data[2] != len(data) - 3:
            raise BadArgument("--hex must be one whole packet: FA FB, count, command, argument, checksum")
        if fix_checksum:
            return frame(data[3:-2])
        if not packets_in(data):
            ck = checksum(data[3:-2])
            raise BadArgument(f"--hex: bad checksum {data[-2]:02X} {data[-1]:02X}, expected {ck >> 8:02X} {ck & 0xFF:02X}",
                              "use --fix-checksum to have it computed")
        return data
    if not command:
        raise BadArgument("no command given", "e.g. arosctl send VEL 200; see arosctl send --list")
    form = StringForm.ARIA if aria_string else StringForm.COUNTED
    return encode_text(command, args, form)


def print_sent(view: Any, packet: bytes, json_out: bool) -> None:
    from arosctl.protocol.packet import hex_bytes

    if json_out:
        emit_json({**view.to_json(), "hex": hex_bytes(packet)})
    else:
        emit_line(hex_bytes(packet))


