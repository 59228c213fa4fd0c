"""`arosctl sniff`: decode traffic both ways — as a proxy, from a file, or passively on a port."""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Iterator
from typing import Annotated, Any

import typer

from arosctl.capture import CaptureEvent, CaptureWriter, Record, capture_events
from arosctl.cli.main import app
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line
from arosctl.errors import BadArgument, BadFile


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
    json_out: JsonOpt = False,
) -> None:
    """Decode every packet both ways; a summary goes to stderr at the end."""
    from arosctl.sniffing import SniffDecoder

    if direction not in (None, "tx", "rx"):
        raise BadArgument(f"--dir must be tx or rx, not {direction!r}")
    modes = [m for m, on in (("--listen", listen), ("--input", input_file), ("--rx/--tx", rx_port or tx_port)) if on]
    if len(modes) > 1:
        raise BadArgument(f"choose one of {', '.join(modes)}")
    decoder = SniffDecoder(conn.model)
    wanted = packet_names([t for spec in (types or []) for t in spec.split(",") if t.strip()])
    capture = CaptureWriter(conn.capture) if conn.capture else None
    printer = _Printer(decoder, wanted, direction, count, raw, json_out, junk, capture)
    try:
        if input_file is not None:
            _offline(printer, input_file, fmt, direction, duration)
        elif listen is not None:
            _proxy(conn, printer, listen, duration)
        else:
            _passive(conn, printer, rx_port, tx_port, direction, duration)
    except KeyboardInterrupt:
        if input_file is not None:
            raise  # reading a file has an end of its own: Ctrl-C there is an interruption (130)
    finally:
        if capture:
            capture.close()
        if not conn.quiet:
            print(f"arosctl: sniff: {decoder.summary.text()}", file=sys.stderr)


def robot_packet_names() -> list[str]:
    """The names robot packets are shown under (SIP, CONFIG, SYNC2, ENCODER, …), upper case."""
    from arosctl.protocol import server_packets

    names = {"SIP", "CONFIG", "SYNC0", "SYNC1", "RAW"}
    for cls in vars(server_packets).values():
        if isinstance(cls, type) and isinstance(cls.__dict__.get("type_name"), str):
            names.add(cls.__dict__["type_name"].upper())
    return sorted(names)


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


class _Printer:
    """Applies the filters, prints, and records to --capture."""

    def __init__(self, decoder: Any, wanted: set[str], direction: str | None, count: int | None, raw: bool,
                 json_out: bool, junk: bool, capture: CaptureWriter | None) -> None:
        self.decoder, self.wanted, self.direction = decoder, wanted, direction
        self.count, self.raw, self.json_out, self.junk, self.capture = count, raw, json_out, junk, capture
        self.shown = 0
        self.t0: float | None = None

    @property
    def done(self) -> bool:
        return self.count is not None and self.shown >= self.count

    def handle(self, ev: CaptureEvent) -> None:
        if self.capture:
            self.capture.write_item(ev.t, ev.direction, ev.item)
        rec = self.decoder.record(ev)
        if self.done or (self.direction and rec.direction != self.direction):
            return
        if rec.name == "JUNK":
            if not self.junk or self.wanted:
                return
        elif self.wanted and rec.name not in self.wanted:
            return
        self.shown += 1
        if self.json_out:
            emit_json({**rec.obj, "hex": rec.wire.hex(" ").upper()} if self.raw else rec.obj)
            return
        self.t0 = rec.t if self.t0 is None else self.t0
        line = f"{rec.t - self.t0:9.3f} {rec.direction} {rec.line}"
        emit_line(line + (f"  [{rec.wire.hex(' ').upper()}]" if self.raw else ""))


# ---- offline ---------------------------------------------------------------------------------


def _offline(printer: _Printer, path: str, fmt: str | None, direction: str | None, duration: float | None) -> None:
    records = _records(path, fmt, direction)
    first: float | None = None
    for ev in capture_events(records):
        first = ev.t if first is None else first
        if duration is not None and ev.t - first > duration:
            break
        printer.handle(ev)
        if printer.done:
            break


