"""The map view: a top-down braille map centred on the robot, drawn for rich.

`MapView` listens to a `LiveRobot` and keeps, in world coordinates (mm, y up):

* the path so far (a point whenever the robot has moved a little);
* the sonar returns, each placed at its transducer's pose from the model table, fresh ones bright,
  older ones dimmer, dropped after `SONAR_KEEP_S`;
* the latest laser scan, when a simulator's laser is on (the session's `LaserScanReceived`);
* optionally a map's walls and points, drawn dim underneath;
* a simulator's true pose (SIMSTAT): the robot is drawn there, and the true path beside the
  odometry path, which shows in its own colour once the two differ;
* the route a `drive --to` planned, while it is the latest.

World coordinates are the odometry's unless a map is given: then the first SIP's pose is taken to
be the start pose (`--start`, else the map's RobotHome or Dock), as a simulator starting the robot
there does. A simulator's true pose, once it comes, places the odometry instead (the path so far
is drawn again from there). `render(width, height)` fits whatever size it gets: one title line with the span, a
scale bar and the pose, then the map; the zoom is the span across the view's width.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from rich.text import Text

from arosctl.maps import Frame, MapFile, MapPose, Placed
from arosctl.protocol import session as s
from arosctl.protocol.laser_scan import LASER_MAX_MM
from arosctl.protocol.sip import Sip
from arosctl.ui.braille import Canvas

SONAR_FRESH_S = 2.0
SONAR_KEEP_S = 20.0
SONAR_MAX_POINTS = 4000
LASER_KEEP_S = 2.0
PATH_STEP_MM = 20.0
PATH_MAX_POINTS = 20000
DEFAULT_SPAN_M = 8.0
MIN_SPAN_M, MAX_SPAN_M = 1.0, 500.0
ZOOM_FACTOR = 1.5
BUCKET_MM = 1000.0  # map points filed by metre square, so a frame visits only the visible ones

# Layers, lowest first: a cell shows the colour of the highest layer among its dots.
# The odometry path is above the true path: while they agree only the odometry's colour shows.
WALL, ROUTE, TRUE_PATH, PATH, SONAR_OLD, SONAR, LASER, ROBOT = 1, 2, 3, 4, 5, 6, 7, 8
STYLES = {WALL: "bright_black", ROUTE: "blue", TRUE_PATH: "magenta", PATH: "green", SONAR_OLD: "yellow",
          SONAR: "bright_yellow", LASER: "bright_red", ROBOT: "bold bright_cyan"}
NICE_LENGTHS_M = (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200)


class MapView:
    def __init__(self, robot: Any = None, *, walls: MapFile | None = None, start: MapPose | None = None,
                 clock: Callable[[], float] = time.monotonic, span_m: float = DEFAULT_SPAN_M) -> None:
        self.robot = robot
        self.walls = walls
        self.frame = Frame((start or (walls.start if walls else None) or (0.0, 0.0, 0.0)) if walls else start)
        self.clock = clock
        self.span_m = span_m
        self.pose: Placed | None = None  # world x mm, y mm, heading rad
        self.path: list[tuple[float, float]] = []
        self.true_path: list[tuple[float, float]] = []
        self.true_placed = False  # the odometry is placed by a true pose
        self.sonar: deque[tuple[float, float, float]] = deque(maxlen=SONAR_MAX_POINTS)  # x, y, time
        self.scan: list[tuple[float, float]] = []
        self.scan_at = -1e9
        self.laser_mount: MapPose = (0.0, 0.0, 0.0)  # the laser on the robot (x forward, y left; mm, degrees)
        self._buckets = _bucket_points(walls.points) if walls else {}
        self._lock = threading.Lock()
        self._remove: Callable[[], None] | None = None
        if robot is not None:
            self._remove = robot.add_listener(self.on_event)
            if robot.latest_sip is not None:
                self.take_sip(robot.latest_sip)

    def close(self) -> None:
        if self._remove is not None:
            self._remove()
            self._remove = None

    @property
    def useful(self) -> bool:
        """Is there anything to see beyond the robot itself (a map, sonar, a laser)?"""
        return bool(self.walls) or bool(self.robot is not None and self.robot.model.sonar_num) or bool(self.scan)

    # ---- zoom --------------------------------------------------------------------------------

    def zoom(self, steps: int) -> None:
        """Positive steps zoom in (a smaller span), negative out."""
        self.set_span(self.span_m / ZOOM_FACTOR ** steps)

    def set_span(self, metres: float) -> None:
        self.span_m = max(MIN_SPAN_M, min(MAX_SPAN_M, metres))

    # ---- input -------------------------------------------------------------------------------

    def on_event(self, ev: Any) -> None:
        e = ev.event
        if isinstance(e, s.PacketReceived):
            if isinstance(e.decoded, Sip):
                self.take_sip(e.decoded)
        elif isinstance(e, s.LaserScanReceived):
            self.take_scan([r if r < LASER_MAX_MM else 0 for r in e.scan.ranges_mm], e.scan.start_deg,
                           e.scan.step_deg)

    def take_sip(self, sip: Sip) -> None:
        odo = self.robot.pose if self.robot is not None else None
        x, y = (odo.x_mm, odo.y_mm) if odo is not None else (float(sip.x_mm), float(sip.y_mm))
        th = odo.th_deg if odo is not None else sip.th_deg
        true = getattr(self.robot, "true_pose", None)
        now = self.clock()
        with self._lock:
            if true is not None and not self.true_placed:
                self.frame = Frame((true.x_mm, true.y_mm, true.th_deg))
                self.frame.anchor(x, y, th)
                self.true_placed, self.path = True, []
            self.pose = placed = self.frame.pose(x, y, th)
            _add_step(self.path, placed.x, placed.y)
            if true is not None:
                _add_step(self.true_path, true.x_mm, true.y_mm)
                placed = Placed(true.x_mm, true.y_mm, math.radians(true.th_deg))  # the robot, where it really is
                self.pose = placed
            model = self.robot.model if self.robot is not None else None
            if model is None:
                return
            for index, rng in sip.sonar:
                echo = model.sonar_echo(index, rng)
                if echo is not None:
                    self.sonar.append((*placed.to_world(*echo), now))

    def take_scan(self, ranges_mm: list[int], start_deg: float, step_deg: float) -> None:
        """A laser scan: reading k at `start_deg + k·step_deg` from the laser's mount, in mm (0 = none)."""
        with self._lock:
            if self.pose is None:
                return
            wth = self.pose.th
            mx, my, mth = self.laser_mount
            lx, ly = self.pose.to_world(mx, my)
            points = []
            for k, r in enumerate(ranges_mm):
                if r <= 0:
                    continue
                a = wth + math.radians(mth + start_deg + k * step_deg)
                points.append((lx + r * math.cos(a), ly + r * math.sin(a)))
            self.scan, self.scan_at = points, self.clock()

    # ---- drawing -----------------------------------------------------------------------------

    def render(self, width: int, height: int) -> Text:
        """The title line and as many map rows as fit in `height` lines of `width` columns."""
        columns = max(1, width - 1)  # never the terminal's last column: some terminals wrap there
        rows = height - 1
        mm_per_dot = self.span_m * 1000.0 / (2 * columns)
        now = self.clock()
        with self._lock:
            title = self._title(columns, mm_per_dot)
            if rows < 2 or columns < 8:
                return title
            canvas = Canvas(columns, rows)
            if self.pose is not None:
                self._draw(canvas, mm_per_dot, now)
        out = title
        for r in range(canvas.rows):
            out.append("\n")
            for text, layer in canvas.runs(r):
                out.append(text, style=STYLES.get(layer))
        return out

    def _title(self, columns: int, mm_per_dot: float) -> Text:
        span = f"{self.span_m:.3g} m across"
        length, cells = scale_bar(mm_per_dot * 2)
        bar = f"{_metres(length)} ├{'─' * max(0, cells - 2)}┤"
        parts = [f"map {span}", bar]
        if self.pose is not None:
            x, y, th = self.pose
            # The map's pose (odometry placed on the map, or a simulator's true pose, which is on
            # its map too), which the position view's odometry is not.
            parts.append(f"map pose ({x / 1000:.2f}, {y / 1000:.2f}) m {math.degrees(th):.0f}°")
        parts.append(f"{len(self.sonar)} returns")  # drawn, not a range
        if self.walls is not None:
            parts.append(self.walls.name.rsplit("/", 1)[-1])
        text = ""
        for p in parts:  # what does not fit is left off, most important first
            candidate = f"{text}  {p}" if text else p
            if len(candidate) > columns:
                break
            text = candidate
        out = Text()
        out.append(text or "map"[:columns], style="bold")
        return out

    def _draw(self, canvas: Canvas, mpd: float, now: float) -> None:
        assert self.pose is not None
        cx, cy, th = self.pose
        ox, oy = canvas.width / 2, canvas.height / 2
        half_w, half_h = ox * mpd, oy * mpd

        def to_dot(x: float, y: float) -> tuple[float, float]:
            return ox + (x - cx) / mpd, oy - (y - cy) / mpd

        if self.walls is not None:
            for x1, y1, x2, y2 in self.walls.lines:
                if max(x1, x2) < cx - half_w or min(x1, x2) > cx + half_w or \
                        max(y1, y2) < cy - half_h or min(y1, y2) > cy + half_h:
                    continue
                a, b = to_dot(x1, y1)
                c, d = to_dot(x2, y2)
                canvas.line(a, b, c, d, WALL)
            for bx in range(math.floor((cx - half_w) / BUCKET_MM), math.floor((cx + half_w) / BUCKET_MM) + 1):
                for by in range(math.floor((cy - half_h) / BUCKET_MM), math.floor((cy + half_h) / BUCKET_MM) + 1):
                    for x, y in self._buckets.get((bx, by), ()):
                        px, py = to_dot(x, y)
                        canvas.dot(math.floor(px), math.floor(py), WALL)
        for points, layer in ((self._route(), ROUTE), (self.true_path, TRUE_PATH), (self.path, PATH)):
            last: tuple[float, float] | None = None
            for x, y in points:
                p = to_dot(x, y)
                if last is not None:
                    canvas.line(last[0], last[1], p[0], p[1], layer)
                last = p
        while self.sonar and now - self.sonar[0][2] > SONAR_KEEP_S:
            self.sonar.popleft()
        for x, y, t in self.sonar:
            px, py = to_dot(x, y)
            canvas.dot(math.floor(px), math.floor(py), SONAR if now - t <= SONAR_FRESH_S else SONAR_OLD)
        if now - self.scan_at <= LASER_KEEP_S:
            for x, y in self.scan:
                px, py = to_dot(x, y)
                canvas.dot(math.floor(px), math.floor(py), LASER)
        self._draw_robot(canvas, to_dot, cx, cy, th)

    def _route(self) -> list[tuple[float, float]]:
        """The route of the latest `drive --to` on this robot, in the view's frame."""
        if self.robot is None:
            return []
        from arosctl.runtime.placement import last_route

        return [(p.x, p.y) for p in (self.frame.pose(x, y, 0.0) for x, y in last_route(self.robot))]

    def _draw_robot(self, canvas: Canvas, to_dot: Callable[[float, float], tuple[float, float]], cx: float,
                    cy: float, th: float) -> None:
        model = self.robot.model if self.robot is not None else None
        half_l = (model.length_mm if model else 450.0) / 2
        half_w = (model.width_mm if model else 380.0) / 2
        robot = Placed(cx, cy, th)

        def at(fx: float, fy: float) -> tuple[float, float]:
            return to_dot(*robot.to_world(fx, fy))

        corners = [at(half_l, half_w), at(-half_l, half_w), at(-half_l, -half_w), at(half_l, -half_w)]
        for (a, b), (p, q) in zip(corners, corners[1:] + corners[:1], strict=True):
            canvas.line(a, b, p, q, ROBOT)
        (x0, y0), (x1, y1) = at(0.0, 0.0), at(half_l * 1.6, 0.0)
        canvas.line(x0, y0, x1, y1, ROBOT)


