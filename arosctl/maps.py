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

import json
import math
from array import array
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple, overload

from arosctl.errors import BadArgument, BadFile

MapPose = tuple[float, float, float]  # x mm, y mm, heading degrees
BOX_OBSTACLE = "Sim.BoxObstacle"  # a cairn the simulator makes a solid box
ROWS_PIECE = 1 << 16  # characters of a section read at a time
QUOTE_LIMIT = 200  # characters of a rejected line an error message quotes
_NOT_NUMBERS = ',tf[{"'  # what JSON reads as anything but a number or null: a comma, true, false, a list…


class Placed(NamedTuple):
    """Where a robot (or anything with a frame of its own) stands: x mm, y mm, heading in radians."""

    x: float
    y: float
    th: float

    def to_world(self, fx: float, fy: float) -> tuple[float, float]:
        """A point given in this frame (fx mm ahead, fy mm to the left) in the outer frame."""
        c, s = math.cos(self.th), math.sin(self.th)
        return (self.x + c * fx - s * fy, self.y + s * fx + c * fy)


class Line(NamedTuple):
    """A wall segment (mm)."""

    x1: float
    y1: float
    x2: float
    y2: float


class LineTable(Sequence[Line]):
    """A map's wall segments, four doubles each in one array: a million lines take 32 MB, where a
    list of tuples of floats takes 180. Reads as a sequence of `Line`s; `coords` is the flat array."""

    def __init__(self, coords: Iterable[float] = ()) -> None:
        self.coords = coords if isinstance(coords, array) else array("d", coords)

    def append(self, line: tuple[float, float, float, float]) -> None:
        self.coords.extend(line)

    def __len__(self) -> int:
        return len(self.coords) // 4

    @overload
    def __getitem__(self, i: int) -> Line: ...
    @overload
    def __getitem__(self, i: slice) -> list[Line]: ...
    def __getitem__(self, i: int | slice) -> Line | list[Line]:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError("line index out of range")
        c = self.coords
        return Line(c[4 * i], c[4 * i + 1], c[4 * i + 2], c[4 * i + 3])

    def __iter__(self) -> Iterator[Line]:
        it = iter(self.coords)
        return map(Line, it, it, it, it)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Sequence) and list(self) == list(other)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"LineTable({len(self)} lines)"


@dataclass
class MapFile:
    lines: LineTable = field(default_factory=LineTable)  # x1, y1, x2, y2 (mm)
    points: list[tuple[float, float]] = field(default_factory=list)
    home: MapPose | None = None  # the first RobotHome cairn
    dock: MapPose | None = None  # the first Dock cairn
    name: str = "<map>"
    boxes: list[list[tuple[float, float]]] = field(default_factory=list)  # Sim.BoxObstacle corners (mm)
    line_numbers: Sequence[int] = field(default_factory=lambda: array("l"), repr=False)  # the file's, per line

    @property
    def start(self) -> MapPose | None:
        """Where a robot starts on this map: its RobotHome, else its Dock."""
        return self.home or self.dock

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        c = self.lines.coords
        xs, ys = [*c[0::4], *c[2::4]], [*c[1::4], *c[3::4]]
        xs += [p[0] for p in self.points]
        ys += [p[1] for p in self.points]
        if not xs:
            return (0.0, 0.0, 0.0, 0.0)
        return (min(xs), min(ys), max(xs), max(ys))


class Frame:
    """Odometry → world: the rigid motion that puts the first odometry pose on the start pose."""

    def __init__(self, start: MapPose | None) -> None:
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
    """Read a `.map` file; raises `BadFile` naming the line on malformed content.

    A well-formed file's LINES and DATA sections are read whole, a piece at a time, by the JSON
    scanner (rows spaced otherwise: by one split; a million lines in about a second); anything
    unusual in them (a comment, a blank line, a bad or missing number) sends the file through the
    line-by-line reader, which names the line."""
    try:
        with open(path, encoding="latin-1") as f:
            text = f.read()
    except OSError as exc:
        raise _unreadable(path, exc) from None
    name = str(path)
    return _parse_whole(text, name) or parse_map(text.splitlines(), name)


