"""The simulated world: a `.map` file (read by `arosctl.maps`), a built-in room, and geometry queries.

Maps hold tens of thousands of points, so every primitive is filed in a uniform grid and
queries (sonar cones, the robot's footprint) only visit the cells they cross.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from arosctl import maps

CELL_MM = 400.0
SONAR_HALF_CONE = math.radians(15.0)


@dataclass(frozen=True, slots=True)
class Segment:
    x1: float
    y1: float
    x2: float
    y2: float


@dataclass
class World:
    segments: list[Segment] = field(default_factory=list)
    points: list[tuple[float, float]] = field(default_factory=list)
    home: tuple[float, float, float] | None = None  # x mm, y mm, th deg
    name: str = "built-in room"
    _grid: dict[tuple[int, int], tuple[list[int], list[int]]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self.build_index()

    # ---- index ---------------------------------------------------------------------------------

    def build_index(self) -> None:
        grid: dict[tuple[int, int], tuple[list[int], list[int]]] = {}
        for i, seg in enumerate(self.segments):
            for cell in _cells_of_segment(seg):
                grid.setdefault(cell, ([], []))[0].append(i)
        for j, (x, y) in enumerate(self.points):
            grid.setdefault(_cell(x, y), ([], []))[1].append(j)
        self._grid = grid

    def _items_near(self, cells: Iterable[tuple[int, int]]) -> tuple[set[int], set[int]]:
        segs: set[int] = set()
        pts: set[int] = set()
        for c in cells:
            entry = self._grid.get(c)
            if entry:
                segs.update(entry[0])
                pts.update(entry[1])
        return segs, pts

    # ---- queries -------------------------------------------------------------------------------

    def collides(self, x: float, y: float, radius: float) -> bool:
        """Does a disc of `radius` at (x, y) touch a wall segment or a map point?"""
        r2 = radius * radius
        c0, c1 = _cell(x - radius, y - radius), _cell(x + radius, y + radius)
        cells = ((i, j) for i in range(c0[0], c1[0] + 1) for j in range(c0[1], c1[1] + 1))
        segs, pts = self._items_near(cells)
        for i in segs:
            s = self.segments[i]
            if _dist2_point_segment(x, y, s) <= r2:
                return True
        return any((px - x) ** 2 + (py - y) ** 2 <= r2 for px, py in (self.points[j] for j in pts))

    def sonar_range(self, x: float, y: float, heading: float, max_range: float,
                    half_cone: float = SONAR_HALF_CONE) -> float | None:
        """Distance to the nearest wall or point inside the cone, or None if nothing within range."""
        best = max_range
        found = False
        for cell_dist, cell in self._cone_cells(x, y, heading, max_range, half_cone):
            if cell_dist > best:
                break
            entry = self._grid.get(cell)
            if not entry:
                continue
            for i in entry[0]:
                d = _segment_in_cone(self.segments[i], x, y, heading, half_cone)
                if d is not None and d <= best:
                    best, found = d, True
            cos_h, sin_h = math.cos(heading), math.sin(heading)
            tan_half = math.tan(half_cone)
            for j in entry[1]:
                px, py = self.points[j]
                dx, dy = px - x, py - y
                along = dx * cos_h + dy * sin_h
                if along <= 0:
                    continue
                across = -dx * sin_h + dy * cos_h
                if abs(across) <= along * tan_half:
                    d = math.hypot(dx, dy)
                    if d <= best:
                        best, found = d, True
        return best if found else None

    def _cone_cells(self, x: float, y: float, heading: float, max_range: float,
                    half_cone: float) -> Iterator[tuple[float, tuple[int, int]]]:
        """Grid cells a cone crosses, nearest first (with each cell's distance lower bound)."""
        n_rays = max(3, math.ceil(2 * half_cone * max_range / (CELL_MM * 0.7)) + 1)
        cells: dict[tuple[int, int], float] = {}
        step = CELL_MM * 0.5
        for k in range(n_rays):
            a = heading - half_cone + 2 * half_cone * k / (n_rays - 1)
            ca, sa = math.cos(a), math.sin(a)
            dist = 0.0
            while dist <= max_range + step:
                c = _cell(x + ca * dist, y + sa * dist)
                if c not in cells:
                    cells[c] = max(0.0, dist - CELL_MM * 1.5)
                dist += step
        yield from sorted(((d, c) for c, d in cells.items()), key=lambda item: item[0])

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        xs = [s.x1 for s in self.segments] + [s.x2 for s in self.segments] + [p[0] for p in self.points]
        ys = [s.y1 for s in self.segments] + [s.y2 for s in self.segments] + [p[1] for p in self.points]
        if not xs:
            return (0.0, 0.0, 0.0, 0.0)
        return (min(xs), min(ys), max(xs), max(ys))


def _cell(x: float, y: float) -> tuple[int, int]:
    return (math.floor(x / CELL_MM), math.floor(y / CELL_MM))


def _cells_of_segment(s: Segment) -> set[tuple[int, int]]:
    length = math.hypot(s.x2 - s.x1, s.y2 - s.y1)
    n = max(1, int(length / (CELL_MM * 0.5)) + 1)
    cells = set()
    for k in range(n + 1):
        t = k / n
        cells.add(_cell(s.x1 + (s.x2 - s.x1) * t, s.y1 + (s.y2 - s.y1) * t))
    return cells


def _dist2_point_segment(x: float, y: float, s: Segment) -> float:
    dx, dy = s.x2 - s.x1, s.y2 - s.y1
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((x - s.x1) * dx + (y - s.y1) * dy) / L2))
    cx, cy = s.x1 + t * dx, s.y1 + t * dy
    return (x - cx) ** 2 + (y - cy) ** 2


