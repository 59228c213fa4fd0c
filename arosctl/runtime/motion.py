"""Motions that block until they end: velocities for a time, a distance, a turn, a heading.

One implementation for every front end (the `drive` command, `run`, the shell and the Python
API). `perform(robot, goal)` sends the goal, resends velocity set-points before the firmware's
watchdog could trip, watches every SIP for a stall or a bumper in the direction of travel (the
motion stops at once then), always stops the robot at the end, and returns a `Motion` saying how
it ended. Whether the goal was reached is `Motion.completed`; callers that must not carry on
after a blocked motion raise `MotionIncomplete` (exit code 8 in the CLI).

One motion at a time per robot: a second `perform` while one runs (another thread, a callback)
is refused at once with `UsageError("a motion is already running")`, before anything is sent,
and the first goes on undisturbed. (Refused rather than preempting: two threads that both
believe they drive the robot is the mistake to report, not to resolve by who came last.)

A position goal is done only at its goal, within `DISTANCE_TOLERANCE_MM` or
`DISTANCE_TOLERANCE_FRACTION` of the distance (whichever is larger) and `TURN_TOLERANCE_DEG`
for a turn or a heading. A robot that comes to rest short of it without a stall is watched on
until the time limit, and then ends as `timeout`, not `done`.

Time is the robot's own clock (`LiveRobot.now`), so a test can drive a motion on a fake one.

Bumpers stop a motion only on the side it is driving towards: a robot backing away from the
wall it touched is not blocked by its front bumper.
"""

from __future__ import annotations

import math
import threading
import weakref
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

from arosctl.errors import BadArgument, LinkLost, MotionIncomplete, UsageError
from arosctl.protocol.odometry import Pose
from arosctl.protocol.sip import Sip
from arosctl.runtime.reached import already_there
from arosctl.runtime.readiness import ready_sip, refuse_unless_opened, refuse_unless_ready
from arosctl.runtime.robot import at_rest

if TYPE_CHECKING:
    from arosctl.protocol.config_packet import Config
    from arosctl.protocol.models import RobotModel
    from arosctl.runtime.robot import LiveRobot

__all__ = ["Goal", "Motion", "StopReason", "perform"]

StopReason = Literal["done", "time", "until", "stall", "bumper", "timeout"]
COMPLETED: frozenset[str] = frozenset({"done", "time", "until"})  # the goal was reached (until: its predicate held)
STOP_WAIT_S = 5.0  # how long the robot may take to report standing still after the stop
RESEND_S = 0.5  # ARIA resends motion commands at least every 500 ms
ALREADY_THERE_SIPS = 20  # a position goal that never moves the robot is done after 2 s of SIPs
POSITION_COMMANDS = {"distance": "MOVE", "turn": "DHEAD", "heading": "HEAD"}
# A heading set-point is reached the short way round, so DHEAD cannot ask for more than half a
# turn (270 is −90, 360 nothing). A larger turn is led by HEAD set-points at most this far ahead
# of the rotation so far (odometry's `turned_deg`), the last one the start heading plus the turn.
TURN_LEAD_DEG = 135
TURN_LEAD_STEP_DEG = 30  # the lead is renewed once the robot has caught up this much of it
TURN_TOLERANCE_DEG = 5.0  # a turn or heading at rest this close to its goal is done
DISTANCE_TOLERANCE_MM = 20.0  # a distance at rest this close to its goal is done …
DISTANCE_TOLERANCE_FRACTION = 0.02  # … or this fraction of the distance, if that is more


