"""The simulated world: a `.map` file (read by `arosctl.maps`), a built-in room, and geometry queries.

Maps hold tens of thousands of points, so every primitive is filed in a uniform grid and
queries (sonar cones, laser rays, the robot's footprint) only visit the cells they cross. A ray
walks the grid cell by cell (Amanatides & Woo) and stops at the first cell that holds a hit no
farther than the cell's far side. For rays a map point is a disc of `POINT_RADIUS_MM`: maps put
points on a 20 mm grid, and discs that wide leave no gap between diagonal neighbours.

The index is built when the world is made (a map's load), so no query waits for it, and its cost
follows the number of lines, not their length: a wall longer than `LONG_MM` is not filed in cells
but kept on a short list every query also tests, and a map whose index would pass
`MAX_FILED` cells, or that has more than `MAX_LONG` such walls, is refused (`BadFile`, naming the
line). A build that takes over a second says so through `progress`.

Bodies (the other robots of one simulator) move, so they are not in the grid: `bodies` lists
them and every query also tests the few that are near.
"""

from __future__ import annotations

import math
import time
from array import array
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from itertools import accumulate, compress, count, repeat
from operator import add, and_, gt, le, lt, mul, not_, sub
from pathlib import Path
from typing import Protocol

from arosctl import maps
from arosctl.errors import BadFile

CELL_MM = 400.0
SONAR_HALF_CONE = math.radians(15.0)
POINT_RADIUS_MM = 15.0
RAY_CELL_MM = 200.0  # rays: finer than the sonar's cells, so a cell holds fewer of a wall's points
LONG_MM = 100_000.0  # a wall longer than this is tested by every query instead of being filed in cells
MAX_LONG = 200  # walls that long a map may have
MAX_FILED = 6_000_000  # cell entries (both grids) a map's walls may take: some 200 MB at most
BIG_MAP = 200_000  # primitives above which the grids' cells grow with the map's density
BIG_MAP_PER_CELL = 16  # primitives per ray cell a big map's cells are sized for
BOX_CELLS = 2  # a segment whose box is at most this many cells across is filed in all of its box
PROGRESS_AFTER_S = 1.0  # an index build taking longer says what it is doing
INDEX_PIECE = 1 << 17  # lines indexed between two looks at the clock
DENSE_CELLS = 1 << 16  # cells a grid may list whole beyond a quarter of its walls' number


Segment = maps.Line


class Body(Protocol):
    """Something solid that moves: a robot's footprint, a disc at (x, y)."""

    x: float
    y: float
    radius: float


Cell = tuple[int, int]
RayCell = tuple[list[int], list[tuple[float, float]]]  # segments (indices), points


