"""The standard SIP (server information packet, types 0x30–0x34), both ways (PROTOCOL.md §7.2).

Layout after the type byte (offsets from the packet start; N = sonar count, k = 23 + 3N)::

     4 XPOS u16 (low 15 bits)   6 YPOS u16      8 THPOS s16    10 LVEL s16   12 RVEL s16
    14 BATTERY u8 (0.1 V)      15 STALL/BUMPERS u16            17 CONTROL s16
    19 FLAGS u16               21 COMPASS u8 (2°)              22 SONAR COUNT u8
    23 N × (number u8, range u16)
     k GRIP_STATE  k+1 ANPORT  k+2 ANALOG  k+3 DIGIN  k+4 DIGOUT            (P2OS ends here)
   k+5 BATTERYX10 u16   k+7 CHARGESTATE u8                                  (AROS)
   k+8 ROTVEL s16 (0.1°/s)  k+10 FAULTFLAGS u16  k+12 LATVEL s16
  k+14 TEMPERATURE s8  k+15 STATE OF CHARGE u8  k+16 uC TIME u32  k+20 FLAGS3 u32  (ARCOS, MTX)

Optional tail rule (ARIA): the five bytes after the sonar list are read if any byte remains,
each later field only while bytes remain. The sonar count is bounded by the packet's byte count
(AMRISim can claim more pairs than it packs) — the pairs actually present are read.

`SipRaw` holds the integers as on the wire, `Sip` the values converted with a robot model. The
simulator builds its SIPs with `encode_sip`, from the same layout, so the two cannot drift.
"""

# No `from __future__ import annotations` here: typing.NamedTuple compiles every string
# annotation it is given, which for SipRaw, Sip's many fields is most of this module's import time.

import json
import math
import struct
from typing import Any, NamedTuple

from arosctl.protocol.models import RobotModel
from arosctl.protocol.packet import frame
from arosctl.protocol.wire import Truncated, Writer

SIP_STOPPED = 0x32
SIP_MOVING = 0x33
POSITION_MASK = 0x7FFF

FLAG_MOTORS = 1 << 0
FLAG_SONAR_SHIFT = 1
FLAG_ESTOP = 1 << 5
FLAG_ESTALL = 1 << 6
FLAG_FAR_LEDGE = 1 << 7
FLAG_NEAR_LEDGE = 1 << 8
FLAG_JOY_BUTTON = 1 << 9
FLAG_CHARGER_GOOD = 1 << 10
STALL_LEFT = 1 << 0
STALL_RIGHT = 1 << 8
TEMPERATURE_NONE = -127
CHARGE_STATES = {0: "not charging", 1: "bulk", 2: "overcharge", 3: "float", 4: "balance", 255: "unknown"}

# (field, wire kind) of the tail after the 5-byte block, in order.
_TAIL = (
    ("battery_x10", "u16"),
    ("charge_state", "u8"),
    ("rotvel_x10", "s16"),
    ("fault_flags", "u16"),
    ("latvel", "s16"),
    ("temperature", "s8"),
    ("state_of_charge", "u8"),
    ("uc_time_usec", "u32"),
    ("flags3", "u32"),
)
_BLOCK = ("grip_state", "anport", "analog", "digin", "digout")


class SipRaw(NamedTuple):
    """A standard SIP's fields as integers (key names as in `vectors/sips.json`).

    An immutable NamedTuple rather than a dataclass: it is built for every SIP of every stream
    (10 Hz per robot live, hundreds of thousands per second offline), and tuple construction is
    several times cheaper. `Sip`, the converted packet, is one too."""

    type: int
    x_raw: int
    y_raw: int
    th_raw: int
    lvel_raw: int
    rvel_raw: int
    battery_raw: int
    stall_bumpers: int
    control_raw: int
    flags: int
    compass_raw: int
    sonar_count: int
    sonar_raw: tuple[tuple[int, int], ...]
    grip_state: int | None = None
    anport: int | None = None
    analog: int | None = None
    digin: int | None = None
    digout: int | None = None
    battery_x10: int | None = None
    charge_state: int | None = None
    rotvel_x10: int | None = None
    fault_flags: int | None = None
    latvel: int | None = None
    temperature: int | None = None
    state_of_charge: int | None = None
    uc_time_usec: int | None = None
    flags3: int | None = None
    trailing_unparsed_bytes: int = 0

    def to_json(self) -> dict[str, Any]:
        """Every field that is present (optional ones that were not sent are left out)."""
        out: dict[str, Any] = dict(zip(_RAW_HEAD, self, strict=False))
        out["sonar_raw"] = [[n, r] for n, r in self.sonar_raw]
        for key, value in zip(_RAW_TAIL, self[13:], strict=True):
            if value is not None:
                out[key] = value
        return out


