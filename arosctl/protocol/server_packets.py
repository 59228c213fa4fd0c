"""Decoders for the robot's packets other than the SIP and CONFIG (PROTOCOL.md §7.3–7.8); the SYNC
replies, the reset and raw packets are in `session_packets` (and re-exported here).

Layouts (offsets after the type byte; all integers little-endian):

    0x00/0x01  SYNC0/SYNC1 echo      (no data)
    0x02       SYNC2 reply           name\\0 class\\0 subclass\\0
    0x90       ENCODER               s32 left, s32 right
    0xF0       IO                    u8 n, n×u8 digin; u8 m, m×u8 digout; u8 k, k×u16 analog
    0x98       GYRO                  u8 n, n×(s16 rate, u8 temperature)
    0xF8       JOYSTICK              u8 button1, u8 button2, u16 x, u16 y, u16 throttle
    0xFA       BATTERYINFO           u8 n, u8 bytes/battery, per battery: flags1 flags2 flags3 rel% abs%
    0xE0       GRIPPER               u8 type, u8 switches, u8 grasp time
    0xC0       TCM2                  s16 heading/10, pitch/10, roll/10, xmag/100, ymag/100, zmag/100,
                                     temperature/10, s16 error, u8 calH, u8 calV, s16 calM/100
    0xB0/B8/C8 SERAUX AUX1/2/3        raw bytes
    0xA0       ARM                   u8 status, u8 motion, 6×u8 joint positions
    0xA1       ARMINFO               version\\0, u8 n, n×(speed, home, min, centre, max, ticks/90°)
    0x9A       SEEKUR IMU            u8 time, u8 n readings, then readings (kept raw)
    0x96       LOOPS                 u8 loop switches
    0x60       SIM LASER             s16 x, s16 y, s16 th, u16 total, u16 first, u8 n, n×u16 range
    0x61       SIM LASER (extended)  u16 total, u16 first, u8 n, n×(u16 range, u8 refl, 2 reserved),
                                     u8 laser index, u8 flags
    0x62       SIMSTAT               2×00, u32 flags, 3×u16 intervals, 4×s32 true pose,
                                     s32 lat·1e7, lon·1e7, alt cm, GPS DOP·100, 3×s32 odometry error·1e7
    0x63       SIMINFO               name\\0 version\\0 u32 flags, u32 n, n×(name\\0 type\\0 u8 u32)
    0x66       SIM MAP CHANGED       u8 user, s8 status, file\\0
    0xFF       controller reset      (no data)    0xFE  reset with diagnostic bytes

Where two sources disagree this follows AMRISim's code (laser count byte, SIMSTAT's fixed
layout) as the protocol reference recommends.
"""

from __future__ import annotations

from typing import Any, NamedTuple

# The packets every session sees live in session_packets (loaded without this module); here too.
from arosctl.protocol.session_packets import RawPacket as RawPacket
from arosctl.protocol.session_packets import Reset as Reset
from arosctl.protocol.session_packets import Sync2 as Sync2
from arosctl.protocol.session_packets import SyncEcho as SyncEcho
from arosctl.protocol.session_packets import decode_sync2 as decode_sync2
from arosctl.protocol.session_packets import hex_text

# A simulator's SIMSTAT and SIM_MAP_CHANGED live in sim_status (every simulator session reads them); here too.
from arosctl.protocol.sim_status import SIMSTAT_LEGACY as SIMSTAT_LEGACY
from arosctl.protocol.sim_status import SimMapChanged as SimMapChanged
from arosctl.protocol.sim_status import SimStat as SimStat
from arosctl.protocol.sim_status import decode_sim_map_changed as decode_sim_map_changed
from arosctl.protocol.sim_status import decode_simstat as decode_simstat
from arosctl.protocol.sim_status import encode_sim_map_changed as encode_sim_map_changed
from arosctl.protocol.sim_status import encode_simstat as encode_simstat
from arosctl.protocol.wire import Reader

