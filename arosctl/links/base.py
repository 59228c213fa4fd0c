"""The one interface every transport offers to the runtime."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from arosctl.errors import PortError

SERIAL_HINT = "is the robot on? right baud (--baud, or --baud auto)? another client attached?"
SERVER_HINT = "is the simulator or bridge running and serving a robot on that port? another client attached?"


class Link(Protocol):
    """A byte pipe to a robot. `read` returns b"" on timeout and raises `LinkClosed` at EOF.

    A link describes itself, so nothing above this package asks what kind it is: what it is
    (`description`), whether its baud rate must match the robot's (`baud_matters`: a real serial
    line, where `--baud auto` scans), and what to suggest when no robot answers on it. A link
    that needs pacing between packets (a serial line) does it inside `write`.

    A link may also offer `cancel_read()` (pyserial's name): a `read` waiting in another thread
    returns at once. The session's I/O thread is stopped so on close, rather than by waiting
    out its read's timeout on a robot that has gone quiet after CLOSE."""

    description: str  # what was opened, for messages and `--json` output
    target: str  # what `--port` opens this link again (a shell reconnects by it; never parsed from the description)
    baud_matters: bool
    no_sync_hint: str

    def read(self, max_bytes: int, timeout: float) -> bytes: ...

    def write(self, data: bytes) -> None: ...

    def close(self) -> None: ...

    def discard_input(self) -> None: ...

    def set_baud(self, baud: int) -> None: ...


class LinkClosed(Exception):
    """The other end closed the link (EOF, socket closed, device unplugged)."""


class HungUp(LinkClosed):
    """The other end closed the connection in good order (EOF), rather than failing."""


class LinkBusy(LinkClosed):
    """The robot's server hung up at once: another client holds the robot."""

    def __init__(self, message: str, line: bytes = b"") -> None:
        super().__init__(message)
        self.line = line  # the refusal as it came: a proxy passes it on to its own client

    def as_error(self) -> PortError:
        """What a command reports: the port could not be opened (exit 3), and what to do."""
        from arosctl.errors import PortError

        return PortError(str(self), "wait until it disconnects, or use another robot")


# A simulator (ours) says this as the very first bytes of a connection it refuses because
# another client holds the robot, followed by that client's HOST:PORT and CRLF, then hangs up.
# No robot's stream can start so: packets begin with FA FB.
BUSY_PREFIX = b"AROS-BUSY another client holds"


def host_port(host: str, port: int) -> str:
    """`HOST:PORT` as `--port` reads it back: an IPv6 address in brackets (`[::1]:8101`)."""
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def check_busy(first: bytes) -> None:
    """Raise `LinkBusy` if `first`, the first bytes of a connection, are a refusal."""
    if first.startswith(BUSY_PREFIX):
        holder = first[len(BUSY_PREFIX):].split(b"\r", 1)[0].strip().decode("ascii", "replace")
        raise LinkBusy(f"robot busy: another client holds {holder}", first.split(b"\n", 1)[0] + b"\n")


class ReadCanceller:
    """What a link that waits in `select` adds to the descriptors it waits on, so that
    `cancel()` from another thread ends the wait (a socket pair: it works with select anywhere)."""

    def __init__(self) -> None:
        import socket

        self._r, self._w = socket.socketpair()
        self._r.setblocking(False)
        self._w.setblocking(False)

    def fileno(self) -> int:
        return self._r.fileno()

    def cancel(self) -> None:
        try:
            self._w.send(b"x")
        except OSError:  # already woken (the pair is full) or closed: nothing to wake
            pass

    def clear(self) -> None:
        """Called when the wait ended on this: the next wait waits again."""
        try:
            while self._r.recv(64):
                pass
        except OSError:
            pass

    def close(self) -> None:
        self._r.close()
        self._w.close()
