"""MobileSim/Mapper3 `.map` files read into plain data, for the simulator, the map view and plots.

A `.map` file (text)::

    2D-Map                                  first line
    MinPos: X Y / MaxPos: / NumPoints: / LineMinPos: / LineMaxPos: / NumLines: / Resolution:
    Cairn: RobotHome X Y TH "" ICON "Home"  a start pose; `Cairn: Dock X Y TH …` a docking station
    Cairn: Sim.BoxObstacle X Y TH "" ICON "" X1 Y1 X2 Y2   a solid box for the simulator
    LINES                                   then "X1 Y1 X2 Y2" per wall segment (mm)
    DATA                                    then "X Y" per range-sensor point (mm)

Unknown header lines (other Cairn: kinds, MapInfo:) are tolerated; a malformed number in LINES or
DATA is an error naming the line. Nothing here builds an index or imports the simulator, so the
shell and `plot` can read a map cheaply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from arosctl.errors import BadArgument, BadFile

Pose = tuple[float, float, float]  # x mm, y mm, heading degrees
BOX_OBSTACLE = "Sim.BoxObstacle"  # a cairn the simulator makes a solid box


class Placed(NamedTuple):
    """Where a robot (or anything with a frame of its own) stands: x mm, y mm, heading in radians."""

    x: float
    y: float
    th: float

    def to_world(self, fx: float, fy: float) -> tuple[float, float]:
        """A point given in this frame (fx mm ahead, fy mm to the left) in the outer frame."""
        c, s = math.cos(self.th), math.sin(self.th)
        return (self.x + c * fx - s * fy, self.y + s * fx + c * fy)


@dataclass
class MapFile:
    lines: list[tuple[float, float, float, float]] = field(default_factory=list)  # x1, y1, x2, y2 (mm)
    points: list[tuple[float, float]] = field(default_factory=list)
    home: Pose | None = None  # the first RobotHome cairn
    dock: Pose | None = None  # the first Dock cairn
    name: str = "<map>"
    boxes: list[list[tuple[float, float]]] = field(default_factory=list)  # Sim.BoxObstacle corners (mm)

    @property
    def start(self) -> Pose | None:
        """Where a robot starts on this map: its RobotHome, else its Dock."""
        return self.home or self.dock

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        xs = [v for ln in self.lines for v in (ln[0], ln[2])] + [p[0] for p in self.points]
        ys = [v for ln in self.lines for v in (ln[1], ln[3])] + [p[1] for p in self.points]
        if not xs:
            return (0.0, 0.0, 0.0, 0.0)
        return (min(xs), min(ys), max(xs), max(ys))


class Frame:
    """Odometry → world: the rigid motion that puts the first odometry pose on the start pose."""

    def __init__(self, start: Pose | None) -> None:
        self.start = start
        self._set = start is None
        self._c, self._s, self._tx, self._ty, self._dth = 1.0, 0.0, 0.0, 0.0, 0.0

    def anchor(self, x: float, y: float, th_deg: float) -> None:
        if self._set or self.start is None:
            return
        sx, sy, sth = self.start
        self._dth = sth - th_deg
        a = math.radians(self._dth)
        self._c, self._s = math.cos(a), math.sin(a)
        self._tx = sx - (self._c * x - self._s * y)
        self._ty = sy - (self._s * x + self._c * y)
        self._set = True

    def pose(self, x: float, y: float, th_deg: float) -> Placed:
        """An odometry pose (mm, mm, degrees) in the world: x, y mm and the heading in radians."""
        self.anchor(x, y, th_deg)
        return Placed(self._c * x - self._s * y + self._tx, self._s * x + self._c * y + self._ty,
                      math.radians(th_deg + self._dth))


def load_map(path: str | Path) -> MapFile:
    """Read a `.map` file; raises `BadFile` naming the line on malformed content."""
    p = Path(path)
    try:
        text = p.read_text(encoding="latin-1")
    except OSError as exc:
        raise _unreadable(path, exc) from None
    return parse_map(text.splitlines(), str(path))


def check_readable(path: str | Path) -> None:
    """`BadFile` now, as `load_map` would raise it later, if the file cannot be opened."""
    try:
        open(path, "rb").close()
    except OSError as exc:
        raise _unreadable(path, exc) from None


def _unreadable(path: str | Path, exc: OSError) -> BadFile:
    return BadFile(f"cannot read map {path}: {exc.strerror or exc}")


def parse_map(lines: list[str], name: str = "<map>") -> MapFile:
    if not lines or not lines[0].strip().startswith("2D-Map"):
        raise BadFile(f"{name}: line 1: not a map file (expected '2D-Map')")
    out = MapFile(name=name)
    section = "header"
    for number, raw in enumerate(lines[1:], 2):
        line = raw.strip()
        if not line or line.startswith(";"):
            continue
        if line == "LINES":
            section = "lines"
            continue
        if line == "DATA":
            section = "data"
            continue
        if section == "header" or ":" in line.split(" ", 1)[0]:
            if line.startswith("Cairn:"):
                _cairn(out, line, name, number)
            continue
        try:
            values = [float(v) for v in line.split()]
        except ValueError:
            raise BadFile(f"{name}: line {number}: expected numbers in the {section.upper()} section, "
                          f"got {line[:60]!r}") from None
        if section == "lines":
            if len(values) != 4:
                raise BadFile(f"{name}: line {number}: a LINES entry needs 4 numbers (X1 Y1 X2 Y2)")
            out.lines.append((values[0], values[1], values[2], values[3]))
        else:
            if len(values) != 2:
                raise BadFile(f"{name}: line {number}: a DATA entry needs 2 numbers (X Y)")
            out.points.append((values[0], values[1]))
    return out


def _cairn(out: MapFile, line: str, name: str, number: int) -> None:
    parts = line.split()
    if len(parts) >= 5 and parts[1] == BOX_OBSTACLE:
        box = _box(parts)
        if box is None:
            raise BadFile(f"{name}: line {number}: a {BOX_OBSTACLE} needs a pose and its extent X1 Y1 X2 Y2: "
                          f"{line[:60]}")
        out.boxes.append(box)
        return
    if len(parts) < 5 or parts[1] not in ("RobotHome", "Dock"):
        return
    try:
        pose = (float(parts[2]), float(parts[3]), float(parts[4]))
    except ValueError:
        if parts[1] == "Dock":  # only the start pose must be readable
            return
        raise BadFile(f"{name}: line {number}: bad {parts[1]} pose: {line[:60]}") from None
    if parts[1] == "RobotHome" and out.home is None:
        out.home = pose
    elif parts[1] == "Dock" and out.dock is None:
        out.dock = pose


def builtin_room() -> MapFile:
    """The simulator's map when none is given: a 10 m × 10 m room around the origin with two boxes."""
    lines = [(-5000.0, -5000.0, 5000.0, -5000.0), (5000.0, -5000.0, 5000.0, 5000.0),
             (5000.0, 5000.0, -5000.0, 5000.0), (-5000.0, 5000.0, -5000.0, -5000.0)]
    for (x0, y0, x1, y1) in ((2500.0, 2000.0, 3500.0, 3000.0), (-3500.0, -3000.0, -2500.0, -2000.0)):
        lines += [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]
    return MapFile(lines, [], (0.0, 0.0, 0.0), None, "built-in room")


