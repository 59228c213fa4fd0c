"""A route from one point of a map to another, around its walls, boxes and points (`drive --to`).

The map (`maps.MapFile`) is rasterised on a square grid: a cell is blocked when its centre is
closer than `clearance` (the robot's radius plus a margin) to a wall segment, a box edge or a map
point, so a route through free cells keeps the robot's whole body that far off everything. A*
over the eight neighbours finds the shortest such chain of cells; then the chain is pulled
tight (a waypoint is dropped whenever the straight line from the previous kept one to the next
stays in free cells), leaving few waypoints for the robot to aim at. (A line through free cells
may pass a little nearer than `clearance`, by half a cell's diagonal at most: the margin
beyond the robot's radius is there to take it.)

A robot standing closer to a wall than the clearance (parked at a Dock, say) may leave its own
cell through blocked ones until it reaches a free cell, never more than `ESCAPE_MM` off; a goal
in a blocked cell is refused (`NoRoute`), as is one no chain of free cells reaches.

Plain data in, plain data out: no robot, thread or clock here, so tests and `plot` can call it.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Iterable, Iterator
from typing import NamedTuple

from arosctl.errors import MotionIncomplete
from arosctl.maps import MapFile

Point = tuple[float, float]
CELL_MM = 100.0
MAX_CELLS = 400_000  # a larger map gets coarser cells, so planning stays well under a second
ESCAPE_MM = 600.0  # how far a robot may pass through blocked cells to leave the wall it stands by
DIAGONAL = math.sqrt(2.0)


class NoRoute(MotionIncomplete):
    """The goal cannot be reached on the map (exit 8, before the robot moves)."""


class Route(NamedTuple):
    """Waypoints from the start to the goal (mm, the map's frame), the start first, and the length."""

    waypoints: tuple[Point, ...]
    length_mm: float
    clearance_mm: float


class Grid:
    """The map's blocked cells for one clearance."""

    def __init__(self, walls: MapFile, clearance: float, around: Iterable[Point] = (), cell: float = CELL_MM) -> None:
        xs, ys = [], []
        for x1, y1, x2, y2 in _segments(walls):
            xs += [x1, x2]
            ys += [y1, y2]
        for px, py in [*walls.points, *around]:
            xs.append(px)
            ys.append(py)
        pad = clearance + 2 * cell
        x0, y0 = (min(xs) - pad, min(ys) - pad) if xs else (-pad, -pad)
        x1, y1 = (max(xs) + pad, max(ys) + pad) if xs else (pad, pad)
        while (x1 - x0) * (y1 - y0) / (cell * cell) > MAX_CELLS:
            cell *= 1.5
        self.cell, self.clearance = cell, clearance
        self.x0, self.y0 = x0, y0
        self.w, self.h = int((x1 - x0) / cell) + 1, int((y1 - y0) / cell) + 1
        self.blocked = bytearray(self.w * self.h)
        for seg in _segments(walls):
            self._block_segment(*seg)
        for px, py in walls.points:
            self._block_disc(px, py)

    def _block_disc(self, px: float, py: float) -> None:
        """Block the cells whose centres are within the clearance of a map point, row by row (a
        map holds tens of thousands of points: each row's run is one slice)."""
        r, cell, w = self.clearance, self.cell, self.w
        j0 = max(0, math.ceil((py - r - self.y0) / cell - 0.5))
        j1 = min(self.h - 1, math.floor((py + r - self.y0) / cell - 0.5))
        for j in range(j0, j1 + 1):
            dy = self.y0 + (j + 0.5) * cell - py
            half = math.sqrt(max(0.0, r * r - dy * dy))
            i0 = max(0, math.ceil((px - half - self.x0) / cell - 0.5))
            i1 = min(w - 1, math.floor((px + half - self.x0) / cell - 0.5))
            if i1 >= i0:
                self.blocked[j * w + i0:j * w + i1 + 1] = b"\x01" * (i1 - i0 + 1)

    def _block_segment(self, ax: float, ay: float, bx: float, by: float) -> None:
        r = self.clearance
        i0, j0 = self.cell_of(min(ax, bx) - r, min(ay, by) - r)
        i1, j1 = self.cell_of(max(ax, bx) + r, max(ay, by) + r)
        dx, dy = bx - ax, by - ay
        length2 = dx * dx + dy * dy
        r2 = r * r
        for j in range(max(0, j0), min(self.h, j1 + 1)):
            cy = self.y0 + (j + 0.5) * self.cell
            for i in range(max(0, i0), min(self.w, i1 + 1)):
                cx = self.x0 + (i + 0.5) * self.cell
                t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((cx - ax) * dx + (cy - ay) * dy) / length2))
                if (ax + t * dx - cx) ** 2 + (ay + t * dy - cy) ** 2 <= r2:
                    self.blocked[j * self.w + i] = 1

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        return math.floor((x - self.x0) / self.cell), math.floor((y - self.y0) / self.cell)

    def centre(self, i: int, j: int) -> Point:
        return self.x0 + (i + 0.5) * self.cell, self.y0 + (j + 0.5) * self.cell

    def inside(self, i: int, j: int) -> bool:
        return 0 <= i < self.w and 0 <= j < self.h

    def free(self, i: int, j: int) -> bool:
        return self.inside(i, j) and not self.blocked[j * self.w + i]

    def free_point(self, x: float, y: float) -> bool:
        return self.free(*self.cell_of(x, y))

    def clear_line(self, a: Point, b: Point, allowed: set[tuple[int, int]] = frozenset()) -> bool:  # type: ignore[assignment]
        """Does the straight line from `a` to `b` stay in free (or `allowed`) cells?"""
        steps = max(1, math.ceil(math.dist(a, b) / (self.cell / 3)))
        for k in range(steps + 1):
            t = k / steps
            c = self.cell_of(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t)
            if not self.free(*c) and c not in allowed:
                return False
        return True


