"""arosctl: talk to Pioneer-family robots (AROS / P2OS / ARCOS wire protocol) and their simulators.

The Python API (`__all__` is the whole public surface; everything else is private):

    import arosctl

    wire = arosctl.encode("VEL", 200)                        # offline, pure
    with arosctl.connect("sim://") as robot:                 # any --port form
        robot.enable_motors()
        motion = robot.drive(distance=1000)                  # blocks; a Motion
        print(motion.pose, motion.stopped_by)
        robot.set_velocity(vel=200)                          # held until changed or stop()
        robot.drive(vel=200, until=lambda _sip: robot.nearest(-20, 20).range_mm < 500, timeout=20)

Leaving the `with` block in any way stops the robot and closes the session. Every error is an
`ArosError`; the subclasses are the ones the command-line tool maps to its exit codes.

The names are loaded on first use, so `import arosctl` (and every CLI start) stays fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = [
    "ArosError",
    "BadFile",
    "Captured",
    "Config",
    "Goal",
    "Identity",
    "LinkLost",
    "Motion",
    "MotionIncomplete",
    "NoSync",
    "PortError",
    "Pose",
    "Range",
    "Robot",
    "RobotRefused",
    "Sip",
    "UsageError",
    "__version__",
    "connect",
    "decode",
    "encode",
    "read_capture",
]

_HOMES = {
    "ArosError": "arosctl.errors", "BadFile": "arosctl.errors", "LinkLost": "arosctl.errors",
    "MotionIncomplete": "arosctl.errors", "NoSync": "arosctl.errors", "PortError": "arosctl.errors",
    "RobotRefused": "arosctl.errors", "UsageError": "arosctl.errors",
    "Captured": "arosctl.api", "Identity": "arosctl.api", "Robot": "arosctl.api", "connect": "arosctl.api",
    "decode": "arosctl.api", "encode": "arosctl.api", "read_capture": "arosctl.api",
    "Goal": "arosctl.runtime.motion", "Motion": "arosctl.runtime.motion", "Range": "arosctl.runtime.sonar_ring",
    "Config": "arosctl.protocol.config_packet", "Pose": "arosctl.protocol.odometry", "Sip": "arosctl.protocol.sip",
}

if TYPE_CHECKING:
    from arosctl.api import Captured, Identity, Robot, connect, decode, encode, read_capture
    from arosctl.errors import (
        ArosError,
        BadFile,
        LinkLost,
        MotionIncomplete,
        NoSync,
        PortError,
        RobotRefused,
        UsageError,
    )
    from arosctl.protocol.config_packet import Config
    from arosctl.protocol.odometry import Pose
    from arosctl.protocol.sip import Sip
    from arosctl.runtime.motion import Goal, Motion
    from arosctl.runtime.sonar_ring import Range
else:

    def __getattr__(name: str) -> Any:
        home = _HOMES.get(name)
        if home is None:
            raise AttributeError(f"module 'arosctl' has no attribute {name!r}")
        import importlib

        value = getattr(importlib.import_module(home), name)
        globals()[name] = value
        return value

    def __dir__() -> list[str]:
        """The public names only: not what this module imports for itself (`Any`, `TYPE_CHECKING`,
        `annotations`), nor the submodules loaded meanwhile."""
        return sorted(__all__)
