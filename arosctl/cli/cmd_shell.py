"""`arosctl shell`: the interactive REPL with the live dashboard and teleop keys."""

from __future__ import annotations

from typing import Annotated

import typer

from arosctl.cli.main import app, standalone
from arosctl.cli.options import Connection, connection_options
from arosctl.cli.output import stdin_is_terminal


@standalone
@app.command(epilog="Examples: arosctl shell --port sim://   |   arosctl shell --cmd 'drive --enable --turn 90; "
             "status'   |   echo 'status --json' | arosctl shell --port sim://")
@connection_options
def shell(
    conn: Connection,
    cmd: Annotated[str | None, typer.Option("--cmd", "-c", help="Run these commands first ('a; b'), then stay.")]
    = None,
    max_vel: Annotated[float | None, typer.Option("--max-vel", help="Teleop speed limit, mm/s.")] = None,
    max_rvel: Annotated[float | None, typer.Option("--max-rvel", help="Teleop turn-rate limit, deg/s.")] = None,
    deadman: Annotated[float, typer.Option("--deadman", min=0.1, help="Teleop: stop when no key came for this long, "
                                           "seconds.")] = 0.6,
    latched: Annotated[bool, typer.Option("--latched", help="Teleop: keep the last speed (no deadman).")] = False,
    ros: Annotated[bool, typer.Option("--ros", help="Teleop: ROS keyboard layout (u i o / j k l / m , .).")] = False,
    offline: Annotated[bool, typer.Option("--offline", help="Start without connecting (use 'connect' later).")]
    = False,
) -> None:
    """An interactive shell: every command, a live dashboard, and keyboard teleop."""
    import sys

    from arosctl.cli.shell import Shell
    from arosctl.runtime.signals import terminate_on_signals

    interactive = stdin_is_terminal() and sys.stdout.isatty()  # piped: no prompt session, no escape codes
    sh = Shell(conn, max_vel=max_vel if max_vel is not None else conn.limits.get("max_vel"),
               max_rvel=max_rvel if max_rvel is not None else conn.limits.get("max_rvel"),
               deadman_s=deadman, latched=latched, ros=ros)
    sh.interactive = interactive
    initial = [c.strip() for c in (cmd or "").split(";") if c.strip()]
    code = 0
    with terminate_on_signals():
        try:
            if not offline:
                sh.connect()
            if interactive:
                code = sh.run_interactive(initial)
            else:
                code = sh.run_piped(initial)
                if not code:
                    code = sh.run_piped(sys.stdin)
        finally:
            sh.disconnect()
    if code:
        raise typer.Exit(code)
