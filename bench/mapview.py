"""The shell's map view: CPU per second of redrawing it at 10 Hz on a 120×40 terminal, while a
simulated robot drives through a large map with its sonar on (path, sonar returns and walls drawn)."""

from __future__ import annotations

import random
import time

from arosctl.maps import MapFile, load_map
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.odometry import Odometry
from arosctl.protocol.packet import Packet, PacketParser
from arosctl.protocol.sip import Sip
from arosctl.sim.world import Segment, World
from arosctl.ui.dashboard import Dashboard
from arosctl.ui.mapview import MapView
from arosctl.ui.render_ansi import render_ansi
from bench.common import Row
from bench.simulator import SHARED_MAP, robot_in

COLUMNS, ROWS, HZ = 120, 40, 10


class _Robot:
    """What the dashboard and the map view read from a session, fed by hand."""

    def __init__(self, model: object) -> None:
        self.model = model
        self.odometry = Odometry(model)  # type: ignore[arg-type]
        self.pose = None
        self.latest_sip = None
        self.identity = None
        self.config = None
        self.lost = None
        self.link = type("Link", (), {"description": "sim://"})()

    def add_listener(self, _listener: object):
        return lambda: None

    def stats(self):
        from arosctl.runtime.robot import LinkStats

        return LinkStats(sip_rate_hz=10.0)


def _map() -> tuple[MapFile, World, tuple[float, float, float], str]:
    if SHARED_MAP.is_file():
        m = load_map(SHARED_MAP)
        name = "AMROffice.map"
        start = (-3000.0, 5000.0, 0.0)
    else:
        rng = random.Random(1)
        lines = [(float(x), -20000.0, float(x), 20000.0) for x in range(-20000, 20001, 4000)]
        lines += [(-20000.0, float(y), 20000.0, float(y)) for y in range(-20000, 20001, 4000)]
        points = [(rng.uniform(-20000, 20000), rng.uniform(-20000, 20000)) for _ in range(24000)]
        m, name, start = MapFile(lines, points, None, None, "synthetic"), "synthetic 24,000-point map", (2000.0, 2000.0, 0.0)
    world = World([Segment(*ln) for ln in m.lines], m.points, None, m.name)
    return m, world, start, name


def run(quick: bool = False) -> list[Row]:
    walls, world, start, name = _map()
    fw = robot_in(world, start)
    robot = _Robot(fw.model)
    view = MapView(robot, walls=walls, start=start)
    board = Dashboard(robot)
    board.map, board.view = view, "map"
    parser = PacketParser()
    seconds = 10.0 if quick else 30.0
    frames = int(seconds * HZ)
    cpu = 0.0
    t = 0.0
    from arosctl.protocol.commands import encode

    for _ in range(frames):
        t += 1.0 / HZ
        fw.receive_data(encode("PULSE"), t)
        data = fw.data_to_send()
        c0 = time.process_time()  # the simulator's own work is not the view's
        for item in parser.feed(data):
            if isinstance(item, Packet) and isinstance(sip := decode_packet(item, fw.model), Sip):
                robot.pose = robot.odometry.update(sip.raw)
                robot.latest_sip = sip
                board._take(sip)
                view.take_sip(sip)
        render_ansi(board.render(COLUMNS, ROWS), COLUMNS)
        cpu += time.process_time() - c0
    share = cpu / seconds
    return [Row(f"map view at {HZ} Hz on {COLUMNS}x{ROWS} ({name}, sonar and path)", share * 100, "% of a core",
                "<= 10 %", f"{cpu / frames * 1000:.1f} ms per frame; {len(view.sonar)} sonar points, "
                f"{len(view.path)} path points drawn", share <= 0.10)]
