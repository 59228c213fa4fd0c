"""Watching traffic live: a proxy between a client and the robot, or a passive tap on one or two
ports. Reader threads put what they see on one queue, in the order it crossed the wire;
`records()` reads it as `Record`s (for `io.records.capture_events`) until a side ends or the
time is up; `ended_by` then says which side ended and `failure` how (None: in good order, or not
at all). `close()` stops the threads and closes every link.

A proxy watches the client's session with the robot, read from the bytes both ways
(`ObservedSession`): `stop()` ends the relay and, if that session is open, leaves the robot as the
runtime's safe close does (stop, motors off if the client turned them on, CLOSE), since no client
is left to do it.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

from arosctl.io.records import Record
from arosctl.links.base import HungUp, Link, LinkBusy, LinkClosed
from arosctl.protocol.command_view import CommandNamer
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.protocol.session import enables_motors, safe_close_packets

if TYPE_CHECKING:
    from arosctl.links.listen import Acceptor

RELAY = "arosctl"  # who sent the safe close `stop()` sends for a client that left (`Record.by`)


class ObservedSession:
    """What a proxied client has done to the robot, read from the bytes both ways: whether its
    session is open (an OPEN sent, no CLOSE since) and whether it turned the motors on."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._names = CommandNamer()
        self._tx, self._rx = PacketParser(), PacketParser()
        self.open = False
        self.enabled = False

    def client_sent(self, data: bytes) -> None:
        with self._lock:
            for item in self._tx.feed(data):
                if not isinstance(item, Packet):
                    continue
                name = self._names.command(item).name
                if name == "OPEN":
                    self.open = True
                elif name == "CLOSE":
                    self.open = self.enabled = False
                elif enables_motors(item.wire):
                    self.enabled = True

    def robot_sent(self, data: bytes) -> None:
        """Fed before the client sees `data`: its answer is named by the handshake state `data` made."""
        with self._lock:
            for item in self._rx.feed(data):
                if isinstance(item, Packet):
                    self._names.robot_packet(item.type)


