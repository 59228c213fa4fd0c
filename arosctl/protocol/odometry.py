"""Dead-reckoned pose across SIPs (PROTOCOL.md §7.2.1).

XPOS/YPOS are 15-bit counters that wrap (AMRISim even wraps at 16 bits internally; the mask
handles both). Per SIP, ARIA takes `d = cur − prev`, corrects a jump of more than 0x1000 units by
±0x8000, scales by DistConvFactor and accumulates — so the pose is unbounded although the wire
values are not. The first SIP only initialises `prev`; where it starts the pose, its counters are
read as signed 15-bit numbers: a robot 300 mm behind its origin is at −300 mm, not at +32 468 mm
(the counters start at 0 when the robot powers up, so a value near 0x7FFF is a small step back).

Heading: ARIA differences THPOS without wrapping and uses AngleConvFactor 0.00153, which adds
≈0.9° of error at every ±2048 wrap. We report THPOS · 360/4096 (exact) as the absolute heading
and wrap dθ into [−2048, 2047] units when counting turns, as the reference recommends.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from arosctl.protocol.models import RobotModel
from arosctl.protocol.sip import POSITION_MASK, SipRaw

WRAP = 0x8000
JUMP = 0x1000


def signed_position(raw: int) -> int:
    """A 15-bit position counter as a signed number of units (−0x4000 … 0x3FFF)."""
    v = raw & POSITION_MASK
    return v - WRAP if v >= WRAP // 2 else v


def wrap_delta(cur: int, prev: int) -> int:
    """Units moved between two 15-bit position readings (ARIA's rule)."""
    d = (cur & POSITION_MASK) - (prev & POSITION_MASK)
    if d > JUMP:
        d -= WRAP
    elif d < -JUMP:
        d += WRAP
    return d


def wrap_angle_units(d: int, per_rev: int) -> int:
    half = per_rev // 2
    return (d + half) % per_rev - half


class Pose(NamedTuple):
    x_mm: float
    y_mm: float
    th_deg: float  # absolute heading, [−180, 180)
    distance_mm: float  # path length travelled since the first SIP
    turned_deg: float  # signed total rotation since the first SIP


class Odometry:
    """Accumulates SIP positions into an unbounded pose."""

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        self._prev: tuple[int, int, int] | None = None
        self._x = self._y = self._dist = self._turned = 0.0
        self._th = 0.0
        self._x0 = self._y0 = 0.0

    def reset(self) -> None:
        self._prev = None
        self._x = self._y = self._dist = self._turned = 0.0

    def update(self, raw: SipRaw) -> Pose:
        m = self.model
        th = raw.th_raw * m.heading_deg_per_unit
        self._th = (th + 180.0) % 360.0 - 180.0
        if self._prev is None:
            self._x = signed_position(raw.x_raw) * m.dist_conv
            self._y = signed_position(raw.y_raw) * m.dist_conv
        else:
            px, py, pth = self._prev
            dx = wrap_delta(raw.x_raw, px) * m.dist_conv
            dy = wrap_delta(raw.y_raw, py) * m.dist_conv
            self._x += dx
            self._y += dy
            self._dist += math.hypot(dx, dy)
            dth = wrap_angle_units(raw.th_raw - pth, m.angle_units_per_rev)
            self._turned += dth * m.heading_deg_per_unit
        self._prev = (raw.x_raw, raw.y_raw, raw.th_raw)
        return self.pose

    @property
    def pose(self) -> Pose:
        return Pose(self._x, self._y, self._th, self._dist, self._turned)
