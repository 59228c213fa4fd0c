"""Errors of the layers above the protocol (links, runtime, files), beside the protocol's own.

The CLI maps each class to one exit code in `arosctl.cli.boundary`; everything else raises these.
"""

from __future__ import annotations

from arosctl.protocol.errors import (
    ArosError,
    BadArgument,
    LocalProtocolError,
    RemoteProtocolError,
    UnknownCommand,
    UnknownModel,
)

__all__ = [
    "ArosError",
    "BadArgument",
    "BadFile",
    "CannotOpen",
    "Interrupted",
    "LinkLost",
    "LocalProtocolError",
    "NoSync",
    "RemoteProtocolError",
    "RobotRefused",
    "UnknownCommand",
    "UnknownModel",
]


class CannotOpen(ArosError):
    """The port could not be opened (no such device, permission, busy, refused)."""


class NoSync(ArosError):
    """No robot completed the SYNC0/1/2 handshake."""


class LinkLost(ArosError):
    """The link went quiet or closed during a session."""


class RobotRefused(ArosError):
    """The robot will not do what was asked (motors disabled, e-stop pressed)."""


class BadFile(ArosError):
    """A capture, map or configuration file is unreadable or malformed."""


class Interrupted(ArosError):
    """Ctrl-C, SIGTERM or SIGHUP arrived; the robot was stopped and the session closed."""
