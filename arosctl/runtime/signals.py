"""Signals as exceptions in the main thread, and a way out that no further signal can cut short.

SIGTERM and SIGHUP become `Terminated`, Ctrl-C stays `KeyboardInterrupt`, and Ctrl-Z (SIGTSTP)
becomes `Suspended`: every termination a user or a terminal can cause unwinds through the
`with LiveRobot(...)` blocks, and the robot is stopped and the session closed on the way out.

In a command (`terminate_on_signals`) the first signal latches: from then on, until `release()`
says the interruption was survived (the shell's prompt), every further SIGINT, SIGTERM, SIGHUP
or SIGTSTP is noted and not raised. So `timeout` (SIGTERM to the command, then to its group) or
an impatient second Ctrl-C cannot land between the panic stop and the CLOSE. A library script
may catch a KeyboardInterrupt and go on, so there nothing latches: the way out itself
(`LiveRobot.leave`, inside `signals_blocked`) holds what comes while it runs. Holding is done in the Python handler, not with
`pthread_sigmask`: the kernel hands a process-wide signal to any thread that does not block it
(the I/O thread among them), so a mask on the main thread alone holds nothing. The way out is
bounded (the wait for rest, then the close), so no third signal is needed to force it; SIGKILL
remains, and leaves the robot to its watchdog.

Ctrl-Z suspends for real once the robot is stopped (`suspend_now`: the default action, so job
control works as in any program); on `fg` nothing moves by itself.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

HELD = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGTSTP)
TAKEN = (signal.SIGTERM, signal.SIGHUP, signal.SIGTSTP)  # taken from their default action


class Terminated(SystemExit):
    """SIGTERM or SIGHUP arrived (or Ctrl-C, re-raised as one by `sigint`).

    A SystemExit, not an Exception: `except Exception` blocks do not swallow it, and asyncio
    (under prompt-toolkit) lets SystemExit and KeyboardInterrupt out of its callbacks while it
    hands every other BaseException to its exception handler."""

    def __init__(self, signum: int) -> None:
        super().__init__(130)
        self.signum = signum

    def __str__(self) -> str:
        return signal.Signals(self.signum).name


class Suspended(Terminated):
    """Ctrl-Z (SIGTSTP): the motion under way ends as interrupted and the robot is stopped;
    whoever ends the way out then suspends the process (`suspend_now`)."""

    def __init__(self) -> None:
        super().__init__(signal.SIGTSTP)


def sigint() -> Terminated:
    """Ctrl-C as a `Terminated`: Typer turns a KeyboardInterrupt into a silent exit 130, so the
    commands re-raise it as this on their way out and the error boundary can say what was done."""
    return Terminated(signal.SIGINT)


class _State:
    latching = False  # a command line's process: the first signal holds the rest (see the docstring)
    leaving: int | None = None  # the signal whose way out is under way
    holding = 0  # depth of `signals_blocked` blocks
    noted: list[int] = []  # signals that came while leaving or holding
    delivered: BaseException | None = None  # a callback's wish to end, on its way to the main thread
    ended_by_callback: list[BaseException] = []


def _on_signal(signum: int, _frame: FrameType | None) -> None:
    delivered, _State.delivered = _State.delivered, None
    if _State.leaving is not None or _State.holding:
        _State.noted.append(signum)
        return
    if _State.latching:
        _State.leaving = signum
    if delivered is not None:
        raise delivered
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    if signum == signal.SIGTSTP:
        raise Suspended
    raise Terminated(signum)


def deliver_to_main(exc: BaseException) -> None:
    """A callback's `SystemExit` or `KeyboardInterrupt`, raised in another thread, is raised in the
    main thread instead, as a Ctrl-C would be (it interrupts a wait there), so that the `with`
    block unwinds with the panic stop. (Through our SIGINT handler, `exc` itself; through Python's
    default one, a KeyboardInterrupt.)"""
    _State.ended_by_callback[:] = [exc]
    _State.delivered = exc
    if callable(signal.getsignal(signal.SIGINT)):  # (a SIGINT at SIG_DFL or SIG_IGN: nothing to deliver to)
        # A real signal, not `_thread.interrupt_main`: it also cuts short a `time.sleep` there.
        signal.pthread_kill(threading.main_thread().ident or 0, signal.SIGINT)


def wish_to_end(exc: BaseException | None) -> bool:
    """`exc` is a signal's, or a callback's delivered wish to end: the way out starts with the
    panic stop. (A script's own `sys.exit` in its `with` block is a normal end.)"""
    if isinstance(exc, KeyboardInterrupt | Terminated):
        return True
    return exc is not None and any(exc is e for e in _State.ended_by_callback)


def is_ours(handler: Any) -> bool:
    return handler is _on_signal


def release() -> None:
    """The interruption was survived (the shell goes on at its prompt): the next signal counts again.
    A SIGTERM or SIGHUP that came meanwhile is not survived: it is raised now, as it would have been."""
    ending = [sig for sig in _State.noted if sig in (signal.SIGTERM, signal.SIGHUP)]
    _State.leaving = None
    _State.noted.clear()
    if ending and threading.current_thread() is threading.main_thread():
        signal.raise_signal(ending[0])


def leaving() -> int | None:
    """The signal whose way out is under way, if any."""
    return _State.leaving


def take_signals(*, ctrl_z: bool = True) -> dict[int, Any]:
    """Install the handler for the signals still at their default action (a script's own handler is
    left alone), from the main thread only; returns the old handlers, for `give_back`. `ctrl_z`
    False leaves Ctrl-Z its default action (a simulator or a traffic tap, which drive no robot)."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    wanted: dict[int, Any] = {sig: signal.SIG_DFL for sig in TAKEN if ctrl_z or sig != signal.SIGTSTP}
    wanted[signal.SIGINT] = signal.default_int_handler
    taken: dict[int, Any] = {sig: signal.getsignal(sig) for sig, default in wanted.items()
                             if signal.getsignal(sig) is default}
    for sig in taken:
        signal.signal(sig, _on_signal)
    return taken


def give_back(taken: dict[int, Any]) -> None:
    """Put back what `take_signals` replaced, unless a way out is under way: a signal held until
    the process ends must not then take its default action (and cut the final line short)."""
    if _State.leaving is not None or threading.current_thread() is not threading.main_thread():
        return
    for sig, old in taken.items():
        if signal.getsignal(sig) is _on_signal:
            signal.signal(sig, old)


@contextmanager
def terminate_on_signals(*, ctrl_z: bool = True) -> Iterator[None]:
    """A command's signals: the first one latches (the rest are held until the process ends or
    `release`), so the way out of a command line is never cut short."""
    taken, was = take_signals(ctrl_z=ctrl_z), _State.latching
    _State.latching = True
    try:
        yield
    finally:
        if _State.leaving is None:
            _State.latching = was
        give_back(taken)


class signals_blocked:
    """Hold SIGINT/SIGTERM/SIGHUP/SIGTSTP while a stop or a close goes out, so it is never cut
    short. A signal held here is raised at the end of the outermost block, unless it belongs to a
    way out already under way (then it is only noted)."""

    def __enter__(self) -> None:
        self._taken: dict[int, Any] | None = None
        if threading.current_thread() is not threading.main_thread():
            return
        _State.holding += 1
        if _State.holding == 1:
            self._taken = {sig: signal.getsignal(sig) for sig in HELD if not is_ours(signal.getsignal(sig))}
            for sig in self._taken:
                signal.signal(sig, _on_signal)

    def __exit__(self, *exc: object) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        _State.holding -= 1
        if _State.holding:
            return
        for sig, old in (self._taken or {}).items():
            signal.signal(sig, old if old is not None else signal.SIG_DFL)
        if _State.leaving is None and _State.noted:
            first = _State.noted[0]
            _State.noted.clear()
            signal.raise_signal(first)  # as the kernel delivers a signal when its mask is lifted


def suspend_now() -> None:
    """Stop the process as Ctrl-Z's default action does; returns on `fg` (SIGCONT)."""
    if threading.current_thread() is not threading.main_thread():
        return
    old = signal.signal(signal.SIGTSTP, signal.SIG_DFL)
    try:
        os.kill(os.getpid(), signal.SIGTSTP)
    finally:
        signal.signal(signal.SIGTSTP, old)


@contextmanager
def waiting_on(condition: threading.Condition) -> Iterator[None]:
    """`with waiting_on(cond):` is `with cond:` for a thread that waits in it and may take a
    signal there. A signal's exception (Ctrl-C, SIGTERM) raised while `Condition.wait` takes the
    lock back leaves the lock not held, and the `with`'s release then raises "cannot release
    un-acquired lock" in its place: the interrupt would read as an internal error, and the way out
    would not know it was a signal. Here the signal's exception goes on as it is."""
    condition.acquire()
    try:
        yield
    except BaseException:
        try:
            condition.release()
        except RuntimeError:
            pass  # not held: the wait was cut short while taking it back
        raise
    else:
        condition.release()
