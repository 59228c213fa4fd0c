"""One-shot round trips against a running simulator on TCP: `sync` and `send VEL 0` per invocation,
and the share of each spent before the first byte reaches the robot."""

from __future__ import annotations

import subprocess
import time

from bench.common import Row, arosctl_cmd, median


def run(quick: bool = False) -> list[Row]:
    from arosctl.sim.factory import SimSpec, make_robot
    from arosctl.sim.server import SimClock, SimServer

    connects: list[float] = []

    def log(message: str) -> None:
        if "client connected" in message:
            connects.append(time.perf_counter())

    server = SimServer(SimClock(), log)
    ep = server.add_tcp(make_robot(SimSpec(), now=0.0), "127.0.0.1", 0)
    rows = []
    runs = 5 if quick else 15
    with server:
        port = f"tcp://{ep.label}"
        for label, args, target in (("arosctl sync (connect + CONFIG + close)", ["sync", "-q", "--port", port], 0.5),
                                    ("arosctl send VEL 0", ["send", "-q", "--port", port, "VEL", "0"], None)):
            walls, before = [], []
            for _ in range(runs):
                connects.clear()
                t0 = time.perf_counter()
                subprocess.run(arosctl_cmd(*args), capture_output=True, check=False)
                t1 = time.perf_counter()
                walls.append(t1 - t0)
                if connects:
                    before.append((connects[0] - t0) / (t1 - t0))
            wall = median(walls)
            share = median(before) if before else float("nan")
            rows.append(Row(label, wall * 1000, "ms", f"< {target * 1000:.0f} ms" if target else "",
                            f"{share:.0%} before the first byte (vendor library: ~1600 ms for sync)",
                            wall < target if target else None))
    return rows
