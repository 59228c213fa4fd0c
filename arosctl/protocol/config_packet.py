"""The CONFIG packet (type 0x20), the reply to the CONFIG command (PROTOCOL.md §7.4).

The layout is declared once, as the field order of `Config` with each field's wire kind in its
metadata; `decode_config` reads it and `encode_config` (the simulator's) writes it. Strings are
NUL-terminated, integers little-endian. Fields were appended over firmware generations: a field
missing at the end is absent and reads as 0 or "" (ARIA's behaviour), except the high-temperature
shutdown, which is None when absent (ARIA substitutes −128). AMRISim's packet ends after the
PowerBot charge threshold.

JSON keys are those of `vectors/sips.json` (the robot type under `robot_type`, since `type`
names the packet); attribute names carry units.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from arosctl.protocol.packet import frame
from arosctl.protocol.packet_types import CONFIG_TYPE
from arosctl.protocol.wire import Reader, Truncated, Writer, dataclass_to_json


def _f(kind: str, key: str | None = None) -> dict[str, str]:
    meta = {"wire": kind}
    if key is not None:
        meta["json"] = key
    return meta


@dataclass(frozen=True, slots=True)
class Config:
    robot_type: str = field(default="", metadata=_f("str"))
    subtype: str = field(default="", metadata=_f("str"))
    serial: str = field(default="", metadata=_f("str"))
    fourmots_unused: int = field(default=0, metadata=_f("u8", "4mots_unused"))
    rotveltop_deg_s: int = field(default=0, metadata=_f("u16", "rotveltop"))
    transveltop_mm_s: int = field(default=0, metadata=_f("u16", "transveltop"))
    rotacctop_deg_s2: int = field(default=0, metadata=_f("u16", "rotacctop"))
    transacctop_mm_s2: int = field(default=0, metadata=_f("u16", "transacctop"))
    pwmmax: int = field(default=0, metadata=_f("u16"))
    name: str = field(default="", metadata=_f("str"))
    sipcycle_ms: int = field(default=0, metadata=_f("u8", "sipcycle"))
    hostbaud: int = field(default=0, metadata=_f("u8"))
    aux1baud: int = field(default=0, metadata=_f("u8"))
    hasgripper: int = field(default=0, metadata=_f("u16"))
    frontsonar: int = field(default=0, metadata=_f("u16"))
    rearsonar: int = field(default=0, metadata=_f("u8"))
    lowbattery_dv: int = field(default=0, metadata=_f("u16", "lowbattery"))
    revcount: int = field(default=0, metadata=_f("u16"))
    watchdog_ms: int = field(default=0, metadata=_f("u16", "watchdog"))
    p2mpacs: int = field(default=0, metadata=_f("u8"))
    stallval: int = field(default=0, metadata=_f("u16"))
    stallcount: int = field(default=0, metadata=_f("u16"))
    joyvel_mm_s: int = field(default=0, metadata=_f("u16", "joyvel"))
    joyrvel_deg_s: int = field(default=0, metadata=_f("u16", "joyrvel"))
    rotvelmax_deg_s: int = field(default=0, metadata=_f("u16", "rotvelmax"))
    transvelmax_mm_s: int = field(default=0, metadata=_f("u16", "transvelmax"))
    rotaccel_deg_s2: int = field(default=0, metadata=_f("u16", "rotaccel"))
    rotdecel_deg_s2: int = field(default=0, metadata=_f("u16", "rotdecel"))
    rotkp: int = field(default=0, metadata=_f("u16"))
    rotkv: int = field(default=0, metadata=_f("u16"))
    rotki: int = field(default=0, metadata=_f("u16"))
    transaccel_mm_s2: int = field(default=0, metadata=_f("u16", "transaccel"))
    transdecel_mm_s2: int = field(default=0, metadata=_f("u16", "transdecel"))
    transkp: int = field(default=0, metadata=_f("u16"))
    transkv: int = field(default=0, metadata=_f("u16"))
    transki: int = field(default=0, metadata=_f("u16"))
    frontbumps: int = field(default=0, metadata=_f("u8"))
    rearbumps: int = field(default=0, metadata=_f("u8"))
    charger: int = field(default=0, metadata=_f("u8"))
    sonarcycle_ms: int = field(default=0, metadata=_f("u8", "sonarcycle"))
    autobaud: int = field(default=0, metadata=_f("u8"))
    gyrotype: int = field(default=0, metadata=_f("u8"))
    driftfactor: int = field(default=0, metadata=_f("s16"))
    aux2baud: int = field(default=0, metadata=_f("u8"))
    aux3baud: int = field(default=0, metadata=_f("u8"))
    ticksmm: int = field(default=0, metadata=_f("u16"))
    shutdownvolts_dv: int = field(default=0, metadata=_f("u16", "shutdownvolts"))
    firmware_version: str = field(default="", metadata=_f("str"))
    gyrocw: int = field(default=0, metadata=_f("u16"))
    gyroccw: int = field(default=0, metadata=_f("u16"))
    kinematicsdelay_ms: int = field(default=0, metadata=_f("u8", "kinematicsdelay"))
    latveltop_mm_s: int = field(default=0, metadata=_f("u16", "latveltop"))
    lataccettop_mm_s2: int = field(default=0, metadata=_f("u16", "lataccettop"))
    latvelmax_mm_s: int = field(default=0, metadata=_f("u16", "latvelmax"))
    lataccel_mm_s2: int = field(default=0, metadata=_f("u16", "lataccel"))
    latdecel_mm_s2: int = field(default=0, metadata=_f("u16", "latdecel"))
    powerbot_chargethreshold: int = field(default=0, metadata=_f("u16"))
    pdbport: int = field(default=0, metadata=_f("u8"))
    gyroratelimit: int = field(default=0, metadata=_f("u16"))
    hightemperatureshutdown_c: int | None = field(default=None, metadata=_f("s8", "hightemperatureshutdown"))
    powerbits: int = field(default=0, metadata=_f("u16"))
    batterytype: int = field(default=0, metadata=_f("u8"))
    soc_low_pct: int = field(default=0, metadata=_f("u16", "soc_low"))
    soc_shutdown_pct: int = field(default=0, metadata=_f("u16", "soc_shutdown"))
    bootloader_version: str = field(default="", metadata=_f("str"))
    configflags: int = field(default=0, metadata=_f("u32"))
    gyro_fw_version: int = field(default=0, metadata=_f("s16"))
    fields_present: int = field(default=0, metadata={"json": None})

    def to_json(self) -> dict[str, Any]:
        return {"type": "config", **dataclass_to_json(self)}


_LAYOUT = tuple((f.name, f.metadata["wire"]) for f in fields(Config) if "wire" in f.metadata)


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
