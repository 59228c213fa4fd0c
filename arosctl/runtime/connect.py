"""Open the link a `--port` names and bring up a `LiveRobot` session on it, saying what happened."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from typing import NamedTuple

from arosctl.errors import NoSync
from arosctl.links.base import Link, LinkClosed
from arosctl.links.resolve import BAUD_RATES, PortSpec, open_link, parse_baud, parse_port
from arosctl.links.serial_link import add_url_handlers
from arosctl.protocol.commands import encode
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.protocol.packet_types import SYNC0_ECHO
from arosctl.protocol.session import STILL_OPEN_TYPES, SessionOptions
from arosctl.runtime.robot import LiveRobot, capture_listener

AUTO_DETECTED = "(auto-detected)"

# sim:// is the simulator's pyserial URL (sim/protocol_sim.py). The simulator sits above links/
# (its server accepts clients through links.listen), so links/ cannot name it: the runtime, above
# both, joins them here. The simulator is imported only when a sim:// port is opened.
add_url_handlers("arosctl.sim")


class ConnectSettings(NamedTuple):
    port: str | None = None
    baud: str | int | None = 9600
    timeout: float = 5.0
    model: str | None = None
    capture: str | None = None
    open_session: bool = True
    link_timeout: float = 2.0
    keepalive: float = 0.4


def open_port(settings: ConnectSettings, say: Callable[[str], None], *, passive: bool = False) -> tuple[Link, PortSpec]:
    """The one way every command opens its --port, `--baud auto` included: the rate is found by
    SYNC0 echoes, or, for a `passive` listener that must never send, by hearing whole packets."""
    spec = parse_port(settings.port)
    baud = parse_baud(settings.baud)
    with _simulator_says(spec, say):
        link = open_link(spec, baud or 9600)
    detected = f" {AUTO_DETECTED}" if spec.auto else ""  # last: -q still says it (Connection.say)
    if baud is None and link.baud_matters:
        # Its rate is not known yet: the link's own description would name the first one tried.
        say(f"arosctl: link {link.target}: searching for the baud rate ({', '.join(map(str, BAUD_RATES))}){detected}")
        rate = hear_baud(link) if passive else find_baud(link)
        if rate is None:
            link.close()
            if passive:
                raise NoSync("heard no packets at any baud rate", "is the robot on? is the tap wired right?")
            raise NoSync("no robot echoed SYNC0 at any baud rate", "is the robot on? is the cable right?")
        say(f"arosctl: robot {'heard' if passive else 'answers'} at {rate} baud: link {link.description}")
        return link, spec
    say(f"arosctl: link {link.description}{detected}")
    for note in warnings_of(link):  # (a serial line's far end has none: only a URL handler's)
        say(f"arosctl: {note}")
    if baud is None:
        say("arosctl: --baud auto: not a serial line, ignored")
    return link, spec


def _simulator_says(spec: PortSpec, say: Callable[[str], None]) -> AbstractContextManager[object]:
    """While a sim:// port opens, the simulator's progress lines (a big map's index) go to `say`:
    the simulator itself writes nothing to stderr."""
    if spec.kind != "sim":
        return nullcontext()
    from arosctl.sim.protocol_sim import progress_to

    return progress_to(say)


def notes_of(link: Link) -> tuple[str, ...]:
    """The lines a link's far end said as it opened (sim://: where its robot starts, and why)."""
    return tuple(getattr(link, "notes", ()))


def warnings_of(link: Link) -> tuple[str, ...]:
    """Those of its notes that are warnings: said whatever the verbosity (by `open_port`)."""
    return tuple(n for n in notes_of(link) if "warning:" in n)


def details_of(link: Link) -> tuple[str, ...]:
    """The rest of its notes: said under -v."""
    return tuple(n for n in notes_of(link) if "warning:" not in n)


def find_baud(link: Link, per_rate: float = 0.3) -> int | None:
    """Try each baud rate of PROTOCOL.md §1.1 until SYNC0 is echoed (or a SIP shows an open robot)."""
    return _scan_baud(link, per_rate, encode("SYNC0"),
                      lambda packet: packet.type == SYNC0_ECHO or packet.type in STILL_OPEN_TYPES)


def hear_baud(link: Link, per_rate: float = 0.6) -> int | None:
    """Listen at each baud rate until a whole packet (good checksum) arrives; sends nothing.
    A robot that is open sends a SIP every 100 ms, so a rate's window hears several."""
    return _scan_baud(link, per_rate, None, lambda _packet: True)


def _scan_baud(link: Link, per_rate: float, send: bytes | None, wanted: Callable[[Packet], bool]) -> int | None:
    """The first rate at which, within `per_rate` seconds of sending `send` (if any), a `wanted`
    packet arrives; None if none did, or the link failed."""
    import time

    for rate in BAUD_RATES:
        link.set_baud(rate)
        link.discard_input()
        parser = PacketParser()
        if send is not None:
            link.write(send)
        end = time.monotonic() + per_rate
        while time.monotonic() < end:
            try:
                data = link.read(256, end - time.monotonic())
            except LinkClosed:
                return None
            if any(isinstance(item, Packet) and wanted(item) for item in parser.feed(data)):
                return rate
    return None


def start_robot(settings: ConnectSettings, say: Callable[[str], None],
                on_warning: Callable[[Warning], None] | None = None) -> LiveRobot:
    """Open, handshake, OPEN and CONFIG; the caller owns the returned LiveRobot (use it in `with`).
    `say` takes the progress lines; `on_warning` the session's warnings, as values (by default
    they are said, as `arosctl: warning: …`)."""
    link, _spec = open_port(settings, say)
    options = SessionOptions(open_session=settings.open_session, model=settings.model,
                             link_timeout=settings.link_timeout, keepalive=settings.keepalive)
    robot = LiveRobot(link, options, on_message=lambda m: say(f"arosctl: {m}"), on_warning=on_warning)
    if settings.capture:
        from arosctl.io.aroslog import CaptureWriter  # only when --capture is given

        try:
            capture = CaptureWriter(settings.capture, header=f"link {link.description}")
        except BaseException:
            link.close()
            raise
        robot.add_listener(capture_listener(capture))
        robot.on_close(capture.close)
    try:
        robot.connect(timeout=settings.timeout)
    except BaseException:
        robot.close()
        raise
    return robot