def _add_step(path: list[tuple[float, float]], x: float, y: float) -> None:
    """Add the point once the robot has moved PATH_STEP_MM from the last; thin a path grown too long."""
    if not path or math.hypot(x - path[-1][0], y - path[-1][1]) >= PATH_STEP_MM:
        path.append((x, y))
        if len(path) > PATH_MAX_POINTS:
            path[:] = path[::2]


def scale_bar(mm_per_cell: float, target_cells: int = 8) -> tuple[float, int]:
    """A round length (m) whose bar is near `target_cells` cells long, and that length in cells."""
    best = NICE_LENGTHS_M[0]
    for length in NICE_LENGTHS_M:
        if length * 1000.0 / mm_per_cell <= target_cells * 1.5:
            best = length
    return best, max(2, round(best * 1000.0 / mm_per_cell))


def _metres(length: float) -> str:
    return f"{length:g} m" if length >= 1 else f"{length * 100:g} cm"


def _bucket_points(points: list[tuple[float, float]]) -> dict[tuple[int, int], list[tuple[float, float]]]:
    out: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for x, y in points:
        out.setdefault((math.floor(x / BUCKET_MM), math.floor(y / BUCKET_MM)), []).append((x, y))
    return out


def parse_span(text: str) -> float:
    """`5m`, `5`, `500mm`, `50cm` → metres; ValueError for anything else."""
    t = text.strip().lower()
    for suffix, scale in (("mm", 0.001), ("cm", 0.01), ("m", 1.0), ("", 1.0)):
        if t.endswith(suffix):
            number = t[: len(t) - len(suffix)] if suffix else t
            value = float(number) * scale
            if not math.isfinite(value) or value <= 0:
                raise ValueError(text)
            return value
    raise ValueError(text)  # pragma: no cover - the empty suffix always matches


