"""The Python API: `import arosctl`, a layer over the runtime the command-line tool uses.

Offline and pure: `encode`, `decode`, `read_capture`. Live: `connect(port)` returns a `Robot`,
which is a context manager: leaving the `with` block in any way (return, exception, Ctrl-C,
SIGTERM, SIGHUP, Ctrl-Z) stops the robot and closes the session. Ctrl-Z (SIGTSTP) ends the
motion under way with the panic stop and closes the session before the process is suspended;
on `fg` the `with` block goes on unwinding (`arosctl.runtime.signals.Suspended`, exit 130).
What a callback's exception does is told at `Robot.on_sip`. The motions (`drive`, `turn`,
`heading`) are the library's own (`arosctl.runtime.motion`), the same code `arosctl drive`,
`run` and the shell call, so a script and the CLI cannot disagree about what a stall is.

Keep-alive runs in the background (the runtime's I/O thread) whatever the script is doing.
Blocking calls wait in short slices, so Ctrl-C interrupts them, and the robot is stopped on
the way out. The handle holds no state of its own beyond the runtime session, so an asyncio
flavour can be written over the same runtime and motion code later.
"""

from __future__ import annotations

import atexit
import math
import warnings
import weakref
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Literal, TypeAlias

from arosctl.errors import LinkLost, UsageError
from arosctl.protocol.commands import ArgValue
from arosctl.protocol.config_packet import Config
from arosctl.protocol.decode import Decoded
from arosctl.protocol.models import RobotModel
from arosctl.protocol.odometry import Pose
from arosctl.protocol.sip import Sip
from arosctl.runtime.held_velocity import HeldVelocity
from arosctl.runtime.motion import Goal, Motion, check_seconds
from arosctl.runtime.sonar_ring import Range, SonarRing

if TYPE_CHECKING:
    from arosctl.protocol.command_view import CommandView
    from arosctl.protocol.packet import Junk
    from arosctl.protocol.sim_status import TruePose
    from arosctl.runtime import robot as rt

__all__ = ["Captured", "Identity", "Range", "Robot", "connect", "decode", "encode", "read_capture"]

Baud: TypeAlias = int | Literal["auto"]


# ---- offline ---------------------------------------------------------------------------------


def encode(command: str | int, *args: ArgValue) -> bytes:
    """The complete packet for a client command, e.g. `encode("VEL", 200)`.

    `command` is a name (case-insensitive, aliases too) or a number; arguments are checked
    against the command table. Raises `UsageError` (a `BadArgument`) for an unknown command or a
    value out of range."""
    from arosctl.protocol.commands import encode as _encode

    return _encode(command, *args)


def decode(data: bytes | str, direction: Literal["rx", "tx"] = "rx",
           model: str | None = None) -> list[Decoded | CommandView]:
    """Every valid packet in `data` (bytes, or hex text such as `"FA FB 03 00 00 00"`), decoded.

    `direction="rx"` reads robot packets (`Sip`, `Config`, `Sync2`…, or `RawPacket` for types
    without a decoder) with the unit conversions of `model` (default `p3dx-sh`); `"tx"` reads
    client commands as `CommandView`s. Bytes that are not a valid packet are skipped, as on the
    wire; `UsageError` if the hex text does not parse or the direction or model is unknown."""
    from arosctl.protocol.decode import decode_packet
    from arosctl.protocol.models import DEFAULT_MODEL, get_model
    from arosctl.protocol.packet import Packet, PacketParser, parse_hex

    if direction not in ("rx", "tx"):
        raise UsageError(f"direction must be 'rx' or 'tx', not {direction!r}")
    if not isinstance(data, bytes | bytearray | memoryview | str):
        raise UsageError(f"data must be bytes or hex text, not {type(data).__name__}")
    robot_model = get_model(model or DEFAULT_MODEL)
    if isinstance(data, str):
        try:
            data = parse_hex(data)
        except ValueError as exc:
            raise UsageError(f"bad hex input: {exc}") from None
    parser = PacketParser()
    packets = [p for p in parser.feed(bytes(data)) + parser.flush() if isinstance(p, Packet)]
    if direction == "tx":
        from arosctl.protocol.command_view import describe_command

        return [describe_command(p, handshake=False) for p in packets]
    return [decode_packet(p, robot_model) for p in packets]