def _segment_in_cone(s: Segment, x: float, y: float, heading: float, half: float) -> float | None:
    """Nearest distance from the cone's apex to the part of segment `s` inside the cone."""
    c, sn = math.cos(-heading), math.sin(-heading)
    ax, ay = (s.x1 - x) * c - (s.y1 - y) * sn, (s.x1 - x) * sn + (s.y1 - y) * c
    bx, by = (s.x2 - x) * c - (s.y2 - y) * sn, (s.x2 - x) * sn + (s.y2 - y) * c
    tan_half = math.tan(half)
    # Clip the segment (parameter t in [0, 1]) to the cone, two half-planes:
    # py − px·tan ≤ 0 and −py − px·tan ≤ 0 (together they imply px ≥ 0).
    lo, hi = 0.0, 1.0
    dx, dy = bx - ax, by - ay
    for sign in (1.0, -1.0):
        f0 = sign * ay - ax * tan_half
        df = sign * dy - dx * tan_half
        if abs(df) < 1e-12:
            if f0 > 0:
                return None
            continue
        t = -f0 / df
        if df > 0:
            hi = min(hi, t)
        else:
            lo = max(lo, t)
        if lo > hi:
            return None
    # Distance along a segment is convex: the nearest point of the clipped part is the clamped foot.
    L2 = dx * dx + dy * dy
    t = lo if L2 == 0 else max(lo, min(hi, -(ax * dx + ay * dy) / L2))
    return math.hypot(ax + dx * t, ay + dy * t)


def builtin_world() -> World:
    """A 10 m × 10 m room around the origin with two boxes, so no map file is needed."""
    return _world(maps.builtin_room())


def load_map(path: str | Path) -> World:
    """Read a `.map` file; raises `BadFile` naming the line on malformed content."""
    return _world(maps.load_map(path))


def parse_map(lines: list[str], name: str = "<map>") -> World:
    return _world(maps.parse_map(lines, name))


def _world(m: maps.MapFile) -> World:
    return World([Segment(*ln) for ln in m.lines], m.points, m.home, m.name)
