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
    keep_going: Annotated[bool, typer.Option(
        "--keep-going", "-k", help="Go on after a failing line; the exit code is still the first failure's.")] = False,
    check: Annotated[bool, typer.Option(
        "--check", help="Only check the script (commands, options, values); open no port.")] = False,
) -> None:
    """Run commands (same syntax as the CLI; `wait SECONDS` pauses) over one session.

    The whole script is checked before its first line runs: an unknown command, a bad option or a
    bad value stops the run with exit 2 and nothing is sent (--check does only this). What depends
    on the robot's model (a transducer number) is checked with --model's, else once connected,
    before the first line runs. Errors name
    their line (script.txt:3: ...). The run stops at the first failing line with its exit code;
    with --keep-going it goes on, and the exit code is that of the first line that failed (0 if
    none did). -v echoes each line to stderr as it runs.
    """
    from arosctl.cli.batch import check_lines, run_line, run_lines
    from arosctl.cli.session import known_model, robot_session

    source = "<stdin>" if script == "-" else script
    if script == "-":
        lines = sys.stdin.read().splitlines()
    else:
        try:
            with open(script, encoding="utf-8") as f:
                lines = f.read().splitlines()
        except OSError as exc:
            raise BadFile(f"cannot read {script}: {exc.strerror or exc}") from None
        except UnicodeDecodeError:
            raise BadFile(f"cannot read {script}: not a text file (UTF-8)") from None
    code = check_lines(lines, source, known_model(conn))
    if code or check:
        raise typer.Exit(code)
    echo = (lambda line: conn.say(f"arosctl> {line}")) if conn.verbose else None
    with robot_session(conn) as robot:
        # Again with the connected robot's model: a line that needs it fails the run before the
        # first line has moved anything.
        code = check_lines(lines, source, robot.model)
        if code:
            raise typer.Exit(code)
        # Each line's stdout is the run's data (`batch_output`): what a send sent is said with -v.
        code = run_lines(lines, lambda line: run_line(line, robot, batch_verbose=conn.verbose), keep_going=keep_going,
                         echo=echo, lost=lambda: robot.lost is not None, source=source)
    if code:
        raise typer.Exit(code)
