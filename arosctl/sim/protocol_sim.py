"""pyserial URL handler for the in-process simulator (pyserial finds it as `protocol_sim` in
`arosctl.sim`, a package the runtime adds to `links.serial_link.URL_HANDLER_PACKAGES`).

URL format::

    sim://[MODEL][?map=FILE&start=X,Y,TH|outside|random&seed=N&speed=FACTOR&name=NAME&compat=amrisim&odometry_error=X,Y,TH]

    sim://                 a p3dx-sh in the built-in room
    sim://p3at-sh?map=office.map&speed=4

The simulated firmware runs inside `read()`/`write()`: time advances with the wall clock (times
`speed`), a reader blocks until the firmware has bytes or the timeout passes, and a writer wakes
it so replies are immediate. No thread is started. A map whose index takes more than a second
says so to the callback `progress_to` names while the port opens (the runtime's, which may write
to stderr; the simulator does not).
"""

from __future__ import annotations

import threading
import time
import urllib.parse
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import serial
from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from arosctl.errors import BadArgument

_progress: Callable[[str], None] | None = None  # who hears of a slow map load, while a port opens


@contextmanager
def progress_to(say: Callable[[str], None]) -> Iterator[None]:
    """Within this block a sim:// port that opens tells `say` of a map index that takes a while."""
    global _progress
    before, _progress = _progress, say
    try:
        yield
    finally:
        _progress = before


class Serial(SerialBase):  # type: ignore[misc]
    def open(self) -> None:
        if self._port is None:
            raise SerialException("sim:// needs a URL")
        if self._is_open_flag():
            raise SerialException("port already open")
        # A mistake in the URL raises arosctl's own error (a bad model or value: usage; an unreadable
        # map: a bad file), so sim://… fails as the same mistake does given to `arosctl sim`.
        from arosctl.sim.clock import SimClock

        self._firmware, speed = _build(str(self._port))
        from arosctl.sim.factory import start_lines

        self.notes = tuple(start_lines(self._firmware, "the robot", self._firmware.start_reason))
        self._clock = SimClock(speed)
        self._buf = bytearray()
        self._cond = threading.Condition()
        self._cancelled = False
        self.is_open = True

    def _is_open_flag(self) -> bool:
        return bool(getattr(self, "is_open", False))

    @property
    def firmware(self) -> Any:
        return self._firmware

    def _now(self) -> float:
        return self._clock.now()

    def _pump(self) -> None:
        fw = self._firmware
        self._clock.advance([fw])  # a bounded catch-up, while the lock is held
        self._buf += fw.data_to_send()
        fw.log.clear()

    def close(self) -> None:
        if self.is_open:
            self._firmware.client_gone()
        self.is_open = False

    def _reconfigure_port(self) -> None:
        """A simulated line has no baud rate or framing to set."""

    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        with self._cond:
            self._pump()
            return len(self._buf)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise PortNotOpenError()
        end = None if self._timeout is None else time.monotonic() + self._timeout
        with self._cond:
            while True:
                self._pump()
                if len(self._buf) >= size or (self._buf and end is not None and time.monotonic() >= end):
                    break
                if self._cancelled:
                    break
                wait = 0.05
                deadline = self._firmware.next_deadline()
                if deadline is not None:
                    wait = min(wait, self._clock.wall_delay(deadline - self._now()) + 0.001)
                if end is not None:
                    left = end - time.monotonic()
                    if left <= 0:
                        break
                    wait = min(wait, left)
                self._cond.wait(wait)
            self._cancelled = False
            data = bytes(self._buf[:size])
            del self._buf[:size]
            return data

    def cancel_read(self) -> None:
        """A `read` waiting in another thread returns now with what it has (pyserial's API)."""
        with self._cond:
            self._cancelled = True
            self._cond.notify_all()

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        with self._cond:
            self._clock.advance([self._firmware])
            self._firmware.receive_data(bytes(data), self._firmware.time)
            self._pump()
            self._cond.notify_all()
        return len(data)

    def reset_input_buffer(self) -> None:
        with self._cond:
            self._buf.clear()

    def reset_output_buffer(self) -> None:
        pass

    def flush(self) -> None:
        pass


def _build(url: str) -> tuple[Any, float]:
    from arosctl.sim.factory import load_world, make_robot

    parts = urllib.parse.urlsplit(url)
    if parts.scheme != "sim":
        raise SerialException(f"expected sim://, got {url!r}")
    spec, speed = parse_sim_url(url)
    return make_robot(spec, now=0.0, world=load_world(spec.map_file, _progress)), speed


def parse_sim_url(url: str) -> tuple[Any, float]:
    """The robot a `sim://` URL describes (a `SimSpec`) and its speed factor. Raises arosctl's own
    error for a mistake, the same one `arosctl sim` gives; a command checks its port with this
    before it says or opens anything. (The map file is read when the robot is built; here it is
    only opened.)"""
    from arosctl.maps import check_readable
    from arosctl.protocol.models import DEFAULT_MODEL, get_model
    from arosctl.sim.factory import SimSpec, parse_compat, parse_odometry_error, parse_start

    parts = urllib.parse.urlsplit(url)
    model = (parts.netloc or parts.path.strip("/") or DEFAULT_MODEL).lower()
    get_model(model)
    query = dict(urllib.parse.parse_qsl(parts.query))
    known = {"map", "start", "seed", "speed", "name", "compat", "odometry_error"}
    unknown = set(query) - known
    if unknown:
        raise BadArgument(f"unknown sim:// option(s): {', '.join(sorted(unknown))}",
                          f"known: {', '.join(sorted(known))}")
    try:
        speed = float(query.get("speed", "1"))
        seed = int(query["seed"]) if "seed" in query else None
    except ValueError as exc:
        raise BadArgument(f"bad sim:// option: {exc}") from None
    from arosctl.sim.clock import check_speed

    check_speed(speed, "sim:// speed")
    if query.get("map"):
        check_readable(query["map"])
    spec = SimSpec(model=model, map_file=query.get("map"), start=parse_start(query.get("start")), seed=seed,
                   name=query.get("name"), compat=parse_compat(query.get("compat")),
                   odometry_error=parse_odometry_error(query.get("odometry_error")))
    return spec, speed


__all__ = ["Serial", "serial"]
