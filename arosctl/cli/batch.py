"""Run many CLI command lines over one robot session (`arosctl run`, the shell, piped input).

Each line has exactly the command line's syntax (it goes through the same Typer app), `#` starts
a comment, and two extra words exist here only: `wait SECONDS` (the session stays alive) and
`exit [CODE]`. Every command line is echoed to stderr before it runs.
"""

from __future__ import annotations

import shlex
import sys
from collections.abc import Callable, Iterable

from arosctl.cli.exitcodes import ExitStatus

NOT_IN_BATCH = {"run", "shell", "sim"}


class ExitRequested(Exception):
    def __init__(self, code: int) -> None:
        self.code = code


def run_line(line: str, robot: object) -> int:
    """One command line over the shared session; returns its exit status."""
    from arosctl.cli.main import main
    from arosctl.cli.session import shared_session

    try:
        words = shlex.split(line, comments=True)
    except ValueError as exc:
        print(f"arosctl: error: cannot parse the line: {exc}", file=sys.stderr)
        return ExitStatus.USAGE
    if not words:
        return ExitStatus.OK
    head = words[0].lower()
    if head == "wait":
        return _wait(words, robot)
    if head in ("exit", "quit"):
        raise ExitRequested(int(words[1]) if len(words) > 1 and words[1].isdigit() else 0)
    if head in NOT_IN_BATCH:
        print(f"arosctl: error: '{head}' cannot run inside a batch or the shell", file=sys.stderr)
        return ExitStatus.USAGE
    with shared_session(robot):  # type: ignore[arg-type]
        return main(words)


def _wait(words: list[str], robot: object) -> int:
    try:
        seconds = float(words[1])
    except (IndexError, ValueError):
        print("arosctl: error: usage: wait SECONDS", file=sys.stderr)
        return ExitStatus.USAGE
    if robot.wait_closed_or_lost(seconds):  # type: ignore[attr-defined]
        print(f"arosctl: error: link lost: {robot.lost}", file=sys.stderr)  # type: ignore[attr-defined]
        return ExitStatus.LINK_LOST
    return ExitStatus.OK


def run_lines(lines: Iterable[str], robot: object, *, keep_going: bool = False,
              echo: Callable[[str], None] | None = None) -> int:
    """Run each line; stop at the first failure unless `keep_going`; the first failure's code."""
    first_failure = 0
    for raw in lines:
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if echo:
            echo(line)
        try:
            code = run_line(line, robot)
        except ExitRequested as req:
            return req.code or first_failure
        if code and not first_failure:
            first_failure = int(code)
        if code and not keep_going:
            break
        if getattr(robot, "lost", None):
            return first_failure or int(ExitStatus.LINK_LOST)
    return first_failure
