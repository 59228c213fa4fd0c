"""`arosctl replay`: play a capture back — the client side to a robot, or the robot side to a client."""

from __future__ import annotations

import sys
import time
from typing import Annotated, Any

import typer

from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.errors import BadArgument, BadFile


@app.command(epilog="Examples: arosctl replay session.aroslog --to sim://   |   arosctl replay session.aroslog "
             "--serve 127.0.0.1:8101 (then connect a client program)")
@connection_options
def replay(
    conn: Connection,
    file: Annotated[str, typer.Argument(
        help="A capture: .aroslog(.gz), a spy:// hexdump log, or raw bytes (- = stdin).")],
    to: Annotated[str | None, typer.Option("--to", help="Send the recorded client packets to this port.")] = None,
    serve: Annotated[str | None, typer.Option("--serve", help="Play the recorded robot packets to a client that "
                                              "connects to HOST:PORT.")] = None,
    speed: Annotated[float, typer.Option("--speed", min=0.01, help="Playback speed (2 = twice as fast).")] = 1.0,
    fmt: Annotated[str | None, typer.Option("--format", help="Input format: aroslog, spy or raw (default: guess).")]
    = None,
    json_out: JsonOpt = False,
) -> None:
    """Replay a capture at its recorded timing (scaled by --speed), decoding what goes both ways."""
    from arosctl.io.reader import open_records
    from arosctl.io.records import capture_events
    from arosctl.protocol.packet import Packet

    if bool(to) == bool(serve):
        raise BadArgument("choose --to PORT or --serve HOST:PORT")
    side = "tx" if to else "rx"
    problems: list[Any] = []  # only the .aroslog reader has lines that can be wrong
    every = list(capture_events(open_records(file, fmt, direction=side, on_problem=problems.append)))
    events = [e for e in every if e.direction == side and isinstance(e.item, Packet)]
    if not every and problems:
        raise BadFile(f"{file} is not an .aroslog capture ({problems[0]})")
    if not events:
        raise BadFile(f"{file} has no {'client' if to else 'robot'} packets to replay")
    from arosctl.cli.output import emit_json, emit_line
    from arosctl.io.aroslog import CaptureWriter
    from arosctl.sniffing import SniffDecoder, TrafficPrinter

    capture = CaptureWriter(conn.capture) if conn.capture else None
    printer = TrafficPrinter(SniffDecoder(conn.model), emit_json=emit_json, emit_line=emit_line, json_out=json_out,
                             junk=False, capture=capture)
    try:
        if to:
            _to_robot(conn, to, events, speed, printer)
        else:
            assert serve is not None
            _to_client(conn, serve, events, speed, printer)
    finally:
        if capture:
            capture.close()


def _to_robot(conn: Connection, port: str, events: list[Any], speed: float, printer: Any) -> None:
    """The recorded commands, to a real link; whatever happens, the robot is left stopped and closed."""
    from arosctl.cli.session import STOPPED_AND_CLOSED, note_outcome
    from arosctl.io.records import CaptureEvent
    from arosctl.protocol.command_view import describe_command
    from arosctl.protocol.packet import PacketParser
    from arosctl.protocol.session import enables_motors, safe_close_packets
    from arosctl.runtime.connect import open_port
    from arosctl.runtime.signals import signals_blocked, terminate_on_signals

    link, _spec = open_port(conn.settings(port=port), conn.say)
    conn.say(f"arosctl: replaying {len(events)} packets to {link.description}")
    parser = PacketParser()
    enabled = closed = False

    def pump(until: float) -> None:
        while True:
            left = until - time.monotonic()
            data = link.read(65536, max(0.0, min(left, 0.05)))
            for item in parser.feed(data):
                printer.handle(CaptureEvent(time.time(), "rx", item))
            if left <= 0:
                return

    from arosctl.errors import LinkLost
    from arosctl.links.base import LinkClosed

    start, t0 = time.monotonic(), events[0].t
    try:
        with terminate_on_signals():
            for ev in events:
                pump(start + (ev.t - t0) / speed)
                link.write(ev.item.wire)
                printer.handle(CaptureEvent(time.time(), ev.direction, ev.item))
                enabled = enabled or enables_motors(ev.item.wire)
                # a CLOSE, not a SYNC2 (the same number, told apart by the handshake state)
                closed = describe_command(ev.item, handshake=False).name == "CLOSE" and printer.decoder.handshake
            pump(time.monotonic() + 0.3)
    except LinkClosed as exc:
        if not closed:  # after a replayed CLOSE a simulator hangs up: that is the end, not an error
            raise LinkLost(f"link lost during the replay: {exc}") from None
    finally:
        # What was done, for a signal's line: a session the robot answered (and no CLOSE since) is
        # closed here; one the recording closed itself was closed by it.
        was_open = closed or not printer.decoder.handshake
        if not closed:
            with signals_blocked():  # the stop goes out whole, whatever arrives meanwhile
                sent = _send_all(link, safe_close_packets(enabled))
            if was_open:
                note_outcome(STOPPED_AND_CLOSED if sent else "link lost: could not send stop; "
                             "the robot's watchdog stops it", conn.handle)
        elif was_open:
            note_outcome(STOPPED_AND_CLOSED, conn.handle)
        link.close()


def _send_all(link: Any, packets: list[tuple[str, bytes]]) -> bool:
    for _name, wire in packets:
        try:
            link.write(wire)
        except Exception:
            return False
    return True


def _to_client(conn: Connection, serve: str, events: list[Any], speed: float, printer: Any) -> None:
    """Wait for one client, then send it the recorded robot packets at their timing."""
    from arosctl.io.records import CaptureEvent
    from arosctl.links.base import LinkClosed
    from arosctl.links.listen import Acceptor
    from arosctl.protocol.packet import PacketParser

    with Acceptor(serve) as listener:
        print(listener.url, flush=True)
        conn.say(f"arosctl: replay: waiting for a client on {listener.address}")
        client = listener.accept()
    assert client is not None
    parser = PacketParser()

    def heard(data: bytes) -> None:
        for item in parser.feed(data):
            printer.handle(CaptureEvent(time.time(), "tx", item))

    try:
        # A robot speaks only when spoken to: the recording's clock starts with the client's first bytes.
        heard(client.read(65536, 10.0))
        start, t0 = time.monotonic(), events[0].t
        for ev in events:
            due = start + (ev.t - t0) / speed
            while (left := due - time.monotonic()) > 0:
                heard(client.read(65536, left))
            client.write(ev.item.wire)
            printer.handle(CaptureEvent(time.time(), ev.direction, ev.item))
    except LinkClosed:
        conn.say("arosctl: replay: the client left")
        client.close()
        return
    try:
        # The recording ends with the robot's last packet, but a client running slower than the
        # recording is still closing: hang up only once it has (or has gone quiet for a while).
        while data := client.read(65536, 5.0):
            heard(data)
    except LinkClosed:
        pass
    finally:
        client.close()
    sys.stdout.flush()