_RAW_HEAD = SipRaw._fields[:12]  # always present
_RAW_TAIL = SipRaw._fields[13:]  # the optional fields, then trailing_unparsed_bytes


_HEAD = struct.Struct("<HHhhhBHhHBB")  # XPOS … SONAR COUNT: 19 bytes
_TAIL_KINDS = [("u8", n) for n in _BLOCK] + [(k, n) for n, k in _TAIL]
_CODES = {"u8": "B", "s8": "b", "u16": "H", "s16": "h", "u32": "I", "s32": "i"}
# For each count of optional fields present, its struct and size (fields are read while bytes remain).
_TAIL_STRUCTS = [struct.Struct("<" + "".join(_CODES[k] for k, _ in _TAIL_KINDS[:i])) for i in range(len(_TAIL_KINDS) + 1)]
_TAIL_NAMES = [name for _, name in _TAIL_KINDS]
_PAIRS: dict[int, struct.Struct] = {}
_NONES = (None,) * len(_TAIL_NAMES)


def _tail_count(remaining: int) -> int:
    """How many optional fields fit in `remaining` bytes (read while bytes remain)."""
    n = 0
    while n < len(_TAIL_STRUCTS) - 1 and _TAIL_STRUCTS[n + 1].size <= remaining:
        n += 1
    return n


_TAIL_COUNT_FOR = {r: _tail_count(r) for r in range(_TAIL_STRUCTS[-1].size + 1)}
_TAIL_SIZES = [st.size for st in _TAIL_STRUCTS]
_ALL_TAIL = len(_TAIL_NAMES)


def _pairs_struct(n: int) -> struct.Struct:
    st = _PAIRS.get(n)
    if st is None:
        st = _PAIRS[n] = struct.Struct("<" + "BH" * n)
    return st


def decode_sip_raw(ptype: int, payload: bytes) -> SipRaw:
    """Read a SIP's payload (bytes after the type byte, without checksum). Raises `Truncated`."""
    return _decode(ptype, payload, 0, len(payload))


def decode_sip_wire(wire: bytes) -> SipRaw:
    """Read a whole SIP packet as it came off the wire (no copy of its payload)."""
    return _decode(wire[3], wire, 4, len(wire) - 2)


def _decode(ptype: int, buf: bytes, lo: int, hi: int) -> SipRaw:
    size = hi - lo
    if size < 19:
        raise Truncated(f"a SIP needs 19 bytes before its sonar list, got {size}")
    x, y, th, lvel, rvel, battery, stall, control, flags, compass, count = _HEAD.unpack_from(buf, lo)
    present = (size - 19) // 3
    if count < present:
        present = count
    it = iter(_pairs_struct(present).unpack_from(buf, lo + 19))
    pairs = tuple(zip(it, it))  # noqa: B905 (one iterator over an even number of values)
    remaining = size - 19 - 3 * present
    n = _TAIL_COUNT_FOR.get(remaining, _ALL_TAIL) if remaining else 0
    tail = _TAIL_STRUCTS[n].unpack_from(buf, hi - remaining) if n else ()
    return tuple.__new__(SipRaw, (ptype, x & POSITION_MASK, y & POSITION_MASK, th, lvel, rvel, battery, stall, control,
                                  flags, compass, count, pairs, *tail, *_NONES[n:],
                                  remaining - _TAIL_SIZES[n]))


def encode_sip(raw: SipRaw) -> bytes:
    """The complete packet for `raw` (used by the simulator). Optional fields end at the first None."""
    w = Writer()
    w.buf.append(raw.type)
    for kind, value in (("u16", raw.x_raw & 0xFFFF), ("u16", raw.y_raw & 0xFFFF), ("s16", raw.th_raw),
                        ("s16", raw.lvel_raw), ("s16", raw.rvel_raw), ("u8", raw.battery_raw),
                        ("u16", raw.stall_bumpers), ("s16", raw.control_raw), ("u16", raw.flags),
                        ("u8", raw.compass_raw), ("u8", len(raw.sonar_raw))):
        w.write(kind, value)
    for number, rng in raw.sonar_raw:
        w.write("u8", number)
        w.write("u16", rng)
    for name, kind in [(n, "u8") for n in _BLOCK] + list(_TAIL):
        value = getattr(raw, name)
        if value is None:
            break
        w.write(kind, value)
    return frame(w.bytes())


