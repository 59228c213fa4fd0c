"""The runtime's `LiveRobot` over the simulated firmware in memory, on a fake clock that moves only
while the test's thread waits (h11's ConnectionPair, with the runtime's I/O thread between).

`LockstepLink` is a `Link` whose far end is a `SimFirmware`, and whose `clock` is the one the
`LiveRobot` is given. Simulated time moves in the I/O thread's `read`, and only once the thread
driving the robot (the test's) has looked at the clock since the last step and is blocked in a
wait: so a motion sees every SIP as it would in real time, however loaded the machine, and a
30 s drive takes what computing it takes. No socket, no subprocess, no sleep.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import arosctl
from arosctl.links.base import LinkClosed
from arosctl.protocol.models import get_model
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.robot import LiveRobot
from arosctl.sim.firmware import SimFirmware
from arosctl.sim.world import World, builtin_world

_WAITS = {threading.Condition.wait.__code__, threading.Event.wait.__code__}


class LockstepLink:
    description = "lockstep sim (in memory)"
    baud_matters = False
    no_sync_hint = "the in-memory simulator always answers"

    def __init__(self, firmware: SimFirmware) -> None:
        """The thread that makes the link drives the robot (the test's)."""
        self.firmware = firmware
        self.now = 0.0
        self.received: list[bytes] = []  # every write, as it reached the firmware
        self._driver = threading.current_thread().ident
        self._cond = threading.Condition()
        self._driver_ran = True  # the driver looked at the clock since the last step
        self._closed = self._cancelled = False

    def clock(self) -> float:
        if threading.get_ident() == self._driver:
            with self._cond:
                self._driver_ran = True
                self._cond.notify_all()
        return self.now

    def _driver_waits(self) -> bool:
        """A thread blocked in a wait has that wait's frame on top (its lock's acquire is C code)."""
        frame = sys._current_frames().get(self._driver)
        return frame is not None and frame.f_code in _WAITS

    def read(self, max_bytes: int, timeout: float) -> bytes:
        with self._cond:
            if self._closed:
                raise LinkClosed("the lockstep link is closed")
            if not self._cancelled:
                if self._driver_ran and self._driver_waits():
                    self._driver_ran = False
                    # To the next SIP, even past the session's keep-alive (by less than a SIP's 100 ms):
                    # each step then wakes the driver, which would otherwise wait out its poll.
                    deadline = self.firmware.next_deadline()
                    self.now = self.now + max(timeout, 0.001) if deadline is None else max(self.now, deadline)
                    self.firmware.advance(self.now)
                else:
                    self._cond.wait(0.002)  # the driver is busy: let it run, then look again
            self._cancelled = False
            return self.firmware.data_to_send()

    def write(self, data: bytes) -> None:
        with self._cond:
            if self._closed:
                raise LinkClosed("the lockstep link is closed")
            self.received.append(bytes(data))
            self.firmware.receive_data(bytes(data), self.now)

    def cancel_read(self) -> None:
        with self._cond:
            self._cancelled = True
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            if not self._closed:
                self.firmware.client_gone()
            self._closed = True

    def discard_input(self) -> None:
        self.firmware.data_to_send()

    def set_baud(self, baud: int) -> None:
        """A memory link has no baud rate."""


def firmware(model: str = "p3dx-sh", world: World | None = None,
             start: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> SimFirmware:
    return SimFirmware(get_model(model), world or builtin_world(), start=start, now=0.0, seed=1)


@contextmanager
def runtime_robot(far_end: SimFirmware | LockstepLink | None = None, *, open_session: bool = True) -> Iterator[LiveRobot]:
    """A connected runtime `LiveRobot` over `far_end` (a firmware, or a link to one, to look at what it
    received; default: a p3dx-sh in the built-in room), closed after."""
    link = far_end if isinstance(far_end, LockstepLink) else LockstepLink(far_end or firmware())
    robot = LiveRobot(link, SessionOptions(open_session=open_session), clock=link.clock, wall=link.clock)
    with robot:
        robot.connect(timeout=5.0)
        yield robot


@contextmanager
def api_robot(far_end: SimFirmware | LockstepLink | None = None, *,
              open_session: bool = True) -> Iterator[arosctl.Robot]:
    """The public `arosctl.Robot` over the same in-memory simulator."""
    with runtime_robot(far_end, open_session=open_session) as runtime, arosctl.Robot(runtime) as robot:
        yield robot
