"""The CONFIG packet (type 0x20), the reply to the CONFIG command (PROTOCOL.md §7.4).

The layout is declared once, as `_WIRE` (each field's wire kind, in the field order of `Config`,
checked at import); `decode_config` reads it and `encode_config` (the simulator's) writes it. Strings are
NUL-terminated, integers little-endian. Fields were appended over firmware generations: a field
missing at the end is absent and reads as 0 or "" (ARIA's behaviour), except the high-temperature
shutdown, which is None when absent (ARIA substitutes −128). AMRISim's packet ends after the
PowerBot charge threshold.

JSON keys are those of `vectors/sips.json` (the robot type under `robot_type`, since `type`
names the packet); attribute names carry units.
"""

# No `from __future__ import annotations` here: typing.NamedTuple compiles every string
# annotation it is given, which for Config's many fields is most of this module's import time.

from typing import Any, NamedTuple

from arosctl.protocol.packet import frame
from arosctl.protocol.packet_types import CONFIG_TYPE
from arosctl.protocol.wire import Reader, Truncated, Writer


class Config(NamedTuple):
    robot_type: str = ""
    subtype: str = ""
    serial: str = ""
    fourmots_unused: int = 0
    rotveltop_deg_s: int = 0
    transveltop_mm_s: int = 0
    rotacctop_deg_s2: int = 0
    transacctop_mm_s2: int = 0
    pwmmax: int = 0
    name: str = ""
    sipcycle_ms: int = 0
    hostbaud: int = 0
    aux1baud: int = 0
    hasgripper: int = 0
    frontsonar: int = 0
    rearsonar: int = 0
    lowbattery_dv: int = 0
    revcount: int = 0
    watchdog_ms: int = 0
    p2mpacs: int = 0
    stallval: int = 0
    stallcount: int = 0
    joyvel_mm_s: int = 0
    joyrvel_deg_s: int = 0
    rotvelmax_deg_s: int = 0
    transvelmax_mm_s: int = 0
    rotaccel_deg_s2: int = 0
    rotdecel_deg_s2: int = 0
    rotkp: int = 0
    rotkv: int = 0
    rotki: int = 0
    transaccel_mm_s2: int = 0
    transdecel_mm_s2: int = 0
    transkp: int = 0
    transkv: int = 0
    transki: int = 0
    frontbumps: int = 0
    rearbumps: int = 0
    charger: int = 0
    sonarcycle_ms: int = 0
    autobaud: int = 0
    gyrotype: int = 0
    driftfactor: int = 0
    aux2baud: int = 0
    aux3baud: int = 0
    ticksmm: int = 0
    shutdownvolts_dv: int = 0
    firmware_version: str = ""
    gyrocw: int = 0
    gyroccw: int = 0
    kinematicsdelay_ms: int = 0
    latveltop_mm_s: int = 0
    lataccettop_mm_s2: int = 0
    latvelmax_mm_s: int = 0
    lataccel_mm_s2: int = 0
    latdecel_mm_s2: int = 0
    powerbot_chargethreshold: int = 0
    pdbport: int = 0
    gyroratelimit: int = 0
    hightemperatureshutdown_c: int | None = None
    powerbits: int = 0
    batterytype: int = 0
    soc_low_pct: int = 0
    soc_shutdown_pct: int = 0
    bootloader_version: str = ""
    configflags: int = 0
    gyro_fw_version: int = 0
    fields_present: int = 0  # how many fields the packet held (not in JSON)

    def to_json(self) -> dict[str, Any]:
        return {"type": "config", **dict(zip(_JSON_KEYS, self, strict=False))}  # stops before fields_present