@dataclass(frozen=True)
class Goal:
    """What to do: set-points held for `duration_s`, or one position command (MOVE, DHEAD, HEAD).

    Build one with `Goal.velocity`, `Goal.distance`, `Goal.turn` or `Goal.heading`; each checks
    its values against the protocol's ranges before anything is sent (`BadArgument`)."""

    kind: Literal["velocity", "distance", "turn", "heading"]
    commands: tuple[tuple[str, int], ...]
    duration_s: float | None = None

    @classmethod
    def velocity(cls, vel: float = 0.0, rvel: float = 0.0, *, duration: float) -> Goal:
        """Drive at `vel` mm/s (+ forward) and `rvel` deg/s (+ left) for `duration` seconds."""
        if not _finite(duration) or duration <= 0:
            raise BadArgument(f"the duration must be a positive number of seconds, not {duration!r}")
        return cls._checked("velocity", (("VEL", _whole(vel, "vel")), ("RVEL", _whole(rvel, "rvel"))), duration)

    @classmethod
    def distance(cls, mm: float) -> Goal:
        """Drive `mm` millimetres straight (+ forward) in position mode (MOVE)."""
        return cls._checked("distance", (("MOVE", _whole(mm, "distance")),))

    @classmethod
    def turn(cls, degrees: float) -> Goal:
        """Turn by `degrees` relative to the current heading (+ left, DHEAD; more than half a turn is
        led by HEAD set-points, so that 360 turns once round)."""
        return cls._checked("turn", (("DHEAD", _whole(degrees, "turn")),))

    @classmethod
    def heading(cls, degrees: float) -> Goal:
        """Turn to the absolute heading `degrees` in the odometry frame (HEAD)."""
        return cls._checked("heading", (("HEAD", _whole(degrees, "heading")),))

    @classmethod
    def _checked(cls, kind: Any, commands: tuple[tuple[str, int], ...], duration: float | None = None) -> Goal:
        from arosctl.protocol.commands import encode

        for name, value in commands:
            encode(name, value)  # the range check, before any port is opened
        return cls(kind, commands, duration)

    def describe(self) -> str:
        """The goal in words, for messages: `drive 1500 mm`, `300 mm/s for 3 s`."""
        if self.kind == "velocity":
            v = dict(self.commands)
            speeds = [f"{v['VEL']} mm/s"] * bool(v["VEL"] or not v["RVEL"]) + [f"{v['RVEL']} deg/s"] * bool(v["RVEL"])
            return f"{' and '.join(speeds)} for {self.duration_s:g} s"
        (_name, value), = self.commands
        return {"distance": f"drive {value} mm", "turn": f"turn {value}°", "heading": f"turn to {value}°"}[self.kind]


@dataclass(frozen=True)
class Motion:
    """How a motion ended.

    `pose` is the odometry pose after the robot stopped; `distance_mm` the path driven during the
    motion and `turned_deg` the signed rotation (+ left); `stopped_by` one of `done` (position
    goal reached), `time` (velocity goal held for its duration), `until` (the caller's predicate
    held), `stall`, `bumper` or `timeout`;
    `stalled` whether a wheel stall was seen at all; `bumpers` the bumpers that were pressed
    (`front1`…, `rear1`…, numbered from bit 0)."""

    pose: Pose
    distance_mm: float
    duration_s: float
    stopped_by: StopReason
    stalled: bool
    bumpers: tuple[str, ...]
    goal: Goal | None = None
    turned_deg: float = 0.0  # the signed rotation during the motion (+ left), from odometry
    limit_s: float | None = None  # a position goal's time limit (--timeout, or the estimate)

    @property
    def completed(self) -> bool:
        """True when the goal was reached (`stopped_by` is `done` or `time`)."""
        return self.stopped_by in COMPLETED

    def why(self) -> str:
        """Why it ended early, in words (for `MotionIncomplete`)."""
        how = {"stall": "the wheels stalled", "bumper": "a bumper was hit", "timeout": "it timed out"}.get(
            self.stopped_by, self.stopped_by)
        hit = f" (bumpers: {', '.join(self.bumpers)})" if self.bumpers else ""
        goal = f" (goal: {self.goal.describe()})" if self.goal else ""
        turning = self.goal is not None and self.goal.kind in ("turn", "heading")
        done = f"{abs(self.turned_deg):.0f}°" if turning else f"{self.distance_mm:.0f} mm"
        if self.stopped_by == "timeout" and self.limit_s is not None:  # the stop takes its own time after the limit
            return f"it timed out at {self.limit_s:g} s and stopped after {done} and {self.duration_s:.1f} s{goal}"
        return f"{how} after {done} and {self.duration_s:.1f} s{goal}{hit}"

    def check(self) -> Motion:
        """Return self if the goal was reached; raise `MotionIncomplete` otherwise."""
        if not self.completed:
            raise MotionIncomplete(f"the motion did not complete: {self.why()}", motion=self)
        return self

    def to_json(self) -> dict[str, Any]:
        return {"x_mm": round(self.pose.x_mm, 1), "y_mm": round(self.pose.y_mm, 1),
                "th_deg": round(self.pose.th_deg, 2), "distance_mm": round(self.distance_mm, 1),
                "turned_deg": round(self.turned_deg, 2),
                "duration_s": round(self.duration_s, 3), "stopped_by": self.stopped_by,
                "stalled": self.stalled, "bumpers": list(self.bumpers)}


