"""CLI start-up: `--help`, `send --dry-run VEL 100`, `decode` of a SIP and of a non-SIP packet, against
bare `python -c pass`, and what importing Typer alone costs (the floor of every command that uses it)."""

from __future__ import annotations

import sys

from bench.common import Row, arosctl_cmd, median, time_command

SIP = "FA FB 2F 32 E8 03 D0 07 00 04 C8 00 FA 00 82 00 00 00 04 1F 00 00 03 00 DC 05 04 C4 09 07 88 13 " \
      "00 00 00 FF FF 81 00 00 96 00 00 00 00 00 81 00 C9 8A"
SYNC2 = "FA FB 18 02 41 4D 52 49 53 69 6D 00 50 69 6F 6E 65 65 72 00 70 33 64 78 00 EB BD"


def run(quick: bool = False) -> list[Row]:
    runs = 5 if quick else 15
    bare = median(time_command([sys.executable, "-c", "pass"], runs))
    rows = [Row("python -c pass", bare * 1000, "ms", "", "baseline")]
    times = {}
    for label, args in (("arosctl --help", ["--help"]), ("arosctl send --dry-run VEL 100", ["send", "--dry-run", "VEL",
                        "100"]), ("arosctl decode HEX (a SIP)", ["decode", SIP]),
                        ("arosctl decode HEX (a SYNC2 reply)", ["decode", SYNC2])):
        t = times[label] = median(time_command(arosctl_cmd(*args), runs))
        rows.append(Row(label, t * 1000, "ms", "<= 4x bare python", f"{t / bare:.1f}x bare ({bare * 1000:.0f} ms)",
                        t <= 4 * bare))
    sip, other = times["arosctl decode HEX (a SIP)"], times["arosctl decode HEX (a SYNC2 reply)"]
    rows.append(Row("decode: a SYNC2 reply against a SIP", other / sip, "x", "<= 1.1x (the same cost)",
                    f"SIP {sip * 1000:.1f} ms, SYNC2 {other * 1000:.1f} ms", other <= 1.1 * sip))
    typer = median(time_command([sys.executable, "-c", "import typer.main"], runs))
    rows.append(Row("python -c 'import typer.main'", typer * 1000, "ms", "",
                    f"{typer / bare:.1f}x bare: Typer's own floor under every command but the fast lane's"))
    return rows
