"""Little-endian field readers and writers shared by every packet decoder and builder.

Decoders read through `Reader`; running out of bytes raises `Truncated`, which the packet
dispatcher turns into a raw packet with an explanation — peer bytes never escape as an exception.
Field kinds are named by short codes (`u8`, `s16`, `str`, …) so that a packet layout can be
declared once as data and read and written from the same declaration.
"""

from __future__ import annotations

import struct
from typing import Any

_STRUCTS = {
    "u8": struct.Struct("<B"),
    "s8": struct.Struct("<b"),
    "u16": struct.Struct("<H"),
    "s16": struct.Struct("<h"),
    "u32": struct.Struct("<I"),
    "s32": struct.Struct("<i"),
}


class Truncated(Exception):
    """A packet ended before a field it must contain."""


class Reader:
    __slots__ = ("data", "pos")

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    @property
    def remaining(self) -> int:
        return len(self.data) - self.pos

    def read(self, kind: str) -> Any:
        if kind == "str":
            return self.cstr()
        st = _STRUCTS[kind]
        if self.pos + st.size > len(self.data):
            raise Truncated(f"needs {st.size} more byte(s) at offset {self.pos}")
        (value,) = st.unpack_from(self.data, self.pos)
        self.pos += st.size
        return value

    def u8(self) -> int:
        return int(self.read("u8"))

    def s8(self) -> int:
        return int(self.read("s8"))

    def u16(self) -> int:
        return int(self.read("u16"))

    def s16(self) -> int:
        return int(self.read("s16"))

    def u32(self) -> int:
        return int(self.read("u32"))

    def s32(self) -> int:
        return int(self.read("s32"))

    def cstr(self) -> str:
        """A NUL-terminated string; an unterminated one runs to the end of the packet."""
        end = self.data.find(b"\x00", self.pos)
        if end < 0:
            if self.pos >= len(self.data):
                raise Truncated(f"string expected at offset {self.pos}")
            end = len(self.data)
            text = self.data[self.pos : end]
            self.pos = end
        else:
            text = self.data[self.pos : end]
            self.pos = end + 1
        return text.decode("latin-1")

    def rest(self) -> bytes:
        data = self.data[self.pos :]
        self.pos = len(self.data)
        return data


class Writer:
    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray()

    def write(self, kind: str, value: Any) -> None:
        if kind == "str":
            self.buf += str(value).encode("latin-1") + b"\x00"
        else:
            self.buf += _STRUCTS[kind].pack(value)

    def bytes(self) -> bytes:
        return bytes(self.buf)


def json_key(field_name: str, metadata: Any) -> str | None:
    return metadata.get("json", field_name) if metadata else field_name


def to_json_value(value: Any) -> Any:
    """The JSON form of a field value: NamedTuples and dataclasses as objects, tuples as lists, bytes as
    spaced hex, floats rounded to 6 places. The packets arosctl decodes each write their own `to_json`
    (planned once); this generic walk is for values that have none."""
    to_json = getattr(value, "to_json", None)
    if to_json is not None:
        return to_json()
    if isinstance(value, tuple) and hasattr(value, "_asdict"):
        return {k: to_json_value(v) for k, v in value._asdict().items()}
    if isinstance(value, (tuple, list)):
        return [to_json_value(v) for v in value]
    if isinstance(value, bytes):
        return value.hex(" ").upper()
    if isinstance(value, float):
        return round(value, 6)
    if hasattr(value, "__dataclass_fields__") and not isinstance(value, type):
        return dataclass_to_json(value)
    return value


def dataclass_to_json(obj: Any) -> dict[str, Any]:
    """A dataclass as a JSON object, honouring `metadata={"json": key}` renames (None = hidden)."""
    from dataclasses import fields  # only for dataclasses that come without a planned serialiser

    out: dict[str, Any] = {}
    for f in fields(obj):
        key = json_key(f.name, f.metadata)
        if key is None:
            continue
        out[key] = to_json_value(getattr(obj, f.name))
    return out
