"""`SessionHandle`: how the command lines of one invocation reach a robot, passed explicitly.

`main(argv, handle=…)` hands it to click as the context object; `@connection_options` gives it
to each command as `Connection.handle`, and `robot_session(conn)` reads it there. A batch (`run`,
the shell, piped input) makes one per line over its robot (`SessionHandle.over`); the shell,
disconnected, one that refuses to open a port (`offline`); `run`'s check, one that runs each line
only up to where it would open anything (`checking`). Nothing lives in a context variable or a
module global, so another thread (a server's client) can hold a handle of its own.

Kept apart from `session.py`, which imports the runtime: every command needs this, cheaply.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from arosctl.protocol.models import RobotModel
    from arosctl.runtime.robot import LiveRobot


class SessionHandle:
    """`shared`: the robot every command uses instead of opening its own; `offline`: no port may
    be opened; `checking`: a command stops where it would open its session or anything else, and
    `check_model` is the robot's model when known; `closed`: what each session that closed under
    this handle did about its robot, the last said by a signal's line; `batch_verbose`: a line of
    `run` or the piped shell, whose stdout is data only (`batch_output`), and the batch's -v
    count (None: a one-shot command or the interactive shell). (A plain class, as `Connection`
    is: start-up pays for no dataclass.)"""

    __slots__ = ("batch_verbose", "check_model", "checking", "closed", "offline", "shared")

    def __init__(self, *, shared: LiveRobot | None = None, offline: bool = False, checking: bool = False,
                 check_model: RobotModel | None = None, batch_verbose: int | None = None) -> None:
        self.shared, self.offline, self.checking, self.check_model = shared, offline, checking, check_model
        self.batch_verbose = batch_verbose
        self.closed: list[str] = []

    @classmethod
    def over(cls, robot: LiveRobot, batch_verbose: int | None = None) -> SessionHandle:
        """A line of a batch or the shell: it runs on `robot`, the session already open
        (`batch_verbose`: of `run` or the piped shell, with their -v count)."""
        return cls(shared=robot, batch_verbose=batch_verbose)

    def __repr__(self) -> str:
        return (f"SessionHandle(shared={self.shared!r}, offline={self.offline!r}, checking={self.checking!r}, "
                f"check_model={self.check_model!r}, closed={self.closed!r}, batch_verbose={self.batch_verbose!r})")


def current_handle() -> SessionHandle:
    """The handle `main` gave the command now running (click's context object), for a command
    without connection options; a fresh one outside `main` (a test calling a command directly)."""
    from typer._click.globals import get_current_context

    ctx = get_current_context(silent=True)
    obj = ctx.find_object(SessionHandle) if ctx is not None else None
    return obj if obj is not None else SessionHandle()
