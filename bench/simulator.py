"""Simulator cost: real-time factor of one robot with sonar on in a large map (≥ 20,000 points),
the same robot with its laser on as well (a 181-reading scan every SIP cycle), and how many
robots one process can serve at 10 Hz SIPs in real time."""

from __future__ import annotations

import os
import random
import select
import socket
import subprocess
import sys
import time
from pathlib import Path

from arosctl.protocol.commands import encode
from arosctl.protocol.models import get_model
from arosctl.sim.firmware import SIP_CYCLE_S, SimFirmware
from arosctl.sim.world import Segment, World, load_map
from bench.common import Row, arosctl_cmd

SHARED_MAP = Path(__file__).resolve().parent.parent.parent / "shared" / "maps" / "AMROffice.map"


def big_world() -> tuple[World, tuple[float, float, float], str]:
    if SHARED_MAP.is_file():
        return load_map(SHARED_MAP), (-3000.0, 5000.0, 0.0), "AMROffice.map"
    rng = random.Random(1)  # a synthetic office: walls every 4 m and 24,000 scattered points
    segs = [Segment(x, -20000, x, 20000) for x in range(-20000, 20001, 4000)]
    segs += [Segment(-20000, y, 20000, y) for y in range(-20000, 20001, 4000)]
    pts = [(rng.uniform(-20000, 20000), rng.uniform(-20000, 20000)) for _ in range(24000)]
    print(f"bench: {SHARED_MAP} is absent: a synthetic 24,000-point map stands in", file=sys.stderr)
    return World(segs, pts, None, "synthetic"), (2000.0, 2000.0, 0.0), "synthetic 24,000-point map (no ../shared/maps)"


def robot_in(world: World, start: tuple[float, float, float], laser: bool = False) -> SimFirmware:
    fw = SimFirmware(get_model("p3dx-sh"), world, start=start, seed=1)
    for cmd in ("SYNC0", "SYNC1", "SYNC2"):
        fw.receive_data(encode(cmd), 0.0)
    fw.receive_data(encode("OPEN") + encode("ENABLE", 1) + encode("VEL", 150) + encode("RVEL", 15), 0.0)
    if laser:  # as the vendor library starts a simulator's laser: −90°…90° every 1°, extended packets
        fw.receive_data(b"".join(encode(c, v) for c, v in (("SIM_LRF_SET_FOV_START", -90), ("SIM_LRF_SET_FOV_END", 90),
                                                           ("SIM_LRF_SET_RES", 100), ("SIM_LRF_ENABLE", 2))), 0.0)
    fw.data_to_send()
    return fw


def _cpu_share(fw: SimFirmware, sim_seconds: float) -> float:
    """CPU seconds per simulated second for one driving robot."""
    t0 = time.process_time()
    t = 0.0
    while t < sim_seconds:
        t += 0.1
        fw.receive_data(encode("PULSE"), t)  # a client's keep-alive, so the watchdog lets it drive
        fw.data_to_send()
    return (time.process_time() - t0) / sim_seconds


def run(quick: bool = False) -> list[Row]:
    world, start, name = big_world()
    sim_seconds = 20.0 if quick else 60.0
    share = _cpu_share(robot_in(world, start), sim_seconds)
    rtf = 1.0 / share
    laser_fw = robot_in(World(world.segments, world.points, None, world.name), start, laser=True)
    laser_share = _cpu_share(laser_fw, sim_seconds)
    scans = laser_fw.laser.scans
    points = len(world.points)
    n, kept, busy = _many_in_real_time(world, start, max(1, int(rtf * 0.8)), 3.0 if quick else 8.0)
    _, kept50, busy50 = _many_in_real_time(World(world.segments, world.points, None, world.name), start, 50,
                                           3.0 if quick else 8.0)
    tcp_map = SHARED_MAP if SHARED_MAP.is_file() else None
    where = "AMROffice.map" if tcp_map else "built-in room (no ../shared/maps)"
    tcp_rows = []
    for robots in (1, 10, 50):
        per_robot, got = _tcp_cost(robots, 4.0 if quick else 10.0, tcp_map)
        tcp_rows.append(Row(f"arosctl sim over TCP, {robots} robot{'s' if robots > 1 else ''} driven: CPU per robot",
                            per_robot, "% of a core", "", f"{where}; its clients got {got:.0%} of the SIPs due"))
    return [
        *tcp_rows,
        Row(f"simulator real-time factor ({name}, {points:,} points, sonar on)", rtf, "x real time", ">= 50x",
            "vendor C simulator: ~0.6 % of a core", rtf >= 50),
        Row("simulator CPU per robot in real time (in-process, no TCP)", share * 100, "% of a core", "<= 2 %",
            "firmware model only: the TCP rows are what a served robot costs", share <= 0.02),
        Row("simulator CPU per robot with laser and sonar in real time", laser_share * 100, "% of a core", "<= 3 %",
            f"{scans} scans of 181 rays in {sim_seconds:.0f} s simulated ({name})", laser_share <= 0.03),
        Row("robots one process serves at 10 Hz in real time", n, "robots", ">= 40",
            f"measured: {kept:.0%} of SIPs made, one core {busy:.0%} busy (estimate from the factor: {int(rtf)})",
            kept >= 0.99 and busy < 1.0 and n >= 40),
        Row("50 robots that bump into and see each other: robots per process", 50 / busy50, "robots", ">= 40",
            f"measured with 50: {kept50:.0%} of SIPs made, one core {busy50:.0%} busy",
            kept50 >= 0.99 and 50 / busy50 >= 40),
    ]


