"""`LiveRobot`: one live session over a link — the I/O thread, keep-alive, listeners and safe close.

The protocol work is all in `ClientSession`; this class only moves bytes and time to and from
it. One thread ("arosctl-io") reads the link, feeds the session, runs its timers (so keep-alive
PULSEs never lapse, whatever the caller is doing) and fans every event out to the listeners
(the capture writer `start_robot` attaches, printers, the shell). Commands from the caller's
thread are written at once, under the same lock, so nothing is reordered and command-to-wire
latency stays small. What goes out is exactly the packets `ClientSession.data_to_send()` gives;
a failed link is reported to the session (`connection_lost`), which alone changes its phase.

Listeners are called from the I/O thread only (python-can's `Notifier` way): a sender records
what it did and wakes that thread (`cancel_read`) rather than delivering itself, so a listener
never runs in the caller's thread, and one rule covers every callback:

* an `Exception` a listener raises is a warning (`CallbackFailed`, given to `on_warning` as a
  value) and the reader goes on;
* `SystemExit` or `KeyboardInterrupt` is the user's wish to end: it is delivered to the main
  thread (`signals.deliver_to_main`), where the `with` block unwinds with the panic stop, and
  the reader goes on keeping the session alive until that close;
* the I/O thread ending for any other reason is a lost session (`LinkLost`, `lost` set).

The runtime's own lifecycle is one `Life` (open, closing, closed) and one fact, whether the link
itself is dead, beside the session's phase; both change only in `_change`, under the lock.

`with LiveRobot(...) as robot:` guarantees the safe close on every way out — normal return,
exception, Ctrl-C, SIGTERM/SIGHUP/SIGTSTP (see `signals.py`) and a lost link: VEL 0 and RVEL 0,
ENABLE 0 if this session enabled the motors, CLOSE, then the port is closed. After a signal the
panic stop comes first, and the whole way out (stop, wait for rest, ENABLE 0, CLOSE) goes out
with signals held. What was done is recorded (`stop_sent`, `stop_confirmed`, `close_sent`), for
the line that says it.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from enum import Enum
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
from arosctl.runtime import signals
from arosctl.runtime.readiness import refuse_if_estopped
from arosctl.runtime.signals import signals_blocked, waiting_on

if TYPE_CHECKING:
    from arosctl.io.aroslog import CaptureWriter  # only when --capture is given
    from arosctl.protocol.config_packet import Config  # decoded only when a CONFIG comes
    from arosctl.protocol.laser_scan import LaserScan  # only when a laser scan comes
    from arosctl.protocol.sim_status import TruePose

EventHandler = Callable[["RobotEvent"], None]  # a listener of the session's events, called on the I/O thread
WarningSink = Callable[[Warning], None]


class RobotWarning(RuntimeWarning):
    """Something the session noticed and went on after (its `SessionWarning`), as a value."""


class CallbackFailed(RobotWarning):
    """A listener raised an `Exception`; the reader went on. `error` is what it raised."""

    def __init__(self, error: Exception) -> None:
        super().__init__(f"a listener failed: {type(error).__name__}: {error}" if str(error)
                         else f"a listener failed: {type(error).__name__}")
        self.error = error


class Life(Enum):
    """The runtime's side of a session's life (the protocol's side is `ClientSession.phase`)."""

    OPEN = "open"  # connecting or connected: the session's phase says which
    CLOSING = "closing"  # our close is going out: the robot may hang up now, and that is no loss
    CLOSED = "closed"


HALT_CONFIRM_S = 2.0  # how long a halt waits to see the robot at rest (ESTOP stops a Pioneer in < 1 s)


class RobotEvent(NamedTuple):
    """A session event with the wall-clock time it happened."""

    t: float
    event: s.SessionEvent


class LinkStats(NamedTuple):
    """A snapshot of the link's counters (`LiveRobot.stats()`)."""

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


class LiveRobot:
    def __init__(self, link: Link, options: s.SessionOptions | None = None, *,
                 on_message: Callable[[str], None] | None = None, on_warning: WarningSink | None = None,
                 clock: Callable[[], float] = time.monotonic, wall: Callable[[], float] = time.time) -> None:
        self.link = link
        self.session = s.ClientSession(options)
        self._on_close: list[Callable[[], None]] = []
        self._say = on_message or (lambda _m: None)
        self._warn: WarningSink = on_warning or (lambda w: self._say(f"warning: {w}"))
        self._clock, self._wall = clock, wall
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._listeners: list[EventHandler] = []
        self._undelivered: deque[RobotEvent] = deque()  # recorded, not yet handed to the listeners
        self._delivering = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        # The lifecycle: changed only in `_change`, under the lock (a test checks).
        self._life = Life.OPEN
        self._link_dead = False  # the link itself closed or failed: nothing more can be written
        self._lost: str | None = None
        self._lost_at: float | None = None
        self._refused: LinkBusy | None = None
        # What the way out did, for the line that says it.
        self.stop_sent = False  # a stop (the panic stop, or the close's VEL 0) was written
        self.stop_confirmed: bool | None = None  # `halt()`: did a SIP show the robot at rest after it
        self.close_sent = False  # the close sequence, CLOSE last, was written whole
        self._sip_times: deque[float] = deque(maxlen=50)
        self._bytes_in = self._bytes_out = self._packets_out = 0
        self.sip_count = 0
        self.last_sip_time = 0.0

    # ---- lifecycle -----------------------------------------------------------------------

    def __enter__(self) -> LiveRobot:
        return self

    def __exit__(self, _type: object, exc: BaseException | None, _tb: object) -> None:
        self.leave(exc)

    def leave(self, exc: BaseException | None = None) -> None:
        """The safe close; when `exc` is a signal (Ctrl-C, SIGTERM, SIGHUP, Ctrl-Z) or a callback's
        wish to end, the panic stop first (`halt`): a user who interrupts wants the robot to stand,
        not to coast to a stop. Signals are held across the whole of it: a second one cannot land
        between the stop and the CLOSE."""
        with signals_blocked():
            if signals.wish_to_end(exc):
                self.halt()
            self.close()

    def connect(self, timeout: float = 5.0) -> s.Identified:
        """Handshake (and OPEN + CONFIG unless the options say not); raises `NoSync`."""
        self.link.discard_input()  # packets a previous client left waiting (ARIA: drained)
        with self._lock:
            events = self.session.start(self._clock())
            self._write_events(events)
            self._record(events)
        self._thread = threading.Thread(target=self._run, name="arosctl-io", daemon=True)
        self._thread.start()
        deadline = self._clock() + timeout
        with waiting_on(self._changed):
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
        with signals_blocked():
            with self._lock:
                if self._life is not Life.OPEN:
                    return
                self._change(life=Life.CLOSING)  # the robot may hang up once it has our CLOSE: not a loss
            try:
                with self._lock:
                    if not self._link_dead:
                        self._write_close()
            finally:
                self._halt_thread()
                try:
                    self.link.close()
                finally:
                    self._change(life=Life.CLOSED)
                    for done in self._on_close:
                        done()

    def _write_close(self) -> None:
        """The safe-close packets, noting which of them went out whole (a link can fail midway)."""
        events = self.session.close(self._clock())
        before = self._packets_out
        try:
            self._write_events(events)
        except LinkClosed:
            self._change(link_dead=True)
        commands = [e for e in events if isinstance(e, s.CommandSent)]
        sent = commands[:self._packets_out - before]
        self.stop_sent = self.stop_sent or any(e.name == "VEL" for e in sent)
        self.close_sent = any(e.name == "CLOSE" for e in sent)
        self._record([e for e in events if not isinstance(e, s.CommandSent) or e in sent])

    def on_close(self, done: Callable[[], None]) -> None:
        """Call `done` once the session is closed and the port with it (a capture file closes so)."""
        self._on_close.append(done)

    def _halt_thread(self) -> None:
        """Stop the I/O thread; it hands the listeners what is left before it ends. A thread that
        had already ended (or never started) leaves that to this one."""
        self._stop.set()
        current = threading.current_thread()
        if self._thread is not None and self._thread is not current:
            cancel = getattr(self.link, "cancel_read", None)  # a robot quiet after CLOSE: no read to wait out
            if cancel is not None:
                cancel()
            self._thread.join(timeout=2.0)
        if self._thread is None or not self._thread.is_alive():
            self._deliver()

    def _change(self, *, life: Life | None = None, link_dead: bool = False, lost: str | None = None,
                refused: LinkBusy | None = None) -> None:
        """The one place the runtime's lifecycle changes, under the lock, waking every waiter:
        its `Life`, the link's death (for good), and why and when the session was lost."""
        with self._changed:
            if life is not None:
                self._life = life
            if link_dead:
                self._link_dead = True
            if refused is not None:
                self._refused = refused
            if lost is not None:
                if self._lost is None:
                    self._lost_at = self._clock()
                self._lost = lost
            self._changed.notify_all()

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
                self._change(link_dead=True)
                lost = str(exc)
                self._record_lost(lost)
            else:
                self._record(events)
        self._wake()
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
        can be sent on it, so nothing of ours moves the robot. So, too, is a session that never sent a
        command that can move the robot (`moved_robot`): it has nothing of its own to stop, and its
        ESTOP would stop another program's motion (a watcher through `arosctl serve`)."""
        if self._lost is not None or self._life is not Life.OPEN or self.session.phase is s.Phase.IDENTIFIED:
            return False
        if not self.session.moved_robot:
            return False
        with signals_blocked():
            seen = self.sip_count
            try:
                for _name, wire in s.emergency_stop_packets():
                    self.send_packet(wire)
                    self.stop_sent = True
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

    @property
    def moved_robot(self) -> bool:
        """Whether this session sent a command that can move the robot (VEL, MOVE, ENABLE 1, …)."""
        return self.session.moved_robot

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
        with waiting_on(self._changed):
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
    def life(self) -> Life:
        return self._life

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

    def add_listener(self, listener: EventHandler) -> Callable[[], None]:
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
        with waiting_on(self._changed):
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
        with waiting_on(self._changed):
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
        if self._life is not Life.OPEN:
            raise LinkLost("the session is closed")

    # ---- the I/O thread --------------------------------------------------------------------

    def _run(self) -> None:
        """The I/O thread. Whatever ends it other than a close is a lost session, never a session
        left alive and deaf."""
        try:
            while not self._stop.is_set() and self._step():
                pass
        except BaseException as exc:  # a bug of ours below: no keep-alive from here on
            self._mark_lost(f"the I/O thread failed: {type(exc).__name__}: {exc}")
        finally:
            self._deliver()  # what the close (or the loss) recorded, before the thread ends

    def _step(self) -> bool:
        """One read, the session fed and ticked, what it queued written and the events handed on;
        False when the link is gone."""
        with self._lock:
            deadline = self.session.next_deadline()
        now = self._clock()
        wait = 0.05 if deadline is None else min(max(deadline - now, 0.0), 0.05)
        try:
            data = self.link.read(4096, wait)
        except LinkClosed as exc:
            if isinstance(exc, LinkBusy):
                self._change(refused=exc)
            self._link_failed(str(exc))
            return False
        except Exception as exc:  # a transport bug must not leave the robot without keep-alive
            self._link_failed(f"read failed: {exc}")
            return False
        if self._stop.is_set():
            return False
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
                self._change(link_dead=True)
                self._record_lost(str(gone))
        self._deliver()
        return gone is None

    def _link_failed(self, reason: str) -> None:
        if not self._stop.is_set() and self._life is Life.OPEN:
            self._change(link_dead=True)
            self._mark_lost(reason)

    def _wake(self) -> None:
        """A sender recorded events: the I/O thread hands them on, now rather than at its next read."""
        if self._thread is None or not self._thread.is_alive():
            return
        cancel = getattr(self.link, "cancel_read", None)
        if cancel is not None:
            cancel()

    def _write_events(self, events: list[s.SessionEvent]) -> None:
        """Write what the session queued, packet by packet (a serial link paces them itself)."""
        for wire in self.session.data_to_send():
            self.link.write(wire)
            self._bytes_out += len(wire)
            self._packets_out += 1

    def _record(self, events: list[s.SessionEvent]) -> None:
        """Take in what the session just said, in the same hold of the lock that made it happen, so
        that the queue for the listeners is in the order of the wire: a command another thread
        sends on seeing this state comes after it. The I/O thread hands the queue out (`_deliver`)."""
        if not events:
            return
        t = self._wall()
        with waiting_on(self._changed):
            for e in events:
                if isinstance(e, s.PacketReceived):
                    if isinstance(e.decoded, Sip):
                        self.sip_count += 1
                        self.last_sip_time = t
                        self._sip_times.append(self._clock())
                elif isinstance(e, s.ConnectionLost):
                    self._change(lost=e.reason)
                elif isinstance(e, s.SessionWarning):
                    self._warn(RobotWarning(e.message))
            self._undelivered.extend(RobotEvent(t, e) for e in events)
            self._changed.notify_all()

    def _deliver(self) -> None:
        """Hand the queued events to the listeners, in order and one thread at a time (a capture
        then shows the CONFIG that came in before the command it let through). Called by the I/O
        thread (and by the close once that thread has ended), never under the robot's lock, so
        that a slow listener cannot hold up the keep-alive. See the module docstring for what a
        listener's exception does."""
        if not self._delivering.acquire(blocking=False):
            return  # (a listener closing the robot: the close's events are left to the thread)
        try:
            while self._undelivered:
                ev = self._undelivered.popleft()
                for listener in list(self._listeners):
                    self._call(listener, ev)
        finally:
            self._delivering.release()

    def _call(self, listener: EventHandler, ev: RobotEvent) -> None:
        try:
            listener(ev)
        except Exception as exc:  # a broken printer must not stop the session
            self._warn(CallbackFailed(exc))
        except (SystemExit, KeyboardInterrupt) as exc:
            if threading.current_thread() is threading.main_thread():
                raise
            signals.deliver_to_main(exc)

    def _mark_lost(self, reason: str) -> None:
        self._record_lost(reason)
        self._deliver()

    def _record_lost(self, reason: str) -> None:
        with waiting_on(self._changed):
            self._change(lost=reason)
            self._record(self.session.connection_lost(reason, self._clock()))


def at_rest(sip: Sip) -> bool:
    """The SIP shows the robot standing still (no translation, rotation under 0.05°/s)."""
    return sip.vel_mm_s == 0 and abs(sip.rotvel_deg_s) < 0.05


def capture_listener(capture: CaptureWriter) -> EventHandler:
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
