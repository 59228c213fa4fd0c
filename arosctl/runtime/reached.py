"""A position goal the robot is already at: nothing to do, so the motion ends at once.

Without this, `drive --turn 0` (or `--distance 0`, or `--heading` the robot's own heading) sent
its command and then waited for the firmware to show that it had nowhere to go: about two
seconds of SIPs (`motion.ALREADY_THERE_SIPS`) to do nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from arosctl.protocol.odometry import Pose

if TYPE_CHECKING:
    from arosctl.runtime.motion import Goal

# HEAD takes whole degrees, so a robot within half of one of its goal is as close as it can be asked
# to get (the simulated firmware settles within the same half degree).
HEADING_REACHED_DEG = 0.5


def already_there(goal: Goal, pose: Pose) -> bool:
    """Whether `goal`, a position goal, asks the robot standing at `pose` to go nowhere."""
    if goal.kind == "velocity":
        return False
    (_name, value), = goal.commands
    if goal.kind in ("distance", "turn"):
        return value == 0
    return abs((value - pose.th_deg + 180.0) % 360.0 - 180.0) <= HEADING_REACHED_DEG
