"""One entry point from a robot packet to its typed, decoded value (PROTOCOL.md §7.1).

`decode_packet` never raises for anything a peer can send: an unknown type, or a known type too
short for its layout, comes back as a `RawPacket` (with `error` saying what was missing).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeAlias

from arosctl.protocol.models import DEFAULT_MODEL, RobotModel, get_model
from arosctl.protocol.packet import Packet
from arosctl.protocol.packet_types import CONFIG_TYPE, RESET, RESET_WITH_DATA, SIM_MAP_CHANGED, SIMSTAT, SIP_TYPES
from arosctl.protocol.sip import Sip, convert_sip, decode_sip_raw, decode_sip_wire
from arosctl.protocol.wire import Reader, Truncated

if TYPE_CHECKING:
    from arosctl.protocol import server_packets as sp
    from arosctl.protocol import sim_status as ss
    from arosctl.protocol.config_packet import Config

__all__ = ["JSON_TYPES", "PACKET_NAMES", "RESET", "RESET_WITH_DATA", "Decoded", "decode_packet", "decode_payload",
           "packet_name"]

PACKET_NAMES: dict[int, str] = {
    0x00: "SYNC0",
    0x01: "SYNC1",
    0x02: "SYNC2",
    CONFIG_TYPE: "CONFIG",
    **{t: "SIP" for t in SIP_TYPES},
    0x60: "SIM_LASER",
    0x61: "SIM_LASER_EXT",
    0x62: "SIMSTAT",
    0x63: "SIMINFO",
    0x66: "SIM_MAP_CHANGED",
    0x7B: "ACCEL",
    0x7C: "TORQUE",
    0x90: "ENCODER",
    0x95: "HEADINGINFO",
    0x96: "LOOPS",
    0x98: "GYRO",
    0x9A: "IMU",
    0xA0: "ARM",
    0xA1: "ARMINFO",
    0xB0: "SERAUX",
    0xB8: "SERAUX2",
    0xC0: "TCM2",
    0xC8: "SERAUX3",
    0xD0: "PLAYLIST",
    0xD3: "MARCDEBUG",
    0xD5: "ABSOLUTE_MAXES",
    0xDA: "WHEELINFO",
    0xE0: "GRIPPER",
    0xF0: "IO",
    0xF8: "JOYSTICK",
    0xFA: "BATTERYINFO",
    RESET_WITH_DATA: "RESET",
    RESET: "RESET",
}

# The "type" of each decoded packet's JSON object, as its to_json writes it (sniff --type takes them).
JSON_TYPES = ("sip", "config", "sync0", "sync1", "sync2", "encoder", "io", "gyro", "joystick", "batteryinfo", "gripper",
              "tcm2", "seraux", "arm", "arminfo", "imu", "loops", "sim_laser", "sim_laser_ext", "simstat", "siminfo",
              "sim_map_changed", "reset", "raw")

if TYPE_CHECKING:
    Decoded: TypeAlias = (
        Sip | Config | sp.SyncEcho | sp.Sync2 | sp.Encoder | sp.IoPacket | sp.Gyro | sp.Joystick
        | sp.BatteryInfo | sp.Gripper | sp.Tcm2 | sp.SerAux | sp.Arm | sp.ArmInfo | sp.SeekurImu | sp.Loops
        | sp.SimLaser | sp.SimLaserExtended | ss.SimStat | sp.SimInfo | ss.SimMapChanged | sp.Reset | sp.RawPacket
    )
else:
    Decoded = object

_SERAUX_PORTS = {0xB0: 1, 0xB8: 2, 0xC8: 3}
# The types server_packets decodes. A decoder's module is imported when its packet type first
# arrives: a SIP stream needs none, a handshake only session_packets and CONFIG.
_SERVER_TYPES = frozenset({0x60, 0x61, 0x63, 0x90, 0x96, 0x98, 0x9A, 0xA0, 0xA1, 0xC0, 0xE0, 0xF0,
                           0xF8, 0xFA, *_SERAUX_PORTS})
_SIMULATOR_STATUS_TYPES = frozenset({SIMSTAT, SIM_MAP_CHANGED})  # sim_status: every simulator session's
_DECODERS: dict[int, Callable[[bytes], Any]] = {}


def _load_server_packets() -> None:
    from arosctl.protocol import server_packets as sp

    def seraux(port: int) -> Callable[[bytes], sp.SerAux]:
        return lambda payload: sp.SerAux(port, payload)

    _DECODERS.update({
        0x60: sp.decode_sim_laser,
        0x61: sp.decode_sim_laser_ext,
        0x63: sp.decode_siminfo,
        0x90: sp.decode_encoder,
        0x96: lambda p: sp.Loops(Reader(p).u8()),
        0x98: sp.decode_gyro,
        0x9A: sp.decode_imu,
        0xA0: sp.decode_arm,
        0xA1: sp.decode_arm_info,
        0xC0: sp.decode_tcm2,
        0xE0: sp.decode_gripper,
        0xF0: sp.decode_io,
        0xF8: sp.decode_joystick,
        0xFA: sp.decode_battery_info,
        **{t: seraux(port) for t, port in _SERAUX_PORTS.items()},
    })


def _decoder(ptype: int) -> Callable[[bytes], Any] | None:
    decoder = _DECODERS.get(ptype)
    if decoder is None:
        if ptype in (0x02, RESET, RESET_WITH_DATA):
            from arosctl.protocol.session_packets import Reset, decode_sync2

            _DECODERS.update({0x02: decode_sync2, RESET: Reset, RESET_WITH_DATA: Reset})
            decoder = _DECODERS[ptype]
        elif ptype == CONFIG_TYPE:
            from arosctl.protocol.config_packet import decode_config

            decoder = _DECODERS[CONFIG_TYPE] = decode_config
        elif ptype in _SIMULATOR_STATUS_TYPES:
            from arosctl.protocol.sim_status import decode_sim_map_changed, decode_simstat

            _DECODERS.update({SIMSTAT: decode_simstat, SIM_MAP_CHANGED: decode_sim_map_changed})
            decoder = _DECODERS[ptype]
        elif ptype in _SERVER_TYPES:
            _load_server_packets()
            decoder = _DECODERS[ptype]
    return decoder


def _decoders() -> dict[int, Callable[[bytes], Any]]:
    """Every decoder (loading them all)."""
    for ptype in (0x02, RESET, CONFIG_TYPE, *_SIMULATOR_STATUS_TYPES, *_SERVER_TYPES):
        _decoder(ptype)
    return _DECODERS


def packet_name(ptype: int) -> str:
    return PACKET_NAMES.get(ptype, f"0x{ptype:02X}")


def decode_payload(ptype: int, payload: bytes, model: RobotModel | None = None) -> Decoded:
    """Decode a robot packet given its type byte and payload (no header, count or checksum)."""
    try:
        if ptype in SIP_TYPES:
            return convert_sip(decode_sip_raw(ptype, payload), model or get_model(DEFAULT_MODEL))
        if ptype in (0x00, 0x01) and not payload:
            from arosctl.protocol.session_packets import SyncEcho

            return SyncEcho(ptype)
        decoder = _decoder(ptype)
        if decoder is not None:
            result: Decoded = decoder(payload)
            return result
    except Truncated as exc:
        from arosctl.protocol.session_packets import RawPacket

        return RawPacket(ptype, packet_name(ptype), payload, f"truncated {packet_name(ptype)}: {exc}")
    from arosctl.protocol.session_packets import RawPacket

    return RawPacket(ptype, packet_name(ptype), payload)


def decode_packet(packet: Packet, model: RobotModel | None = None) -> Decoded:
    wire = packet.wire
    if wire[3] in SIP_TYPES and len(wire) >= 25:  # the common case, read in place
        return convert_sip(decode_sip_wire(wire), model or get_model(DEFAULT_MODEL))
    return decode_payload(wire[3], wire[4:-2], model)


def is_reset(decoded: object) -> bool:
    from arosctl.protocol.session_packets import Reset

    return isinstance(decoded, Reset)
