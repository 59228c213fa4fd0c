"""Documented exit codes (README "Exit codes"); scripts may rely on them."""

from __future__ import annotations

from enum import IntEnum


class ExitStatus(IntEnum):
    OK = 0
    ERROR = 1  # anything else that went wrong
    USAGE = 2  # bad command line, bad argument, out of range — nothing was sent
    CANNOT_OPEN = 3  # the port could not be opened
    NO_SYNC = 4  # no robot answered the handshake
    LINK_LOST = 5  # the robot stopped answering mid-session
    ROBOT_REFUSED = 6  # motors disabled, e-stop pressed
    BAD_FILE = 7  # a capture, map or config file could not be read, or the output could not be written
    MOTION_INCOMPLETE = 8  # the motion did not complete (stall, bumper, timeout); the robot was stopped
    INTERRUPTED = 130  # Ctrl-C, SIGTERM, SIGHUP, Ctrl-Z (suspended once the robot is stopped)
    PIPE_CLOSED = 141  # stdout's reader left early (`| head -1`), as SIGPIPE ends coreutils: 128 + 13