def for_session(robot: Any, walls: MapFile | None = None, start: MapPose | None = None) -> MapView:
    """The map view for a session: the `walls` given, or those the in-process simulator uses.

    A `sim://` robot's map is the URL's `map=` (else the simulator's built-in room) and it starts at
    the URL's `start=` X,Y,TH (else the map's RobotHome or Dock), so the view shows the simulated
    world. (`start=outside` or `random` is placed by the simulator; the view then starts at home.)
    """
    from arosctl.maps import builtin_room, load_map
    from arosctl.protocol.laser_mounts import laser_mount

    if walls is None:
        from arosctl.runtime.placement import simulator_map

        walls = simulator_map(robot)  # the map the simulator named (SIM_MAP_CHANGED at OPEN)
    if walls is None:
        url = str(getattr(robot.link, "description", ""))
        if url.startswith("sim://"):
            from arosctl.sim.protocol_sim import parse_sim_url  # the URL the simulator itself was made from

            spec, _speed = parse_sim_url(url)
            walls = load_map(spec.map_file) if spec.map_file else builtin_room()
            if start is None and isinstance(spec.start, tuple):
                start = spec.start
    view = MapView(robot, walls=walls, start=start)
    mount = laser_mount(robot.model.subclass)
    if mount is not None:  # a scan's distances are from the scanner, not from the robot's centre
        view.laser_mount = (mount.x_mm, mount.y_mm, mount.th_deg)
    return view
