"""Simulated time: the wall clock times a speed factor, slipping when the host cannot keep up.

The simulator computes its world in fixed steps up to the clock's time. If the host computes
more slowly than the clock runs (a high `speed`, a slow or loaded machine, a paused process),
catching up takes longer than the time it makes up, and the next catch-up longer still: the
simulator then never again answers its clients, and a command waiting for it cannot be ended.
So a world that is more than `MAX_LAG_S` behind makes the clock slip back to it: simulated time
then passes more slowly than asked, as fast as this machine can compute it, and nothing jumps.
"""

from __future__ import annotations

import math
import time

from arosctl.errors import BadArgument

MAX_LAG_S = 0.25  # simulated seconds the world may be behind the clock before the clock slips
MIN_SPEED, MAX_SPEED = 0.01, 100.0
# A client's keep-alive comes every 0.4 s of real time; the robot's watchdog waits 2 s of
# simulated time. Above this speed the watchdog is the shorter, and stops motions between commands.
WATCHDOG_SAFE_SPEED = 5.0


def check_speed(speed: float, name: str = "--speed") -> float:
    """The speed factor, or a usage error (one range for `arosctl sim` and `sim://`)."""
    if not (math.isfinite(speed) and MIN_SPEED <= speed <= MAX_SPEED):
        raise BadArgument(f"{name} must be a number from {MIN_SPEED:g} to {MAX_SPEED:g}, not {speed:g}",
                          f"above {WATCHDOG_SAFE_SPEED:g} the robot's watchdog (2 s of simulated time) is shorter "
                          "than a client's keep-alive, and stops motions between commands")
    return speed


class SimClock:
    """Simulation time: wall time since start × speed, slipping when the world falls behind."""

    def __init__(self, speed: float = 1.0) -> None:
        self.speed = speed
        self._t0 = time.monotonic()
        self.slipped_s = 0.0  # simulated time given up so far, because the host could not keep up

    def now(self) -> float:
        return (time.monotonic() - self._t0) * self.speed

    def wall_delay(self, sim_seconds: float) -> float:
        return max(0.0, sim_seconds / self.speed)

    def keep_up(self, done: float) -> float:
        """The time to compute the world up to, given that it is computed up to `done`: now, or
        at most `MAX_LAG_S` ahead of `done`, the clock slipping by the rest."""
        now = self.now()
        behind = now - done - MAX_LAG_S
        if behind <= 0:
            return now
        self._t0 += behind / self.speed
        self.slipped_s += behind
        return done + MAX_LAG_S
