"""Opening a robot session for a command: signals, link, handshake, and the guaranteed safe close."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from arosctl.cli.options import Connection
from arosctl.cli.session_handle import SessionHandle
from arosctl.runtime.robot import LiveRobot, RobotEvent

if TYPE_CHECKING:
    from arosctl.protocol.models import RobotModel


def checking_only(model: RobotModel | None = None) -> SessionHandle:
    """A handle under which a command runs up to the point where it would open its session, or
    open anything else (`stop_if_checking`), and no further (`run` checks a whole script this way
    before the first line runs): every option and value the command checks before connecting is
    checked, and nothing is sent. `model` is the robot's, when known (`known_model`): `run` checks
    again with the connected robot's, so that what depends on it (a transducer number) is checked too."""
    return SessionHandle(checking=True, check_model=model)


def stop_if_checking(handle: SessionHandle) -> None:
    """Where a command that opens no robot session would open a file, a port or a socket: a check
    (`checking_only`) ends here, every argument before it accepted."""
    if handle.checking:
        from arosctl.cli.main import ScriptChecked

        raise ScriptChecked


def known_model(conn: Connection) -> RobotModel | None:
    """The model of the robot this command will talk to, if known before connecting: a batch's
    connected robot (whose model a line's --model does not change), the one a check was given,
    else the one --model names."""
    handle = conn.handle
    if handle.shared is not None:
        return handle.shared.model
    if handle.checking and handle.check_model is not None:
        return handle.check_model
    if conn.model:
        from arosctl.protocol.models import get_model

        return get_model(conn.model)
    return None


STOPPED_AND_CLOSED = "the robot was stopped and the session closed"


def watchdog_s(robot: LiveRobot) -> float:
    """The robot's motion watchdog, from CONFIG when it said (PROTOCOL.md: 2 s by default)."""
    cfg = robot.config
    return cfg.watchdog_ms / 1000 if cfg is not None and cfg.watchdog_ms else 2.0


def lost_outcome(robot: LiveRobot) -> str:
    """After a loss: a closed link carries nothing; a silent one took our stop, unanswered."""
    done = "could not send stop" if robot.link_dead else "stop sent, not confirmed"
    return f"link lost: {done}; the robot's watchdog stops it within {watchdog_s(robot):g} s"


def close_outcome(robot: LiveRobot) -> str:
    """What closing `robot` did, built from what the session recorded (nothing reaches a robot over
    a lost link): the stop sent and seen, and whether the CLOSE went out."""
    if robot.lost is not None:
        return lost_outcome(robot)
    if not robot.close_sent:
        stopped = halt_outcome(robot) if robot.stop_sent else "no stop could be sent"
        return f"{stopped}; the session was not closed (no CLOSE sent)"
    if robot.stop_confirmed is False:
        return f"{halt_outcome(robot)} and the session closed"
    return STOPPED_AND_CLOSED


def halt_on_interrupt(robot: LiveRobot) -> str:
    """The shell's Ctrl-C during a command: the panic stop (`LiveRobot.halt`), the session kept; returns
    what was done, as the interrupt line says it."""
    robot.halt()
    return lost_outcome(robot) if robot.lost is not None else halt_outcome(robot)


def halt_outcome(robot: LiveRobot) -> str:
    from arosctl.runtime.robot import HALT_CONFIRM_S

    if robot.stop_confirmed is False:
        return f"emergency stop sent; the robot did not report standing still within {HALT_CONFIRM_S:g} s"
    return "the robot was stopped"


def note_closed(robot: LiveRobot, handle: SessionHandle) -> None:
    note_outcome(close_outcome(robot), handle)


def note_outcome(done: str, handle: SessionHandle) -> None:
    """What a command that leaves a robot by itself (no `LiveRobot`: a replay, a proxy) did about it."""
    handle.closed.append(done)


def interrupted_line(exc: BaseException, handle: SessionHandle) -> str:
    """The one line every signal prints: which signal, and what was done about the robot."""
    from arosctl.runtime.signals import Suspended

    name = "SIGINT" if isinstance(exc, KeyboardInterrupt) else (str(exc) or type(exc).__name__)
    if isinstance(exc, Suspended):
        name += ", suspended"  # Ctrl-Z: the command ends here, and the process stops until `fg`
    shared = handle.shared
    if shared is not None:
        done = lost_outcome(shared) if shared.lost is not None else halt_outcome(shared)
    elif handle.closed:
        done = handle.closed[-1]
    else:
        done = "no robot session was open"
    return f"arosctl: interrupted ({name}); {done}"


