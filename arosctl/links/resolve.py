"""From a `--port` string to an open `Link`, with one-line errors and hints for every failure."""

from __future__ import annotations

import errno
import os
import re
import socket
from typing import NamedTuple

from arosctl.errors import ArosError, BadArgument, CannotOpen
from arosctl.links.base import Link, host_port

DEFAULT_TCP_PORT = 8101
AUTO_TCP = ("localhost", DEFAULT_TCP_PORT)
BAUD_RATES = (9600, 19200, 38400, 57600, 115200)  # PROTOCOL.md §1.1
_HOST_PORT = re.compile(r"^(?P<host>\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.\-]+):(?P<port>\d{1,5})$")
_HOST_COLON = re.compile(r"^(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.\-]+):[^:/]*$")


class PortSpec(NamedTuple):
    kind: str  # "auto", "tcp", "serial", "url", "sim"
    target: str  # device path, URL, or host
    tcp_port: int = 0

    @property
    def auto(self) -> bool:
        """No port was named: the robot is looked for (localhost:8101, then USB serial ports)."""
        return self.kind == "auto"

    def __str__(self) -> str:
        if self.kind == "tcp":
            return f"tcp://{host_port(self.target, self.tcp_port)}"
        return self.target or self.kind


def parse_port(text: str | None) -> PortSpec:
    """Classify a `--port` value without opening anything."""
    if text is None or text.strip().lower() == "auto":
        return PortSpec("auto", "")
    if not text.strip():
        raise BadArgument("--port is empty", "give a port (e.g. /dev/ttyUSB0, HOST:PORT, sim://), or auto")
    t = text.strip()
    low = t.lower()
    if low.startswith("sim://") or low == "sim":
        return PortSpec("sim", "sim://" + t[6:] if low.startswith("sim://") else "sim://")
    if low.startswith("tcp://"):
        m = _HOST_PORT.match(t[6:].rstrip("/"))
        if not m:
            raise BadArgument(f"bad TCP address {t!r}", "use tcp://HOST:PORT, e.g. tcp://localhost:8101")
        return _tcp(m)
    if "://" in t:
        return PortSpec("url", t)
    m = _HOST_PORT.match(t)
    if m and not re.match(r"^(COM\d+|/)", t, re.IGNORECASE):
        return _tcp(m)
    if _HOST_COLON.match(t) and not re.match(r"^(COM\d+|/)", t, re.IGNORECASE):
        # HOST:something is meant as a TCP address, with a port that is not a number: not a device name
        raise BadArgument(f"bad TCP port in {t!r}", "use HOST:PORT with PORT 1…65535, e.g. localhost:8101")
    return PortSpec("serial", t)


def parse_listen(text: str) -> tuple[str, int]:
    """HOST:PORT to listen on (port 0 = any free port)."""
    m = _HOST_PORT.match(text.strip().removeprefix("tcp://"))
    if not m or int(m.group("port")) > 65535:
        raise BadArgument(f"bad listen address {text!r}", "use HOST:PORT, e.g. 127.0.0.1:8101")
    return m.group("host").strip("[]"), int(m.group("port"))


def _tcp(m: re.Match[str]) -> PortSpec:
    port = int(m.group("port"))
    if not 0 < port < 65536:
        raise BadArgument(f"TCP port {port} is not 1…65535")
    return PortSpec("tcp", m.group("host").strip("[]"), port)


def parse_baud(text: str | int | None) -> int | None:
    """A baud rate, or None for `auto`."""
    if text is None:
        return 9600
    if isinstance(text, int):
        value = text
    elif text.strip().lower() == "auto":
        return None
    else:
        try:
            value = int(text)
        except ValueError:
            raise BadArgument(f"bad baud rate {text!r}", f"use one of {', '.join(map(str, BAUD_RATES))} or auto") from None
    if value <= 0:
        raise BadArgument(f"bad baud rate {value}")
    return value


def open_link(spec: PortSpec, baud: int = 9600, *, connect_timeout: float = 2.0) -> Link:
    """Open the link `spec` names; raises `CannotOpen` with a hint for each kind of failure."""
    if spec.kind == "auto":
        return _open_auto(baud)
    if spec.kind == "tcp":
        return _open_tcp(spec.target, spec.tcp_port, connect_timeout)
    if spec.kind in ("url", "sim"):
        return _open_url(spec.target, baud)
    return _open_serial(spec.target, baud)