ARIA_VOLTS_PER_COUNT = 0.0048828  # ARIA: (value & 0xFFF) × 5/1024 — UNCERTAIN scaling (§7.6)

# Each packet is a NamedTuple with its own `to_json`, written out once here (JSON keys, float
# rounding to 6 places, bytes as spaced hex) rather than found by introspection on every packet;
# NamedTuple classes are also cheap to create, so `decode` of any packet starts as fast as a SIP's.


class Encoder(NamedTuple):
    left_ticks: int
    right_ticks: int

    def to_json(self) -> dict[str, Any]:
        return {"type": "encoder", "left": self.left_ticks, "right": self.right_ticks}


def decode_encoder(payload: bytes) -> Encoder:
    r = Reader(payload)
    return Encoder(r.s32(), r.s32())


class IoPacket(NamedTuple):
    digin: tuple[int, ...]
    digout: tuple[int, ...]
    analog: tuple[int, ...]

    @property
    def analog_volts(self) -> tuple[float, ...]:
        return tuple(round((v & 0xFFF) * ARIA_VOLTS_PER_COUNT, 4) for v in self.analog)

    def to_json(self) -> dict[str, Any]:
        return {"type": "io", "digin": list(self.digin), "digout": list(self.digout), "analog": list(self.analog),
                "analog_volts_aria": list(self.analog_volts)}


def decode_io(payload: bytes) -> IoPacket:
    r = Reader(payload)
    digin = tuple(r.u8() for _ in range(r.u8()))
    digout = tuple(r.u8() for _ in range(r.u8()))
    analog = tuple(r.u16() for _ in range(r.u8()))
    return IoPacket(digin, digout, analog)


class GyroReading(NamedTuple):
    rate: int  # raw ADC, ≈512 at rest
    temp: int


class Gyro(NamedTuple):
    count: int  # type: ignore[assignment]  # shadows tuple.count: the packet's own name for it
    readings: tuple[GyroReading, ...]

    def to_json(self) -> dict[str, Any]:
        return {"type": "gyro", "count": self.count, "readings": [g._asdict() for g in self.readings]}


def decode_gyro(payload: bytes) -> Gyro:
    r = Reader(payload)
    n = r.u8()
    return Gyro(n, tuple(GyroReading(r.s16(), r.u8()) for _ in range(n)))


class Joystick(NamedTuple):
    button1: bool
    button2: bool
    x_raw: int
    y_raw: int
    throttle_raw: int

    def to_json(self) -> dict[str, Any]:
        # ARIA's scaling: X is mirrored so that + means left (+ 0.0: no "-0.0" in JSON).
        return {"type": "joystick", **self._asdict(), "x": -(self.x_raw - 512) / 512 + 0.0,
                "y": (self.y_raw - 512) / 512, "throttle": self.throttle_raw / 1024}


def decode_joystick(payload: bytes) -> Joystick:
    r = Reader(payload)
    return Joystick(r.u8() != 0, r.u8() != 0, r.u16(), r.u16(), r.u16())


class Battery(NamedTuple):
    flags1: int | None = None
    flags2: int | None = None
    flags3: int | None = None
    relative_soc: int | None = None
    absolute_soc: int | None = None


class BatteryInfo(NamedTuple):
    num_batteries: int
    bytes_per_battery: int
    batteries: tuple[Battery, ...]

    def to_json(self) -> dict[str, Any]:
        return {"type": "batteryinfo", "num_batteries": self.num_batteries, "bytes_per_battery": self.bytes_per_battery,
                "batteries": [b._asdict() for b in self.batteries]}


def decode_battery_info(payload: bytes) -> BatteryInfo:
    r = Reader(payload)
    n, per = r.u8(), r.u8()
    batteries = []
    for _ in range(n):
        values = [r.u8() for _ in range(per)]
        batteries.append(Battery(*values[:5]))
    return BatteryInfo(n, per, tuple(batteries))


