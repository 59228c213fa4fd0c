"""Errors of the layers above the protocol (links, runtime, files), beside the protocol's own.

The CLI maps each class to one exit code in `arosctl.cli.boundary`; everything else raises these.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from arosctl.protocol.errors import (
    ArosError,
    BadArgument,
    LocalProtocolError,
    UnknownCommand,
    UnknownModel,
    UsageError,
)

if TYPE_CHECKING:
    from arosctl.runtime.motion import Motion

__all__ = [
    "ArosError",
    "BadArgument",
    "BadFile",
    "CannotOpen",
    "Interrupted",
    "LinkLost",
    "LocalProtocolError",
    "MotionIncomplete",
    "NoSync",
    "PortError",
    "RobotRefused",
    "UnknownCommand",
    "UnknownModel",
    "UsageError",
]


class PortError(ArosError):
    """The port could not be opened (no such device, permission, busy, refused)."""


CannotOpen = PortError  # the name the CLI's modules have always used


class NoSync(ArosError):
    """No robot completed the SYNC0/1/2 handshake."""


class LinkLost(ArosError):
    """The link went quiet or closed during a session."""


class RobotRefused(ArosError):
    """The robot will not do what was asked (motors disabled, e-stop pressed)."""


class MotionIncomplete(ArosError):
    """A motion ended before its goal: a stall, a bumper, or a timeout. The robot was stopped.

    `motion` is the `Motion` that says where the robot is and what stopped it. Reported as a
    warning, not an error: the command did what it could and says exactly how far it got."""

    report_as = "warning"

    def __init__(self, message: str, hint: str | None = None, *, motion: Motion | None = None) -> None:
        super().__init__(message, hint)
        self.motion = motion


class BadFile(ArosError):
    """A capture, map or configuration file is unreadable or malformed, or the output (stdout, a
    capture being written) cannot be written."""


class Interrupted(ArosError):
    """Ctrl-C, SIGTERM, SIGHUP or Ctrl-Z arrived; the robot was given the emergency stop and the session
    closed."""
