"""`arosctl sim`: run the built-in simulator in the foreground (TCP, or a virtual serial port)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated

import typer

from arosctl.cli.complete import model_names
from arosctl.cli.main import app, standalone
from arosctl.cli.output import emit_line, info
from arosctl.errors import BadArgument, CannotOpen
from arosctl.protocol.models import DEFAULT_MODEL

if TYPE_CHECKING:
    from arosctl.sim.factory import SimSpec
    from arosctl.sim.server import SimServer
    from arosctl.sim.world import World


@standalone
@app.command(epilog="Examples: arosctl sim   |   arosctl sim --model p3at-sh --map office.map --robots 3   |   "
             "arosctl sim --pty --link /tmp/robot")
def sim(
    listen: Annotated[str, typer.Option("--listen", help="TCP address to serve (robot 1; robot k on port+k-1).")]
    = "127.0.0.1:8101",
    robots: Annotated[int, typer.Option("--robots", min=1, max=200, help="How many robots to serve.")] = 1,
    pty: Annotated[bool, typer.Option("--pty", help="Serve a virtual serial port instead of TCP.")] = False,
    link: Annotated[str | None, typer.Option("--link", help="With --pty: also make this symlink to it.")] = None,
    model: Annotated[str, typer.Option("--model", "-m", help="Robot model to simulate.",
                                       autocompletion=model_names)] = DEFAULT_MODEL,
    map_file: Annotated[str | None, typer.Option("--map", help="A MobileSim/Mapper3 .map file.")] = None,
    start: Annotated[str | None, typer.Option("--start", help="Start pose X,Y,TH (mm, mm, deg), outside (2 m left "
                                              "of the map) or random; default: the map's RobotHome, else its Dock, "
                                              "else the origin.")] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Seed for sensor noise and --start random "
                                             "(repeatable runs).")] = None,
    speed: Annotated[float, typer.Option("--speed", help="Simulation speed (2 = twice real time; 0.01 to 100, at "
                                         "most as fast as this machine computes it).")] = 1.0,
    name: Annotated[str | None, typer.Option("--name", help="Robot name reported in SYNC2 and CONFIG ({n}: the "
                                             "robot's number; several robots: NAME-1, NAME-2, …).")] = None,
    compat: Annotated[str | None, typer.Option("--compat", help="amrisim: behave like the vendor's simulator where it "
                                               "differs from the firmware (single-ray sonar every SIP, its CONFIG).")]
    = None,
    odometry_error: Annotated[str | None, typer.Option("--odometry-error", help="Simulate odometry error: X,Y,TH "
                                                       "ratios (distance, sideways drift per mm, rotation).")]
    = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Log nothing but errors.")] = False,
) -> None:
    """Simulate robots that behave like the real firmware (the watchdog included).

    One client per robot: while one holds it, the next is refused at once (it reads
    'AROS-BUSY another client holds HOST:PORT' and arosctl exits 3: robot busy). A client keeps
    its robot while it has a session, as on a serial port; one that has not completed the
    handshake 5 s after connecting is hung up on.

    Ctrl-C, SIGTERM and SIGHUP are its normal end: it exits 0 (a robot's SIM_EXIT sets the code)."""
    from arosctl.links.resolve import parse_listen
    from arosctl.protocol.models import get_model
    from arosctl.runtime.signals import terminate_on_signals
    from arosctl.sim.clock import WATCHDOG_SAFE_SPEED, SimClock, check_speed
    from arosctl.sim.factory import SimSpec, load_world, parse_compat, parse_odometry_error, parse_start
    from arosctl.sim.server import SimServer

    check_speed(speed)
    get_model(model)
    spec = SimSpec(model=model, map_file=map_file, start=parse_start(start), seed=seed, name=name, robots=robots,
                   compat=parse_compat(compat), odometry_error=parse_odometry_error(odometry_error))
    if link and not pty:
        raise BadArgument("--link goes with --pty")
    if link:
        _check_links(link, robots)
    if not pty:  # every robot's address is checked before the first is served
        _host, first_port = parse_listen(listen)
        if first_port and first_port + robots - 1 > 65535:
            raise BadArgument(f"--robots {robots} from port {first_port} needs ports up to {first_port + robots - 1}, "
                              "past 65535", "choose a lower --listen port, or fewer robots")

    def log(message: str) -> None:
        if not quiet:
            info(message)

    world = load_world(map_file, log)

    if speed > WATCHDOG_SAFE_SPEED:
        log(f"sim: warning: at --speed {speed:g} the robot's watchdog (2 s of simulated time) is shorter than a "
            "client's keep-alive: motions stop between commands")
    clock = SimClock(speed)
    server = SimServer(clock, log)
    served = False
    try:
        # From before the first address is printed: whoever reads it may signal at once.
        with terminate_on_signals(ctrl_z=False):
            for k in range(robots):
                _add_robot(server, spec, world, k, pty=pty, link=link, listen=listen, log=log)
            served = True
            server.serve_forever()
    except KeyboardInterrupt:
        pass
    except BaseException as exc:
        from arosctl.runtime.signals import Terminated

        if not isinstance(exc, Terminated):
            raise
    finally:
        server.stop()
        if served:
            log("sim: stopped")
    if server.exit_code:
        raise typer.Exit(server.exit_code)


def _check_links(link: str, robots: int) -> None:
    """Every symlink `--link` asks for is free, before anything is served (the pty's own error
    would be a raw errno, after the first robot was up)."""
    import os

    for path in [link] + [f"{link}{k + 1}" for k in range(1, robots)]:
        if os.path.lexists(path):
            raise BadArgument(f"--link {path}: that path exists already", "remove it, or give --link a new path")


def _add_robot(server: SimServer, spec: SimSpec, world: World, k: int, *, pty: bool, link: str | None, listen: str,
               log: Callable[[str], None]) -> None:
    """Robot k (from 0): made, served, and its address printed on stdout."""
    from arosctl.links.resolve import parse_listen
    from arosctl.sim.factory import make_robot, start_lines

    robot = make_robot(spec, now=server.clock.now(), world=world, index=k)
    if pty:
        ep = server.add_pty(robot, link if k == 0 else (f"{link}{k + 1}" if link else None))
        emit_line(ep.link_path or ep.pty_path or "")
    else:
        host, first_port = parse_listen(listen)
        port = first_port + k if first_port else 0
        try:
            ep = server.add_tcp(robot, host, port)
        except OSError as exc:
            raise CannotOpen(f"cannot listen on {host}:{port}: {exc.strerror or exc}",
                             "is another simulator running? choose another --listen port") from None
        emit_line(f"tcp://{ep.label}")
    log(f"sim: serving {spec.model} ({world.name}) on {ep.label}")  # the first line: scripts wait for it
    for line in start_lines(robot, f"robot {k + 1} ({robot.options.name})", robot.start_reason):
        log(line)