class Gripper(NamedTuple):
    gripper_type: int
    switches: int
    grasp_time: int

    def to_json(self) -> dict[str, Any]:
        return {"type": "gripper", **self._asdict()}


def decode_gripper(payload: bytes) -> Gripper:
    r = Reader(payload)
    return Gripper(r.u8(), r.u8(), r.u8())


class Tcm2(NamedTuple):
    heading_deg: float
    pitch_deg: float
    roll_deg: float
    xmag: float
    ymag: float
    zmag: float
    temperature_c: float
    error: int
    cal_h: int
    cal_v: int
    cal_m: float

    def to_json(self) -> dict[str, Any]:
        return {"type": "tcm2", **{k: round(v, 6) for k, v in zip(self._fields, self, strict=True)}}


def decode_tcm2(payload: bytes) -> Tcm2:
    r = Reader(payload)
    heading, pitch, roll = (r.s16() / 10 for _ in range(3))
    xmag, ymag, zmag = (r.s16() / 100 for _ in range(3))
    return Tcm2(heading, pitch, roll, xmag, ymag, zmag, r.s16() / 10, r.s16(), r.u8(), r.u8(), r.s16() / 100)


class SerAux(NamedTuple):
    port: int
    data: bytes

    def to_json(self) -> dict[str, Any]:
        return {"type": "seraux", "port": self.port, "data": hex_text(self.data)}


class Arm(NamedTuple):
    status: int
    motion: int
    joints: tuple[int, ...]

    def to_json(self) -> dict[str, Any]:
        return {"type": "arm", "status": self.status, "motion": self.motion, "joints": list(self.joints)}


def decode_arm(payload: bytes) -> Arm:
    r = Reader(payload)
    return Arm(r.u8(), r.u8(), tuple(r.u8() for _ in range(6)))


class ArmJoint(NamedTuple):
    speed: int
    home: int
    min: int
    centre: int
    max: int
    ticks_per_90: int


class ArmInfo(NamedTuple):
    version: str
    joints: tuple[ArmJoint, ...]

    def to_json(self) -> dict[str, Any]:
        return {"type": "arminfo", "version": self.version, "joints": [j._asdict() for j in self.joints]}


def decode_arm_info(payload: bytes) -> ArmInfo:
    r = Reader(payload)
    version = r.cstr()
    n = r.u8()
    return ArmInfo(version, tuple(ArmJoint(*(r.u8() for _ in range(6))) for _ in range(n)))


class SeekurImu(NamedTuple):
    time: int
    num_readings: int
    data: bytes

    def to_json(self) -> dict[str, Any]:
        return {"type": "imu", "time": self.time, "num_readings": self.num_readings, "data": hex_text(self.data)}


def decode_imu(payload: bytes) -> SeekurImu:
    r = Reader(payload)
    return SeekurImu(r.u8(), r.u8(), r.rest())


class Loops(NamedTuple):
    loops: int

    def to_json(self) -> dict[str, Any]:
        return {"type": "loops", "loops": self.loops}


class SimLaser(NamedTuple):
    robot_x: int
    robot_y: int
    robot_th: int
    total_readings: int
    first_index: int
    count: int  # type: ignore[assignment]  # shadows tuple.count: the packet's own name for it
    ranges: tuple[int, ...]

    def to_json(self) -> dict[str, Any]:
        return {"type": "sim_laser", **self._asdict(), "ranges": list(self.ranges)}


def decode_sim_laser(payload: bytes) -> SimLaser:
    r = Reader(payload)
    head = (r.s16(), r.s16(), r.s16(), r.u16(), r.u16())
    n = r.u8()
    return SimLaser(*head, n, tuple(r.u16() for _ in range(n)))


class LaserReading(NamedTuple):
    range: int
    reflectance: int


