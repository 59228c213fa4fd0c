"""Codec throughput: encoding commands, and parsing a long stream of mixed SIPs with some junk,
against a baseline that only slices the stream on the byte counts (no checksum, no decode)."""

from __future__ import annotations

import random
import time

from arosctl.protocol.commands import encode
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import get_model
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.protocol.sip import decode_sip_wire
from arosctl.sim.firmware import SimFirmware
from arosctl.sim.world import builtin_world
from bench.common import Row


def recorded_stream(n_sips: int) -> tuple[bytes, int]:
    """SIPs as the simulator makes them (moving, sonar on), with a junk byte run every ~100 packets."""
    fw = SimFirmware(get_model("p3dx-sh"), builtin_world(), seed=1)
    for cmd in (encode("SYNC0"), encode("SYNC1"), encode("SYNC2"), encode("OPEN"), encode("ENABLE", 1),
                encode("VEL", 200), encode("RVEL", 20)):
        fw.receive_data(cmd, 0.0)
    fw.data_to_send()
    sips: list[bytes] = []
    t = 0.0
    while len(sips) < 600:  # a minute of varied SIPs, then repeated
        t += 0.1
        fw.receive_data(encode("PULSE"), t)
        sips += [p.wire for p in PacketParser().feed(fw.data_to_send())
                 if isinstance(p, Packet) and p.type in (0x32, 0x33)]
    rng = random.Random(3)
    out = bytearray()
    for i in range(n_sips):
        out += sips[i % len(sips)]
        if i % 100 == 99:
            out += bytes(rng.randrange(256) for _ in range(5)).replace(b"\xfa", b"\x00")
    return bytes(out), n_sips


def slice_baseline(stream: bytes) -> int:
    n = pos = 0
    end = len(stream)
    while pos < end:
        if stream[pos] == 0xFA and pos + 2 < end and stream[pos + 1] == 0xFB:
            pos += 3 + stream[pos + 2]
            n += 1
        else:
            pos += 1
    return n


def run(quick: bool = False) -> list[Row]:
    n = 50_000 if quick else 200_000
    stream, sips = recorded_stream(n)
    mb = len(stream) / 1e6
    rows: list[Row] = []

    t0 = time.perf_counter()
    count = slice_baseline(stream)
    base = time.perf_counter() - t0
    assert count >= sips

    t0 = time.perf_counter()
    parser = PacketParser()
    packets: list[Packet] = []
    for i in range(0, len(stream), 4096):
        packets += [e for e in parser.feed(stream[i : i + 4096]) if isinstance(e, Packet)]
    frame_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    for p in packets:
        decode_sip_wire(p.wire)
    raw_s = time.perf_counter() - t0

    model = get_model("p3dx-sh")
    t0 = time.perf_counter()
    for p in packets:
        decode_packet(p, model)
    full_s = time.perf_counter() - t0

    parse = sips / (frame_s + raw_s)
    rows.append(Row("parse SIPs (frame + checksum + decode)", parse, "SIP/s", ">= 100000",
                    f"slicing only: {sips / base:,.0f} SIP/s ({sips / (frame_s + raw_s) / (sips / base):.2f}x)",
                    parse >= 100_000))
    rows.append(Row("parse throughput", mb / (frame_s + raw_s), "MB/s", "", f"slicing only: {mb / base:.1f} MB/s"))
    rows.append(Row("parse + unit conversion (Sip objects)", sips / (frame_s + full_s), "SIP/s", "",
                    f"frame+checksum alone: {sips / frame_s:,.0f} SIP/s"))

    values = list(range(-2000, 2000))
    t0 = time.perf_counter()
    k = 0
    for _ in range(50 if quick else 100):
        for v in values:
            encode("VEL", v)
            k += 1
    enc = time.perf_counter() - t0
    rows.append(Row("encode commands (validated)", k / enc, "packets/s", "", f"{k * 9 / enc / 1e6:.1f} MB/s"))
    return rows