@dataclass
class World:
    segments: Sequence[Segment] = field(default_factory=list)
    points: list[tuple[float, float]] = field(default_factory=list)
    home: tuple[float, float, float] | None = None  # where the map starts a robot (x mm, y mm, th deg)
    name: str = "built-in room"
    home_kind: str | None = None  # which cairn `home` is: "RobotHome" or "Dock"
    bodies: list[Body] = field(default_factory=list)
    progress: Callable[[str], None] | None = field(default=None, repr=False, compare=False)
    line_numbers: Sequence[int] | None = field(default=None, repr=False, compare=False)  # a map's, for errors
    _grid: dict[Cell, RayCell] = field(default_factory=dict, repr=False)  # sonar's, collisions'; a big map's rays' too
    _ray_grid: dict[Cell, RayCell] = field(default_factory=dict, repr=False)
    _long: list[int] = field(default_factory=list, repr=False)  # walls longer than LONG_MM (indices)
    _coords: array[float] = field(default_factory=lambda: array("d"), repr=False)  # segments, flat

    def __post_init__(self) -> None:
        self.build_index()

    # ---- index ---------------------------------------------------------------------------------

    def build_index(self) -> None:
        """Both grids (sonar and collisions; rays), from scratch: segments in every cell they
        cross (rays: as (x1, y1, dx, dy)), points in their cell (rays: every cell their disc
        touches), walls longer than `LONG_MM` on the list every query tests. A big map gets cells
        big enough that they hold several primitives each, so the index stays small."""
        started = time.monotonic()
        said = False
        self.cell_mm, self.ray_cell_mm = _cell_sizes(self.segments, self.points)
        size, ray_size = self.cell_mm, self.ray_cell_mm
        shared = size == ray_size  # a big map's one grid serves sonar, collisions and rays alike
        self._coords = coords = _flat_coords(self.segments)
        spans = _spans(coords)
        self._check_budget(spans, size, ray_size)
        self._long = self._long_walls(coords, spans)
        del spans
        skip = set(self._long)
        segments = self.segments

        def tick(where: str) -> None:
            nonlocal said
            said = self._say_progress(started, said, where)

        ray_grid = _grid(coords, ray_size, 0.5, skip, lambda k: _cells_crossed(segments[k], ray_size), tick)
        grid = ray_grid if shared else _grid(coords, size, 0.0, skip,
                                             lambda k: _cells_of_segment(segments[k], size), tick)
        r = POINT_RADIUS_MM
        for x, y in self.points:
            if not shared:
                grid.setdefault(_cell(x, y, size), ([], []))[1].append((x, y))
            (i0, j0), (i1, j1) = _cell(x - r, y - r, ray_size), _cell(x + r, y + r, ray_size)
            for ci in range(i0, i1 + 1):
                for cj in range(j0, j1 + 1):
                    ray_grid.setdefault((ci, cj), ([], []))[1].append((x, y))
        self._grid, self._ray_grid = grid, ray_grid
        if said:
            self._say(f"sim: {self.name}: indexed in {time.monotonic() - started:.1f} s")

    def _check_budget(self, spans: array[float], size: float, ray_size: float) -> None:
        """Refuse, before filing anything, walls that would take more than `MAX_FILED` cells: their
        lengths tell (about 3 ray cells and 1 sonar cell per cell length, the half-millimetre copies
        counted); walls long enough to be kept off the grid cost nothing. The whole map's sum is
        taken first, by builtins; only a map near its budget is walked wall by wall, to name one."""
        per_mm = 3.0 / ray_size + (0.0 if size == ray_size else 1.0 / size)
        filed = map(le, spans, repeat(2 * LONG_MM))
        if sum(compress(spans, filed)) * per_mm + 4.0 * sum(map(le, spans, repeat(2 * LONG_MM))) < MAX_FILED * 0.999:
            return
        total = accumulate(span * per_mm + 4.0 if span <= 2 * LONG_MM else 0.0 for span in spans)
        for i, cells in enumerate(total):
            if cells > MAX_FILED:
                raise self._refused(i, f"its walls would fill more than {MAX_FILED:,} cells of the simulator's index "
                                    f"(walls over {LONG_MM / 1000:g} m long excepted)")

    def _long_walls(self, coords: array[float], spans: array[float]) -> list[int]:
        """The walls longer than `LONG_MM` (indices, in order); refused past `MAX_LONG` of them."""
        out: list[int] = []
        for i in compress(count(), map(gt, spans, repeat(LONG_MM))):  # |dx| + |dy| bounds the length
            if math.hypot(*_delta(coords, i)) > LONG_MM:
                out.append(i)
                if len(out) > MAX_LONG:
                    raise self._refused(i, f"more than {MAX_LONG} walls longer than {LONG_MM / 1000:g} m")
        return out

    def _say_progress(self, started: float, said: bool, where: str) -> bool:
        if not said and time.monotonic() - started > PROGRESS_AFTER_S:
            self._say(f"sim: {self.name}: indexing {len(self.segments):,} lines and {len(self.points):,} points "
                      f"for sonar and laser ({where} done)…")
            return True
        return said

    def _say(self, message: str) -> None:
        if self.progress is not None:
            self.progress(message)

    def _refused(self, i: int, why: str) -> BadFile:
        where = f"line {self.line_numbers[i]}" if self.line_numbers is not None and i < len(self.line_numbers) \
            else f"wall {i + 1}"
        return BadFile(f"{self.name}: {where}: refused: {why}",
                       "is a coordinate mistyped? walls of a building are metres long, not kilometres")

    # ---- queries -------------------------------------------------------------------------------

    def collides(self, x: float, y: float, radius: float) -> bool:
        """Does a disc of `radius` at (x, y) touch a wall segment or a map point?"""
        r2 = radius * radius
        size = self.cell_mm
        (i0, j0), (i1, j1) = _cell(x - radius, y - radius, size), _cell(x + radius, y + radius, size)
        get, segments = self._grid.get, self.segments
        seen: set[int] = set()
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                entry = get((i, j))
                if entry is None:
                    continue
                for k in entry[0]:
                    if k not in seen:
                        seen.add(k)
                        if _dist2_point_segment(x, y, segments[k]) <= r2:
                            return True
                for px, py in entry[1]:
                    if (px - x) * (px - x) + (py - y) * (py - y) <= r2:
                        return True
        return any(_dist2_point_segment(x, y, segments[k]) <= r2 for k in self._long)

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
        grid = self._ray_grid
        long = self._long
        near = [(b.x, b.y, b.radius) for b in self.bodies
                if b is not ignore and math.hypot(b.x - x, b.y - y) - b.radius < max_range]
        out: list[float | None] = []
        for heading in headings:
            c, s = math.cos(heading), math.sin(heading)
            best = _ray_static(grid, self._coords, x, y, c, s, max_range, self.ray_cell_mm)
            if long:
                best = _ray_segments(long, self._coords, x, y, c, s, best)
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
        for i in self._long:
            d = _segment_in_cone(self.segments[i], x, y, heading, half_cone)
            if d is not None and d <= best:
                best, found = d, True
        grid = self._grid
        cos_h, sin_h = math.cos(heading), math.sin(heading)
        tan_half = math.tan(half_cone)
        size, segments = self.cell_mm, self.segments
        tested: set[int] = set()  # a wall crosses many cells: its distance is computed once
        for cell_dist, cell in _cone_cells(x, y, heading, max_range, half_cone, size):
            if cell_dist > best:
                break
            entry = grid.get(cell)
            if not entry:
                continue
            # The cell's own nearest point: a cell wholly beyond the nearest echo so far is skipped.
            left, bottom = cell[0] * size, cell[1] * size
            gap_x = left - x if x < left else (x - left - size if x > left + size else 0.0)
            gap_y = bottom - y if y < bottom else (y - bottom - size if y > bottom + size else 0.0)
            if gap_x * gap_x + gap_y * gap_y > best * best:
                continue
            for i in entry[0]:
                if i in tested:
                    continue
                tested.add(i)
                d = _segment_in_cone(segments[i], x, y, heading, half_cone)
                if d is not None and d <= best:
                    best, found = d, True
            for px, py in entry[1]:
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

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        c = self._coords  # the walls' ends, flat: columns 0 and 2 are x, 1 and 3 y
        xs = [p[0] for p in self.points] + [f(c[k::4]) for k in (0, 2) for f in (min, max) if c]
        ys = [p[1] for p in self.points] + [f(c[k::4]) for k in (1, 3) for f in (min, max) if c]
        if not xs:
            return (0.0, 0.0, 0.0, 0.0)
        return (min(xs), min(ys), max(xs), max(ys))


