"""Which commands set a robot in motion, and which only stop it: one rule for the client session
(whether this session ever moved the robot) and for serve (who holds the motion, and which way out
of a client is dropped).

A way out is what a client sends before its CLOSE (VEL 0, RVEL 0, VEL2 0 0, ENABLE 0): it only
stops what moves. Motion is any other command that can move the wheels, and ENABLE 1.
"""

from __future__ import annotations

from arosctl.protocol.command_table import CommandSpec

_ZERO_TO_STOP = ("VEL", "RVEL", "ROTATE", "LATVEL")


def only_stops(spec: CommandSpec, argument: object) -> bool:
    """A command that only stops what moves: what a client sends before its CLOSE."""
    if spec.name == "ENABLE":
        return argument == 0
    if spec.name == "VEL2":
        return argument == [0, 0]
    return spec.moves and spec.name in _ZERO_TO_STOP and argument == 0


def sets_motion(spec: CommandSpec, argument: object) -> bool:
    """A command that can set the robot moving (ENABLE 1 among them), and not only stop it."""
    if only_stops(spec, argument):
        return False
    return spec.moves or (spec.name == "ENABLE" and argument == 1)
