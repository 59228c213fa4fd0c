"""The latest sonar reading of every transducer, gathered across the sonar cycle.

Each SIP carries only the transducers fired since the one before (a 16-transducer ring takes
several SIPs to go round), so a control loop that wants "what is in front of me" has to gather
them. `SonarRing` is a robot listener that does: for each transducer its last range, when it came
and the transducer's bearing (the model's sonar pose), and `nearest(lo, hi)` for a sector.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

from arosctl.protocol.session import PacketReceived
from arosctl.protocol.sip import Sip
from arosctl.runtime.signals import waiting_on

if TYPE_CHECKING:
    from arosctl.protocol.models import RobotModel
    from arosctl.runtime.robot import LiveRobot, RobotEvent


class Range(NamedTuple):
    """One transducer's latest reading: its number (`transducer`), bearing (degrees, + left of
    straight ahead, as the model's `sonar_pose(i).heading_deg`), range (mm) and age (seconds since
    its SIP came)."""

    transducer: int
    angle_deg: float
    range_mm: int
    age_s: float


class SonarRing:
    """Listens to `robot` from construction until `close()`."""

    def __init__(self, robot: LiveRobot, clock: Callable[[], float] = time.monotonic) -> None:
        self._model: RobotModel = robot.model
        self._clock = clock
        self._lock = threading.Condition()
        self._latest: dict[int, tuple[int, float]] = {}
        self._angles = {i: pose.heading_deg for i in self._model.transducers
                        if (pose := self._model.sonar_pose(i)) is not None}
        if robot.latest_sip is not None:
            self._take(robot.latest_sip)
        self._remove = robot.add_listener(self._on_event)

    def close(self) -> None:
        self._remove()

    def _on_event(self, ev: RobotEvent) -> None:
        if isinstance(ev.event, PacketReceived) and isinstance(ev.event.decoded, Sip):
            self._take(ev.event.decoded)

    def _take(self, sip: Sip) -> None:
        now = self._clock()
        with self._lock:
            for index, rng in sip.sonar:
                if index in self._angles:
                    self._latest[index] = (rng, now)
            self._lock.notify_all()

    def ranges(self, timeout: float = 0.0) -> list[Range]:
        """Every transducer's latest reading, by number; waits up to `timeout` seconds for those that
        have not reported yet (a ring just switched on, or the first SIPs of a session)."""
        end = self._clock() + timeout
        with waiting_on(self._lock):
            while len(self._latest) < len(self._angles) and (left := end - self._clock()) > 0:
                self._lock.wait(min(left, 0.1))
            now = self._clock()
            return [Range(i, self._angles[i], rng, now - at) for i, (rng, at) in sorted(self._latest.items())]

    def nearest(self, lo_deg: float, hi_deg: float, timeout: float = 0.0) -> Range | None:
        """The shortest latest range among the transducers whose bearing is in [lo_deg, hi_deg]
        (going left from `lo_deg`: `nearest(160, -160)` is the sector behind); None if none has
        reported."""
        inside = [r for r in self.ranges(timeout) if in_sector(r.angle_deg, lo_deg, hi_deg)]
        return min(inside, key=lambda r: r.range_mm, default=None)


def in_sector(angle_deg: float, lo_deg: float, hi_deg: float) -> bool:
    """Whether `angle_deg` is in the sector from `lo_deg` left round to `hi_deg` (degrees)."""
    width = (hi_deg - lo_deg) % 360.0
    return (angle_deg - lo_deg) % 360.0 <= width or hi_deg - lo_deg >= 360.0
