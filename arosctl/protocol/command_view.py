"""Client command packets read back into name, number and argument (for sniffing and decoding)."""

from __future__ import annotations

from typing import Any, NamedTuple

from arosctl.protocol.command_table import lookup_number
from arosctl.protocol.commands import ArgValue, decode_argument
from arosctl.protocol.errors import UnknownCommand
from arosctl.protocol.packet import Packet
from arosctl.protocol.packet_types import CONFIG_TYPE, SIMULATOR_ONLY_TYPES, SIP_TYPES, SYNC2_REPLY

SIM_SERIAL = "SIM"  # the serial number by which the vendor library recognises a simulator


class CommandView(NamedTuple):
    name: str
    number: int
    arg: ArgValue  # decoded as the command table says (an unknown command's: its payload in hex, or None)
    known: bool

    def to_json(self) -> dict[str, Any]:
        return {"type": "command", "name": self.name, "number": self.number, "arg": self.arg}

    def line(self) -> str:
        return f"{self.name} ({self.number})" + ("" if self.arg is None else f" {self.arg}")


def describe_command(packet: Packet, *, handshake: bool, simulator: bool = False) -> CommandView:
    """Name a command packet; 0, 1, 2 are SYNC0/1/2 while `handshake` is true, else PULSE/OPEN/CLOSE;
    35–38 are the old laser commands when `simulator` is true."""
    try:
        spec = lookup_number(packet.type, handshake=handshake, simulator=simulator)
    except UnknownCommand:
        payload = packet.payload
        return CommandView(f"CMD{packet.type}", packet.type, payload.hex(" ").upper() if payload else None, False)
    return CommandView(spec.name, spec.number, decode_argument(spec, packet.payload), True)


class CommandNamer:
    """Names commands as a session's context makes them: 0, 1, 2 are SYNC0/1/2 until the robot's
    SYNC2 reply (or a SIP) shows the handshake done, PULSE/OPEN/CLOSE after it, and SYNCs again
    after a CLOSE. A 0–2 that carries an argument is always OPEN/CLOSE: SYNCs carry none.

    35–38 are the old simulator laser commands once the robot has identified itself as a
    simulator: serial `SIM` in its CONFIG (as the vendor library decides), or a packet only a
    simulator sends (laser, SIMSTAT, SIMINFO). That lasts for the connection, CLOSE included."""

    def __init__(self) -> None:
        self.handshake = True
        self.simulator = False

    def command(self, packet: Packet) -> CommandView:
        view = describe_command(packet, handshake=self.handshake and not (packet.type <= 2 and packet.payload),
                                simulator=self.simulator)
        if view.name == "CLOSE":
            self.handshake = True
        return view

    def robot_packet(self, ptype: int, decoded: object = None) -> None:
        """Note a packet from the robot: a SYNC2 reply or a SIP means the session is up; a CONFIG
        with serial `SIM` or a simulator-only packet means the robot is a simulator."""
        if ptype == SYNC2_REPLY or ptype in SIP_TYPES:
            self.handshake = False
        elif ptype in SIMULATOR_ONLY_TYPES or (ptype == CONFIG_TYPE and getattr(decoded, "serial", None) == SIM_SERIAL):
            self.simulator = True