def limited(goal: Goal, config: Config | None) -> tuple[Goal, list[str]]:
    """`goal` with velocities above the robot's CONFIG maxima brought down to them, and a note each."""
    if goal.kind != "velocity" or config is None:
        return goal, []
    caps = {"VEL": (config.transvelmax_mm_s, "mm/s"), "RVEL": (config.rotvelmax_deg_s, "deg/s")}
    notes: list[str] = []
    out = []
    for name, value in goal.commands:
        cap, unit = caps[name]
        if cap and abs(value) > cap:
            new = int(math.copysign(cap, value))
            notes.append(f"{name.lower()} {value} {unit} is above the robot's maximum (CONFIG {cap} {unit}): "
                         f"limited to {new} {unit}")
            value = new
        out.append((name, value))
    return Goal(goal.kind, tuple(out), goal.duration_s), notes


def perform(robot: LiveRobot, goal: Goal, *, timeout: float | None = None,
            on_sip: Callable[[Sip], None] | None = None, warn: Callable[[str], None] | None = None,
            until: Callable[[Sip], bool] | None = None) -> Motion:
    """Run `goal` on a connected `robot`, stop it, and say how it ended.

    `timeout` bounds a position goal (default: estimated from its size); `on_sip` sees every SIP
    during the motion (progress displays); `warn` receives notes (velocity limited, no stop seen);
    `until(sip)`, asked of every SIP, ends the motion as done (`until`) once it holds; a velocity
    goal's duration is then a time limit, and passing it is a `timeout`. A position goal the robot
    is already at (`reached.already_there`) ends at once, sending nothing.
    Raises `UsageError` (a bad timeout, a session not opened, a motion already running) and
    `RobotRefused` (motors off, e-stop) before sending anything, and `LinkLost` if the link goes.
    Ctrl-C (or any exception) inside stops the robot before it propagates."""
    check_seconds(timeout, "timeout")
    refuse_unless_opened(robot)
    with _only_motion(robot):
        return _perform(robot, goal, timeout, on_sip, warn or (lambda _m: None), until)


def _perform(robot: LiveRobot, goal: Goal, timeout: float | None, on_sip: Callable[[Sip], None] | None,
             say: Callable[[str], None], until: Callable[[Sip], bool] | None = None) -> Motion:
    goal, notes = limited(goal, robot.config)
    for note in notes:
        say(note)
    sip = ready_sip(robot)
    refuse_unless_ready(sip)
    start = robot.pose
    assert start is not None  # a SIP has arrived, so odometry has a pose
    t0 = robot.now()
    if until is None and at_rest(sip) and already_there(goal, start):
        return Motion(start, 0.0, robot.now() - t0, "done", False, (), goal, 0.0, None)
    watch = _Watch(robot, goal, on_sip, until)
    limit: float | None = None
    with stopping(robot, say):
        if goal.kind == "velocity":
            stopped_by = watch.hold(goal, t0)
        else:
            (name, value), = goal.commands
            limit = timeout if timeout is not None else estimate_s(goal, robot.config)
            reached = _reached(robot, goal, start)
            if goal.kind == "turn" and abs(value) > TURN_LEAD_DEG:
                stopped_by = watch.led_turn(value, start, t0 + limit, reached)
            else:
                watch.send(name, value)
                stopped_by = watch.until_still(t0 + limit, reached)
    pose = robot.pose
    assert pose is not None
    return Motion(pose, pose.distance_mm - start.distance_mm, robot.now() - t0, stopped_by,
                  watch.stalled, tuple(sorted(watch.bumpers)), goal, pose.turned_deg - start.turned_deg, limit)


