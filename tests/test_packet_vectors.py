"""Every robot-packet vector: raw fields, converted values, the wrap sequence, other packets."""

from __future__ import annotations

import itertools
import math

import pytest

from arosctl.protocol.config_packet import Config, decode_config, encode_config
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import get_model
from arosctl.protocol.odometry import Odometry, wrap_delta
from arosctl.protocol.packet import Packet, packets_in, parse_hex
from arosctl.protocol.server_packets import RawPacket
from arosctl.protocol.sip import Sip, decode_sip_raw, encode_sip
from conftest import load_vectors

SIPS = load_vectors("sips.json")


def one(hex_text: str) -> Packet:
    (p,) = packets_in(parse_hex(hex_text))
    return p


def close(a, b, tol=1e-3):
    if isinstance(b, float) or isinstance(a, float):
        return math.isclose(a, b, abs_tol=tol)
    return a == b


@pytest.mark.parametrize("v", SIPS["motor_sips"], ids=lambda v: v["name"])
def test_motor_sip_raw_fields(v):
    p = one(v["hex"])
    raw = decode_sip_raw(p.type, p.payload).to_json()
    assert raw == {k: (list(map(list, x)) if k == "sonar_raw" else x) for k, x in v["fields"].items()}


@pytest.mark.parametrize("v", SIPS["motor_sips"], ids=lambda v: v["name"])
def test_motor_sip_converted_values(v):
    sip = decode_packet(one(v["hex"]), get_model(v["model"]))
    assert isinstance(sip, Sip)
    out = sip.to_json()
    want = dict(v["converted"])
    want["th_deg"] = want.pop("th_deg_exact")  # we report the exact heading (PROTOCOL.md §7.2.2)
    for key, value in want.items():
        assert key in out, key
        if isinstance(value, dict):
            assert out[key] == value, key
        else:
            assert close(out[key], value, tol=1e-3), (key, out[key], value)
    assert out["type"] == "sip"
    assert out["raw"]["x_raw"] == v["fields"]["x_raw"]


@pytest.mark.parametrize("v", SIPS["motor_sips"], ids=lambda v: v["name"])
def test_motor_sip_factors_match_model_table(v):
    m = get_model(v["model"])
    f = v["factors"]
    assert (m.dist_conv, m.angle_conv, m.vel_conv, m.range_conv, m.diff_conv, m.vel2_divisor) == (
        f["DistConvFactor"], f["AngleConvFactor"], f["VelConvFactor"], f["RangeConvFactor"],
        f["DiffConvFactor"], f["Vel2Divisor"])


@pytest.mark.parametrize("v", SIPS["motor_sips"], ids=lambda v: v["name"])
def test_sip_encoder_rebuilds_the_vector(v):
    p = one(v["hex"])
    assert encode_sip(decode_sip_raw(p.type, p.payload)) == p.wire


def test_wrap_sequence_integrates_through_the_15_bit_wrap():
    (seq,) = SIPS["sequences"]
    model = get_model(seq["model"])
    odo = Odometry(model)
    xs = []
    for hex_text in seq["packets"]:
        p = one(hex_text)
        raw = decode_sip_raw(p.type, p.payload)
        xs.append(raw.x_raw)
        odo.update(raw)
    assert xs == seq["x_raw"]
    deltas = [wrap_delta(b, a) for a, b in itertools.pairwise(xs)]
    assert deltas == seq["delta_units"]
    start = (seq["x_raw"][0] - 0x8000) * model.dist_conv  # 0x7FF0: 16 units behind the origin
    assert math.isclose(odo.pose.x_mm - start, sum(seq["delta_mm"]), abs_tol=1e-6)
    assert math.isclose(odo.pose.distance_mm, sum(abs(d) for d in seq["delta_mm"]), abs_tol=1e-6)


def test_the_first_sips_counters_start_the_pose_as_signed_15_bit_numbers():
    """A robot 300 mm behind its origin (counter 0x7ED4) was put at +32 468 mm by the first SIP."""
    model = get_model("p3dx-sh")
    base = decode_sip_raw(0x32, one(SIPS["motor_sips"][0]["hex"]).payload)
    for x_raw, y_raw, x_mm, y_mm in ((0x8000 - 300, 0x7FFF, -300, -1), (300, 0x3FFF, 300, 0x3FFF)):
        odo = Odometry(model)
        odo.update(base._replace(x_raw=x_raw, y_raw=y_raw))
        assert (odo.pose.x_mm, odo.pose.y_mm) == (x_mm * model.dist_conv, y_mm * model.dist_conv)