def offline() -> SessionHandle:
    """A handle under which no port may be opened: the shell is disconnected, and a robot command
    must not quietly open a port of its own (least of all an auto-detected one)."""
    return SessionHandle(offline=True)


@contextmanager
def robot_session(conn: Connection, **overrides: Any) -> Iterator[LiveRobot]:
    """`with robot_session(conn) as robot:` — every way out stops the robot and closes the session.
    Under a batch's or the shell's handle (`conn.handle`) that is their robot, and closing it is theirs."""
    handle = conn.handle
    shared = handle.shared
    if shared is not None or handle.checking:
        _refuse_session_options(shared)
    if handle.checking:
        from arosctl.cli.main import ScriptChecked

        raise ScriptChecked
    if shared is not None:
        require_link(shared)  # a batch's or the shell's link that is gone shows nothing as current
        yield shared
        return
    from arosctl.protocol import session as s
    from arosctl.runtime.connect import start_robot
    from arosctl.runtime.signals import terminate_on_signals

    def phases(ev: RobotEvent) -> None:
        if isinstance(ev.event, s.PhaseChanged):
            conn.say(f"arosctl: {ev.event.phase.value}" + (f" ({ev.event.detail})" if ev.event.detail else ""))

    with terminate_on_signals():
        robot = start_robot(conn.settings(**overrides), conn.say)
        with _noting_close(robot, handle):
            if conn.verbose:
                robot.add_listener(phases)
                from arosctl.runtime.connect import details_of

                for note in details_of(robot.link):
                    conn.say(f"arosctl: {note}")
            ident = robot.identity
            if ident is not None:
                conn.say(f"arosctl: connected to {ident.name!r} ({ident.robot_class} {ident.subclass}), "
                         f"model {robot.model.subclass}")
            yield robot


SESSION_OPTIONS = ("port", "baud", "model", "capture", "profile")


def _refuse_session_options(shared: LiveRobot | None) -> None:
    """A line of a batch or the shell runs on the session already open. An option that would
    choose another robot, or change how the session is opened or recorded, cannot apply to it:
    refused, instead of the line quietly running on the robot that is open."""
    from typer._click.core import ParameterSource
    from typer._click.globals import get_current_context

    ctx = get_current_context(silent=True)
    if ctx is None:
        return
    given = [name for name in SESSION_OPTIONS if ctx.get_parameter_source(name) is ParameterSource.COMMANDLINE]
    if not given:
        return
    from arosctl.errors import BadArgument

    flag = "--" + given[0]
    where = f" on {shared.link.description}" if shared is not None else ""
    raise BadArgument(f"{flag} does not apply here: every line runs on the session already open{where}",
                      f"give {flag} to the shell or to 'arosctl run' itself; in the shell, 'connect PORT' "
                      "changes robot")


@contextmanager
def _noting_close(robot: LiveRobot, handle: SessionHandle) -> Iterator[LiveRobot]:
    try:
        with robot:  # a signal: the panic stop, then the close (LiveRobot.leave)
            yield robot
    finally:
        note_closed(robot, handle)
        if robot.lost is not None:
            say_lost(robot)


def say_lost(robot: LiveRobot) -> None:
    """The one line after a loss, -q or not: what could (not) be done about the robot."""
    from arosctl.cli.output import info

    info(f"arosctl: {close_outcome(robot)}")


def require_link(robot: LiveRobot) -> None:
    """`LinkLost` (exit 5) once the link is gone: its last SIP is history, not the robot's state."""
    if robot.lost is not None:
        from arosctl.errors import LinkLost

        # No hint: the shared session's close, next, says what became of the robot (`say_lost`).
        raise LinkLost(f"link lost: {robot.lost}")


def first_sip(robot: LiveRobot, timeout: float = 2.0) -> Any:
    """The first SIP of the session (waits for one)."""
    from arosctl.errors import LinkLost

    require_link(robot)
    if robot.latest_sip is not None:
        return robot.latest_sip
    try:
        return robot.wait_for_sip(timeout=timeout, newer_than=0)
    except TimeoutError:
        raise LinkLost("the robot sent no SIP after OPEN", "is another client attached? check the link") from None
