"""The simulated robot's firmware as a sans-IO server state machine: bytes in, bytes out, time in.

Feed received bytes with `receive_data(data, now)`, call `advance(now)` no later than
`next_deadline()`, and write what `data_to_send()` returns. `now` is simulation time in seconds
(the servers scale wall time by `--speed`). Log lines for the operator collect in `log`.

What it does, compared with AMRISim (PROTOCOL.md §9):

* handshake SYNC0 → SYNC1 → SYNC2 strictly in order (a SYNC0 always restarts it), SYNC2 reply
  with the robot's name, class `Pioneer` and the model's subclass; no SIPs until OPEN. The
  session itself (handshake, OPEN, CLOSE, PULSE, the watchdog's clock) is the answering side's
  state machine, `protocol.server_session`; this module carries out what it reports;
* after OPEN one SIP per SIP cycle (the first answers the OPEN), type 0x33 while moving and 0x32
  when still (AMRISim: always 0x32), CONTROL carrying the heading set-point; ENCODER and IO
  streams after the SIP, SIMSTAT before it;
* sonar fired one disc per array per sonar cycle in the POLLING sequence; a SIP carries only the
  readings taken since the previous SIP, in firing order;
* a laser (`laser.py`) started by 35–38 or SIM_LRF_*: one complete scan per SIP cycle, after the
  SIP. To a simulator 35–38 are the old laser commands, not ADSEL and the gripper's;
* the robot is a body in its world: other robots of the same simulator bump into it and see it;
* **the watchdog is enforced**: no command for WATCHDOG ms and the wheels stop (the set-points are
  kept; the next command lets motion resume, as the manuals describe);
* RESET and MAINTENANCE reset the controller (a 0xFF packet, back to waiting for SYNC0) instead
  of aborting; unknown or malformed packets are counted and ignored.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass

from arosctl.protocol import server_packets as sp
from arosctl.protocol import server_session as ss
from arosctl.protocol.command_table import CommandSpec
from arosctl.protocol.config_packet import Config, encode_config
from arosctl.protocol.laser_mounts import laser_mount
from arosctl.protocol.models import RobotModel
from arosctl.protocol.packet import frame
from arosctl.protocol.sip import (
    FLAG_ESTOP,
    FLAG_MOTORS,
    SIP_MOVING,
    SIP_STOPPED,
    STALL_LEFT,
    STALL_RIGHT,
    TEMPERATURE_NONE,
    SipRaw,
    encode_sip,
)
from arosctl.sim.compat import AMRISIM, amrisim_config
from arosctl.sim.laser import SimulatedLaser
from arosctl.sim.physics import STEP_S, DiffDrive, DriveLimits, wrap_pi
from arosctl.sim.world import Body, World

SIP_CYCLE_S = 0.1
WATCHDOG_S = ss.WATCHDOG_S
SONAR_CYCLE_MS = 40
SONAR_MIN_MM, SONAR_MAX_MM = 100.0, 5000.0
TICKS_PER_MM = 66.0
# Other robots are looked for within sonar range plus what two robots at full speed can close in
# the time between two looks, so none is missed; between looks only these few are checked.
NEIGHBOURS_EVERY_S = 0.25
NEIGHBOUR_REACH_MM = SONAR_MAX_MM + 2 * 3000.0 * NEIGHBOURS_EVERY_S + 1000.0
RESET_PACKET = frame(b"\xff")
SIMSTAT_ODOM_ERROR = 1 << 2  # SIMSTAT flags: the odometry-error fields are valid
DEFAULT_NAME = "arosctl-sim"
SERIAL = "SIM"  # ARIA recognises a simulator by this serial number
MAX_SIP_READINGS = 48  # keeps a SIP's byte count below 200


@dataclass
class SimOptions:
    name: str = DEFAULT_NAME
    compat: str | None = None  # "amrisim": the vendor simulator's choices where it differs (`compat.py`)
    odometry_error: tuple[float, float, float] = (0.0, 0.0, 0.0)  # distance, sideways per mm, rotation
    close_link_on_close: bool = True  # AMRISim closes a TCP connection on CLOSE
    sonar_noise_mm: float = 2.0
    trans_max: float | None = None
    rot_max_deg: float | None = None
    map_file: str | None = None  # the map's file (absolute), said to each client at OPEN


class SimFirmware:
    def __init__(self, model: RobotModel, world: World, *, start: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 now: float = 0.0, seed: int | None = None, options: SimOptions | None = None) -> None:
        self.model, self.world = model, world
        self.options = options or SimOptions()
        self._amrisim = self.options.compat == AMRISIM
        self.start_pose = start
        self.start_reason = "given"  # why it starts there, in words (the factory says)
        self.rng = random.Random(seed)
        limits = DriveLimits(
            trans_max=float(self.options.trans_max or model.max_vel_mm_s),
            trans_accel=300.0, trans_decel=300.0,
            rot_max=math.radians(self.options.rot_max_deg or min(model.max_rvel_deg_s, 300)),
            rot_accel=math.radians(100.0), rot_decel=math.radians(100.0),
        )
        self.drive = DiffDrive(limits, start[0], start[1], math.radians(start[2]))
        self.radius = max(model.width_mm, model.length_mm) / 2.0
        self.drive.radius = self.radius
        self.drive.odometry_error = self.options.odometry_error
        world.bodies.append(self.drive)
        self._neighbours: list[Body] = []
        self._echoes: dict[int, tuple[tuple[float, ...], float | None]] = {}  # per transducer: (pose, range)
        self._neighbours_at = -math.inf
        self.laser = SimulatedLaser(laser_mount(model.subclass))
        self.log: list[str] = []
        self.on_exit: Callable[[int], None] | None = None
        self.said: list[bytes] = []
        self.bad_packets = 0
        self.unknown_commands = 0
        self.sips_sent = 0
        self.sent_log: list[bytes] | None = None  # set to a list to keep every packet sent (tests)
        self.estop_button = False  # the red STOP button on the robot (tests and --estop press it)
        self._t = now
        self._next_sip = now
        self.session = ss.ServerSession(ss.ServerIdentity(self.options.name, model.robot_class, model.subclass),
                                        simulator=True, now=now)
        self._battery_dv = 250.0 if model.subclass.startswith("powerbot") else 130.0
        self._battest = 0
        self._digout = 0xFF
        self._reset_session()
        self._arrays = self._default_sequences()

    # ---- the driver's interface -----------------------------------------------------------------

    def receive_data(self, data: bytes, now: float) -> list[ss.ServerEvent]:
        """Take a client's bytes; the session's events they made, each already carried out (a
        server reads `Closed` among them to hang up on a client that sent CLOSE)."""
        self.advance(now)
        self.session.receive_data(data, self._t)
        handled: list[ss.ServerEvent] = []
        while (event := self.session.next_event()) is not None:
            self._on_event(event)
            handled.append(event)
        return handled

    def data_to_send(self) -> bytes:
        return self.session.data_to_send()

    def next_deadline(self) -> float | None:
        """When `advance` next has something to send: the simulation step that carries the next
        SIP (time moves in whole steps, so never before the step after the current one; a driver
        that woke earlier would only find nothing to do, and spin until then)."""
        return max(self._next_sip, self._t + STEP_S) if self.is_open else None

    @property
    def time(self) -> float:
        """Simulated time, as far as the world has been computed."""
        return self._t

    def advance(self, now: float) -> None:
        """Run physics, sonar and the SIP timer up to `now`."""
        if not self.is_open and not self.drive.moving and now - self._t > 1.0:
            self._t = now - STEP_S  # nothing happens to an idle, closed robot: skip ahead
        while self._t + STEP_S <= now + 1e-9:
            self._t += STEP_S
            self._step(STEP_S)
            if self.is_open and self._t + 1e-9 >= self._next_sip:
                self._emit_cycle()
                self._next_sip += SIP_CYCLE_S
                if self._next_sip < self._t:  # fell behind (a paused process): don't burst
                    self._next_sip = self._t + SIP_CYCLE_S

    def client_gone(self) -> None:
        """The connection dropped without CLOSE: the next client starts a fresh handshake."""
        if self.session.connection_lost(self._t):
            self.log.append("client left without CLOSE; robot stopped, session reset")
        self.drive.stop()
        self._reset_session()

    @property
    def is_open(self) -> bool:
        return self.session.is_open

    @property
    def watchdog_tripped(self) -> bool:
        """True while the wheels are held because no command came for the watchdog time."""
        return self.session.watchdog_tripped

    @property
    def watchdog_s(self) -> float:
        return self.session.watchdog_s

    @property
    def pose(self) -> tuple[float, float, float]:
        """True pose: x mm, y mm, th deg."""
        return self.drive.x, self.drive.y, math.degrees(self.drive.th)

    # ---- state ----------------------------------------------------------------------------------

    def _reset_session(self) -> None:
        """What a new session starts with (the session's own phase is reset by the session)."""
        self._next_sip = self._t
        self.motors = False
        self._estop = False
        self._encoder_stream = self._io_stream = self._simstat_stream = False
        self._pending_readings: dict[int, int] = {}
        self._sonar_on = [True, True, True, True]
        self._bumpstall = 0
        self.sonar_cycle_ms = SONAR_CYCLE_MS
        self._next_fire = self._t
        self._sonar_cursor = [0, 0, 0, 0]
        self._vel2 = False
        self.laser.reset()

    def _default_sequences(self) -> list[list[int]]:
        arrays: list[list[int]] = [[], [], [], []]
        for index in self.model.transducers:
            arrays[min(index // 8, 3)].append(index)
        return arrays

    # ---- packets --------------------------------------------------------------------------------

    def _send(self, wire: bytes) -> None:
        self.session.send(wire)
        if self.sent_log is not None:
            self.sent_log.append(wire)

    def _on_event(self, event: ss.ServerEvent) -> None:
        if isinstance(event, ss.CommandReceived):
            handler = _HANDLERS.get(event.spec.name)
            if handler is None:
                self.log.append(f"accepted {event.spec.name} (not simulated)")
            else:
                handler(self, event.spec, event.argument, event.packet.payload)
        elif isinstance(event, ss.JunkIgnored):
            self.bad_packets += 1
        elif isinstance(event, ss.UnknownCommandReceived):
            self.unknown_commands += 1
            self.log.append(f"ignored unknown command {event.number}")
        elif isinstance(event, ss.Opened):
            self._on_open()
        elif isinstance(event, ss.Closed):
            self.log.append("CLOSE: session ended")
            self.drive.stop()
            self._reset_session()
        elif isinstance(event, ss.HandshakeCompleted):
            self.log.append("handshake complete")
        elif isinstance(event, ss.WatchdogReleased):
            self.log.append("watchdog: command received, motion may resume")

    def _on_open(self) -> None:
        self._next_fire = self._t
        self.log.append("OPEN: servers started")
        # The SIP clock starts at OPEN (§4: SIPs every cycle from OPEN on): the first cycle
        # answers the OPEN itself, with the last step's state, rather than at the next step.
        # A client's first question after OPEN is the robot's state, and it waits for it.
        self._emit_cycle()
        self._next_sip = self._t + SIP_CYCLE_S
        self._say_map()

    def _say_map(self) -> None:
        """SIM_MAP_CHANGED with the map's file, so that a client can draw and plan on the same map.
        PROTOCOL.md §7.1 has 0x66 sent unasked; AMRISim sends it when a map loads, and arosctl sim
        at OPEN as well: the map was not loaded at a client's command (user 1) and is loaded (status 1)."""
        if self.options.map_file and not self._amrisim:
            self._send(sp.encode_sim_map_changed(sp.SimMapChanged(1, 1, self.options.map_file)))

    # ---- per step and per SIP cycle -------------------------------------------------------------

    def _step(self, dt: float) -> None:
        if self.session.check_watchdog(self._t):
            self.log.append(f"watchdog: no command for {self.watchdog_s:.1f} s, wheels stopped")
        halted = not self.motors or self.session.watchdog_tripped
        if self._t - self._neighbours_at >= NEIGHBOURS_EVERY_S and len(self.world.bodies) > 1:
            self._neighbours = self.world.bodies_near(self.drive.x, self.drive.y, NEIGHBOUR_REACH_MM, self.drive)
            self._neighbours_at = self._t
        self.drive.step(dt, self.world, self.radius, halted=halted, estop=self._estop, bodies=self._neighbours)
        if self._estop and not self.drive.moving:
            self._estop = False
        used = 0.05 if self.motors else 0.01  # decivolts per minute
        self._battery_dv = max(110.0, self._battery_dv - used * dt / 60.0 * 10)
        if self.is_open and not self._amrisim:
            while self._t + 1e-9 >= self._next_fire:
                self._fire_sonar()
                self._next_fire += self.sonar_cycle_ms / 1000.0

    def _fire_sonar(self) -> None:
        for a, seq in enumerate(self._arrays):
            if not seq or not self._sonar_on[a]:
                continue
            index = seq[self._sonar_cursor[a] % len(seq)]
            self._sonar_cursor[a] += 1
            self._pending_readings.pop(index, None)
            self._pending_readings[index] = self._range_units(index)

    def _fire_every_sonar(self) -> None:
        """AMRISim's sonar: every transducer of the enabled sequences, once per SIP."""
        for a, seq in enumerate(self._arrays):
            if seq and self._sonar_on[a]:
                for index in dict.fromkeys(seq):
                    self._pending_readings[index] = self._range_units(index)

    def _range_units(self, index: int) -> int:
        pose = self.model.sonar_poses[index]
        d = self.drive
        c, s = math.cos(d.th), math.sin(d.th)
        x = d.x + pose.x_mm * c - pose.y_mm * s
        y = d.y + pose.x_mm * s + pose.y_mm * c
        heading = d.th + math.radians(pose.heading_deg)
        # Nothing moved since this transducer's last ping (the robot, the robots near): the same
        # echo, so a robot standing still costs no casts (the noise is drawn all the same).
        key = (d.x, d.y, d.th, *(v for b in self._neighbours for v in (b.x, b.y)))
        cached = self._echoes.get(index)
        if cached is not None and cached[0] == key:
            found = cached[1]
        elif self._amrisim:  # a single ray, as AMRISim casts it
            found = self.world.rays(x, y, (heading,), SONAR_MAX_MM, d)[0]
        else:
            found = self.world.sonar_range(x, y, heading, SONAR_MAX_MM, ignore=d, bodies=self._neighbours)
        self._echoes[index] = (key, found)
        mm = SONAR_MAX_MM if found is None else found + self.rng.gauss(0.0, self.options.sonar_noise_mm)
        mm = max(SONAR_MIN_MM, min(SONAR_MAX_MM, mm))
        return round(mm / self.model.range_conv)

    def _emit_cycle(self) -> None:
        if self._amrisim:
            self._fire_every_sonar()
        if self._simstat_stream:
            self._send(self._simstat())
        self._send(self._sip())
        self.sips_sent += 1
        if self.laser.on:
            self._send_scan()
        if self._encoder_stream:
            self._send(self._encoder())
        if self._io_stream:
            self._send(self._io())

    def _sip(self) -> bytes:
        m, d = self.model, self.drive
        half_diff = d.w / m.diff_conv  # (R − L)/2 in mm/s
        left, right = d.v - half_diff, d.v + half_diff
        per_unit = 2 * math.pi / m.angle_units_per_rev
        half_rev = m.angle_units_per_rev // 2
        th_units = round(d.odo_th / per_unit)
        th_units = (th_units + half_rev) % m.angle_units_per_rev - half_rev
        control = th_units
        if d.rot_mode == "head":
            control = (round(d.head_goal / per_unit) + half_rev) % m.angle_units_per_rev - half_rev
        stall = 0
        if d.stalled:
            stall |= STALL_LEFT | STALL_RIGHT
            if d.bump_front and m.front_bumpers:
                stall |= ((1 << m.num_front_bumpers) - 1) << 9
            if d.bump_rear and m.rear_bumpers:
                stall |= ((1 << m.num_rear_bumpers) - 1) << 1
        flags = FLAG_MOTORS if self.motors else 0
        for a, seq in enumerate(self._arrays):
            if seq and self._sonar_on[a]:
                flags |= 1 << (a + 1)
        if self.estop_button:
            flags |= FLAG_ESTOP
        readings = tuple(self._pending_readings.items())[:MAX_SIP_READINGS]
        self._pending_readings.clear()
        battery = self._battest or round(self._battery_dv)
        raw = SipRaw(
            type=SIP_MOVING if d.moving and not self._amrisim else SIP_STOPPED,
            x_raw=round(d.odo_x / m.dist_conv) & 0xFFFF,
            y_raw=round(d.odo_y / m.dist_conv) & 0xFFFF,
            th_raw=th_units,
            lvel_raw=_s16(left / m.vel_conv),
            rvel_raw=_s16(right / m.vel_conv),
            battery_raw=min(255, battery),
            stall_bumpers=stall,
            control_raw=control,
            flags=flags,
            compass_raw=0,
            sonar_count=len(readings),
            sonar_raw=readings,
            grip_state=0, anport=0, analog=0, digin=0xFF, digout=self._digout,
            battery_x10=battery, charge_state=0,
            rotvel_x10=_s16(math.degrees(d.w) * 10), fault_flags=0, latvel=0,
            temperature=TEMPERATURE_NONE, state_of_charge=0,
        )
        return encode_sip(raw)

    def _send_scan(self) -> None:
        d = self.drive
        ranges = self.laser.scan(self.world, d.x, d.y, d.th, d)
        odometry = (round(d.odo_x), round(d.odo_y), round(math.degrees(d.odo_th)))
        for wire in self.laser.packets(ranges, odometry, d.moving):
            self._send(wire)

    def _encoder(self) -> bytes:
        d = self.drive
        return sp.encode_encoder(_s32(d.travelled_left * TICKS_PER_MM), _s32(d.travelled_right * TICKS_PER_MM))

    def _io(self) -> bytes:
        return sp.encode_io((0xFF, 0xFF, 0xFF, 0xFF), (self._digout,), (0, 0, 0, 0, 0))

    def _simstat(self) -> bytes:
        d = self.drive
        ms = int(SIP_CYCLE_S * 1000)
        # Odometry error, as AMRISim reports it: flag bit 2 and the error rates × 1e7 (PROTOCOL.md
        # §7.8; what AMRISim puts in these fields is UNCERTAIN, the rates are what arosctl simulates).
        error = d.odometry_error
        flags = SIMSTAT_ODOM_ERROR if any(error) else 0
        ex, ey, eth = (_s32(v * 1e7) for v in error)
        stat = sp.SimStat(flags, ms, ms, ms, round(d.x), round(d.y), 0, round(math.degrees(d.th)),
                          0, 0, 0, -1, ex, ey, eth)
        return sp.encode_simstat(stat)

    def config(self) -> Config:
        m, lim = self.model, self.drive.limits
        if self._amrisim:
            return amrisim_config(m, self.options.name, SERIAL, int(SIP_CYCLE_S * 1000), int(self.watchdog_s * 1000))
        return Config(
            robot_type=m.robot_class, subtype=m.subclass, serial=SERIAL, rotveltop_deg_s=m.max_rvel_deg_s,
            transveltop_mm_s=m.max_vel_mm_s, rotacctop_deg_s2=300, transacctop_mm_s2=1000, pwmmax=400,
            name=self.options.name, sipcycle_ms=int(SIP_CYCLE_S * 1000), hasgripper=0,
            frontsonar=1 if m.sonar_num else 0, rearsonar=1 if m.sonar_num > 8 else 0, lowbattery_dv=110,
            watchdog_ms=int(self.watchdog_s * 1000), rotvelmax_deg_s=round(math.degrees(lim.rot_max)),
            transvelmax_mm_s=int(lim.trans_max), rotaccel_deg_s2=round(math.degrees(lim.rot_accel)),
            rotdecel_deg_s2=round(math.degrees(lim.rot_decel)), transaccel_mm_s2=int(lim.trans_accel),
            transdecel_mm_s2=int(lim.trans_decel),
            frontbumps=m.num_front_bumpers if m.front_bumpers else 0,
            rearbumps=m.num_rear_bumpers if m.rear_bumpers else 0,
            sonarcycle_ms=self.sonar_cycle_ms, autobaud=0, ticksmm=int(TICKS_PER_MM), shutdownvolts_dv=105,
            firmware_version="arosctl-sim",
        )

    # ---- command handlers (one per command; see _HANDLERS) --------------------------------------

    def _motion_allowed(self) -> bool:
        return not self._estop

    def h_enable(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        self.motors = arg == 1
        self.drive.stop()
        self.log.append(f"motors {'enabled' if self.motors else 'disabled'}")

    def h_vel(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int) and self._motion_allowed():
            self._cancel_vel2()
            self.drive.set_velocity(float(arg))

    def h_rvel(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int) and self._motion_allowed():
            self._cancel_vel2()
            self.drive.set_rotation(math.radians(arg))

    def h_move(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int) and self._motion_allowed():
            self._cancel_vel2()
            self.drive.move(float(arg))

    def h_head(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int) and self._motion_allowed():
            self._cancel_vel2()
            self.drive.head_to(math.radians(arg))

    def h_dhead(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int) and self._motion_allowed():
            self._cancel_vel2()
            self.drive.head_to(self.drive.odo_th + math.radians(arg))

    def h_dchead(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int) and self._motion_allowed():
            base = self.drive.head_goal if self.drive.rot_mode == "head" else self.drive.odo_th
            self._cancel_vel2()
            self.drive.head_to(base + math.radians(arg))

    def h_vel2(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, list) and self._motion_allowed():
            left, right = (v * self.model.vel2_divisor for v in arg)
            self.drive.set_velocity((left + right) / 2)
            self.drive.set_rotation((right - left) / 2 * self.model.diff_conv)
            self._vel2 = True

    def _cancel_vel2(self) -> None:
        if self._vel2:
            self._vel2 = False
            self.drive.stop()

    def h_stop(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        self.drive.stop()

    def h_estop(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        self.drive.stop()
        self._estop = True
        self.log.append("E-STOP")

    def h_seta(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int) and arg:
            if arg > 0:
                self.drive.limits.trans_accel = float(arg)
            else:
                self.drive.limits.trans_decel = float(-arg)

    def h_setra(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int) and arg:
            if arg > 0:
                self.drive.limits.rot_accel = math.radians(arg)
            else:
                self.drive.limits.rot_decel = math.radians(-arg)

    def h_setv(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int):
            self.drive.limits.trans_max = float(min(abs(arg), self.model.max_vel_mm_s))

    def h_setrv(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int):
            self.drive.limits.rot_max = math.radians(min(abs(arg), self.model.max_rvel_deg_s))

    def h_seto(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        d = self.drive
        d.odo_x = d.odo_y = d.odo_th = 0.0
        d.head_goal = 0.0

    def h_config(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if self._amrisim:
            self._send(encode_config(self.config()))  # AMRISim's length
        else:
            self._send(encode_config(self.config(), upto=None))

    def h_encoder(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        self._encoder_stream = isinstance(arg, int) and arg >= 2
        if arg == 1:
            self._send(self._encoder())

    def h_iorequest(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        self._io_stream = isinstance(arg, int) and arg >= 2
        if arg == 1:
            self._send(self._io())

    def h_sonar(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if not isinstance(arg, int):
            return
        on, array = bool(arg & 1), (arg >> 1) & 0x7
        targets = range(4) if array == 0 else [array - 1] if array <= 4 else []
        for a in targets:
            self._sonar_on[a] = on
        self.log.append(f"sonar {'on' if on else 'off'}" + (f" (array {array})" if array else ""))

    def h_polling(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        numbers = [n for n in (arg if isinstance(arg, list) else []) if 1 <= n <= 32]
        if not numbers:
            self._sonar_on = [False] * 4
            self.log.append("POLLING empty: sonar off")
            return
        for a in range(4):
            members = [n - 1 for n in numbers if (n - 1) // 8 == a and n - 1 < self.model.sonar_num]
            if members or any((n - 1) // 8 == a for n in numbers):
                self._arrays[a] = members[:16]
                self._sonar_cursor[a] = 0
        self.log.append(f"POLLING {', '.join(map(str, numbers))}")

    def h_sonarcycle(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int) and arg > 0:
            self.sonar_cycle_ms = arg

    def h_bumpstall(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int):
            self._bumpstall = arg

    def h_say(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        data = bytes(arg) if isinstance(arg, list) else b""
        self.said.append(data)
        total_ms = sum(data[i] * 20 for i in range(0, len(data) - 1, 2))
        self.log.append(f"SAY: {len(data) // 2} tone(s), {total_ms} ms")

    def h_digout(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, list):
            mask, bits = arg
            self._digout = (self._digout & ~mask | bits & mask) & 0xFF

    def h_battest(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int):
            self._battest = arg

    def h_sim_set_pose(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, list) and len(arg) == 3:
            self.drive.x, self.drive.y = float(arg[0]), float(arg[1])
            self.drive.th = wrap_pi(math.radians(arg[2]))
            self._neighbours_at = -math.inf  # somewhere else now: look for other robots again
            self.log.append(f"SIM_SET_POSE {arg[0]} {arg[1]} {arg[2]}")

    def h_sim_reset(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        d = self.drive
        d.x, d.y, d.th = self.start_pose[0], self.start_pose[1], math.radians(self.start_pose[2])
        d.odo_x = d.odo_y = d.odo_th = 0.0
        d.stop()
        self._neighbours_at = -math.inf
        self.log.append("SIM_RESET")

    def h_lrf_enable(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int):
            self.log.append(self.laser.set_mode(arg))

    def h_lrf_fov_start(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int):
            self.laser.set_fov_start(arg)

    def h_lrf_fov_end(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int):
            self.laser.set_fov_end(arg)

    def h_lrf_res(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if isinstance(arg, int):
            self.laser.set_resolution(arg)  # hundredths of a degree, as AMRISim reads it (PROTOCOL.md DISAGREE 14)

    def h_sim_stat(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        self._simstat_stream = arg == 2
        if arg == 1:
            self._send(self._simstat())

    def h_sim_ctrl(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        if arg == 6:
            from arosctl import __version__

            self._send(sp.encode_siminfo(sp.SimInfo("arosctl-sim", __version__, 0, ())))
        else:
            self.log.append(f"SIM_CTRL {arg} (not simulated)")

    def h_sim_message(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        self.log.append(f"message: {arg}")

    def h_sim_exit(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        self.log.append(f"SIM_EXIT {arg}")
        if self.on_exit is not None:
            self.on_exit(arg if isinstance(arg, int) else 0)

    def h_reset(self, spec: CommandSpec, arg: object, payload: bytes) -> None:
        self.log.append(f"{spec.name}: controller reset")
        self.drive.stop()
        self.session.reset(f"{spec.name}: controller reset")
        self._reset_session()
        self._send(RESET_PACKET)


def _s16(v: float) -> int:
    return max(-32768, min(32767, round(v)))


def _s32(v: float) -> int:
    return max(-(2**31), min(2**31 - 1, round(v)))


Handler = Callable[[SimFirmware, CommandSpec, object, bytes], None]
_HANDLERS: dict[str, Handler] = {
    "ENABLE": SimFirmware.h_enable, "VEL": SimFirmware.h_vel, "RVEL": SimFirmware.h_rvel,
    "ROTATE": SimFirmware.h_rvel, "MOVE": SimFirmware.h_move, "HEAD": SimFirmware.h_head,
    "DHEAD": SimFirmware.h_dhead, "DCHEAD": SimFirmware.h_dchead, "VEL2": SimFirmware.h_vel2,
    "STOP": SimFirmware.h_stop, "ESTOP": SimFirmware.h_estop, "QSTOP": SimFirmware.h_estop,
    "SETA": SimFirmware.h_seta, "SETRA": SimFirmware.h_setra, "SETV": SimFirmware.h_setv,
    "SETRV": SimFirmware.h_setrv, "SETO": SimFirmware.h_seto, "CONFIG": SimFirmware.h_config,
    "ENCODER": SimFirmware.h_encoder, "IOREQUEST": SimFirmware.h_iorequest, "SONAR": SimFirmware.h_sonar,
    "POLLING": SimFirmware.h_polling, "SONARCYCLE": SimFirmware.h_sonarcycle,
    "BUMPSTALL": SimFirmware.h_bumpstall, "SAY": SimFirmware.h_say, "DIGOUT": SimFirmware.h_digout,
    "BATTEST": SimFirmware.h_battest, "SIM_SET_POSE": SimFirmware.h_sim_set_pose,
    "SIM_RESET": SimFirmware.h_sim_reset, "SIM_LRF_ENABLE": SimFirmware.h_lrf_enable,
    "SIM_LRF_SET_FOV_START": SimFirmware.h_lrf_fov_start, "SIM_LRF_SET_FOV_END": SimFirmware.h_lrf_fov_end,
    "SIM_LRF_SET_RES": SimFirmware.h_lrf_res, "SIM_LASER_ENABLE": SimFirmware.h_lrf_enable,
    "SIM_LASER_FOV_START": SimFirmware.h_lrf_fov_start, "SIM_LASER_FOV_END": SimFirmware.h_lrf_fov_end,
    "SIM_LASER_RES": SimFirmware.h_lrf_res, "SIM_STAT": SimFirmware.h_sim_stat, "SIM_CTRL": SimFirmware.h_sim_ctrl,
    "SIM_MESSAGE": SimFirmware.h_sim_message, "SIM_EXIT": SimFirmware.h_sim_exit,
    "RESET": SimFirmware.h_reset, "MAINTENANCE": SimFirmware.h_reset,
}
