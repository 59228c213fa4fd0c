"""The vectors and captures copied into tests/data must stay identical to ../shared."""

import pytest

from conftest import LOCAL, SHARED


@pytest.mark.parametrize("kind", ["vectors", "captures"])
def test_local_copies_match_shared(kind):
    if not (SHARED / kind).is_dir():
        pytest.skip("../shared is not beside this checkout; the local copies are what we have")
    shared = {p.name: p.read_bytes() for p in (SHARED / kind).iterdir() if p.is_file()}
    local = {p.name: p.read_bytes() for p in (LOCAL / kind).iterdir() if p.is_file()}
    assert local == shared
