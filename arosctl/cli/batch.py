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


class ExitRequested(Exception):
    def __init__(self, code: int) -> None:
        self.code = code


def split_line(line: str) -> list[str] | None:
    """A line's words as the shell would split them; None (reported) if it cannot be parsed."""
    try:
        return shlex.split(line, comments=True)
    except ValueError as exc:
        print(f"arosctl: error: cannot parse the line: {exc}", file=sys.stderr)
        return None


def check_exit(words: list[str]) -> None:
    """`exit [CODE]` / `quit` end the batch (or the shell)."""
    if words and words[0].lower() in ("exit", "quit"):
        raise ExitRequested(int(words[1]) if len(words) > 1 and words[1].isdigit() else 0)


def run_line(line: str, robot: object) -> int:
    """One command line over the shared session; returns its exit status."""
    from arosctl.cli.main import main, runs_in_batch
    from arosctl.cli.session import shared_session

    words = split_line(line)
    if words is None:
        return ExitStatus.USAGE
    if not words:
        return ExitStatus.OK
    check_exit(words)
    head = words[0].lower()
    if head == "wait":
        return _wait(words, robot)
    if not runs_in_batch(head):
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


def run_lines(lines: Iterable[str], execute: Callable[[str], int], *, keep_going: bool = False,
              echo: Callable[[str], None] | None = None, lost: Callable[[], bool] = lambda: False) -> int:
    """Run each line with `execute`; stop at the first failure unless `keep_going` (or when
    `lost()` says the link went); the first failure's code."""
    first_failure = 0
    for raw in lines:
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if echo:
            echo(line)
        try:
            code = execute(line)
        except ExitRequested as req:
            return req.code or first_failure
        if code and not first_failure:
            first_failure = int(code)
        if code and not keep_going:
            break
        if lost():
            return first_failure or int(ExitStatus.LINK_LOST)
    return first_failure