def _box(parts: list[str]) -> list[tuple[float, float]] | None:
    """A `Sim.BoxObstacle` cairn's four corners: the extent (the last four numbers, after the
    label) is a rectangle in the frame of the cairn's pose, as Mapper3 writes rotated objects;
    with the usual pose 0 0 0 it is simply the map's coordinates."""
    if len(parts) < 11:  # Cairn: Sim.BoxObstacle X Y TH "" ICON "" X1 Y1 X2 Y2
        return None
    try:
        x, y, th = (float(v) for v in parts[2:5])
        x1, y1, x2, y2 = (float(v) for v in parts[-4:])
    except ValueError:
        return None
    cairn = Placed(x, y, math.radians(th))
    return [cairn.to_world(px, py) for px, py in ((x1, y1), (x2, y1), (x2, y2), (x1, y2))]


def parse_pose(text: str | None) -> Pose | None:
    """`X,Y,TH` (mm, mm, degrees: three finite numbers, as `sim --start` takes them) as the command
    line gives it; None for nothing given."""
    if text is None or not text.strip():
        return None
    values = parse_numbers(text, (3,), "start pose", "three numbers, X,Y,TH",
                           "use X,Y,TH (mm, mm, degrees), e.g. 1000,500,90")
    return (values[0], values[1], values[2])


def parse_numbers(text: str, counts: tuple[int, ...], what: str, needs: str, hint: str) -> list[float]:
    """`A,B,…` (`;` too) as finite numbers, as many as one of `counts`; `BadArgument` naming `what` otherwise."""
    try:
        values = [float(p) for p in text.replace(";", ",").split(",")]
    except ValueError:
        raise BadArgument(f"bad {what} {text!r}", hint) from None
    if len(values) not in counts or not all(math.isfinite(v) for v in values):
        raise BadArgument(f"bad {what} {text!r}: it needs {needs}", hint)
    return values
