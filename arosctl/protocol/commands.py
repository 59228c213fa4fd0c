"""The client command encoder and the argument rules (PROTOCOL.md §4).

Argument encodings on the wire, after the command byte:

    none        (nothing)                        N = 3
    int         3B lo hi   value ≥ 0            N = 6   sign/magnitude, not two's complement:
                1B lo hi   |value|, value < 0           −200 is `1B C8 00`
    two bytes   hi<<8|lo taken as int16, then int-encoded (ARIA com2Bytes, §4.3)
    string      2B len bytes…                    the manual's counted form (default)
                2B len bytes… 00                 ARIA comStr: a NUL that len does not count
                2B bytes…                        ARIA comDataN: no length (avoid)
    pose        00 x:int32 y:int32 th:int32      SIM_SET_POSE only (little-endian)

Validation always happens before a single byte is built: a value out of the command's range
raises `BadArgument` — it is never clamped or wrapped (ARIA wraps −32768 to 0x8000; §4.2
recommends ±32767, and we refuse rather than clamp so a script learns of its mistake).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from enum import Enum

from arosctl.protocol.command_table import (
    ArgKind,
    CommandSpec,
    lookup,
)
from arosctl.protocol.errors import BadArgument
from arosctl.protocol.packet import MAX_SEND_COUNT, frame

ARGINT = 0x3B
ARGNINT = 0x1B
ARGSTR = 0x2B
INT16_MAGNITUDE_MAX = 0x7FFF
UINT16_MAX = 0xFFFF
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1


class StringForm(Enum):
    """How a string argument is laid out (§4.4)."""

    COUNTED = "counted"  # 2B len bytes — the manual's form; default
    ARIA = "aria"  # 2B len bytes 00 — ARIA comStr, for byte-exact comparison with ARIA traces
    UNCOUNTED = "uncounted"  # 2B bytes — ARIA comDataN; firmware takes byte 0 as a length


ArgValue = int | str | bytes | Sequence[int] | None


def encode_int(value: int) -> bytes:
    """The three argument bytes of a 16-bit sign/magnitude integer."""
    if not -INT16_MAGNITUDE_MAX <= value <= UINT16_MAX:
        raise BadArgument(f"integer {value} does not fit the 16-bit argument (−32767…65535)")
    kind = ARGNINT if value < 0 else ARGINT
    return bytes((kind,)) + abs(value).to_bytes(2, "little")


def encode_two_byte_pattern(hi: int, lo: int) -> bytes:
    """hi<<8|lo as ARIA's com2Bytes sends it (§4.3). The one pattern −32768 (hi 0x80, lo 0) has no
    sign/magnitude spelling; ARIA's 16-bit negation sends it as `1B 00 80`, and firmware that
    negates in 16 bits gets 0x8000 back, so that is what is sent."""
    value = two_byte_value(hi, lo)
    if value == -0x8000:
        return bytes((ARGNINT, 0x00, 0x80))
    return encode_int(value)


def two_byte_value(hi: int, lo: int) -> int:
    """ARIA's com2Bytes: the pattern hi<<8|lo read as a signed 16-bit integer."""
    pattern = (hi & 0xFF) << 8 | (lo & 0xFF)
    return pattern - 0x10000 if pattern & 0x8000 else pattern


def encode(command: str | int | CommandSpec, *args: ArgValue, form: StringForm = StringForm.COUNTED) -> bytes:
    """Build the complete packet for `command` with `args`, validated against the table."""
    spec = command if isinstance(command, CommandSpec) else lookup(command)
    body = bytes((spec.number,)) + encode_argument(spec, args, form)
    return _frame_checked(spec, body)


def encode_raw(command: str | int | CommandSpec, payload: bytes) -> bytes:
    """A packet whose argument bytes are given verbatim (quirk reproduction, unknown formats)."""
    spec = command if isinstance(command, CommandSpec) else lookup(command)
    return _frame_checked(spec, bytes((spec.number,)) + bytes(payload))


def encode_number(number: int, payload: bytes = b"") -> bytes:
    """A packet for any command number 0–255, in or out of the table."""
    if not 0 <= number <= 0xFF:
        raise BadArgument(f"command number {number} is not 0–255")
    body = bytes((number,)) + bytes(payload)
    if len(body) + 2 > MAX_SEND_COUNT:
        raise BadArgument(f"packet would carry {len(body) + 2} bytes; at most {MAX_SEND_COUNT} are sent")
    return frame(body)


