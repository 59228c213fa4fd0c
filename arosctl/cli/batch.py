"""Run many CLI command lines over one robot session (`arosctl run`, the shell, piped input).

Each line has exactly the command line's syntax (it goes through the same Typer app), `#` starts
a comment, and two extra words exist here only: `wait SECONDS` (the session stays alive) and
`exit [CODE]`. With -v each command line is echoed to stderr before it runs. Errors name their
line (`script.txt:3: no such command 'x'`). `run` checks the whole script first (`check_lines`):
a line with an unknown command, a bad option or a bad value fails the run before anything is sent;
once connected, it checks again with the robot's model (a transducer number), before the first line.
"""

from __future__ import annotations

import shlex
import sys
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

from arosctl.cli.exitcodes import ExitStatus
from arosctl.cli.output import info
from arosctl.errors import BadArgument

if TYPE_CHECKING:
    from arosctl.protocol.models import RobotModel

# Commands whose only ways to the outside are `robot_session` and `stop_if_checking` (or, for
# decode, stdout, which the check discards): the check runs them up to there, so the values they
# check before connecting or opening anything are checked too. The others are only parsed.
CHECKED_BY_RUNNING = {"sync", "status", "config", "drive", "send", "sonar-poll", "say", "decode", "plot", "sniff"}
BATCH_WORDS = ("wait", "exit", "quit")


class ExitRequested(Exception):
    def __init__(self, code: int) -> None:
        self.code = code


def _error(message: str) -> None:
    from arosctl.cli.boundary import error

    error(message)


def split_line(line: str) -> list[str] | None:
    """A line's words as the shell would split them; None (reported) if it cannot be parsed."""
    try:
        return shlex.split(line, comments=True)
    except ValueError as exc:
        _error(f"cannot parse the line: {exc}")
        return None


def unknown_command(head: str, extra: Iterable[str] = ()) -> int | None:
    """USAGE (reported, with suggestions) if `head` names no command; None if it does."""
    import difflib

    from arosctl.cli.boundary import current_place
    from arosctl.cli.main import COMMAND_MODULES

    known = [*COMMAND_MODULES, *BATCH_WORDS, *extra]
    if head in known:
        return None
    _error(f"no such command {head!r}")
    close = difflib.get_close_matches(head, known, n=3, cutoff=0.6)
    info(f"  hint: {'did you mean: ' + ', '.join(close) + '? ' if close else ''}{current_place().help_hint}")
    return ExitStatus.USAGE


def refuse_in_batch(head: str) -> int | None:
    """USAGE (said) when `head` is no command, or one that cannot be a line of a batch; else None."""
    from arosctl.cli.main import runs_in_batch

    bad = unknown_command(head) if not head.startswith("-") else None
    if bad is not None:
        return bad
    if not runs_in_batch(head):
        _error(f"'{head}' cannot run inside a batch or the shell")
        return ExitStatus.USAGE
    return None


def exit_code(words: list[str]) -> int:
    """The code of `exit [CODE]`: 0 without one, else a number 0…255 (an exit status has no more:
    `exit 256` would read as success); anything else is a `BadArgument`."""
    import re

    if len(words) > 2:
        raise BadArgument(f"{words[0]}: one exit code at most, not {len(words) - 1} words", "usage: exit [CODE]")
    if len(words) < 2:
        return 0
    if not re.fullmatch(r"[0-9]+", words[1]) or int(words[1]) > 255:
        raise BadArgument(f"{words[0]} {words[1]}: the exit code must be a number 0…255", "usage: exit [CODE]")
    return int(words[1])


def check_exit(words: list[str]) -> None:
    """`exit [CODE]` / `quit` end the batch (or the shell); a bad CODE is a `BadArgument`."""
    if words and words[0].lower() in ("exit", "quit"):
        raise ExitRequested(exit_code(words))


def run_line(line: str, robot: object, batch_verbose: int | None = None) -> int:
    """One command line over the shared session; returns its exit status. `batch_verbose`: the
    line is one of `run` or the piped shell (with their -v count): its stdout is data only."""
    from arosctl.cli.main import main
    from arosctl.cli.session_handle import SessionHandle

    words = split_line(line)
    if words is None:
        return ExitStatus.USAGE
    if not words:
        return ExitStatus.OK
    try:
        check_exit(words)
    except BadArgument as exc:
        from arosctl.cli.boundary import report

        return report(exc)
    head = words[0].lower()
    if head == "wait":
        return _wait(words, robot)
    refused = refuse_in_batch(head)
    if refused is not None:
        return refused
    return main(words, handle=SessionHandle.over(robot, batch_verbose))  # type: ignore[arg-type]


def _wait_seconds(words: list[str]) -> float | None:
    import math

    try:
        seconds = float(words[1])
    except (IndexError, ValueError):
        seconds = -1.0
    if len(words) != 2 or not math.isfinite(seconds) or seconds < 0:
        _error("usage: wait SECONDS (a number, 0 or more)")
        return None
    return seconds


def _wait(words: list[str], robot: object) -> int:
    seconds = _wait_seconds(words)
    if seconds is None:
        return ExitStatus.USAGE
    if robot.wait_closed_or_lost(seconds):  # type: ignore[attr-defined]
        _error(f"link lost: {robot.lost}")  # type: ignore[attr-defined]
        return ExitStatus.LINK_LOST
    return ExitStatus.OK


def check_line(line: str, model: RobotModel | None = None) -> int:
    """Check one line as running it would, sending nothing: 0, or the (reported) usage error.
    `model`: the robot's, when known (see `checking_only`)."""
    import contextlib
    import io

    from arosctl.cli.main import main
    from arosctl.cli.session import checking_only

    words = split_line(line)
    if words is None:
        return ExitStatus.USAGE
    if not words:
        return ExitStatus.OK
    head = words[0].lower()
    if head in ("exit", "quit"):
        try:
            exit_code(words)
        except BadArgument as exc:
            from arosctl.cli.boundary import report

            return report(exc)
        return ExitStatus.OK
    if head == "wait":
        return ExitStatus.OK if _wait_seconds(words) is not None else ExitStatus.USAGE
    refused = refuse_in_batch(head)
    if refused is not None:
        return refused
    # What the check prints (a --dry-run's packets, notes) is not the run's: only its errors are shown.
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(words, parse_only=head not in CHECKED_BY_RUNNING, handle=checking_only(model))
    if code:
        sys.stderr.write(err.getvalue())
    return code


def check_lines(lines: list[str], source: str, model: RobotModel | None = None) -> int:
    """Check every line of a script (each error names its line); USAGE if any is wrong. `model`:
    the robot's, when known (--model, or once connected), for the checks that depend on it."""
    from arosctl.cli.boundary import place

    failed = 0
    for number, raw in enumerate(lines, 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        with place(f"{source}:{number}: "):
            failed += bool(check_line(line, model))
    return ExitStatus.USAGE if failed else ExitStatus.OK


def run_lines(lines: Iterable[str], execute: Callable[[str], int], *, keep_going: bool = False,
              echo: Callable[[str], None] | None = None, lost: Callable[[], bool] = lambda: False,
              source: str | None = None, help_hint: str | None = None) -> int:
    """Run each line with `execute`; stop at the first failure unless `keep_going` (or when
    `lost()` says the link went). The exit code is the first failure's, even if later lines fail
    too (or succeed). Errors are prefixed with `source:LINE: ` when `source` is given."""
    from arosctl.cli.boundary import place

    first_failure = 0
    for number, raw in enumerate(lines, 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if echo:
            echo(line)
        try:
            with place(f"{source}:{number}: " if source else "", help_hint):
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
