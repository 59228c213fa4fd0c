"""Follow a wall on the robot's right at half a metre, steering by sonar, for a while.

    python examples/wall_follower.py [PORT] [SECONDS]     # default: sim:// and 20 s

A proportional controller on the nearest right-hand range; a wall ahead turns the robot left.
The set-points go out with every SIP, which also keeps the firmware's watchdog fed.
"""

from __future__ import annotations

import sys

import arosctl

TARGET_MM = 500.0  # distance to keep from the wall
AHEAD_MM = 700.0  # closer than this straight ahead: turn away
SPEED_MM_S = 250
GAIN_DEG_S_PER_MM = 0.1
MAX_TURN_DEG_S = 25.0


def follow(port: str = "sim://", seconds: float = 20.0) -> tuple[float, float, float]:
    """Follow the wall; return the distance driven and the nearest and farthest wall ranges (mm)."""
    with arosctl.connect(port) as robot:
        robot.enable_motors()
        poses = {i: robot.model.sonar_pose(i) for i in robot.model.transducers}
        headings = {i: pose.heading_deg for i, pose in poses.items() if pose is not None}
        right = [i for i, h in headings.items() if -100 <= h <= -40]
        ahead = [i for i, h in headings.items() if -20 <= h <= 20]
        ranges: dict[int, int] = {}
        seen: list[float] = []
        start = robot.pose
        assert start is not None
        for sip in robot.sips(timeout=seconds):
            ranges.update(sip.sonar)  # each SIP carries the transducers fired since the last
            side = min((ranges[i] for i in right if i in ranges), default=None)
            front = min((ranges[i] for i in ahead if i in ranges), default=None)
            if front is not None and front < AHEAD_MM:
                vel, rvel = SPEED_MM_S // 3, MAX_TURN_DEG_S
            elif side is None:
                vel, rvel = SPEED_MM_S, 0.0
            else:
                seen.append(side)
                error = side - TARGET_MM  # too far: turn right (negative), towards the wall
                rvel = max(-MAX_TURN_DEG_S, min(MAX_TURN_DEG_S, -GAIN_DEG_S_PER_MM * error))
                vel = SPEED_MM_S
            robot.send("VEL", vel)
            robot.send("RVEL", round(rvel))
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
