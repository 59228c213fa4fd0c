"""`arosctl serve`: hold one session with the robot and share it with any number of clients."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated

import typer

from arosctl.cli.main import app, standalone
from arosctl.cli.options import Connection, JsonOpt, connection_options
from arosctl.cli.output import emit_json, emit_line, info
from arosctl.errors import BadArgument

if TYPE_CHECKING:
    from arosctl.links.listen import Acceptor
    from arosctl.serve.core import Note
    from arosctl.serve.hub import Network

DEFAULT_LISTEN = "127.0.0.1:8101"  # where the vendor's programs look first
LISTEN_HINT = "give --listen HOST:PORT (e.g. --listen 127.0.0.1:8102)"


@standalone
@app.command(epilog="Examples: arosctl serve --port /dev/ttyUSB0   (then: arosctl status --port 127.0.0.1:8101)   |   "
             "arosctl serve --port sim://   |   arosctl serve --port /dev/ttyUSB0 --pty --link /tmp/robot")
@connection_options
def serve(
    conn: Connection,
    listen: Annotated[list[str] | None, typer.Option(
        "--listen", help=f"Serve clients on HOST:PORT (repeatable; default {DEFAULT_LISTEN}, or none with --pty).")]
    = None,
    pty: Annotated[bool, typer.Option("--pty", help="Also serve a virtual serial port (for the p2os driver and "
                                      "other programs that want a serial robot).")] = False,
    link: Annotated[str | None, typer.Option("--link", help="With --pty: also make this symlink to it.")] = None,
    allow: Annotated[list[str] | None, typer.Option(
        "--allow", help="Who may connect to a non-loopback --listen (repeatable; loopback always "
        "may).")] = None,
    json_out: JsonOpt = False,
) -> None:
    """Share one robot with many programs: hold its session and serve any number of clients.

    Each client speaks the robot's own protocol and behaves as if it had the robot to itself:
    serve answers its handshake, OPEN and CONFIG, sends it everything the robot sends, and passes
    its commands on. The client that last sent a motion command holds the motion; a watcher's VEL 0 /
    RVEL 0 / ENABLE 0 on its way out is dropped; ESTOP and STOP from anyone go through; a holder that
    closes, hangs up or is silent for the robot's watchdog time gets the robot stopped; settings
    (SONAR, SETV, …) affect every client; RESET, MAINTENANCE, HOSTBAUD and SIM_EXIT are refused.

    The served addresses go to stdout; the log (each client connected, opened, holder, left, stopped
    for it) to stderr, or as JSON lines on stdout with --json. Ctrl-C, SIGTERM and SIGHUP end it as
    any command: the robot is stopped and its session closed."""
    from arosctl.cli.session import robot_session, stop_if_checking

    if link and not pty:
        raise BadArgument("--link goes with --pty")
    if link:
        _check_link(link)
    if conn.port is None:  # looked for, it could be serve's own address (localhost:8101) next
        raise BadArgument("serve needs --port: where the robot is",
                          "e.g. --port /dev/ttyUSB0, or --port sim:// to try it with a simulated robot")
    addresses = list(listen or ([] if pty else [DEFAULT_LISTEN]))
    where = [_parse_listen(a) for a in addresses]
    networks = [_parse_allow(a) for a in allow or []]
    conn.check()
    _refuse_the_robot_itself(conn.port, where)
    stop_if_checking(conn.handle)
    for host, _port in where:
        if not _is_loopback(host):
            info(f"arosctl: serve: warning: listening on {host}, beyond this machine: the robot's protocol has no "
                 "authentication, anyone who can reach it can drive the robot" + ("" if networks else
                                                                                    " (name who may with --allow CIDR)"))
    listeners = _listen(where)
    try:
        with robot_session(conn) as robot:
            from arosctl.serve.hub import ServeHub

            hub = ServeHub(robot, _logger(conn, json_out), allow=networks)
            try:
                for listener in listeners:
                    hub.add_acceptor(listener)
                listeners = []
                if pty:
                    device = hub.add_pty(link)
                    _served(device.symlink or device.path, json_out)
                for served in hub.acceptors:
                    _served(served.address, json_out)
                ident = robot.identity
                name = f"{ident.name!r} ({ident.robot_class} {ident.subclass})" if ident else "the robot"
                conn.say(f"arosctl: serve: sharing {name} on {robot.link.description}")
                hub.serve_forever()
            finally:  # a signal or an unwritable stdout before serve_forever: its pty link goes too
                hub.close()
    finally:
        for listener in listeners:
            listener.close()


def _check_link(link: str) -> None:
    """The symlink can be made, before the robot is connected (else a raw errno once it is, or a
    live link, perhaps another serve's, silently taken over). A link to nothing is one left by a
    serve that was killed: its pty went with it, and the new one takes its place."""
    import os

    if os.path.lexists(link) and not (os.path.islink(link) and not os.path.exists(link)):
        raise BadArgument(f"--link {link}: that path exists already", "remove it, or give --link a new path")
    folder = os.path.dirname(os.path.abspath(link))
    if not os.path.isdir(folder):
        raise BadArgument(f"--link {link}: there is no folder {folder}", "give --link a path in a folder that exists")


def _parse_listen(address: str) -> tuple[str, int]:
    from arosctl.links.resolve import parse_listen

    host, port = parse_listen(address)
    return ("127.0.0.1" if host in ("", "localhost") else host), port


def _parse_allow(text: str) -> Network:
    import ipaddress

    try:
        return ipaddress.ip_network(text.strip(), strict=False)
    except ValueError:
        raise BadArgument(f"--allow: {text!r} is not an address or a network",
                          "use CIDR, e.g. 192.168.1.0/24 or 10.0.0.5") from None


def _is_loopback(host: str) -> bool:
    import ipaddress

    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def _refuse_the_robot_itself(port: str | None, where: list[tuple[str, int]]) -> None:
    """serve on the address of the robot it serves: its clients would be talking to it in a circle."""
    from arosctl.links.resolve import parse_port

    spec = parse_port(port)
    if spec.kind != "tcp":
        return
    robot_host = "127.0.0.1" if spec.target == "localhost" else spec.target
    for host, listen_port in where:
        same_host = host == robot_host or (_is_loopback(host) and _is_loopback(robot_host)) or host in ("0.0.0.0", "::")
        if listen_port == spec.tcp_port and same_host:
            raise BadArgument(f"the robot is at {spec.target}:{spec.tcp_port}, where serve would listen", LISTEN_HINT)


def _listen(where: list[tuple[str, int]]) -> list[Acceptor]:
    """Every address bound before the robot is connected: a taken one costs no handshake."""
    from arosctl.links.listen import Acceptor

    listeners: list[Acceptor] = []
    try:
        for host, port in where:
            try:
                listeners.append(Acceptor.tcp(host, port, backlog=16, send_timeout=0.0))
            except OSError as exc:
                raise BadArgument(f"cannot listen on {host}:{port}: {exc.strerror or exc}",
                                  f"is a simulator or another serve there? {LISTEN_HINT}") from None
    except BaseException:
        for listener in listeners:
            listener.close()
        raise
    return listeners


def _served(address: str, json_out: bool) -> None:
    if json_out:
        emit_json({"t": round(time.time(), 3), "event": "serving", "address": address})
    else:
        emit_line(address)


def _logger(conn: Connection, json_out: bool) -> Callable[[Note], None]:
    def log(note: Note) -> None:
        if json_out:
            emit_json({"t": round(time.time(), 3), **note.to_json()})
        elif not conn.quiet:
            info(f"arosctl: serve: {note.text()}")

    return log
