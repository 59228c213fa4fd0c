"""Build a simulated robot from the user's choices (model, map, start pose, seed, name).

Where a robot starts, as the vendor's simulator chooses (AMRISim's `--start`):

* `X,Y,TH` (mm, mm, degrees): there, whatever the map says;
* nothing: the map's first `RobotHome` cairn, else its first `Dock`, else (0, 0, 0); the heading
  is taken in degrees as the map writes it (AMRISim reads it as radians somewhere, and ends up
  facing elsewhere: not copied);
* `outside`: 2 m beyond the map's left edge, level with its top;
* `random`: a free place inside the map's bounds, heading too, drawn from `--seed`.

Robot k (from 0) of `--robots N` starts 1000·k mm to the left of the first (random: each its
own free place); with more than one robot each gets its own name: `NAME-k` (from 1), or `--name`
with `{n}` where the number goes.
"""

from __future__ import annotations

import math
import os
import random
from collections.abc import Callable
from dataclasses import dataclass

from arosctl.errors import BadArgument
from arosctl.maps import MapPose
from arosctl.protocol.models import DEFAULT_MODEL, get_model
from arosctl.sim.compat import AMRISIM
from arosctl.sim.firmware import SimFirmware, SimOptions
from arosctl.sim.world import World, builtin_world, load_map

START_MODES = ("outside", "random")
OUTSIDE_MM = 2000.0
RANDOM_TRIES = 2000
NEAR_AHEAD_MM = 2000.0  # the start line names an obstacle straight ahead this near (a first drive would stall)


@dataclass
class SimSpec:
    model: str = DEFAULT_MODEL
    map_file: str | None = None
    start: MapPose | str | None = None  # a pose, "outside" or "random"
    seed: int | None = None
    name: str | None = None
    robots: int = 1
    compat: str | None = None  # "amrisim": the vendor simulator's choices (sim/compat.py)
    odometry_error: tuple[float, float, float] = (0.0, 0.0, 0.0)


def parse_odometry_error(text: str | None) -> tuple[float, float, float]:
    """`X,Y,TH` ratios: distance error, sideways drift per mm travelled, rotation error."""
    if text is None or not text.strip():
        return (0.0, 0.0, 0.0)
    hint = "three ratios X,Y,TH, e.g. 0.01,0,0.02 (1 % long, no drift, 2 % over-rotation)"
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise BadArgument(f"bad odometry error {text!r}", hint) from None
    if len(values) != 3 or not all(math.isfinite(v) and abs(v) < 1 for v in values):
        raise BadArgument(f"bad odometry error {text!r}", hint)
    return (values[0], values[1], values[2])


def parse_compat(text: str | None) -> str | None:
    if text is None or not text.strip() or text.strip().lower() == "none":
        return None
    if text.strip().lower() != AMRISIM:
        raise BadArgument(f"unknown compatibility mode {text!r}", f"the one mode is {AMRISIM} (or none)")
    return AMRISIM


def parse_start(text: str | None) -> MapPose | str | None:
    """`X,Y,TH`, `outside` or `random`; anything else is a `BadArgument`."""
    if text is None or not text.strip():
        return None
    word = text.strip().lower()
    if word in START_MODES:
        return word
    hint = "use X,Y,TH (mm, mm, degrees, e.g. 1000,500,90), outside or random"
    parts = text.replace(";", ",").split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise BadArgument(f"bad start pose {text!r}", hint) from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise BadArgument(f"bad start pose {text!r}: it needs three numbers, X,Y,TH", hint)
    return (values[0], values[1], values[2])


def load_world(map_file: str | None, progress: Callable[[str], None] | None = None) -> World:
    """The map's world, indexed (`progress` hears of an index that takes more than a second), or
    the built-in room."""
    return load_map(map_file, progress) if map_file else builtin_world()


def robot_name(spec: SimSpec, index: int) -> str:
    base = spec.name or SimOptions.name
    if "{n}" in base:
        return base.replace("{n}", str(index + 1))
    return f"{base}-{index + 1}" if spec.robots > 1 else base