@dataclass(frozen=True)
class Captured:
    """One item of a capture: when (`t`, seconds since the epoch), which way (`tx` = client to
    robot), and what: a decoded robot packet, a `CommandView` for a command, or the `Junk` the
    parser skipped. `wire` is the item's bytes as they were on the line."""

    t: float
    direction: Literal["rx", "tx"]
    packet: Decoded | CommandView | Junk
    wire: bytes


def read_capture(path: str | Path, model: str | None = None, *, fmt: Literal["aroslog", "spy", "raw"] | None = None,
                 direction: Literal["rx", "tx"] | None = None) -> Iterator[Captured]:
    """The packets of a traffic file, decoded both ways, streaming (as `arosctl sniff --input`).

    Every format `sniff` reads: an `.aroslog` capture (`.gz` too), a pyserial `spy://` log, or
    raw bytes of one `direction`; `fmt` None guesses from the name, then the content. Robot
    packets are decoded for `model`, or for the model the capture's SYNC2 names. Malformed lines
    are skipped; `BadFile` if the file cannot be read, `UsageError` for raw bytes without a
    direction."""
    from arosctl.io.reader import open_records
    from arosctl.io.records import capture_events
    from arosctl.protocol.command_view import CommandNamer
    from arosctl.protocol.decode import decode_packet
    from arosctl.protocol.models import DEFAULT_MODEL, get_model, model_for_subclass
    from arosctl.protocol.packet import Junk
    from arosctl.protocol.server_packets import Sync2

    forced = get_model(model) if model else None
    current = forced or get_model(DEFAULT_MODEL)
    names = CommandNamer()
    for ev in capture_events(open_records(str(path), fmt, direction=direction)):
        item = ev.item
        side: Literal["rx", "tx"] = "tx" if ev.direction == "tx" else "rx"
        if isinstance(item, Junk):
            yield Captured(ev.t, side, item, item.data)
        elif side == "tx":
            yield Captured(ev.t, side, names.command(item), item.wire)
        else:
            names.robot_packet(item.type)
            decoded = decode_packet(item, current)
            if isinstance(decoded, Sync2) and forced is None:
                current, _ = model_for_subclass(decoded.subclass)
            yield Captured(ev.t, side, decoded, item.wire)


# ---- live ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Identity:
    """Who answered the handshake: the robot's name, class and subclass (from SYNC2), and the
    model whose conversion factors are used (`model_matched` False: a default was assumed)."""

    name: str
    robot_class: str
    subclass: str
    model: str
    model_matched: bool


def connect(port: str | None = None, *, timeout: float = 5.0, baud: Baud | None = None, model: str | None = None,
            profile: str | None = None, capture: str | Path | None = None, open_session: bool = True) -> Robot:
    """Open `port`, handshake, OPEN and read CONFIG; return the live `Robot` (use it in `with`).

    `port` takes every `--port` form: a serial device, `HOST:PORT`, `tcp://HOST:PORT`, a pyserial
    URL, or `sim://[MODEL][?map=…&start=X,Y,TH]` for the built-in simulator; None auto-detects
    (localhost:8101, else the only USB serial port). `baud` is a rate or `"auto"` (default 9600);
    `model` forces the unit conversions; `profile` reads `[profiles.NAME]` (and `[defaults]`)
    from the config file for whatever is not given here; `capture` records every packet.

    With `open_session=False` the robot is only identified: nothing can be sent or moved (a
    `UsageError`, or `LocalProtocolError` from `send`, says the session was not opened).

    Raises `PortError`, `NoSync`, `UsageError` or `BadFile`."""
    if port is not None and not isinstance(port, str):
        raise UsageError(f"port must be a string such as 'sim://' or 'HOST:PORT', not {port!r}")
    settings = _settings(port, timeout, baud, model, profile, capture, open_session)
    from arosctl.runtime.connect import start_robot

    restore = _raise_on_termination()
    try:
        runtime = start_robot(settings, lambda _m: None, _warn)
    except BaseException:
        restore()
        raise
    return Robot(runtime, restore)


def _warn(warning: Warning) -> None:
    """The runtime's warnings (a callback failed, a session oddity), given as values: issued as
    they are (a `RuntimeWarning`; a failed callback's `.error` is what it raised)."""
    warnings.warn(warning, stacklevel=2)


