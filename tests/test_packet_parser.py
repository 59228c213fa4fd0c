"""Framing, checksum and the streaming parser: whole, split, byte by byte, in garbage, corrupted."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arosctl.protocol.packet import (
    Junk,
    JunkReason,
    Packet,
    PacketParser,
    checksum,
    frame,
    parse_all,
    parse_hex,
)
from conftest import load_vectors

CHECKSUMS = load_vectors("checksum.json")["cases"]
COMMANDS = [parse_hex(v["hex"]) for v in load_vectors("commands.json")["vectors"]]
SIPS = load_vectors("sips.json")
ROBOT = [parse_hex(v["hex"]) for v in SIPS["motor_sips"] + SIPS["other_sips"]] + [
    parse_hex(h) for s in SIPS["sequences"] for h in s["packets"]
]
ALL = COMMANDS + ROBOT


def packets(events):
    return [e.wire for e in events if isinstance(e, Packet)]


def junk_bytes(events):
    return b"".join(e.data for e in events if isinstance(e, Junk))


@pytest.mark.parametrize("case", CHECKSUMS, ids=lambda c: c["name"])
def test_checksum_vectors(case):
    body = parse_hex(case["body_hex"])
    assert checksum(body) == int(case["checksum"], 16)
    assert frame(body) == parse_hex(case["packet_hex"])


@pytest.mark.parametrize("wire", ALL, ids=lambda w: w.hex()[:24])
def test_every_vector_whole_split_and_bytewise(wire):
    assert packets(parse_all(wire)) == [wire]
    for cut in range(1, len(wire)):
        p = PacketParser()
        events = p.feed(wire[:cut]) + p.feed(wire[cut:]) + p.flush()
        assert packets(events) == [wire], cut
        assert junk_bytes(events) == b""
    p = PacketParser()
    events = [e for b in wire for e in p.feed(bytes((b,)))]
    assert packets(events) == [wire]


def test_all_vectors_back_to_back_with_garbage_before_between_and_after():
    noise = b"\x00\xfa\x13\xfa\xfa\xfb\x01\xff"
    stream = noise + noise.join(ALL) + noise
    events = parse_all(stream)
    assert packets(events) == ALL
    # Every input byte is accounted for exactly once.
    assert b"".join(e.wire if isinstance(e, Packet) else e.data for e in events) == stream


@pytest.mark.parametrize("wire", ROBOT, ids=lambda w: w.hex()[:24])
def test_corrupted_checksum_is_counted_and_skipped(wire):
    bad = bytearray(wire)
    bad[-1] ^= 0x01
    good = ALL[0]
    p = PacketParser()
    events = p.feed(bytes(bad) + good) + p.flush()
    assert packets(events) == [good]
    assert p.stats.checksum_failures >= 1
    assert all(e.reason is JunkReason.BAD_CHECKSUM for e in events if isinstance(e, Junk))
    assert junk_bytes(events) == bytes(bad)


def test_false_start_retests_the_next_byte():
    wire = frame(b"\x00")
    assert packets(parse_all(b"\xfa" + wire)) == [wire]
    assert packets(parse_all(b"\xfa\xfa" + wire)) == [wire]


def test_count_below_three_is_rejected():
    events = parse_all(b"\xfa\xfb\x02\x00\x00" + frame(b"\x01"))
    assert packets(events) == [frame(b"\x01")]


def test_count_up_to_255_is_accepted_on_receive():
    body = bytes([0x90]) + bytes(range(252))
    wire = frame(body)
    assert wire[2] == 255
    assert packets(parse_all(wire)) == [wire]


def test_packet_starting_inside_a_bad_candidate_is_found():
    good = frame(b"\x32" + bytes(20))
    # A corrupted header claims a long packet that swallows the good one.
    stream = b"\xfa\xfb\x30\x11\x22" + good + bytes(60)
    assert good in packets(parse_all(stream))


def test_truncated_tail_is_junk_at_flush():
    wire = frame(b"\x00")
    p = PacketParser()
    events = p.feed(wire + wire[:3])
    assert packets(events) == [wire]
    tail = p.flush()
    assert [(e.data, e.reason) for e in tail] == [(wire[:3], JunkReason.TRUNCATED)]


def test_abandon_candidate_recovers_a_packet_behind_a_stalled_one():
    good = frame(b"\x01")
    p = PacketParser()
    assert packets(p.feed(b"\xfa\xfb\xf0\x00" + good)) == []  # waiting for 240 bytes
    assert packets(p.abandon_candidate()) == [good]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600), st.integers(min_value=1, max_value=64))
def test_arbitrary_bytes_never_raise_and_are_fully_accounted(data, chunk):
    p = PacketParser()
    events = []
    for i in range(0, len(data), chunk):
        events += p.feed(data[i : i + chunk])
    events += p.flush()
    assert b"".join(e.wire if isinstance(e, Packet) else e.data for e in events) == data


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.sampled_from(ALL), min_size=1, max_size=12),
    st.lists(st.binary(max_size=12).filter(lambda b: b"\xfa" not in b), min_size=13, max_size=13),
    st.integers(min_value=1, max_value=50),
)
def test_valid_packets_embedded_in_junk_are_all_recovered(chosen, noise, chunk):
    stream = b"".join(n + w for n, w in zip(noise, chosen, strict=False)) + noise[-1]
    p = PacketParser()
    events = []
    for i in range(0, len(stream), chunk):
        events += p.feed(stream[i : i + chunk])
    events += p.flush()
    assert packets(events) == chosen


def is_subsequence(small, big):
    it = iter(big)
    return all(any(x == y for y in it) for x in small)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.sampled_from(ALL), min_size=1, max_size=10),
    st.lists(st.binary(max_size=10), min_size=11, max_size=11),
)
def test_packets_survive_arbitrary_junk_including_false_headers(chosen, noise):
    noise = [n + b"\xfa\xfb" if i % 3 == 0 else n for i, n in enumerate(noise)]
    stream = b"".join(n + w for n, w in zip(noise, chosen, strict=False)) + noise[-1]
    assert is_subsequence(chosen, packets(parse_all(stream)))


@given(st.lists(st.one_of(st.sampled_from(ALL), st.binary(max_size=12)), max_size=12))
def test_chunks_that_are_whole_packets_parse_as_one_stream_does(chunks):
    """A chunk holding exactly one packet takes a shorter path; events and counters are the same."""
    whole, chunked = PacketParser(), PacketParser()
    expected = whole.feed(b"".join(chunks)) + whole.flush()
    got = [e for c in chunks for e in chunked.feed(c)] + chunked.flush()
    merged: list = []
    for e in got:  # chunk boundaries may split a junk run in two
        if merged and isinstance(e, Junk) and isinstance(merged[-1], Junk) and e.reason is merged[-1].reason:
            merged[-1] = Junk(merged[-1].data + e.data, e.reason)
        else:
            merged.append(e)
    assert packets(merged) == packets(expected)
    assert junk_bytes(merged) == junk_bytes(expected)
    assert (chunked.stats.packets, chunked.stats.junk_bytes, chunked.stats.checksum_failures) == (
        whole.stats.packets, whole.stats.junk_bytes, whole.stats.checksum_failures)


def test_a_whole_packet_after_junk_counts_a_resync_and_a_bad_one_is_junk():
    wire = ALL[0]
    p = PacketParser()
    p.feed(b"\x13\x37")
    assert packets(p.feed(wire)) == [wire] and p.stats.resyncs == 1
    bad = wire[:-1] + bytes([wire[-1] ^ 1])
    q = PacketParser()
    events = q.feed(bad) + q.flush()
    assert packets(events) == [] and q.stats.checksum_failures == 1
