"""pyserial `spy://` hexdump logs (what `spy://PORT?file=LOG` writes): one row of up to 16 bytes a line.

    000000.002 TX   0000  FA FB 03 00 00 00                                ......

Lines that are not data rows (pyserial's control and comment lines) are skipped.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator

from arosctl.io.records import Record

_SPY = re.compile(r"^(?P<t>\d+\.\d+)\s+(?P<dir>TX|RX)\s+(?P<off>[0-9A-Fa-f]{4})  (?P<rest>.*)$")


def read_spy_log(lines: Iterable[str]) -> Iterator[Record]:
    """pyserial `spy://` hexdump lines → records (`000000.002 TX   0000  FA FB 03 …  ascii`)."""
    for number, line in enumerate(lines, 1):
        m = _SPY.match(line.rstrip("\n"))
        if not m:
            continue
        rest = m.group("rest")
        data = _spy_row(rest)
        if data:
            yield Record(float(m.group("t")), m.group("dir").lower(), data, number)


def _spy_row(rest: str) -> bytes:
    # A row of n bytes is n × "XX ", one more space after the 8th, a space, then n ascii characters.
    for n in range(16, 0, -1):
        width = 3 * n + (1 if n >= 8 else 0)
        if len(rest) == width + 1 + n:
            try:
                return bytes.fromhex(rest[:width])
            except ValueError:
                continue
    tokens: list[str] = []
    for tok in rest.split():
        if len(tok) == 2 and all(c in "0123456789ABCDEFabcdef" for c in tok) and len(tokens) < 16:
            tokens.append(tok)
        else:
            break
    return bytes.fromhex("".join(tokens))
