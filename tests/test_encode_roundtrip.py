"""Hypothesis: every command, random valid arguments → encode → parse → the same command back."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arosctl.protocol.command_table import COMMANDS, ArgKind, CommandSpec
from arosctl.protocol.command_view import describe_command
from arosctl.protocol.commands import encode, two_byte_value
from arosctl.protocol.errors import BadArgument
from arosctl.protocol.packet import MAX_SEND_COUNT, packets_in


def args_for(spec: CommandSpec) -> st.SearchStrategy:
    k = spec.arg
    if k is ArgKind.NONE:
        if spec.optional_int is None:
            return st.just(())
        return st.one_of(st.just(()), st.integers(*spec.optional_int).map(lambda v: (v,)))
    if k in (ArgKind.INT, ArgKind.UINT):
        return st.integers(*spec.range).map(lambda v: (v,))
    if k is ArgKind.TWO_BYTES:
        return st.tuples(st.integers(*spec.hi_range), st.integers(*spec.lo_range))
    if k is ArgKind.STRING:
        return st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=126), max_size=spec.max_len).map(
            lambda s: (s,))
    if k is ArgKind.BYTES:
        if spec.name == "SAY":
            return st.lists(st.tuples(st.integers(0, 255), st.integers(0, 255)), max_size=20).map(
                lambda pairs: (bytes(b for p in pairs for b in p),))
        return st.lists(st.integers(1, 32), max_size=16).map(lambda v: (bytes(v),))
    if k is ArgKind.POSE:
        i32 = st.integers(-(2**31), 2**31 - 1)
        return st.tuples(i32, i32, i32)
    return st.binary(max_size=40).map(lambda b: (b,))


@pytest.mark.parametrize("spec", COMMANDS, ids=lambda s: s.name)
@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_encode_then_parse_gives_the_command_back(spec, data):
    args = data.draw(args_for(spec))
    wire = encode(spec, *args)
    (packet,) = packets_in(wire)
    assert packet.wire == wire and wire[2] <= MAX_SEND_COUNT
    view = describe_command(packet, handshake=spec.handshake)
    assert view.number == spec.number
    if spec.arg in (ArgKind.INT, ArgKind.UINT) or (spec.arg is ArgKind.NONE and args):
        assert view.arg == args[0]
    elif spec.arg is ArgKind.TWO_BYTES:
        hi, lo = args
        assert two_byte_value(*[v & 0xFF for v in view.arg]) == two_byte_value(hi & 0xFF, lo & 0xFF)
        assert view.arg == [hi, lo]
    elif spec.arg is ArgKind.STRING:
        assert view.arg == args[0]
    elif spec.arg is ArgKind.BYTES:
        assert bytes(view.arg) == args[0]
    elif spec.arg is ArgKind.POSE:
        assert view.arg == list(args)


@pytest.mark.parametrize("spec", [c for c in COMMANDS if c.arg in (ArgKind.INT, ArgKind.UINT)], ids=lambda s: s.name)
@settings(max_examples=10, deadline=None)
@given(st.integers(-70000, 70000))
def test_out_of_range_integers_are_refused(spec, value):
    lo, hi = spec.range
    if lo <= value <= hi:
        assert packets_in(encode(spec, value))
    else:
        with pytest.raises(BadArgument):
            encode(spec, value)


def test_oversized_strings_are_refused_before_building():
    with pytest.raises(BadArgument):
        encode("TTY2", "x" * 195)
    with pytest.raises(BadArgument):
        encode("SAY", bytes(42))
    with pytest.raises(BadArgument):
        encode("SAY", bytes(3))
    with pytest.raises(BadArgument):
        encode("POLLING", bytes([0]))
    with pytest.raises(BadArgument):
        encode("VEL2", 128, 0)
    with pytest.raises(BadArgument):
        encode("ENABLE")
    with pytest.raises(BadArgument):
        encode("SETO", 5)


def test_the_two_byte_pattern_0x8000_is_sent_as_aria_sends_it():
    from arosctl.protocol.packet import parse_hex

    wire = encode("DIGOUT", 0x80, 0x00)  # mask bit 7, value 0: the pattern 0x8000 (int16 −32768)
    assert wire[4:7] == parse_hex("1B 00 80")
    assert describe_command(packets_in(wire)[0], handshake=False).arg == [0x80, 0x00]