class LiveTraffic:
    def __init__(self) -> None:
        self._chunks: queue.Queue[Record | None] = queue.Queue()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._links: list[Link] = []
        self._robot: Link | None = None  # a proxy's robot side
        self.session: ObservedSession | None = None  # a proxy's client session
        self.ended_by: str | None = None  # the side whose reader ended first ("client", "robot", "rx", "tx")
        self.failure: LinkClosed | OSError | None = None  # how it ended, unless in good order
        self.stopped_robot: bool | None = None  # `stop()`: None nothing to stop, True stop sent, False not sent

    def _ended(self, side: str, exc: LinkClosed | OSError | None) -> None:
        with self._lock:  # the first side to end says how, unless a refusal comes after (it says more)
            if self.ended_by is None or (isinstance(exc, LinkBusy) and not isinstance(self.failure, LinkBusy)):
                self.ended_by, self.failure = side, exc

    def records(self, duration: float | None = None) -> Iterator[Record]:
        end = None if duration is None else time.monotonic() + duration
        while True:
            timeout = 0.2 if end is None else max(0.0, min(0.2, end - time.monotonic()))
            try:
                item = self._chunks.get(timeout=timeout)
            except queue.Empty:
                if end is not None and time.monotonic() >= end:
                    return
                continue
            if item is None:
                return
            yield item

    def _start(self, name: str, target: object, *args: object) -> None:
        th = threading.Thread(target=target, args=args, name=f"arosctl-sniff-{name}", daemon=True)  # type: ignore[arg-type]
        self._threads.append(th)
        th.start()

    def pending(self) -> Iterator[Record]:
        """What was queued and not yet read by `records()` (after `stop()`: the stop sent, too)."""
        while True:
            try:
                item = self._chunks.get_nowait()
            except queue.Empty:
                return
            if item is not None:
                yield item

    def stop(self) -> bool | None:
        """Stop relaying; then, if the client's session with the robot is open, send the safe
        close to the robot (queued as `tx` records by `RELAY`: the client did not send them). Returns
        `stopped_robot`."""
        self._stop.set()
        for th in self._threads:
            th.join(timeout=2)
        session, robot = self.session, self._robot
        if self.stopped_robot is None and session is not None and robot is not None and session.open:
            self.stopped_robot = not (self.ended_by == "robot" and self.failure is not None)  # nothing reaches it then
            for _name, wire in safe_close_packets(session.enabled) if self.stopped_robot else []:
                try:
                    robot.write(wire)
                except (OSError, LinkClosed):
                    self.stopped_robot = False
                    break
                self._chunks.put(Record(time.time(), "tx", wire, by=RELAY))
            if self.stopped_robot:
                session.open = session.enabled = False
        return self.stopped_robot

    def close(self) -> None:
        self.stop()
        for link in self._links:
            link.close()

    def __enter__(self) -> LiveTraffic:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def proxy(client: Link, robot: Link, listener: Acceptor | None = None) -> LiveTraffic:
    """Relay `client` <-> `robot` byte for byte, untouched, recording both directions. Meanwhile
    another client of `listener` (the one `client` came from) is refused at once."""
    live = LiveTraffic()
    live._links = [robot, client]
    live._robot = robot
    session = live.session = ObservedSession()
    chunks, stop = live._chunks, live._stop

    def relay(side: str, source: Link, other: str, sink: Link, direction: str,
              heard: Callable[[bytes], None]) -> None:
        failed = side
        failure: LinkClosed | OSError | None = None
        try:
            while not stop.is_set():
                data = source.read(65536, 0.1)
                if data:
                    chunks.put(Record(time.time(), direction, data))  # queued first: a reply must not overtake it
                    heard(data)
                    failed = other  # a write that fails is the other side failing
                    sink.write(data)
                    failed = side
        except HungUp as exc:  # a client that hangs up has ended in good order; a robot, not unless closed
            failure = None if side == "client" else exc
        except (OSError, LinkClosed) as exc:
            failure = exc
            if isinstance(exc, LinkBusy) and exc.line:  # refused: the client is told so, as it would be directly
                try:
                    sink.write(exc.line)
                except (OSError, LinkClosed):
                    pass
        finally:
            if not stop.is_set() or failure is not None:
                live._ended(failed, failure)
            stop.set()
            chunks.put(None)

    live._start("client_to_robot", relay, "client", client, "robot", robot, "tx", session.client_sent)
    live._start("robot_to_client", relay, "robot", robot, "client", client, "rx", session.robot_sent)
    if listener is not None and listener.takes_more:
        live._start("turn_away", _turn_away_while, listener, holder_name(client), stop)
    return live


def holder_name(client: Link) -> str:
    """A relay's client as the relay knows it: its own address (TCP) or the pty it opened, not the
    relay's own temporary port towards the robot (which is all the robot sees of it)."""
    return client.description.removeprefix("tcp://")


def _turn_away_while(listener: Acceptor, holder: str, stop: threading.Event) -> None:
    """One client at a time, as the simulator serves: a second one reads the simulator's busy line
    (`AROS-BUSY`; an arosctl client exits 3) at once, rather than waiting in the backlog to be
    reset when the relay ends."""
    import select

    while not stop.is_set():
        try:
            if not select.select([listener], [], [], 0.1)[0] or stop.is_set():
                continue  # a client who came as the relay ended is the next one's (`sniff --keep`)
            listener.turn_away(holder)
        except (OSError, ValueError):  # the listener closed under us: the relay is over
            return


def tap(links: list[tuple[str, Link]]) -> LiveTraffic:
    """Only listen: each (direction, link) is read and recorded as that direction; nothing is sent."""
    live = LiveTraffic()
    live._links = [link for _side, link in links]
    chunks, stop = live._chunks, live._stop

    def reader(side: str, link: Link) -> None:
        try:
            while not stop.is_set():
                data = link.read(65536, 0.1)
                if data:
                    chunks.put(Record(time.time(), side, data))
        except (OSError, LinkClosed) as exc:  # a tap's link never ends in good order: the line went
            live._ended(side, exc)
        finally:
            stop.set()
            chunks.put(None)

    for side, link in links:
        live._start(side, reader, side, link)
    return live
