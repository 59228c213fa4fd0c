"""The golden sample of `sniff --input` output: which captures, which modes, and how to rewrite it.

`tests/data/golden/mixed.aroslog` holds every packet kind arosctl decodes (all the SIP and other
vectors, each model's SIPs after its SYNC2, every decoder's packet, raw and truncated packets,
junk, bad checksums, commands both named and unknown); with the real captures it is decoded in
every output mode and compared byte for byte against the stored output. After a deliberate change
of output, rewrite the sample with `python tests/golden.py --write` and review the diff.
"""

from __future__ import annotations

import gzip
import json
import os
import struct
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "data" / "golden"
CAPTURES = HERE / "data" / "captures"
MIXED = GOLDEN / "mixed.aroslog"

# (label, extra arguments) for each output mode pinned; the real captures add no packet kind that
# --raw would treat differently, so they are pinned in the two plain modes (and stored compressed).
MODES = (("text", []), ("json", ["--json"]), ("text-raw", ["--raw"]), ("json-raw", ["--json", "--raw"]))
CAPTURE_MODES = MODES[:2]


def cases() -> list[tuple[Path, str, list[str]]]:
    """(capture, mode, extra arguments) for every output pinned."""
    out = [(MIXED, mode, extra) for mode, extra in MODES]
    out += [(c, mode, extra) for c in sorted(CAPTURES.glob("*.aroslog")) for mode, extra in CAPTURE_MODES]
    return out


def golden_path(capture: Path, mode: str) -> Path:
    return GOLDEN / (f"{capture.stem}.{mode}.out" + ("" if capture == MIXED else ".gz"))


def run_sniff(exe: list[str], capture: Path, extra: list[str]) -> tuple[bytes, bytes]:
    proc = subprocess.run([*exe, "sniff", "--input", str(capture), *extra], capture_output=True, check=False,
                          env=_env(), timeout=120)
    assert proc.returncode == 0, proc.stderr.decode()
    return proc.stdout, proc.stderr


def _env() -> dict[str, str]:
    """The caller's environment without arosctl's own settings (a profile or model would change the output)."""
    return {k: v for k, v in os.environ.items() if not k.startswith("AROSCTL_")}


def expected(capture: Path, mode: str) -> bytes:
    """The stored stdout, then the stderr summary after a `--- stderr` line."""
    path = golden_path(capture, mode)
    return gzip.decompress(path.read_bytes()) if path.suffix == ".gz" else path.read_bytes()


def combined(stdout: bytes, stderr: bytes) -> bytes:
    return stdout + b"--- stderr\n" + stderr


# ---- building mixed.aroslog (run once; the file is committed) ------------------------------------


def _frame(body: bytes) -> bytes:
    from arosctl.protocol.packet import frame

    return frame(body)


def _packets() -> list[tuple[str, bytes]]:
    """(direction, wire bytes) in the order they go into the capture."""
    from arosctl.protocol.commands import encode, encode_number
    from arosctl.protocol.server_packets import encode_sync2

    vectors = json.loads((HERE / "data" / "vectors" / "sips.json").read_text())
    hexes = lambda v: bytes.fromhex(v["hex"])  # noqa: E731
    out: list[tuple[str, bytes]] = []
    for cmd in ("SYNC0", "SYNC1", "SYNC2"):
        out.append(("tx", encode(cmd)))
    out += [("rx", hexes(v)) for v in vectors["other_sips"]]
    out += [("tx", encode("OPEN")), ("tx", encode("ENABLE", 1)), ("tx", encode("VEL", -250)),
            ("tx", encode("HEAD", 90)), ("tx", encode("SAY", b"\x01\x02")), ("tx", encode_number(200, b"\x3b\x01\x00")),
            ("tx", encode("PULSE"))]
    for v in vectors["motor_sips"]:
        out.append(("rx", encode_sync2("Golden", "Pioneer", v["model"])))
        out += [("rx", hexes(v))] * 2
    for seq in vectors["sequences"]:
        out.append(("rx", encode_sync2("Golden", "Pioneer", seq["model"])))
        out += [("rx", bytes.fromhex(p["hex"] if isinstance(p, dict) else p)) for p in seq["packets"]]
    out.append(("rx", encode_sync2("Golden", "Pioneer", "p3dx-sh")))
    out += [("rx", _frame(body)) for body in _other_bodies()]
    return out


