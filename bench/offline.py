"""Offline decoding: `sniff --input` on a 50,000-SIP capture, as JSON and as text, against a bare loop
that only `json.dumps` the same 50,000 records and writes them (timed in the same run)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import Row, arosctl_cmd, median

VECTORS = Path(__file__).resolve().parent.parent / "tests" / "data" / "vectors" / "sips.json"
N_SIPS = 50_000


def write_capture(path: Path, n: int) -> None:
    """`(t) rx HEX` lines of the first SIP vector, ten a second."""
    wire = json.loads(VECTORS.read_text())["motor_sips"][0]["hex"].replace(" ", "")
    t0 = 1765584000.0
    with path.open("w") as f:
        f.write("# arosctl capture v1\n")
        f.writelines(f"({t0 + i * 0.1:.6f}) rx {wire}\n" for i in range(n))


def _sniff(capture: Path, out: Path, *extra: str) -> float:
    with out.open("wb") as f:
        t0 = time.perf_counter()
        subprocess.run(arosctl_cmd("sniff", "--input", str(capture), "-q", *extra), stdout=f, check=True)
        return time.perf_counter() - t0


# The baseline runs in a process of its own: 50,000 decoded records take hundreds of MB, which
# this process would keep (and every later child would inherit in its peak RSS).
_BARE_LOOP = """
import json, sys, time
with open(sys.argv[1], encoding="utf-8") as f:
    records = [json.loads(line) for line in f]
with open(sys.argv[2], "w", encoding="utf-8") as out:
    t0 = time.perf_counter()
    for rec in records:
        out.write(json.dumps(rec, ensure_ascii=False, separators=(",", ":")) + "\\n")
    print(time.perf_counter() - t0, len(records))
"""


def _bare_loop(sniffed: Path, out: Path) -> float:
    """What printing the records costs with nothing else: json.dumps each one and write it."""
    r = subprocess.run([sys.executable, "-c", _BARE_LOOP, str(sniffed), str(out)], capture_output=True, text=True,
                       check=True)
    seconds, count = r.stdout.split()
    assert int(count) == N_SIPS
    return float(seconds)


def run(quick: bool = False) -> list[Row]:
    runs = 3 if quick else 5
    with tempfile.TemporaryDirectory() as tmp:
        capture, sniffed, out = Path(tmp) / "sips.aroslog", Path(tmp) / "sniffed.jsonl", Path(tmp) / "out"
        write_capture(capture, N_SIPS)
        json_s, text_s, bare_s = [], [], []
        for _ in range(runs):  # interleaved, so that a busy moment on the machine hits all three alike
            json_s.append(_sniff(capture, sniffed, "--json"))
            bare_s.append(_bare_loop(sniffed, out))
            text_s.append(_sniff(capture, out))
        bare, js, tx = median(bare_s), median(json_s), median(text_s)
    note = f"bare json.dumps loop over the same {N_SIPS:,} records: {bare:.2f} s"
    return [
        Row(f"sniff --input --json, {N_SIPS // 1000}k-SIP capture", js, "s", "<= 2.5x bare loop",
            f"{js / bare:.2f}x; {note}", js <= 2.5 * bare),
        Row(f"sniff --input (text), {N_SIPS // 1000}k-SIP capture", tx, "s", "<= 2.0x bare loop",
            f"{tx / bare:.2f}x; {note}", tx <= 2.0 * bare),
        Row("sniff --input --json throughput", N_SIPS / js, "packets/s", "", f"text: {N_SIPS / tx:,.0f} packets/s"),
    ]
