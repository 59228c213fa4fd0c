"""A robot's track from recorded traffic: poses from the SIPs' odometry and where the sonar echoed.

`read_track` takes capture events (`io.records.capture_events`, any format `sniff` reads) and
integrates every SIP's position as the client library does (`protocol.odometry`), with the robot
model from the SYNC2 reply (or the one given). Times are seconds from the first packet. With a
start pose the whole track is moved onto a map: the first SIP's pose becomes that pose.

A long capture (hours of SIPs) is thinned while it is read, to what a figure can show: the path
keeps its start, its end and every pose where it leaves a straight line by more than
`PATH_TOLERANCE_MM` or turns by more than `TURN_TOLERANCE_RAD` (a straight run is its two ends),
and the sonar keeps one return per `SONAR_CELL_MM` square. What is kept grows with the shape of
the path, not the capture's length; `sips`, `echoes` and `length_mm` count everything read.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

from arosctl.io.records import CaptureEvent
from arosctl.maps import Frame, Pose
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import DEFAULT_MODEL, RobotModel, get_model, model_for_subclass
from arosctl.protocol.odometry import Odometry
from arosctl.protocol.packet import Packet
from arosctl.protocol.server_packets import Sync2
from arosctl.protocol.sip import Sip

PATH_TOLERANCE_MM = 5.0  # under a pixel of a figure spanning 4 m
TURN_TOLERANCE_RAD = math.radians(5.0)
SONAR_CELL_MM = 20.0


@dataclass
class Track:
    t: list[float] = field(default_factory=list)  # seconds from the first packet
    x: list[float] = field(default_factory=list)  # mm, in the map's frame when one was given
    y: list[float] = field(default_factory=list)
    th: list[float] = field(default_factory=list)  # radians
    sonar: list[tuple[float, float, float]] = field(default_factory=list)  # t, x mm, y mm (thinned)
    model: RobotModel | None = None
    sips: int = 0  # every SIP read in the window, kept or not
    echoes: int = 0  # every sonar return read in the window
    length_mm: float = 0.0  # of the whole path read, not only of the poses kept
    _sonar_cells: set[tuple[int, int]] = field(default_factory=set, repr=False)
    _anchor: int = -1  # the last pose kept for good (the one after it may be replaced)
    _direction: tuple[float, float] | None = field(default=None, repr=False)  # of the run from the anchor
    _reach: float = field(default=0.0, repr=False)  # how far along it the run has come

    def add_pose(self, t: float, x: float, y: float, th: float) -> None:
        """Another pose of the path. The poses kept end with the anchor (the last kept for good)
        and perhaps one after it, the far end of a straight run from the anchor: a pose that
        continues the run replaces that end; one that leaves it makes the end the new anchor."""
        if self.x:
            self.length_mm += math.hypot(x - self.x[-1], y - self.y[-1])
            pending = len(self.x) - 1 > self._anchor
            if not pending:
                self._on_run(x, y, th)  # the run's direction, if this pose is far enough to give it
            elif self._on_run(x, y, th):
                self.t[-1], self.x[-1], self.y[-1], self.th[-1] = t, x, y, th
                return
            else:
                self._anchor, self._direction = len(self.x) - 1, None
                self._on_run(x, y, th)  # the new run's direction, if this pose is far enough to give it
        else:
            self._anchor = 0
        self.t.append(t)
        self.x.append(x)
        self.y.append(y)
        self.th.append(th)

    def _on_run(self, x: float, y: float, th: float) -> bool:
        """Does (x, y, th) carry the straight run from the anchor on, within the tolerances: no
        turn, no step off its line, none back along it?"""
        a = self._anchor
        if abs((th - self.th[a] + math.pi) % (2 * math.pi) - math.pi) > TURN_TOLERANCE_RAD:
            return False
        dx, dy = x - self.x[a], y - self.y[a]
        if self._direction is None:
            far = math.hypot(dx, dy)
            if far > PATH_TOLERANCE_MM:  # far enough from the anchor to say which way the run goes
                self._direction, self._reach = (dx / far, dy / far), far
            return True
        cx, cy = self._direction
        along = dx * cx + dy * cy
        if abs(dx * cy - dy * cx) > PATH_TOLERANCE_MM or along < self._reach - PATH_TOLERANCE_MM:
            return False
        self._reach = max(self._reach, along)
        return True

    def add_echo(self, t: float, x: float, y: float) -> None:
        """A sonar return, kept if none was kept in its `SONAR_CELL_MM` square yet."""
        self.echoes += 1
        cell = (math.floor(x / SONAR_CELL_MM), math.floor(y / SONAR_CELL_MM))
        if cell not in self._sonar_cells:
            self._sonar_cells.add(cell)
            self.sonar.append((t, x, y))

    def extent(self) -> tuple[float, float, float, float]:
        return (min(self.x), min(self.y), max(self.x), max(self.y))


def read_track(events: Iterable[CaptureEvent], *, model: str | None = None, start: Pose | None = None,
               t_from: float | None = None, t_to: float | None = None) -> Track:
    forced = get_model(model) if model else None
    current = forced or get_model(DEFAULT_MODEL)
    odometry = Odometry(current)
    frame = Frame(start)
    track = Track(model=current)
    t0: float | None = None
    for ev in events:
        t0 = ev.t if t0 is None else t0
        if ev.direction != "rx" or not isinstance(ev.item, Packet):
            continue
        decoded = decode_packet(ev.item, current)
        if isinstance(decoded, Sync2) and forced is None:
            found, _ = model_for_subclass(decoded.subclass)
            if found is not current:
                current = track.model = found
                odometry = Odometry(current)
            continue
        if not isinstance(decoded, Sip):
            continue
        t = ev.t - t0
        pose = odometry.update(decoded.raw)  # every SIP, so wraps are followed across the window
        frame.anchor(pose.x_mm, pose.y_mm, pose.th_deg)  # the start pose is where the capture starts
        if (t_from is not None and t < t_from) or (t_to is not None and t > t_to):
            continue
        placed = frame.pose(pose.x_mm, pose.y_mm, pose.th_deg)
        track.add_pose(t, *placed)
        track.sips += 1
        for index, rng in decoded.sonar:
            echo = current.sonar_echo(index, rng)
            if echo is not None:
                track.add_echo(t, *placed.to_world(*echo))
    return track