def _frame_checked(spec: CommandSpec, body: bytes) -> bytes:
    if len(body) + 2 > MAX_SEND_COUNT:
        raise BadArgument(
            f"{spec.name}: packet would carry {len(body) + 2} bytes; at most {MAX_SEND_COUNT} are sent",
            "shorten the argument",
        )
    return frame(body)


def encode_argument(spec: CommandSpec, args: Sequence[ArgValue], form: StringForm) -> bytes:
    """Validate `args` for `spec` and return the argument bytes (may be empty)."""
    kind = spec.arg
    if kind is ArgKind.NONE:
        if not args or (len(args) == 1 and args[0] is None):
            return b""
        if spec.optional_int is None or len(args) != 1:
            raise BadArgument(f"{spec.name} takes no argument", spec.usage())
        return encode_int(_checked_int(spec, args[0], spec.optional_int))
    if kind in (ArgKind.INT, ArgKind.UINT):
        value = _single(spec, args)
        return encode_int(_checked_int(spec, value, spec.range))
    if kind is ArgKind.TWO_BYTES:
        hi, lo = _pair(spec, args)
        return encode_two_byte_pattern(hi, lo)
    if kind in (ArgKind.STRING, ArgKind.BYTES):
        data = _as_bytes(spec, args)
        if spec.validate is not None:
            problem = spec.validate(data)
            if problem:
                raise BadArgument(f"{spec.name}: {problem}", spec.usage())
        return _encode_string(spec, data, form)
    if kind is ArgKind.POSE:
        return _encode_pose(spec, args)
    if kind is ArgKind.RAW:
        return _as_bytes(spec, args)
    raise BadArgument(f"{spec.name}: unsupported argument kind {kind}")  # pragma: no cover


def _single(spec: CommandSpec, args: Sequence[ArgValue]) -> ArgValue:
    if len(args) != 1 or args[0] is None:
        raise BadArgument(f"{spec.name} needs one integer argument", spec.usage())
    return args[0]


def _checked_int(spec: CommandSpec, value: ArgValue, bounds: tuple[int, int]) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise BadArgument(f"{spec.name} needs an integer, not {value!r}", spec.usage())
    lo, hi = bounds
    if not lo <= value <= hi:
        raise BadArgument(f"{spec.name} {value} is out of range: valid is {lo}…{hi}{_units(spec)}", spec.usage())
    return value


def _pair(spec: CommandSpec, args: Sequence[ArgValue]) -> tuple[int, int]:
    values = list(args[0]) if len(args) == 1 and isinstance(args[0], (list, tuple)) else list(args)
    if len(values) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        raise BadArgument(f"{spec.name} needs two byte values ({spec.hi_name} {spec.lo_name})", spec.usage())
    hi, lo = int(values[0]), int(values[1])  # type: ignore[arg-type]
    for name, value, (low, high) in ((spec.hi_name, hi, spec.hi_range), (spec.lo_name, lo, spec.lo_range)):
        if not low <= value <= high:
            raise BadArgument(f"{spec.name} {name} {value} is out of range: valid is {low}…{high}", spec.usage())
    return hi & 0xFF, lo & 0xFF


def _as_bytes(spec: CommandSpec, args: Sequence[ArgValue]) -> bytes:
    if len(args) == 1 and isinstance(args[0], (bytes, bytearray)):
        return bytes(args[0])
    if len(args) == 1 and isinstance(args[0], str):
        try:
            return args[0].encode("latin-1")
        except UnicodeEncodeError:
            raise BadArgument(f"{spec.name}: text must be 8-bit (latin-1) characters") from None
    values: list[object] = list(args[0]) if len(args) == 1 and isinstance(args[0], (list, tuple)) else list(args)
    if not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 0xFF for v in values):
        raise BadArgument(f"{spec.name}: every byte must be an integer 0…255", spec.usage())
    return bytes(values)  # type: ignore[arg-type]


def _encode_string(spec: CommandSpec, data: bytes, form: StringForm) -> bytes:
    if len(data) > spec.max_len:
        raise BadArgument(f"{spec.name}: {len(data)} bytes is too long; at most {spec.max_len}", spec.usage())
    if form is StringForm.UNCOUNTED:
        return bytes((ARGSTR,)) + data
    tail = b"\x00" if form is StringForm.ARIA else b""
    return bytes((ARGSTR, len(data))) + data + tail


