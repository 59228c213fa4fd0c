"""A robot's track from recorded traffic: poses from the SIPs' odometry and where the sonar echoed.

`read_track` takes capture events (`io.records.capture_events`, any format `sniff` reads) and
integrates every SIP's position as the client library does (`protocol.odometry`), with the robot
model from the SYNC2 reply (or the one given). Times are seconds from the first packet.

Placed on a map, by the first of these the capture allows:

* its SIMSTATs (a simulator's true pose, recorded before each SIP): the odometry path is put
  where the first true pose says, and the true path is kept beside it (`true_x`, `true_y`); the
  sonar returns are placed from the true pose, where the simulator really fired them;
* `start`: the pose of the **odometry origin** on the map (the odometry's 0, 0, 0), so that a
  capture that begins mid-session lands where the robot had driven to by then;
* `fallback_start` (a map's RobotHome or Dock): the same, when nothing better is known.

A SIM_MAP_CHANGED in the capture names the simulator's map (`map_file`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

from arosctl.io.records import CaptureEvent
from arosctl.maps import Placed, Pose
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import DEFAULT_MODEL, RobotModel, get_model, model_for_subclass
from arosctl.protocol.odometry import Odometry
from arosctl.protocol.odometry import Pose as OdometryPose
from arosctl.protocol.packet import Packet
from arosctl.protocol.server_packets import Sync2
from arosctl.protocol.sim_status import SimMapChanged, SimStat, TruePose, odometry_origin
from arosctl.protocol.sip import Sip

PATHS_DIFFER_MM = 50.0  # the true and odometry paths farther apart than this somewhere: both are drawn


@dataclass
class Track:
    t: list[float] = field(default_factory=list)  # seconds from the first packet
    x: list[float] = field(default_factory=list)  # mm, in the map's frame when one was given
    y: list[float] = field(default_factory=list)
    th: list[float] = field(default_factory=list)  # radians
    sonar: list[tuple[float, float, float]] = field(default_factory=list)  # t, x mm, y mm
    model: RobotModel | None = None
    sips: int = 0

    true_x: list[float] = field(default_factory=list)  # mm: a simulator's true path (SIMSTAT), when recorded
    true_y: list[float] = field(default_factory=list)
    true_at: list[int] = field(default_factory=list)  # the index in x, y of the SIP each true point came with
    placed_by: str | None = None  # "true pose", "--start", "the map's start", or None (odometry's own frame)
    map_file: str | None = None  # the simulator's map, as its SIM_MAP_CHANGED named it

    @property
    def length_mm(self) -> float:
        steps = zip(self.x, self.y, self.x[1:], self.y[1:], strict=False)
        return sum(math.hypot(x1 - x0, y1 - y0) for x0, y0, x1, y1 in steps)

    def extent(self) -> tuple[float, float, float, float]:
        return (min(self.x), min(self.y), max(self.x), max(self.y))

    @property
    def paths_differ(self) -> bool:
        """The true path is recorded and somewhere more than PATHS_DIFFER_MM off the odometry path."""
        return any(math.hypot(self.x[i] - a, self.y[i] - b) > PATHS_DIFFER_MM
                   for i, a, b in zip(self.true_at, self.true_x, self.true_y, strict=True))


class _Sample:
    __slots__ = ("pose", "sip", "t", "true")

    def __init__(self, t: float, pose: OdometryPose, true: TruePose | None, sip: Sip) -> None:
        self.t, self.pose, self.true, self.sip = t, pose, true, sip


def read_track(events: Iterable[CaptureEvent], *, model: str | None = None, start: Pose | None = None,
               fallback_start: Pose | None = None, t_from: float | None = None, t_to: float | None = None) -> Track:
    forced = get_model(model) if model else None
    current = forced or get_model(DEFAULT_MODEL)
    odometry = Odometry(current)
    track = Track(model=current)
    samples: list[_Sample] = []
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
                current = track.model = found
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
        samples.append(_Sample(ev.t - t0, odometry.update(decoded.raw), true, decoded))
        true = None
    origin = _origin(track, samples, start, fallback_start)
    for sample in samples:
        t = sample.t
        if (t_from is not None and t < t_from) or (t_to is not None and t > t_to):
            continue
        p = sample.pose
        placed = _placed(origin, p.x_mm, p.y_mm, p.th_deg)
        track.t.append(t)
        track.x.append(placed.x)
        track.y.append(placed.y)
        track.th.append(placed.th)
        track.sips += 1
        seen_from = placed
        if sample.true is not None:
            track.true_x.append(sample.true.x_mm)
            track.true_y.append(sample.true.y_mm)
            track.true_at.append(track.sips - 1)
            seen_from = Placed(sample.true.x_mm, sample.true.y_mm, math.radians(sample.true.th_deg))
        for index, rng in sample.sip.sonar:
            echo = current.sonar_echo(index, rng)
            if echo is not None:
                track.sonar.append((t, *seen_from.to_world(*echo)))
    return track


def _origin(track: Track, samples: list[_Sample], start: Pose | None, fallback: Pose | None) -> Pose | None:
    """The odometry origin's pose on the map (None: the odometry's own frame), and say how found."""
    first = next((s for s in samples if s.true is not None), None)
    if first is not None and start is None:
        assert first.true is not None
        o = odometry_origin(first.true, first.pose.x_mm, first.pose.y_mm, first.pose.th_deg)
        track.placed_by = "true pose"
        return (o.x_mm, o.y_mm, o.th_deg)
    if start is not None:
        track.placed_by = "--start"
        return start
    if fallback is not None:
        track.placed_by = "the map's start"
    return fallback


def _placed(origin: Pose | None, x: float, y: float, th_deg: float) -> Placed:
    if origin is None:
        return Placed(x, y, math.radians(th_deg))
    ox, oy, oth = origin
    wx, wy = Placed(ox, oy, math.radians(oth)).to_world(x, y)
    return Placed(wx, wy, math.radians(th_deg + oth))
