"""`arosctl say`: play tones on the robot's buzzer."""

from __future__ import annotations

from typing import Annotated

import typer

from arosctl.cli.complete import tune_names
from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line


@app.command(epilog="Examples: arosctl say --port sim:// C5:200 E5:200 G5:400   |   arosctl say 200:60 rest:100 "
             "200:64   |   arosctl say --tune scale --dry-run")
@connection_options
def say(
    conn: Connection,
    tones: Annotated[list[str] | None, typer.Argument(
        metavar="TONE...", help="DURATION_MS:TONE (raw tone byte) or NOTE:DURATION_MS (C5:200, rest:100).")] = None,
    tune: Annotated[str | None, typer.Option("--tune", help="A built-in tune: connect, disconnect, scale, alarm, "
                                             "charge.", autocompletion=tune_names)] = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", "-n", help="Print the packets; open no port.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Play a tune (at most 20 tones per SAY packet; longer tunes are split and timed)."""

    from arosctl.errors import BadArgument
    from arosctl.protocol.packet import hex_bytes
    from arosctl.protocol.tones import parse_tune, say_packets, tune_named

    if tune and tones:
        raise BadArgument("give tones or --tune, not both")
    pairs = tune_named(tune) if tune else parse_tune(list(tones or []))
    packets = say_packets(pairs)
    if tune or any(w[:1].isalpha() and not w.lower().startswith("rest") for w in tones or []):
        conn.say("arosctl: note names are MIDI numbers as ARCOS plays them (older AROS/P2OS firmware reads the tone "
                 "byte as a half-period)")

    def show(wire: bytes, seconds: float, sent: bool = False) -> None:
        if sent:
            from arosctl.cli.batch_output import say_sent, sent_is_data

            if not sent_is_data(conn.handle):
                say_sent(hex_bytes(wire), conn.handle, conn.verbose)
                return
        if json_out:
            emit_json({"type": "tune", "hex": hex_bytes(wire), "tones": len(wire[6:-2]) // 2, "seconds": round(seconds, 3)})
        else:
            emit_line(hex_bytes(wire))

    if dry_run:
        for wire, seconds in packets:
            show(wire, seconds)
        return
    from arosctl.cli.session import robot_session

    with robot_session(conn) as robot:
        if robot.config is not None and robot.config.serial == "SIM":
            conn.say("arosctl: warning: this is a simulator: AMRISim/MobileSim ignore SAY, arosctl's own "
                     "simulator only logs it")
        for i, (wire, seconds) in enumerate(packets):
            robot.send_packet(wire)
            show(wire, seconds, sent=True)
            if i + 1 < len(packets) and robot.wait_closed_or_lost(seconds):
                break