def _parse_whole(text: str, name: str) -> MapFile | None:
    """The map in `text` if its sections are plain rows of numbers (None: read it line by line)."""
    lines_at, data_at = text.find("\nLINES\n"), text.find("\nDATA\n")
    if "\r" in text or lines_at < 0 or (0 <= data_at < lines_at) or text.find("\nLINES\n", lines_at + 1) >= 0:
        return None
    header = text[:lines_at].split("\n")
    out = parse_map(header, name, header_only=True)
    end = data_at if data_at >= 0 else len(text)
    first = len(header) + 2  # the line number of the first LINES entry
    coords = _rows(text[lines_at + 7:end], 4)
    if coords is None:
        return None
    out.lines = LineTable(coords)
    out.line_numbers = range(first, first + len(out.lines))
    if data_at >= 0:
        values = _rows(text[data_at + 6:], 2)
        if values is None:
            return None
        out.points = list(zip(values[0::2], values[1::2], strict=True))
    return out


def _rows(block: str, width: int) -> array[float] | None:
    """Rows of `width` finite numbers, flat; None if any row is anything else. Read a piece of
    about `ROWS_PIECE` characters at a time, so the text's words never all exist at once."""
    values = array("d")
    start = 0
    while start < len(block):
        end = block.find("\n", start + ROWS_PIECE)
        end = len(block) if end < 0 else end + 1
        piece = block[start:end]
        start = end
        numbers = _plain_rows(piece, width)
        if numbers is None:
            numbers = _spaced_rows(piece, width)
        if numbers is None or not math.isfinite(sum(numbers)):
            return None
        values.extend(numbers)
    return values


def _plain_rows(piece: str, width: int) -> array[float] | None:
    """The numbers of rows written as Mapper3 writes them (one space between numbers, no space at
    either end): read by the JSON scanner, the fastest reader of numbers the standard library has,
    each row's end made a `null` so that rows of the wrong width are seen; None for anything else
    (another spacing, a word, a number JSON spells otherwise, such as `+1` or `.5`)."""
    if any(c in piece for c in _NOT_NUMBERS):
        return None
    rows = piece.count("\n") + (not piece.endswith("\n"))
    text = piece.rstrip("\n").replace("-0 ", "-0.0 ").replace("-0\n", "-0.0\n")  # JSON's -0 is the integer 0
    try:
        values = json.loads("[" + text.replace(" ", ",").replace("\n", ",null,") + (".0" if text.endswith("-0") else "")
                            + ",null]")
    except ValueError:
        return None
    if len(values) != rows * (width + 1) or values.count(None) != rows or values[width::width + 1].count(None) != rows:
        return None
    del values[width::width + 1]
    try:
        return array("d", values)
    except OverflowError:  # an integer past a double's range
        return None


def _spaced_rows(piece: str, width: int) -> array[float] | None:
    """The numbers of rows spaced any way (tabs, runs of spaces): each row's end made a word of its
    own, which must come after every `width` numbers; None if a row is anything else."""
    words = piece.replace("\n", " | ").split()
    if piece and not piece.endswith("\n"):
        words.append("|")
    rows = len(words) // (width + 1)
    if len(words) != rows * (width + 1) or words.count("|") != rows or words[width::width + 1].count("|") != rows:
        return None
    del words[width::width + 1]
    try:
        return array("d", map(float, words))
    except ValueError:
        return None


def check_readable(path: str | Path) -> None:
    """`BadFile` now, as `load_map` would raise it later, if the file cannot be opened."""
    try:
        open(path, "rb").close()
    except OSError as exc:
        raise _unreadable(path, exc) from None


def _unreadable(path: str | Path, exc: OSError) -> BadFile:
    return BadFile(f"cannot read map {path}: {exc.strerror or exc}")


def quoted(text: str, limit: int = QUOTE_LIMIT) -> str:
    """`text` as an error message quotes it: its repr, cut to about `limit` characters."""
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f"… ({len(text):,} characters)"