@contextmanager
def stopping(robot: LiveRobot, say: Callable[[str], None]) -> Iterator[None]:
    """Around a motion's commands: the robot is stopped at the end whatever happens, then waited
    for at rest (said if it does not report so in STOP_WAIT_S); a lost link is `LinkLost`."""
    try:
        yield
    except LinkLost:
        # No hint of the watchdog here: the session's close says what became of the robot, once.
        raise LinkLost(f"link lost while driving: {robot.lost or 'the session closed'}") from None
    finally:
        if robot.lost is None:
            try:
                robot.stop()
            except LinkLost:
                pass
    if robot.lost is not None:
        raise LinkLost(f"link lost while driving: {robot.lost}")
    try:
        robot.wait_for_sip(at_rest, STOP_WAIT_S)
    except TimeoutError:
        say(f"the robot did not report a stop within {STOP_WAIT_S:g} s")


def check_seconds(value: float | None, what: str) -> None:
    """`UsageError` unless `value` is None or a finite number of seconds, zero or more."""
    if value is None:
        return
    if isinstance(value, bool) or not _finite(value) or value < 0:
        raise UsageError(f"{what} must be a finite number of seconds, 0 or more (or None), not {value!r}")


def tolerance_mm(distance_mm: float) -> float:
    """How close to a distance goal the robot must come to rest for it to be done."""
    return max(DISTANCE_TOLERANCE_MM, DISTANCE_TOLERANCE_FRACTION * abs(distance_mm))


def _reached(robot: LiveRobot, goal: Goal, start: Pose) -> Callable[[], bool]:
    """Whether the robot, by odometry, is within the goal's tolerance now."""
    (_name, value), = goal.commands
    th0 = math.radians(start.th_deg)

    def reached() -> bool:
        pose = robot.pose
        assert pose is not None
        if goal.kind == "distance":  # along the start heading: MOVE drives straight
            along = (pose.x_mm - start.x_mm) * math.cos(th0) + (pose.y_mm - start.y_mm) * math.sin(th0)
            return abs(along - value) <= tolerance_mm(value)
        if goal.kind == "turn":
            return abs(pose.turned_deg - start.turned_deg - value) <= TURN_TOLERANCE_DEG
        return abs((pose.th_deg - value + 180.0) % 360.0 - 180.0) <= TURN_TOLERANCE_DEG

    return reached


_RUNNING: weakref.WeakSet[LiveRobot] = weakref.WeakSet()  # the robots a motion is running on
_RUNNING_LOCK = threading.Lock()


@contextmanager
def _only_motion(robot: LiveRobot) -> Iterator[None]:
    with _RUNNING_LOCK:
        if robot in _RUNNING:
            raise UsageError("a motion is already running",
                             "wait for it to end: one motion at a time per robot (robot.stop() may be called)")
        _RUNNING.add(robot)
    try:
        yield
    finally:
        with _RUNNING_LOCK:
            _RUNNING.discard(robot)


only_motion = _only_motion  # the guard, for the runtime's other motions (goto: drive --to)


def estimate_s(goal: Goal, config: Config | None) -> float:
    """A generous time limit for a position goal: three times its length at a moderate speed."""
    (_name, value), = goal.commands
    if goal.kind == "distance":
        speed = max(100.0, float(config.transvelmax_mm_s if config and config.transvelmax_mm_s else 400))
        return 5.0 + 3.0 * abs(value) / min(speed, 500.0)
    return 5.0 + 3.0 * abs(value) / 30.0


def bumper_names(sip: Sip, model: RobotModel) -> set[str]:
    """The bumpers a SIP shows pressed, as `front1`… and `rear1`… (bit 0 first)."""
    names = set()
    for side, bits, count in (("front", sip.front_bumper_bits, model.num_front_bumpers),
                              ("rear", sip.rear_bumper_bits, model.num_rear_bumpers)):
        for i in range(max(count, bits.bit_length())):
            if bits >> i & 1:
                names.add(f"{side}{i + 1}")
    return names


