"""Log every SIP to CSV while the robot drives a slow arc.

    python examples/sips_to_csv.py [PORT] [SECONDS] [FILE]   # default: sim://, 5 s, stdout

`robot.on_sip` runs the writer in the session's I/O thread, beside the drive in this one.
"""

from __future__ import annotations

import csv
import sys
import time
from typing import TextIO

import arosctl

COLUMNS = ["t", "x_mm", "y_mm", "th_deg", "vel_mm_s", "rotvel_deg_s", "battery_v", "stalled", "sonar_readings"]


def log_sips(out: TextIO, port: str = "sim://", seconds: float = 5.0) -> int:
    """Drive an arc for `seconds`, writing one CSV row per SIP to `out`; return the row count."""
    writer = csv.writer(out)
    writer.writerow(COLUMNS)
    rows = 0

    def row(sip: arosctl.Sip) -> None:
        nonlocal rows
        writer.writerow([f"{time.time():.3f}", f"{sip.x_mm:.1f}", f"{sip.y_mm:.1f}", f"{sip.th_deg:.2f}",
                         f"{sip.vel_mm_s:.0f}", f"{sip.rotvel_deg_s:.1f}", f"{sip.battery_v:.1f}",
                         int(sip.left_stall or sip.right_stall), len(sip.sonar)])
        rows += 1

    with arosctl.connect(port) as robot:
        robot.enable_motors()
        off = robot.on_sip(row)
        try:
            robot.drive(vel=200, rvel=10, duration=seconds)
        finally:
            off()
    return rows


if __name__ == "__main__":
    port = sys.argv[1] if len(sys.argv) > 1 else "sim://"
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 5.0
    if len(sys.argv) > 3:
        with open(sys.argv[3], "w", newline="", encoding="utf-8") as f:
            n = log_sips(f, port, seconds)
    else:
        n = log_sips(sys.stdout, port, seconds)
    print(f"{n} SIPs logged", file=sys.stderr)
