"""A velocity set-point the caller holds (`LiveRobot.set_velocity` of the Python API): VEL and RVEL,
re-sent with the SIPs at least every `motion.RESEND_S`, as ARIA does and as a motion does, until
it is changed or released (a stop, a motion, any other motion command, the session's close).

A control loop then sets what it wants when it changes its mind, not on every SIP: what keeps
the robot going is here, and what stops it is every way out of the session, as always.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from arosctl.errors import LinkLost
from arosctl.protocol.session import PacketReceived
from arosctl.protocol.sip import Sip
from arosctl.runtime.motion import RESEND_S, Goal, limited

if TYPE_CHECKING:
    from arosctl.runtime.robot import LiveRobot, RobotEvent


class HeldVelocity:
    def __init__(self, robot: LiveRobot, clock: Callable[[], float] = time.monotonic) -> None:
        self._robot, self._clock = robot, clock
        # Re-entrant: a send from the listener may deliver events, and so call the listener again.
        # Held across each check-and-send, so that once `release` returns no resend can follow it
        # (a stop sent next is the last word).
        self._lock = threading.RLock()
        self._setpoint: tuple[tuple[str, int], ...] | None = None
        self._sent_at = 0.0
        self._remove: Callable[[], None] | None = None

    @property
    def setpoint(self) -> tuple[int, int] | None:
        """(vel mm/s, rvel deg/s) held now, or None."""
        held = self._setpoint
        return None if held is None else (held[0][1], held[1][1])

    def hold(self, vel: float, rvel: float, warn: Callable[[str], None]) -> tuple[int, int]:
        """Send VEL `vel` and RVEL `rvel` now (range-checked, limited to the robot's CONFIG maxima
        with a note to `warn`) and keep them; returns what is held."""
        goal, notes = limited(Goal.velocity(vel, rvel, duration=1.0), self._robot.config)
        for note in notes:
            warn(note)
        with self._lock:
            self._setpoint = goal.commands
            if self._remove is None:
                self._remove = self._robot.add_listener(self._on_event)
            self._send(goal.commands)
        held = self.setpoint
        assert held is not None
        return held

    def release(self) -> None:
        """Hold nothing any more (what the robot was last told stands until the caller's next command)."""
        with self._lock:
            self._setpoint = None
            remove, self._remove = self._remove, None
        if remove is not None:
            remove()

    def _send(self, commands: tuple[tuple[str, int], ...]) -> None:
        self._sent_at = self._clock()
        for name, value in commands:
            self._robot.send(name, value)

    def _on_event(self, ev: RobotEvent) -> None:
        if not (isinstance(ev.event, PacketReceived) and isinstance(ev.event.decoded, Sip)):
            return
        with self._lock:
            held = self._setpoint
            if held is None or self._clock() - self._sent_at < RESEND_S:
                return
            try:
                self._send(held)
            except LinkLost:
                self.release()  # nothing reaches the robot now; its watchdog stops it
