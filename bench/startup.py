"""CLI start-up: `--help`, `send --dry-run VEL 100` and `decode HEX`, against bare `python -c pass`."""

from __future__ import annotations

import sys

from bench.common import Row, arosctl_cmd, median, time_command

SIP = "FA FB 2F 32 E8 03 D0 07 00 04 C8 00 FA 00 82 00 00 00 04 1F 00 00 03 00 DC 05 04 C4 09 07 88 13 " \
      "00 00 00 FF FF 81 00 00 96 00 00 00 00 00 81 00 C9 8A"


def run(quick: bool = False) -> list[Row]:
    runs = 5 if quick else 15
    bare = median(time_command([sys.executable, "-c", "pass"], runs))
    rows = [Row("python -c pass", bare * 1000, "ms", "", "baseline")]
    for label, args in (("arosctl --help", ["--help"]), ("arosctl send --dry-run VEL 100", ["send", "--dry-run", "VEL",
                        "100"]), ("arosctl decode HEX", ["decode", SIP])):
        t = median(time_command(arosctl_cmd(*args), runs))
        rows.append(Row(label, t * 1000, "ms", "<= 4x bare python", f"{t / bare:.1f}x bare ({bare * 1000:.0f} ms)",
                        t <= 4 * bare))
    return rows