def plan_route(walls: MapFile, start: Point, goal: Point, clearance: float, goal_said: str | None = None) -> Route:
    """The shortest route from `start` to `goal` keeping `clearance` mm off everything on the map.

    Raises `NoRoute` when the goal is in (or too near) a wall, or nothing connects the two; its
    message names the goal as `goal_said` ("(X, Y) on the map", as the caller's user gave it), else
    by the map's numbers."""
    grid = Grid(walls, clearance, around=(start, goal))
    where = goal_said or f"({goal[0]:.0f}, {goal[1]:.0f}) on the map"
    if not grid.free_point(*goal):
        raise NoRoute(f"no route to {where}: the goal is in a wall or closer to one than "
                      f"{clearance:.0f} mm (the robot's radius and a margin)",
                      "choose a point in open space")
    first, last = grid.cell_of(*start), grid.cell_of(*goal)
    escape = _escape_cells(grid, first, start)
    chain = _a_star(grid, first, last, escape)
    if chain is None:
        raise NoRoute(f"no route to {where}: walls close it off from the robot "
                      f"(keeping {clearance:.0f} mm clear)", "choose a point the robot can reach")
    points = [start, *(grid.centre(i, j) for i, j in chain[1:-1]), goal]
    tight = _pull_tight(grid, points, escape)
    return Route(tuple(tight), sum(math.dist(a, b) for a, b in itertools.pairwise(tight)), clearance)


def _escape_cells(grid: Grid, first: tuple[int, int], start: Point) -> set[tuple[int, int]]:
    """The blocked cells around a start that is itself blocked, through which it may leave."""
    if grid.free(*first) or not grid.inside(*first):
        return set()
    seen, todo = {first}, [first]
    while todo:
        i, j = todo.pop()
        for n in _neighbours(i, j):
            if n in seen or not grid.inside(*n) or grid.free(*n):
                continue
            if math.dist(grid.centre(*n), start) <= ESCAPE_MM:
                seen.add(n)
                todo.append(n)
    return seen


def _neighbours(i: int, j: int) -> Iterator[tuple[int, int]]:
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                yield i + di, j + dj


def _a_star(grid: Grid, first: tuple[int, int], last: tuple[int, int],
            escape: set[tuple[int, int]]) -> list[tuple[int, int]] | None:
    def h(c: tuple[int, int]) -> float:
        dx, dy = abs(c[0] - last[0]), abs(c[1] - last[1])
        return max(dx, dy) + (DIAGONAL - 1) * min(dx, dy)

    def passable(c: tuple[int, int]) -> bool:
        return grid.free(*c) or c in escape

    if not passable(first):
        return None
    best = {first: 0.0}
    came: dict[tuple[int, int], tuple[int, int]] = {}
    heap = [(h(first), 0.0, first)]
    while heap:
        _f, g, c = heapq.heappop(heap)
        if c == last:
            chain = [c]
            while c in came:
                c = came[c]
                chain.append(c)
            return chain[::-1]
        if g > best.get(c, math.inf):
            continue
        for n in _neighbours(*c):
            if not passable(n):
                continue
            diagonal = n[0] != c[0] and n[1] != c[1]
            if diagonal and not (passable((n[0], c[1])) and passable((c[0], n[1]))):
                continue  # no squeezing between two blocked cells that touch at a corner
            ng = g + (DIAGONAL if diagonal else 1.0)
            if ng < best.get(n, math.inf):
                best[n] = ng
                came[n] = c
                heapq.heappush(heap, (ng + h(n), ng, n))
    return None


def _pull_tight(grid: Grid, points: list[Point], escape: set[tuple[int, int]]) -> list[Point]:
    """From each kept point, on to the farthest point of the chain in straight sight; then every
    waypoint whose neighbours see each other is dropped too (corners of cells leave a few)."""
    out = [points[0]]
    k = 0
    while k < len(points) - 1:
        far = k + 1
        for m in range(len(points) - 1, k + 1, -1):
            if grid.clear_line(points[k], points[m], escape):
                far = m
                break
        out.append(points[far])
        k = far
    k = 1
    while k < len(out) - 1:
        if grid.clear_line(out[k - 1], out[k + 1], escape):
            del out[k]
        else:
            k += 1
    return out


def _segments(walls: MapFile) -> Iterator[tuple[float, float, float, float]]:
    yield from walls.lines
    for corners in walls.boxes:
        for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1], strict=True):
            yield ax, ay, bx, by
