"""Follow a wall on the robot's right at half a metre, steering by sonar, for a while.

    python examples/wall_follower.py [PORT] [SECONDS]     # default: sim:// and 20 s

A proportional controller on the nearest right-hand range; a wall ahead turns the robot left.
`robot.nearest(lo, hi)` gives the nearest return in a sector of bearings (from the sonar ring
`robot.ranges()` gathers over the sonar cycle; the bearings are `robot.model.sonar_pose(i)`'s),
and `robot.set_velocity()` holds the set-point (arosctl keeps it alive past the watchdog), so the
loop sets a new one only when a new SIP has brought new ranges.
"""

from __future__ import annotations

import sys

import arosctl

TARGET_MM = 500.0  # distance to keep from the wall
AHEAD_MM = 700.0  # closer than this straight ahead: turn away
SPEED_MM_S = 250
GAIN_DEG_S_PER_MM = 0.1
MAX_TURN_DEG_S = 25.0
RIGHT = (-100.0, -40.0)  # bearings of the right-hand transducers, degrees (+ left)
AHEAD = (-20.0, 20.0)


def follow(port: str = "sim://", seconds: float = 20.0) -> tuple[float, float, float]:
    """Follow the wall; return the distance driven and the nearest and farthest wall ranges (mm)."""
    with arosctl.connect(port) as robot:
        robot.enable_motors()
        seen: list[float] = []
        start = robot.pose
        assert start is not None
        for _sip in robot.sips(timeout=seconds):
            side, front = robot.nearest(*RIGHT, timeout=0), robot.nearest(*AHEAD, timeout=0)
            if front is not None and front.range_mm < AHEAD_MM:
                vel, rvel = SPEED_MM_S // 3, MAX_TURN_DEG_S
            elif side is None:
                vel, rvel = SPEED_MM_S, 0.0
            else:
                seen.append(side.range_mm)
                error = side.range_mm - TARGET_MM  # too far: turn right (negative), towards the wall
                rvel = max(-MAX_TURN_DEG_S, min(MAX_TURN_DEG_S, -GAIN_DEG_S_PER_MM * error))
                vel = SPEED_MM_S
            robot.set_velocity(vel=vel, rvel=rvel)
        robot.stop()
        end = robot.pose
        assert end is not None
    return end.distance_mm - start.distance_mm, min(seen, default=0.0), max(seen, default=0.0)


if __name__ == "__main__":
    port = sys.argv[1] if len(sys.argv) > 1 else "sim://"
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
    driven, nearest, farthest = follow(port, seconds)
    print(f"followed the wall for {seconds:g} s: {driven:.0f} mm driven, "
          f"wall {nearest:.0f}–{farthest:.0f} mm away on the right")
