"""The simulated laser: a SICK LMS-200-like scanner at the model's laser mount.

A client starts it the way the vendor library does with a simulator (PROTOCOL.md §6.1, §6.10):
the old commands 36/37/38/35 (field of view start and end in degrees, resolution in hundredths of
a degree, then 35 2 to start) or their newer numbers SIM_LRF_SET_FOV_START/END, SIM_LRF_SET_RES
and SIM_LRF_ENABLE (230–233). Mode 2 sends extended packets (0x61), 1 the older 0x60, 0 stops.
Once started the robot sends one complete scan per SIP cycle, split into packets of at most
32 readings. Each reading is one ray against the map's lines and points and the other robots
(`World.rays`, which walks the same grid index sonar uses), up to 32 m; nothing within range is
reported as the maximum range.

The mount comes from `protocol.laser_mounts` (the vendor's parameter files); a model whose laser
type is empty has none, and the start commands are then only logged. Upside-down mounts (`flipped`)
are not mirrored: the simulated readings run counter-clockwise from the field of view's start,
as the robot sees them from above.
"""

from __future__ import annotations

import math

from arosctl.protocol.laser_mounts import LaserMount
from arosctl.protocol.server_packets import encode_sim_laser, encode_sim_laser_ext
from arosctl.sim.world import World

LASER_MAX_MM = 32000
READINGS_PER_PACKET = 32
MODE_OFF, MODE_BASIC, MODE_EXTENDED = 0, 1, 2
FLAG_MOVED = 0x01
MAX_READINGS = 1441  # 0.25° over 360°: far beyond any real scanner, keeps a typo from stalling the loop


class SimulatedLaser:
    """The laser's settings and its scans; the firmware asks for packets once per SIP cycle."""

    def __init__(self, mount: LaserMount | None) -> None:
        self.mount = mount
        self.reset()

    def reset(self) -> None:
        self.mode = MODE_OFF
        self._last: tuple[tuple[float, ...], list[int]] | None = None
        self.fov_start_deg = -90.0
        self.fov_end_deg = 90.0
        self.res_deg = 1.0
        self.scans = 0

    # ---- settings (from the commands) ----------------------------------------------------------

    def set_mode(self, mode: int) -> str:
        if self.mount is None:
            return "laser start ignored: this model has no laser"
        self.mode = mode if mode in (MODE_OFF, MODE_BASIC, MODE_EXTENDED) else MODE_EXTENDED
        if self.mode == MODE_OFF:
            return "laser stopped"
        kind = "0x61" if self.mode == MODE_EXTENDED else "0x60"
        return (f"laser started ({kind}): {self.fov_start_deg:g}° to {self.fov_end_deg:g}° every {self.res_deg:g}°, "
                f"{self.count} readings")

    def set_fov_start(self, deg: int) -> None:
        self.fov_start_deg = float(max(-180, min(180, deg)))

    def set_fov_end(self, deg: int) -> None:
        self.fov_end_deg = float(max(-180, min(180, deg)))

    def set_resolution(self, hundredths: int) -> None:
        if hundredths > 0:
            self.res_deg = hundredths / 100.0

    @property
    def on(self) -> bool:
        return self.mode != MODE_OFF

    @property
    def count(self) -> int:
        span = abs(self.fov_end_deg - self.fov_start_deg)
        return min(MAX_READINGS, int(span / self.res_deg + 1e-9) + 1)

    def bearings_deg(self) -> list[float]:
        """Each reading's angle from the robot's heading, in the order they are sent."""
        step = self.res_deg if self.fov_end_deg >= self.fov_start_deg else -self.res_deg
        base = self.fov_start_deg + (self.mount.th_deg if self.mount else 0.0)
        return [base + i * step for i in range(self.count)]

    # ---- scanning -------------------------------------------------------------------------------

    def scan(self, world: World, x: float, y: float, th: float, me: object = None) -> list[int]:
        """One scan from the robot's true pose (mm, mm, rad): ranges in mm, counter-clockwise."""
        m = self.mount
        assert m is not None
        # Nothing moved since the last scan (this robot, the others, the settings): same readings.
        key = (x, y, th, self.fov_start_deg, self.fov_end_deg, self.res_deg, *(v for b in world.bodies for v in (b.x, b.y)))
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        c, s = math.cos(th), math.sin(th)
        lx, ly = x + m.x_mm * c - m.y_mm * s, y + m.x_mm * s + m.y_mm * c
        headings = [th + math.radians(b) for b in self.bearings_deg()]
        self.scans += 1
        ranges = [LASER_MAX_MM if r is None else min(LASER_MAX_MM, round(r))
                  for r in world.rays(lx, ly, headings, LASER_MAX_MM, me)]
        self._last = (key, ranges)
        return ranges

    def packets(self, ranges: list[int], odometry: tuple[int, int, int], moved: bool) -> list[bytes]:
        """The scan as the wire carries it: packets of at most 32 readings, first to last."""
        total = len(ranges)
        out = []
        for first in range(0, total, READINGS_PER_PACKET):
            part = tuple(ranges[first:first + READINGS_PER_PACKET])
            if self.mode == MODE_BASIC:
                x, y, th = (max(-32768, min(32767, v)) for v in odometry)
                out.append(encode_sim_laser(x, y, th, total, first, part))
            else:
                out.append(encode_sim_laser_ext(total, first, part, 0, FLAG_MOVED if moved else 0))
        return out