def _other_bodies() -> list[bytes]:
    """One packet (type byte + payload) for each decoder and edge the vectors leave out."""
    from arosctl.protocol.server_packets import SimDevice, SimInfo, SimStat, encode_siminfo, encode_simstat

    first_sip = bytes.fromhex("32 E8 03 D0 07 00 04 C8 00 FA 00 82 00 00 00 04 1F 00 00 03 00 DC 05 04 C4 09 07 88 13")
    return [
        first_sip,  # P2OS-length SIP: no optional tail
        first_sip[:1] + first_sip[1:21] + bytes([9]) + first_sip[22:],  # claims 9 sonars, packs 3
        first_sip + bytes(5) + b"\x81\x00\x02" + b"\x96\x00" + b"\x00\x00" + b"\x00\x00" + b"\x81" + b"\x00"
        + struct.pack("<II", 123456, 7) + b"\xAA\xBB",  # every ARCOS field, then two unparsed bytes
        bytes.fromhex("33 01 02 03"),  # truncated SIP
        bytes([0x98, 2]) + struct.pack("<hB", 512, 30) + struct.pack("<hB", -7, 31),  # GYRO
        bytes([0xF8, 1, 0]) + struct.pack("<HHH", 512, 100, 1023),  # JOYSTICK at x centre (no -0.0)
        bytes([0xF8, 0, 1]) + struct.pack("<HHH", 0, 1023, 0),
        bytes([0xFA, 2, 5, 1, 2, 3, 90, 80, 4, 5, 6, 70, 60]),  # BATTERYINFO
        bytes([0xFA, 1, 3, 9, 8, 7]),  # short battery records
        bytes([0xE0, 2, 0x15, 10]),  # GRIPPER
        bytes([0xC0]) + struct.pack("<hhhhhhhhBBh", 1234, -56, 7, 1500, -250, 3, 255, 0, 1, 2, 333),  # TCM2
        bytes([0xB0]) + b"hello\x00",  # SERAUX 1..3
        bytes([0xB8]),
        bytes([0xC8, 0xFF, 0x00]),
        bytes([0xA0, 1, 2, 10, 20, 30, 40, 50, 60]),  # ARM
        bytes([0xA1]) + b"v1.2\x00" + bytes([2, *range(1, 7), *range(11, 17)]),  # ARMINFO
        bytes([0x9A, 5, 2, 1, 2, 3, 4]),  # IMU
        bytes([0x96, 0x0F]),  # LOOPS
        bytes([0x60]) + struct.pack("<hhhHHB", 100, -200, 45, 180, 0, 3) + struct.pack("<HHH", 1000, 2000, 3000),
        bytes([0x61]) + struct.pack("<HHB", 180, 10, 2) + struct.pack("<HBH", 1500, 1, 0)
        + struct.pack("<HBH", 2500, 0, 0) + bytes([1, 3]),  # SIM LASER (extended)
        encode_simstat(SimStat(1, 100, 101, 99, 1000, -2000, 0, 900, 0, 0, 0, 0, 5, -5, 1))[3:-2],
        encode_siminfo(SimInfo("AMRISim", "1.0", 3, (SimDevice("laser", "lms", 1, 1),
                                                     SimDevice("sonar", "sonar", 0, 0))))[3:-2],
        bytes([0x66, 1, 0xFF]) + b"office.map\x00",  # SIM MAP CHANGED
        bytes([0x66, 0, 0]),
        bytes([0x90, 1, 2, 3]),  # truncated ENCODER
        bytes([0x02]) + b"OnlyName",  # SYNC2 without its other strings
        bytes([0x7B, 1, 2, 3]),  # known name, no decoder
        bytes([0x55, 0xDE, 0xAD]),  # unknown type
        bytes([0x00, 0x01]),  # SYNC0 type with data
        bytes([0xFE, 0x12, 0x34]),  # reset with diagnostics
        bytes([0xFF]),  # reset
    ]


def write_mixed() -> None:
    from arosctl.io.aroslog import HEADER, format_line

    lines = [HEADER, "# golden sample: every packet kind arosctl decodes"]
    t = 1765584000.0
    split = bytes.fromhex(json.loads((HERE / "data" / "vectors" / "sips.json").read_text())["motor_sips"][1]["hex"])
    for i, (direction, wire) in enumerate(_packets()):
        t += 0.0125 if i % 3 else 0.1
        lines.append(format_line(t, direction, wire))
        if i == 5:
            lines.append(format_line(t, "rx-junk", b"\x13\x37\x00"))
        if i == 9:
            lines.append(format_line(t, "rx", b"\xfa\xfb\x03\x00\x00\x01"))  # bad checksum
        if i == 12:  # a packet split over two lines
            lines.append(format_line(t, "rx", split[:20]))
            lines.append(format_line(t + 0.001, "rx", split[20:]))
    lines.append(format_line(t + 0.5, "tx", b"\xfa\xfb\x05"))  # cut off at the end
    MIXED.write_text("\n".join(lines) + "\n")


def write_all() -> None:
    sys.path.insert(0, str(HERE))
    from conftest import arosctl_exe

    GOLDEN.mkdir(parents=True, exist_ok=True)
    write_mixed()
    for old in GOLDEN.glob("*.out*"):
        old.unlink()
    for capture, mode, extra in cases():
        data = combined(*run_sniff(arosctl_exe(), capture, extra))
        path = golden_path(capture, mode)
        path.write_bytes(gzip.compress(data, mtime=0) if path.suffix == ".gz" else data)


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/golden.py --write   (rewrites tests/data/golden/ from today's output)")
    write_all()
