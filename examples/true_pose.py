"""Go round three points with `drive_to` and print where odometry and the simulator's true pose say
the robot ended, back at its start: how far the odometry drifted on the way.

    python examples/true_pose.py [PORT]      # default: sim://?odometry_error=0.02,0.005,0.03

A simulator sends its true pose with every SIP (`robot.true_pose`, None on a real robot); the
odometry frame starts where the robot stood, so the true pose is compared in the same frame.
"""

from __future__ import annotations

import math
import sys

import arosctl

CORNERS = ((1500.0, 0.0), (1500.0, 1000.0), (0.0, 0.0))


def drift(port: str) -> tuple[float, float]:
    """Drive round the corners; return the odometry's distance from the true end (mm) and the
    true pose's distance from the start (mm)."""
    with arosctl.connect(port) as robot:
        robot.enable_motors()
        origin = robot.true_pose
        if origin is None:
            raise SystemExit("this needs a simulator: a real robot has no true pose to compare with")
        for x, y in CORNERS:
            robot.drive_to(x, y)
        odometry, true = robot.pose, robot.true_pose
        assert odometry is not None and true is not None
    # The true pose in the odometry frame: relative to where the robot truly started.
    a = math.radians(-origin.th_deg)
    dx, dy = true.x_mm - origin.x_mm, true.y_mm - origin.y_mm
    true_x, true_y = dx * math.cos(a) - dy * math.sin(a), dx * math.sin(a) + dy * math.cos(a)
    return math.hypot(odometry.x_mm - true_x, odometry.y_mm - true_y), math.hypot(true_x, true_y)


if __name__ == "__main__":
    port = sys.argv[1] if len(sys.argv) > 1 else "sim://?odometry_error=0.02,0.005,0.03"
    off, home = drift(port)
    print(f"odometry is {off:.0f} mm from the true pose; the robot is truly {home:.0f} mm from its start")