def parse_map(lines: Iterable[str], name: str = "<map>", *, header_only: bool = False) -> MapFile:
    """The map in `lines` (a file's lines, or a list of them). A bad file is refused naming its line:
    a number that is not finite, a negative resolution, numbers before any LINES or DATA header, a
    file that ends inside its header although the header counts lines or points (`header_only`:
    `lines` are a header, the sections are read apart)."""
    it = iter(lines)
    first = next(it, "")
    if not first.strip().startswith("2D-Map"):
        raise BadFile(f"{name}: line 1: not a map file (expected '2D-Map')")
    out = MapFile(name=name)
    section = "header"
    counted: tuple[int, str] | None = None  # (line, key) of a header count of lines or points above 0
    numbers = array("l")
    number = 1
    for number, raw in enumerate(it, 2):
        line = raw.strip()
        if not line or line.startswith(";"):
            continue
        if line == "LINES" or line == "DATA":
            section = line.lower()
            continue
        head = line.split(None, 1)[0]
        if ":" in head:
            counted = _header_line(out, line, head, name, number) or counted
            continue
        if section == "header":
            raise BadFile(f"{name}: line {number}: numbers before any LINES or DATA header: {quoted(line)}",
                          "wall segments follow a line that says LINES, points one that says DATA")
        values = _numbers(line, section, name, number)
        if section == "lines":
            if len(values) != 4:
                raise BadFile(f"{name}: line {number}: a LINES entry needs 4 numbers (X1 Y1 X2 Y2), "
                              f"got {quoted(line)}")
            out.lines.append((values[0], values[1], values[2], values[3]))
            numbers.append(number)
        else:
            if len(values) != 2:
                raise BadFile(f"{name}: line {number}: a DATA entry needs 2 numbers (X Y), got {quoted(line)}")
            out.points.append((values[0], values[1]))
    out.line_numbers = numbers
    if section == "header" and counted is not None and not header_only:
        raise BadFile(f"{name}: line {number}: the file ends inside its header (line {counted[0]} gives "
                      f"{counted[1]}, but no LINES or DATA section follows)", "is the file cut short?")
    return out


def _numbers(line: str, section: str, name: str, number: int) -> tuple[float, ...]:
    try:
        values = tuple(map(float, line.split()))
    except ValueError:
        raise BadFile(f"{name}: line {number}: expected numbers in the {section.upper()} section, "
                      f"got {quoted(line)}") from None
    if not all(map(math.isfinite, values)):
        raise BadFile(f"{name}: line {number}: a coordinate is not a finite number: {quoted(line)}")
    return values


def _header_line(out: MapFile, line: str, head: str, name: str, number: int) -> tuple[int, str] | None:
    """Read what a header line says that matters; a count of lines or points above 0 is returned
    (with the line's number), so a file that ends before its sections can be told apart."""
    if head == "Cairn:":
        _cairn(out, line, name, number)
    elif head in ("NumLines:", "NumPoints:"):
        parts = line.split()
        if len(parts) > 1 and parts[1].isdigit() and int(parts[1]) > 0:
            return (number, f"{head} {parts[1]}")
    elif head == "Resolution:":
        parts = line.split()
        try:
            resolution = float(parts[1]) if len(parts) > 1 else math.nan
        except ValueError:
            resolution = math.nan
        if not (math.isfinite(resolution) and resolution >= 0):
            raise BadFile(f"{name}: line {number}: Resolution must be a number of mm, 0 or more: {quoted(line)}")
    return None


def _cairn(out: MapFile, line: str, name: str, number: int) -> None:
    parts = line.split()
    if len(parts) >= 5 and parts[1] == BOX_OBSTACLE:
        box = _box(parts)
        if box is None:
            raise BadFile(f"{name}: line {number}: a {BOX_OBSTACLE} needs a pose and its extent X1 Y1 X2 Y2, "
                          f"finite numbers: {quoted(line)}")
        out.boxes.append(box)
        return
    if len(parts) < 5 or parts[1] not in ("RobotHome", "Dock"):
        return
    try:
        pose = (float(parts[2]), float(parts[3]), float(parts[4]))
    except ValueError:
        if parts[1] == "Dock":  # only the start pose must be readable
            return
        raise BadFile(f"{name}: line {number}: bad {parts[1]} pose: {quoted(line)}") from None
    if not all(map(math.isfinite, pose)):
        if parts[1] == "Dock":
            return
        raise BadFile(f"{name}: line {number}: bad {parts[1]} pose, not finite: {quoted(line)}")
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
    return MapFile(LineTable(v for ln in lines for v in ln), [], (0.0, 0.0, 0.0), None, "built-in room")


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
    if not all(map(math.isfinite, (x, y, th, x1, y1, x2, y2))):
        return None
    cairn = Placed(x, y, math.radians(th))
    return [cairn.to_world(px, py) for px, py in ((x1, y1), (x2, y1), (x2, y2), (x1, y2))]


def parse_pose(text: str | None) -> MapPose | None:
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
