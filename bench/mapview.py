"""The shell's map view: CPU per second of redrawing it at 10 Hz on a 120×40 terminal, while a
simulated robot drives circles through a large map with its sonar on (walls, 24,000 map points,
the path and the sonar returns all drawn)."""

from __future__ import annotations

import math
import random
import time
from typing import Any

from arosctl.maps import LineTable, MapFile
from arosctl.protocol.commands import encode
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.odometry import Odometry
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.protocol.sip import Sip
from arosctl.sim.world import Segment, World
from arosctl.ui.dashboard import Dashboard
from arosctl.ui.mapview import MapView
from arosctl.ui.render_ansi import render_ansi
from bench.common import Row
from bench.simulator import robot_in

COLUMNS, ROWS, HZ = 120, 40, 10
START = (2000.0, 2000.0, 0.0)
CLEAR_MM = 1500.0  # no map points this near the start: the robot's circles (r ≈ 0.6 m) stay free


class _Robot:
    """What the dashboard and the map view read from a session, fed by hand."""

    def __init__(self, model: Any) -> None:
        self.model = model
        self.odometry = Odometry(model)
        self.pose: Any = None
        self.latest_sip: Any = None
        self.latest_scan: Any = None
        self.identity: Any = None
        self.config: Any = None
        self.lost: Any = None
        self.link = type("Link", (), {"description": "sim://"})()

    def add_listener(self, _listener: object) -> Any:
        return lambda: None

    def stats(self) -> Any:
        from arosctl.runtime.robot import LinkStats

        return LinkStats(sip_rate_hz=float(HZ))


def _office() -> MapFile:
    """Walls every 4 m and 24,000 scattered points, none in the robot's way."""
    rng = random.Random(1)
    lines = [(float(x), -20000.0, float(x), 20000.0) for x in range(-20000, 20001, 4000)]
    lines += [(-20000.0, float(y), 20000.0, float(y)) for y in range(-20000, 20001, 4000)]
    points: list[tuple[float, float]] = []
    while len(points) < 24000:
        x, y = rng.uniform(-20000, 20000), rng.uniform(-20000, 20000)
        if math.hypot(x - START[0], y - START[1]) > CLEAR_MM:
            points.append((x, y))
    return MapFile(LineTable(v for ln in lines for v in ln), points, START, None, "synthetic office")


def run(quick: bool = False) -> list[Row]:
    walls = _office()
    fw = robot_in(World([Segment(*ln) for ln in walls.lines], walls.points, None, walls.name), START)
    robot = _Robot(fw.model)
    view = MapView(robot, walls=walls, start=START)
    board = Dashboard(robot)
    board.map, board.view = view, "map"
    parser = PacketParser()
    seconds = 10.0 if quick else 30.0
    frames = int(seconds * HZ)
    cpu = 0.0
    t = 0.0
    for _ in range(frames):
        t += 1.0 / HZ
        fw.receive_data(encode("PULSE"), t)
        data = fw.data_to_send()
        c0 = time.process_time()  # the simulator's own work is not the view's
        for item in parser.feed(data):
            if isinstance(item, Packet) and isinstance(sip := decode_packet(item, fw.model), Sip):
                robot.pose = robot.odometry.update(sip.raw)
                robot.latest_sip = sip
                view.take_sip(sip)
        render_ansi(board.render(COLUMNS, ROWS), COLUMNS)
        cpu += time.process_time() - c0
    share = cpu / seconds
    return [Row(f"map view at {HZ} Hz on {COLUMNS}x{ROWS} (24,000-point map, sonar, path)", share * 100, "% of a core",
                "<= 10 %", f"{cpu / frames * 1000:.1f} ms per frame; {len(view.sonar)} sonar points, "
                f"{len(view.path)} path points", share <= 0.10)]
