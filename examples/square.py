"""Drive a square and print how far the odometry says the robot ended from where it started.

    python examples/square.py [PORT] [SIDE_MM]      # default: sim:// and 1000 mm

On a real robot the error is mostly wheel slip and the turns; on the simulator, only rounding.
"""

from __future__ import annotations

import math
import sys

import arosctl


def square(port: str = "sim://", side_mm: float = 1000.0) -> tuple[float, float]:
    """Drive the square; return the position error (mm) and the heading error (degrees)."""
    with arosctl.connect(port) as robot:
        robot.enable_motors()
        start = robot.pose
        assert start is not None
        for _ in range(4):
            robot.drive(distance=side_mm)
            robot.turn(90)
        end = robot.pose
        assert end is not None
    position_error = math.hypot(end.x_mm - start.x_mm, end.y_mm - start.y_mm)
    heading_error = (end.th_deg - start.th_deg + 180.0) % 360.0 - 180.0
    return position_error, heading_error


if __name__ == "__main__":
    port = sys.argv[1] if len(sys.argv) > 1 else "sim://"
    side = float(sys.argv[2]) if len(sys.argv) > 2 else 1000.0
    mm, deg = square(port, side)
    print(f"pose error after a {side:.0f} mm square: {mm:.1f} mm, {deg:+.1f}°")
