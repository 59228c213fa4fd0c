"""A robot's track from recorded traffic: poses from the SIPs' odometry and where the sonar echoed.

`read_track` takes capture events (`io.records.capture_events`, any format `sniff` reads) and
integrates every SIP's position as the client library does (`protocol.odometry`), with the robot
model from the SYNC2 reply (or the one given). Times are seconds from the first packet.

Placed on a map, by the first of these the capture allows:

* its SIMSTATs (a simulator's true pose, recorded before each SIP): the odometry path is put
  where the first true pose says, and the true path is kept beside it (`true`); the sonar
  returns are placed from the true pose, where the simulator really fired them;
* `start`: the pose of the **odometry origin** on the map (the odometry's 0, 0, 0), so that a
  capture that begins mid-session lands where the robot had driven to by then;
* `fallback_start` (a map's RobotHome or Dock): the same, when nothing better is known.

Until the first SIMSTAT the SIPs wait (at most `SIMSTAT_WAIT_SIPS` of them: a simulator asked for
SIMSTATs sends one with the next SIP); a capture without any is placed by the start.
A SIM_MAP_CHANGED in the capture names the simulator's map (`map_file`).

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
from arosctl.maps import MapPose, Placed
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import DEFAULT_MODEL, RobotModel, get_model, model_for_subclass
from arosctl.protocol.odometry import Odometry
from arosctl.protocol.odometry import Pose as OdometryPose
from arosctl.protocol.packet import Packet
from arosctl.protocol.server_packets import Sync2
from arosctl.protocol.sim_status import SimMapChanged, SimStat, TruePose, odometry_origin
from arosctl.protocol.sip import Sip

PATH_TOLERANCE_MM = 5.0  # under a pixel of a figure spanning 4 m
TURN_TOLERANCE_RAD = math.radians(5.0)
SONAR_CELL_MM = 20.0
PATHS_DIFFER_MM = 50.0  # the true and odometry paths farther apart than this somewhere: both are drawn
SIMSTAT_WAIT_SIPS = 50  # SIPs held back for a first SIMSTAT to place the track by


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
    true: Track | None = None  # a simulator's true path (SIMSTAT), thinned as this one, when recorded
    apart_mm: float = 0.0  # the farthest the odometry path was from the true path at one SIP
    placed_by: str | None = None  # "true pose", "--start", "the map's start", or None (odometry's own frame)
    map_file: str | None = None  # the simulator's map, as its SIM_MAP_CHANGED named it

    @property
    def paths_differ(self) -> bool:
        """The true path is recorded and somewhere more than PATHS_DIFFER_MM off the odometry path."""
        return self.true is not None and self.apart_mm > PATHS_DIFFER_MM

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


def read_track(events: Iterable[CaptureEvent], *, model: str | None = None, start: MapPose | None = None,
               fallback_start: MapPose | None = None, t_from: float | None = None, t_to: float | None = None) -> Track:
    forced = get_model(model) if model else None
    current = forced or get_model(DEFAULT_MODEL)
    odometry = Odometry(current)
    track = Track(model=current)
    placer = _Placer(track, start, fallback_start, t_from, t_to)
    true: TruePose | None = None  # the SIMSTAT since the last SIP: the true pose at the next
    t0: float | None = None
    for ev in events:
        t0 = ev.t if t0 is None else t0
        if ev.direction != "rx" or not isinstance(ev.item, Packet):
            continue
        decoded = decode_packet(ev.item, current)
        if isinstance(decoded, Sync2) and forced is None:
            found, _ = model_for_subclass(decoded.subclass)
            if found is not current:
                current = track.model = placer.model = found
                odometry = Odometry(current)
            continue
        if isinstance(decoded, SimStat):
            true = decoded.true_pose
            continue
        if isinstance(decoded, SimMapChanged):
            if decoded.filename and decoded.status >= 0:
                track.map_file = decoded.filename
            continue
        if not isinstance(decoded, Sip):
            continue
        # Every SIP is integrated, so wraps are followed across the time window.
        placer.sip(ev.t - t0, odometry.update(decoded.raw), true, decoded)
        true = None
    placer.flush()
    return track


class _Placer:
    """Puts each SIP's pose (and its sonar) on the map, once it knows where the odometry origin is."""

    def __init__(self, track: Track, start: MapPose | None, fallback: MapPose | None, t_from: float | None,
                 t_to: float | None) -> None:
        self.track, self.start, self.fallback, self.t_from, self.t_to = track, start, fallback, t_from, t_to
        self.model = track.model or get_model(DEFAULT_MODEL)
        self.origin: MapPose | None = start
        self.decided = start is not None  # an explicit --start is the origin, SIMSTATs or not
        track.placed_by = "--start" if self.decided else None
        self.waiting: list[tuple[float, OdometryPose, TruePose | None, Sip]] = []

    def sip(self, t: float, pose: OdometryPose, true: TruePose | None, sip: Sip) -> None:
        if not self.decided:
            if true is not None:
                o = odometry_origin(true, pose.x_mm, pose.y_mm, pose.th_deg)
                self._decide((o.x_mm, o.y_mm, o.th_deg), "true pose")
            else:
                self.waiting.append((t, pose, true, sip))
                if len(self.waiting) >= SIMSTAT_WAIT_SIPS:
                    self.flush()
                return
        self._place(t, pose, true, sip)

    def flush(self) -> None:
        """No SIMSTAT came (soon enough): the start, else the fallback, places what waited."""
        if not self.decided:
            self._decide(self.fallback, "the map's start" if self.fallback is not None else None)

    def _decide(self, origin: MapPose | None, how: str | None) -> None:
        self.origin, self.decided, self.track.placed_by = origin, True, how
        waiting, self.waiting = self.waiting, []
        for item in waiting:
            self._place(*item)

    def _place(self, t: float, pose: OdometryPose, true: TruePose | None, sip: Sip) -> None:
        if (self.t_from is not None and t < self.t_from) or (self.t_to is not None and t > self.t_to):
            return
        track = self.track
        placed = _placed(self.origin, pose.x_mm, pose.y_mm, pose.th_deg)
        track.add_pose(t, *placed)
        track.sips += 1
        seen_from = placed
        if true is not None:
            if track.true is None:
                track.true = Track(model=track.model)
            seen_from = Placed(true.x_mm, true.y_mm, math.radians(true.th_deg))
            track.true.add_pose(t, *seen_from)
            track.apart_mm = max(track.apart_mm, math.hypot(placed.x - true.x_mm, placed.y - true.y_mm))
        for index, rng in sip.sonar:
            echo = self.model.sonar_echo(index, rng)
            if echo is not None:
                track.add_echo(t, *seen_from.to_world(*echo))


def _placed(origin: MapPose | None, x: float, y: float, th_deg: float) -> Placed:
    if origin is None:
        return Placed(x, y, math.radians(th_deg))
    ox, oy, oth = origin
    wx, wy = Placed(ox, oy, math.radians(oth)).to_world(x, y)
    return Placed(wx, wy, math.radians(th_deg + oth))
