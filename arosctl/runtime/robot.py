"""`Robot`: one live session over a link — the I/O thread, keep-alive, listeners and safe close.

The protocol work is all in `ClientSession`; this class only moves bytes and time to and from
it. One thread ("arosctl-io") reads the link, feeds the session, runs its timers (so keep-alive
PULSEs never lapse, whatever the caller is doing) and fans every event out to the listeners
(the capture writer `start_robot` attaches, printers, the shell). Commands from the caller's
thread are written at once, under the same lock, so nothing is reordered and command-to-wire
latency stays small. What goes out is exactly the packets `ClientSession.data_to_send()` gives;
a failed link is reported to the session (`connection_lost`), which alone changes its phase.

`with Robot(...) as robot:` guarantees the safe close on every way out — normal return,
exception, Ctrl-C, SIGTERM/SIGHUP (see `signals.py`) and a lost link: VEL 0 and RVEL 0,
ENABLE 0 if this session enabled the motors, CLOSE, then the port is closed.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, NamedTuple

from arosctl.errors import LinkLost, NoSync, RobotRefused
from arosctl.links.base import Link, LinkBusy, LinkClosed
from arosctl.protocol import session as s
from arosctl.protocol.commands import ArgValue, encode
from arosctl.protocol.models import RobotModel
from arosctl.protocol.odometry import Pose
from arosctl.protocol.packet import Packet
from arosctl.protocol.sip import Sip
from arosctl.runtime.readiness import refuse_if_estopped
from arosctl.runtime.signals import Terminated, signals_blocked

if TYPE_CHECKING:
    from arosctl.io.aroslog import CaptureWriter  # only when --capture is given
    from arosctl.protocol.config_packet import Config  # decoded only when a CONFIG comes
    from arosctl.protocol.laser_scan import LaserScan  # only when a laser scan comes
    from arosctl.protocol.sim_status import TruePose

Listener = Callable[["RobotEvent"], None]


HALT_CONFIRM_S = 2.0  # how long a halt waits to see the robot at rest (ESTOP stops a Pioneer in < 1 s)


class RobotEvent(NamedTuple):
    """A session event with the wall-clock time it happened."""

    t: float
    event: s.SessionEvent


class LinkStats(NamedTuple):
    """A snapshot of the link's counters (`Robot.stats()`)."""

    packets_by_type: Mapping[str, int] = MappingProxyType({})  # each stats() gives its own dict
    checksum_failures: int = 0
    junk_bytes: int = 0
    resyncs: int = 0
    sips: int = 0
    sip_rate_hz: float = 0.0
    commands_sent: int = 0
    pulses_sent: int = 0
    bytes_in: int = 0
    bytes_out: int = 0


