"""Whether the robot may be asked to move: the session opened, and (from its latest SIP) the one
e-stop check and the motors.

The motions, `enable_motors` and the Python API all ask here, so the refusal reads the same
wherever it comes from (`RobotRefused`, exit 6 in the CLI).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from arosctl.errors import RobotRefused, UsageError
from arosctl.protocol.session import Phase

if TYPE_CHECKING:
    from arosctl.protocol.sip import Sip
    from arosctl.runtime.robot import LiveRobot

ESTOP_HINT = "release the STOP button, then try again"


def refuse_if_estopped(sip: Sip | None, doing: str | None = None) -> None:
    """`RobotRefused` when `sip` shows the e-stop pressed; `doing` says what could not be done."""
    if sip is not None and sip.estop:
        raise RobotRefused(f"{doing + ': ' if doing else ''}the robot's e-stop is pressed", ESTOP_HINT)


def refuse_unless_ready(sip: Sip) -> None:
    """`RobotRefused` unless `sip` shows the robot able to move: e-stop out, motors enabled."""
    refuse_if_estopped(sip)
    if not sip.motors_enabled:
        raise RobotRefused("the motors are disabled", "enable the motors first")


ENABLE_SEEN_WITHIN_SIPS = 3  # an ENABLE 1 this recent may not show yet: the SIPs in flight were sent before it
ENABLE_WAIT_S = 1.0


def ready_sip(robot: LiveRobot) -> Sip:
    """The SIP to judge the robot's readiness by: the latest, or, when it shows the motors off just
    after this session sent ENABLE 1 (`send ENABLE 1` then `drive` in a script), the first that
    shows them on, for up to a second: the SIPs already on their way were sent before the ENABLE."""
    sip = robot.latest_sip or robot.wait_for_sip(timeout=2.0, newer_than=0)
    asked = robot.session.enable_asked_at
    if sip.motors_enabled or asked is None or robot.sip_count > asked + ENABLE_SEEN_WITHIN_SIPS:
        return sip
    try:
        return robot.wait_for_sip(lambda s: s.motors_enabled, ENABLE_WAIT_S, newer_than=asked)
    except TimeoutError:
        return robot.latest_sip or sip


def refuse_unless_opened(robot: LiveRobot) -> None:
    """A session that only identified the robot (`open_session=False`, `--no-open`) cannot move it."""
    if robot.session.phase is Phase.IDENTIFIED:
        raise UsageError("the session was not opened (identified only): the robot cannot be moved",
                         "connect with the session opened (the default) to drive")
