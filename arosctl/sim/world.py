"""The simulated world: a `.map` file (read by `arosctl.maps`), a built-in room, and geometry queries.

Maps hold tens of thousands of points, so every primitive is filed in a uniform grid and
queries (sonar cones, laser rays, the robot's footprint) only visit the cells they cross. A ray
walks the grid cell by cell (Amanatides & Woo) and stops at the first cell that holds a hit no
farther than the cell's far side. For rays a map point is a disc of `POINT_RADIUS_MM`: maps put
points on a 20 mm grid, and discs that wide leave no gap between diagonal neighbours.

Bodies (the other robots of one simulator) move, so they are not in the grid: `bodies` lists
them and every query also tests the few that are near.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from arosctl import maps

CELL_MM = 400.0
SONAR_HALF_CONE = math.radians(15.0)
POINT_RADIUS_MM = 15.0
RAY_CELL_MM = 200.0  # rays: finer than the sonar's cells, so a cell holds fewer of a wall's points


@dataclass(frozen=True, slots=True)
class Segment:
    x1: float
    y1: float
    x2: float
    y2: float


class Body(Protocol):
    """Something solid that moves: a robot's footprint, a disc at (x, y)."""

    x: float
    y: float
    radius: float


Cell = tuple[int, int]
RayCell = tuple[list[tuple[float, float, float, float]], list[tuple[float, float]]]


@dataclass
class World:
    segments: list[Segment] = field(default_factory=list)
    points: list[tuple[float, float]] = field(default_factory=list)
    home: tuple[float, float, float] | None = None  # where the map starts a robot (x mm, y mm, th deg)
    name: str = "built-in room"
    home_kind: str | None = None  # which cairn `home` is: "RobotHome" or "Dock"
    bodies: list[Body] = field(default_factory=list)
    _grid: dict[Cell, tuple[list[int], list[int]]] = field(default_factory=dict, repr=False)
    _ray_grid: dict[Cell, RayCell] | None = field(default=None, repr=False)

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
        self._ray_grid = None

    def _build_ray_index(self) -> dict[Cell, RayCell]:
        """Segments as (x1, y1, dx, dy) in every cell they cross, points in every cell their disc
        touches: a ray walking the grid then meets each primitive in the cells where it hits it."""
        grid: dict[Cell, RayCell] = {}
        for s in self.segments:
            item = (s.x1, s.y1, s.x2 - s.x1, s.y2 - s.y1)
            for cell in _cells_crossed(s):
                grid.setdefault(cell, ([], []))[0].append(item)
        r = POINT_RADIUS_MM
        for x, y in self.points:
            (i0, j0), (i1, j1) = _ray_cell(x - r, y - r), _ray_cell(x + r, y + r)
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    grid.setdefault((i, j), ([], []))[1].append((x, y))
        self._ray_grid = grid
        return grid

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

    def bodies_near(self, x: float, y: float, reach: float, me: object) -> list[Body]:
        """The other bodies whose centres are within `reach` of (x, y) (a robot refreshes this
        now and then, so its every step and ping need not visit every robot of the simulator)."""
        r2 = reach * reach
        return [b for b in self.bodies if b is not me and (b.x - x) ** 2 + (b.y - y) ** 2 <= r2]

    def body_in_way(self, x: float, y: float, nx: float, ny: float, radius: float, me: object,
                    bodies: Sequence[Body] | None = None) -> bool:
        """Would moving a disc from (x, y) to (nx, ny) bring it into another body? Moving apart
        from one it already overlaps is allowed, so robots placed too close can still escape."""
        for b in self.bodies if bodies is None else bodies:
            if b is me:
                continue
            reach = (b.radius + radius) ** 2
            d2 = (b.x - nx) ** 2 + (b.y - ny) ** 2
            if d2 < reach and d2 < (b.x - x) ** 2 + (b.y - y) ** 2:
                return True
        return False

    def rays(self, x: float, y: float, headings: Sequence[float], max_range: float,
             ignore: object = None) -> list[float | None]:
        """Single rays from (x, y): the distance to the first wall, map point or body along each
        heading (radians), or None when nothing is within `max_range`."""
        grid = self._ray_grid if self._ray_grid is not None else self._build_ray_index()
        near = [(b.x, b.y, b.radius) for b in self.bodies
                if b is not ignore and math.hypot(b.x - x, b.y - y) - b.radius < max_range]
        out: list[float | None] = []
        for heading in headings:
            c, s = math.cos(heading), math.sin(heading)
            best = _ray_static(grid, x, y, c, s, max_range)
            for bx, by, br in near:
                wx, wy = bx - x, by - y
                along = wx * c + wy * s
                across = wx * s - wy * c
                if along > 0 and abs(across) < br:
                    t = max(0.0, along - math.sqrt(br * br - across * across))
                    if t < best:
                        best = t
            out.append(best if best <= max_range else None)
        return out

    def sonar_range(self, x: float, y: float, heading: float, max_range: float,
                    half_cone: float = SONAR_HALF_CONE, ignore: object = None,
                    bodies: Sequence[Body] | None = None) -> float | None:
        """Distance to the nearest wall, point or body inside the cone, or None if nothing within range."""
        best = max_range
        found = False
        for b in self.bodies if bodies is None else bodies:
            if b is ignore:
                continue
            bx, by = b.x - x, b.y - y
            centre = math.hypot(bx, by)
            if centre - b.radius > best or centre <= b.radius:
                continue
            off = abs((math.atan2(by, bx) - heading + math.pi) % (2 * math.pi) - math.pi)
            if off <= half_cone + math.asin(b.radius / centre):
                best, found = centre - b.radius, True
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