def _fix_angle_deg(deg: float) -> float:
    """Normalise into [−180, 180)."""
    return (deg + 180.0) % 360.0 - 180.0


class Sip(NamedTuple):
    """A standard SIP in physical units for one robot model (JSON keys as `vectors/sips.json`)."""

    x_mm: float
    y_mm: float
    th_deg: float  # exact 2π/4096 per unit (§7.2.2)
    lvel_mm_s: float
    rvel_mm_s: float
    vel_mm_s: float
    battery_v: float
    left_stall: bool
    right_stall: bool
    rear_bumper_bits: int
    front_bumper_bits: int
    motors_enabled: bool
    sonar_arrays: int
    estop: bool
    charger_power_good: bool
    control_rel_deg: float  # ARIA's reading: set-point relative to heading, with the model's AngleConv
    compass_deg: int
    sonar: tuple[tuple[int, int], ...]  # (index, range_mm); in JSON as sonar_mm
    battery_real_v: float
    rotvel_deg_s: float
    moving: bool
    e_stall: bool
    temperature_c: int | None
    state_of_charge_pct: int | None
    model: str
    raw: SipRaw

    @property
    def sonar_mm(self) -> dict[int, int]:
        return dict(self.sonar)

    def to_json(self) -> dict[str, Any]:
        """Written out field by field: this runs for every SIP a sniff or replay prints."""
        (x, y, th, lvel, rvel, vel, battery, left_stall, right_stall, rear, front, motors, arrays, estop, charger,
         control, compass, sonar, battery_real, rotvel, moving, e_stall, temperature, soc, model, raw) = self
        return {"type": "sip", "x_mm": round(x, 6), "y_mm": round(y, 6), "th_deg": round(th, 6),
                "lvel_mm_s": round(lvel, 6), "rvel_mm_s": round(rvel, 6), "vel_mm_s": round(vel, 6),
                "battery_v": round(battery, 6), "left_stall": left_stall, "right_stall": right_stall,
                "rear_bumper_bits": rear, "front_bumper_bits": front, "motors_enabled": motors,
                "sonar_arrays": arrays, "estop": estop, "charger_power_good": charger,
                "control_rel_deg": round(control, 6), "compass_deg": compass, "battery_real_v": round(battery_real, 6),
                "rotvel_deg_s": round(rotvel, 6), "moving": moving, "e_stall": e_stall, "temperature_c": temperature,
                "state_of_charge_pct": soc, "model": model, "raw": raw.to_json(),
                "sonar_mm": {str(i): r for i, r in sonar}}

    def json_text(self, head: str = "") -> str:
        """`to_json()` as one line of JSON, byte for byte what `json.dumps(…, ensure_ascii=False,
        separators=(",", ":"))` writes, with `head` (`"key":value,` pairs) first.

        Planned once for the packet a sniff prints hundreds of thousands of: no dict, no encoder.
        Numbers are written as the json module writes them (repr); anything it would write
        differently (a non-finite float) goes through the json module instead."""
        (x, y, th, lvel, rvel, vel, battery, left_stall, right_stall, rear, front, motors, arrays, estop, charger,
         control, compass, sonar, battery_real, rotvel, moving, e_stall, temperature, soc, model, raw) = self
        if not math.isfinite(x + y + th + lvel + rvel + vel + battery + control + battery_real + rotvel):
            return "{" + head + _json_dumps(self.to_json())[1:]
        sonar_mm = ",".join([f'"{k}":{v}' for k, v in {str(i): r for i, r in sonar}.items()])
        pairs = ",".join([f"[{n},{r}]" for n, r in raw.sonar_raw])
        optional = raw[13:]
        present = _OPTIONAL_PRESENT.get(optional.count(None), 0)  # fields are read while bytes remain:
        if optional[present:].count(None) == len(optional) - present - 1:  # a prefix, mostly
            tail = _RAW_TAIL_TEXT[present].format(*optional[:present], raw.trailing_unparsed_bytes)
        else:
            tail = "".join([f',"{k}":{v}' for k, v in zip(_RAW_TAIL, optional, strict=True) if v is not None])
        return (f'{{{head}"type":"sip","x_mm":{round(x, 6)!r},"y_mm":{round(y, 6)!r},"th_deg":{round(th, 6)!r},'
                f'"lvel_mm_s":{round(lvel, 6)!r},"rvel_mm_s":{round(rvel, 6)!r},"vel_mm_s":{round(vel, 6)!r},'
                f'"battery_v":{round(battery, 6)!r},"left_stall":{_BOOL[left_stall]},'
                f'"right_stall":{_BOOL[right_stall]},"rear_bumper_bits":{rear},"front_bumper_bits":{front},'
                f'"motors_enabled":{_BOOL[motors]},"sonar_arrays":{arrays},"estop":{_BOOL[estop]},'
                f'"charger_power_good":{_BOOL[charger]},"control_rel_deg":{round(control, 6)!r},'
                f'"compass_deg":{compass},"battery_real_v":{round(battery_real, 6)!r},'
                f'"rotvel_deg_s":{round(rotvel, 6)!r},"moving":{_BOOL[moving]},"e_stall":{_BOOL[e_stall]},'
                f'"temperature_c":{"null" if temperature is None else temperature},'
                f'"state_of_charge_pct":{"null" if soc is None else soc},"model":{_json_string(model)},'
                f'"raw":{{{_RAW_HEAD_TEXT.format(*raw[:12])},"sonar_raw":[{pairs}]{tail}}},"sonar_mm":{{{sonar_mm}}}}}')


