"""Serial devices and pyserial URLs (`loop://`, `spy://`, `rfc2217://`, `socket://`, `sim://`)."""

from __future__ import annotations

from typing import Any

from arosctl.links.base import LinkClosed


class SerialLink:
    POLL = 0.02  # read timeout for URL handlers that have no file descriptor to select on

    def __init__(self, port: Any, *, kind: str, description: str) -> None:
        self._port = port
        self.kind = kind
        self.description = description
        self._closed = False
        try:
            self._fd: int | None = int(port.fileno())
        except Exception:
            self._fd = None
        port.timeout = 0 if self._fd is not None else self.POLL

    @classmethod
    def open_device(cls, device: str, baud: int) -> SerialLink:
        import serial

        port = serial.Serial(device, baudrate=baud, bytesize=8, parity="N", stopbits=1, timeout=0,
                             xonxoff=False, rtscts=False, exclusive=True)
        return cls(port, kind="serial", description=f"{device} @ {baud} baud")

    @classmethod
    def open_url(cls, url: str, baud: int) -> SerialLink:
        import serial

        from arosctl.links import sim_url  # registers sim:// with pyserial

        sim_url.register()
        port = serial.serial_for_url(url, baudrate=baud, timeout=0)
        kind = "sim" if url.startswith("sim://") else "url"
        return cls(port, kind=kind, description=url if kind == "sim" else f"{url} @ {baud} baud")

    def read(self, max_bytes: int, timeout: float) -> bytes:
        import serial

        if self._closed:
            raise LinkClosed("link closed")
        try:
            if self._fd is not None:
                import select

                ready, _, _ = select.select([self._fd], [], [], max(0.0, timeout))
                if not ready:
                    return b""
                data: bytes = self._port.read(min(max_bytes, max(1, self._port.in_waiting)))
                if not data:  # readable but empty: the device went away
                    raise LinkClosed(f"{self.description}: device disconnected")
                return data
            data = self._port.read(min(max_bytes, max(1, self._port.in_waiting)))
        except (serial.SerialException, OSError) as exc:
            raise LinkClosed(f"{self.description}: {exc}") from exc
        return data

    def write(self, data: bytes) -> None:
        import serial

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