def _open_tcp(host: str, port: int, timeout: float) -> Link:
    from arosctl.links.tcp import TcpLink

    where = f"{host}:{port}"
    try:
        return TcpLink(host, port, connect_timeout=timeout)
    except ConnectionRefusedError:
        raise CannotOpen(f"connection refused by {where}",
                         "is the simulator running? start one with 'arosctl sim', or use --port sim://") from None
    except socket.gaierror:
        raise CannotOpen(f"unknown host {host!r}", "check the host name in --port") from None
    except TimeoutError:
        raise CannotOpen(f"no answer from {where} within {timeout:g} s", "check the address and the network") from None
    except OSError as exc:
        raise CannotOpen(f"cannot connect to {where}: {exc.strerror or exc}", "check the address in --port") from None


def _open_url(url: str, baud: int) -> Link:
    from arosctl.links.serial_link import SerialLink

    try:
        return SerialLink.open_url(url, baud)
    except ValueError as exc:
        raise CannotOpen(f"cannot open {url}: {exc}",
                         "pyserial URLs: socket://, rfc2217://, loop://, spy://…; or sim://MODEL") from None
    except Exception as exc:
        if isinstance(exc, ArosError):  # sim:// says what was wrong: a bad value, a bad map file
            raise
        raise CannotOpen(f"cannot open {url}: {exc}", "check the URL in --port") from None


def _open_serial(device: str, baud: int) -> Link:
    import serial

    from arosctl.links.serial_link import SerialLink

    try:
        return SerialLink.open_device(device, baud)
    except serial.SerialException as exc:
        raise _serial_error(device, exc) from None
    except OSError as exc:
        raise _serial_error(device, exc) from None


def _serial_error(device: str, exc: Exception) -> CannotOpen:
    code = getattr(exc, "errno", None)
    text = str(exc)
    if code == errno.ENOENT or "No such file" in text:
        in_dev = dev_path(device)
        return CannotOpen(f"no such device {device}",
                          f"did you mean --port {in_dev}?" if in_dev else
                          "check the cable and the name; 'arosctl ports' lists the serial ports")
    if code == errno.EACCES or "Permission denied" in text:
        return CannotOpen(f"permission denied opening {device}",
                          "add yourself to the dialout group (sudo usermod -aG dialout $USER), then log in again")
    if code in (errno.EBUSY, errno.EAGAIN) or "exclusively lock" in text or "busy" in text.lower():
        return CannotOpen(f"{device} is busy", "another program (a ROS driver, another arosctl?) has it open")
    if code in (errno.ENOTTY, errno.EINVAL) or "Not a typewriter" in text or "Inappropriate ioctl" in text:
        return CannotOpen(f"{device} is not a serial port", "give a serial device, HOST:PORT or sim://")
    return CannotOpen(f"cannot open {device}: {text}", "check --port; 'arosctl ports' lists the serial ports")


# Names a serial device has under /dev on Linux and macOS (ttyUSB0, ttyACM0, ttyS1, cu.usbserial…).
_SERIAL_NAME = re.compile(r"^(tty|cu\.|rfcomm)[A-Za-z0-9._-]+$")


def dev_path(device: str) -> str | None:
    """`/dev/NAME` for a bare device name (`ttyUSB0`) when that exists, or when the name looks like
    a serial device's; None for a path, or a name that is neither."""
    if "/" in device or os.sep in device:
        return None
    candidate = "/dev/" + device
    return candidate if os.path.exists(candidate) or _SERIAL_NAME.match(device) else None


def usb_serial_ports() -> list[tuple[str, str]]:
    """(device, description) of serial ports that look like USB adapters."""
    try:
        from serial.tools import list_ports
    except ImportError:  # pragma: no cover
        return []
    return [(p.device, p.description or "") for p in list_ports.comports() if p.vid is not None]


def _open_auto(baud: int) -> Link:
    """As the vendor's tools do: a simulator on localhost:8101 first, then a lone USB serial port."""
    from arosctl.links.tcp import TcpLink

    try:
        return TcpLink(*AUTO_TCP, connect_timeout=0.3)
    except OSError:
        pass
    ports = usb_serial_ports()
    if len(ports) == 1:
        return _open_serial(ports[0][0], baud)
    if not ports:
        raise CannotOpen("no robot found: nothing on localhost:8101 and no USB serial port",
                         "give --port (e.g. /dev/ttyUSB0, HOST:PORT) or try the simulator: --port sim://")
    listing = ", ".join(f"{d} ({desc})" for d, desc in ports)
    raise CannotOpen(f"several serial ports found: {listing}", "choose one with --port")