def _many_in_real_time(world: World, start: tuple[float, float, float], n: int,
                       seconds: float) -> tuple[int, float, float]:
    """Advance `n` driving robots against the wall clock; the share of the SIPs due that were made.
    They share one world, so each is an obstacle the others bump into and see; they start as
    `sim --robots N` places them, 1 m apart."""
    robots = [robot_in(world, (start[0], start[1] + 1000.0 * k, start[2])) for k in range(n)]
    before = sum(fw.sips_sent for fw in robots)
    cpu0 = time.process_time()
    t0 = time.monotonic()
    fed = 0.0
    while (now := time.monotonic() - t0) < seconds:
        for fw in robots:
            fw.receive_data(encode("PULSE"), now)  # the firmware advances to `now`: physics, sonar, SIPs
            fw.data_to_send()
        fed = now
        time.sleep(0.02)  # a server would wait in select() here
    made = sum(fw.sips_sent for fw in robots) - before
    busy = (time.process_time() - cpu0) / seconds
    due = n * int(fed / SIP_CYCLE_S + 1e-9)  # the cycles that ended by the last time fed (the first SIP went at OPEN)
    return n, made / due, busy


def _tcp_cost(n: int, seconds: float, map_file: Path | None) -> tuple[float, float]:
    """`arosctl sim --robots N` in its own process, each robot driven by a client over TCP: the server's
    CPU per robot (% of one core) and the share of the SIPs due that the clients received."""
    args = ["sim", "--listen", "127.0.0.1:0", "--robots", str(n), "-q"] + (["--map", str(map_file)] if map_file else [])
    proc = subprocess.Popen(arosctl_cmd(*args), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    socks: list[socket.socket] = []
    try:
        assert proc.stdout is not None
        for _ in range(n):
            host, port = proc.stdout.readline().strip().removeprefix("tcp://").rsplit(":", 1)
            sock = socket.create_connection((host, int(port)))
            sock.sendall(b"".join(encode(c) for c in ("SYNC0", "SYNC1", "SYNC2")) + encode("OPEN") + encode("ENABLE", 1)
                         + encode("VEL", 150) + encode("RVEL", 15))
            sock.setblocking(False)
            socks.append(sock)
        counts = [0] * n

        def pump(until: float) -> None:
            next_pulse = 0.0
            while (now := time.monotonic()) < until:
                if now >= next_pulse:  # the client's keep-alive, so the watchdog lets the robots drive
                    for sock in socks:
                        sock.sendall(encode("PULSE"))
                    next_pulse = now + 0.3
                ready, _, _ = select.select(socks, [], [], 0.05)
                for sock in ready:
                    counts[socks.index(sock)] += sock.recv(65536).count(b"\xfa\xfb")

        pump(time.monotonic() + 1.0)  # connected, opened and driving
        before, cpu0, counts[:] = _cpu_seconds(proc.pid), time.monotonic(), [0] * n
        pump(time.monotonic() + seconds)
        cpu = _cpu_seconds(proc.pid) - before
        wall = time.monotonic() - cpu0
        return cpu / wall / n * 100, sum(counts) / (n * wall * 10)
    finally:
        for sock in socks:
            sock.close()
        proc.terminate()
        proc.wait(timeout=10)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