def _cone_cells(x: float, y: float, heading: float, max_range: float, half_cone: float,
                size: float = CELL_MM) -> Iterator[tuple[float, Cell]]:
    """Grid cells a cone crosses, nearest first, each with a lower bound of its distance: the cone
    is sampled along rays spread so that their ends are at most 0.7 cell apart, every half cell
    outwards; a caller stops taking cells once the bound passes its nearest hit, so a ping that
    finds a wall near looks at no cell beyond it."""
    n_rays = max(3, math.ceil(2 * half_cone * max_range / (size * 0.7)) + 1)
    step = size * 0.5
    inv = 1.0 / size
    first = heading - half_cone
    spread = 2 * half_cone / (n_rays - 1)
    dirs = [(math.cos(first + spread * k) * inv, math.sin(first + spread * k) * inv) for k in range(n_rays)]
    gx, gy = x * inv, y * inv
    seen: set[Cell] = set()
    floor = math.floor
    dist = 0.0
    limit = max_range + step
    while dist <= limit:
        bound = dist - size * 1.5
        if bound < 0.0:
            bound = 0.0
        for ca, sa in dirs:
            c = (floor(gx + ca * dist), floor(gy + sa * dist))
            if c not in seen:
                seen.add(c)
                yield bound, c
        dist += step


def _ray_segments(indices: Iterable[int], coords: Sequence[float], x: float, y: float, c: float, s: float,
                  best: float) -> float:
    """`best`, or the distance along the unit direction (c, s) from (x, y) to the nearest of the
    segments `indices` (into the flat `coords`) if that is nearer."""
    for k in indices:
        k *= 4
        x1, y1 = coords[k], coords[k + 1]
        dx, dy = coords[k + 2] - x1, coords[k + 3] - y1
        den = c * dy - s * dx
        if -1e-12 < den < 1e-12:
            continue  # the ray runs along the wall's line: it grazes it, as a real beam does
        wx, wy = x1 - x, y1 - y
        t = (wx * dy - wy * dx) / den
        if 0.0 <= t < best:
            u = (wx * s - wy * c) / den
            if 0.0 <= u <= 1.0:
                best = t
    return best


