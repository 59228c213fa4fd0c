"""Laser scans from a simulator's laser packets (0x60, 0x61), put together and summarised.

A simulator sends one scan per SIP cycle as several packets, each giving the scan's total
number of readings, the index of its first reading and up to 32 ranges (PROTOCOL.md §7.8).
`ScanAssembler` collects them in order and yields a `LaserScan` when the last one arrives; a gap
or a packet from another scan drops the partial one.

The packets carry no angles. The bearings come from the field of view the client set (the
session notes its own SIM_LRF_* / old laser commands), else the vendor library's default
(−90° to 90°), spread evenly over the readings. Bearings are degrees from the robot's heading,
counter-clockwise positive; reading 0 is at the start of the field of view.

`LaserScan.sectors(n)` is the summary `status --json` and the dashboard show: for each of n
equal sectors, the nearest return and its bearing (None when the sector saw nothing in range).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:  # a session without a laser never loads server_packets
    from arosctl.protocol.server_packets import SimLaser, SimLaserExtended

LASER_MAX_MM = 32000  # the simulated laser's range: a reading this long means "no return"
DEFAULT_FOV_DEG = (-90.0, 90.0)
SECTORS = 8

FOV_START = frozenset(("SIM_LRF_SET_FOV_START", "SIM_LASER_FOV_START"))
FOV_END = frozenset(("SIM_LRF_SET_FOV_END", "SIM_LASER_FOV_END"))


class Sector(NamedTuple):
    from_deg: float
    to_deg: float
    min_mm: int | None
    bearing_deg: float | None

    def to_json(self) -> dict[str, Any]:
        return {"from_deg": round(self.from_deg, 2), "to_deg": round(self.to_deg, 2), "min_mm": self.min_mm,
                "bearing_deg": None if self.bearing_deg is None else round(self.bearing_deg, 2)}


@dataclass(frozen=True)
class LaserScan:
    ranges_mm: tuple[int, ...]
    start_deg: float
    end_deg: float

    @property
    def step_deg(self) -> float:
        n = len(self.ranges_mm)
        return 0.0 if n < 2 else (self.end_deg - self.start_deg) / (n - 1)

    def bearing_deg(self, index: int) -> float:
        return self.start_deg + index * self.step_deg

    def readings(self) -> list[tuple[float, int | None]]:
        """(bearing in degrees, range in mm or None for no return) per reading, in scan order."""
        return [(self.bearing_deg(i), r if r < LASER_MAX_MM else None) for i, r in enumerate(self.ranges_mm)]

    def sectors(self, n: int = SECTORS) -> list[Sector]:
        lo, hi = sorted((self.start_deg, self.end_deg))
        width = (hi - lo) / n if hi > lo else 0.0
        best: list[tuple[int, float] | None] = [None] * n
        for bearing, rng in self.readings():
            if rng is None:
                continue
            k = min(n - 1, int((bearing - lo) / width)) if width else 0
            cur = best[k]
            if cur is None or rng < cur[0]:
                best[k] = (rng, bearing)
        return [Sector(lo + k * width, lo + (k + 1) * width, None if b is None else b[0], None if b is None else b[1])
                for k, b in enumerate(best)]

    def to_json(self) -> dict[str, Any]:
        near = [r for r in self.ranges_mm if r < LASER_MAX_MM]
        return {"readings": len(self.ranges_mm), "fov_deg": [self.start_deg, self.end_deg],
                "min_mm": min(near) if near else None, "sectors": [s.to_json() for s in self.sectors()]}


class ScanAssembler:
    def __init__(self) -> None:
        self.fov_start_deg, self.fov_end_deg = DEFAULT_FOV_DEG
        self._parts: list[int] = []
        self._total = 0
        self.scans = 0
        self.dropped = 0

    def note_command(self, name: str, value: object) -> None:
        """A command the client sent: field-of-view settings change the bearings of later scans."""
        if isinstance(value, int) and not isinstance(value, bool):
            if name in FOV_START:
                self.fov_start_deg = float(value)
            elif name in FOV_END:
                self.fov_end_deg = float(value)

    def feed(self, packet: SimLaser | SimLaserExtended) -> LaserScan | None:
        from arosctl.protocol.server_packets import SimLaserExtended

        ranges = tuple(r.range for r in packet.readings) if isinstance(packet, SimLaserExtended) else packet.ranges
        total, first = packet.total_readings, packet.first_index
        if first == 0:
            if self._parts:
                self.dropped += 1
            self._parts, self._total = [], total
        elif first != len(self._parts) or total != self._total:
            if self._parts:
                self.dropped += 1
            self._parts = []
            return None
        self._parts.extend(ranges)
        if total and len(self._parts) >= total:
            scan = LaserScan(tuple(self._parts[:total]), self.fov_start_deg, self.fov_end_deg)
            self._parts = []
            self.scans += 1
            return scan
        return None
