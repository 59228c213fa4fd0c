"""The robot packets every session sees (PROTOCOL.md §7.3, §7.8): the SYNC0/SYNC1 echoes, the SYNC2
reply, the controller reset, and any packet with no decoder (raw).

Apart from `server_packets` so that a one-shot command's handshake, and `decode` of one of these,
load only these few classes. Layouts (after the type byte):

    0x00/0x01  SYNC0/SYNC1 echo      (no data)
    0x02       SYNC2 reply           name\\0 class\\0 subclass\\0
    0xFF       controller reset      (no data)    0xFE  reset with diagnostic bytes
"""

from __future__ import annotations

from typing import Any, NamedTuple


def hex_text(data: bytes) -> str:
    """Bytes as JSON and text show them: spaced upper-case hex."""
    return data.hex(" ").upper()


class SyncEcho(NamedTuple):
    step: int

    def to_json(self) -> dict[str, Any]:
        return {"type": f"sync{self.step}"}


class Sync2(NamedTuple):
    name: str
    robot_class: str
    subclass: str
    subclass_normalized: str

    def to_json(self) -> dict[str, Any]:
        return {"type": "sync2", "name": self.name, "class": self.robot_class, "subclass": self.subclass,
                "subclass_normalized": self.subclass_normalized}


def decode_sync2(payload: bytes) -> Sync2:
    parts = payload.split(b"\x00")
    strings = [p.decode("latin-1") for p in parts[:3]] + ["", "", ""]
    name, cls, sub = strings[:3]
    return Sync2(name, cls, sub, sub.strip().lower())


class Reset(NamedTuple):
    """The controller reset (0xFF) or reset with diagnostics (0xFE): the session is over."""

    diagnostics: bytes = b""

    def to_json(self) -> dict[str, Any]:
        return {"type": "reset", "diagnostics": hex_text(self.diagnostics)}


class RawPacket(NamedTuple):
    """A packet with no decoder (or one that could not be read); never an error."""

    packet_type: int
    name: str
    data: bytes
    error: str | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "raw", "id": f"0x{self.packet_type:02X}", "name": self.name,
                               "data": hex_text(self.data)}
        if self.error:
            out["error"] = self.error
        return out
