"""One-shot commands against `arosctl sim` on TCP: `status --json`, `sync --json` and `send VEL 0`,
each a whole invocation (start-up, connect, handshake, work, close), against `python -c pass`
timed in the same run (medians of 9, the runs interleaved). Typer's own share is timed in the same
rounds: `typer_floor.py` imports Typer, builds one command with `status`'s options and parses the
same arguments, with nothing of arosctl; each row says how much of its time that floor is."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from bench.common import Row, arosctl_cmd, median

TARGET = 8.0  # × python -c pass
FLOOR = str(Path(__file__).with_name("typer_floor.py"))


class SimProcess:
    """`arosctl sim` in its own process, on a free port, as a user runs it."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen(arosctl_cmd("sim", "--listen", "127.0.0.1:0", "-q"), stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, text=True)
        assert self.proc.stdout is not None
        self.port = self.proc.stdout.readline().strip()  # tcp://127.0.0.1:PORT, once it listens

    def __enter__(self) -> SimProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=10)


def run(quick: bool = False) -> list[Row]:
    runs = 9
    env = {**os.environ, "COLUMNS": "100"}
    rows = []
    with SimProcess() as sim:
        commands = {
            "arosctl status --json": ["status", "--json", "-q", "--port", sim.port],
            "arosctl sync --json": ["sync", "--json", "-q", "--port", sim.port],
            "arosctl send VEL 0": ["send", "-q", "--port", sim.port, "VEL", "0"],
        }
        floor_label = "Typer's floor: import, one command, parse"
        times: dict[str, list[float]] = {label: [] for label in ["python -c pass", floor_label, *commands]}
        for _ in range(runs + 1):  # the first round warms the caches and is dropped
            for label, cmd in [("python -c pass", [sys.executable, "-c", "pass"]),
                               (floor_label, [sys.executable, FLOOR, *commands["arosctl status --json"]]),
                               *((k, arosctl_cmd(*v)) for k, v in commands.items())]:
                t0 = time.perf_counter()
                subprocess.run(cmd, capture_output=True, env=env, check=False)
                times[label].append(time.perf_counter() - t0)
        bare = median(times.pop("python -c pass")[1:])
        floor = median(times.pop(floor_label)[1:])
        rows.append(Row("python -c pass (one-shot baseline)", bare * 1000, "ms", "", f"median of {runs}"))
        rows.append(Row(floor_label + " (no arosctl)", floor * 1000, "ms", "",
                        f"{floor / bare:.1f}x bare: the least a Typer command of status's options costs"))
        for label, values in times.items():
            t = median(values[1:])
            rows.append(Row(f"{label} (TCP to arosctl sim)", t * 1000, "ms", f"<= {TARGET:.0f}x python -c pass",
                            f"{t / bare:.1f}x bare ({bare * 1000:.0f} ms): Typer's floor {floor / bare:.1f}x + "
                            f"arosctl {(t - floor) / bare:.1f}x, median of {runs}", t <= TARGET * bare))
    return rows
