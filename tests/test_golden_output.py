"""`sniff --input` prints exactly the stored golden sample, in text and JSON, with and without --raw.

The sample (tests/data/golden/, built by tests/golden.py) covers every packet kind arosctl decodes
plus the real captures; any change to a decoder's fields, key order, float formatting or a text
line shows here as a diff. Rewrite it only for a deliberate change: `python tests/golden.py --write`.
"""

from __future__ import annotations

import difflib

import pytest
from golden import MIXED, cases, combined, expected, run_sniff

from conftest import arosctl_exe


@pytest.mark.parametrize("capture,mode,extra", cases(), ids=[f"{c.stem}-{m}" for c, m, _ in cases()])
def test_sniff_output_matches_the_golden_sample(capture, mode, extra):
    got = combined(*run_sniff(arosctl_exe(), capture, extra))
    want = expected(capture, mode)
    if got != want:
        diff = difflib.unified_diff(want.decode().splitlines(), got.decode().splitlines(), "golden", "now", lineterm="",
                                    n=1)
        pytest.fail("sniff output differs from the golden sample:\n" + "\n".join(list(diff)[:40]))


def test_the_sample_covers_every_decoder():
    from arosctl.protocol.decode import JSON_TYPES, _decoders

    text = expected(MIXED, "json").decode()
    types = {line.split('"type":"', 1)[1].split('"', 1)[0] for line in text.splitlines() if '"type":"' in line}
    assert types - {"junk", "command"} == set(JSON_TYPES)  # every decoded robot packet type, and no other
    assert len(_decoders()) >= 20


@pytest.mark.parametrize("name", ["encoder", "SIM_LASER_EXT", "reset", "raw", "sync2"])
def test_sniff_type_filter_takes_every_decoded_type(name):
    out, _err = run_sniff(arosctl_exe(), MIXED, ["--json", "--dir", "rx", "--type", name])
    types = {line.split('"type":"', 1)[1].split('"', 1)[0] for line in out.decode().splitlines()}
    assert types == {name.lower()}
