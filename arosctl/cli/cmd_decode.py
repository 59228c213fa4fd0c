"""`arosctl decode`: decode packets given as hex, with no port at all."""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from arosctl.cli.main import app
from arosctl.cli.options import JsonOpt, ModelOpt
from arosctl.errors import BadArgument
from arosctl.protocol.models import DEFAULT_MODEL


@app.command(
    epilog="Example: arosctl decode --json 'FA FB 03 00 00 00'   |   arosctl decode - < packets.hex",
)
def decode(
    hex_text: Annotated[
        list[str] | None, typer.Argument(metavar="HEX...", help="Packet bytes in hex (spaces allowed), or - for stdin.")
    ] = None,
    model: ModelOpt = DEFAULT_MODEL,
    json_out: JsonOpt = False,
    direction: Annotated[
        str, typer.Option("--dir", help="rx: robot packets (default); tx: client commands.")
    ] = "rx",
    simulator: Annotated[
        bool, typer.Option("--sim", help="With --dir tx: name commands as a simulator reads them (35–38: its laser).")
    ] = False,
) -> None:
    """Decode packets given as hex and print each one."""
    from arosctl.cli.decoding import decode_words
    from arosctl.cli.session_handle import current_handle

    words = list(hex_text or [])
    if not words or words == ["-"]:
        if current_handle().checking:
            return  # a script's check must not eat the input its run will read
        if sys.stdin.isatty() and not words:
            raise BadArgument("no packet given", "pass hex bytes, or - to read them from stdin")
        words = [sys.stdin.read()]
    decode_words(words, model, json_out, direction, simulator=simulator)
