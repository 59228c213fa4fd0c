"""Robot models: conversion factors, limits and sonar poses (PROTOCOL.md §8).

The values live in `models.json` beside this module (from the vendor's ARIA parameter files);
the firmware never sends them, so a client must pick the row by the SYNC2/CONFIG subclass.

Angles — DISAGREE in the sources (§7.2.2): the `.p` files write AngleConvFactor 0.00153, ARIA's
code and p2os use 0.001534, the exact value is 2π/4096 = 0.00153398. `angle_conv` keeps the `.p`
value (ARIA-compatible readings such as CONTROL relative to the heading use it); headings use the
exact `heading_rad_per_unit` (2π/4096, or 2π/1024 on PSOS robots), as the protocol reference
recommends.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, MutableMapping
from typing import Any, NamedTuple

from arosctl.protocol.errors import UnknownModel

DEFAULT_MODEL = "p3dx-sh"
SONAR_NO_ECHO_MM = 5000  # a Pioneer sonar reports its maximum range when nothing answered


class SonarPose(NamedTuple):
    number: int  # the transducer's index, 0-based as in SIPs
    x_mm: float
    y_mm: float
    heading_deg: float

    @property
    def is_transducer(self) -> bool:
        """False for the parameter files' placeholder rows (0, 0, −180): no sonar there."""
        return (self.x_mm, self.y_mm, self.heading_deg) != (0.0, 0.0, -180.0)


class RobotModel(NamedTuple):
    """One robot's parameters (an immutable NamedTuple: 21 of them are built at start-up)."""

    subclass: str
    robot_class: str
    dist_conv: float  # mm per XPOS/YPOS unit
    angle_conv: float  # rad per THPOS unit, as written in the .p file
    angle_units_per_rev: int
    vel_conv: float  # mm/s per wheel velocity unit
    range_conv: float  # mm per sonar range unit
    diff_conv: float  # (rad/s) per (mm/s) of (R − L)/2
    vel2_divisor: float  # mm/s per VEL2 unit
    gyro_scaler: float
    max_vel_mm_s: int
    max_rvel_deg_s: int
    radius_mm: float
    width_mm: float
    length_mm: float
    has_move_command: bool
    request_io_packets: bool
    request_encoder_packets: bool
    switch_to_baud: int
    front_bumpers: bool
    num_front_bumpers: int
    rear_bumpers: bool
    num_rear_bumpers: int
    ir_num: int
    sonar_num: int
    sonar_poses: tuple[SonarPose, ...]
    source: str = ""

    @property
    def name(self) -> str:
        return self.subclass

    @property
    def heading_rad_per_unit(self) -> float:
        return 2 * math.pi / self.angle_units_per_rev

    @property
    def heading_deg_per_unit(self) -> float:
        return 360.0 / self.angle_units_per_rev

    @property
    def transducers(self) -> tuple[int, ...]:
        """The indices of the real transducers, 0-based."""
        return tuple(p.number for p in self.sonar_poses[: self.sonar_num] if p.is_transducer)

    def sonar_pose(self, index: int) -> SonarPose | None:
        return self.sonar_poses[index] if 0 <= index < len(self.sonar_poses) else None

    def sonar_echo(self, index: int, range_mm: float) -> tuple[float, float] | None:
        """Where a sonar reading's echo is, in the robot's frame (mm, x forward): at the range along
        the transducer's heading from its pose. None for no echo, a placeholder row or an unknown index."""
        pose = self.sonar_pose(index)
        if pose is None or not pose.is_transducer or range_mm <= 0 or range_mm >= SONAR_NO_ECHO_MM:
            return None
        h = math.radians(pose.heading_deg)
        return pose.x_mm + range_mm * math.cos(h), pose.y_mm + range_mm * math.sin(h)

    def with_overrides(self, **changes: Any) -> RobotModel:
        """A copy with some parameters changed (e.g. a robot whose factors were recalibrated)."""
        unknown = set(changes) - set(self._fields)
        if unknown:
            raise UnknownModel(f"unknown model parameter(s): {', '.join(sorted(unknown))}")
        return self._replace(**changes)


def _model_from_json(key: str, row: dict[str, Any]) -> RobotModel:
    poses = tuple(SonarPose(i, float(x), float(y), float(h)) for i, (x, y, h) in enumerate(row["sonar_poses"]))
    values = {k: v for k, v in row.items() if k != "sonar_poses"}
    values["subclass"] = key
    return RobotModel(sonar_poses=poses, **values)


def _load_rows() -> dict[str, dict[str, Any]]:
    # The package's own loader reads the file that sits beside this module (from a wheel or a zip
    # alike) without importing importlib.resources, which would double the start-up cost.
    here = __file__[: -len("models.py")] if __file__.endswith("models.py") else __file__.rpartition("/")[0] + "/"
    text = __spec__.loader.get_data(here + "models.json").decode("utf-8")  # type: ignore[union-attr]
    return {key.lower(): row for key, row in json.loads(text)["models"].items()}


class _ModelTable(MutableMapping[str, RobotModel]):
    """The models by subclass; each is built from its row when first asked for (start-up time)."""

    def __init__(self, rows: dict[str, dict[str, Any]]) -> None:
        self._rows = rows
        self._built: dict[str, RobotModel] = {}

    def __getitem__(self, key: str) -> RobotModel:
        model = self._built.get(key)
        if model is None:
            model = self._built[key] = _model_from_json(key, self._rows[key])
        return model

    def __setitem__(self, key: str, model: RobotModel) -> None:
        self._rows.setdefault(key, {})
        self._built[key] = model

    def __delitem__(self, key: str) -> None:
        del self._rows[key]
        self._built.pop(key, None)

    def __iter__(self) -> Iterator[str]:
        return iter(self._rows)

    def __len__(self) -> int:
        return len(self._rows)

    def __contains__(self, key: object) -> bool:
        return key in self._rows


MODELS: MutableMapping[str, RobotModel] = _ModelTable(_load_rows())


def model_names() -> list[str]:
    return sorted(MODELS)


def get_model(name: str) -> RobotModel:
    """The model called `name` (case-insensitive); raises `UnknownModel` with suggestions."""
    key = name.strip().lower()
    if key in MODELS:
        return MODELS[key]
    import difflib

    close = difflib.get_close_matches(key, MODELS.keys(), n=3, cutoff=0.5)
    hint = f"did you mean: {', '.join(close)}?" if close else f"known models: {', '.join(model_names())}"
    raise UnknownModel(f"unknown robot model {name!r}", hint)


def model_for_subclass(subclass: str | None, default: str = DEFAULT_MODEL) -> tuple[RobotModel, bool]:
    """The model a robot's reported subclass selects, and whether it matched a known row.

    Matching is case-insensitive as in ARIA; an unknown or empty subclass falls back to `default`.
    """
    if subclass and subclass.strip().lower() in MODELS:
        return MODELS[subclass.strip().lower()], True
    return get_model(default), False


def register_model(model: RobotModel) -> None:
    """Add or replace a model at run time (user parameter files)."""
    MODELS[model.subclass.lower()] = model
