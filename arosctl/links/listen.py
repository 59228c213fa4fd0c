"""The other end of a link, and the only place that listens: wait for clients on HOST:PORT or on a
new pty, and give each back as a `Link`.

`Acceptor("127.0.0.1:8102")` or `Acceptor("pty")` (what `sniff --listen` and `replay --serve`
take), or, for a server that names its own addresses, `Acceptor.tcp(host, port)`. An acceptor can
be waited on (`accept(timeout)`) or polled: its `fileno()` goes into a selector and `accept(0)`
takes the client that made it readable. The simulator's server serves many robots this way from
one loop (one acceptor per robot, on consecutive ports), the tests' robots one client at a time.

One client per robot: a server that already has one calls `turn_away(holder)` for the next, who
reads at once `AROS-BUSY another client holds HOST:PORT` (`busy_line`; the client side knows it as
`base.BUSY_PREFIX`) and is hung up on — a real robot's serial port has one end too, and a client
left waiting in the backlog looked like a dead robot.

A pty has one client, ready at once (`PtyLink`, which a server of ptys makes directly, with a
symlink to it if asked): its path is where the client opens it, and its master side is the link.
The slave side stays open here for the pty's lifetime, so a client that closes and reopens the
device does not end the link.
"""

from __future__ import annotations

import os
import select
import socket

from arosctl.errors import CannotOpen
from arosctl.links.base import BUSY_PREFIX, SERVER_HINT, LinkClosed, host_port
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


def busy_line(holder: str) -> bytes:
    """What a second client of a robot reads before the server hangs up: `holder` has it."""
    return BUSY_PREFIX + f" {holder}\r\n".encode("ascii")


class PtyLink:
    """The master side of a pty a client opens by path (or by `symlink`, a name made for it and
    removed when the link closes)."""

    kind = "pty"
    baud_matters = False
    no_sync_hint = SERVER_HINT

    def __init__(self, symlink: str | None = None) -> None:
        self._master, self._slave, self.path = open_pty()
        self.description = self.target = self.path
        self._closed = False
        self.symlink: str | None = None
        if symlink:
            try:
                if os.path.islink(symlink):
                    os.unlink(symlink)
                os.symlink(self.path, symlink)
            except OSError:
                self.close()
                raise
            self.symlink = symlink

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
        if self.symlink and os.path.islink(self.symlink):
            os.unlink(self.symlink)
        self.symlink = None


class Acceptor:
    """Clients come here: TCP connections on HOST:PORT, or the one client of a new pty.

    `address` is what a client connects to (HOST:PORT, or the pty's path), `url` the same as a
    `--port` value, `port_chosen_here` whether nobody else knows it (port 0, a new pty)."""

    def __init__(self, where: str, *, backlog: int = 1) -> None:
        """`where` is HOST:PORT (port 0: any free port) or "pty"; `CannotOpen` if it cannot listen."""
        self._sock: socket.socket | None = None
        self._pty: PtyLink | None = None
        self._send_timeout: float | None = None
        if where == "pty":
            self._pty = PtyLink()
            self.host, self.port = "", 0
            self.address = self.url = self._pty.path
            self.port_chosen_here = True
            return
        from arosctl.links.resolve import parse_listen

        host, port = parse_listen(where)
        try:
            self._serve_tcp(host, port, backlog)
        except OSError as exc:
            raise CannotOpen(f"cannot listen on {host}:{port}: {exc.strerror or exc}",
                             "choose another port to listen on") from None

    @classmethod
    def tcp(cls, host: str, port: int, *, backlog: int = 1, send_timeout: float | None = None) -> Acceptor:
        """Listen on HOST:PORT (port 0: any free port); OSError if the address is taken or not ours.
        Each client's link gets `send_timeout` (`TcpLink.send_timeout`: 0 drops a client the
        moment it falls behind, for a server that must not wait on one)."""
        listener = cls.__new__(cls)
        listener._pty = None
        listener._send_timeout = send_timeout
        listener._serve_tcp(host, port, backlog)
        return listener

    def _serve_tcp(self, host: str, port: int, backlog: int) -> None:
        sock = listening_socket(host, port, backlog)
        sock.setblocking(False)
        self._sock = sock
        bound = sock.getsockname()
        self.host, self.port = str(bound[0]), int(bound[1])
        self.address = host_port(self.host, self.port)
        self.url = f"tcp://{self.address}"
        self.port_chosen_here = port == 0  # the caller must say where: nobody else knows

    def fileno(self) -> int:
        """Readable when a client is waiting (a pty: at once), for `select` and selectors."""
        if self._sock is not None:
            return self._sock.fileno()
        if self._pty is not None:
            return self._pty.fileno()
        raise ValueError("listener closed")

    def accept(self, timeout: float | None = None) -> TcpLink | PtyLink | None:
        """The next client as a link: None if none came within `timeout` (0: only look). A pty has
        one client, given at once; the link is then the caller's, and closing it ends the pty."""
        if self._pty is not None:
            pty, self._pty = self._pty, None
            return pty
        conn_peer = self._next(timeout)
        if conn_peer is None:
            return None
        conn, peer = conn_peer
        link = TcpLink(str(peer[0]), int(peer[1]), sock=conn)
        link.send_timeout = self._send_timeout
        return link

    @property
    def takes_more(self) -> bool:
        """More clients can come (HOST:PORT); a pty has its one client once it is accepted."""
        return self._sock is not None

    def turn_away(self, holder: str, timeout: float = 0) -> str | None:
        """Refuse the next client at once: it reads `busy_line(holder)`, then is hung up on. The
        refused client's HOST:PORT, or None if none came within `timeout` (0: was waiting)."""
        conn_peer = self._next(timeout)
        if conn_peer is None:
            return None
        conn, peer = conn_peer
        try:
            conn.setblocking(True)
            conn.settimeout(0.5)
            conn.sendall(busy_line(holder))
        except OSError:
            pass
        finally:
            conn.close()
        return f"{peer[0]}:{peer[1]}"

    def _next(self, timeout: float | None) -> tuple[socket.socket, tuple[str, int]] | None:
        """The next connection waiting (within `timeout`; None: as long as it takes)."""
        while self._sock is not None:
            if timeout != 0 and not select.select([self._sock], [], [], timeout)[0]:
                return None
            try:
                conn, peer = self._sock.accept()
            except (BlockingIOError, InterruptedError):  # it went away before we took it
                if timeout is None:
                    continue
                return None
            return conn, peer
        return None

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        if self._pty is not None:
            self._pty.close()
            self._pty = None

    def __enter__(self) -> Acceptor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