def _records(path: str, fmt: str | None, direction: str | None) -> Iterator[Record]:
    from arosctl.capture import open_text, read_records
    from arosctl.sniffing import read_raw_binary, read_spy_log

    kind = fmt or _guess_format(path)
    if kind not in ("aroslog", "spy", "raw"):
        raise BadArgument(f"unknown --format {kind!r}", "use aroslog, spy or raw")
    if kind == "raw":
        if direction is None:
            raise BadArgument("raw binary input needs --dir rx or --dir tx (which way the bytes went)")
        data = sys.stdin.buffer.read() if path == "-" else _read_bytes(path)
        return read_raw_binary(data, direction)

    def problem(p: Any) -> None:
        print(f"arosctl: {path}: {p} (skipped)", file=sys.stderr)

    lines = open_text(path)
    return read_spy_log(lines) if kind == "spy" else read_records(lines, problem)


def _read_bytes(path: str) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as exc:
        raise BadFile(f"cannot read {path}: {exc.strerror or exc}") from None


def _guess_format(path: str) -> str:
    import re

    if path == "-":
        return "aroslog"
    head = _read_head(path)
    if head[:2] == b"\x1f\x8b":
        return "aroslog"
    text = head.decode("latin-1", "replace")
    for line in text.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        if line.startswith("("):
            return "aroslog"
        if re.match(r"^\d+\.\d+\s+(TX|RX)\s", line):
            return "spy"
        break
    return "raw"


def _read_head(path: str) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read(4096)
    except OSError as exc:
        raise BadFile(f"cannot read {path}: {exc.strerror or exc}") from None


# ---- live: proxy and passive -----------------------------------------------------------------


Chunk = tuple[float, str, bytes]


def _feed_live(printer: _Printer, chunks: queue.Queue[Chunk | None], duration: float | None) -> None:
    """Parse what the relay/reader threads saw, per direction, and print it as it comes."""
    from arosctl.protocol.packet import PacketParser

    parsers = {"tx": PacketParser(), "rx": PacketParser()}
    end = None if duration is None else time.monotonic() + duration
    while not printer.done:
        timeout = 0.2 if end is None else max(0.0, min(0.2, end - time.monotonic()))
        try:
            item = chunks.get(timeout=timeout)
        except queue.Empty:
            if end is not None and time.monotonic() >= end:
                break
            continue
        if item is None:
            break
        t, side, data = item
        for parsed in parsers[side].feed(data):
            printer.handle(CaptureEvent(t, side, parsed))
    for side, parser in parsers.items():
        for parsed in parser.flush():
            printer.handle(CaptureEvent(time.time(), side, parsed))


def _proxy(conn: Connection, printer: _Printer, listen: str, duration: float | None) -> None:
    from arosctl.links.base import LinkClosed
    from arosctl.links.resolve import open_link, parse_baud, parse_listen, parse_port
    from arosctl.runtime.signals import terminate_on_signals

    if conn.port is None:
        raise BadArgument("--listen needs --port: where the robot is")
    client = _ProxyClient.open(listen, parse_listen if listen != "pty" else None)
    conn.say(f"arosctl: sniff: waiting for a client on {client.where}")
    chunks: queue.Queue[Chunk | None] = queue.Queue()
    stop = threading.Event()
    with terminate_on_signals():
        try:
            client.accept()
            upstream = open_link(parse_port(conn.port), parse_baud(conn.baud) or 9600)
        except BaseException:
            client.close()
            raise
        conn.say(f"arosctl: sniff: relaying {client.where} <-> {upstream.description}")

        def client_to_robot() -> None:
            try:
                while not stop.is_set():
                    data = client.read(0.1)
                    if data is None:
                        break
                    if data:
                        chunks.put((time.time(), "tx", data))  # queued first: a reply must not overtake it
                        upstream.write(data)  # byte for byte, untouched
            except (OSError, LinkClosed):
                pass
            finally:
                stop.set()
                chunks.put(None)

        def robot_to_client() -> None:
            try:
                while not stop.is_set():
                    data = upstream.read(65536, 0.1)
                    if data:
                        chunks.put((time.time(), "rx", data))
                        client.write(data)
            except (OSError, LinkClosed):
                pass
            finally:
                stop.set()
                chunks.put(None)

        threads = [threading.Thread(target=f, name=f"arosctl-sniff-{f.__name__}", daemon=True)
                   for f in (client_to_robot, robot_to_client)]
        for th in threads:
            th.start()
        try:
            _feed_live(printer, chunks, duration)
        finally:
            stop.set()
            for th in threads:
                th.join(timeout=2)
            upstream.close()
            client.close()


