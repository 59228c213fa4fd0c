"""Differential-drive motion the way the firmware controls it.

Two independent channels, each in velocity or position mode: translation (VEL, or MOVE's
distance) and rotation (RVEL/ROTATE, or HEAD/DHEAD/DCHEAD's heading). Each approaches its target
at the configured acceleration and deceleration (SETA/SETRA), never beyond the maximum velocity
(SETV/SETRV); position modes brake so as to stop on the goal (v = √(2·a·d)). VEL2 sets both
channels from the two wheel speeds. Motion is integrated in fixed steps and blocked by the world:
a step that would touch a wall or map point, or move into another robot (a `World` body), is
not taken, and the wheels report a stall (with the bumpers on the side it was going). The
odometry integrates the same motion, exactly unless an odometry error is set.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from arosctl.sim.world import Body, World

STEP_S = 0.01
HEADING_TOLERANCE = math.radians(0.5)
DISTANCE_TOLERANCE_MM = 1.0


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass
class DriveLimits:
    trans_max: float  # mm/s
    trans_accel: float  # mm/s²
    trans_decel: float
    rot_max: float  # rad/s
    rot_accel: float  # rad/s²
    rot_decel: float
    estop_trans_decel: float = 2000.0
    estop_rot_decel: float = math.radians(600)


class DiffDrive:
    def __init__(self, limits: DriveLimits, x: float = 0.0, y: float = 0.0, th: float = 0.0) -> None:
        self.limits = limits
        self.x, self.y, self.th = x, y, th  # true pose in the world (mm, rad)
        self.odo_x = self.odo_y = self.odo_th = 0.0  # what the encoders integrate
        self.v = 0.0  # mm/s
        self.w = 0.0  # rad/s
        self.trans_mode = "vel"
        self.v_set = 0.0
        self.move_left = 0.0  # mm still to go in MOVE mode
        self.rot_mode = "vel"
        self.w_set = 0.0
        self.head_goal = 0.0  # rad, in the odometry frame
        self.stalled = False
        self.bump_front = False
        self.bump_rear = False
        self.travelled_left = 0.0  # wheel paths (mm) for the encoder packet
        self.travelled_right = 0.0
        self.radius = 0.0  # the footprint, as a body other robots bump into (set by the firmware)
        # Simulated odometry error, as ratios: distance (x), sideways drift per mm (y), rotation (th).
        self.odometry_error = (0.0, 0.0, 0.0)

    # ---- commands -------------------------------------------------------------------------------

    def set_velocity(self, v: float) -> None:
        self.trans_mode, self.v_set = "vel", max(-self.limits.trans_max, min(self.limits.trans_max, v))

    def move(self, distance: float) -> None:
        self.trans_mode, self.move_left = "pos", distance

    def set_rotation(self, w: float) -> None:
        self.rot_mode, self.w_set = "vel", max(-self.limits.rot_max, min(self.limits.rot_max, w))

    def head_to(self, heading: float) -> None:
        self.rot_mode, self.head_goal = "head", wrap_pi(heading)

    def stop(self) -> None:
        self.set_velocity(0.0)
        self.set_rotation(0.0)

    @property
    def moving(self) -> bool:
        return abs(self.v) > 1e-6 or abs(self.w) > 1e-6

    # ---- integration ----------------------------------------------------------------------------

    def step(self, dt: float, world: World, radius: float, *, halted: bool, estop: bool,
             bodies: Sequence[Body] | None = None) -> None:
        """Advance `dt` seconds. `halted`: motors off or watchdog tripped (targets forced to 0).
        `bodies`: the other robots that could be reached (default: all of the world's)."""
        lim = self.limits
        v_target, w_target = self._targets()
        if halted or estop:
            v_target = w_target = 0.0
        t_dec = lim.estop_trans_decel if estop else lim.trans_decel
        r_dec = lim.estop_rot_decel if estop else lim.rot_decel
        self.v = _approach(self.v, v_target, lim.trans_accel, t_dec, dt)
        self.w = _approach(self.w, w_target, lim.rot_accel, r_dec, dt)
        if self.trans_mode == "pos" and self.move_left * self.v > 0 and abs(self.v * dt) > abs(self.move_left):
            self.v = self.move_left / dt  # the last step lands on the goal instead of overshooting it
        if self.rot_mode == "head":
            err = wrap_pi(self.head_goal - self.odo_th)
            if err * self.w > 0 and abs(self.w * dt) > abs(err):
                self.w = err / dt
        dth = self.w * dt
        ds = self.v * dt
        mid = self.th + dth / 2
        nx, ny = self.x + ds * math.cos(mid), self.y + ds * math.sin(mid)
        if ds and (world.collides(nx, ny, radius) or world.body_in_way(self.x, self.y, nx, ny, radius, self, bodies)):
            self.stalled = True
            self.bump_front, self.bump_rear = ds > 0, ds < 0
            self.v = 0.0
            ds = 0.0
            if self.trans_mode == "pos":
                self.move_left = 0.0
        else:
            if ds:
                self.stalled = self.bump_front = self.bump_rear = False
            self.x, self.y = nx, ny
        self.th = wrap_pi(self.th + dth)
        ex, ey, eth = self.odometry_error
        ods, odth = ds * (1.0 + ex), dth * (1.0 + eth)
        omid = self.odo_th + odth / 2
        self.odo_x += ods * math.cos(omid) - ds * ey * math.sin(omid)
        self.odo_y += ods * math.sin(omid) + ds * ey * math.cos(omid)
        self.odo_th = wrap_pi(self.odo_th + odth)
        if self.trans_mode == "pos":
            self.move_left -= ds
            if abs(self.move_left) < 1e-6:
                self.v = 0.0  # arrived: the profile brought the speed down to this last step
        if self.rot_mode == "head" and abs(wrap_pi(self.head_goal - self.odo_th)) < 1e-9:
            self.w = 0.0
        half_track = radius  # only the difference matters for the encoder packet
        self.travelled_left += ds - dth * half_track
        self.travelled_right += ds + dth * half_track

    def _targets(self) -> tuple[float, float]:
        lim = self.limits
        if self.trans_mode == "pos":
            left = self.move_left
            if abs(left) <= DISTANCE_TOLERANCE_MM and abs(self.v) < lim.trans_decel * STEP_S * 2:
                self.move_left = 0.0
                v_target = 0.0
            else:
                v_target = math.copysign(min(lim.trans_max, math.sqrt(2 * lim.trans_decel * abs(left))), left)
        else:
            v_target = self.v_set
        if self.rot_mode == "head":
            err = wrap_pi(self.head_goal - self.odo_th)
            if abs(err) <= HEADING_TOLERANCE and abs(self.w) < lim.rot_decel * STEP_S * 2:
                w_target = 0.0
                self.w = 0.0
            else:
                w_target = math.copysign(min(lim.rot_max, math.sqrt(2 * lim.rot_decel * abs(err))), err)
        else:
            w_target = self.w_set
        return v_target, w_target


def _approach(current: float, target: float, accel: float, decel: float, dt: float) -> float:
    speeding_up = target * current >= 0 and abs(target) > abs(current)
    rate = accel if speeding_up else decel
    delta = target - current
    limit = rate * dt
    if abs(delta) <= limit:
        return target
    return current + math.copysign(limit, delta)
