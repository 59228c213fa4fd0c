"""The one place that turns exceptions into a one-line message, a hint and an exit code."""

from __future__ import annotations

import os
import re
import sys
import threading
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from typing import NamedTuple

from arosctl import errors
from arosctl.cli.exitcodes import ExitStatus
from arosctl.cli.output import info

EXIT_FOR: tuple[tuple[type[BaseException], ExitStatus], ...] = (
    (errors.UsageError, ExitStatus.USAGE),
    (errors.PortError, ExitStatus.CANNOT_OPEN),
    (errors.NoSync, ExitStatus.NO_SYNC),
    (errors.LinkLost, ExitStatus.LINK_LOST),
    (errors.RobotRefused, ExitStatus.ROBOT_REFUSED),
    (errors.BadFile, ExitStatus.BAD_FILE),
    (errors.MotionIncomplete, ExitStatus.MOTION_INCOMPLETE),
    (errors.Interrupted, ExitStatus.INTERRUPTED),
    (errors.ArosError, ExitStatus.ERROR),
)


QUOTE_LIMIT = 200  # characters of one rejected word or line an error message quotes
_LONG_RUN = re.compile(rf"\S{{{QUOTE_LIMIT + 1},}}")
CLI_HELP_HINT = "see 'arosctl --help' or 'arosctl COMMAND --help'"
SHELL_HELP_HINT = "type 'help' (or 'help COMMAND')"


class Place(NamedTuple):
    """Where the command being run came from, for its error lines: a batch file's line
    (`script.txt:3: `) and how to ask for help there (the shell has its own `help`)."""

    where: str = ""
    help_hint: str = CLI_HELP_HINT


class _Here(threading.local):
    """The place of the lines this thread is running. Per thread on purpose: a line's errors are
    said by the thread that runs it (a batch's, the shell's, a server's client), and a new thread
    starts with no place. It carries no session: the robot travels in an explicit SessionHandle."""

    place: Place | None = None


_HERE = _Here()


@contextmanager
def place(where: str | None = None, help_hint: str | None = None) -> Iterator[None]:
    """Errors inside the block say `where` (unchanged when None) and hint at `help_hint`."""
    before = _HERE.place
    now = current_place()
    _HERE.place = Place(now.where if where is None else where, help_hint or now.help_hint)
    try:
        yield
    finally:
        _HERE.place = before


def current_place() -> Place:
    return _HERE.place or Place()


def error(message: str, kind: str = "error") -> None:
    """The one-line error (or warning) on stderr, prefixed with where the command came from; what
    it quotes of a long input is cut (`clip_quoted`)."""
    info(f"arosctl: {kind}: {current_place().where}{clip_quoted(message)}")


def exit_status_for(exc: BaseException) -> ExitStatus:
    for cls, status in EXIT_FOR:
        if isinstance(exc, cls):
            return status
    return ExitStatus.ERROR


def is_internal(exc: BaseException) -> bool:
    """Not one of our documented errors, nor the system's (a file, a socket): a bug."""
    return not isinstance(exc, (errors.ArosError, OSError))


def report(exc: BaseException, *, debug: bool = False) -> ExitStatus:
    """Print `exc` for a person (stderr) and return the exit status it maps to."""
    status = exit_status_for(exc)
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    if is_internal(exc):
        # A bug of ours (an assertion, a TypeError…): never dress it up as the robot's or the user's fault.
        detail = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        info(f"arosctl: error: internal error, please report: {detail}")
        if not debug:
            info("  hint: run it again with --debug for the traceback, and include it in the report")
        return ExitStatus.ERROR
    message = str(exc) or type(exc).__name__
    error(message, getattr(exc, "report_as", "error"))
    hint = getattr(exc, "hint", None)
    if hint:
        info(f"  hint: {clip_quoted(hint)}")
    return status


def clip_quoted(message: str, limit: int = QUOTE_LIMIT) -> str:
    """`message` with every run of more than `limit` characters without a space (what a message
    quotes of a rejected line, a word, a path) cut to `limit`, saying how long it was: an error
    line stays a line, whatever it was given."""
    if len(message) <= limit:
        return message
    return _LONG_RUN.sub(lambda m: f"{m.group(0)[:limit]}… ({len(m.group(0)):,} characters)", message)


def stdout_closed() -> ExitStatus:
    """The reader of stdout left (`arosctl … | head -1`): normal in a pipeline, so no message.

    Whatever is still buffered can never be delivered; stdout is pointed at /dev/null so that
    nothing else (the interpreter's flush at exit included) trips over the closed pipe again.
    The robot was already stopped and its session closed by the `with` blocks unwound on the way
    here."""
    _stdout_to_devnull()
    return ExitStatus.PIPE_CLOSED


def output_failed(exc: OSError, code: int) -> int:
    """Stdout would not take the last of the output (`> /dev/full`): one line and exit 7, unless
    the command had already failed (`code`), perhaps saying this very thing. Stdout then points at
    /dev/null, so that the interpreter's own flush at exit does not fail again with a traceback."""
    from arosctl.cli.output import unwritable

    if not code:
        code = report(unwritable(exc))
    _stdout_to_devnull()
    return code


def _stdout_to_devnull() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass
