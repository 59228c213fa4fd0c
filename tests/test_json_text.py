"""`Sip.json_text`, the SIP's JSON written out by hand for sniff, is exactly what json.dumps makes of
`to_json()`: for every model, every mix of optional fields, odd sonar lists and non-finite values."""

from __future__ import annotations

import json

from hypothesis import given
from hypothesis import strategies as st

from arosctl.protocol.models import get_model, model_names
from arosctl.protocol.sip import SipRaw, convert_sip


def dumps(obj: object) -> str:
    return json.dumps(obj, ensure_ascii=False, separators=(",", ":"))


u16 = st.integers(0, 0xFFFF)
s16 = st.integers(-0x8000, 0x7FFF)
u8 = st.integers(0, 0xFF)
OPTIONAL_KINDS = [u8] * 5 + [u16, u8, s16, u16, s16, st.integers(-128, 127), u8, st.integers(0, 2**32 - 1),
                             st.integers(0, 2**32 - 1)]


@st.composite
def raws(draw: st.DrawFn) -> SipRaw:
    pairs = tuple(draw(st.lists(st.tuples(u8, u16), max_size=20)))  # repeated sonar numbers too
    optional = [draw(kind) for kind in OPTIONAL_KINDS]
    present = draw(st.integers(0, len(optional)))
    optional = optional[:present] + [None] * (len(optional) - present)
    if draw(st.booleans()):  # not a prefix: gaps a decoder never makes, but a caller might
        optional = [draw(st.one_of(st.none(), st.just(v))) for v in optional]
    return SipRaw(draw(st.sampled_from([0x32, 0x33])), draw(st.integers(0, 0x7FFF)), draw(st.integers(0, 0x7FFF)),
                  draw(s16), draw(s16), draw(s16), draw(u8), draw(u16), draw(s16), draw(u16), draw(u8), len(pairs), pairs,
                  *optional, draw(st.integers(0, 40)))


@given(raws(), st.sampled_from(model_names()), st.floats(0, 2e9))
def test_json_text_is_json_dumps_of_to_json(raw, model, t):
    sip = convert_sip(raw, get_model(model))
    head = f'"t":{t!r},"dir":"rx",'
    assert sip.json_text(head) == dumps({"t": t, "dir": "rx", **sip.to_json()})
    assert sip.json_text() == dumps(sip.to_json())


def test_non_finite_values_are_written_as_the_json_module_writes_them():
    sip = convert_sip(SipRaw(0x32, 1, 2, 3, 4, 5, 120, 0, 0, 0, 0, 0, ()), get_model("p3dx-sh"))
    for value in (float("nan"), float("inf"), -float("inf")):
        odd = sip._replace(x_mm=value)
        assert odd.json_text('"t":1.0,') == dumps({"t": 1.0, **odd.to_json()})
