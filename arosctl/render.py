"""Plain-text, one-line renderings of decoded packets and commands.

Shared by `decode`, `sniff`, `status`, `sonar-poll` and the shell's packet log, so that a packet
reads the same everywhere. No colour here: callers add it only on a terminal.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

from arosctl.protocol.sip import Sip

if TYPE_CHECKING:
    from arosctl.protocol.config_packet import Config
    from arosctl.protocol.decode import Decoded
    from arosctl.protocol.laser_scan import LaserScan, Sector
    from arosctl.protocol.odometry import Pose
    from arosctl.protocol.sim_status import TruePose


def _flags(sip: Sip) -> str:
    parts = ["motors on" if sip.motors_enabled else "motors off"]
    if sip.estop:
        parts.append("E-STOP")
    if sip.left_stall or sip.right_stall:
        parts.append("STALL " + "".join(s for s, on in (("L", sip.left_stall), ("R", sip.right_stall)) if on))
    if sip.front_bumper_bits or sip.rear_bumper_bits:
        parts.append(f"bump f={sip.front_bumper_bits:#x} r={sip.rear_bumper_bits:#x}")
    if sip.charger_power_good:
        parts.append("charging")
    return ", ".join(parts)


def sip_line(sip: Sip, pose: Pose | None = None) -> str:
    """One SIP as a line. With the session's `pose`, x and y are where the robot is; without it
    (one packet, decoded alone), the SIP's own 15-bit counters."""
    sonar = " ".join(f"{i}:{r}" for i, r in sip.sonar)
    x, y = (pose.x_mm, pose.y_mm) if pose is not None else (sip.x_mm, sip.y_mm)
    return (
        f"SIP x={x:.0f} y={y:.0f} mm th={sip.th_deg:.1f}° "
        f"vel={sip.vel_mm_s:.0f} mm/s rot={sip.rotvel_deg_s:.1f}°/s "
        f"battery={sip.battery_real_v:.1f} V [{_flags(sip)}]" + (f" sonar {sonar}" if sonar else "")
    )


def true_pose_text(true: TruePose) -> str:
    """A simulator's true pose, to follow a SIP's line (whose x, y, th are odometry's)."""
    return f"true x={true.x_mm:.0f} y={true.y_mm:.0f} mm th={true.th_deg:.1f}°"


def laser_line(scan: LaserScan) -> str:
    """A laser scan in one line: the nearest return per sector, right to left (as bearings grow)."""
    def part(sec: Sector) -> str:
        where = f"{sec.from_deg:.0f}..{sec.to_deg:.0f}°"
        return f"{where} -" if sec.min_mm is None else f"{where} {sec.min_mm}@{sec.bearing_deg:.0f}°"

    return f"LASER {len(scan.ranges_mm)} readings: " + ", ".join(part(s) for s in scan.sectors())


def config_line(c: Config) -> str:
    return (
        f"CONFIG {c.robot_type}/{c.subtype} name={c.name!r} serial={c.serial!r} firmware={c.firmware_version!r} "
        f"sipcycle={c.sipcycle_ms} ms watchdog={c.watchdog_ms} ms "
        f"max vel={c.transvelmax_mm_s} mm/s rotvel={c.rotvelmax_deg_s}°/s"
    )


def _fields_line(obj: Any) -> str:
    """`NAME key=value …`, from the packet's JSON object."""
    data = obj.to_json()
    name = str(data.pop("type", "raw")).upper()
    return " ".join([name, *(f"{k}={v}" for k, v in data.items())])


def packet_line(decoded: Decoded) -> str:
    """One line for any decoded robot packet."""
    if isinstance(decoded, Sip):
        return sip_line(decoded)
    # A packet whose module was never imported cannot be here: look only at the loaded ones
    # (decoding one SIP or one SYNC0 echo must not load every decoder).
    config_packet = sys.modules.get("arosctl.protocol.config_packet")
    if config_packet is not None and isinstance(decoded, config_packet.Config):
        return config_line(decoded)
    from arosctl.protocol import session_packets as sp
    if isinstance(decoded, sp.Sync2):
        return f"SYNC2 name={decoded.name!r} class={decoded.robot_class!r} subclass={decoded.subclass!r}"
    if isinstance(decoded, sp.SyncEcho):
        return f"SYNC{decoded.step} echo"
    if isinstance(decoded, sp.Reset):
        return "RESET (controller reset)" + (f" diagnostics {decoded.diagnostics.hex(' ')}" if decoded.diagnostics else "")
    if isinstance(decoded, sp.RawPacket):
        text = f"{decoded.name} (0x{decoded.packet_type:02X}) {decoded.data.hex(' ').upper()}".rstrip()
        return text + (f" [{decoded.error}]" if decoded.error else "")
    return _fields_line(decoded)


def command_line(name: str, number: int, arg: object) -> str:
    if arg is None:
        return f"{name} ({number})"
    return f"{name} ({number}) {arg}"