def _flat_coords(segments: Sequence[Segment]) -> array[float]:
    """The segments' numbers in one flat array (a `LineTable`'s own)."""
    if isinstance(segments, maps.LineTable):
        return segments.coords
    return array("d", (v for seg in segments for v in seg))


def _delta(coords: Sequence[float], i: int) -> tuple[float, float]:
    return coords[4 * i + 2] - coords[4 * i], coords[4 * i + 3] - coords[4 * i + 1]


def _boxes(coords: array[float], size: float, margin: float) -> tuple[list[int], list[int], list[int], list[int]]:
    """Each segment's box in cells of `size`, widened by `margin` mm: four lists (first and last
    column, first and last row), computed a whole map at a time by builtins, not line by line."""
    inv = 1.0 / size
    out = []
    for a, b in ((coords[0::4], coords[2::4]), (coords[1::4], coords[3::4])):
        lo = map(mul, map(sub, map(min, a, b), repeat(margin)), repeat(inv))
        hi = map(mul, map(add, map(max, a, b), repeat(margin)), repeat(inv))
        out += [list(map(math.floor, lo)), list(map(math.floor, hi))]
    return out[0], out[1], out[2], out[3]


def _spans(coords: array[float]) -> array[float]:
    """Each segment's |dx| + |dy| (mm), computed by builtins over the whole map."""
    return array("d", map(add, map(abs, map(sub, coords[2::4], coords[0::4])),
                          map(abs, map(sub, coords[3::4], coords[1::4]))))


def _grid(coords: array[float], size: float, margin: float, skip: set[int],
          crossed: Callable[[int], Iterable[Cell]], tick: Callable[[str], None]) -> dict[Cell, RayCell]:
    """A grid of `size` cells holding the segments of the flat `coords` (those in `skip` left out).

    A segment whose box (widened by `margin` mm) is under `BOX_CELLS` cells each way, as nearly
    all of a big map's are, is filed in every cell of its box; the others in the cells `crossed`
    gives. The boxes are computed a piece of the map at a time by builtins, and each cell is first
    named by one integer (its column times the grid's row count, plus its row), so the loop that
    files a million segments makes no tuple; the cells get their (column, row) names at the end."""
    n = len(coords) // 4
    if not n:
        return {}
    inv, floor = 1.0 / size, math.floor
    # The least column and row of any box, and the rows' count: every box's cells have numbers >= 0.
    col0 = floor((min(min(coords[0::4]), min(coords[2::4])) - margin) * inv)
    row0 = floor((min(min(coords[1::4]), min(coords[3::4])) - margin) * inv)
    rows = floor((max(max(coords[1::4]), max(coords[3::4])) + margin) * inv) - row0 + 1
    columns = floor((max(max(coords[0::4]), max(coords[2::4])) + margin) * inv) - col0 + 1
    # A table of every cell when there are not too many (a list is indexed twice as fast as a
    # dict); a far-flung wall's map, whose cells are mostly empty, keeps only those it fills.
    numbered: list[list[int]] | defaultdict[int, list[int]] = \
        [[] for _ in range(columns * rows)] if columns * rows <= n // 4 + DENSE_CELLS else defaultdict(list)
    walked: list[int] = []
    for first in range(0, n, INDEX_PIECE):
        tick(f"{first:,} of {n:,} lines")
        i0, i1, j0, j1 = _boxes(coords[4 * first:4 * (first + INDEX_PIECE)], size, margin)
        wide, high = list(map(sub, i1, i0)), list(map(sub, j1, j0))
        small = list(map(and_, map(lt, wide, repeat(BOX_CELLS)), map(lt, high, repeat(BOX_CELLS))))
        for k in skip:
            if first <= k < first + len(small):
                small[k - first] = False
        every = all(small)  # as in a big map of short walls: no segment to leave out or walk
        if not every:
            walked += (k for k in compress(count(first), map(not_, small)) if k not in skip)
        corner = list(map(add, map(mul, i0, repeat(rows)), map(sub, j0, repeat(col0 * rows + row0))))
        del i0, i1, j0, j1
        ids = list(range(first, first + len(corner)))  # one int per segment, however many cells hold it
        if every:
            _file_numbered(numbered, ids, corner)
        else:
            _file_numbered(numbered, compress(ids, small), compress(corner, small))
        # The box's other cells (it is at most 2 x 2): the next column, the next row, both.
        right, up = (wide, high) if every else (list(map(and_, small, wide)), list(map(and_, small, high)))
        _file_numbered(numbered, compress(ids, right), map(add, compress(corner, right), repeat(rows)))
        _file_numbered(numbered, compress(ids, up), map(add, compress(corner, up), repeat(1)))
        both = list(map(and_, right, up))
        _file_numbered(numbered, compress(ids, both), map(add, compress(corner, both), repeat(rows + 1)))
    grid: dict[Cell, RayCell] = {}
    for number, segments in enumerate(numbered) if isinstance(numbered, list) else numbered.items():
        if segments:
            column, row = divmod(number, rows)
            grid[(column + col0, row + row0)] = (segments, [])
    del numbered
    for k in walked:
        for cell in crossed(k):
            entry = grid.get(cell)
            if entry is None:
                grid[cell] = ([k], [])
            else:
                entry[0].append(k)
    return grid