_BOOL = ("false", "true")  # indexed by a bool
_RAW_HEAD_TEXT = ",".join(f'"{k}":{{}}' for k in SipRaw._fields[:12])
# With the first n optional fields present (and the trailing count, always there): their text.
_RAW_TAIL_TEXT = ["".join(f',"{k}":{{}}' for k in (*_RAW_TAIL[:n], "trailing_unparsed_bytes")) for n in range(15)]
_OPTIONAL_PRESENT = {14 - n: n for n in range(15)}  # None count → how many present, if a prefix
_json_string = json.encoder.encode_basestring  # as json.dumps(..., ensure_ascii=False) writes a str
_json_dumps = json.JSONEncoder(ensure_ascii=False, separators=(",", ":")).encode


def convert_sip(raw: SipRaw, model: RobotModel) -> Sip:
    """Apply `model`'s conversion factors (ARIA's rules, with the exact heading factor)."""
    (ptype, x, y, th, lvel_raw, rvel_raw, battery, stall, control, flags, compass, _count, sonar_raw,
     *_block, battery_x10, _charge, rotvel_x10, _fault, _latvel, temperature, soc, _time, _flags3, _rest) = raw
    vel_conv = model.vel_conv
    lvel = lvel_raw * vel_conv
    rvel = rvel_raw * vel_conv
    # ARIA derives the rotational velocity when the firmware sends none
    rotvel = rotvel_x10 / 10.0 if rotvel_x10 is not None else math.degrees((rvel - lvel) / 2.0 * model.diff_conv)
    range_conv = model.range_conv
    dist_conv = model.dist_conv
    # Positional, in Sip's field order (the tuple is built directly: this runs for every SIP).
    return tuple.__new__(Sip, (
        x * dist_conv,
        y * dist_conv,
        _fix_angle_deg(th * model.heading_deg_per_unit),
        lvel,
        rvel,
        (lvel + rvel) / 2.0,
        battery / 10.0,
        bool(stall & STALL_LEFT),
        bool(stall & STALL_RIGHT),
        (stall >> 1) & 0x7F,
        (stall >> 9) & 0x7F,
        bool(flags & FLAG_MOTORS),
        (flags >> FLAG_SONAR_SHIFT) & 0xF,
        bool(flags & FLAG_ESTOP),
        bool(flags & FLAG_CHARGER_GOOD),
        _fix_angle_deg(math.degrees(model.angle_conv * (control - th))),
        2 * compass,
        tuple([(n, round(r * range_conv)) for n, r in sonar_raw]),
        battery_x10 / 10.0 if battery_x10 is not None else battery / 10.0,
        rotvel,
        ptype == SIP_MOVING,
        bool(flags & FLAG_ESTALL),
        temperature if temperature is not None and temperature != TEMPERATURE_NONE else None,
        soc if soc else None,
        model.subclass,
        raw,
    ))
