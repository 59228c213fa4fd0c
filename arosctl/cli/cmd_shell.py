"""`arosctl shell`: the interactive REPL with the live dashboard and teleop keys."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer

from arosctl.cli.main import app, standalone
from arosctl.cli.options import Connection, connection_options
from arosctl.cli.output import stdin_is_terminal

if TYPE_CHECKING:
    from arosctl.cli.shell import Shell


@standalone
@app.command(epilog="Examples: arosctl shell --port sim://   |   arosctl shell --cmd 'drive --enable --turn 90; "
             "status'   |   echo 'status --json' | arosctl shell --port sim://   |   "
             "arosctl shell --map lab.map --start 1000,1500,0 --cmd 'view map 5m'")
@connection_options
def shell(
    conn: Connection,
    cmd: Annotated[str | None, typer.Option("--cmd", "-c", help="Run these commands first ('a; b'), then stay.")]
    = None,
    max_vel: Annotated[float | None, typer.Option("--max-vel", min=1, help="Teleop speed limit, mm/s (default 400; "
                                                  "never above the robot's CONFIG maximum).")] = None,
    max_rvel: Annotated[float | None, typer.Option("--max-rvel", min=1, help="Teleop turn-rate limit, deg/s (default "
                                                   "24; never above the robot's CONFIG maximum).")] = None,
    deadman: Annotated[float, typer.Option("--deadman", min=0.1, help="Teleop: stop when no key came for this long, "
                                           "seconds.")] = 0.6,
    latched: Annotated[bool, typer.Option("--latched", help="Teleop: keep the last speed (no deadman).")] = False,
    ros: Annotated[bool, typer.Option("--ros", help="Teleop: ROS keyboard layout (u i o / j k l / m , .).")] = False,
    offline: Annotated[bool, typer.Option("--offline", help="Start without connecting (use 'connect' later).")]
    = False,
    keep_going: Annotated[bool, typer.Option(
        "--keep-going", "-k", help="Piped input: go on after a failing line (exit code: the first failure's).")]
    = False,
    map_file: Annotated[str | None, typer.Option("--map", help="A .map file to draw under the map view ('view map').")]
    = None,
    start: Annotated[str | None, typer.Option("--start", help="With --map: the robot's pose on the map at connect, "
                                              "X,Y,TH (mm, mm, degrees; default the map's RobotHome or Dock).")] = None,
) -> None:
    """An interactive shell: every command, a live dashboard, and keyboard teleop.

    Without a terminal (commands piped in) there is no prompt and no escape codes: the lines are
    run as they come, like `arosctl run -`, and the first failing line ends the shell with its
    exit code (--keep-going: go on; the exit code is the first failure's). -v echoes each line
    to stderr.

    Every line runs on the robot the shell is connected to: a line's own --port, --baud, --model,
    --capture or --profile is refused (exit 2). 'connect PORT' changes robot; 'help WORD' explains
    each of the shell's words.
    """
    import sys

    from arosctl.cli.shell import Shell
    from arosctl.maps import load_map, parse_pose
    from arosctl.runtime.signals import Terminated, terminate_on_signals

    start_pose = parse_pose(start)
    walls = load_map(map_file) if map_file is not None else None  # a bad map fails now, not at the first draw

    interactive = stdin_is_terminal() and sys.stdout.isatty()  # piped: no prompt session, no escape codes
    sh = Shell(conn, max_vel=max_vel if max_vel is not None else conn.limits.get("max_vel"),
               max_rvel=max_rvel if max_rvel is not None else conn.limits.get("max_rvel"),
               deadman_s=deadman, latched=latched, ros=ros, walls=walls, start=start_pose)
    sh.interactive = interactive
    sh.keep_going = keep_going
    initial = [c.strip() for c in (cmd or "").split(";") if c.strip()]
    code = 0
    with terminate_on_signals():
        try:
            if not offline and not (interactive and _connect_or_stay(sh)):
                sh.connect()  # piped: a port that cannot be opened fails the run (exit 3), as `run` does
            if interactive:
                code = sh.run_interactive(initial)
            else:
                code = sh.run_piped(initial, source="--cmd")
                if not code or keep_going:
                    code = code or sh.run_piped(sys.stdin)
        except (KeyboardInterrupt, Terminated):
            if sh.robot is not None:
                sh.robot.halt()  # the panic stop before the close, as LiveRobot.leave gives a session
            raise
        finally:
            sh.disconnect()
    if code:
        raise typer.Exit(code)


def _connect_or_stay(sh: Shell) -> bool:
    """An interactive shell whose robot is not there (no device, nothing answering) starts
    disconnected, as after `disconnect`, and says why and what to type. True once handled."""
    from arosctl.cli.boundary import report
    from arosctl.cli.output import info
    from arosctl.errors import CannotOpen, NoSync

    try:
        sh.connect()
    except (CannotOpen, NoSync) as exc:
        report(exc)
        info("arosctl: the shell starts disconnected; type 'connect [PORT]' once the robot is there")
    return True