def _file_numbered(numbered: list[list[int]] | defaultdict[int, list[int]], segments: Iterable[int],
                   cells: Iterable[int]) -> None:
    """Each segment in its cell, cells named by one integer."""
    for k, cell in zip(segments, cells, strict=True):
        numbered[cell].append(k)


BIG_AREA_CELLS = 1 << 19  # ray cells a map's spread may take before its grids' cells grow with it
BIG_AREA_MIN = 20_000  # primitives below which a grid stays small however far the map spreads


def _spread_area(segments: Sequence[Segment], points: Sequence[tuple[float, float]]) -> float:
    """The area (mm²) most of a map's primitives cover (a few far-off strays, a mistyped
    coordinate, do not count): from a sample, so a million walls cost no more than twenty thousand."""
    n = len(segments) + len(points)
    every = max(1, n // 20_000)
    xs = sorted([s.x1 for s in segments[::every]] + [p[0] for p in points[::every]])
    ys = sorted([s.y1 for s in segments[::every]] + [p[1] for p in points[::every]])
    if not xs:
        return 1.0
    lo, hi = len(xs) // 100, len(xs) - 1 - len(xs) // 100
    return max(1.0, (xs[hi] - xs[lo]) * (ys[hi] - ys[lo]))


def is_big(segments: Sequence[Segment], points: Sequence[tuple[float, float]]) -> bool:
    """A map whose grids get cells sized to its density, and its walls one array: over `BIG_MAP`
    primitives, or over `BIG_AREA_MIN` spread so wide that small cells would be too many (memory
    follows the cells a wall is filed in, and a wide map files each in cells of both grids)."""
    n = len(segments) + len(points)
    if n > BIG_MAP:
        return True
    return n > BIG_AREA_MIN and _spread_area(segments, points) / (RAY_CELL_MM * RAY_CELL_MM) > BIG_AREA_CELLS


def _cell_sizes(segments: Sequence[Segment], points: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """The sonar grid's and the ray grid's cell sizes: `CELL_MM` and `RAY_CELL_MM`, unless the map
    is big (`is_big`): then one grid serves both, its cells holding about `BIG_MAP_PER_CELL`
    primitives each over the area most of them cover."""
    if not is_big(segments, points):
        return CELL_MM, RAY_CELL_MM
    n = len(segments) + len(points)
    ray = max(CELL_MM, math.sqrt(_spread_area(segments, points) * BIG_MAP_PER_CELL / n))
    return ray, ray


def _cell(x: float, y: float, size: float = CELL_MM) -> Cell:
    return (math.floor(x / size), math.floor(y / size))


def _grid_steps(g: float, d: float, size: float) -> tuple[int, float, float]:
    """One axis of a walk through a grid of `size` cells from grid coordinate `g`, the direction's
    component along that axis being `d`: (the cell step, the distance to the first cell border, the
    distance from one border to the next); (0, inf, inf) when the walk runs parallel to the axis's
    borders."""
    i = math.floor(g)
    if d > 1e-12:
        return 1, (i + 1 - g) * size / d, size / d
    if d < -1e-12:
        return -1, (g - i) * size / -d, size / -d
    return 0, math.inf, math.inf


def _ray_static(grid: dict[Cell, RayCell], coords: Sequence[float], x: float, y: float, c: float, s: float,
                max_range: float, size: float = RAY_CELL_MM) -> float:
    """Distance along the unit direction (c, s) to the nearest filed primitive; > max_range if none.

    The grid walk visits cells in the order the ray crosses them; a hit found in a cell is final
    once it is no farther than that cell's far side (nothing in a later cell can be nearer)."""
    gx, gy = x / size, y / size
    ix, iy = math.floor(gx), math.floor(gy)
    step_x, t_x, d_x = _grid_steps(gx, c, size)
    step_y, t_y, d_y = _grid_steps(gy, s, size)
    r, r2 = POINT_RADIUS_MM, POINT_RADIUS_MM * POINT_RADIUS_MM
    best = math.inf
    get = grid.get
    while True:
        t_exit = t_x if t_x < t_y else t_y
        entry = get((ix, iy))
        if entry is not None:
            if entry[0]:
                best = _ray_segments(entry[0], coords, x, y, c, s, best)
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


def _cells_crossed(s: Segment, size: float = RAY_CELL_MM) -> set[Cell]:
    """Every cell the segment passes through (a grid walk from one end to the other), also for
    copies shifted half a millimetre to each side, so a wall lying on a cell border is filed on
    both sides of it. A segment within a few cells is simply filed in every cell of its box
    (widened by the same half millimetre): more cells than it crosses, found at a fraction of the
    cost, and a ray finds it all the same."""
    small = _box_cells(s, size)
    if small is not None:
        return small
    dx, dy = s.x2 - s.x1, s.y2 - s.y1
    length = math.hypot(dx, dy)
    c, sn = dx / length, dy / length
    cells: set[Cell] = set()
    for off in (0.0, 0.5, -0.5):
        x0, y0 = s.x1 - sn * off, s.y1 + c * off
        gx, gy = x0 / size, y0 / size
        ix, iy = math.floor(gx), math.floor(gy)
        end = _cell(x0 + dx, y0 + dy, size)
        step_x, t_x, d_x = _grid_steps(gx, c, size)
        step_y, t_y, d_y = _grid_steps(gy, sn, size)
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


def _box_cells(s: Segment, size: float) -> set[Cell] | None:
    """The cells of the segment's box widened by half a millimetre, if that is at most
    `BOX_CELLS` cells across each way; None for a longer segment."""
    x1, y1, x2, y2 = s
    i0, i1 = math.floor((min(x1, x2) - 0.5) / size), math.floor((max(x1, x2) + 0.5) / size)
    j0, j1 = math.floor((min(y1, y2) - 0.5) / size), math.floor((max(y1, y2) + 0.5) / size)
    if i1 - i0 >= BOX_CELLS or j1 - j0 >= BOX_CELLS:
        return None
    return {(i, j) for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)}


def _cells_of_segment(s: Segment, size: float = CELL_MM) -> set[Cell]:
    small = _box_cells(s, size)
    if small is not None:
        return small
    length = math.hypot(s.x2 - s.x1, s.y2 - s.y1)
    n = max(1, int(length / (size * 0.5)) + 1)
    cells = set()
    for k in range(n + 1):
        t = k / n
        cells.add(_cell(s.x1 + (s.x2 - s.x1) * t, s.y1 + (s.y2 - s.y1) * t, size))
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


def load_map(path: str | Path, progress: Callable[[str], None] | None = None) -> World:
    """Read a `.map` file and index it; raises `BadFile` naming the line on malformed content or
    on walls the index refuses. `progress` hears of an index that takes more than a second."""
    return _world(maps.load_map(path), progress)


def parse_map(lines: list[str], name: str = "<map>") -> World:
    return _world(maps.parse_map(lines, name))


def _world(m: maps.MapFile, progress: Callable[[str], None] | None = None) -> World:
    table = m.lines
    if m.boxes:
        table = maps.LineTable(array("d", m.lines.coords))
        for corners in m.boxes:  # Sim.BoxObstacle: solid, so its four sides are walls
            for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
                table.append((*a, *b))
    # A map of ordinary size keeps its walls as tuples, which every ping reads faster; a big one
    # keeps them in the table's one array, which takes a sixth of the memory.
    segments: Sequence[Segment] = table if is_big(table, m.points) else list(table)
    kind = "RobotHome" if m.home is not None else "Dock" if m.dock is not None else None  # which `home` is
    return World(segments, m.points, m.start, m.name, progress=progress, line_numbers=m.line_numbers,
                 home_kind=kind)
