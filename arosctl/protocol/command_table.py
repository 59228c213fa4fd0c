"""Every client command of PROTOCOL.md §6.1, §6.9 and §6.10, as data.

Each row gives the number, the canonical (ARIA-style) name and aliases, the argument kind and the
range a value must lie in, units, a one-line meaning, the firmware that introduced it and what
AMRISim/MobileSim does with it. The encoder (`commands.py`), `send`, the shell's completion, the
simulator and `sniff` all read this one table.

Numbers 0, 1 and 2 are two commands each: SYNC0/1/2 during the handshake, PULSE/OPEN/CLOSE once
connected (`lookup_number` takes the session phase into account). Numbers 35–38 are ADSEL and
the gripper's commands to firmware, but the old simulator laser commands to a simulator
(`SIMULATOR_LASER`; `lookup_number(..., simulator=True)`).

Ranges: signed arguments default to ±32767 (§4.2: −32768 is ARIA's wrap-around edge case and is
refused); narrower ranges where the meaning defines them (ENABLE 0/1, BUMPSTALL 0–3, baud codes
0–4, …). Where the manuals disagree (GETAUX 200 vs 253 bytes) the wider documented limit is used.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from enum import Enum
from typing import NamedTuple

from arosctl.protocol.errors import BadArgument, UnknownCommand

INT_RANGE = (-32767, 32767)
UINT_RANGE = (0, 65535)
# §2.1: keep strings ≤ 194 bytes so that even ARIA's NUL-terminated form stays within N ≤ 200.
MAX_STRING = 194
SAY_MAX_PAIRS = 20
POLLING_MAX_PER_ARRAY = 16


class ArgKind(Enum):
    NONE = "none"
    INT = "int"  # signed 16-bit, sign/magnitude
    UINT = "uint"  # non-negative up to 65535
    TWO_BYTES = "two_bytes"  # high byte, low byte (§4.3)
    STRING = "str"  # text, length-prefixed
    BYTES = "bytes"  # binary values, length-prefixed (SAY, POLLING)
    POSE = "pose"  # SIM_SET_POSE: x, y, th as int32
    RAW = "raw"  # format not established: bytes after the command byte, verbatim


class Support(Enum):
    """What AMRISim/MobileSim does with a command (§6.1 last column, §9)."""

    YES = "implemented"
    PARTIAL = "partial"
    IGNORED = "ignored"
    ABORTS = "aborts the simulator"


Validator = Callable[[bytes], str | None]


class CommandSpec(NamedTuple):
    """One row of the table (an immutable NamedTuple: cheap to build at import, as start-up matters)."""

    number: int
    name: str
    arg: ArgKind
    meaning: str
    firmware: str = ""
    amrisim: Support = Support.IGNORED
    aliases: tuple[str, ...] = ()
    range: tuple[int, int] = INT_RANGE
    units: str = ""
    optional_int: tuple[int, int] | None = None  # a no-argument command that also takes an int
    hi_name: str = "high"
    lo_name: str = "low"
    hi_range: tuple[int, int] = (0, 255)
    lo_range: tuple[int, int] = (0, 255)
    max_len: int = MAX_STRING
    validate: Validator | None = None
    handshake: bool = False  # SYNC0/1/2: only meaningful before the session is open
    moves: bool = False  # can set the robot in motion
    dangerous: bool = False  # resets the controller or aborts a simulator

    def usage(self) -> str:
        """One-line argument description, for errors and help."""
        k = self.arg
        if k is ArgKind.NONE:
            if self.optional_int is not None:
                lo, hi = self.optional_int
                return f"usage: {self.name} [INT {lo}…{hi}]"
            return f"usage: {self.name} (no argument)"
        if k in (ArgKind.INT, ArgKind.UINT):
            lo, hi = self.range
            return f"usage: {self.name} INT ({lo}…{hi}{' ' + self.units if self.units else ''})"
        if k is ArgKind.TWO_BYTES:
            return (
                f"usage: {self.name} {self.hi_name.upper()} {self.lo_name.upper()} "
                f"({self.hi_range[0]}…{self.hi_range[1]}, {self.lo_range[0]}…{self.lo_range[1]})"
            )
        if k is ArgKind.STRING:
            return f"usage: {self.name} TEXT (at most {self.max_len} characters)"
        if k is ArgKind.BYTES:
            return f"usage: {self.name} BYTE [BYTE…] (at most {self.max_len} bytes)"
        if k is ArgKind.POSE:
            return f"usage: {self.name} X_MM Y_MM TH_DEG"
        return f"usage: {self.name} [BYTE…] (raw argument bytes)"

    @property
    def names(self) -> tuple[str, ...]:
        return (self.name, *self.aliases)


def _say_problem(data: bytes) -> str | None:
    if len(data) % 2:
        return "tones come in (duration, tone) pairs: give an even number of bytes"
    if len(data) > 2 * SAY_MAX_PAIRS:
        return f"at most {SAY_MAX_PAIRS} (duration, tone) pairs per packet"
    return None


def _polling_problem(data: bytes) -> str | None:
    per_array = [0, 0, 0, 0]
    for n in data:
        if not 1 <= n <= 32:
            return f"sonar number {n} is not 1…32 (POLLING numbers are 1-based)"
        per_array[(n - 1) // 8] += 1
    if max(per_array) > POLLING_MAX_PER_ARRAY:
        return f"at most {POLLING_MAX_PER_ARRAY} entries per sonar array"
    return None


N, I, U, T, S, B = ArgKind.NONE, ArgKind.INT, ArgKind.UINT, ArgKind.TWO_BYTES, ArgKind.STRING, ArgKind.BYTES  # noqa: E741 (table shorthand)
Y, P, X, A = Support.YES, Support.PARTIAL, Support.IGNORED, Support.ABORTS
ONOFF = (0, 1)
REQUEST = (0, 2)  # 0 stop, 1 one packet, 2 continuous
STREAM = (0, 32767)  # 0 stop, 1 one, ≥ 2 continuous
BAUD = (0, 4)
ANGLE = (-360, 360)

C = CommandSpec
COMMANDS: tuple[CommandSpec, ...] = (
    C(0, "SYNC0", N, "handshake step 0 (before connection)", "all", Y, handshake=True),
    C(1, "SYNC1", N, "handshake step 1", "all", Y, handshake=True),
    C(2, "SYNC2", N, "handshake step 2; the reply carries name, class and subclass", "all", Y, handshake=True),
    C(0, "PULSE", N, "no-op that resets the robot's watchdog", "AROS 1.0, P2OS 1.0, PSOS 3.x", Y),
    C(1, "OPEN", N, "start the servers and the SIP stream", "all", Y, optional_int=ONOFF),
    C(2, "CLOSE", N, "stop the servers and end the session", "all", Y, optional_int=ONOFF),
    C(3, "POLLING", B, "sonar firing sequence (1-based sonar numbers)", "AROS 1.0, P2OS 1.0, PSOS 3.9", X,
      max_len=64, validate=_polling_problem),
    C(4, "ENABLE", I, "1 enables the motors, 0 disables them", "AROS/P2OS 1.0", Y, range=ONOFF),
    C(5, "SETA", I, "translational acceleration (>0) or deceleration (<0)", "AROS/P2OS 1.0", Y, units="mm/s²"),
    C(6, "SETV", I, "maximum translational velocity (also MOVE speed)", "AROS/P2OS 1.0, PSOS 4.8", Y,
      range=(0, 32767), units="mm/s"),
    C(7, "SETO", N, "reset the odometry origin to 0,0,0", "all", Y),
    C(8, "MOVE", I, "translate by ± distance (position mode)", "AROS/P2OS 1.0", Y, units="mm", moves=True),
    C(9, "ROTATE", I, "rotate at ± velocity, + = counter-clockwise", "AROS/P2OS 1.0", Y, units="deg/s", moves=True),
    C(10, "SETRV", I, "maximum rotational velocity (also HEAD/DHEAD turn speed)", "AROS/P2OS 1.0, PSOS 4.8", Y,
      range=(0, 32767), units="deg/s"),
    C(11, "VEL", I, "translational velocity, + = forward", "all", Y, units="mm/s", moves=True),
    C(12, "HEAD", I, "turn to an absolute heading, + = counter-clockwise", "AROS/P2OS 1.0, PSOS 4.2", Y,
      range=ANGLE, units="deg", moves=True),
    C(13, "DHEAD", I, "turn relative to the current heading", "all", Y, range=ANGLE, units="deg", moves=True),
    C(15, "SAY", B, "buzzer tune: (duration ×20 ms, tone) pairs", "AROS/P2OS 1.0, PSOS 4.2", X,
      max_len=2 * SAY_MAX_PAIRS, validate=_say_problem),
    C(17, "JOYINFO", I, "0 stop, 1 one, 2 continuous joystick packets (0xF8)", "P2OS/AROS", X,
      aliases=("JOYREQUEST",), range=REQUEST),
    C(18, "CONFIG", N, "request one CONFIG packet (0x20)", "P2OS 1.4, AROS 1.0", Y, optional_int=ONOFF),
    C(19, "ENCODER", I, "0 stop, 1 one, ≥2 continuous ENCODER packets (0x90)", "P2OS 1.4, AROS/ARCOS", X,
      range=STREAM),
    C(20, "SETRVDIR", I, "max rotational velocity per direction: + ccw limit, − cw limit", "ARCOS", X,
      units="deg/s"),
    C(21, "RVEL", I, "rotational velocity, + = counter-clockwise", "all", Y, units="deg/s", moves=True),
    C(22, "DCHEAD", I, "heading set-point relative to the last set-point", "P2OS/AROS", X, range=ANGLE,
      units="deg", moves=True),
    C(23, "SETRA", I, "rotational acceleration (>0) or deceleration (<0)", "P2OS/AROS", Y, units="deg/s²"),
    C(25, "SHUTDOWN", I, "0 cancel, 1 simulate low power, 2 start computer shutdown", "AROS 1.6", X, range=(0, 2)),
    C(26, "IMUREQUEST", I, "0 stop, 1 one, 2 continuous IMU packets (0x9A)", "Seekur", X,
      aliases=("SEEKURIMU",), range=REQUEST),
    C(28, "SONAR", I, "1 all sonar on, 0 off; ARCOS: bit 0 on/off, bits 1–3 array number", "P2OS 1.0+", P,
      range=(0, 15)),
    C(29, "STOP", N, "stop; motors stay enabled", "P2OS 1.0+", Y, optional_int=(0, 0)),
    C(30, "DIGOUT", T, "set digital outputs: mask of bits to change, new values", "P2OS 1.2, PSOS 4.2", Y,
      hi_name="mask", lo_name="bits"),
    C(31, "SETPBIOPORT", T, "power/IO port switch: port number, 1 on / 0 off", "PatrolBot-era", X,
      hi_name="port", lo_name="state", lo_range=ONOFF),
    C(32, "VEL2", T, "independent wheel velocities, signed units of Vel2Divisor (20 mm/s)", "AROS 1.1, P2OS", Y,
      hi_name="left", lo_name="right", hi_range=(-127, 127), lo_range=(-127, 127), moves=True),
    C(33, "GRIPPER", I, "gripper command (1 open … 17 carry)", "AROS/P2OS 1.0", X, range=(0, 255)),
    C(35, "ADSEL", I, "select the analog port reported in the SIP", "AROS/P2OS 1.0", X, range=(0, 255)),
    C(36, "GRIPPERVAL", I, "value after GRIPPER 16/17 (20 ms units)", "P2OS", X, range=(-255, 255)),
    C(37, "GRIPPERPACREQUEST", I, "0 stop, 1 one, >1 continuous GRIPPER packets (0xE0)", "P2OS", X,
      aliases=("GRIPREQUEST",), range=STREAM),
    C(38, "GYROCALCW", U, "gyro clockwise calibration", "ARCOS 2.0", X, range=UINT_RANGE),
    C(39, "GYROCALCCW", U, "gyro counter-clockwise calibration", "ARCOS 2.0", X, range=UINT_RANGE),
    C(40, "IOREQUEST", I, "0 stop, 1 one, ≥2 continuous IO packets (0xF0)", "P2OS 1.E, AROS/ARCOS", X,
      range=STREAM),
    C(41, "PTUPOS", T, "RC servo: port 1–4, pulse width", "PSOS 4.5, P2OS 1.2", X,
      hi_name="port", lo_name="pulse", hi_range=(1, 4)),
    C(42, "TTY2", S, "send bytes out the AUX1 serial port", "PSOS 4.2, P2OS 1.0", P),
    C(43, "GETAUX", U, "request 1–253 bytes from AUX1 (0 flushes); reply 0xB0", "P2OS 1.4", X,
      range=(0, 253), units="bytes"),
    C(44, "BUMPSTALL", I, "0 never, 1 front, 2 rear, 3 either bumper stalls the robot", "P2OS 1.5", P,
      aliases=("BUMP_STALL",), range=(0, 3)),
    C(45, "TCM2", I, "TCM2 compass module mode 0–7", "P2OS 1.6", X, range=(0, 7)),
    C(46, "DOCK", I, "0 off, 1 docking signals, 2 signals + stop on docking power", "P2OS 1.C", X, range=(0, 2)),
    C(47, "JOYDRIVE", I, "1 lets the robot's joystick drive while a client is connected", "P2OS 1.G, ARCOS", X,
      range=ONOFF),
    C(48, "SONARCYCLE", U, "sonar cycle time", "AROS 1.8, ARCOS", X, aliases=("SONAR_CYCLE",),
      range=UINT_RANGE, units="ms"),
    C(49, "MOVINGBLINK", I, "1 = blink the lamp before moving", "PatrolBot", X, range=ONOFF),
    C(50, "HOSTBAUD", I, "host port baud code (0 9600 … 4 115200)", "AROS/ARCOS", X, range=BAUD),
    C(51, "AUX1BAUD", I, "AUX1 baud code", "AROS/ARCOS", X, range=BAUD),
    C(52, "AUX2BAUD", I, "AUX2 baud code", "AROS/ARCOS", X, range=BAUD),
    C(53, "AUX3BAUD", I, "AUX3 baud code", "ARCOS", X, range=BAUD),
    C(55, "ESTOP", N, "emergency stop at maximum deceleration", "P2OS 1.8", Y, aliases=("E_STOP",),
      optional_int=ONOFF),
    C(56, "ESTALL", I, "1 = the STOP button also stalls and disables the motors", "P2OS 1.E", X,
      aliases=("E_STALL",), range=ONOFF),
    C(57, "QSTOP", N, "treated like ESTOP by AMRISim (real firmware uncertain)", "", Y, optional_int=ONOFF),
    C(58, "GYRO", I, "1 send GYRO packets (0x98), 0 stop, 2 gyro-only mode", "AROS 1.8", X, range=(0, 2)),
    C(59, "MESSAGE", S, "display text: 3 code bytes, then at most 20 characters", "ARCOS (uncertain)", P,
      max_len=23),
    C(60, "TTY4", S, "send bytes out AUX3", "ARCOS 1.0", P),
    C(61, "GETAUX3", U, "request bytes from AUX3; reply 0xC8", "ARCOS 1.0", X, range=(0, 253), units="bytes"),
    C(62, "BATTERYINFO", I, "0 stop, 1 one, 2 continuous BATTERYINFO packets (0xFA)", "MTX/ARCOS", X,
      range=REQUEST),
    C(63, "LOADWORLD", ArgKind.RAW, "old SRISim only", "SRISim", X),
    C(64, "STEP", N, "single step (old simulator only)", "PSOS 3.x/P2OS 1.0 sim", X),
    C(65, "CALCOMP", I, "compass calibration command", "P2OS", X, range=(0, 255)),
    C(66, "TTY3", S, "send bytes out AUX2", "AROS 1.1", X),
    C(67, "GETAUX2", U, "request bytes from AUX2; reply 0xB8", "AROS 1.1", X, range=(0, 253), units="bytes"),
    C(68, "CHARGE", I, "1 deploy / 0 retract the auto-charge mechanism", "AROS 1.7, ARCOS", X, range=ONOFF),
    C(69, "RESETSIMTOORIGIN", N, "old SRISim only", "SRISim", X),
    C(70, "ARM_INFO", N, "request ARMINFOpac (0xA1)", "P2OS 1.H, AROS 1.3, ARCOS 1.1", X),
    C(71, "ARM_STATUS", I, "0 stop, 1 one, 2 continuous ARMpac (0xA0)", "P2OS 1.H, AROS 1.3", X, range=REQUEST),
    C(72, "ARM_INIT", N, "warm-reset the arm", "P2OS 1.H, AROS 1.3", X),
    C(73, "ARM_CHECK", N, "check that the arm responds", "P2OS 1.H, AROS 1.3", X),
    C(74, "ARM_POWER", I, "arm servo power off/on", "P2OS 1.H, AROS 1.3", X, range=ONOFF),
    C(75, "ARM_HOME", I, "send joint 1–6 (or 255 for all) home", "P2OS 1.H, AROS 1.3", X, range=(1, 255)),
    C(76, "ARM_PARK", N, "all joints home, then power off", "P2OS 1.H, AROS 1.3", X),
    # §6.9 UNCERTAIN: whether the manual's "1st byte" (joint) is the high byte; we follow ARIA/p2os.
    C(77, "ARM_POS", T, "move joint 1–6 to position 0–255", "P2OS 1.H, AROS 1.3", X,
      hi_name="joint", lo_name="position", hi_range=(1, 6)),
    C(78, "ARM_SPEED", T, "joint 1–6 speed: step delay 1–127 ms", "P2OS 1.H, AROS 1.3", X,
      hi_name="joint", lo_name="delay", hi_range=(1, 6), lo_range=(1, 127)),
    C(79, "ARM_STOP", I, "stop joint 1–6 or 255 for all", "P2OS 1.H, AROS 1.3", X, range=(1, 255)),
    C(80, "ARM_AUTOPARK", U, "auto-park watchdog (0 disables)", "P2OS 1.H, AROS 1.3", X, range=UINT_RANGE,
      units="s"),
    C(81, "ARM_GRIPPARK", U, "gripper watchdog (0 disables)", "P2OS 1.H, AROS 1.3", X, range=UINT_RANGE,
      units="s"),
    C(82, "ROTKP", I, "working rotational PID proportional gain", "P2OS 1.J, AROS 1.1", X),
    C(83, "ROTKV", I, "working rotational PID derivative gain", "P2OS 1.J, AROS 1.1", X),
    C(84, "ROTKI", I, "working rotational PID integral gain", "P2OS 1.J, AROS 1.1", X),
    C(85, "TRANSKP", I, "working translational PID proportional gain", "P2OS 1.J, AROS 1.1", X),
    C(86, "TRANSKV", I, "working translational PID derivative gain", "P2OS 1.J, AROS 1.1", X),
    C(87, "TRANSKI", I, "working translational PID integral gain", "P2OS 1.J, AROS 1.1", X),
    C(88, "REVCOUNT", I, "working differential encoder count", "AROS 1.1", X),
    C(89, "DRIFTFACTOR", I, "working drift factor", "ARCOS 1.0", X),
    C(90, "SOUND", I, "AmigoBot: play sound number", "AmigOS", X, range=(0, 255)),
    C(91, "PLAYLIST", N, "request the AmigoBot sound playlist (0xD0)", "AROS 1.0, P2OS 1.E", X,
      optional_int=(0, 0)),
    C(92, "SOUNDTOG", I, "0 mutes, 1 enables the buzzer", "AROS 1.0, ARCOS", X, range=ONOFF),
    C(93, "TICKSMM", I, "working encoder ticks per mm", "ARCOS 1.1", X),
    C(94, "UCLOG", S, "undocumented; ARIA's laser logger sends \"map FILE\" here", "ARCOS? (uncertain)", X),
    C(95, "POWER_PC", I, "main computer power 1/0", "ARCOS/MTX", X, range=ONOFF),
    C(96, "POWER_LRF", I, "laser power 1/0", "ARCOS/MTX", X, range=ONOFF),
    C(97, "POWER_5V", I, "5 V accessory power 1/0", "ARCOS/MTX", X, range=ONOFF),
    C(98, "POWER_12V", I, "12 V (or 24 V) accessory power 1/0", "ARCOS/MTX", X, aliases=("POWER_24V",),
      range=ONOFF),
    C(110, "LATVEL", I, "lateral velocity (Seekur)", "Seekur", Y, units="mm/s", moves=True),
    C(113, "LATACCEL", I, "lateral acceleration (+) / deceleration (−)", "Seekur", Y, units="mm/s²"),
    C(116, "SEEKURPOWER", T, "Seekur power port: port number, 1 on / 0 off", "Seekur (undocumented)", X,
      hi_name="port", lo_name="state", lo_range=ONOFF),
    C(120, "RECENTERWHEELS", N, "recenter the Seekur's steering", "Seekur", X),
    C(123, "ACCELINFO", I, "0/1/2 accelerometer packets (0x7B)", "ARCOS", X, range=REQUEST),
    C(124, "TORQUEINFO", I, "0/1/2 torque packets (0x7C)", "ARCOS", X, range=REQUEST),
    C(125, "POWER_AUX_PC", I, "auxiliary computer power 1/0", "ARCOS/MTX", X, range=ONOFF),
    C(126, "POWER_TOUCHSCREEN", I, "touchscreen power 1/0", "ARCOS/MTX", X, range=ONOFF),
    C(127, "POWER_PTZ", I, "pan-tilt-zoom camera power 1/0", "ARCOS/MTX", X, range=ONOFF),
    C(128, "POWER_AUDIO", I, "audio power 1/0", "ARCOS/MTX", X, range=ONOFF),
    C(129, "POWER_LRF2", I, "second laser power 1/0", "ARCOS/MTX", X, range=ONOFF),
    C(149, "HEADINGINFO", I, "0/1/2 heading packets (0x95)", "ARCOS", X, range=REQUEST),
    C(150, "ROTVEL_CLOSEDLOOP_ENABLE", I, "0 disables, 1 enables closed-loop rotation", "ARCOS", X, range=ONOFF),
    C(210, "SRECORD", I, "MTX firmware download handshake: 0 wait, 1 OK, −1 error", "MTX", X, range=(-1, 1)),
    C(211, "MARCDEBUG", ArgKind.RAW, "debug strings from the MARC controller (packet 0xD3)", "MTX", X),
    C(212, "WHEEL_LIGHT", ArgKind.RAW, "wheel lights (format uncertain)", "MTX", X),
    C(213, "ABSOLUTE_MAXES", ArgKind.RAW, "set absolute maxima (format uncertain)", "MTX", X),
    C(214, "SAFETY_STATE_INFO", I, "0 stop, 1 once, 2 continuous safety-state packets", "MTX", X, range=REQUEST),
    C(215, "SAFETY_SET_STATE", T, "safety state: system, value", "MTX", X, hi_name="system", lo_name="value"),
    C(216, "SAFETY_DISABLE_POWER_OFF_TIMER", I, "0 off, 1 on", "MTX", X, range=ONOFF),
    C(217, "SAFETY_ZONE_ACTIVE", I, "safety zone the laser reports active", "MTX", X, range=(0, 255)),
    C(218, "WHEELINFO_REQUEST", I, "detailed motion debugging packets (0xDA)", "MTX", X, range=REQUEST),
    C(219, "MARC_CONFIG_SET", ArgKind.RAW, "set MARC configuration (format uncertain)", "MTX", X),
    C(220, "MARC_CONFIG_GET", ArgKind.RAW, "request MARC configuration (format uncertain)", "MTX", X),
    C(224, "SIM_SET_POSE", ArgKind.POSE, "move the simulated robot's true pose (odometry unchanged)",
      "simulator", Y),
    C(225, "SIM_RESET", N, "back to the start pose; odometry reset", "simulator", Y),
    C(226, "SIM_MODEL_CONFIG", ArgKind.RAW, "declared by ARIA, format uncertain", "simulator", X),
    C(230, "SIM_LRF_ENABLE", I, "1 laser packets (0x60), 2 extended (0x61), 0 off", "simulator", Y, range=(0, 2)),
    C(231, "SIM_LRF_SET_FOV_START", I, "first laser reading angle from centre", "simulator", Y,
      range=(-180, 180), units="deg"),
    C(232, "SIM_LRF_SET_FOV_END", I, "last laser reading angle from centre", "simulator", Y, range=(-180, 180),
      units="deg"),
    # DISAGREE: AMRISim's code reads hundredths of a degree, ARIA's header says whole degrees.
    C(233, "SIM_LRF_SET_RES", I, "laser angular increment (AMRISim: hundredths of a degree)", "simulator", Y,
      range=(1, 32767), units="0.01 deg"),
    C(236, "SIM_CTRL", I, "simulator control: 1/2 load map, 3 clear master, 4–7 logs, info, ghost",
      "simulator", Y, range=(1, 7)),
    C(237, "SIM_STAT", I, "1 one SIMSTAT (0x62), 2 one before every SIP, 0 stop", "simulator", Y, range=REQUEST),
    C(238, "SIM_MESSAGE", S, "show text in the simulator's log", "simulator", Y),
    C(239, "SIM_EXIT", I, "quit the simulator with this exit code", "simulator", Y, range=(0, 255)),
    C(250, "BATTEST", I, "fake the battery voltage in decivolts; 0 = real voltage", "AROS/ARCOS 1.0", Y,
      range=(0, 1000), units="0.1 V"),
    C(251, "DIGTEMPTEST", I, "set/clear the temperature-warning fault flag", "AMRISim", Y, range=ONOFF),
    C(252, "SPOOFANALOGTEMP", I, "fake temperature, −128 = none (AMRISim)", "AMRISim", Y, range=(-128, 127),
      units="°C"),
    C(253, "RESET", N, "power-on-like reset of the microcontroller", "ARCOS 1.0", A,
      aliases=("POWERONLIKE_RESET",), dangerous=True),
    C(255, "MAINTENANCE", N, "enter maintenance (boot-stub) mode", "ARCOS 1.0", A, dangerous=True),
)

# PROTOCOL.md §6.1 (note under the table): when the robot reported serial SIM, the vendor library
# starts its simulated laser with these, right after the handshake. Kept out of COMMANDS (and so
# out of name lookup): by number they are ADSEL and the gripper's, and only the context decides.
SIMULATOR_LASER: tuple[CommandSpec, ...] = (
    C(35, "SIM_LASER_ENABLE", I, "old simulator laser: 2 start (0x61 packets), 1 start (0x60), 0 stop", "SRISim", Y,
      range=(0, 2)),
    C(36, "SIM_LASER_FOV_START", I, "old simulator laser: first reading angle from centre", "SRISim", Y,
      range=(-180, 180), units="deg"),
    C(37, "SIM_LASER_FOV_END", I, "old simulator laser: last reading angle from centre", "SRISim", Y,
      range=(-180, 180), units="deg"),
    C(38, "SIM_LASER_RES", I, "old simulator laser: angular increment", "SRISim", Y, range=(1, 32767),
      units="0.01 deg"),
)
_SIMULATOR_BY_NUMBER = {c.number: c for c in SIMULATOR_LASER}

_BY_NAME: dict[str, CommandSpec] = {}
for _spec in COMMANDS:
    for _name in _spec.names:
        if _name.upper() in _BY_NAME:  # pragma: no cover - guarded by a test
            raise RuntimeError(f"duplicate command name {_name}")
        _BY_NAME[_name.upper()] = _spec


def all_names() -> list[str]:
    """Every name and alias, upper case, sorted (for completion and suggestions)."""
    return sorted(_BY_NAME)


def lookup_name(name: str) -> CommandSpec:
    spec = _BY_NAME.get(name.strip().upper().replace("-", "_"))
    if spec is None:
        close = difflib.get_close_matches(name.upper(), _BY_NAME.keys(), n=3, cutoff=0.6)
        raise UnknownCommand(f"unknown command {name!r}", tuple(close))
    return spec


def lookup_number(number: int, *, handshake: bool = False, simulator: bool = False) -> CommandSpec:
    """The command for `number`; numbers 0–2 mean SYNC0–2 when `handshake` is true, and 35–38 the
    old laser commands when `simulator` is (the robot reported serial SIM)."""
    if simulator and number in _SIMULATOR_BY_NUMBER:
        return _SIMULATOR_BY_NUMBER[number]
    candidates = [c for c in COMMANDS if c.number == number]
    if not candidates:
        raise UnknownCommand(f"no command has number {number}")
    for c in candidates:
        if c.handshake == handshake:
            return c
    return candidates[0]


def lookup(command: str | int, *, simulator: bool = False) -> CommandSpec:
    """By name (case-insensitive, aliases), by number, or by a number written as text (35–38 are
    the old laser commands when `simulator` is)."""
    if isinstance(command, bool) or not isinstance(command, int | str):
        raise BadArgument(f"a command is a name or a number, not {command!r}")
    if isinstance(command, int):
        return lookup_number(command, simulator=simulator)
    text = command.strip()
    try:
        number = int(text, 0)
    except ValueError:
        return lookup_name(text)
    return lookup_number(number, simulator=simulator)


def resets_controller(number: int) -> bool:
    """The command of this number resets the robot's controller (or aborts a simulator): a caller
    sends it only when asked outright (`--force`, `force=True`)."""
    return any(c.dangerous for c in COMMANDS if c.number == number)
