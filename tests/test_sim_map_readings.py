"""The simulator's readings on a map do not move when its index changes: laser rays, sonar cones
and collisions at fixed poses on AMROffice.map and on a generated map big enough (over
`BIG_MAP` walls) to take the one-grid index, against figures pinned in tests/data/map_readings.json
(made by the index these replaced)."""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

import pytest

from arosctl.maps import LineTable
from arosctl.sim.world import BIG_MAP, World, load_map
from conftest import MAPS

PINNED = Path(__file__).parent / "data" / "map_readings.json"
OFFICE = MAPS / "AMROffice.map"
LASER_DEG = range(-90, 91, 15)
SONAR_DEG = (-90, -50, -30, -10, 10, 30, 50, 90)


def office_world() -> World:
    return load_map(OFFICE)


def big_world() -> World:
    """Short walls strewn over 60 m x 60 m and a few thousand points: a big map's one grid."""
    rng = random.Random(26)
    coords = []
    for _ in range(BIG_MAP + 10_000):
        x, y = rng.uniform(-30_000, 30_000), rng.uniform(-30_000, 30_000)
        coords += [round(x), round(y), round(x + rng.uniform(-300, 300)), round(y + rng.uniform(-300, 300))]
    coords += [-30_000, -30_000, 30_000, -30_000, 30_000, -30_000, 30_000, 30_000]  # two long walls, 60 m
    points = [(float(round(rng.uniform(-30_000, 30_000))), float(round(rng.uniform(-30_000, 30_000))))
              for _ in range(3_000)]
    return World(LineTable(coords), points, None, "generated")


def readings(world: World, rng: random.Random, poses: int) -> list[list[object]]:
    """At each random pose in the map's bounds: 13 laser rays, 8 sonar cones, a disc's collision."""
    x0, y0, x1, y1 = world.bounds
    out: list[list[object]] = []
    for _ in range(poses):
        x, y, th = rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-math.pi, math.pi)
        rays = world.rays(x, y, [th + math.radians(d) for d in LASER_DEG], 32_000.0)
        sonar = [world.sonar_range(x, y, th + math.radians(d), 5_000.0) for d in SONAR_DEG]
        out.append([x, y, th, rays, sonar, world.collides(x, y, 250.0)])
    return out


@pytest.mark.skipif(not OFFICE.is_file(), reason="needs ../shared/maps/AMROffice.map")
@pytest.mark.parametrize("which", ["office", "big"])
def test_readings_at_fixed_poses_are_the_pinned_ones(which):
    pinned = json.loads(PINNED.read_text())[which]
    world = office_world() if which == "office" else big_world()
    got = readings(world, random.Random(26 if which == "office" else 27), len(pinned))
    assert json.loads(json.dumps(got)) == pinned
    assert any(r is not None for pose in got for r in pose[3])  # the rays meet walls: a real check