def _settings(port: str | None, timeout: float, baud: Baud | None, model: str | None, profile: str | None,
              capture: str | Path | None, open_session: bool) -> Any:
    from arosctl.runtime.connect import ConnectSettings

    given: dict[str, Any] = {"port": port, "baud": baud, "model": model}
    if profile is not None:
        from arosctl.runtime.profiles import load_settings

        for key, value in load_settings(profile).items():
            if key in given and given[key] is None:
                given[key] = value
    if isinstance(timeout, bool) or not isinstance(timeout, int | float) or not 0 < timeout < math.inf:
        raise UsageError(f"timeout must be a positive, finite number of seconds, not {timeout!r}")
    if given["model"] is not None:
        from arosctl.protocol.models import get_model

        get_model(given["model"])  # UnknownModel (a UsageError) before any port is opened
    return ConnectSettings(port=given["port"], baud=str(given["baud"] or 9600), timeout=float(timeout),
                           model=given["model"], capture=str(capture) if capture is not None else None,
                           open_session=open_session)


class Robot:
    """A live session with one robot; made by `connect`. Use it as a context manager.

    Every method that moves the robot blocks until the motion ends and the robot is stopped, and
    returns a `Motion`; by default a motion that did not reach its goal raises
    `MotionIncomplete` (whose `.motion` says where the robot got to). `close()` (or leaving the
    `with` block) stops the robot, disables the motors if this session enabled them, and closes
    the session; after it every method raises `LinkLost("the session is closed")`.

    One motion at a time: a motion started while another runs (from another thread or a callback)
    raises `UsageError("a motion is already running")` before anything is sent, and the first goes
    on; `stop()` is always allowed. Bad values (a negative, infinite or NaN timeout, a wrong type)
    are `UsageError`s, raised before anything is sent."""

    def __init__(self, runtime: rt.LiveRobot, restore_signals: Callable[[], None] = lambda: None) -> None:
        self._rt = runtime
        self._restore = restore_signals
        self._closed = False
        self._ring = SonarRing(runtime)  # gathers the sonar cycle for `ranges` and `nearest`
        self._held = HeldVelocity(runtime)  # `set_velocity`'s set-point
        _OPEN.add(self)

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        from arosctl.runtime.signals import Suspended, suspend_now

        try:
            self._rt.leave(exc)  # a signal or a callback's wish to end: the panic stop first
        finally:
            self.close()
        if isinstance(exc, Suspended):
            suspend_now()  # Ctrl-Z: stopped and closed, now suspended; on `fg` the exception goes on

    def close(self) -> None:
        """Stop the robot and close the session (idempotent; never raises for a dead link)."""
        self._closed = True
        self._held.release()
        self._ring.close()
        try:
            self._rt.close()
        finally:
            _OPEN.discard(self)
            self._restore()
            self._restore = lambda: None

    def _live(self) -> rt.LiveRobot:
        """The runtime session, or `LinkLost` once this handle is closed."""
        if self._closed:
            raise LinkLost("the session is closed")
        return self._rt

    # ---- who and what ------------------------------------------------------------------------

    @property
    def identity(self) -> Identity:
        """The robot's name, class and subclass as its SYNC2 gave them."""
        ident = self._rt.identity
        assert ident is not None  # connect() returns only after the handshake
        return Identity(ident.name, ident.robot_class, ident.subclass, ident.model.subclass, ident.model_matched)

    @property
    def model(self) -> RobotModel:
        """The robot model whose parameters convert units (sonar positions, bumpers, limits)."""
        return self._rt.model

    @property
    def config(self) -> Config | None:
        """The decoded CONFIG packet, or None if the robot sent none."""
        return self._rt.config

    @property
    def sip(self) -> Sip | None:
        """The latest decoded SIP, or None before the first."""
        return self._rt.latest_sip

    @property
    def pose(self) -> Pose | None:
        """The odometry pose (mm, degrees; unbounded distance and turn totals), None before the first SIP."""
        return self._rt.pose

    @property
    def true_pose(self) -> TruePose | None:
        """A simulator's true pose (x_mm, y_mm, th_deg in its map's frame), from the SIMSTAT it sends
        with every SIP; None on a real robot."""
        return self._rt.true_pose

    @property
    def link_lost(self) -> str | None:
        """Why the link was lost, or None while it is up."""
        return self._rt.lost

    # ---- commands ----------------------------------------------------------------------------

    def send(self, command: str | int, *args: ArgValue, force: bool = False) -> bytes:
        """Send any protocol command by name or number, range-checked; returns the bytes sent.

        To a simulator the numbers 35–38 are its laser commands, with their ranges (`send(37, -90)`
        sets the scan's end), as the CLI's `send` reads them. The commands that reset the
        controller (RESET, 253; MAINTENANCE, 255) are sent only with `force=True`, as the CLI's
        `send --force`. `UsageError` if the command or a value is invalid, or such a command comes
        without `force` (nothing is sent then); `LinkLost` if the link has gone. A command that
        moves the robot ends a `set_velocity` set-point."""
        from arosctl.protocol.command_table import lookup, resets_controller
        from arosctl.protocol.commands import encode as _encode

        runtime = self._live()
        wire = _encode(lookup(command, simulator=runtime.is_simulator), *args)
        if resets_controller(wire[3]) and force is not True:
            raise UsageError("that command resets the robot's controller (and aborts AMRISim/MobileSim)",
                             "pass force=True if you really mean it")
        if self._held.setpoint is not None and _command_name(command) in MOTION_COMMANDS:
            self._held.release()
        runtime.send_packet(wire)
        return wire

    def stop(self) -> None:
        """Set both velocities to zero (VEL 0, RVEL 0) at the normal deceleration; a
        `set_velocity` set-point is no longer held."""
        self._held.release()
        self._live().stop()

    def set_velocity(self, vel: float = 0.0, rvel: float = 0.0) -> tuple[int, int]:
        """Drive at `vel` mm/s (+ forward) and turn at `rvel` deg/s (+ left) from now on, without
        blocking: a held set-point, re-sent with the SIPs so that it outlives the firmware's
        watchdog, until it is changed (another `set_velocity`), `stop()`, a motion (`drive`,
        `turn`, `heading`), a motion command through `send`, or the end of the session (which
        stops the robot as always). Returns the (vel, rvel) held: above the robot's CONFIG maxima,
        limited to them (with a `RuntimeWarning`). `UsageError` for a value out of range."""
        self._live()  # (a closed handle holds nothing)
        return self._held.hold(vel, rvel, lambda m: warnings.warn(m, RuntimeWarning, stacklevel=4))

    def enable_motors(self, timeout: float = 1.0) -> None:
        """Enable the motors (ENABLE 1) and wait up to `timeout` seconds until a SIP shows them on.

        Raises `RobotRefused` if the e-stop is pressed (nothing is sent) or the motors stay off."""
        check_seconds(timeout, "timeout")
        self._live().enable_motors(timeout)

    def drive(self, distance: float | None = None, *, vel: float | None = None, rvel: float | None = None,
              duration: float | None = None, timeout: float | None = None, check: bool = True,
              until: Callable[[Sip], bool] | None = None) -> Motion:
        """Drive `distance` mm (+ forward), or at `vel` mm/s and `rvel` deg/s for `duration` seconds.

        Blocks until the motion ends, stops the robot, and returns the `Motion`. A distance is
        done when the robot comes to rest within max(20 mm, 2 %) of it. A stall, a bumper in the
        direction of travel, or (for a distance) `timeout` seconds passing first ends it early
        (so does coming to rest short of the goal: the time limit then ends it as `timeout`):
        `MotionIncomplete` then, or the `Motion` itself with `check=False`. Velocities above the
        robot's CONFIG maxima are limited to them (with a `RuntimeWarning`).

        `until(sip)`, asked of every SIP, ends the motion once it holds: done, with `stopped_by`
        `"until"` (e.g. `until=lambda _sip: robot.nearest(-20, 20).range_mm < 500`). With vel/rvel,
        `duration` (or else `timeout`) is then the longest it may take: passing it first is a
        `timeout`.

        `UsageError`, with nothing sent, for a timeout or duration that is not a finite number of
        seconds (0 or more, or None), for a session not opened, and while another motion is
        already running on this robot (one motion at a time)."""
        check_seconds(timeout, "timeout")
        check_seconds(duration, "duration")
        self._held.release()
        if distance is not None:
            if vel is not None or rvel is not None or duration is not None:
                raise UsageError("give a distance, or vel/rvel with a duration, not both")
            return self._move(Goal.distance(distance), timeout, check, until)
        if vel is None and rvel is None:
            raise UsageError("nothing to do: give a distance, or vel and/or rvel with a duration")
        if duration is None and until is not None:
            duration = timeout
        if duration is None:
            raise UsageError("vel/rvel need a duration (seconds)" if until is None else
                             "until needs a duration or a timeout (seconds): the longest the motion may take")
        return self._move(Goal.velocity(vel or 0.0, rvel or 0.0, duration=duration), timeout, check, until)

    def turn(self, degrees: float, *, timeout: float | None = None, check: bool = True) -> Motion:
        """Turn by `degrees` (+ left) and stop; done at rest within 5° of the turn; as `drive` for
        the result and errors."""
        self._held.release()
        return self._move(Goal.turn(degrees), timeout, check)

    def heading(self, degrees: float, *, timeout: float | None = None, check: bool = True) -> Motion:
        """Turn to the absolute heading `degrees` (odometry frame) and stop; done at rest within 5°
        of it; as `drive`."""
        self._held.release()
        return self._move(Goal.heading(degrees), timeout, check)

    def drive_to(self, x: float, y: float, heading: float | None = None, *, map: str | Path | None = None,
                 start: tuple[float, float, float] | None = None, timeout: float | None = None,
                 check: bool = True) -> Motion:
        """Go to the point (`x`, `y`) mm of the odometry frame (that of `pose`), stop within 50 mm
        of it, then turn to `heading` (degrees) if given; as `drive` for the result and errors.

        With a map known the route goes round its walls: `map` (a .map file, with `start` the
        pose of the odometry origin on it), else the simulator's own map. A goal in a wall or with
        no route to it raises `MotionIncomplete` before the robot moves; bad numbers, as `drive`'s,
        a `UsageError`."""
        from arosctl.runtime.goto import check_goal, drive_to, plan
        from arosctl.runtime.placement import map_frame

        check_goal(x, y, heading)
        check_seconds(timeout, "timeout")
        robot = self._live()
        walls = None
        if map is not None:
            from arosctl.maps import load_map

            walls = load_map(map)
        elif start is not None:
            raise UsageError("start goes with map (the pose of the odometry origin on that map)")
        frame = map_frame(robot, walls, start)
        route = plan(robot, x, y, frame)
        arrival = drive_to(robot, x, y, heading, frame=frame, route=route, timeout=timeout,
                           warn=lambda m: warnings.warn(m, RuntimeWarning, stacklevel=4))
        return arrival.motion.check() if check else arrival.motion

    def _move(self, goal: Goal, timeout: float | None, check: bool,
              until: Callable[[Sip], bool] | None = None) -> Motion:
        from arosctl.runtime.motion import perform

        motion = perform(self._live(), goal, timeout=timeout, until=until,
                         warn=lambda m: warnings.warn(m, RuntimeWarning, stacklevel=5))
        return motion.check() if check else motion

    def say(self, tune: str | Iterable[str]) -> None:
        """Play `tune`: `DURATION_MS:TONE` pairs or note names (`"C5:200 E5:200 G5:400"`), rests
        (`rest:100`); long tunes are split into SAY packets of 20 tones and timed. Returns when
        the last packet is sent. `UsageError` for a word that is not a tone."""
        from arosctl.protocol.tones import parse_tune, say_packets

        runtime = self._live()
        if not isinstance(tune, str) and not isinstance(tune, Iterable):
            raise UsageError(f"a tune is text or words, not {tune!r}")
        words = tune.split() if isinstance(tune, str) else list(tune)
        if not all(isinstance(w, str) for w in words):
            raise UsageError(f"a tune's words are text, not {words!r}")
        packets = say_packets(parse_tune(words))
        for i, (wire, seconds) in enumerate(packets):
            runtime.send_packet(wire)
            if i + 1 < len(packets) and runtime.wait_closed_or_lost(seconds):
                raise LinkLost(f"link lost: {runtime.lost}")

    # ---- what the robot reports --------------------------------------------------------------

    def sips(self, count: int | None = None, timeout: float | None = None) -> Iterator[Sip]:
        """New SIPs as they arrive: at most `count` of them, for at most `timeout` seconds
        (None: no limit). Raises `LinkLost` if the link goes, and `UsageError` (before the first
        SIP is waited for) for a count that is not a whole number ≥ 0, or a timeout that is not a
        finite number of seconds ≥ 0."""
        runtime = self._live()
        check_seconds(timeout, "timeout")
        if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 0):
            raise UsageError(f"count must be a whole number, 0 or more (or None), not {count!r}")
        return self._sips(runtime, count, timeout)

    @staticmethod
    def _sips(runtime: rt.LiveRobot, count: int | None, timeout: float | None) -> Iterator[Sip]:
        end = None if timeout is None else runtime.now() + timeout
        seen, n = runtime.sip_count, 0
        while count is None or n < count:
            left = 1.0 if end is None else end - runtime.now()
            if left <= 0:
                return
            try:
                sip = runtime.wait_for_sip(timeout=min(left, 1.0), newer_than=seen)
            except TimeoutError:
                continue
            seen = runtime.sip_count
            n += 1
            yield sip

    def on_sip(self, callback: Callable[[Sip], object]) -> Callable[[], None]:
        """Call `callback(sip)` for every SIP from now on; returns a function that unsubscribes.

        Callbacks get the SIPs in the order they came, one at a time, always from the session's I/O
        thread (never from the thread that calls `send` or `drive`). Keep them short, and do not
        block in them: while one runs, no SIP is read. What a callback raises:

        * an `Exception`: issued as a `RuntimeWarning` (`arosctl.runtime.robot.CallbackFailed`,
          whose `.error` is the exception); the session goes on;
        * `SystemExit` (`sys.exit()`) or `KeyboardInterrupt`: taken as the wish to end the script.
          It is raised in the main thread, as a Ctrl-C would be, so the `with` block unwinds with
          the panic stop (ESTOP, VEL 0, RVEL 0) and the safe close. The session keeps reading
          until then.

        If the I/O thread itself fails, the session is lost: `link_lost` says why, and every call
        raises `LinkLost`."""
        from arosctl.protocol.session import PacketReceived

        runtime = self._live()
        if not callable(callback):
            raise UsageError(f"the callback must be callable, not {callback!r}")

        def listener(ev: rt.RobotEvent) -> None:
            if isinstance(ev.event, PacketReceived) and isinstance(ev.event.decoded, Sip):
                callback(ev.event.decoded)

        return runtime.add_listener(listener)

    def sonar(self, timeout: float = 2.0) -> dict[int, int]:
        """Fresh sonar ranges, `{transducer: mm}`, read from the SIPs after this call until every
        transducer of the model has reported once (or `timeout` seconds have passed: then the
        ones that did). Sonar must be on (it is after OPEN; `send("SONAR", 1)` otherwise)."""
        check_seconds(timeout, "timeout")
        wanted = set(self.model.transducers)
        readings: dict[int, int] = {}
        for sip in self.sips(timeout=timeout):
            readings.update((i, r) for i, r in sip.sonar if i in wanted)
            if wanted <= set(readings):
                break
        return dict(sorted(readings.items()))

    def ranges(self, timeout: float = 1.0) -> list[Range]:
        """The latest reading of every transducer (number, bearing, range, age), gathered over the
        sonar cycle, since each SIP carries only the transducers fired since the last; waits up to
        `timeout` seconds for those that have not reported yet. The bearings are the model's
        (`robot.model.sonar_pose(i)`)."""
        return self._ring.ranges(timeout)

    def nearest(self, lo_deg: float, hi_deg: float, timeout: float = 1.0) -> Range | None:
        """The nearest latest return among the transducers whose bearing is in [`lo_deg`, `hi_deg`]
        (degrees, + left; `nearest(-20, 20)`: ahead, `nearest(160, -160)`: behind), or None if
        none there has reported (within `timeout` seconds, as `ranges`)."""
        return self._ring.nearest(lo_deg, hi_deg, timeout)

    def __repr__(self) -> str:
        ident = self._rt.identity
        who = f"{ident.name!r} ({ident.subclass})" if ident else "?"
        return f"<arosctl.Robot {who} on {self._rt.link.description}>"