# Each field's wire kind, in wire order, and its JSON key where that differs from the attribute.
_WIRE: tuple[tuple[str, str, str | None], ...] = (
    ("robot_type", "str", None),
    ("subtype", "str", None),
    ("serial", "str", None),
    ("fourmots_unused", "u8", "4mots_unused"),
    ("rotveltop_deg_s", "u16", "rotveltop"),
    ("transveltop_mm_s", "u16", "transveltop"),
    ("rotacctop_deg_s2", "u16", "rotacctop"),
    ("transacctop_mm_s2", "u16", "transacctop"),
    ("pwmmax", "u16", None),
    ("name", "str", None),
    ("sipcycle_ms", "u8", "sipcycle"),
    ("hostbaud", "u8", None),
    ("aux1baud", "u8", None),
    ("hasgripper", "u16", None),
    ("frontsonar", "u16", None),
    ("rearsonar", "u8", None),
    ("lowbattery_dv", "u16", "lowbattery"),
    ("revcount", "u16", None),
    ("watchdog_ms", "u16", "watchdog"),
    ("p2mpacs", "u8", None),
    ("stallval", "u16", None),
    ("stallcount", "u16", None),
    ("joyvel_mm_s", "u16", "joyvel"),
    ("joyrvel_deg_s", "u16", "joyrvel"),
    ("rotvelmax_deg_s", "u16", "rotvelmax"),
    ("transvelmax_mm_s", "u16", "transvelmax"),
    ("rotaccel_deg_s2", "u16", "rotaccel"),
    ("rotdecel_deg_s2", "u16", "rotdecel"),
    ("rotkp", "u16", None),
    ("rotkv", "u16", None),
    ("rotki", "u16", None),
    ("transaccel_mm_s2", "u16", "transaccel"),
    ("transdecel_mm_s2", "u16", "transdecel"),
    ("transkp", "u16", None),
    ("transkv", "u16", None),
    ("transki", "u16", None),
    ("frontbumps", "u8", None),
    ("rearbumps", "u8", None),
    ("charger", "u8", None),
    ("sonarcycle_ms", "u8", "sonarcycle"),
    ("autobaud", "u8", None),
    ("gyrotype", "u8", None),
    ("driftfactor", "s16", None),
    ("aux2baud", "u8", None),
    ("aux3baud", "u8", None),
    ("ticksmm", "u16", None),
    ("shutdownvolts_dv", "u16", "shutdownvolts"),
    ("firmware_version", "str", None),
    ("gyrocw", "u16", None),
    ("gyroccw", "u16", None),
    ("kinematicsdelay_ms", "u8", "kinematicsdelay"),
    ("latveltop_mm_s", "u16", "latveltop"),
    ("lataccettop_mm_s2", "u16", "lataccettop"),
    ("latvelmax_mm_s", "u16", "latvelmax"),
    ("lataccel_mm_s2", "u16", "lataccel"),
    ("latdecel_mm_s2", "u16", "latdecel"),
    ("powerbot_chargethreshold", "u16", None),
    ("pdbport", "u8", None),
    ("gyroratelimit", "u16", None),
    ("hightemperatureshutdown_c", "s8", "hightemperatureshutdown"),
    ("powerbits", "u16", None),
    ("batterytype", "u8", None),
    ("soc_low_pct", "u16", "soc_low"),
    ("soc_shutdown_pct", "u16", "soc_shutdown"),
    ("bootloader_version", "str", None),
    ("configflags", "u32", None),
    ("gyro_fw_version", "s16", None),
)
_LAYOUT = tuple((name, kind) for name, kind, _key in _WIRE)
_JSON_KEYS = tuple(key or name for name, _kind, key in _WIRE)
assert Config._fields == (*(name for name, _kind in _LAYOUT), "fields_present"), "_WIRE must follow Config's fields"


def decode_config(payload: bytes) -> Config:
    """Read a CONFIG payload (after the type byte). Missing trailing fields keep their defaults."""
    r = Reader(payload)
    values: dict[str, Any] = {}
    for name, kind in _LAYOUT:
        if not r.remaining:
            break
        try:
            values[name] = r.read(kind)
        except Truncated:
            break
    return Config(**values, fields_present=len(values))


def encode_config(config: Config, upto: str | None = "powerbot_chargethreshold") -> bytes:
    """The complete packet; fields after `upto` are left out (AMRISim's length by default)."""
    w = Writer()
    w.buf.append(CONFIG_TYPE)
    for name, kind in _LAYOUT:
        value = getattr(config, name)
        w.write(kind, -128 if value is None else value)
        if name == upto:
            break
    return frame(w.bytes())