def test_heading_wrap_counts_turns_without_error():
    model = get_model("p3dx-sh")
    odo = Odometry(model)
    base = decode_sip_raw(0x32, one(SIPS["motor_sips"][0]["hex"]).payload)
    odo.update(base._replace(th_raw=2040))
    odo.update(base._replace(th_raw=-2040))  # crossed ±180°: +16 units, not −4080
    assert math.isclose(odo.pose.turned_deg, 16 * 360 / 4096)


@pytest.mark.parametrize("v", SIPS["other_sips"], ids=lambda v: v["name"])
def test_other_packets_decode_to_the_vector(v):
    decoded = decode_packet(one(v["hex"]))
    assert not isinstance(decoded, RawPacket), decoded
    out = decoded.to_json()
    for key, value in v["decoded"].items():
        if key.startswith("_"):
            continue
        k = "robot_type" if key == "type" and isinstance(decoded, Config) else key
        assert k in out, k
        if isinstance(value, float):
            assert math.isclose(out[k], value, abs_tol=1e-3), k
        else:
            assert out[k] == value, (k, out[k], value)


def test_config_round_trips_and_stops_where_amrisim_stops():
    v = next(v for v in SIPS["other_sips"] if v["name"].startswith("CONFIG"))
    p = one(v["hex"])
    config = decode_config(p.payload)
    assert config.watchdog_ms == 2000 and config.sipcycle_ms == 100 and config.firmware_version == "S.0"
    assert config.hightemperatureshutdown_c is None
    assert encode_config(config) == p.wire


def test_type_names_are_lower_case_packet_names():
    names = {v["name"]: decode_packet(one(v["hex"])).to_json()["type"] for v in SIPS["other_sips"]}
    assert names["SYNC2 reply (AMRISim, p3dx)"] == "sync2"
    assert names["CONFIG (AMRISim, p3dx defaults)"] == "config"
    assert names["ENCODER packet"] == "encoder"
    assert names["SYNC0 echo"] == "sync0"


def test_unknown_and_truncated_packets_decode_to_raw():
    from arosctl.protocol.packet import frame

    unknown = decode_packet(Packet(frame(b"\x42\x01\x02")))
    assert isinstance(unknown, RawPacket) and unknown.error is None
    short = decode_packet(Packet(frame(b"\x90\x01\x02")))  # ENCODER needs 8 bytes
    assert isinstance(short, RawPacket) and "truncated" in (short.error or "")
    short_sip = decode_packet(Packet(frame(b"\x32\x01")))
    assert isinstance(short_sip, RawPacket)


def test_sonar_count_larger_than_pairs_present_is_clamped():
    p = one(SIPS["motor_sips"][0]["hex"])
    payload = bytearray(p.payload)
    sonar_count_offset = 22 - 4
    payload[sonar_count_offset] = 200
    raw = decode_sip_raw(p.type, bytes(payload))
    assert raw.sonar_count == 200 and len(raw.sonar_raw) <= len(payload) // 3


def test_simulator_builders_rebuild_the_vectors():
    from arosctl.protocol import server_packets as sp

    by_name = {v["name"]: one(v["hex"]) for v in SIPS["other_sips"]}
    enc = decode_packet(by_name["ENCODER packet"])
    assert sp.encode_encoder(enc.left_ticks, enc.right_ticks) == by_name["ENCODER packet"].wire
    io = decode_packet(by_name["IO packet"])
    assert sp.encode_io(io.digin, io.digout, io.analog) == by_name["IO packet"].wire
    stat_packet = next(p for n, p in by_name.items() if n.startswith("SIMSTAT"))
    assert sp.encode_simstat(decode_packet(stat_packet)) == stat_packet.wire
    s2 = next(p for n, p in by_name.items() if n.startswith("SYNC2 reply (AMRISim"))
    d = decode_packet(s2)
    assert sp.encode_sync2(d.name, d.robot_class, d.subclass) == s2.wire
    info = sp.SimInfo("arosctl-sim", "0.1", 0, (sp.SimDevice("sonar", "sonar", 0, 1),))
    assert decode_packet(Packet(sp.encode_siminfo(info))) == info


@pytest.mark.parametrize("v", SIPS["motor_sips"], ids=lambda v: v["name"])
def test_in_place_sip_reader_agrees_with_the_payload_reader(v):
    from arosctl.protocol.sip import decode_sip_wire

    p = one(v["hex"])
    assert decode_sip_wire(p.wire) == decode_sip_raw(p.type, p.payload)
