"""Simulator cost: real-time factor of one robot with sonar on in a large map (≥ 20,000 points),
the same robot with its laser on as well (a 181-reading scan every SIP cycle), and how many
robots one process can serve at 10 Hz SIPs in real time."""

from __future__ import annotations

import os
import random
import re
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
    seconds = 4.0 if quick else 20.0
    one, got_one = _tcp_cost(1, seconds, tcp_map)
    vendor = amrisim_cost(seconds, tcp_map)
    tcp_rows = [Row("arosctl sim over TCP, 1 robot driven slowly, sonar on: CPU", one, "% of a core",
                    "<= AMRISim's" if vendor else "AMRISim's: 0.45-0.60 %",
                    (f"AMRISim in this run: {vendor[0]:.2f} %" if vendor else "AMRISim: not measured "
                     "(AROSCTL_BENCH_AMRISIM names no AMRISim)") + f"; {where}; {got_one:.0%} of the SIPs due",
                    one <= vendor[0] if vendor else None)]
    for robots in (1, 10, 50):
        per_robot, got = _tcp_cost(robots, seconds if robots == 1 else seconds / 2, tcp_map, laser=True)
        tcp_rows.append(Row(f"arosctl sim over TCP, {robots} robot{'s' if robots > 1 else ''} driven, sonar and laser: "
                            "CPU per robot", per_robot, "% of a core", "",
                            f"{where}; its clients got {got:.0%} of the SIPs due"))
    return [
        *tcp_rows,
        *map_load_rows(quick),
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


SIP_HEADER = re.compile(rb"\xfa\xfb.[\x32\x33]", re.DOTALL)  # header, count, a SIP's type (0x32 still, 0x33 moving)
LASER_START = b"".join(encode(c, v) for c, v in (("SIM_LRF_SET_FOV_START", -90), ("SIM_LRF_SET_FOV_END", 90),
                                                  ("SIM_LRF_SET_RES", 100), ("SIM_LRF_ENABLE", 2)))


def _tcp_cost(n: int, seconds: float, map_file: Path | None, laser: bool = False) -> tuple[float, float]:
    """`arosctl sim --robots N` in its own process, each robot driven by a client over TCP: the server's
    CPU per robot (% of one core) and the share of the SIPs due that the clients received."""
    args = ["sim", "--listen", "127.0.0.1:0", "--robots", str(n), "-q"] + (["--map", str(map_file)] if map_file else [])
    proc = subprocess.Popen(arosctl_cmd(*args), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert proc.stdout is not None
        addresses = []
        for _ in range(n):
            host, port = proc.stdout.readline().strip().removeprefix("tcp://").rsplit(":", 1)
            addresses.append((host, int(port)))
        return _driven_cost(proc.pid, addresses, seconds, laser)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def amrisim_cost(seconds: float, map_file: Path | None) -> tuple[float, float] | None:
    """AMRISim's CPU for one p3dx driven the same way, when `AROSCTL_BENCH_AMRISIM` names a built
    AMRISim (None otherwise, said on stderr). It listens on 127.0.0.1 only, on a port of its own."""
    exe = os.environ.get("AROSCTL_BENCH_AMRISIM")
    if not exe or not Path(exe).is_file() or map_file is None:
        print("bench: AMRISim row skipped: set AROSCTL_BENCH_AMRISIM to a built AMRISim (and have ../shared/maps)",
              file=sys.stderr)
        return None
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    proc = subprocess.Popen([exe, "--nogui", "--listen", "127.0.0.1", "-p", str(port), "-m", str(map_file),
                             "-r", "p3dx"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
                break
            except OSError:
                time.sleep(0.2)  # a vendor program starting up: nothing to wait on but its port
        return _driven_cost(proc.pid, [("127.0.0.1", port)], seconds, laser=False)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def _driven_cost(pid: int, addresses: list[tuple[str, int]], seconds: float, laser: bool) -> tuple[float, float]:
    """Drive a robot at each address slowly (sonar on; the laser too if `laser`): the serving
    process's CPU per robot (% of a core) over `seconds`, and the share of the SIPs due received."""
    n = len(addresses)
    socks: list[socket.socket] = []
    try:
        for host, port in addresses:
            sock = socket.create_connection((host, port))
            sock.sendall(b"".join(encode(c) for c in ("SYNC0", "SYNC1", "SYNC2")) + encode("OPEN") + encode("ENABLE", 1)
                         + encode("VEL", 150) + encode("RVEL", 15) + (LASER_START if laser else b""))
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
                    counts[socks.index(sock)] += len(SIP_HEADER.findall(sock.recv(65536)))

        pump(time.monotonic() + 1.0)  # connected, opened and driving
        before, cpu0, counts[:] = _cpu_seconds(pid), time.monotonic(), [0] * n
        pump(time.monotonic() + seconds)
        cpu = _cpu_seconds(pid) - before
        wall = time.monotonic() - cpu0
        return cpu / wall / n * 100, sum(counts) / (n * wall * 10)
    finally:
        for sock in socks:
            sock.close()


def map_load_rows(quick: bool) -> list[Row]:
    """Load time and peak memory of `arosctl sim`'s map loading (file read and index built), each in
    a fresh process, beside that process's floor (the simulator imported, no map)."""
    import tempfile

    floor_s, floor_mb = _load_in_child(None)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        million = Path(tmp) / "million.map"
        write_million_line_map(million, 200_000 if quick else 1_000_000)
        maps = [(SHARED_MAP, "AMROffice.map")] if SHARED_MAP.is_file() else []
        maps.append((million, f"generated {'200k' if quick else '1e6'}-line map"))
        for path, label in maps:
            seconds, mb = _load_in_child(path)
            rows.append(Row(f"map load ({label}): time", seconds, "s", "<= 5 s",
                            f"process floor {floor_s:.2f} s", seconds <= 5.0))
            rows.append(Row(f"map load ({label}): peak memory", mb, "MB", "<= 300 MB",
                            f"process floor {floor_mb:.0f} MB", mb <= 300.0))
    return rows


def write_million_line_map(path: Path, lines: int) -> None:
    """Short walls (up to 30 cm) strewn over 200 m x 200 m, the robot's home clear."""
    rng = random.Random(26)
    with path.open("w") as f:
        f.write(f"2D-Map\nNumLines: {lines}\nCairn: RobotHome 0 0 0 \"\" ICON \"Home\"\nLINES\n")
        for _ in range(lines):
            x, y = rng.uniform(-100_000, 100_000), rng.uniform(-100_000, 100_000)
            if abs(x) < 2000 and abs(y) < 2000:
                x += 5000
            f.write(f"{x:.0f} {y:.0f} {x + rng.uniform(-300, 300):.0f} {y + rng.uniform(-300, 300):.0f}\n")


def _load_in_child(path: Path | None) -> tuple[float, float]:
    """(seconds, peak MB) of loading `path` as `arosctl sim --map` does, in a new process."""
    code = ("import resource, sys, time\n"
            "from arosctl.sim.factory import load_world\n"
            "t = time.perf_counter()\n"
            "load_world(sys.argv[1] or None)\n"
            "print(time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n")
    out = subprocess.run([sys.executable, "-c", code, str(path or "")], capture_output=True, text=True, check=True)
    seconds, mb = out.stdout.split()
    return float(seconds), float(mb)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
