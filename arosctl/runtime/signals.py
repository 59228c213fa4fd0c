"""Turn SIGTERM and SIGHUP into an exception in the main thread, like Ctrl-C's KeyboardInterrupt.

So every termination a user or a terminal can cause unwinds through the `with Robot(...)`
blocks, and the robot is stopped and the session closed on the way out.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class Terminated(SystemExit):
    """SIGTERM or SIGHUP arrived.

    A SystemExit, not an Exception: `except Exception` blocks do not swallow it, and asyncio
    (under prompt-toolkit) lets SystemExit and KeyboardInterrupt out of its callbacks while it
    hands every other BaseException to its exception handler."""

    def __init__(self, signum: int) -> None:
        super().__init__(130)
        self.signum = signum

    def __str__(self) -> str:
        return signal.Signals(self.signum).name


def sigint() -> Terminated:
    """Ctrl-C as a `Terminated`: Typer turns a KeyboardInterrupt into a silent exit 130, so the
    commands re-raise it as this on their way out and the error boundary can say what was done."""
    return Terminated(signal.SIGINT)


def _raise(signum: int, _frame: FrameType | None) -> None:
    raise Terminated(signum)


@contextmanager
def terminate_on_signals() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {sig: signal.signal(sig, _raise) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


class signals_blocked:
    """Hold SIGINT/SIGTERM/SIGHUP while a close sequence goes out, so it is never cut short."""

    def __enter__(self) -> None:
        self._old: set[int] | None = None
        if threading.current_thread() is threading.main_thread():
            held = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
            self._old = {int(x) for x in signal.pthread_sigmask(signal.SIG_BLOCK, held)}

    def __exit__(self, *exc: object) -> None:
        if self._old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self._old)
