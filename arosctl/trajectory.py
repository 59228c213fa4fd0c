"""A robot's track from recorded traffic: poses from the SIPs' odometry and where the sonar echoed.

`read_track` takes capture events (`io.records.capture_events`, any format `sniff` reads) and
integrates every SIP's position as the client library does (`protocol.odometry`), with the robot
model from the SYNC2 reply (or the one given). Times are seconds from the first packet. With a
start pose the whole track is moved onto a map: the first SIP's pose becomes that pose.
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


@dataclass
class Track:
    t: list[float] = field(default_factory=list)  # seconds from the first packet
    x: list[float] = field(default_factory=list)  # mm, in the map's frame when one was given
    y: list[float] = field(default_factory=list)
    th: list[float] = field(default_factory=list)  # radians
    sonar: list[tuple[float, float, float]] = field(default_factory=list)  # t, x mm, y mm
    model: RobotModel | None = None
    sips: int = 0

    @property
    def length_mm(self) -> float:
        steps = zip(self.x, self.y, self.x[1:], self.y[1:], strict=False)
        return sum(math.hypot(x1 - x0, y1 - y0) for x0, y0, x1, y1 in steps)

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
        x, y, th = placed
        track.t.append(t)
        track.x.append(x)
        track.y.append(y)
        track.th.append(th)
        track.sips += 1
        for index, rng in decoded.sonar:
            echo = current.sonar_echo(index, rng)
            if echo is not None:
                track.sonar.append((t, *placed.to_world(*echo)))
    return track
