"""TCP links (`HOST:PORT`, `tcp://HOST:PORT`): simulators on 8101 and serial-to-Ethernet bridges."""

from __future__ import annotations

import select
import socket

from arosctl.links.base import BUSY_PREFIX, SERVER_HINT, HungUp, LinkClosed, ReadCanceller, check_busy, host_port


class TcpLink:
    kind = "tcp"
    baud_matters = False
    no_sync_hint = SERVER_HINT
    send_timeout: float | None = None  # how long `write` waits for a peer that reads nothing (None: for good)

    def __init__(self, host: str, port: int, *, connect_timeout: float = 2.0,
                 sock: socket.socket | None = None) -> None:
        """Connect to HOST:PORT, or (with `sock`) take over a connection already made, such as one
        a listener accepted from HOST:PORT."""
        self.host, self.port = host, port
        self.address = host_port(host, port)
        self.description = self.target = f"tcp://{self.address}"
        # Nothing read yet from a robot we connected to: its first bytes may be a simulator's
        # refusal. A client we accepted never refuses us.
        self._fresh = sock is None
        if sock is None:
            # An ASCII host goes as bytes: a str is IDNA-encoded first, which imports the idna codec.
            address = host.encode("ascii") if host.isascii() else host
            sock = socket.create_connection((address, port), timeout=connect_timeout)  # type: ignore[arg-type]
        self._sock = sock
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock.setblocking(False)
        self._closed = False
        self._canceller = ReadCanceller()

    def fileno(self) -> int:
        return self._sock.fileno()

    def cancel_read(self) -> None:
        """A `read` waiting in another thread returns now (b"" if nothing came)."""
        self._canceller.cancel()

    def read(self, max_bytes: int, timeout: float) -> bytes:
        if self._closed:
            raise LinkClosed("link closed")
        sock, cancelled = self._sock.fileno(), self._canceller.fileno()
        ready, _, _ = select.select([sock, cancelled], [], [], max(0.0, timeout))
        if cancelled in ready:
            self._canceller.clear()
        if sock not in ready:
            return b""
        try:
            data = self._sock.recv(max_bytes)
        except BlockingIOError:
            return b""
        except OSError as exc:
            raise LinkClosed(f"connection to {self.host}:{self.port} failed: {exc.strerror or exc}") from exc
        if not data:
            raise HungUp(f"{self.host}:{self.port} closed the connection")
        if self._fresh:
            self._fresh = False
            if BUSY_PREFIX.startswith(data[: len(BUSY_PREFIX)]):
                data += self._rest_of_line(data)
                check_busy(data)
        return data

    def _rest_of_line(self, data: bytes) -> bytes:
        """The rest of a refusal line (it ends in CRLF, then the server hangs up)."""
        more = b""
        for _ in range(20):
            if b"\n" in data + more:
                break
            ready, _, _ = select.select([self._sock], [], [], 0.05)
            try:
                chunk = self._sock.recv(4096) if ready else b""
            except OSError:
                break
            if ready and not chunk:
                break
            more += chunk
        return more

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                sent = self._sock.send(view)
            except BlockingIOError:
                writable = select.select([], [self._sock], [], 1.0 if self.send_timeout is None else self.send_timeout)[1]
                if not writable and self.send_timeout is not None:
                    raise LinkClosed(f"{self.host}:{self.port} reads nothing of what is sent") from None
                continue
            except OSError as exc:
                raise LinkClosed(f"cannot write to {self.host}:{self.port}: {exc.strerror or exc}") from exc
            view = view[sent:]

    def discard_input(self) -> None:
        try:
            if self._fresh and self._sock.recv(len(BUSY_PREFIX), socket.MSG_PEEK).startswith(BUSY_PREFIX[:5]):
                return  # a refusal: left for read() to report
            while self._sock.recv(65536):
                pass
        except (BlockingIOError, OSError):
            pass

    def set_baud(self, baud: int) -> None:
        """A TCP link has no baud rate; nothing to do."""

    def close(self) -> None:
        """Half-close first so what we sent is delivered, not reset by unread incoming data."""
        if self._closed:
            return
        self._closed = True
        try:
            self._sock.shutdown(socket.SHUT_WR)
            deadline_reads = 20
            while deadline_reads:
                ready, _, _ = select.select([self._sock], [], [], 0.05)
                if not ready or not self._sock.recv(65536):
                    break
                deadline_reads -= 1
        except OSError:
            pass
        self._sock.close()
        self._canceller.close()