def _encode_pose(spec: CommandSpec, args: Sequence[ArgValue]) -> bytes:
    values = list(args[0]) if len(args) == 1 and isinstance(args[0], (list, tuple)) else list(args)
    if len(values) == 4:  # the vectors' spelling: [type byte, x, y, th]
        type_byte, *values = values
    else:
        type_byte = 0
    if len(values) != 3 or not all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        raise BadArgument(f"{spec.name} needs three integers: x_mm y_mm th_deg", spec.usage())
    if not isinstance(type_byte, int) or not 0 <= type_byte <= 0xFF:
        raise BadArgument(f"{spec.name}: the type byte must be 0…255")
    x, y, th = (int(v) for v in values)  # type: ignore[arg-type]
    for name, v in (("x_mm", x), ("y_mm", y), ("th_deg", th)):
        if not INT32_MIN <= v <= INT32_MAX:
            raise BadArgument(f"{spec.name} {name} {v} does not fit 32 bits")
    return bytes((type_byte,)) + struct.pack("<iii", x, y, th)


def _units(spec: CommandSpec) -> str:
    return f" {spec.units}" if spec.units else ""


def parse_int_text(text: str) -> int:
    """An integer as a user types it: decimal, 0x hex, 0b binary, with an optional sign."""
    t = text.strip().replace("_", "")
    try:
        return int(t, 10)
    except ValueError:
        pass
    try:
        return int(t, 0)
    except ValueError:
        raise BadArgument(f"not an integer: {text!r}") from None


def args_from_text(spec: CommandSpec, tokens: Sequence[str]) -> tuple[ArgValue, ...]:
    """Turn command-line words into encoder arguments for `spec` (shared by CLI, REPL and batch)."""
    kind = spec.arg
    if kind is ArgKind.STRING:
        return (" ".join(tokens),) if tokens else ("",)
    words = [w for token in tokens for w in token.replace(",", " ").split()]
    if kind in (ArgKind.BYTES, ArgKind.RAW):
        return (tuple(parse_int_text(w) for w in words),)
    if kind is ArgKind.TWO_BYTES and len(words) == 1:
        raise BadArgument(f"{spec.name} needs two values ({spec.hi_name} {spec.lo_name})", spec.usage())
    return tuple(parse_int_text(w) for w in words)


def encode_text(command: str, tokens: Sequence[str], form: StringForm = StringForm.COUNTED, *,
                simulator: bool = False) -> bytes:
    """`encode` from the words a user typed: `encode_text("VEL2", ["10", "-10"])`; to a simulator
    (`simulator`) the numbers 35–38 are its laser commands, with their own ranges."""
    spec = lookup(command, simulator=simulator)
    return encode(spec, *args_from_text(spec, tokens), form=form)


def decode_argument(spec: CommandSpec, payload: bytes) -> ArgValue | list[int] | tuple[int, ...]:
    """Recover the argument a command packet carried (for sniffing); raw hex when unreadable."""
    if not payload:
        return None
    kind_byte = payload[0]
    if spec.arg is ArgKind.POSE and len(payload) >= 13:
        return list(struct.unpack_from("<iii", payload, 1))
    if kind_byte in (ARGINT, ARGNINT) and len(payload) >= 3:
        magnitude = int.from_bytes(payload[1:3], "little")
        value = -magnitude if kind_byte == ARGNINT else magnitude
        if spec.arg is ArgKind.TWO_BYTES:
            pattern = value & 0xFFFF
            hi, lo = pattern >> 8, pattern & 0xFF
            if spec.hi_range[0] < 0:  # signed bytes (VEL2)
                hi, lo = (hi - 256 if hi > 127 else hi), (lo - 256 if lo > 127 else lo)
            return [hi, lo]
        return value
    if kind_byte == ARGSTR and len(payload) >= 2:
        n = payload[1]
        data = payload[2 : 2 + n]
        if spec.arg is ArgKind.STRING:
            return data.decode("latin-1")
        return list(data)
    return payload.hex(" ").upper()


def polling(indices: Sequence[int]) -> bytes:
    """POLLING for a firing order of 0-based transducer indices (as SIPs number them); the
    command itself numbers sonar from 1 (§6.2)."""
    return encode("POLLING", bytes(i + 1 for i in indices))


def sim_ctrl_load_map(path: str, *, master: bool = False) -> bytes:
    """SIM_CTRL 1 (or 2, "master") loading a map: AMRISim's code layout (§4.4 DISAGREE with its
    README): type byte, int16 op, uint16 length, then the NUL-terminated path."""
    name = path.encode("latin-1")
    op = 2 if master else 1
    payload = bytes((ARGINT,)) + op.to_bytes(2, "little") + len(name).to_bytes(2, "little") + name + b"\x00"
    return encode_raw("SIM_CTRL", payload)
