"""Serial devices and pyserial URLs (`loop://`, `spy://`, `rfc2217://`, `socket://`, `sim://`)."""

from __future__ import annotations

from typing import Any

from arosctl.links.base import SERIAL_HINT, SERVER_HINT, LinkClosed, ReadCanceller

COMMAND_GAP = 0.004  # the AROS manual: at most one command every 3–5 ms on a serial line

URL_HANDLER_PACKAGES: list[str] = []
"""Packages that hold pyserial URL handlers (`protocol_SCHEME` modules) of the layers above this
one, put on pyserial's search path when a URL is opened: the runtime adds the simulator's, for
sim://. Named, not imported, so this package never loads them until a URL of theirs is opened."""


def add_url_handlers(package: str) -> None:
    """Let pyserial URLs find the `protocol_SCHEME` modules of `package` (once is enough)."""
    if package not in URL_HANDLER_PACKAGES:
        URL_HANDLER_PACKAGES.append(package)


class SerialLink:
    POLL = 0.02  # read timeout for URL handlers that have no file descriptor to select on

    def __init__(self, port: Any, *, kind: str, description: str) -> None:
        self._port = port
        self.kind = kind
        self.description = description
        self.target: str = getattr(port, "port", None) or description  # the device or the URL
        self.baud_matters = kind == "serial"
        self.no_sync_hint = SERIAL_HINT if kind == "serial" else SERVER_HINT
        # What the far end said as it opened (a URL handler's own lines: sim:// says where its robot starts).
        self.notes: tuple[str, ...] = tuple(getattr(port, "notes", ()) or ())
        self._last_write = 0.0
        self._closed = False
        try:
            self._fd: int | None = int(port.fileno())
        except Exception:
            self._fd = None
        port.timeout = 0 if self._fd is not None else self.POLL
        self._canceller = ReadCanceller() if self._fd is not None else None

    @classmethod
    def open_device(cls, device: str, baud: int) -> SerialLink:
        import serial

        port = serial.Serial(device, baudrate=baud, bytesize=8, parity="N", stopbits=1, timeout=0,
                             xonxoff=False, rtscts=False, exclusive=True)
        return cls(port, kind="serial", description=f"{device} @ {baud} baud")

    @classmethod
    def open_url(cls, url: str, baud: int) -> SerialLink:
        import serial

        for package in URL_HANDLER_PACKAGES:
            if package not in serial.protocol_handler_packages:
                serial.protocol_handler_packages.append(package)
        port = serial.serial_for_url(url, baudrate=baud, timeout=0)
        kind = "sim" if url.startswith("sim://") else "url"
        return cls(port, kind=kind, description=url if kind == "sim" else f"{url} @ {baud} baud")

    def cancel_read(self) -> None:
        """A `read` waiting in another thread returns now (b"" if nothing came); a URL handler
        without a descriptor is asked to, if it can (pyserial's `cancel_read`, as `sim://` has)."""
        if self._canceller is not None:
            self._canceller.cancel()
            return
        cancel = getattr(self._port, "cancel_read", None)
        if cancel is not None:
            cancel()

    def read(self, max_bytes: int, timeout: float) -> bytes:
        import serial

        if self._closed:
            raise LinkClosed("link closed")
        try:
            if self._fd is not None and self._canceller is not None:
                import select

                cancelled = self._canceller.fileno()
                ready, _, _ = select.select([self._fd, cancelled], [], [], max(0.0, timeout))
                if cancelled in ready:
                    self._canceller.clear()
                if self._fd not in ready:
                    return b""
                data: bytes = self._port.read(min(max_bytes, max(1, self._port.in_waiting)))
                if not data:  # readable but empty: the device went away
                    raise LinkClosed(f"{self.description}: device disconnected")
                return data
            data = bytes(self._port.read(min(max_bytes, max(1, self._port.in_waiting))))
        except (serial.SerialException, OSError) as exc:
            raise LinkClosed(f"{self.description}: {exc}") from exc
        return data

    def write(self, data: bytes) -> None:
        """One packet; on a serial line, not sooner than COMMAND_GAP after the previous one."""
        import serial

        if self.baud_matters:
            import time

            wait = self._last_write + COMMAND_GAP - time.monotonic()
            if wait > 0:
                time.sleep(wait)  # the controller's pace, not a race: it drops packets sent faster
            self._last_write = time.monotonic()
        try:
            self._port.write(data)
        except (serial.SerialException, OSError) as exc:
            raise LinkClosed(f"cannot write to {self.description}: {exc}") from exc

    def discard_input(self) -> None:
        try:
            self._port.reset_input_buffer()
        except Exception:
            pass

    def set_baud(self, baud: int) -> None:
        self._port.baudrate = baud
        if self.kind == "serial":
            self.description = f"{self._port.port} @ {baud} baud"

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self._port.flush()
        except Exception:
            pass
        self._port.close()
        if self._canceller is not None:
            self._canceller.close()
