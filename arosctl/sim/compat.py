"""`--compat amrisim`: where the vendor's simulator differs from the firmware, its choices.

arosctl's simulator models the real firmware by default. With `compat="amrisim"` it takes
AMRISim's choices as seen on the wire (the public captures of AMRISim sessions):

* **sonar**: one ray per transducer (not the nearest echo in a 30° cone), and every transducer
  of the firing sequence refreshed in every SIP (not about five new readings per SIP);
* **CONFIG**: AMRISim's packet — the `*Top` limits 9999, TransVelMax 3000, RotVelMax 150,
  TransAccel/Decel 300, RotAccel/Decel 100, PWMMax 400, firmware `S.0`, ResetBaud 2, front and
  rear sonar flagged whatever the model, zeros where AMRISim sends zeros (TicksMM, LowBattery,
  ShutdownVolts, SonarCycle, bumpers, PID gains…), and its length (ending after the PowerBot
  charge threshold);
* **SIP type** 0x32 always, even while moving.

The robot's name stays arosctl's own unless `--name` is given. Kept as arosctl does it, even in
compat mode: the watchdog (AMRISim only logs a warning and keeps driving), the robot's motion
limits (the model's; AMRISim's CONFIG claims 3000 mm/s for every model).
"""

from __future__ import annotations

from arosctl.protocol.config_packet import Config
from arosctl.protocol.models import RobotModel

AMRISIM = "amrisim"
TOP = 9999  # AMRISim reports no real top limits


def amrisim_config(model: RobotModel, name: str, serial: str, sipcycle_ms: int, watchdog_ms: int) -> Config:
    return Config(
        robot_type=model.robot_class, subtype=model.subclass, serial=serial,
        rotveltop_deg_s=TOP, transveltop_mm_s=TOP, rotacctop_deg_s2=TOP, transacctop_mm_s2=TOP, pwmmax=400,
        name=name, sipcycle_ms=sipcycle_ms, hasgripper=0, frontsonar=1, rearsonar=1, lowbattery_dv=0,
        watchdog_ms=watchdog_ms, rotvelmax_deg_s=150, transvelmax_mm_s=3000, rotaccel_deg_s2=100,
        rotdecel_deg_s2=100, transaccel_mm_s2=300, transdecel_mm_s2=300, frontbumps=0, rearbumps=0,
        sonarcycle_ms=0, autobaud=2, ticksmm=0, shutdownvolts_dv=0, firmware_version="S.0",
        latveltop_mm_s=TOP, lataccettop_mm_s2=TOP,
    )