class SimLaserExtended(NamedTuple):
    total_readings: int
    first_index: int
    count: int  # type: ignore[assignment]  # shadows tuple.count: the packet's own name for it
    readings: tuple[LaserReading, ...]
    laser_index: int
    flags: int

    def to_json(self) -> dict[str, Any]:
        return {"type": "sim_laser_ext", **self._asdict(), "readings": [x._asdict() for x in self.readings]}


def decode_sim_laser_ext(payload: bytes) -> SimLaserExtended:
    r = Reader(payload)
    total, first, n = r.u16(), r.u16(), r.u8()
    readings = []
    for _ in range(n):
        rng, refl = r.u16(), r.u8()
        r.u16()
        readings.append(LaserReading(rng, refl))
    return SimLaserExtended(total, first, n, tuple(readings), r.u8(), r.u8())


class SimDevice(NamedTuple):
    name: str
    type: str
    number: int
    status: int


class SimInfo(NamedTuple):
    app_name: str
    app_version: str
    flags: int
    devices: tuple[SimDevice, ...]

    def to_json(self) -> dict[str, Any]:
        return {"type": "siminfo", "app_name": self.app_name, "app_version": self.app_version, "flags": self.flags,
                "devices": [d._asdict() for d in self.devices]}


def decode_siminfo(payload: bytes) -> SimInfo:
    r = Reader(payload)
    name, version, flags, n = r.cstr(), r.cstr(), r.u32(), r.u32()
    devices = tuple(SimDevice(r.cstr(), r.cstr(), r.u8(), r.u32()) for _ in range(min(n, 255)))
    return SimInfo(name, version, flags, devices)


# ---- builders (the simulator's side, from the same layouts) ---------------------------------------


def encode_sync2(name: str, robot_class: str, subclass: str) -> bytes:
    from arosctl.protocol.packet import frame

    return frame(b"\x02" + b"".join(s.encode("latin-1") + b"\x00" for s in (name, robot_class, subclass)))


def encode_encoder(left: int, right: int) -> bytes:
    import struct

    from arosctl.protocol.packet import frame

    return frame(b"\x90" + struct.pack("<ii", left, right))


def encode_io(digin: tuple[int, ...], digout: tuple[int, ...], analog: tuple[int, ...]) -> bytes:
    import struct

    from arosctl.protocol.packet import frame

    body = bytes((0xF0, len(digin), *digin, len(digout), *digout, len(analog)))
    return frame(body + b"".join(struct.pack("<H", a) for a in analog))


def encode_siminfo(info: SimInfo) -> bytes:
    import struct

    from arosctl.protocol.packet import frame

    body = bytearray(b"\x63")
    for text in (info.app_name, info.app_version):
        body += text.encode("latin-1") + b"\x00"
    body += struct.pack("<II", info.flags, len(info.devices))
    for d in info.devices:
        body += d.name.encode("latin-1") + b"\x00" + d.type.encode("latin-1") + b"\x00"
        body += struct.pack("<BI", d.number, d.status)
    return frame(bytes(body))


def encode_sim_laser(x: int, y: int, th: int, total: int, first: int, ranges: tuple[int, ...]) -> bytes:
    import struct

    from arosctl.protocol.packet import frame

    head = struct.pack("<hhhHHB", x, y, th, total, first, len(ranges))
    return frame(b"\x60" + head + struct.pack(f"<{len(ranges)}H", *ranges))


def encode_sim_laser_ext(total: int, first: int, ranges: tuple[int, ...], laser_index: int = 0,
                         flags: int = 0, reflectance: int = 0) -> bytes:
    import struct

    from arosctl.protocol.packet import frame

    body = bytearray(b"\x61")
    body += struct.pack("<HHB", total, first, len(ranges))
    for rng in ranges:
        body += struct.pack("<HBH", rng, reflectance, 0)
    body += bytes((laser_index, flags))
    return frame(bytes(body))
