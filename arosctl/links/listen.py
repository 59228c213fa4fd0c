"""The other end of a link: wait for one client on HOST:PORT or on a new pty, and give it back as
a `Link` (what `sniff --listen` and `replay --serve` serve on). The simulator's server, which
keeps many robots and clients in one loop, and the tests' robots set up their sockets and ptys
with the same two functions, `listening_socket` and `open_pty`.

A pty is ready at once: its path is where the client opens it, and its master side is the link.
The slave side stays open here for the pty's lifetime, so a client that closes and reopens the
device does not end the link.
"""

from __future__ import annotations

import os
import select
import socket

from arosctl.errors import CannotOpen
from arosctl.links.base import SERVER_HINT, Link, LinkClosed
from arosctl.links.tcp import TcpLink


def listening_socket(host: str, port: int, backlog: int = 1) -> socket.socket:
    """A TCP socket bound to HOST:PORT (port 0: the system picks one) and listening; OSError if
    the address is taken or not ours."""
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
        sock.listen(backlog)
    except OSError:
        sock.close()
        raise
    return sock


def open_pty() -> tuple[int, int, str]:
    """A new pty in raw mode: (master fd, slave fd, the path a client opens)."""
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    return master, slave, os.ttyname(slave)


class PtyLink:
    """The master side of a pty a client opens by path."""

    kind = "pty"
    baud_matters = False
    no_sync_hint = SERVER_HINT

    def __init__(self) -> None:
        self._master, self._slave, self.path = open_pty()
        self.description = self.path
        self._closed = False

    def fileno(self) -> int:
        return self._master

    def read(self, max_bytes: int, timeout: float) -> bytes:
        if self._closed:
            raise LinkClosed("link closed")
        ready, _, _ = select.select([self._master], [], [], max(0.0, timeout))
        if not ready:
            return b""
        try:
            return os.read(self._master, max_bytes)
        except OSError:  # no client has the device open just now
            return b""

    def write(self, data: bytes) -> None:
        if self._closed:
            raise LinkClosed("link closed")
        try:
            os.write(self._master, data)
        except OSError as exc:
            raise LinkClosed(f"cannot write to {self.path}: {exc.strerror or exc}") from exc

    def discard_input(self) -> None:
        while select.select([self._master], [], [], 0)[0]:
            try:
                if not os.read(self._master, 65536):
                    return
            except OSError:
                return

    def set_baud(self, baud: int) -> None:
        """The client sets the pty's speed; this end has nothing to do."""

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for fd in (self._master, self._slave):
            os.close(fd)


class Listener:
    """`Listener("127.0.0.1:8102")` or `Listener("pty")`; `accept()` gives the client's `Link`."""

    def __init__(self, where: str) -> None:
        self._sock: socket.socket | None = None
        self._pty: PtyLink | None = None
        if where == "pty":
            self._pty = PtyLink()
            self.address = self._pty.path
            self.url = self._pty.path
            self.port_chosen_here = True
            return
        from arosctl.links.resolve import parse_listen

        host, port = parse_listen(where)
        try:
            sock = listening_socket(host, port)
        except OSError as exc:
            raise CannotOpen(f"cannot listen on {host}:{port}: {exc.strerror or exc}",
                             "choose another port to listen on") from None
        self._sock = sock
        self.address = "{}:{}".format(*sock.getsockname()[:2])
        self.url = f"tcp://{self.address}"
        self.port_chosen_here = port == 0  # the caller must say where: nobody else knows

    def fileno(self) -> int:
        return self._sock.fileno() if self._sock is not None else self._pty.fileno()  # type: ignore[union-attr]

    def accept(self, timeout: float | None = None) -> Link | None:
        """The next client as a link (None if none came within `timeout`); a pty has one, at once."""
        if self._pty is not None:
            pty, self._pty = self._pty, None
            return pty
        assert self._sock is not None
        if timeout is not None and not select.select([self._sock], [], [], timeout)[0]:
            return None
        conn, peer = self._sock.accept()
        return TcpLink(str(peer[0]), int(peer[1]), sock=conn)

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        if self._pty is not None:
            self._pty.close()
            self._pty = None

    def __enter__(self) -> Listener:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
