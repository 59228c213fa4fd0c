"""What a simulator says of itself: SIMSTAT (0x62, the true pose) and SIM_MAP_CHANGED (0x66, its map).

Layouts (offsets after the type byte; little-endian; PROTOCOL.md §7.8)::

    0x62  SIMSTAT          2×00 (legacy empty strings), u32 flags, u16 sim / real / last interval (ms),
                           s32 true x, y, z (mm), s32 true th (deg),
                           s32 lat·1e7, lon·1e7, alt cm, GPS DOP·100, s32 odometry error x, y, th ·1e7
    0x66  SIM_MAP_CHANGED  u8 user (1 GUI, 0 client command), s8 status (1 loaded, 0 unchanged), file\\0

SIMSTAT: the reference marks the layout DISAGREE (AMRISim's README, its code and ARIA's reader
differ); this follows its recommendation, AMRISim's code: a fixed length, the flags saying only
which fields are valid. AMRISim's true heading is not kept in [−180, 180): on a map whose
heading it reads as radians it reports, say, −5265°. `TruePose` normalises it.

Kept apart from `server_packets` because every session with a simulator decodes these (a
one-shot `status` included), and the rest of that module it never needs.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from arosctl.protocol.wire import Reader

SIMSTAT_LEGACY = b"\x00\x00"
SIMSTAT_GEOREFERENCED = 1 << 1
SIMSTAT_ODOM_ERROR = 1 << 2  # the odometry-error fields are valid


class SimStat(NamedTuple):
    flags: int
    sim_interval: int
    real_interval: int
    last_interval: int
    true_x: int
    true_y: int
    true_z: int
    true_th: int
    lat_e7: int
    lon_e7: int
    alt_cm: int
    gps_dop_x100: int
    odom_err_x_e7: int
    odom_err_y_e7: int
    odom_err_th_e7: int

    def to_json(self) -> dict[str, Any]:
        return {"type": "simstat", **self._asdict()}

    @property
    def true_pose(self) -> TruePose:
        return TruePose(float(self.true_x), float(self.true_y), normal_heading(self.true_th))


def decode_simstat(payload: bytes) -> SimStat:
    r = Reader(payload)
    r.u8(), r.u8()  # two legacy empty strings
    head = (r.u32(), r.u16(), r.u16(), r.u16())
    return SimStat(*head, *(r.s32() for _ in range(11)))


def encode_simstat(stat: SimStat) -> bytes:
    import struct

    from arosctl.protocol.packet import frame

    head = struct.pack("<IHHH", stat.flags, stat.sim_interval, stat.real_interval, stat.last_interval)
    tail = struct.pack("<11i", stat.true_x, stat.true_y, stat.true_z, stat.true_th, stat.lat_e7, stat.lon_e7,
                       stat.alt_cm, stat.gps_dop_x100, stat.odom_err_x_e7, stat.odom_err_y_e7, stat.odom_err_th_e7)
    return frame(b"\x62" + SIMSTAT_LEGACY + head + tail)


class SimMapChanged(NamedTuple):
    user: int
    status: int
    filename: str

    def to_json(self) -> dict[str, Any]:
        return {"type": "sim_map_changed", **self._asdict()}


def decode_sim_map_changed(payload: bytes) -> SimMapChanged:
    r = Reader(payload)
    return SimMapChanged(r.u8(), r.s8(), r.cstr() if r.remaining else "")


def encode_sim_map_changed(change: SimMapChanged) -> bytes:
    from arosctl.protocol.packet import frame

    return frame(bytes((0x66, change.user & 0xFF, change.status & 0xFF)) + change.filename.encode("latin-1") + b"\x00")


class TruePose(NamedTuple):
    """Where a simulator says the robot really is, in its map's frame: mm, mm, degrees in [−180, 180)."""

    x_mm: float
    y_mm: float
    th_deg: float

    def to_json(self) -> dict[str, float]:
        return {"x_mm": round(self.x_mm, 1), "y_mm": round(self.y_mm, 1), "th_deg": round(self.th_deg, 2)}


def normal_heading(degrees: float) -> float:
    """Any heading in degrees brought into [−180, 180)."""
    return (degrees + 180.0) % 360.0 - 180.0


def odometry_origin(true: TruePose, x_mm: float, y_mm: float, th_deg: float) -> TruePose:
    """Where the odometry frame's origin lies in the simulator's frame, given the true pose and the
    odometry pose of one moment: the rigid motion that takes the one onto the other."""
    dth = normal_heading(true.th_deg - th_deg)
    a = math.radians(dth)
    c, s = math.cos(a), math.sin(a)
    return TruePose(true.x_mm - (c * x_mm - s * y_mm), true.y_mm - (s * x_mm + c * y_mm), dth)


class SimulatorView:
    """What the session has heard from a simulator: the latest true pose and its map file."""

    __slots__ = ("map_file", "simstats", "true_pose")

    def __init__(self) -> None:
        self.true_pose: TruePose | None = None
        self.map_file: str | None = None
        self.simstats = 0

    def observe(self, decoded: object) -> None:
        if isinstance(decoded, SimStat):
            self.true_pose = decoded.true_pose
            self.simstats += 1
        elif isinstance(decoded, SimMapChanged) and decoded.filename and decoded.status >= 0:
            self.map_file = decoded.filename