class _Watch:
    """Sends the goal's commands and reads each new SIP for the end of the motion."""

    def __init__(self, robot: LiveRobot, goal: Goal, on_sip: Callable[[Sip], None] | None,
                 until: Callable[[Sip], bool] | None = None) -> None:
        self.robot, self.on_sip, self.until = robot, on_sip, until
        self.seen = self.sent_at_sip = robot.sip_count  # SIPs counted from the start of the motion
        self.stalled = False
        self.bumpers: set[str] = set()
        moves = dict(goal.commands).get("VEL", dict(goal.commands).get("MOVE", 0))
        self.ahead = "front" if moves > 0 else "rear" if moves < 0 else None  # turns stop on stalls only

    def send(self, name: str, value: int) -> None:
        self.robot.send(name, value)

    def next_sip(self, until: float) -> Sip | None:
        """The next SIP before the monotonic time `until`, or None."""
        left = until - self.robot.now()
        if left <= 0:
            return None
        try:
            sip = self.robot.wait_for_sip(timeout=left, newer_than=self.seen)
        except TimeoutError:
            return None
        self.seen = self.robot.sip_count
        if self.on_sip is not None:
            self.on_sip(sip)
        return sip

    def blocked(self, sip: Sip) -> StopReason | None:
        """`until` once its predicate holds; `stall` or `bumper` when this SIP shows the robot blocked."""
        if self.until is not None and self.until(sip):
            return "until"
        hit = bumper_names(sip, self.robot.model)
        self.bumpers |= hit
        if sip.left_stall or sip.right_stall:
            self.stalled = True
            return "stall"
        if self.ahead is not None and any(b.startswith(self.ahead) for b in hit):
            return "bumper"
        return None

    def hold(self, goal: Goal, t0: float) -> StopReason:
        """Velocity goal: resend the set-points every RESEND_S until the time is up or blocked."""
        end = t0 + (goal.duration_s or 0.0)
        resend = 0.0
        while (now := self.robot.now()) < end:
            if now >= resend:
                for name, value in goal.commands:
                    self.send(name, value)
                resend = now + RESEND_S
            sip = self.next_sip(min(end, resend))
            if sip is not None and (reason := self.blocked(sip)):
                return reason
        return "time" if self.until is None else "timeout"

    def led_turn(self, degrees: int, start: Pose, deadline: float, reached: Callable[[], bool]) -> StopReason:
        """A turn of more than TURN_LEAD_DEG: HEAD set-points that stay at most that far ahead of
        the rotation so far, until the last (start heading + `degrees`) is sent and reached."""
        sign, total = (1 if degrees > 0 else -1), abs(degrees)
        lead = 0.0  # how far round (unsigned, from the start) the set-point sent last is

        def turned() -> float:
            pose = self.robot.pose
            assert pose is not None
            return sign * (pose.turned_deg - start.turned_deg)

        def next_setpoint() -> bool:
            nonlocal lead
            so_far = turned()
            if lead >= total or (lead > 0.0 and lead - so_far >= TURN_LEAD_DEG - TURN_LEAD_STEP_DEG):
                return False
            lead = min(float(total), max(so_far, 0.0) + TURN_LEAD_DEG)
            self.send("HEAD", round((start.th_deg + sign * lead + 180.0) % 360.0 - 180.0))
            return True

        def settled(_moved: bool) -> bool:
            return lead >= total

        next_setpoint()
        return self.until_still(deadline, reached, settled, next_setpoint)

    def until_still(self, deadline: float, reached: Callable[[], bool], settled: Callable[[bool], bool] | None = None,
                    next_setpoint: Callable[[], bool] | None = None) -> StopReason:
        """Position goal: until the robot is blocked, time is up, or a SIP shows it at rest within
        the goal's tolerance (`reached`) and `settled(moved)`: by default, once it has moved or has
        shown it had nowhere to go. At rest short of the goal is not done: the watch goes on, and
        ends at the deadline. `next_setpoint`, called after each SIP, says whether it sent a new
        goal: the motion that counts is then the one after it."""
        moved = False
        while self.robot.now() < deadline:
            sip = self.next_sip(min(deadline, self.robot.now() + 0.5))
            if sip is None:
                continue
            if reason := self.blocked(sip):
                return reason
            if not at_rest(sip):
                moved = True
            elif (settled(moved) if settled else moved or self.seen - self.sent_at_sip > ALREADY_THERE_SIPS) and reached():
                return "done"
            if next_setpoint is not None and next_setpoint():
                moved = False
        return "timeout"


def _finite(x: float) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _whole(x: float, what: str) -> int:
    if not _finite(x):
        raise BadArgument(f"{what} must be a finite number, not {x!r}")
    return round(x)
