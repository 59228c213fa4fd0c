"""Links: open whatever `--port` names and give back a `Link` (bytes in, bytes out).

    /dev/ttyUSB0, COM3         serial device (pyserial), 8N1, no flow control
    HOST:PORT, tcp://HOST:PORT TCP (a simulator on 8101, a serial-to-Ethernet bridge)
    socket://, rfc2217://, loop://, spy://…   any pyserial URL
    sim://[MODEL][?options]    the built-in simulator, in-process: a pyserial URL whose handler
                               lives in `arosctl.sim` (the runtime adds it to
                               `serial_link.URL_HANDLER_PACKAGES`; this package never names it)

Layer rule: imports `protocol` and `arosctl.errors` (pyserial inside the functions that open a
port); never `sim`, `runtime`, `ui` or `cli`. Owns every transport. Nothing above this package
knows which kind of link it has: a link describes itself (`description`, `baud_matters`,
`no_sync_hint`) and paces its own writes. `listen` is the other end and the only place that listens:
clients accepted on HOST:PORT or a pty as Links, waited on or polled, a busy robot's refusal;
`loop` is a server's one selector loop, wakeable and stoppable from any thread (the simulator's
server and `serve`).
"""

from arosctl.links.base import Link
from arosctl.links.resolve import PortSpec, open_link, parse_port

__all__ = ["Link", "PortSpec", "open_link", "parse_port"]
