"""Where each model carries its laser: laser 1's mounting pose and type, from the vendor's
parameter files (`laser_poses.json` beside this module), like the sonar poses in `models.json`.

The simulator's laser scans from there, and the map view draws a scan from there: a reading is a
distance from the scanner, which on a P3-AT sits 125 mm ahead of the robot's centre.
"""

from __future__ import annotations

import json
from typing import NamedTuple


class LaserMount(NamedTuple):
    x_mm: float  # forward of the robot's centre
    y_mm: float  # to its left
    th_deg: float
    flipped: bool  # mounted upside down
    type: str  # the vendor's laser type name; empty: no laser


_MOUNTS: dict[str, LaserMount] | None = None


def laser_mount(model: str) -> LaserMount | None:
    """The model's laser 1 mount, or None when the model has no laser."""
    global _MOUNTS
    if _MOUNTS is None:
        here = __file__.rpartition("/")[0] + "/"
        text = __spec__.loader.get_data(here + "laser_poses.json").decode("utf-8")  # type: ignore[union-attr]
        _MOUNTS = {k.lower(): LaserMount(float(v["x_mm"]), float(v["y_mm"]), float(v["th_deg"]), bool(v["flipped"]),
                                         str(v["type"])) for k, v in json.loads(text)["lasers"].items()}
    mount = _MOUNTS.get(model.lower())
    return mount if mount is not None and mount.type else None