# What ends a `set_velocity` set-point when sent through `Robot.send`.
MOTION_COMMANDS = frozenset({"VEL", "RVEL", "VEL2", "ROTATE", "MOVE", "HEAD", "DHEAD", "DCHEAD", "ESTOP", "STOP",
                             "ENABLE"})


def _command_name(command: str | int) -> str | None:
    from arosctl.protocol.command_table import lookup_name, lookup_number
    from arosctl.protocol.errors import UnknownCommand

    try:
        return (lookup_name(command) if isinstance(command, str) else lookup_number(command)).name
    except UnknownCommand:
        return None  # `send` says what is wrong with it


# ---- safety nets -----------------------------------------------------------------------------

_OPEN: weakref.WeakSet[Robot] = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    """A script that never closed its robot still stops it when the interpreter exits."""
    for robot in list(_OPEN):
        robot.close()


def _raise_on_termination() -> Callable[[], None]:
    """While a session is open, SIGTERM, SIGHUP and Ctrl-Z unwind like Ctrl-C (so `with` stops the
    robot), and Ctrl-C's handler is the runtime's, which also carries a callback's wish to end.

    Only signals still at their default action are taken (a script's own handler is left alone),
    and only from the main thread; the returned function puts the old handlers back."""
    from arosctl.runtime.signals import give_back, take_signals

    taken = take_signals()
    return lambda: give_back(taken)