def _ray_cell(x: float, y: float) -> Cell:
    return (math.floor(x / RAY_CELL_MM), math.floor(y / RAY_CELL_MM))


def _grid_steps(g: float, d: float) -> tuple[int, float, float]:
    """One axis of a walk through the ray grid from grid coordinate `g`, the direction's component
    along that axis being `d`: (the cell step, the distance to the first cell border, the distance
    from one border to the next); (0, inf, inf) when the walk runs parallel to the axis's borders."""
    i = math.floor(g)
    if d > 1e-12:
        return 1, (i + 1 - g) * RAY_CELL_MM / d, RAY_CELL_MM / d
    if d < -1e-12:
        return -1, (g - i) * RAY_CELL_MM / -d, RAY_CELL_MM / -d
    return 0, math.inf, math.inf


def _ray_static(grid: dict[Cell, RayCell], x: float, y: float, c: float, s: float, max_range: float) -> float:
    """Distance along the unit direction (c, s) to the nearest filed primitive; > max_range if none.

    The grid walk visits cells in the order the ray crosses them; a hit found in a cell is final
    once it is no farther than that cell's far side (nothing in a later cell can be nearer)."""
    gx, gy = x / RAY_CELL_MM, y / RAY_CELL_MM
    ix, iy = math.floor(gx), math.floor(gy)
    step_x, t_x, d_x = _grid_steps(gx, c)
    step_y, t_y, d_y = _grid_steps(gy, s)
    r, r2 = POINT_RADIUS_MM, POINT_RADIUS_MM * POINT_RADIUS_MM
    best = math.inf
    get = grid.get
    while True:
        t_exit = t_x if t_x < t_y else t_y
        entry = get((ix, iy))
        if entry is not None:
            for x1, y1, dx, dy in entry[0]:
                den = c * dy - s * dx
                if -1e-12 < den < 1e-12:
                    continue  # the ray runs along the wall's line: it grazes it, as a real beam does
                wx, wy = x1 - x, y1 - y
                t = (wx * dy - wy * dx) / den
                if 0.0 <= t < best:
                    u = (wx * s - wy * c) / den
                    if 0.0 <= u <= 1.0:
                        best = t
            for px, py in entry[1]:
                wx, wy = px - x, py - y
                along = wx * c + wy * s
                if along + r < 0.0 or along - r >= best:
                    continue
                across = wx * s - wy * c
                if -r < across < r:
                    t = along - math.sqrt(r2 - across * across)
                    if t < best:
                        best = t if t > 0.0 else 0.0
        if best <= t_exit or t_exit > max_range:
            return best
        if t_x < t_y:
            ix += step_x
            t_x += d_x
        else:
            iy += step_y
            t_y += d_y


def _cells_crossed(s: Segment) -> set[Cell]:
    """Every cell the segment passes through (a grid walk from one end to the other), also for
    copies shifted half a millimetre to each side, so a wall lying on a cell border is filed on
    both sides of it."""
    dx, dy = s.x2 - s.x1, s.y2 - s.y1
    length = math.hypot(dx, dy)
    if length == 0:
        return {_ray_cell(s.x1, s.y1)}
    c, sn = dx / length, dy / length
    cells: set[Cell] = set()
    for off in (0.0, 0.5, -0.5):
        x0, y0 = s.x1 - sn * off, s.y1 + c * off
        gx, gy = x0 / RAY_CELL_MM, y0 / RAY_CELL_MM
        ix, iy = math.floor(gx), math.floor(gy)
        end = _ray_cell(x0 + dx, y0 + dy)
        step_x, t_x, d_x = _grid_steps(gx, c)
        step_y, t_y, d_y = _grid_steps(gy, sn)
        cells.add((ix, iy))
        while (ix, iy) != end and min(t_x, t_y) <= length:
            if t_x < t_y:
                ix += step_x
                t_x += d_x
            else:
                iy += step_y
                t_y += d_y
            cells.add((ix, iy))
        cells.add(end)
    return cells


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
    segments = [Segment(*ln) for ln in m.lines]
    for corners in m.boxes:  # Sim.BoxObstacle: solid, so its four sides are walls
        segments += [Segment(*a, *b) for a, b in zip(corners, corners[1:] + corners[:1], strict=True)]
    kind = "RobotHome" if m.home is not None else "Dock" if m.dock is not None else None
    return World(segments, m.points, m.start, m.name, home_kind=kind)  # RobotHome, else Dock
