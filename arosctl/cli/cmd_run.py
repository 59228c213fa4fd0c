"""`arosctl run`: a batch of commands, one per line, over a single robot session."""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from arosctl.cli.main import app, standalone
from arosctl.cli.options import Connection, connection_options
from arosctl.errors import BadFile


@standalone
@app.command(epilog="Example: printf 'drive --enable --distance 500\\nwait 1\\nstatus --json\\n' | "
             "arosctl run --port sim:// -")
@connection_options
def run(
    conn: Connection,
    script: Annotated[str, typer.Argument(metavar="FILE|-", help="Commands, one per line (- = stdin).")],
    keep_going: Annotated[bool, typer.Option("--keep-going", "-k", help="Go on after a failing line.")] = False,
) -> None:
    """Run commands (same syntax as the CLI; `wait SECONDS` pauses) over one session."""
    from arosctl.cli.batch import run_line, run_lines
    from arosctl.cli.session import robot_session

    if script == "-":
        lines = sys.stdin.read().splitlines()
    else:
        try:
            with open(script, encoding="utf-8") as f:
                lines = f.read().splitlines()
        except OSError as exc:
            raise BadFile(f"cannot read {script}: {exc.strerror or exc}") from None
    with robot_session(conn) as robot:
        code = run_lines(lines, lambda line: run_line(line, robot), keep_going=keep_going,
                         echo=lambda line: conn.say(f"arosctl> {line}"), lost=lambda: robot.lost is not None)
    if code:
        raise typer.Exit(code)