class _ProxyClient:
    """The program-facing end of the proxy: one TCP client, or a pty."""

    def __init__(self) -> None:
        self.where = ""
        self._listener: Any = None
        self._sock: Any = None
        self._master: int | None = None
        self._slave: int | None = None

    @classmethod
    def open(cls, listen: str, parse: Any) -> _ProxyClient:
        import os
        import socket

        me = cls()
        if parse is None:
            import tty

            me._master, me._slave = os.openpty()
            tty.setraw(me._slave)
            me.where = os.ttyname(me._slave)
            emit_line(me.where)
            return me
        host, port = parse(listen)
        me._listener = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET)
        me._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            me._listener.bind((host, port))
        except OSError as exc:
            from arosctl.errors import CannotOpen

            me._listener.close()
            raise CannotOpen(f"cannot listen on {host}:{port}: {exc.strerror or exc}",
                             "choose another --listen port") from None
        me._listener.listen(1)
        me.where = "{}:{}".format(*me._listener.getsockname()[:2])
        if port == 0:
            emit_line(f"tcp://{me.where}")
        return me

    def accept(self) -> None:
        if self._listener is None:
            return
        self._sock, _addr = self._listener.accept()
        self._sock.setsockopt(6, 1, 1)  # TCP_NODELAY

    def read(self, timeout: float) -> bytes | None:
        """Bytes from the program; b"" on timeout; None when it has gone."""
        import os
        import select

        fd: Any = self._sock if self._sock is not None else self._master
        ready, _, _ = select.select([fd], [], [], timeout)
        if not ready:
            return b""
        if self._sock is not None:
            data: bytes = self._sock.recv(65536)
            return data or None
        assert self._master is not None
        try:
            return os.read(self._master, 65536)
        except OSError:
            return b""

    def write(self, data: bytes) -> None:
        import os

        if self._sock is not None:
            self._sock.sendall(data)
        elif self._master is not None:
            os.write(self._master, data)

    def close(self) -> None:
        import os

        for s in (self._sock, self._listener):
            if s is not None:
                s.close()
        for fd in (self._master, self._slave):
            if fd is not None:
                os.close(fd)
        self._sock = self._listener = None
        self._master = self._slave = None


def _passive(conn: Connection, printer: _Printer, rx_port: str | None, tx_port: str | None, direction: str | None,
             duration: float | None) -> None:
    """Read only: one port (a tap on one line), or two (--rx / --tx) for both directions."""
    from arosctl.links.base import LinkClosed
    from arosctl.links.resolve import open_link, parse_baud, parse_port

    taps: list[tuple[str, str]] = []
    if rx_port or tx_port:
        taps = [(side, port) for side, port in (("rx", rx_port), ("tx", tx_port)) if port]
    elif conn.port:
        taps = [(direction or "rx", conn.port)]
    else:
        raise BadArgument("nothing to sniff", "give --input FILE, --listen ADDR with --port, or --port / --rx / --tx")
    baud = parse_baud(conn.baud) or 9600
    links = [(side, open_link(parse_port(port), baud)) for side, port in taps]
    chunks: queue.Queue[Chunk | None] = queue.Queue()
    stop = threading.Event()

    def reader(side: str, link: Any) -> None:
        try:
            while not stop.is_set():
                data = link.read(65536, 0.1)
                if data:
                    chunks.put((time.time(), side, data))
        except LinkClosed:
            chunks.put(None)

    threads = [threading.Thread(target=reader, args=(side, link), name=f"arosctl-sniff-{side}", daemon=True)
               for side, link in links]
    for th in threads:
        th.start()
    for side, link in links:
        conn.say(f"arosctl: sniff: listening ({side}) on {link.description}")
    from arosctl.runtime.signals import terminate_on_signals

    try:
        with terminate_on_signals():
            _feed_live(printer, chunks, duration)
    finally:
        stop.set()
        for th in threads:
            th.join(timeout=2)
        for _side, link in links:
            link.close()