def start_pose(spec: SimSpec, world: World, index: int, radius: float) -> MapPose:
    return start_and_reason(spec, world, index, radius)[0]


def start_and_reason(spec: SimSpec, world: World, index: int, radius: float) -> tuple[MapPose, str]:
    """Where robot `index` starts, and why there, in words (for the simulator's log)."""
    if spec.start == "random":
        rng = random.Random(None if spec.seed is None else f"start {spec.seed} {index}")
        seeded = f", from --seed {spec.seed}" if spec.seed is not None else ""
        return random_free_pose(world, rng, radius), f"--start random: a free place drawn at random{seeded}"
    if spec.start == "outside":
        x0, _y0, _x1, y1 = world.bounds
        base: MapPose = (x0 - OUTSIDE_MM, y1, 0.0)
        why = "--start outside: 2 m beyond the map's left edge, level with its top"
    elif isinstance(spec.start, tuple):
        base, why = spec.start, "--start"
    elif world.home is not None:
        base, why = world.home, f"the map's {world.home_kind or 'RobotHome'}"
    else:
        base, why = (0.0, 0.0, 0.0), "the origin: the map has no RobotHome or Dock"
    if index:
        why += f", {index} m to the left of the first robot"
    return (base[0], base[1] + 1000.0 * index, base[2]), why  # further robots of `--robots N`: side by side


def start_lines(robot: SimFirmware, label: str, why: str) -> list[str]:
    """What the simulator says of a robot's start: where and why, and a warning when it starts in
    an obstacle or nearer one than its radius (it would stall at once, or soon)."""
    x, y, th = robot.start_pose
    ahead = robot.world.rays(x, y, (math.radians(th),), NEAR_AHEAD_MM, robot.drive)[0]
    facing = "" if ahead is None else f", facing an obstacle {ahead / 1000:.1f} m ahead"
    lines = [f"sim: {label} starts at {x:.0f},{y:.0f},{th:g} ({why}){facing}"]
    if robot.world.collides(x, y, robot.radius):
        lines.append(f"sim: warning: {label} starts inside an obstacle, or nearer one than its radius "
                     f"({robot.radius:.0f} mm), at {x:.0f},{y:.0f}; give --start X,Y,TH")
    return lines


def random_free_pose(world: World, rng: random.Random, radius: float) -> MapPose:
    """A place in the map's bounds where the robot touches no wall, point or other robot."""
    x0, y0, x1, y1 = world.bounds
    if x1 - x0 < 2 * radius or y1 - y0 < 2 * radius:
        x0, y0, x1, y1 = x0 - 5000, y0 - 5000, x1 + 5000, y1 + 5000  # an empty or tiny map
    for _ in range(RANDOM_TRIES):
        x, y = rng.uniform(x0 + radius, x1 - radius), rng.uniform(y0 + radius, y1 - radius)
        if not world.collides(x, y, radius) and all(math.hypot(b.x - x, b.y - y) >= b.radius + radius
                                                    for b in world.bodies):
            return (round(x), round(y), float(rng.randrange(-179, 181)))
    raise BadArgument("--start random: found no free place in the map", "give --start X,Y,TH")


def make_robot(spec: SimSpec, now: float, world: World | None = None, index: int = 0) -> SimFirmware:
    model = get_model(spec.model)
    world = world if world is not None else load_world(spec.map_file)
    radius = max(model.width_mm, model.length_mm) / 2.0
    start, why = start_and_reason(spec, world, index, radius)
    seed = None if spec.seed is None else spec.seed + index
    options = SimOptions(name=robot_name(spec, index), compat=spec.compat, odometry_error=spec.odometry_error,
                         map_file=os.path.abspath(spec.map_file) if spec.map_file else None)
    robot = SimFirmware(model, world, start=start, now=now, seed=seed, options=options)
    robot.start_reason = why
    return robot
