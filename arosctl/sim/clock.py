"""Simulated time: the wall clock times a speed factor, slipping when the host cannot keep up.

The simulator computes its world in fixed steps up to the clock's time. If the host computes
more slowly than the clock runs (a high `speed`, a slow or loaded machine, a paused process),
catching up takes longer than the time it makes up, and the next catch-up longer still: the
simulator then never again answers its clients, and a command waiting for it cannot be ended.
So a catch-up that has taken `BUDGET_S` of wall time makes the clock slip back to where the world
is: simulated time then passes more slowly than asked, as fast as this machine can compute it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

from arosctl.errors import BadArgument

CHUNK_S = 0.1  # simulated seconds computed between two looks at the wall clock
BUDGET_S = 0.05  # wall seconds one catch-up may take before the clock slips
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

    def advance(self, robots: Sequence[Any]) -> float:
        """Compute `robots` (each with `.time` and `.advance(t)`) up to now, and return the time
        reached. A catch-up is made in pieces of `CHUNK_S`; once it has taken `BUDGET_S` of wall
        time the clock slips to where the world is, so that no call computes without end. A world
        that was merely waited for (a select's timeout) catches up in one go, slipping nothing."""
        started = time.monotonic()
        while True:
            now = self.now()
            done = float(min(r.time for r in robots))
            if now - done <= CHUNK_S:
                for r in robots:
                    r.advance(now)
                return now
            target = done + CHUNK_S
            for r in robots:
                r.advance(target)
            if time.monotonic() - started > BUDGET_S:
                behind = self.now() - target  # the clock ran on while the world was computed
                self._t0 += behind / self.speed
                self.slipped_s += behind
                return target
