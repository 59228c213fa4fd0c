"""`arosctl sniff`: decode traffic both ways — as a proxy, from a file, or passively on a port."""

from __future__ import annotations

import sys
from functools import partial
from typing import Annotated, Any

import typer

from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line, info, stdout_is_terminal
from arosctl.errors import BadArgument, CannotOpen


@app.command(epilog="Examples: arosctl sniff --input session.aroslog --json   |   "
             "arosctl sniff --listen 127.0.0.1:8102 --port localhost:8101   (then point a program at 8102)   |   "
             "arosctl sniff --listen pty --port /dev/ttyUSB0   |   arosctl sniff --rx /dev/ttyUSB1 --tx /dev/ttyUSB2")
@connection_options
def sniff(
    conn: Connection,
    listen: Annotated[str | None, typer.Option(
        "--listen", help="Proxy: accept a client on HOST:PORT (or 'pty') and relay it to --port.")] = None,
    input_file: Annotated[str | None, typer.Option(
        "--input", "-i", help="Offline: a .aroslog(.gz), a spy:// hexdump log, or raw bytes (- = stdin).")] = None,
    fmt: Annotated[str | None, typer.Option("--format", help="Input format: aroslog, spy or raw (default: guess).")]
    = None,
    rx_port: Annotated[str | None, typer.Option("--rx", help="Passive tap: the port that hears the robot.")] = None,
    tx_port: Annotated[str | None, typer.Option("--tx", help="Passive tap: the port that hears the client.")] = None,
    raw: Annotated[bool, typer.Option("--raw", help="Add each packet's hex to the line.")] = False,
    types: Annotated[list[str] | None, typer.Option("--type", "-t", help="Only these names (repeatable; e.g. sip, "
                                                     "VEL, config).")] = None,
    direction: Annotated[str | None, typer.Option("--dir", help="Only tx (client→robot) or rx (robot→client); with "
                                                  "raw binary input: which way it went.")] = None,
    count: Annotated[int | None, typer.Option("--count", "-n", min=1, help="Stop after N packets shown.")] = None,
    duration: Annotated[float | None, typer.Option("--duration", min=0.0, help="Stop after S seconds.")] = None,
    junk: Annotated[bool, typer.Option("--junk/--no-junk", help="Show bytes that were not packets.")] = True,
    keep: Annotated[bool, typer.Option("--keep", help="With --listen: relay one client after another until "
                                       "stopped (Ctrl-C, --duration, --count), with a summary per client and "
                                       "in total.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Decode every packet both ways; a summary goes to stderr at the end."""
    from arosctl.cli.session import stop_if_checking
    from arosctl.io.aroslog import CaptureWriter
    from arosctl.links.resolve import parse_listen
    from arosctl.sniffing import SniffDecoder, TrafficPrinter

    if direction not in (None, "tx", "rx"):
        raise BadArgument(f"--dir must be tx or rx, not {direction!r}")
    modes = [m for m, on in (("--listen", listen), ("--input", input_file), ("--rx/--tx", rx_port or tx_port)) if on]
    if len(modes) > 1:
        raise BadArgument(f"choose one of {', '.join(modes)}")
    decoder = SniffDecoder(conn.model)
    wanted = packet_names([t for spec in (types or []) for t in spec.split(",") if t.strip()])
    if listen not in (None, "pty"):
        parse_listen(listen)  # its form, before anything is opened
    if keep and listen is None:
        raise BadArgument("--keep goes with --listen: it relays one client after another")
    if listen is not None and conn.port is None:
        raise BadArgument("--listen needs --port: where the robot is")
    if input_file is None and listen is None and not (rx_port or tx_port or conn.port):
        raise BadArgument("nothing to sniff", "give --input FILE, --listen ADDR with --port, or --port / --rx / --tx")
    stop_if_checking(conn.handle)  # `run` checks its lines up to here: nothing opened yet
    capture = CaptureWriter(conn.capture) if conn.capture else None
    out_json, out_line = emit_json, emit_line
    if input_file not in (None, "-") and not stdout_is_terminal():
        # A file read offline into a file or pipe: no flush per line (the run's end flushes; a
        # terminal, or stdin that may be a live tail, still gets every line at once).
        out_json, out_line = partial(emit_json, flush=False), partial(emit_line, flush=False)
    printer = TrafficPrinter(decoder, emit_json=out_json, emit_line=out_line, wanted=wanted, direction=direction,
                             count=count, raw=raw, json_out=json_out, junk=junk, capture=capture)
    # An input that cannot be read is the only thing said: no summary of the nothing read from it.
    records = None if input_file is None else _open_input(input_file, fmt, direction)
    summary = True
    try:
        if records is not None:
            _show(printer, records, duration)
        elif listen is not None:
            _proxy(conn, printer, listen, duration, keep)
        else:
            _passive(conn, printer, rx_port, tx_port, direction, duration)
    except KeyboardInterrupt:
        if input_file is not None:
            raise  # reading a file has an end of its own: Ctrl-C there is an interruption (130)
    except CannotOpen:
        summary = False  # nor of a port that would not open, or a robot that refused us: nothing was seen
        raise
    finally:
        if capture:
            capture.close()
        if summary and not conn.quiet:
            try:
                sys.stdout.flush()  # the data before the summary, where both go to one terminal
            except BrokenPipeError:
                pass
            if keep:
                decoder.next_client()  # (nothing, once the last client's summary is said)
                info(f"arosctl: sniff: total: {decoder.total.text()}")
            else:
                info(f"arosctl: sniff: {decoder.summary.text()}")


def robot_packet_names() -> list[str]:
    """The names robot packets are shown under (SIP, CONFIG, SYNC2, ENCODER, …), upper case."""
    from arosctl.protocol.decode import JSON_TYPES

    return sorted(t.upper() for t in JSON_TYPES)


def packet_names(given: list[str]) -> set[str]:
    """`--type` words as the names records carry (aliases to their command's name); BadArgument
    listing the names for a word that is none of them, since such a filter would show nothing."""
    import re

    from arosctl.protocol.command_table import all_names, lookup_name

    robot = set(robot_packet_names())
    commands = set(all_names())
    wanted: set[str] = set()
    for word in given:
        name = word.strip().upper()
        if name in robot or name == "JUNK" or re.fullmatch(r"CMD\d+", name):
            wanted.add(name)
        elif name.replace("-", "_") in commands:
            wanted.add(name if name in robot else lookup_name(name).name)
        else:
            import difflib

            close = difflib.get_close_matches(name, [*robot, *commands, "JUNK"], n=3, cutoff=0.6)
            raise BadArgument(f"--type: no packet is named {word.strip()!r}",
                              (f"did you mean: {', '.join(close)}? " if close else "")
                              + f"robot packets: {', '.join(sorted(robot))}, JUNK; commands: see 'arosctl send --list'")
    return wanted


def _show(printer: Any, records: Any, duration: float | None = None) -> None:
    """Decode and print `records` (a file's or a live source's) until they end, --count is
    reached, or --duration has passed in the records' own time."""
    from arosctl.io.records import capture_events

    first: float | None = None
    for ev in capture_events(records):
        first = ev.t if first is None else first
        if duration is not None and ev.t - first > duration:
            break
        printer.handle(ev)
        if printer.done:
            break


def _open_input(path: str, fmt: str | None, direction: str | None) -> Any:
    from arosctl.io.reader import open_records

    def problem(p: Any) -> None:
        info(f"arosctl: {path}: {p} (skipped)")

    return open_records(path, fmt, direction=direction, on_problem=problem)


def _proxy(conn: Connection, printer: Any, listen: str, duration: float | None, keep: bool = False) -> None:
    """Relay one client to the robot (`keep`: one after another, until stopped or --duration is
    over, each with its own summary). However a relay ends, a session the client left open is
    closed safely here (`_leave`), since the client can no longer do it."""
    import time

    from arosctl.links.listen import Acceptor
    from arosctl.runtime.signals import terminate_on_signals

    end = None if duration is None else time.monotonic() + duration
    with Acceptor(listen) as listener:
        if listener.port_chosen_here:
            emit_line(listener.url)
        with terminate_on_signals(ctrl_z=False):
            clients = 0
            while True:
                conn.say(f"arosctl: sniff: waiting for a client on {listener.address}")
                # One client: --duration counts its relay only. --keep: the whole run, waits included.
                wait = None if end is None or not keep else max(0.0, end - time.monotonic())
                client = listener.accept(wait)
                if client is None:
                    return
                clients += 1
                left = None if end is None else max(0.0, end - time.monotonic()) if keep else duration
                try:
                    _relay_one(conn, printer, listener, client, left)
                finally:
                    if keep and not conn.quiet:
                        info(f"arosctl: sniff: client {clients} ({relay_holder(client)}): "
                             f"{printer.decoder.next_client().text()}")
                if not keep or printer.done or (end is not None and time.monotonic() >= end):
                    return


def relay_holder(client: Any) -> str:
    from arosctl.runtime.traffic import holder_name

    return holder_name(client)


def _relay_one(conn: Connection, printer: Any, listener: Any, client: Any, duration: float | None) -> None:
    from arosctl.runtime.connect import open_port
    from arosctl.runtime.signals import sigint
    from arosctl.runtime.traffic import proxy

    try:
        upstream, _spec = open_port(conn.settings(), conn.say)
    except BaseException:
        client.close()
        raise
    conn.say(f"arosctl: sniff: relaying {relay_holder(client)} (on {listener.address}) <-> {upstream.description}")
    with proxy(client, upstream, listener) as live:  # meanwhile another client is refused, naming this one
        try:
            _show(printer, live.records(duration))
        except BaseException as exc:
            if _leave(conn, printer, live, exc) and isinstance(exc, KeyboardInterrupt):
                # Ctrl-C ends an idle relay quietly; one that cut a session short is an interruption
                raise sigint() from None
            raise
        _leave(conn, printer, live, None)
    _check_ended(live, "relay")


def _leave(conn: Connection, printer: Any, live: Any, exc: BaseException | None) -> bool:
    """Stop relaying and leave the robot safe (`LiveTraffic.stop`); say what was done, note it for
    a signal's line, and show (and capture) what was still on its way, the stop included.
    Whether the robot's session was open."""
    from arosctl.cli.output import info
    from arosctl.cli.session import STOPPED_AND_CLOSED, note_outcome
    from arosctl.runtime.signals import Terminated, signals_blocked

    with signals_blocked():  # the stop goes out whole, whatever arrives meanwhile
        stopped = live.stop()
    if stopped is not None:
        done = STOPPED_AND_CLOSED if stopped else LOST_OUTCOME
        note_outcome(done, conn.handle)
        signal = isinstance(exc, KeyboardInterrupt | Terminated)  # the signal's own line says it
        if not signal and stopped:  # (and a link lost says it in its error)
            why = ("the client left without CLOSE" if live.ended_by == "client"
                   else "stopped by an error" if exc is not None
                   else "--count reached" if printer.done else "--duration is over")
            info(f"arosctl: sniff: {why}; {done}")
    try:
        _show(printer, live.pending())
    except Exception:
        if exc is None:
            raise
    return stopped is not None


LOST_OUTCOME = "link lost: could not send stop; the robot's watchdog stops it"


def _check_ended(live: Any, what: str) -> None:
    """A robot that refused us is busy (exit 3, as any command says it); a tap's link that went,
    or the robot's side of a relay that went during the client's session, is a lost link (exit 5)."""
    from arosctl.errors import LinkLost
    from arosctl.links.base import LinkBusy

    exc = live.failure
    if isinstance(exc, LinkBusy):
        raise exc.as_error()
    if exc is None or (what == "relay" and (live.ended_by != "robot" or not live.session.open)):
        return
    raise LinkLost(f"link lost during the {what}: {exc}", LOST_OUTCOME if what == "relay" else None)


def _passive(conn: Connection, printer: Any, rx_port: str | None, tx_port: str | None, direction: str | None,
             duration: float | None) -> None:
    """Read only: one port (a tap on one line), or two (--rx / --tx) for both directions."""
    from arosctl.runtime.connect import open_port
    from arosctl.runtime.signals import terminate_on_signals
    from arosctl.runtime.traffic import tap

    taps: list[tuple[str, str]] = []
    if rx_port or tx_port:
        taps = [(side, port) for side, port in (("rx", rx_port), ("tx", tx_port)) if port]
    else:
        assert conn.port  # (sniff said "nothing to sniff" otherwise)
        taps = [(direction or "rx", conn.port)]
    links: list[tuple[str, Any]] = []
    try:
        for side, port in taps:
            links.append((side, open_port(conn.settings(port=port), conn.say, passive=True)[0]))
    except BaseException:
        for _side, link in links:
            link.close()
        raise
    for side, link in links:
        conn.say(f"arosctl: sniff: listening ({side}) on {link.description}")
    with tap(links) as live, terminate_on_signals(ctrl_z=False):
        _show(printer, live.records(duration))
    if not printer.done:
        _check_ended(live, "tap")