class Robot:
    def __init__(self, link: Link, options: s.SessionOptions | None = None, *,
                 on_message: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic, wall: Callable[[], float] = time.time) -> None:
        self.link = link
        self.session = s.ClientSession(options)
        self._on_close: list[Callable[[], None]] = []
        self._say = on_message or (lambda _m: None)
        self._clock, self._wall = clock, wall
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._listeners: list[Listener] = []
        self._undelivered: deque[RobotEvent] = deque()  # recorded, not yet handed to the listeners
        self._delivering = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._lost: str | None = None
        self._lost_at: float | None = None
        self._closed = False
        self._closing = False
        self._link_dead = False  # the link itself closed or failed: nothing more can be written
        self.stop_confirmed: bool | None = None  # `halt()`: did a SIP show the robot at rest after it
        self.stop_sent = False  # the close sequence (stop, CLOSE) was written
        self._refused: LinkBusy | None = None
        self._sip_times: deque[float] = deque(maxlen=50)
        self._bytes_in = self._bytes_out = 0
        self.sip_count = 0
        self.last_sip_time = 0.0

    # ---- lifecycle -----------------------------------------------------------------------

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, _type: object, exc: BaseException | None, _tb: object) -> None:
        self.leave(exc)

    def leave(self, exc: BaseException | None = None) -> None:
        """The safe close; when `exc` is a signal (Ctrl-C, SIGTERM, SIGHUP), the panic stop first
        (`halt`): a user who interrupts wants the robot to stand, not to coast to a stop."""
        if isinstance(exc, KeyboardInterrupt | Terminated):
            self.halt()
        self.close()

    def connect(self, timeout: float = 5.0) -> s.Identified:
        """Handshake (and OPEN + CONFIG unless the options say not); raises `NoSync`."""
        self.link.discard_input()  # packets a previous client left waiting (ARIA: drained)
        with self._lock:
            events = self.session.start(self._clock())
            self._write_events(events)
            self._record(events)
        self._deliver()
        self._thread = threading.Thread(target=self._run, name="arosctl-io", daemon=True)
        self._thread.start()
        deadline = self._clock() + timeout
        with self._changed:
            while self.session.phase in (s.Phase.SYNCING, s.Phase.OPENING, s.Phase.IDLE) and self._lost is None:
                left = deadline - self._clock()
                if left <= 0:
                    break
                self._changed.wait(min(left, 0.1))
            phase = self.session.phase
            if self._refused is not None:
                raise self._refused.as_error()
            if self._lost is not None and self.session.identity is None:  # the link went before the robot answered
                raise NoSync(f"no robot answered: {self._lost}", self.link.no_sync_hint)
        if phase is s.Phase.FAILED or phase in (s.Phase.SYNCING, s.Phase.IDLE):
            self._halt_thread()
            raise NoSync(f"no robot answered the handshake on {self.link.description} within {timeout:g} s",
                         self.link.no_sync_hint)
        ident = self.session.identity
        assert ident is not None
        return ident

    def close(self) -> None:
        """The safe close; idempotent, never raises for a dead link."""
        if self._closed:
            return
        self._closed = True
        with signals_blocked():
            try:
                with self._lock:
                    self._closing = True  # the robot may hang up once it has our CLOSE: not a loss
                    if not self._link_dead:
                        events = self.session.close(self._clock())
                        self._write_events(events)
                        self.stop_sent = True
                        self._record(events)
                self._deliver()
            except LinkClosed:
                self._link_dead = True
            finally:
                self._halt_thread()
                try:
                    self.link.close()
                finally:
                    for done in self._on_close:
                        done()

    def on_close(self, done: Callable[[], None]) -> None:
        """Call `done` once the session is closed and the port with it (a capture file closes so)."""
        self._on_close.append(done)

    def _halt_thread(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            cancel = getattr(self.link, "cancel_read", None)  # a robot quiet after CLOSE: no read to wait out
            if cancel is not None:
                cancel()
            self._thread.join(timeout=2.0)

    # ---- commands --------------------------------------------------------------------------

    def send(self, command: str | int, *args: ArgValue) -> bytes:
        """Encode (validated) and send one command; returns the bytes written."""
        wire = encode(command, *args)
        self.send_packet(wire)
        return wire

    def send_packet(self, wire: bytes) -> None:
        lost: str | None = None
        with self._lock:
            # Checked under the lock: the reader can mark the link lost between a check made before
            # it and the send, and the session then refuses the command as a programming error.
            self._check_alive()
            try:
                events = self.session.send_command(wire, self._clock())
                self._write_events(events)
            except LinkClosed as exc:
                self._link_dead = True
                lost = str(exc)
                self._record_lost(lost)
            else:
                self._record(events)
        self._deliver()
        if lost is not None:
            raise LinkLost(lost)

    def stop(self) -> None:
        self.send("VEL", 0)
        self.send("RVEL", 0)

    def halt(self, timeout: float = HALT_CONFIRM_S) -> bool:
        """The panic stop (`emergency_stop_packets`), then up to `timeout` for a SIP that shows the
        robot at rest: True when one came. `stop_confirmed` keeps the answer, for what is said of it.
        Signals are held meanwhile, as during the close; a lost or closed session is left alone
        (False): nothing can reach the robot. So is one never opened (identified only): no command
        can be sent on it, so nothing of ours moves the robot."""
        if self._lost is not None or self._closed or self.session.phase is s.Phase.IDENTIFIED:
            return False
        with signals_blocked():
            seen = self.sip_count
            try:
                for _name, wire in s.emergency_stop_packets():
                    self.send_packet(wire)
                self.wait_for_sip(at_rest, timeout, newer_than=seen)
            except TimeoutError:
                self.stop_confirmed = False
            except LinkLost:
                return False
            else:
                self.stop_confirmed = True
        return self.stop_confirmed

    def enable_motors(self, timeout: float = 1.0) -> None:
        """ENABLE 1, then wait for a SIP showing the motors on; `RobotRefused` if the e-stop is pressed
        (nothing is sent then) or they stay off."""
        refuse_if_estopped(self.latest_sip, "cannot enable the motors")
        self.send("ENABLE", 1)
        try:
            self.wait_for_sip(lambda sip: sip.motors_enabled, timeout)
        except TimeoutError:
            refuse_if_estopped(self.latest_sip, "cannot enable the motors")
            raise RobotRefused("cannot enable the motors: the motors stayed disabled",
                               "check the motor power switch") from None

    # ---- state -----------------------------------------------------------------------------

    def now(self) -> float:
        """The session's clock (monotonic seconds, or a test's fake clock): motions time themselves by it."""
        return self._clock()

    @property
    def identity(self) -> s.Identified | None:
        return self.session.identity

    @property
    def config(self) -> Config | None:
        return self.session.config

    @property
    def model(self) -> RobotModel:
        return self.session.model

    @property
    def latest_sip(self) -> Sip | None:
        return self.session.last_sip

    @property
    def latest_scan(self) -> LaserScan | None:
        """The last complete laser scan (a simulator's laser, once started), or None."""
        return self.session.last_scan

    @property
    def is_simulator(self) -> bool:
        return self.session.is_simulator

    @property
    def true_pose(self) -> TruePose | None:
        """A simulator's true pose (its map's frame), from its latest SIMSTAT; None on a real robot."""
        return self.session.true_pose

    def wait_for_scan(self, timeout: float = 2.0) -> LaserScan:
        """Block until a laser scan newer than the call arrives; `TimeoutError` if none does."""
        deadline = self._clock() + timeout
        with self._changed:
            seen = self.session.laser.scans
            while self.session.laser.scans == seen:
                self._check_alive()
                left = deadline - self._clock()
                if left <= 0:
                    raise TimeoutError("no laser scan in time")
                self._changed.wait(min(left, 0.1))
            scan = self.session.last_scan
            assert scan is not None
            return scan

    @property
    def pose(self) -> Pose | None:
        odometry = self.session.odometry
        return odometry.pose if odometry else None

    @property
    def lost(self) -> str | None:
        return self._lost

    @property
    def lost_for(self) -> float | None:
        """Seconds since the link was lost (None while it is up)."""
        return None if self._lost_at is None else self._clock() - self._lost_at

    @property
    def link_dead(self) -> bool:
        """The link itself closed or failed (not merely silent): nothing can reach the robot."""
        return self._link_dead

    def stats(self) -> LinkStats:
        with self._lock:
            p = self.session.parser.stats
            st = self.session.stats
            times = list(self._sip_times)
            rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 2 and times[-1] > times[0] else 0.0
            return LinkStats(dict(st.packets_by_type), p.checksum_failures, p.junk_bytes, p.resyncs, st.sips, rate,
                             st.commands_sent, st.pulses_sent, self._bytes_in, self._bytes_out)

    def add_listener(self, listener: Listener) -> Callable[[], None]:
        with self._lock:
            self._listeners.append(listener)

        def remove() -> None:
            with self._lock:
                if listener in self._listeners:
                    self._listeners.remove(listener)

        return remove

    def wait_for_sip(self, predicate: Callable[[Sip], bool] | None = None, timeout: float = 2.0,
                     *, newer_than: int | None = None) -> Sip:
        """Block until a SIP (newer than the count given, and matching `predicate`) arrives."""
        deadline = self._clock() + timeout
        seen = self.sip_count if newer_than is None else newer_than
        with self._changed:
            while True:
                sip = self.session.last_sip  # a SIP that arrived just before the link went still counts
                if sip is not None and self.sip_count > seen and (predicate is None or predicate(sip)):
                    return sip
                self._check_alive()
                left = deadline - self._clock()
                if left <= 0:
                    raise TimeoutError("no matching SIP in time")
                self._changed.wait(min(left, 0.1))

    def wait_closed_or_lost(self, timeout: float) -> bool:
        with self._changed:
            end = self._clock() + timeout
            while self._lost is None:
                left = end - self._clock()
                if left <= 0:
                    return False
                self._changed.wait(left)
            return True

    def _check_alive(self) -> None:
        if self._lost is not None:
            raise LinkLost(f"link lost: {self._lost}", "check the cable / that the robot is powered")
        if self._closed:
            raise LinkLost("the session is closed")

    # ---- the I/O thread --------------------------------------------------------------------

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                deadline = self.session.next_deadline()
            now = self._clock()
            wait = 0.05 if deadline is None else min(max(deadline - now, 0.0), 0.05)
            try:
                data = self.link.read(4096, wait)
            except LinkClosed as exc:
                if isinstance(exc, LinkBusy):
                    self._refused = exc
                if not self._stop.is_set() and not self._closing:
                    self._link_dead = True
                    self._mark_lost(str(exc))
                return
            except Exception as exc:  # a transport bug must not leave the robot without keep-alive
                if not self._stop.is_set() and not self._closing:
                    self._link_dead = True
                    self._mark_lost(f"read failed: {exc}")
                return
            if self._stop.is_set():
                return
            with self._lock:
                now = self._clock()
                events: list[s.SessionEvent] = []
                if data:
                    self._bytes_in += len(data)
                    events += self.session.receive_data(data, now)
                events += self.session.tick(now)
                gone: LinkClosed | None = None
                try:
                    self._write_events(events)
                except LinkClosed as exc:
                    gone = exc
                    events = [e for e in events if not isinstance(e, s.CommandSent)]  # (not all of it went out)
                self._record(events)
                if gone is not None:
                    self._link_dead = True
                    self._record_lost(str(gone))
            self._deliver()
            if gone is not None:
                return

    def _write_events(self, events: list[s.SessionEvent]) -> None:
        """Write what the session queued, packet by packet (a serial link paces them itself)."""
        for wire in self.session.data_to_send():
            self.link.write(wire)
            self._bytes_out += len(wire)

    def _record(self, events: list[s.SessionEvent]) -> None:
        """Take in what the session just said, in the same hold of the lock that made it happen, so
        that the queue for the listeners is in the order of the wire: a command another thread
        sends on seeing this state comes after it. `_deliver` hands the queue out."""
        if not events:
            return
        t = self._wall()
        with self._changed:
            for e in events:
                if isinstance(e, s.PacketReceived):
                    if isinstance(e.decoded, Sip):
                        self.sip_count += 1
                        self.last_sip_time = t
                        self._sip_times.append(self._clock())
                elif isinstance(e, s.ConnectionLost):
                    if self._lost is None:
                        self._lost_at = self._clock()
                    self._lost = e.reason
                elif isinstance(e, s.SessionWarning):
                    self._say(f"warning: {e.message}")
            self._undelivered.extend(RobotEvent(t, e) for e in events)
            self._changed.notify_all()

    def _deliver(self) -> None:
        """Hand the queued events to the listeners, in order and one thread at a time (a capture
        then shows the CONFIG that came in before the command it let through). Never under the
        robot's lock, so that a slow listener cannot hold up the keep-alive; a thread that finds
        another delivering leaves its events to that one, which delivers until the queue is empty."""
        while self._undelivered:
            if not self._delivering.acquire(blocking=False):
                return
            try:
                while self._undelivered:
                    ev = self._undelivered.popleft()
                    for listener in list(self._listeners):
                        try:
                            listener(ev)
                        except Exception as exc:  # a broken printer must not stop the session
                            self._say(f"warning: a listener failed: {exc}")
            finally:
                self._delivering.release()

    def _mark_lost(self, reason: str) -> None:
        with self._changed:
            self._record_lost(reason)
        self._deliver()

    def _record_lost(self, reason: str) -> None:
        with self._changed:
            if self._lost is None:
                self._lost = reason
                self._lost_at = self._clock()
            self._record(self.session.connection_lost(reason, self._clock()))
            self._changed.notify_all()


def at_rest(sip: Sip) -> bool:
    """The SIP shows the robot standing still (no translation, rotation under 0.05°/s)."""
    return sip.vel_mm_s == 0 and abs(sip.rotvel_deg_s) < 0.05


def capture_listener(capture: CaptureWriter) -> Listener:
    """Write every packet and junk both ways to `capture` (an `io.aroslog.CaptureWriter`)."""

    def write(ev: RobotEvent) -> None:
        e = ev.event
        if isinstance(e, s.CommandSent):
            capture.write(ev.t, "tx", e.wire)
        elif isinstance(e, s.PacketReceived):
            capture.write(ev.t, "rx", e.packet.wire)
        elif isinstance(e, s.JunkReceived):
            capture.write_item(ev.t, "rx", e.junk)

    return write


def packets_of(events: list[RobotEvent]) -> list[Packet]:
    return [e.event.packet for e in events if isinstance(e.event, s.PacketReceived)]
