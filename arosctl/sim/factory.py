"""Build a simulated robot from the user's choices (model, map, start pose, seed)."""

from __future__ import annotations

from dataclasses import dataclass

from arosctl.maps import parse_pose
from arosctl.protocol.models import get_model
from arosctl.sim.firmware import SimFirmware, SimOptions
from arosctl.sim.world import World, builtin_world, load_map


@dataclass
class SimSpec:
    model: str = "p3dx-sh"
    map_file: str | None = None
    start: tuple[float, float, float] | None = None
    seed: int | None = None
    name: str | None = None


def parse_start(text: str | None) -> tuple[float, float, float] | None:
    return parse_pose(text)


def load_world(map_file: str | None) -> World:
    return load_map(map_file) if map_file else builtin_world()


def make_robot(spec: SimSpec, now: float, world: World | None = None, index: int = 0) -> SimFirmware:
    model = get_model(spec.model)
    world = world if world is not None else load_world(spec.map_file)
    start = spec.start or world.home or (0.0, 0.0, 0.0)
    if index:  # further robots of `--robots N` start side by side
        start = (start[0], start[1] + 1000.0 * index, start[2])
    seed = None if spec.seed is None else spec.seed + index
    options = SimOptions(name=spec.name or SimOptions.name)
    return SimFirmware(model, world, start=start, now=now, seed=seed, options=options)
