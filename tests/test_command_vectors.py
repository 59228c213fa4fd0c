"""Every command vector (byte-exact against the vendor's library) through our one encoder."""

from __future__ import annotations

import pytest

from arosctl.protocol.command_table import lookup
from arosctl.protocol.commands import StringForm, encode, encode_raw
from arosctl.protocol.errors import BadArgument
from arosctl.protocol.packet import hex_bytes, parse_hex
from conftest import load_vectors

VECTORS = load_vectors("commands.json")["vectors"]


def _signed_bytes(spec, pair):
    if spec.hi_range[0] < 0:
        return [v - 256 if v > 127 else v for v in pair]
    return pair


def build(v: dict) -> bytes:
    name = v["command"] if not v["command"].startswith("(") else v["number"]
    spec = lookup(name)
    kind, arg = v["arg_kind"], v["arg"]
    if kind == "none":
        return encode(spec)
    if kind == "int":
        return encode(spec, arg)
    if kind == "two_bytes":
        return encode(spec, *_signed_bytes(spec, arg))
    if kind == "strn":
        return encode(spec, bytes(arg))
    if kind == "str_aria":
        return encode(spec, arg, form=StringForm.ARIA)
    if kind == "data":
        return encode(spec, bytes(arg), form=StringForm.UNCOUNTED)
    if kind == "int4x3":
        return encode(spec, *arg)
    if kind == "raw":
        return encode_raw(spec, bytes(arg))
    raise AssertionError(f"unknown arg_kind {kind}")


@pytest.mark.parametrize("v", [v for v in VECTORS if "(edge)" not in v["name"]], ids=lambda v: v["name"])
def test_command_vector_encodes_byte_exact(v):
    assert hex_bytes(build(v)) == hex_bytes(parse_hex(v["hex"]))
    assert lookup(v["number"] if v["command"].startswith("(") else v["command"]).number == v["number"]


@pytest.mark.parametrize("v", [v for v in VECTORS if "(edge)" in v["name"]], ids=lambda v: v["name"])
def test_edge_vectors_are_refused_not_wrapped(v):
    with pytest.raises(BadArgument):
        build(v)


def test_sim_ctrl_load_map_layout_matches_amrisim_code():
    v = next(v for v in VECTORS if v["name"].startswith("SIM_CTRL 1 load"))
    from arosctl.protocol.commands import sim_ctrl_load_map

    assert sim_ctrl_load_map("office.map") == parse_hex(v["hex"])
